# Argoverse 2 motion forecasting, official layout:
#   ${data.root}/{train,val,test}/<scenario_id>/scenario_<scenario_id>.parquet
#                                             /log_map_archive_<scenario_id>.json
# 10 Hz, 50 observed + 60 future steps (the test split has no future), focal track = target.
# Usage: python -m home_lab.preprocess data=argoverse2 data.root=/data/av2
name: argoverse2
root: ???
cache_root: ${data.root}/cache
num_history: 50
num_future: 60
max_agents: 32
source:
  _target_: home_lab.data.sources.Argoverse2Source
  root: ${data.root}
  num_history: ${data.num_history}
  min_focal_history: ${data.num_history}
  centerline_spacing_m: 1.0
  drivable_resolution_m: 0.5
  lane_types: [VEHICLE, BIKE, BUS]
sample_options:
  _target_: home_lab.data.preprocess.SampleOptions
  max_agents: ${data.max_agents}
  map_radius_m: 80.0        # covers +-56 m rotated by pi/4 (56 * sqrt(2) = 79.2 m)
  neighbour_radius_m: 100.0
preprocess:
  splits: [train, val, test]
  workers: 2
  shard_size: 1000
  on_error: skip            # skip: count bad scenarios in the summary; raise: stop at the first

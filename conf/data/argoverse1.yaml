# Argoverse 1 motion forecasting, official layout:
#   ${data.root}/{train,val,test_obs}/data/*.csv   and   ${data.map_dir} = map_files/
# Usage: python -m home_lab.preprocess data=argoverse1 data.root=/data/av1
name: argoverse1
root: ???
map_dir: ${data.root}/map_files
cache_root: ${data.root}/cache
num_history: 20
num_future: 30
max_agents: 32
source:
  _target_: home_lab.data.sources.Argoverse1Source
  root: ${data.root}
  map_dir: ${data.map_dir}
  num_history: ${data.num_history}
  lane_width_m: 3.8
sample_options:
  _target_: home_lab.data.preprocess.SampleOptions
  max_agents: ${data.max_agents}
  map_radius_m: 80.0        # covers +-56 m rotated by pi/4 (56 * sqrt(2) = 79.2 m)
  neighbour_radius_m: 100.0
preprocess:
  splits: [train, val, test]
  workers: 2
  shard_size: 1000
  on_error: skip            # skip: count bad sequences in the summary; raise: stop at the first

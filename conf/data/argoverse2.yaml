# Argoverse 2 motion forecasting as the DataModule, official layout:
#   ${data.root}/{train,val,test}/<scenario_id>/scenario_<scenario_id>.parquet
#                                             /log_map_archive_<scenario_id>.json
# 10 Hz, 50 observed + 60 future steps (the test split has no future), focal track = target.
#   python -m home_lab.preprocess data=argoverse2 data.root=/data/av2
_target_: home_lab.data.datamodule.HomeDataModule
name: argoverse2
root: ???
num_history: 50             # 5 s observed at 10 Hz
num_future: 60             # 6 s predicted
raster_history_s: 5.0       # the raster draws the whole 5 s (bench/bench_av2.py: cost per sample)
output_range_m: 104.0       # heatmap half-width for 6 s futures (bench/bench_av2.py: endpoints outside)
source:
  _target_: home_lab.data.sources.Argoverse2Source
  root: ${data.root}
  num_history: ${data.num_history}
  min_focal_history: ${data.num_history}
  centerline_spacing_m: 1.0
  drivable_resolution_m: 0.5
  lane_types: [VEHICLE, BIKE, BUS]
cache_root: ${data.root}/cache
rasterizer: ${raster}
sample_options:
  _target_: home_lab.data.preprocess.SampleOptions
  max_agents: ${data.max_agents}
  map_radius_m: 80.0        # covers +-56 m rotated by pi/4 (56 * sqrt(2) = 79.2 m)
  neighbour_radius_m: 100.0
max_agents: 32
batch_size: ${preset.batch_size}
num_workers: ${preset.num_workers}
augmentation:
  _target_: home_lab.data.dataset.Augmentation
  rotation_p: 0.5
  max_rotation_rad: 0.7853981633974483   # pi / 4
preprocess_workers: 2
shard_size: 1000
max_train_samples: null     # N: train on the first N samples of the training cache (data_scaling sweep)
fill_epoch: false           # true: an epoch over those N draws as many as the whole split (same steps)
on_error: skip              # skip: count bad scenarios in the summary; raise: stop at the first

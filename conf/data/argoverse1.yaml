# Argoverse 1 motion forecasting as the DataModule, official layout:
#   ${data.root}/{train,val,test_obs}/data/*.csv   and   ${data.source.map_dir} = map_files/
#   python -m home_lab.preprocess data=argoverse1 data.root=/data/av1
_target_: home_lab.data.datamodule.HomeDataModule
name: argoverse1
root: ???
num_history: 20             # 2 s observed at 10 Hz
num_future: 30             # 3 s predicted
raster_history_s: 2.0       # history the raster draws (the paper: 2 s)
output_range_m: 72.0        # heatmap half-width: 3 s futures (the paper's +-72 m)
source:
  _target_: home_lab.data.sources.Argoverse1Source
  root: ${data.root}
  map_dir: ${data.root}/map_files
  num_history: ${data.num_history}
  lane_width_m: 3.8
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
on_error: skip              # skip: count bad sequences in the summary; raise: stop at the first

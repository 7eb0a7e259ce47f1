# The built-in synthetic world (HOME-Synth, Argoverse 1 format) as the DataModule: generated
# on first use into ${data.root} (set HOME_LAB_DATA to move it; its size is the preset's
# `preset.world`), preprocessed into the cache, rasterised by ${raster} in the workers.
_target_: home_lab.data.datamodule.HomeDataModule
name: synth
root: ${oc.env:HOME_LAB_DATA,${work_dir}/data}/synth_${preset.name}
num_history: 20
num_future: 30
raster_history_s: 2.0       # history the raster draws (the paper: 2 s)
output_range_m: 72.0        # heatmap half-width: 3 s futures (the paper's +-72 m)
source:
  _target_: home_lab.data.sources.SynthSource
  root: ${data.root}
  n_train: ${preset.world.n_train}
  n_val: ${preset.world.n_val}
  n_test: ${preset.world.n_test}
  seed: ${preset.world.seed}
  oracle_rollouts: ${preset.world.oracle_rollouts}
  oracle_splits: [val, test]
  test_futures: true        # the test split is scored (checkpoints are chosen on val)
  workers: ${data.preprocess_workers}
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
on_error: raise             # the generated world has no bad sequences: any error is a bug

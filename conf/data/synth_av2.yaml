# The built-in synthetic world (HOME-Synth) in the Argoverse 2 format as the DataModule: the
# same cities, simulator and oracle as data=synth, written as Argoverse 2 scenarios (5 s
# observed + 6 s future, each with its own map JSON; 60-step oracle futures). Generated on
# first use into ${data.root} (set HOME_LAB_DATA to move it; its size is the preset's
# `preset.world`), preprocessed into the cache, rasterised by ${raster} in the workers.
#   ${data.root}/{train,val,test}/<scenario_id>/scenario_<scenario_id>.parquet
#                                              /log_map_archive_<scenario_id>.json
#   ${data.root}/{val,test}/oracle.h5, observable.h5
_target_: home_lab.data.datamodule.HomeDataModule
name: synth_av2
root: ${oc.env:HOME_LAB_DATA,${work_dir}/data}/synth_av2_${preset.name}
num_history: 50             # 5 s observed at 10 Hz
num_future: 60              # 6 s predicted
raster_history_s: 5.0       # the raster draws the whole 5 s (as data=argoverse2)
output_range_m: 104.0       # heatmap half-width for 6 s futures (as data=argoverse2)
source:
  _target_: home_lab.data.sources.SynthAV2Source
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
  min_focal_history: ${data.num_history}
  centerline_spacing_m: 1.0
  drivable_resolution_m: 0.5
  lane_types: [VEHICLE, BIKE, BUS]   # as data=argoverse2 (the synthetic lanes are all VEHICLE)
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
on_error: raise             # the generated world has no bad scenarios: any error is a bug

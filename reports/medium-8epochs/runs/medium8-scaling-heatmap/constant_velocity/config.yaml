task_name: train
seed: 0
work_dir: /work/main
run_dir: /work/main/multirun/reproduce/medium8-scaling-heatmap/constant_velocity
ckpt_path: null
resume: false
channels_last: false
compile: false
data:
  _target_: home_lab.data.datamodule.HomeDataModule
  name: synth
  root: /work/main/data/synth_medium
  num_history: 20
  num_future: 30
  raster_history_s: 2.0
  output_range_m: 72.0
  source:
    _target_: home_lab.data.sources.SynthSource
    root: /work/main/data/synth_medium
    n_train: 32000
    n_val: 2000
    n_test: 2000
    seed: 0
    oracle_rollouts: 256
    oracle_splits:
    - val
    - test
    test_futures: true
    workers: 2
    num_history: 20
    lane_width_m: 3.8
  cache_root: /work/main/data/synth_medium/cache
  rasterizer:
    _target_: home_lab.raster.rasterizer.Rasterizer
    size_px: 112
    resolution_m: 1.0
    num_history: 10
    history_stride: 2
    channel_dropout_p: 0.1
    agent_length_m: 4.5
    agent_width_m: 2.0
    min_motion_m: 0.1
    boundary_thickness_px: 1
    centerline_thickness_px: 1
    hue_bins: 64
    subpixel_bits: 4
  sample_options:
    _target_: home_lab.data.preprocess.SampleOptions
    max_agents: 32
    map_radius_m: 80.0
    neighbour_radius_m: 100.0
  max_agents: 32
  batch_size: 32
  num_workers: 2
  augmentation:
    _target_: home_lab.data.dataset.Augmentation
    rotation_p: 0.5
    max_rotation_rad: 0.7853981633974483
  preprocess_workers: 2
  shard_size: 1000
  max_train_samples: null
  fill_epoch: false
  on_error: raise
raster:
  _target_: home_lab.raster.rasterizer.Rasterizer
  size_px: 112
  resolution_m: 1.0
  num_history: 10
  history_stride: 2
  channel_dropout_p: 0.1
  agent_length_m: 4.5
  agent_width_m: 2.0
  min_motion_m: 0.1
  boundary_thickness_px: 1
  centerline_thickness_px: 1
  hue_bins: 64
  subpixel_bits: 4
model:
  _target_: home_lab.lit_module.HomeLitModule
  _convert_: all
  net:
    _target_: home_lab.models.baseline.ConstantVelocityForecaster
    future_steps: 30
    step_s: 0.1
    velocity_window_steps: 5
    speed_factors:
    - 1.0
  val_ks:
  - 1
  - 6
backbone:
  _target_: home_lab.models.backbone.PaperCNN
  _partial_: true
  channels:
  - 64
  - 128
  - 256
  - 512
  convs_per_stage:
  - 2
  - 2
  - 2
  - 2
  coord: true
  width_mult: 0.25
head:
  _target_: home_lab.models.heads.HeatmapHead
  _partial_: true
  decoder_channels:
  - 256
  - 128
  - 64
  - 32
  coord: true
  prior_prob: 1.0e-06
  width_mult: 0.25
  sigma_m: 2.0
sampler:
  _target_: home_lab.samplers.samplers.MRSampler
  k: 6
  resolution_m: 1.0
  radius_m: 1.8
  sample_resolution_m: 0.25
schedule:
  scheduler:
    _target_: torch.optim.lr_scheduler.OneCycleLR
    _partial_: true
    max_lr: 0.001
    pct_start: 0.05
    anneal_strategy: cos
    div_factor: 10.0
    final_div_factor: 100.0
    cycle_momentum: false
  interval: step
trainer:
  _target_: lightning.Trainer
  accelerator: cpu
  devices: 1
  precision: 32-true
  max_epochs: 8
  log_every_n_steps: 10
  num_sanity_val_steps: 0
  gradient_clip_val: null
  deterministic: false
  default_root_dir: /work/main/multirun/reproduce/medium8-scaling-heatmap/constant_velocity
logger:
  csv:
    _target_: home_lab.loggers.AppendingCSVLogger
    save_dir: /work/main/multirun/reproduce/medium8-scaling-heatmap/constant_velocity
    name: logs
    version: ''
callbacks:
  checkpoint:
    _target_: lightning.pytorch.callbacks.ModelCheckpoint
    dirpath: /work/main/multirun/reproduce/medium8-scaling-heatmap/constant_velocity/checkpoints
    filename: epoch{epoch:02d}-mr6{val/MR_6:.4f}
    auto_insert_metric_name: false
    monitor: val/MR_6
    mode: min
    save_top_k: 1
    save_last: true
    enable_version_counter: false
  periodic_checkpoint:
    _target_: home_lab.callbacks.StepCheckpoint
    dirpath: /work/main/multirun/reproduce/medium8-scaling-heatmap/constant_velocity/checkpoints
    every_n_train_steps: 250
    save_top_k: 0
    save_last: true
    enable_version_counter: false
  lr_monitor:
    _target_: lightning.pytorch.callbacks.LearningRateMonitor
    logging_interval: epoch
  nan_guard:
    _target_: home_lab.callbacks.NanGuard
preset:
  name: medium
  world:
    n_train: 32000
    n_val: 2000
    n_test: 2000
    seed: 0
    oracle_rollouts: 256
  width_mult: 0.25
  batch_size: 32
  num_workers: 2
  max_epochs: 8
  lr_milestones:
  - 4
  - 6
  checkpoint_every_n_steps: 250

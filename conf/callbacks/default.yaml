# Best checkpoint by validation MR_6 (lower is better), plus the last one for resuming.
checkpoint:
  _target_: lightning.pytorch.callbacks.ModelCheckpoint
  dirpath: ${run_dir}/checkpoints
  filename: "epoch{epoch:02d}-mr6{val/MR_6:.4f}"
  auto_insert_metric_name: false
  monitor: val/MR_6
  mode: min
  save_top_k: 1
  save_last: true
lr_monitor:
  _target_: lightning.pytorch.callbacks.LearningRateMonitor
  logging_interval: epoch
nan_guard:
  _target_: home_lab.callbacks.NanGuard

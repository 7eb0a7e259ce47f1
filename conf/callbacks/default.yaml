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
  enable_version_counter: false   # one last.ckpt, whichever callback wrote it last
# last.ckpt every preset.checkpoint_every_n_steps training steps too, so that a run killed
# mid-epoch resumes from minutes ago (ckpt_path=<run>/checkpoints/last.ckpt), not from the
# last epoch's end; never on an epoch's last batch, before its validation (a run stopped there
# resumes from the step before and validates that epoch). Disabled where the preset sets null.
periodic_checkpoint:
  _target_: home_lab.callbacks.StepCheckpoint
  dirpath: ${run_dir}/checkpoints
  every_n_train_steps: ${preset.checkpoint_every_n_steps}
  save_top_k: 0
  save_last: true
  enable_version_counter: false
lr_monitor:
  _target_: lightning.pytorch.callbacks.LearningRateMonitor
  logging_interval: epoch
nan_guard:
  _target_: home_lab.callbacks.NanGuard

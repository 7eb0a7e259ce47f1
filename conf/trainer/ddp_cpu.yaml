# DDP with 2 CPU processes on the gloo backend (what the tests run; no GPU needed).
_target_: lightning.Trainer
accelerator: cpu
devices: 2
strategy: ddp
sync_batchnorm: false       # torch.nn.SyncBatchNorm runs on GPUs only (trainer=ddp syncs)
precision: 32-true
max_epochs: ${preset.max_epochs}
log_every_n_steps: 10
num_sanity_val_steps: 0
default_root_dir: ${run_dir}

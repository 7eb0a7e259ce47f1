# One GPU, bf16 autocast. Add channels_last=true for channels-last memory format (faster convs).
_target_: lightning.Trainer
accelerator: gpu
devices: 1
precision: bf16-mixed
benchmark: true
max_epochs: ${preset.max_epochs}
log_every_n_steps: 50
num_sanity_val_steps: 0
default_root_dir: ${run_dir}

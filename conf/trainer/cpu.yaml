# Single-process CPU training (the default; the demo and tests use it).
_target_: lightning.Trainer
accelerator: cpu
devices: 1
precision: ${cpu_precision:}   # bf16-mixed where the CPU has bf16 units (AMX, AVX-512 BF16), else 32-true
max_epochs: ${preset.max_epochs}
log_every_n_steps: 10
num_sanity_val_steps: 0
gradient_clip_val: null
deterministic: false
default_root_dir: ${run_dir}

# Multi-GPU / multi-node DDP (NCCL). On SLURM, Lightning reads the node and task layout from
# the environment: srun python -m home_lab.train trainer=ddp trainer.num_nodes=N ...
_target_: lightning.Trainer
accelerator: gpu
devices: -1
num_nodes: 1
strategy: ddp
sync_batchnorm: true
precision: bf16-mixed
benchmark: true
max_epochs: ${preset.max_epochs}
log_every_n_steps: 50
num_sanity_val_steps: 0
use_distributed_sampler: true
default_root_dir: ${run_dir}

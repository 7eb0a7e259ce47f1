# @package _global_
# The trajectory-completion stage (trained separately, on ground-truth endpoints); its best
# checkpoint is kept by val/minADE_1 (it has no MR_6). Composes with any preset and dataset:
#   python -m home_lab.train experiment=completion [preset=medium] [data=argoverse2 ...]
# then: python -m home_lab.evaluate ckpt_path=... completion_ckpt=<this run>/checkpoints/last.ckpt
defaults:
  - override /model: completion
task_name: completion
callbacks:
  checkpoint:
    monitor: val/minADE_1
    filename: "epoch{epoch:02d}-ade{val/minADE_1:.4f}"

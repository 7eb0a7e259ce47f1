# @package _global_
# The trajectory-completion stage (trained separately, on ground-truth endpoints); its best
# checkpoint is kept by val/FDE (it has no MR):
#   python -m home_lab.train experiment=completion
# then: python -m home_lab.evaluate ckpt_path=... completion_ckpt=<this run>/checkpoints/last.ckpt
defaults:
  - override /model: completion
task_name: completion
callbacks:
  checkpoint:
    monitor: val/FDE
    filename: "epoch{epoch:02d}-fde{val/FDE:.4f}"

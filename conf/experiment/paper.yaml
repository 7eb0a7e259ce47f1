# @package _global_
# The paper's model and recipe: 45 x 224 x 224 input at 0.5 m/px, (512, 14, 14) encoding,
# 288 x 288 heatmap; Adam lr 1e-3 halved at epochs 3, 6, 9, 13; 16 epochs; batch 32.
#   python -m home_lab.train experiment=paper data=argoverse1 data.root=/data/av1 trainer=gpu
defaults:
  - override /raster: paper
  - override /model: home
task_name: paper
datamodule:
  batch_size: 32
  num_workers: 8
trainer:
  max_epochs: 16
module:
  optimizer:
    lr: 1.0e-3
  scheduler:
    milestones: [3, 6, 9, 13]
    gamma: 0.5

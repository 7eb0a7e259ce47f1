# The paper's learning-rate schedule: Adam's rate halves after each epoch preset.lr_milestones
# names (paper preset: 3, 6, 9, 13 of 16), stepped once an epoch.
scheduler:
  _target_: torch.optim.lr_scheduler.MultiStepLR
  _partial_: true
  milestones: ${preset.lr_milestones}
  gamma: 0.5
interval: epoch

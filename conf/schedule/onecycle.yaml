# A short-budget schedule (the medium preset's): the rate rises along a half cosine from 1e-4
# to the paper's peak 1e-3 over the first 5% of the run's optimiser steps, then falls along a
# half cosine to 1e-6 at the last step. Stepped every optimiser step; the module passes
# total_steps (the trainer's estimate of the run's steps, so a smaller training set or
# max_steps shortens the cycle with it).
#   python -m home_lab.train schedule=onecycle
scheduler:
  _target_: torch.optim.lr_scheduler.OneCycleLR
  _partial_: true
  max_lr: 1.0e-3
  pct_start: 0.05
  anneal_strategy: cos
  div_factor: 10.0           # start: max_lr / 10
  final_div_factor: 100.0    # end: start / 100
  cycle_momentum: false      # Adam's betas stay the paper's
interval: step

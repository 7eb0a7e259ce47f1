# @package _global_
# Medium scale: a synthetic world large enough for the paper's claims to be decided beyond
# noise (32,000 training sequences; 2,000 val and 2,000 test sequences with the oracle), the
# CPU-sized network for 4 epochs (4,000 steps; schedule=onecycle: the rate warms up to 1e-3 in
# 200 steps and anneals along a cosine to 1e-6 at the last one), so that the image heatmap and
# the regression of one seed train side by side in about two hours on 2 CPU cores (a seed is
# one piece of the reproduction: sweeps/README.md):
#   make reproduce SCALE=medium
# An earlier 16-epoch schedule ([6, 10, 13]; 14 h a seed) gave seed 0's image heatmap test
# MR_6 2.4% / minFDE_6 1.01 m (README.md); its run folders were lost with their machine.
defaults:
  - override /raster: cpu
  - override /schedule: onecycle
preset:
  name: medium
  world: {n_train: 32000, n_val: 2000, n_test: 2000, seed: 0, oracle_rollouts: 256}
  width_mult: 0.25
  batch_size: 32
  num_workers: 2
  max_epochs: 4
  lr_milestones: [2, 3]            # schedule=step's halvings
  checkpoint_every_n_steps: 250    # about 3 minutes on 2 cores (an epoch: 14 min)

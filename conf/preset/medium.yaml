# @package _global_
# Medium scale: a synthetic world large enough for the paper's claims to be decided beyond
# noise (32,000 training sequences; 2,000 val and 2,000 test sequences with the oracle), the
# CPU-sized network for 8 epochs (8,000 steps; schedule=onecycle: the rate warms up to 1e-3 in
# 200 steps and anneals along a cosine to 1e-6 at the last one), long enough that the val
# curve flattens: the image heatmap's last epoch moved val MR_6 -0.5 points (2 SE 1.1), where
# at 4 epochs it moved -3.6 (2 SE 2.8) and test MR_6 was 5.7% against 8 epochs' 2.5%
# (seed 0; reports/medium-8epochs). The image heatmap trains in about 77 minutes alone on a
# 2-core Zen 5 in fp32 (a seed is one piece of the reproduction: sweeps/README.md):
#   make reproduce SCALE=medium
# reports/medium is the reproduction at the earlier 4 epochs (preset.max_epochs=4); an
# earlier 16-epoch schedule ([6, 10, 13]; 14 h a seed) gave seed 0's image heatmap test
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
  max_epochs: 8
  lr_milestones: [4, 6]            # schedule=step's halvings (half and three quarters in)
  checkpoint_every_n_steps: 250    # about 2-3 minutes on 2 cores (an epoch: 10-14 min)

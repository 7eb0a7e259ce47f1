# Table II ablation: global pool -> linear -> (bottleneck_channels, S, S) image -> same decoder.
_target_: home_lab.models.heads.ScalarBottleneckHead
_partial_: true
bottleneck_channels: 32
decoder_channels: [256, 128, 64, 32]
coord: true
prior_prob: 0.01
width_mult: ${preset.width_mult}
sigma_m: 2.0               # training target: Gaussian of 2 m (the paper: 4 px at 0.5 m/px)

# Image bottleneck + heatmap decoder (the paper's model). HomeModel calls this partial with
# (in_channels, encoding_size).
_target_: home_lab.models.heads.HeatmapHead
_partial_: true
decoder_channels: [256, 128, 64, 32]
coord: true
prior_prob: 0.01
width_mult: ${preset.width_mult}
sigma_m: 2.0               # training target: Gaussian of 2 m (the paper: 4 px at 0.5 m/px)

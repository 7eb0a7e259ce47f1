# Residual CoordConv encoder with the same output shape as paper_cnn (backbone ablation).
_target_: home_lab.models.backbone.ResidualCoordNet
_partial_: true  # HomeModel calls it with in_channels
channels: [64, 128, 256, 512]
blocks_per_stage: [1, 1, 1, 1]
stem_channels: 32
coord: true
width_mult: ${preset.width_mult}

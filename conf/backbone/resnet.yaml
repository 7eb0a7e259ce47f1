# Residual CoordConv encoder with the same output shape as paper_cnn (backbone ablation).
_target_: home_lab.models.backbone.ResidualCoordNet
in_channels: 45
channels: [64, 128, 256, 512]
blocks_per_stage: [1, 1, 1, 1]
stem_channels: 32
coord: true
width_mult: ${oc.select:model.width_mult,1.0}

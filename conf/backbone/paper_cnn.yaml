# The paper's raster encoder: stages of CoordConv 3x3 + BatchNorm + ReLU, each ended by a
# 2x2 max-pool; (45, 224, 224) -> (512, 14, 14) with these sizes.
_target_: home_lab.models.backbone.PaperCNN
_partial_: true  # HomeModel calls it with in_channels
channels: [64, 128, 256, 512]
convs_per_stage: [2, 2, 2, 2]
coord: true
# one width knob for the whole network (preset.width_mult; 1.0 = paper sizes)
width_mult: ${preset.width_mult}

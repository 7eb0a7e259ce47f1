# The HOME network at the paper's sizes; the raster encoder and the output head come from the
# `backbone` and `head` groups. CPU preset: model.width_mult=0.25 model.input_size=112
# model.range_layers=1 (112 px at 1 m/px -> 7 x 7 -> 9 x 9 -> 144 px at 1 m/px, +-72 m).
_target_: home_lab.models.home.HomeModel
backbone: ${backbone}
head: ${head}
input_size: 224
range_layers: 2
range_channels: 512
use_history: true
use_attention: true
history_conv_channels: 64
history_dim: 128
gru_layers: 1
attention_dim: 128
attention_heads: 1
coord: true
width_mult: 1.0

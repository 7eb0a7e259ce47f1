# CPU preset of the HOME network (pair with raster=cpu): same code, a quarter of the channels.
# (25, 112, 112) at 1 m/px -> (128, 7, 7) -> one range-extension layer (9, 9) -> heatmap
# (1, 144, 144) at 1 m/px: +-72 m, the paper's output range and output/input ratio 288/224.
_target_: home_lab.models.home.HomeModel
backbone: ${backbone}
head: ${head}
in_channels: 25
input_size: 112
range_layers: 1
range_channels: 512
use_history: true
use_attention: true
history_conv_channels: 64
history_dim: 128
gru_layers: 1
attention_dim: 128
attention_heads: 1
coord: true
width_mult: 0.25

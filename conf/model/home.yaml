# The HOME network at the paper's sizes (pair with raster=paper); the raster encoder and the
# output head come from the `backbone` and `head` groups (both partials called by HomeModel).
# (45, 224, 224) -> (512, 14, 14) -> range extension (18, 18) -> heatmap (1, 288, 288).
_target_: home_lab.models.home.HomeModel
backbone: ${backbone}
head: ${head}
in_channels: 45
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

# The HOME network in its LightningModule. The raster encoder and the output head come from
# the `backbone` and `head` groups (partials HomeModel calls); sizes that must agree with the
# raster are interpolated from it, the network's width from the preset, and the heatmap's
# range in metres from the data set (its horizon): the range extension gets the fewest layers
# that cover it. For 3 s futures (+-72 m), paper preset: (45, 224, 224) -> (512, 14, 14) ->
# range extension (18, 18) -> (1, 288, 288); CPU presets: (25, 112, 112) at 1 m/px ->
# (128, 7, 7) -> (9, 9) -> (1, 144, 144): the same +-56 m input and +-72 m output.
_target_: home_lab.lit_module.HomeLitModule
_convert_: all              # plain lists in checkpoints (torch.load weights_only)
net:
  _target_: home_lab.models.home.HomeModel
  backbone: ${backbone}
  head: ${head}
  in_channels: ${raster_channels:${raster.num_history}}
  input_size: ${raster.size_px}
  resolution_m: ${raster.resolution_m}
  range_layers: null         # derived from output_range_m (HomeModel.range_layers_for)
  output_range_m: ${data.output_range_m}
  range_channels: 512
  use_history: true
  use_attention: true
  history_conv_channels: 64
  history_dim: 128
  gru_layers: 1
  attention_dim: 128
  attention_heads: 1
  coord: true
  width_mult: ${preset.width_mult}
sampler: ${sampler}         # validation endpoints of heatmap heads (called with k = max(val_ks))
val_ks: [1, 6]
channels_last: ${channels_last}
compile_net: ${compile}
optimizer:
  _target_: torch.optim.Adam
  _partial_: true
  lr: 1.0e-3
scheduler: ${schedule.scheduler}
scheduler_interval: ${schedule.interval}

# Table II ablation: global pool -> linear -> (bottleneck_channels, S, S) image -> same decoder.
_target_: home_lab.models.heads.ScalarBottleneckHead
_partial_: true
bottleneck_channels: 32
decoder_channels: [256, 128, 64, 32]
coord: true
prior_prob: 0.01
width_mult: ${oc.select:model.width_mult,1.0}

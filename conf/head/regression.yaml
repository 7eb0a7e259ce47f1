# Table II ablation: global pool -> MLP -> K endpoint modes + K mode logits
# (winner-takes-all L1 + softmax-over-negative-distances classification).
_target_: home_lab.models.heads.RegressionHead
_partial_: true
num_modes: 6
hidden_dims: [512, 256]
position_scale_m: 10.0
width_mult: ${preset.width_mult}
temperature_m: 1.0          # classification target softmax(-distance / temperature)
classification_weight: 1.0

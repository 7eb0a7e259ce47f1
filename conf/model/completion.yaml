# Trajectory completion MLP (its own training stage, on ground-truth endpoints):
# FC(history) -> 32, concat endpoint, FC -> 64, FC -> T_f x 2.
_target_: home_lab.models.completion.TrajectoryCompletion
history_steps: 20
future_steps: 30
history_dim: 32
hidden_dim: 64
position_scale_m: 10.0
pin_endpoint: false

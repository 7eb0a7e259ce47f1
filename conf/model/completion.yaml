# The trajectory-completion MLP in its LightningModule (its own training stage, on the
# ground-truth endpoints; experiment=completion keeps the best checkpoint by val/minADE_1):
# FC(history) -> 32, concat endpoint, FC -> 64, FC -> T_f x 2.
_target_: home_lab.lit_module.HomeLitModule
_convert_: all
net:
  _target_: home_lab.models.completion.TrajectoryCompletion
  history_steps: ${data.num_history}
  future_steps: ${data.num_future}
  history_dim: 32
  hidden_dim: 64
  position_scale_m: 10.0
  pin_endpoint: false
val_ks: [1]                 # one trajectory per sample, from its true endpoint
optimizer:
  _target_: torch.optim.Adam
  _partial_: true
  lr: 1.0e-3
scheduler: ${schedule.scheduler}
scheduler_interval: ${schedule.interval}

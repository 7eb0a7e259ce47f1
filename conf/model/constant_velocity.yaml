# The baseline forecaster (no parameters, nothing to train): extrapolates the target's last
# velocity over the data set's future.
_target_: home_lab.lit_module.HomeLitModule
_convert_: all
net:
  _target_: home_lab.models.baseline.ConstantVelocityForecaster
  future_steps: ${data.num_future}
  step_s: 0.1
  velocity_window_steps: 5
  speed_factors: [1.0]
val_ks: [1, 6]

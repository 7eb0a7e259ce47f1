# Baseline forecaster (no parameters): extrapolates the target's last velocity.
_target_: home_lab.models.baseline.ConstantVelocityForecaster
future_steps: 30
step_s: 0.1
velocity_window_steps: 5
speed_factors: [1.0]

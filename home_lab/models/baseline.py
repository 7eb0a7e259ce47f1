"""Constant-velocity forecaster: the baseline every learned model should beat.

The target's velocity is its displacement between the last valid observed step and the earliest
valid step of the last ``velocity_window_steps`` steps, divided by their time difference (the
history's time channel). Future positions are ``v * t`` for ``t = step_s, 2 step_s, ...``
(the target frame has the last observed position at the origin). Each of the K modes scales
the speed by one of ``speed_factors``; modes are equally probable.
"""

from __future__ import annotations

from collections.abc import Sequence

import torch
from torch import nn

from home_lab.geometry import Grid
from home_lab.models.forecasts import ForecastQuery, Forecasts, LabelForecast
from home_lab.types import Batch


class ConstantVelocityForecaster(nn.Module):
    """history (B, A, T_h, 4) -> trajectories (B, K, T_f, 2) metres, probabilities (B, K).

    Args:
        future_steps: T_f steps to forecast.
        step_s: time between future steps, seconds (0.1 s at 10 Hz).
        velocity_window_steps: how many observed steps back the velocity is measured over.
        speed_factors: one mode per factor (``(1.0,)`` = the plain constant-velocity model).
    """

    kind = "constant_velocity"
    heatmap_grid: Grid | None = None

    def __init__(
        self,
        future_steps: int = 30,
        step_s: float = 0.1,
        velocity_window_steps: int = 5,
        speed_factors: Sequence[float] = (1.0,),
    ) -> None:
        super().__init__()
        if velocity_window_steps < 1:
            raise ValueError(f"velocity_window_steps must be >= 1, got {velocity_window_steps}")
        if len(speed_factors) == 0:
            raise ValueError("speed_factors must list at least one factor")
        self.future_steps = future_steps
        self.step_s = step_s
        self.window = velocity_window_steps
        self.factors: torch.Tensor
        self.register_buffer("factors", torch.tensor(list(speed_factors), dtype=torch.float32))

    def velocity(self, target_history: torch.Tensor) -> torch.Tensor:
        """(B, T_h, 4) target history -> (B, 2) velocity, m/s (zero with < 2 valid steps)."""
        B, T, _ = target_history.shape
        valid = target_history[..., 2] < 0.5  # padding flag is 1.0 where missing
        steps = torch.arange(T, device=target_history.device)
        last = torch.where(valid, steps, -1).amax(dim=1)  # (B,)
        in_window = valid & (steps[None] >= (last[:, None] - self.window))
        first = torch.where(in_window, steps, T).amin(dim=1).clamp(max=T - 1)
        rows = torch.arange(B, device=target_history.device)
        last_c = last.clamp(min=0)
        p_last, p_first = target_history[rows, last_c, :2], target_history[rows, first, :2]
        dt = target_history[rows, last_c, 3] - target_history[rows, first, 3]
        ok = (last > first) & (dt > 0)
        v = (p_last - p_first) / dt.clamp(min=1e-6)[:, None]
        return torch.where(ok[:, None], v, torch.zeros_like(v))

    def forward(
        self, history: torch.Tensor, agent_mask: torch.Tensor | None = None
    ) -> tuple[torch.Tensor, torch.Tensor]:
        """Forecast the target.

        Args:
            history: (B, A, T_h, 4) (or (B, T_h, 4) for the target alone).
            agent_mask: (B, A), unused (the baseline ignores other agents).

        Returns:
            trajectories: (B, K, T_f, 2) metres in the target frame.
            probabilities: (B, K), uniform.
        """
        target = history[:, 0] if history.dim() == 4 else history
        v = self.velocity(target.float())  # (B, 2)
        t = torch.arange(1, self.future_steps + 1, device=v.device, dtype=v.dtype) * self.step_s
        factors = self.factors.to(v)
        traj = factors[None, :, None, None] * v[:, None, None, :] * t[None, None, :, None]
        K = factors.numel()
        probs = torch.full((v.shape[0], K), 1.0 / K, device=v.device, dtype=v.dtype)
        return traj, probs

    def loss(self, batch: Batch) -> None:
        """Nothing to train."""
        return None

    def forecasts(self, batch: Batch, query: ForecastQuery) -> Forecasts:
        """Its trajectories, one per speed factor, uniform probabilities."""
        traj, prob = self(batch.history, batch.agent_mask)
        ends = traj[:, :, -1]
        return Forecasts({"constant_velocity": LabelForecast(ends, prob, ends, prob, traj)})

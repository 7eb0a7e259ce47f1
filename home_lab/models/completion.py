"""Trajectory completion: the paper's MLP from (target history, endpoint) to a full trajectory.

    FC(history) -> 32 features; concat endpoint (x, y); FC -> 64; FC -> T_f x 2 positions.

Trained on its own (ground-truth endpoints); at evaluation it is fed the sampled endpoints, one
trajectory per endpoint. The paper gives the layer sizes, not the activations: ReLU after each
hidden layer. Positions enter and leave in units of ``position_scale_m`` metres.
"""

from __future__ import annotations

import torch
from torch import nn

from home_lab.geometry import Grid
from home_lab.losses import completion_loss
from home_lab.models.forecasts import ForecastQuery, Forecasts, LabelForecast
from home_lab.models.history import HISTORY_FEATURES
from home_lab.types import Batch


class TrajectoryCompletion(nn.Module):
    """history (B, T_h, 4) + endpoints (B, K, 2) -> trajectories (B, K, T_f, 2), metres.

    Args:
        history_steps: T_h observed steps (20 for Argoverse 1).
        future_steps: T_f future steps (30 for Argoverse 1).
        history_dim: size of the history feature (32 in the paper).
        hidden_dim: size of the joint hidden layer (64 in the paper).
        position_scale_m: positions are divided by this on input and multiplied on output.
        pin_endpoint: replace the last predicted position by the given endpoint.

    As a model kind (``completion``) it trains and validates on the ground-truth endpoints:
    its loss is the ADE of the completed true future, its forecast one trajectory per sample.
    """

    kind = "completion"
    heatmap_grid: Grid | None = None

    def __init__(
        self,
        history_steps: int = 20,
        future_steps: int = 30,
        history_dim: int = 32,
        hidden_dim: int = 64,
        position_scale_m: float = 10.0,
        pin_endpoint: bool = False,
    ) -> None:
        super().__init__()
        if history_steps < 1 or future_steps < 1:
            raise ValueError(
                f"history_steps and future_steps must be >= 1, got {history_steps}, {future_steps}"
            )
        self.history_steps = history_steps
        self.future_steps = future_steps
        self.position_scale_m = position_scale_m
        self.pin_endpoint = pin_endpoint
        self.history_fc = nn.Sequential(
            nn.Linear(history_steps * HISTORY_FEATURES, history_dim), nn.ReLU(inplace=True)
        )
        self.hidden = nn.Sequential(nn.Linear(history_dim + 2, hidden_dim), nn.ReLU(inplace=True))
        self.out = nn.Linear(hidden_dim, future_steps * 2)

    def forward(self, history: torch.Tensor, endpoints: torch.Tensor) -> torch.Tensor:
        """Complete one trajectory per endpoint.

        Args:
            history: (B, T_h, 4) target history: x, y (m), padding flag, time (s).
            endpoints: (B, K, 2) endpoints in metres (K = 1 when training on the ground truth).

        Returns:
            (B, K, T_f, 2) trajectories in metres, target frame.
        """
        B, T, F = history.shape
        if self.history_steps != T or HISTORY_FEATURES != F:
            raise ValueError(
                f"history is (B, {T}, {F}); the completion MLP was built for "
                f"(B, {self.history_steps}, {HISTORY_FEATURES}) (set history_steps)"
            )
        K = endpoints.shape[1]
        s = self.position_scale_m
        scale = history.new_tensor([s, s, 1.0, 1.0])
        h = self.history_fc((history / scale).reshape(B, -1))  # (B, history_dim)
        joint = torch.cat([h[:, None].expand(B, K, h.shape[-1]), endpoints / s], dim=-1)
        traj = self.out(self.hidden(joint)).view(B, K, self.future_steps, 2) * s
        if self.pin_endpoint:
            traj = torch.cat([traj[:, :, :-1], endpoints[:, :, None]], dim=2)
        return traj

    def loss(self, batch: Batch) -> tuple[torch.Tensor, dict[str, torch.Tensor]]:
        """ADE of the completion of each known true endpoint."""
        traj = self(batch.history[:, 0], batch.future[:, -1:])[:, 0]  # (B, T_f, 2)
        valid = batch.future_valid.bool() & batch.labelled[:, None]
        loss = completion_loss(traj, batch.future, valid)
        return loss, {"completion": loss}

    def forecasts(self, batch: Batch, query: ForecastQuery) -> Forecasts:
        """One trajectory per sample, completed from its true endpoint (label ``completion``)."""
        traj = self(batch.history[:, 0], batch.future[:, -1:])  # (B, 1, T_f, 2)
        ends = traj[:, :, -1]
        prob = torch.ones(ends.shape[:2], device=ends.device)
        return Forecasts({"completion": LabelForecast(ends, prob, ends, prob, traj)})

"""Trajectory completion MLP and the constant-velocity baseline."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from home_lab.models.baseline import ConstantVelocityForecaster
from home_lab.models.completion import TrajectoryCompletion


def _straight_history(speed: np.ndarray, steps: int = 20, dt: float = 0.1) -> torch.Tensor:
    """(B, 1, T_h, 4): constant velocity ``speed`` (B, 2) m/s, last point at the origin."""
    t = np.arange(-(steps - 1), 1) * dt
    xy = speed[:, None, :] * t[None, :, None]
    h = np.concatenate(
        [xy, np.zeros_like(xy[..., :1]), np.broadcast_to(t, xy.shape[:2])[..., None]], -1
    )
    return torch.tensor(h[:, None], dtype=torch.float32)


def test_completion_shapes_and_gradients() -> None:
    mlp = TrajectoryCompletion(history_steps=20, future_steps=30)
    hist = torch.randn(4, 20, 4)
    out = mlp(hist, torch.randn(4, 6, 2) * 20)
    assert out.shape == (4, 6, 30, 2) and torch.isfinite(out).all()
    out.square().mean().backward()
    assert all(p.grad is not None for p in mlp.parameters())
    n_fc = [m.out_features for m in mlp.modules() if isinstance(m, torch.nn.Linear)]
    assert n_fc == [32, 64, 60]  # the paper's sizes


def test_completion_pins_endpoint_and_checks_history() -> None:
    mlp = TrajectoryCompletion(history_steps=5, future_steps=7, pin_endpoint=True)
    ends = torch.randn(2, 3, 2)
    out = mlp(torch.randn(2, 5, 4), ends)
    torch.testing.assert_close(out[:, :, -1], ends)
    with pytest.raises(ValueError, match="history_steps"):
        mlp(torch.randn(2, 6, 4), ends)


def test_completion_learns_straight_lines() -> None:
    torch.manual_seed(0)
    mlp = TrajectoryCompletion(history_steps=20, future_steps=30)
    opt = torch.optim.Adam(mlp.parameters(), lr=3e-3)
    speed = np.random.default_rng(0).uniform(-15, 15, (64, 2))
    hist = _straight_history(speed)[:, 0]
    future = torch.tensor(speed[:, None] * (np.arange(1, 31) * 0.1)[None, :, None]).float()
    first = None
    for _ in range(150):
        pred = mlp(hist, future[:, -1:])[:, 0]
        loss = (pred - future).norm(dim=-1).mean()
        first = first if first is not None else loss.item()
        opt.zero_grad()
        loss.backward()
        opt.step()
    assert loss.item() < 0.2 * first


def test_constant_velocity_is_exact_on_straight_lines() -> None:
    speed = np.array([[10.0, 0.0], [3.0, -4.0], [0.0, 0.0]])
    cv = ConstantVelocityForecaster(future_steps=30, step_s=0.1, speed_factors=(1.0, 0.5))
    traj, prob = cv(_straight_history(speed))
    expected = speed[:, None, :] * (np.arange(1, 31) * 0.1)[None, :, None]
    np.testing.assert_allclose(traj[:, 0].numpy(), expected, atol=1e-4)
    np.testing.assert_allclose(traj[:, 1].numpy(), 0.5 * expected, atol=1e-4)
    np.testing.assert_allclose(prob.numpy(), 0.5)


def test_constant_velocity_with_missing_steps() -> None:
    hist = _straight_history(np.array([[8.0, 2.0], [5.0, 0.0]]))
    hist[0, 0, -3:-1, 2] = 1.0  # two missing steps just before the last: still measurable
    hist[0, 0, -3:-1, :2] = 0.0
    hist[1, 0, :-1, 2] = 1.0  # only one valid step: no velocity
    v = ConstantVelocityForecaster().velocity(hist[:, 0])
    np.testing.assert_allclose(v.numpy(), [[8.0, 2.0], [0.0, 0.0]], atol=1e-4)

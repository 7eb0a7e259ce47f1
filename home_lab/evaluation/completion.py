"""Endpoints -> full trajectories: the trained completion MLP or a kinematic fallback.

Without a trained :class:`~home_lab.models.completion.TrajectoryCompletion` checkpoint the
evaluator uses one of two parameter-free methods, both exact at the endpoint:

* ``constant_acceleration`` (default fallback): the one constant-acceleration motion that
  starts at the last observed position with the last observed velocity and reaches the
  endpoint after T = T_f steps: p(t) = p0 + v0 t + a t^2 / 2, a = 2 (p_end - p0 - v0 T) / T^2.
* ``linear``: constant speed along the straight line from the last observed position to
  the endpoint, p(t) = p0 + (t / T) (p_end - p0).

``metrics.json`` records which one was used (``completion``: ``mlp`` or the fallback name).
With ``pin_endpoint`` (the evaluation default) the MLP's last position is replaced by the
sampled endpoint, so FDE and MR measure the sampler's endpoints and only the path before
the last step comes from the completion model (``completion_pinned`` in metrics.json).
"""

from __future__ import annotations

from typing import Final, Literal

import torch

from home_lab.models.completion import TrajectoryCompletion

Fallback = Literal["constant_acceleration", "linear"]
FALLBACKS: Final = ("constant_acceleration", "linear")


def last_state(history: torch.Tensor, step_s: float) -> tuple[torch.Tensor, torch.Tensor]:
    """Last observed position (B, 2) m and velocity (B, 2) m/s of the target.

    Args:
        history: (B, T_h, 4) target history: x, y (m), padding flag (1 = missing), time (s).
        step_s: time between steps (s), used where the time channel cannot be trusted.

    The velocity is the difference of the last two steps over their time difference; it is
    zero where either step is missing.
    """
    p0 = history[:, -1, :2]
    if history.shape[1] < 2:
        return p0, torch.zeros_like(p0)
    ok = (history[:, -1, 2] < 0.5) & (history[:, -2, 2] < 0.5)
    dt = history[:, -1, 3] - history[:, -2, 3]
    dt = torch.where(dt > 1e-6, dt, torch.full_like(dt, step_s))
    v0 = (p0 - history[:, -2, :2]) / dt[:, None]
    return p0, torch.where(ok[:, None], v0, torch.zeros_like(v0))


def kinematic_completion(
    history: torch.Tensor,
    endpoints: torch.Tensor,
    future_steps: int,
    step_s: float = 0.1,
    method: Fallback = "constant_acceleration",
) -> torch.Tensor:
    """Parameter-free trajectories through each endpoint.

    Args:
        history: (B, T_h, 4) target history (see :func:`last_state`).
        endpoints: (B, K, 2) endpoints, metres (target frame).
        future_steps: T_f.
        step_s: time between future steps (s); 0.1 on Argoverse.
        method: ``constant_acceleration`` or ``linear``.

    Returns:
        (B, K, T_f, 2) trajectories in metres whose last step is the endpoint.
    """
    if method not in FALLBACKS:
        raise ValueError(f"completion fallback must be one of {FALLBACKS}, got {method!r}")
    if future_steps < 1:
        raise ValueError(f"kinematic_completion: future_steps must be >= 1, got {future_steps}")
    p0, v0 = last_state(history.to(endpoints.dtype), step_s)
    t = torch.arange(1, future_steps + 1, dtype=endpoints.dtype, device=endpoints.device) * step_s
    total = t[-1]
    p0, v0 = p0[:, None, None], v0[:, None, None]  # (B, 1, 1, 2)
    end = endpoints[:, :, None]  # (B, K, 1, 2)
    tt = t[None, None, :, None]
    if method == "linear":
        return p0 + (tt / total) * (end - p0)
    acc = 2.0 * (end - p0 - v0 * total) / total**2
    return p0 + v0 * tt + 0.5 * acc * tt**2


class Completion:
    """Completes endpoints with the MLP when given one, else with a kinematic fallback.

    Args:
        model: a trained completion MLP, or None.
        future_steps: T_f (used by the fallback).
        step_s: time between future steps (s).
        fallback: the fallback method (see the module docstring).
        pin_endpoint: make the MLP's trajectories end exactly on their endpoints.
    """

    def __init__(
        self,
        model: TrajectoryCompletion | None,
        future_steps: int,
        step_s: float = 0.1,
        fallback: Fallback = "constant_acceleration",
        pin_endpoint: bool = True,
    ) -> None:
        if fallback not in FALLBACKS:
            raise ValueError(f"completion fallback must be one of {FALLBACKS}, got {fallback!r}")
        self.model, self.future_steps, self.step_s, self.fallback = (
            model,
            future_steps,
            step_s,
            fallback,
        )
        self.pin_endpoint = pin_endpoint

    @property
    def name(self) -> str:
        """``mlp`` or the fallback's name (recorded in metrics.json)."""
        return "mlp" if self.model is not None else self.fallback

    @torch.no_grad()
    def __call__(self, history: torch.Tensor, endpoints: torch.Tensor) -> torch.Tensor:
        """(B, T_h, 4) target history, (B, K, 2) endpoints -> (B, K, T_f, 2) metres."""
        if self.model is not None:
            traj = self.model(history.float(), endpoints.float())
            if self.pin_endpoint:
                traj = torch.cat([traj[:, :, :-1], endpoints[:, :, None].to(traj.dtype)], dim=2)
            return traj
        return kinematic_completion(
            history, endpoints.float(), self.future_steps, self.step_s, self.fallback
        )

"""Training losses: the paper's pixel-wise focal loss, the regression losses, completion loss.

Heatmap (paper, eq. 1), averaged over the P pixels of each heatmap::

    L = -(1/P) sum_p (Y_p - Yhat_p)^2 f(Y_p, Yhat_p)
    f = log(Yhat_p)                    where Y_p = 1
        (1 - Y_p)^4 log(1 - Yhat_p)    elsewhere

with Y a Gaussian of sigma = 2 m (the paper's 4 px at 0.5 m/px; peak 1) at the ground-truth
endpoint. It is evaluated from the logits z (``log Yhat = logsigmoid(z)``,
``log(1 - Yhat) = logsigmoid(-z)``) so that saturated outputs give finite losses and gradients.
"""

from __future__ import annotations

import torch
import torch.nn.functional as F

from home_lab.geometry import Grid


def _weighted_mean(per_sample: torch.Tensor, weight: torch.Tensor | None) -> torch.Tensor:
    """Mean of (B,) values, weighted by (B,) weights (e.g. has_future); 0 if all weights are 0."""
    if weight is None:
        return per_sample.mean()
    w = weight.to(per_sample.dtype)
    return (per_sample * w).sum() / w.sum().clamp(min=1.0)


def gaussian_target(endpoints_m: torch.Tensor, grid: Grid, sigma_m: float = 2.0) -> torch.Tensor:
    """Heatmap targets: a Gaussian of ``sigma_m`` metres at each endpoint, peak exactly 1.

    The Gaussian is centred on the centre of the pixel that contains the endpoint (as
    ``Grid.pixel_index``), so that pixel holds exactly 1 and is the loss's positive pixel.

    Args:
        endpoints_m: (B, 2) ground-truth final positions, metres in the target frame.
        grid: the heatmap's grid (``PAPER_OUTPUT_GRID`` in the paper preset).
        sigma_m: standard deviation in metres (the paper's 4 px at 0.5 m/px: 2 m); in
            pixels it is ``sigma_m / grid.resolution_m``.

    Returns:
        (B, H, W) float32 target with H = W = ``grid.size_px``.
    """
    if sigma_m <= 0:
        raise ValueError(f"sigma_m must be positive, got {sigma_m}")
    sigma_px = sigma_m / grid.resolution_m
    centre = torch.floor(grid.to_pixels_t(endpoints_m.double()) + 0.5)  # (B, 2) (col, row)
    idx = torch.arange(grid.size_px, device=endpoints_m.device, dtype=torch.float64)
    dc = (idx[None, :] - centre[:, 0:1]) ** 2  # (B, W)
    dr = (idx[None, :] - centre[:, 1:2]) ** 2  # (B, H)
    d2 = dr[:, :, None] + dc[:, None, :]  # (B, H, W)
    return torch.exp(-d2 / (2.0 * sigma_px**2)).float()


def focal_loss(
    logits: torch.Tensor, target: torch.Tensor, weight: torch.Tensor | None = None
) -> torch.Tensor:
    """The paper's pixel-wise focal loss, from logits.

    Args:
        logits: (B, 1, H, W) or (B, H, W) heatmap logits (pre-sigmoid).
        target: (B, H, W) Gaussian targets in [0, 1] (1 at the positive pixel).
        weight: (B,) optional sample weights (e.g. ``has_future``); weighted mean over B.

    Returns:
        Scalar loss: the per-heatmap mean over the P pixels, averaged over the batch.
    """
    z = logits.float().reshape(target.shape)
    y = target.float()
    p = torch.sigmoid(z)
    log_p = F.logsigmoid(z)
    log_1mp = F.logsigmoid(-z)
    f = torch.where(y >= 1.0, log_p, (1.0 - y) ** 4 * log_1mp)
    per_pixel = -((y - p) ** 2) * f
    return _weighted_mean(per_pixel.flatten(1).mean(dim=1), weight)


def regression_losses(
    endpoints: torch.Tensor,
    mode_logits: torch.Tensor,
    target: torch.Tensor,
    weight: torch.Tensor | None = None,
    temperature_m: float = 1.0,
) -> tuple[torch.Tensor, torch.Tensor]:
    """Winner-takes-all L1 regression and the softmax-over-negative-distances classification.

    The winner is the mode closest (L2) to the ground truth; only it gets the L1 loss
    ``|dx| + |dy|``. The classification target is ``softmax(-d_k / temperature_m)`` over the K
    modes' distances d_k (no gradient through it); the loss is its cross-entropy with
    ``log_softmax(mode_logits)``.

    Args:
        endpoints: (B, K, 2) predicted endpoints, metres.
        mode_logits: (B, K) mode logits.
        target: (B, 2) ground-truth endpoint, metres.
        weight: (B,) optional sample weights.
        temperature_m: softmax temperature, metres.

    Returns:
        (wta_l1, classification) scalar losses.
    """
    diff = endpoints.float() - target.float()[:, None, :]  # (B, K, 2)
    dist = diff.norm(dim=-1)  # (B, K)
    best = dist.argmin(dim=1)  # (B,)
    rows = torch.arange(endpoints.shape[0], device=endpoints.device)
    wta = diff[rows, best].abs().sum(dim=-1)  # (B,)
    soft_target = torch.softmax(-dist.detach() / temperature_m, dim=1)
    cls = -(soft_target * torch.log_softmax(mode_logits.float(), dim=1)).sum(dim=1)
    return _weighted_mean(wta, weight), _weighted_mean(cls, weight)


def completion_loss(
    pred: torch.Tensor, target: torch.Tensor, valid: torch.Tensor | None = None
) -> torch.Tensor:
    """Mean displacement (metres) between completed and true trajectories over valid steps.

    Args:
        pred: (B, T_f, 2) predicted trajectories, metres.
        target: (B, T_f, 2) ground truth, metres.
        valid: (B, T_f) bool, steps that count (all if None).

    Returns:
        Scalar: the mean Euclidean error over valid steps (an ADE).
    """
    err = (pred.float() - target.float()).norm(dim=-1)  # (B, T_f)
    if valid is None:
        return err.mean()
    v = valid.to(err.dtype)
    return (err * v).sum() / v.sum().clamp(min=1.0)

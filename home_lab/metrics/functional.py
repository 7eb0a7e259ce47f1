"""Argoverse 1 forecasting metrics, per sample, batched (functional layer).

Semantics (the official Argoverse 1 evaluation, DESIGN.md "Metric semantics"):

1. Selection: with probabilities, keep the ``k`` most probable forecasts (stable sort, so
   equal probabilities keep their order) and renormalise their probabilities to sum 1 (a
   uniform 1/k where they sum to 0); without, keep the first ``k`` forecasts, each with
   probability 1/k. ``k`` larger than K keeps all K.
2. Best forecast: the smallest FDE (L2 error at the last step; the first one wins ties).
3. ``min_fde`` = its FDE; ``min_ade`` = *its* ADE (mean L2 error over the T steps), not the
   smallest ADE; ``miss_rate`` = 1 where its FDE > ``miss_threshold_m`` (strict), else 0.
4. ``p_min_ade`` / ``p_min_fde`` = minADE / minFDE + min(-log p_best, -log ``min_prob``),
   ``brier_min_fde`` = minFDE + (1 - p_best)^2, with p_best the renormalised probability.

Every function takes ``pred`` (B, K, T, 2) metres, ``target`` (B, T, 2) metres, ``prob``
(B, K) in [0, 1] or None, and ``k``, and returns per-sample values (B,).
"""

from __future__ import annotations

import math
from typing import NamedTuple

import torch

from home_lab.types import MISS_THRESHOLD_M  # re-exported: the miss threshold (m)

#: Argoverse's floor on the probability in p-minADE / p-minFDE.
MIN_PROB: float = 0.05


class BestForecast(NamedTuple):
    """The best-FDE forecast of each sample: (B,) FDE and ADE (pred dtype), and its
    renormalised probability (float64)."""

    fde: torch.Tensor
    ade: torch.Tensor
    prob: torch.Tensor


def check_inputs(
    pred: torch.Tensor, target: torch.Tensor, prob: torch.Tensor | None, k: int, func: str
) -> None:
    """Validate the shared arguments; raise ``ValueError`` naming ``func`` and the field."""
    if isinstance(k, bool) or not isinstance(k, int) or k < 1:
        raise ValueError(f"{func}: k must be an integer >= 1, got {k!r}")
    if pred.dim() != 4 or pred.shape[-1] != 2:
        raise ValueError(f"{func}: pred must be (B, K, T, 2), got {tuple(pred.shape)}")
    b, _, t, _ = pred.shape
    if target.shape != (b, t, 2):
        raise ValueError(
            f"{func}: target must be (B, T, 2) = {(b, t, 2)}, got {tuple(target.shape)}"
        )
    if t < 1 or pred.shape[1] < 1:
        raise ValueError(
            f"{func}: pred needs K >= 1 forecasts and T >= 1 steps, got {tuple(pred.shape)}"
        )
    if prob is not None:
        if prob.shape != pred.shape[:2]:
            raise ValueError(
                f"{func}: prob must be (B, K) = {tuple(pred.shape[:2])}, got {tuple(prob.shape)}"
            )
        if not bool(((prob >= 0) & (prob <= 1)).all()):
            raise ValueError(f"{func}: prob must lie in [0, 1] (and not be NaN)")


def select_top_k(
    prob: torch.Tensor | None, b: int, n: int, k: int, device: torch.device
) -> tuple[torch.Tensor, torch.Tensor]:
    """Indices of the k forecasts to score and their renormalised probabilities.

    Args:
        prob: (B, K) or None.
        b: batch size B.
        n: number of forecasts K.
        k: number kept (at most K).
        device: device of the result.

    Returns:
        (B, k') int64 forecast indices and (B, k') float64 probabilities summing to 1,
        k' = min(k, K).
    """
    kk = min(k, n)
    if prob is None:
        order = torch.arange(kk, device=device).expand(b, -1)
        return order, torch.full((b, kk), 1.0 / kk, dtype=torch.float64, device=device)
    order = torch.sort(prob, dim=1, descending=True, stable=True).indices[:, :kk]  # (B, k')
    p = prob.gather(1, order).to(torch.float64)
    total = p.sum(dim=1, keepdim=True)
    p = torch.where(total > 0, p / total.clamp_min(torch.finfo(p.dtype).tiny), 1.0 / kk)
    return order, p


def best_forecast(
    pred: torch.Tensor, target: torch.Tensor, prob: torch.Tensor | None, k: int
) -> BestForecast:
    """Select (rule 1), then take the smallest-FDE forecast (rule 2) of every sample."""
    b, n, t, _ = pred.shape
    order, p = select_top_k(prob, b, n, k, pred.device)
    fde_all = torch.linalg.vector_norm(pred[:, :, -1] - target[:, None, -1], dim=-1)  # (B, K)
    fde = fde_all.gather(1, order)  # (B, k')
    best = fde.argmin(dim=1, keepdim=True)  # first of equal minima
    chosen = order.gather(1, best)[:, 0]  # (B,) index into K
    traj = pred[torch.arange(b, device=pred.device), chosen]  # (B, T, 2)
    ade = torch.linalg.vector_norm(traj - target, dim=-1).mean(dim=-1)
    return BestForecast(fde=fde.gather(1, best)[:, 0], ade=ade, prob=p.gather(1, best)[:, 0])


def min_ade(
    pred: torch.Tensor, target: torch.Tensor, prob: torch.Tensor | None = None, k: int = 6
) -> torch.Tensor:
    """(B,) ADE (m) of the best-FDE forecast among the k kept."""
    check_inputs(pred, target, prob, k, "min_ade")
    return best_forecast(pred, target, prob, k).ade


def min_fde(
    pred: torch.Tensor, target: torch.Tensor, prob: torch.Tensor | None = None, k: int = 6
) -> torch.Tensor:
    """(B,) smallest FDE (m) among the k kept forecasts."""
    check_inputs(pred, target, prob, k, "min_fde")
    return best_forecast(pred, target, prob, k).fde


def miss_rate(
    pred: torch.Tensor,
    target: torch.Tensor,
    prob: torch.Tensor | None = None,
    k: int = 6,
    miss_threshold_m: float = MISS_THRESHOLD_M,
) -> torch.Tensor:
    """(B,) 1.0 where the best FDE exceeds ``miss_threshold_m`` (strictly), else 0.0."""
    check_inputs(pred, target, prob, k, "miss_rate")
    if not miss_threshold_m > 0:
        raise ValueError(f"miss_rate: miss_threshold_m must be positive, got {miss_threshold_m}")
    return (best_forecast(pred, target, prob, k).fde > miss_threshold_m).to(pred.dtype)


def _log_penalty(p: torch.Tensor, min_prob: float, func: str) -> torch.Tensor:
    if not 0 < min_prob <= 1:
        raise ValueError(f"{func}: min_prob must be in (0, 1], got {min_prob}")
    return (-torch.log(p)).clamp(max=-math.log(min_prob))


def p_min_ade(
    pred: torch.Tensor,
    target: torch.Tensor,
    prob: torch.Tensor | None = None,
    k: int = 6,
    min_prob: float = MIN_PROB,
) -> torch.Tensor:
    """(B,) minADE + min(-log p_best, -log min_prob)."""
    check_inputs(pred, target, prob, k, "p_min_ade")
    best = best_forecast(pred, target, prob, k)
    return best.ade + _log_penalty(best.prob, min_prob, "p_min_ade").to(best.ade.dtype)


def p_min_fde(
    pred: torch.Tensor,
    target: torch.Tensor,
    prob: torch.Tensor | None = None,
    k: int = 6,
    min_prob: float = MIN_PROB,
) -> torch.Tensor:
    """(B,) minFDE + min(-log p_best, -log min_prob)."""
    check_inputs(pred, target, prob, k, "p_min_fde")
    best = best_forecast(pred, target, prob, k)
    return best.fde + _log_penalty(best.prob, min_prob, "p_min_fde").to(best.fde.dtype)


def brier_min_fde(
    pred: torch.Tensor, target: torch.Tensor, prob: torch.Tensor | None = None, k: int = 6
) -> torch.Tensor:
    """(B,) minFDE + (1 - p_best)^2."""
    check_inputs(pred, target, prob, k, "brier_min_fde")
    best = best_forecast(pred, target, prob, k)
    return best.fde + ((1.0 - best.prob) ** 2).to(best.fde.dtype)

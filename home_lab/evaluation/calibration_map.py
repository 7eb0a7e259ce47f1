"""Calibration maps fitted on val, applied on test ("beyond the paper", issue 11).

* Mode probabilities: the power (temperature) map ``q_k = p_k^a / sum_j p_j^a`` over the K
  probabilities of each forecast. ``a`` > 0 keeps the order of the K forecasts, so the top-k
  selection, minADE, minFDE and MR are unchanged; only p-minADE / p-minFDE / brier-minFDE
  move. ``a`` minimises the mean negative log-likelihood of *which* of the K forecasts is the
  best (min-FDE) one, ``-log q_best``. The NLL is a strictly proper scoring rule: in
  expectation it is smallest at the true probabilities, so it recovers the true temperature
  (the test draws the best mode from ``softmax(2 z)`` while reporting ``softmax(z)`` and finds
  ``a = 2``). The brier-minFDE term ``(1 - q_best)^2`` is not proper for a K-way choice (its
  minimiser puts ``1 - q_k`` proportional to ``1 / P(k best)``, i.e. over-confident) and is not
  used; the NLL is also the log penalty of p-minFDE before Argoverse's 0.05 floor. In the fit
  a best forecast with zero probability counts as ``FIT_MIN_PROB``, so a single such scene
  cannot dominate; the applied map keeps zeros at zero (a row of zeros stays zeros, which the
  metrics score as uniform).
* Expected miss: the heatmap mass covered by the K disks, ``h = 1 - expected_miss``, is
  mapped to ``h^b`` (stays in [0, 1] without clipping, monotone, so quantile bins keep their
  samples), ``b`` minimising the Bernoulli NLL of the observed hit (miss = 0).

Both fits run :func:`scipy.optimize.minimize_scalar` (bounded) on ``log a`` in
``[log POWER_BOUNDS[0], log POWER_BOUNDS[1]]``.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping
from pathlib import Path
from typing import Any, Final

import numpy as np
import torch
from scipy.optimize import minimize_scalar
from scipy.special import logsumexp

from home_lab.io import read_json
from home_lab.metrics.functional import brier_min_fde, p_min_ade, p_min_fde

#: Floor on a probability inside the fitted log-likelihoods.
FIT_MIN_PROB: Final = 1e-6
#: The probability-aware metrics recomputed with the calibrated probabilities.
METRICS: Final = (("p_minADE", p_min_ade), ("p_minFDE", p_min_fde), ("brier_minFDE", brier_min_fde))
#: Search range of the fitted powers.
POWER_BOUNDS: Final = (1e-2, 1e2)


def apply_power(prob: torch.Tensor, power: float) -> torch.Tensor:
    """(B, K) float64 ``p^a / sum p^a`` of (B, K) probabilities; all-zero rows stay zero."""
    if not power > 0:
        raise ValueError(f"apply_power: power must be > 0, got {power}")
    p = prob.double().clamp_min(0.0)
    q = torch.softmax(power * torch.log(p), dim=-1)  # (B, K); NaN on all-zero rows
    return torch.where(p.sum(dim=-1, keepdim=True) > 0, q, torch.zeros_like(q))


def power_nll(prob: np.ndarray, best: np.ndarray, power: float) -> float:
    """Mean NLL (nats per scene) of the best indices under the power map.

    Args:
        prob: (N, K) probabilities in [0, 1].
        best: (N,) index of the best (min-FDE) forecast of each scene.
        power: the exponent a > 0.
    """
    z = power * np.log(np.maximum(prob, FIT_MIN_PROB))  # (N, K)
    return float(np.mean(logsumexp(z, axis=1) - z[np.arange(len(z)), best]))


def miss_nll(expected_miss: np.ndarray, observed_miss: np.ndarray, power: float) -> float:
    """Mean Bernoulli NLL (nats) of the observed hits under ``hit = (1 - expected)^b``."""
    log_h = power * np.log(np.maximum(1.0 - expected_miss, FIT_MIN_PROB))
    log_h = np.minimum(log_h, -1e-12)  # h < 1
    log_m = np.log(-np.expm1(log_h))
    return float(-np.mean(np.where(observed_miss > 0.5, log_m, log_h)))


def apply_miss_power(expected_miss: np.ndarray, power: float) -> np.ndarray:
    """(N,) calibrated expected miss ``1 - (1 - e)^b``."""
    return 1.0 - np.clip(1.0 - np.asarray(expected_miss, np.float64), 0.0, 1.0) ** power


def _fit(objective: Callable[[float], float], n: int) -> dict[str, float | int]:
    lo, hi = (math.log(b) for b in POWER_BOUNDS)
    res = minimize_scalar(
        lambda t: objective(math.exp(t)), bounds=(lo, hi), method="bounded",
        options={"xatol": 1e-5},
    )  # fmt: skip
    a = math.exp(float(res.x))
    return {"power": a, "objective": objective(a), "objective_raw": objective(1.0), "n": n}


def fit_power(prob: np.ndarray, best: np.ndarray) -> dict[str, float | int]:
    """Fit the power of the mode probabilities by the NLL of the best index.

    Args:
        prob: (N, K) probabilities, K >= 2, N >= 1.
        best: (N,) integer index of the best forecast.

    Returns:
        ``power`` (a), ``objective`` (mean NLL at a), ``objective_raw`` (at a = 1), ``n``.
    """
    p = np.asarray(prob, np.float64)
    b = np.asarray(best, np.int64)
    if p.ndim != 2 or p.shape[1] < 2 or len(p) < 1 or b.shape != (len(p),):
        raise ValueError(
            f"fit_power: prob must be (N, K >= 2), best (N,); got {p.shape}, {b.shape}"
        )
    if b.min() < 0 or b.max() >= p.shape[1]:
        raise ValueError(f"fit_power: best indices must lie in [0, {p.shape[1]})")
    return _fit(lambda a: power_nll(p, b, a), len(p))


def fit_miss_power(expected_miss: np.ndarray, observed_miss: np.ndarray) -> dict[str, float | int]:
    """Fit ``b`` of the expected-miss map by the Bernoulli NLL; keys as :func:`fit_power`."""
    e = np.clip(np.asarray(expected_miss, np.float64), 0.0, 1.0)
    o = np.asarray(observed_miss, np.float64)
    if e.ndim != 1 or e.shape != o.shape or len(e) < 1:
        raise ValueError(f"fit_miss_power: need (N,) arrays, got {e.shape}, {o.shape}")
    return _fit(lambda b: miss_nll(e, o, b), len(e))


def load_calibration_fit(run_dir: str | Path) -> dict[str, dict[str, Any]]:
    """``calibration_fit`` of an evaluation run (its folder or its metrics.json).

    Raises:
        ValueError: naming ``calibration_from`` when there is no metrics.json or no fit.
    """
    path = Path(run_dir)
    path = path if path.name == "metrics.json" else path / "metrics.json"
    if not path.is_file():
        raise ValueError(
            f"calibration_from: no metrics.json at {path} (expected the run folder of an "
            "evaluation on val, e.g. runs/evaluate/<date>)"
        )
    fit = read_json(path).get("calibration_fit")
    if not isinstance(fit, dict) or not fit:
        raise ValueError(
            f"calibration_from: {path} has no calibration_fit (expected an evaluation run "
            "of a model with probabilities, written by `python -m home_lab.evaluate split=val`)"
        )
    for label, entry in fit.items():
        if not isinstance(entry, dict) or not float(entry.get("power", 0)) > 0:
            raise ValueError(f"calibration_from: {path}: calibration_fit.{label}.power must be > 0")
    return fit


class PowerCalibration:
    """Collects, per label, what the fit needs and, given fitted powers, calibrated metrics.

    Args:
        k: K of the probability-aware metrics.
        fitted: ``calibration_fit`` of the val evaluation to apply, or None (fit only).
        source: where ``fitted`` came from (for error messages).
    """

    def __init__(self, k: int, fitted: Mapping[str, Mapping[str, Any]] | None, source: str = ""):
        self.k, self.fitted, self.source = k, fitted, source
        self.prob: dict[str, list[np.ndarray]] = {}
        self.best: dict[str, list[np.ndarray]] = {}
        self.values: dict[str, dict[str, list[np.ndarray]]] = {}

    def add(self, label: str, traj: torch.Tensor, prob: torch.Tensor, target: torch.Tensor) -> None:
        """Record one batch of ``label`` (labelled scenes only).

        Args:
            label: sampler label.
            traj: (B, K, T_f, 2) trajectories, metres.
            prob: (B, K) probabilities.
            target: (B, T_f, 2) ground truth, metres.
        """
        B, K = prob.shape
        if K < 2 or B == 0:
            return
        fde = torch.linalg.vector_norm(traj[:, :, -1] - target[:, None, -1], dim=-1)  # (B, K)
        self.best.setdefault(label, []).append(fde.argmin(dim=1).cpu().numpy())
        self.prob.setdefault(label, []).append(prob.double().clamp(0, 1).cpu().numpy())
        if self.fitted is None:
            return
        if label not in self.fitted:
            raise ValueError(
                f"calibration_from: {self.source} has no calibration_fit for sampler label "
                f"{label!r}; it has {sorted(self.fitted)} (expected an evaluation of the same "
                "model with the same sampler= choice)"
            )
        q = apply_power(prob, float(self.fitted[label]["power"]))
        pred, tgt = traj.double(), target.double()
        d = self.values.setdefault(label, {})
        for name, fn in METRICS:
            d.setdefault(f"{name}_{self.k}", []).append(fn(pred, tgt, q, self.k).cpu().numpy())

    def fit(self) -> dict[str, dict[str, Any]]:
        """{label: fit_power(...)} of every label recorded."""
        return {
            label: fit_power(np.concatenate(self.prob[label]), np.concatenate(self.best[label]))
            for label in self.prob
        }

    def calibrated(self) -> dict[str, dict[str, float]]:
        """{label: {"power": a, "p_minADE_k": .., "p_minFDE_k": .., "brier_minFDE_k": ..}}."""
        out: dict[str, dict[str, float]] = {}
        for label, d in self.values.items():
            assert self.fitted is not None
            entry = {"power": float(self.fitted[label]["power"])}
            entry.update({name: float(np.concatenate(v).mean()) for name, v in d.items()})
            out[label] = entry
        return out

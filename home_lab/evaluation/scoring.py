"""Per-sample forecast metrics of one sampler label, and their means over a split.

Headline metrics under the data set's metric rules (:mod:`home_lab.metrics.rules`: best =
smallest FDE, miss = FDE > 2 m; Argoverse 1 renormalises the top k probabilities, Argoverse
2 keeps each forecast's share of all K): ``minADE_k``, ``minFDE_k``, ``MR_k`` for k in
``ks`` (1 and 6), and at the largest k ``brier_minFDE`` and, under Argoverse 1 rules only,
``p_minADE`` / ``p_minFDE``; all on the completed trajectories with their heatmap-mass
probabilities.

Curve metrics ``MR_k`` / ``minFDE_k`` for k = 1..K_max on endpoints: the first k points in
the sampler's order (heatmap samplers; see :mod:`home_lab.evaluation.sampling`), or the k
most probable (models that give probabilities and no order: regression, constant velocity).
"""

from __future__ import annotations

from collections import defaultdict
from collections.abc import Sequence

import numpy as np
import torch

from home_lab.metrics import min_ade, min_fde, miss_rate, p_min_ade, p_min_fde
from home_lab.metrics.functional import MISS_THRESHOLD_M, brier_min_fde
from home_lab.metrics.rules import DEFAULT_RULES, get_rules


def headline_values(
    traj: torch.Tensor,
    prob: torch.Tensor,
    future: torch.Tensor,
    ks: Sequence[int] = (1, 6),
    rules: str = DEFAULT_RULES,
) -> dict[str, torch.Tensor]:
    """(B,) values of every headline metric.

    Args:
        traj: (B, K, T_f, 2) trajectories, metres.
        prob: (B, K) probabilities.
        future: (B, T_f, 2) ground truth, metres.
        ks: the k of minADE / minFDE / MR; the probability-aware metrics use the largest.
        rules: ``argoverse1`` or ``argoverse2`` (:data:`home_lab.metrics.rules.RULES`).
    """
    pred, target, p = traj.double(), future.double(), prob.double().clamp(0.0, 1.0)
    out: dict[str, torch.Tensor] = {}
    for k in ks:
        out[f"minADE_{k}"] = min_ade(pred, target, p, k, rules=rules)
        out[f"minFDE_{k}"] = min_fde(pred, target, p, k, rules=rules)
        out[f"MR_{k}"] = miss_rate(pred, target, p, k, rules=rules)
    k = max(ks)
    if get_rules(rules, "headline_values").has_p_min:
        out[f"p_minADE_{k}"] = p_min_ade(pred, target, p, k, rules=rules)
        out[f"p_minFDE_{k}"] = p_min_fde(pred, target, p, k, rules=rules)
    out[f"brier_minFDE_{k}"] = brier_min_fde(pred, target, p, k, rules=rules)
    return out


def curve_values(
    endpoints: torch.Tensor, target_end: torch.Tensor, prob: torch.Tensor | None, k_max: int
) -> dict[str, torch.Tensor]:
    """(B,) ``MR_k@{k}`` and ``minFDE_k@{k}`` for k = 1..k_max on endpoints.

    Args:
        endpoints: (B, K, 2) metres, in the sampler's order.
        target_end: (B, 2) true endpoint, metres.
        prob: (B, K) or None; with probabilities the k most probable are scored.
        k_max: the largest k (k above K keeps all K).
    """
    pred = endpoints.double()[:, :, None]  # (B, K, 1, 2)
    target = target_end.double()[:, None]  # (B, 1, 2)
    p = None if prob is None else prob.double().clamp(0.0, 1.0)
    out: dict[str, torch.Tensor] = {}
    for k in range(1, k_max + 1):
        fde = min_fde(pred, target, p, k)
        out[f"minFDE_k@{k}"] = fde
        out[f"MR_k@{k}"] = (fde > MISS_THRESHOLD_M).double()
    return out


class Scores:
    """Collects per-sample metric values per label; :meth:`summary` averages them."""

    def __init__(self) -> None:
        self.values: dict[str, dict[str, list[np.ndarray]]] = defaultdict(lambda: defaultdict(list))

    def add(self, label: str, values: dict[str, torch.Tensor]) -> None:
        """Append (B,) values of ``label``."""
        for name, v in values.items():
            self.values[label][name].append(v.detach().cpu().double().numpy())

    def per_sample(self, label: str) -> dict[str, np.ndarray]:
        """(N,) values of every metric of ``label``."""
        return {k: np.concatenate(v) for k, v in self.values[label].items()}

    def summary(self, reference: str = "mr") -> dict[str, dict[str, object]]:
        """{label: {metric: mean, "MR_k": {"1": ..}, "minFDE_k": {"1": ..}, "se": {..},
        "se_vs_mr": {..}}} as plain floats.

        ``se`` holds the standard error of each headline metric's mean over the scenes
        (sample standard deviation / sqrt(N)); ``se_vs_<reference>`` the standard error of
        the per-scene difference to the ``reference`` label on the same scenes (a paired
        comparison, much tighter than two independent errors when both labels miss the same
        scenes); both are NaN with fewer than two scenes.
        """
        out: dict[str, dict[str, object]] = {}
        ref = self.per_sample(reference) if reference in self.values else None
        for label in self.values:
            per = self.per_sample(label)
            flat = {k: float(np.mean(v)) if len(v) else float("nan") for k, v in per.items()}
            entry: dict[str, object] = {k: v for k, v in flat.items() if "@" not in k}
            for curve in ("MR_k", "minFDE_k"):
                pairs = [(int(k.split("@")[1]), v) for k, v in flat.items() if k.startswith(curve)]
                entry[curve] = {str(k): v for k, v in sorted(pairs)}
            headline = [k for k in per if "@" not in k]
            entry["se"] = {k: standard_error(per[k]) for k in headline}
            if ref is not None and label != reference:
                entry[f"se_vs_{reference}"] = _paired(per, ref)
            out[label] = entry
        return out


def paired_se(model: Scores, reference: Scores, label: str) -> dict[str, float]:
    """Standard error of the per-scene difference ``model - reference`` of each headline
    metric of ``label`` that both scored, over the same scenes in the same order (the caller
    makes sure: a reference that skipped a scene the model scored has no paired errors).

    With each side's own ``se`` it gives their covariance, so the report can test a linear
    goal such as ``model - 1.5 * oracle < 0`` on the scenes both share.
    """
    if label not in model.values or label not in reference.values:
        return {}
    return _paired(model.per_sample(label), reference.per_sample(label))


def _paired(a: dict[str, np.ndarray], b: dict[str, np.ndarray]) -> dict[str, float]:
    """Per headline metric both hold for the same number of scenes: the SE of ``a - b``."""
    return {
        k: standard_error(a[k] - b[k])
        for k in a
        if "@" not in k and k in b and len(a[k]) == len(b[k])
    }


def standard_error(values: np.ndarray) -> float:
    """Standard error of the mean of (N,) values (NaN for N < 2)."""
    n = len(values)
    return float(np.std(values, ddof=1) / np.sqrt(n)) if n >= 2 else float("nan")

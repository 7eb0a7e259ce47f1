"""The KMeans sampler's heatmap power, chosen on val (``sampler.kmeans_power=fit``).

KMeans weights every pixel by ``heatmap ** power``. At the paper's power 1 the mass our
heatmaps keep far from every mode (13-30% of it, :mod:`home_lab.metrics.heatmap_mass`)
pulls the six centroids off the modes; a power above 1 shrinks that background faster than
the peaks. Which power is best depends on the model, so it is a hyperparameter chosen on
val like the probability calibration (:mod:`home_lab.evaluation.calibration_map`), and
applied on test through ``calibration_from``:

* :class:`KMeansPowerFit` runs KMeans at every candidate power on the same heatmaps and
  keeps, per candidate, the misses (MR_K), the final errors (minFDE_K) and the endpoint NLL
  of the true endpoint under the normalised ``heatmap ** power``;
* the chosen power has the lowest MR_K (ties: the lower minFDE_K, then the lower power), but
  the paper's power 1 (the reference; the lowest candidate if 1 is not one) is kept unless
  the chosen one's MR_K is lower by more than two standard errors of the paired difference
  over the same scenes: a power is not changed on noise.

The NLL column says whether the background is miscalibration or honest: a heatmap whose
truth often lands far from its modes has its lowest NLL near power 1 even when KMeans
needs more (the power that helps KMeans does not make the heatmap a better distribution).

How a run gets its power (:func:`resolve_kmeans_power`): a number is used as it is; ``fit``
takes the power that the ``calibration_from`` val evaluation chose, or, without one, fits it
on the evaluated split in a first pass, which is refused on the test split (that would
choose on the scored split).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any, Final

import numpy as np
import torch

from home_lab.evaluation.calibration import endpoint_nll
from home_lab.io import read_json
from home_lab.samplers.baselines import kmeans_sample
from home_lab.types import MISS_THRESHOLD_M

#: The sampler configs' value that asks for the power chosen on val.
FIT: Final = "fit"
#: Default candidates (the paper's 1 first).
CANDIDATES: Final = (1.0, 1.25, 1.5, 2.0, 2.5, 3.0, 4.0)
#: sampler ``_target_`` suffix -> the key of its KMeans power.
POWER_KEYS: Final = {"AllSamplers": "kmeans_power", "KMeansSampler": "power"}


def power_key(sampler_cfg: Mapping[str, Any]) -> str | None:
    """The key of the KMeans power in a sampler config (None: the sampler has no KMeans)."""
    target = str(sampler_cfg.get("_target_", "")).rsplit(".", 1)[-1]
    return POWER_KEYS.get(target)


class KMeansPowerFit:
    """Accumulates KMeans' misses, errors and the endpoint NLL at every candidate power.

    Args:
        k: number of KMeans endpoints (K of MR_K / minFDE_K).
        resolution_m: the heatmap's pixel side (m).
        iterations: KMeans iterations (the sampler's).
        radius_m: NMS radius of the initialisation (the sampler's).
        candidates: the powers tried (> 0).
    """

    def __init__(
        self,
        k: int,
        resolution_m: float,
        iterations: int = 10,
        radius_m: float = 1.8,
        candidates: Sequence[float] = CANDIDATES,
    ) -> None:
        powers = sorted({float(p) for p in candidates})
        if not powers or powers[0] <= 0:
            raise ValueError(
                f"evaluation.kmeans_power_candidates: expected powers > 0, got {list(candidates)}"
            )
        self.k, self.resolution_m = k, resolution_m
        self.iterations, self.radius_m, self.powers = iterations, radius_m, powers
        self.reference = powers.index(1.0) if 1.0 in powers else 0
        self.miss = np.zeros(len(powers))
        self.diff = np.zeros(len(powers))  # sums of (miss - the reference's miss) per scene
        self.diff_sq = np.zeros(len(powers))  # and of its square
        self.fde = np.zeros(len(powers))
        self.nll = np.zeros(len(powers))
        self.n = 0

    @torch.no_grad()
    def add(self, heatmap: torch.Tensor, truth: torch.Tensor) -> None:
        """Score every candidate on (B, H, W) heatmaps against (B, 2) true endpoints (m)."""
        if len(heatmap) == 0:
            return
        heat, end = heatmap.clamp_min(0), truth.double()
        misses = []
        for i, p in enumerate(self.powers):
            ends = kmeans_sample(
                heat, self.k, self.resolution_m, self.iterations, self.radius_m, p
            ).double()
            dist = (ends - end[:, None]).norm(dim=-1).min(dim=1).values  # (B,)
            misses.append((dist > MISS_THRESHOLD_M).double())
            self.miss[i] += float(misses[-1].sum())
            self.fde[i] += float(dist.sum())
            self.nll[i] += float(endpoint_nll(heat.double() ** p, end, self.resolution_m).sum())
        for i, miss in enumerate(misses):
            d = miss - misses[self.reference]
            self.diff[i] += float(d.sum())
            self.diff_sq[i] += float((d**2).sum())
        self.n += len(heat)

    def result(self) -> dict[str, Any]:
        """``power`` (the chosen one), ``best`` (the lowest MR_k, whether or not beyond
        noise), ``reference`` (power 1), per candidate ``candidates``, ``MR_k``, ``minFDE_k``,
        ``nll`` and ``se_vs_reference`` (standard error of its paired MR_k difference to the
        reference), and ``k``, ``n``, ``criterion``."""
        n = self.n
        if n == 0:
            raise ValueError("kmeans power fit: no labelled sample to fit on")
        mr, fde, nll = self.miss / n, self.fde / n, self.nll / n
        mean = self.diff / n
        var = np.maximum(self.diff_sq - n * mean**2, 0.0) / max(n - 1, 1)
        se = np.sqrt(var / n)
        best = min(range(len(self.powers)), key=lambda i: (mr[i], fde[i], self.powers[i]))
        ref = self.reference
        chosen = best if mr[ref] - mr[best] > 2 * se[best] else ref
        return {
            "power": self.powers[chosen],
            "best": self.powers[best],
            "reference": self.powers[ref],
            "candidates": list(self.powers),
            "MR_k": [float(v) for v in mr],
            "minFDE_k": [float(v) for v in fde],
            "nll": [float(v) for v in nll],
            "se_vs_reference": [float(v) for v in se],
            "k": self.k,
            "n": n,
            "criterion": "lowest MR_k (then minFDE_k), if below the reference's by > 2 SE",
        }


def load_kmeans_power_fit(run_dir: str | Path) -> dict[str, Any] | None:
    """``kmeans_power_fit`` of an evaluation run's metrics.json (None when it has none)."""
    path = Path(run_dir)
    path = path if path.name == "metrics.json" else path / "metrics.json"
    fit = read_json(path).get("kmeans_power_fit") if path.is_file() else None
    return fit if isinstance(fit, dict) else None


def resolve_kmeans_power(
    value: object, split: str, fitted: Mapping[str, Any] | None, source: str | None
) -> float | None:
    """The KMeans power of a run: a number; or, for ``fit``, the power of the val evaluation
    ``source`` (its metrics.json's ``kmeans_power_fit``, passed as ``fitted``); or None:
    fit it on this split (refused on test).

    Raises:
        ValueError: naming ``sampler.kmeans_power`` / ``calibration_from`` and what to pass.
    """
    if value != FIT:
        try:
            power = float(value)  # type: ignore[arg-type]
        except (TypeError, ValueError):
            power = float("nan")
        if not power > 0:
            raise ValueError(f"sampler.kmeans_power: expected a number > 0 or 'fit', got {value!r}")
        return power
    if source is not None:
        if not fitted or not float(fitted.get("power", 0)) > 0:
            raise ValueError(
                f"calibration_from: {source} chose no KMeans power (its metrics.json has no "
                "kmeans_power_fit); evaluate it with sampler.kmeans_power=fit on val"
            )
        return float(fitted["power"])
    if split == "test":
        raise ValueError(
            "sampler.kmeans_power=fit on split=test would choose the power on the scored split: "
            "pass calibration_from=<a val evaluation run with sampler.kmeans_power=fit>"
        )
    return None

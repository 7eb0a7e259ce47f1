"""Option-holding samplers for configs (Hydra group ``sampler``).

Every sampler maps a heatmap batch (B, H, W) on ``Grid(H, resolution_m)`` to a dict
``{label: (B, k, 2) endpoints in metres}``, with ``k`` given at call time (default: the
configured ``k``), so that one forward pass can feed several samplers and the evaluator
treats them alike. Labels: ``nms``, ``kmeans``, ``mr``, ``fde_L{l}``. :class:`AllSamplers`
returns every label, with FDE L = 0..max computed in one pass from one MR run (``fde_L0`` is
the MR result). :meth:`Sampler.sample_sets` runs a sampler at K and at K_max for the MR_k
curve. Every option is in metres (the upsampling of MR / FDE is derived from
``sample_resolution_m``), so a preset at another resolution keeps the paper's meaning.
"""

from __future__ import annotations

from typing import NamedTuple

import torch

from home_lab.samplers.baselines import kmeans_sample, nms_sample
from home_lab.samplers.fde import fde_trace
from home_lab.samplers.mr import mr_sample


class SampleSets(NamedTuple):
    """Endpoints of every label of a sampler: ``picks`` {label: (B, K, 2)} (the K-point run)
    and ``curve`` {label: (B, K', 2)} with K' = max(K, K_max) (for MR_k / minFDE_k, k <= K'),
    metres in the target frame."""

    picks: dict[str, torch.Tensor]
    curve: dict[str, torch.Tensor]


class Sampler:
    """Base of the samplers: heatmap (B, H, W) on ``Grid(H, resolution_m)`` -> endpoints.

    Subclasses implement :meth:`sample`; ``greedy`` labels are those whose k-point run is
    the first k points of any larger run (MR, NMS), so one run at K_max serves every k.

    Attributes:
        k: the default number of endpoints (the configured K, 6 on Argoverse).
        resolution_m: metres per heatmap pixel.
        greedy: labels whose k-point runs are prefixes of each other.
    """

    k: int
    resolution_m: float
    greedy: frozenset[str] = frozenset()

    def sample(self, heatmap: torch.Tensor, k: int) -> dict[str, torch.Tensor]:
        """(B, H, W) heatmap -> {label: (B, k, 2) metres}."""
        raise NotImplementedError

    def __call__(self, heatmap: torch.Tensor, k: int | None = None) -> dict[str, torch.Tensor]:
        """{label: (B, k, 2) metres} with ``k`` endpoints (default: the configured ``k``)."""
        k = self.k if k is None else k
        if k < 1:
            raise ValueError(f"{type(self).__name__}: k must be >= 1, got {k}")
        return self.sample(heatmap, k)

    def sample_sets(
        self, heatmap: torch.Tensor, k: int, k_max: int | None = None, exact_curve: bool = False
    ) -> SampleSets:
        """Run at ``k`` and at ``k_max`` (None: ``k``) on the same heatmaps.

        Greedy labels run once at ``max(k, k_max)`` and their picks are its first ``k``
        points; the others run at ``k``, and again at ``k_max`` only with ``exact_curve``
        (otherwise their curve is their k-point solution: MR_k for k > K equals MR_K, as
        Argoverse scores fewer than k forecasts).
        """
        n = max(k, k_max or k)
        big = self(heatmap, n) if n > k and (self.greedy or exact_curve) else None
        small = self(heatmap, k) if big is None or set(big) - self.greedy else {}
        picks, curve = {}, {}
        for label in big or small:
            if big is not None and label in self.greedy:
                picks[label], curve[label] = big[label][:, :k], big[label]
            else:
                picks[label] = small[label]
                curve[label] = big[label] if big is not None and exact_curve else small[label]
        return SampleSets(picks, curve)


def upsample_factor(resolution_m: float, sample_resolution_m: float, owner: str) -> int:
    """The integer upsampling that takes a ``resolution_m`` heatmap to ``sample_resolution_m``.

    The paper samples at 0.25 m/px: x2 on its 0.5 m/px heatmap, x4 on the 1 m/px CPU preset.
    A factor that is not (close to) an integer >= 1 is an error naming both resolutions.
    """
    if sample_resolution_m <= 0:
        raise ValueError(
            f"{owner}: sample_resolution_m must be positive, got {sample_resolution_m}"
        )
    ratio = resolution_m / sample_resolution_m
    factor = round(ratio)
    if factor < 1 or abs(ratio - factor) > 1e-6:
        raise ValueError(
            f"{owner}: sample_resolution_m = {sample_resolution_m} m must divide the heatmap's "
            f"resolution_m = {resolution_m} m into an integer factor >= 1 (got {ratio:.4g})"
        )
    return factor


def _check(k: int, resolution_m: float, radius_m: float, owner: str) -> None:
    if k < 1:
        raise ValueError(f"{owner}: k must be >= 1, got {k}")
    if resolution_m <= 0:
        raise ValueError(f"{owner}: resolution_m must be positive, got {resolution_m}")
    if radius_m <= 0:
        raise ValueError(f"{owner}: radius_m must be positive, got {radius_m}")


class MRSampler(Sampler):
    """The paper's MR sampler (:func:`~home_lab.samplers.mr.mr_sample`), label ``mr``."""

    def __init__(
        self,
        k: int = 6,
        resolution_m: float = 0.5,
        radius_m: float = 1.8,
        sample_resolution_m: float = 0.25,
    ) -> None:
        _check(k, resolution_m, radius_m, "MRSampler")
        self.k, self.resolution_m, self.radius_m = k, resolution_m, radius_m
        self.upsample = upsample_factor(resolution_m, sample_resolution_m, "MRSampler")

    greedy = frozenset({"mr"})

    def sample(self, heatmap: torch.Tensor, k: int) -> dict[str, torch.Tensor]:
        return {"mr": mr_sample(heatmap, k, self.resolution_m, self.radius_m, self.upsample)}


class FDESampler(Sampler):
    """The paper's FDE sampler with L iterations, label ``fde_L{L}``."""

    def __init__(
        self,
        k: int = 6,
        resolution_m: float = 0.5,
        iterations: int = 6,
        radius_m: float = 1.8,
        sample_resolution_m: float = 0.25,
        neighbourhood_m: float = 3.0,
    ) -> None:
        _check(k, resolution_m, radius_m, "FDESampler")
        if iterations < 0:
            raise ValueError(f"FDESampler: iterations must be >= 0, got {iterations}")
        if neighbourhood_m <= 0:
            raise ValueError(f"FDESampler: neighbourhood_m must be positive, got {neighbourhood_m}")
        self.k, self.resolution_m, self.iterations = k, resolution_m, iterations
        self.radius_m, self.neighbourhood_m = radius_m, neighbourhood_m
        self.upsample = upsample_factor(resolution_m, sample_resolution_m, "FDESampler")

    def trace(self, heatmap: torch.Tensor, k: int) -> torch.Tensor:
        """(L + 1, B, k, 2) every iterate, entry 0 the MR points (:func:`fde_trace`)."""
        return fde_trace(
            heatmap,
            k,
            self.resolution_m,
            self.iterations,
            self.radius_m,
            self.upsample,
            self.neighbourhood_m,
        )

    def sample(self, heatmap: torch.Tensor, k: int) -> dict[str, torch.Tensor]:
        return {f"fde_L{self.iterations}": self.trace(heatmap, k)[-1]}


class NMSSampler(Sampler):
    """Pixel ranking with non-maximum suppression, label ``nms``."""

    def __init__(self, k: int = 6, resolution_m: float = 0.5, radius_m: float = 1.8) -> None:
        _check(k, resolution_m, radius_m, "NMSSampler")
        self.k, self.resolution_m, self.radius_m = k, resolution_m, radius_m

    greedy = frozenset({"nms"})

    def sample(self, heatmap: torch.Tensor, k: int) -> dict[str, torch.Tensor]:
        return {"nms": nms_sample(heatmap, k, self.resolution_m, self.radius_m)}


class KMeansSampler(Sampler):
    """Probability-weighted KMeans started from the NMS points, label ``kmeans``."""

    def __init__(
        self,
        k: int = 6,
        resolution_m: float = 0.5,
        iterations: int = 10,
        radius_m: float = 1.8,
        power: float = 1.0,
    ) -> None:
        _check(k, resolution_m, radius_m, "KMeansSampler")
        if iterations < 0:
            raise ValueError(f"KMeansSampler: iterations must be >= 0, got {iterations}")
        if not isinstance(power, int | float) or not power > 0:
            raise ValueError(
                f"KMeansSampler: power must be a number > 0, got {power!r} (`fit`, the power "
                "chosen on val, is resolved by `python -m home_lab.evaluate` only)"
            )
        self.k, self.resolution_m, self.iterations = k, resolution_m, iterations
        self.radius_m, self.power = radius_m, power

    def sample(self, heatmap: torch.Tensor, k: int) -> dict[str, torch.Tensor]:
        out = kmeans_sample(
            heatmap, k, self.resolution_m, self.iterations, self.radius_m, self.power
        )
        return {"kmeans": out}


class AllSamplers(Sampler):
    """Every sampler on the same heatmaps: ``nms``, ``kmeans``, ``mr``, ``fde_L0..L{max}``."""

    def __init__(
        self,
        k: int = 6,
        resolution_m: float = 0.5,
        max_iterations: int = 7,
        radius_m: float = 1.8,
        sample_resolution_m: float = 0.25,
        neighbourhood_m: float = 3.0,
        kmeans_iterations: int = 10,
        kmeans_power: float = 1.0,
    ) -> None:
        self.fde = FDESampler(
            k, resolution_m, max_iterations, radius_m, sample_resolution_m, neighbourhood_m
        )
        self.mr = MRSampler(k, resolution_m, radius_m, sample_resolution_m)
        self.nms = NMSSampler(k, resolution_m, radius_m)
        self.kmeans = KMeansSampler(k, resolution_m, kmeans_iterations, radius_m, kmeans_power)
        self.k, self.resolution_m = k, resolution_m

    def sample(self, heatmap: torch.Tensor, k: int) -> dict[str, torch.Tensor]:
        trace = self.fde.trace(heatmap, k)  # (L + 1, B, k, 2)
        out = {**self.nms(heatmap, k), **self.kmeans(heatmap, k), "mr": trace[0]}
        out.update({f"fde_L{i}": trace[i] for i in range(trace.shape[0])})
        return out

    def sample_sets(
        self, heatmap: torch.Tensor, k: int, k_max: int | None = None, exact_curve: bool = False
    ) -> SampleSets:
        """As :meth:`Sampler.sample_sets`, sharing work: one FDE trace per size (its entry 0
        is the MR result), one NMS run at K_max, KMeans at K (and K_max if exact); MR's
        curve stays exact (one MR run at K_max when the K_max trace is not run)."""
        n = max(k, k_max or k)
        trace = self.fde.trace(heatmap, k)  # (L + 1, B, K, 2)
        big = self.fde.trace(heatmap, n) if n > k and exact_curve else trace
        nms = self.nms(heatmap, n)["nms"]
        km = self.kmeans(heatmap, k)["kmeans"]
        km_big = self.kmeans(heatmap, n)["kmeans"] if n > k and exact_curve else km
        mr_big = big[0] if big is not trace or n == k else self.mr(heatmap, n)["mr"]
        picks = {"nms": nms[:, :k], "kmeans": km, "mr": trace[0]}
        curve = {"nms": nms, "kmeans": km_big, "mr": mr_big}
        for i in range(trace.shape[0]):
            picks[f"fde_L{i}"], curve[f"fde_L{i}"] = trace[i], big[i]
        curve["fde_L0"] = mr_big
        return SampleSets(picks, curve)

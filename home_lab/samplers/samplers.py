"""Thin, option-holding sampler callables for configs (Hydra group ``sampler``).

Every sampler maps a heatmap batch (B, H, W) on ``Grid(H, resolution_m)`` to a dict
``{label: (B, K, 2) endpoints in metres}``, so that one forward pass can feed several
samplers and the evaluator treats them alike. Labels: ``nms``, ``kmeans``, ``mr``,
``fde_L{l}``. :class:`AllSamplers` returns every label, with FDE L = 0..max computed in one
pass from one MR run (``fde_L0`` is the MR result).
"""

from __future__ import annotations

from typing import Protocol

import torch

from home_lab.samplers.baselines import kmeans_sample, nms_sample
from home_lab.samplers.fde import fde_trace
from home_lab.samplers.mr import mr_sample


class Sampler(Protocol):
    """What the LightningModule and the evaluator call."""

    k: int
    resolution_m: float

    def __call__(self, heatmap: torch.Tensor) -> dict[str, torch.Tensor]:
        """(B, H, W) heatmap -> {label: (B, K, 2) metres}."""
        ...


def _check(k: int, resolution_m: float, radius_m: float, owner: str) -> None:
    if k < 1:
        raise ValueError(f"{owner}: k must be >= 1, got {k}")
    if resolution_m <= 0:
        raise ValueError(f"{owner}: resolution_m must be positive, got {resolution_m}")
    if radius_m <= 0:
        raise ValueError(f"{owner}: radius_m must be positive, got {radius_m}")


class MRSampler:
    """The paper's MR sampler (:func:`~home_lab.samplers.mr.mr_sample`), label ``mr``."""

    def __init__(
        self, k: int = 6, resolution_m: float = 0.5, radius_m: float = 1.8, upsample: int = 2
    ) -> None:
        _check(k, resolution_m, radius_m, "MRSampler")
        if upsample < 1:
            raise ValueError(f"MRSampler: upsample must be >= 1, got {upsample}")
        self.k, self.resolution_m, self.radius_m, self.upsample = (
            k,
            resolution_m,
            radius_m,
            upsample,
        )

    def __call__(self, heatmap: torch.Tensor) -> dict[str, torch.Tensor]:
        return {"mr": mr_sample(heatmap, self.k, self.resolution_m, self.radius_m, self.upsample)}


class FDESampler:
    """The paper's FDE sampler with L iterations, label ``fde_L{L}``."""

    def __init__(
        self,
        k: int = 6,
        resolution_m: float = 0.5,
        iterations: int = 6,
        radius_m: float = 1.8,
        upsample: int = 2,
        neighbourhood_m: float = 3.0,
    ) -> None:
        _check(k, resolution_m, radius_m, "FDESampler")
        if iterations < 0:
            raise ValueError(f"FDESampler: iterations must be >= 0, got {iterations}")
        if upsample < 1 or neighbourhood_m <= 0:
            raise ValueError(
                f"FDESampler: need upsample >= 1 and neighbourhood_m > 0, "
                f"got {upsample} and {neighbourhood_m}"
            )
        self.k, self.resolution_m, self.iterations = k, resolution_m, iterations
        self.radius_m, self.upsample, self.neighbourhood_m = radius_m, upsample, neighbourhood_m

    def __call__(self, heatmap: torch.Tensor) -> dict[str, torch.Tensor]:
        trace = fde_trace(
            heatmap,
            self.k,
            self.resolution_m,
            self.iterations,
            self.radius_m,
            self.upsample,
            self.neighbourhood_m,
        )
        return {f"fde_L{self.iterations}": trace[-1]}


class NMSSampler:
    """Pixel ranking with non-maximum suppression, label ``nms``."""

    def __init__(self, k: int = 6, resolution_m: float = 0.5, radius_m: float = 1.8) -> None:
        _check(k, resolution_m, radius_m, "NMSSampler")
        self.k, self.resolution_m, self.radius_m = k, resolution_m, radius_m

    def __call__(self, heatmap: torch.Tensor) -> dict[str, torch.Tensor]:
        return {"nms": nms_sample(heatmap, self.k, self.resolution_m, self.radius_m)}


class KMeansSampler:
    """Probability-weighted KMeans started from the NMS points, label ``kmeans``."""

    def __init__(
        self, k: int = 6, resolution_m: float = 0.5, iterations: int = 10, radius_m: float = 1.8
    ) -> None:
        _check(k, resolution_m, radius_m, "KMeansSampler")
        if iterations < 0:
            raise ValueError(f"KMeansSampler: iterations must be >= 0, got {iterations}")
        self.k, self.resolution_m, self.iterations, self.radius_m = (
            k,
            resolution_m,
            iterations,
            radius_m,
        )

    def __call__(self, heatmap: torch.Tensor) -> dict[str, torch.Tensor]:
        out = kmeans_sample(heatmap, self.k, self.resolution_m, self.iterations, self.radius_m)
        return {"kmeans": out}


class AllSamplers:
    """Every sampler on the same heatmaps: ``nms``, ``kmeans``, ``mr``, ``fde_L0..L{max}``."""

    def __init__(
        self,
        k: int = 6,
        resolution_m: float = 0.5,
        max_iterations: int = 7,
        radius_m: float = 1.8,
        upsample: int = 2,
        neighbourhood_m: float = 3.0,
        kmeans_iterations: int = 10,
    ) -> None:
        self.fde = FDESampler(k, resolution_m, max_iterations, radius_m, upsample, neighbourhood_m)
        self.nms = NMSSampler(k, resolution_m, radius_m)
        self.kmeans = KMeansSampler(k, resolution_m, kmeans_iterations, radius_m)
        self.k, self.resolution_m = k, resolution_m

    def __call__(self, heatmap: torch.Tensor) -> dict[str, torch.Tensor]:
        f = self.fde
        trace = fde_trace(
            heatmap, f.k, f.resolution_m, f.iterations, f.radius_m, f.upsample, f.neighbourhood_m
        )
        out = {**self.nms(heatmap), **self.kmeans(heatmap), "mr": trace[0]}
        out.update({f"fde_L{i}": trace[i] for i in range(trace.shape[0])})
        return out

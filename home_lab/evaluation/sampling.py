"""Every requested sampler on the same heatmaps, at the headline K and at K_max.

Two sets of endpoints per sampler label:

* ``picks`` (B, K, 2): the sampler run with its configured ``k`` (6): the K = 1 and K = 6
  metrics, probabilities and trajectories come from these.
* ``curve`` (B, K_max, 2): the sampler run with ``k = K_max`` (10); ``MR_k`` / ``minFDE_k``
  for k = 1..K_max score its first k points. The MR and NMS samplers are greedy, so their
  first k points of a K_max run *are* their k-point run (and ``picks`` is taken from
  ``curve``, one run); FDE and KMeans move all K points together, so they are run at both
  sizes and their curve is "the first k of the K_max solution".

With ``exact_curve=False`` (the default) FDE L >= 1 and KMeans run once, at K, and their
curve is that K-point solution (``MR_k`` for k > K then equals ``MR_K``, as Argoverse scores
fewer than k forecasts); MR (= ``fde_L0``) and NMS keep their exact K_max curves.

:class:`~home_lab.samplers.AllSamplers` costs one FDE trace per size (its entry 0 is the MR
result, so MR is not run again), one NMS run at K_max, and KMeans at both sizes.
"""

from __future__ import annotations

from typing import NamedTuple

import torch

from home_lab.samplers import (
    AllSamplers,
    FDESampler,
    KMeansSampler,
    MRSampler,
    NMSSampler,
    Sampler,
    fde_trace,
    kmeans_sample,
    mr_sample,
    nms_sample,
)


class SampleSets(NamedTuple):
    """Endpoints of every sampler label: ``picks`` {label: (B, K, 2)}, ``curve``
    {label: (B, K_max', 2)} with K_max' = max(K, K_max), metres (target frame)."""

    picks: dict[str, torch.Tensor]
    curve: dict[str, torch.Tensor]


def _fde(s: FDESampler, heatmap: torch.Tensor, k: int) -> torch.Tensor:
    """(L + 1, B, k, 2) FDE trace with the options of ``s``."""
    return fde_trace(
        heatmap, k, s.resolution_m, s.iterations, s.radius_m, s.upsample, s.neighbourhood_m
    )


def _kmeans(s: KMeansSampler, heatmap: torch.Tensor, k: int) -> torch.Tensor:
    return kmeans_sample(heatmap, k, s.resolution_m, s.iterations, s.radius_m)


def _all(s: AllSamplers, heatmap: torch.Tensor, k_max: int, exact: bool) -> SampleSets:
    k = s.k
    trace = _fde(s.fde, heatmap, k)  # (L + 1, B, K, 2)
    big = _fde(s.fde, heatmap, k_max) if k_max > k and exact else trace
    nms = nms_sample(heatmap, k_max, s.nms.resolution_m, s.nms.radius_m)
    km = _kmeans(s.kmeans, heatmap, k)
    km_big = _kmeans(s.kmeans, heatmap, k_max) if k_max > k and exact else km
    f = s.fde
    mr_big = big[0] if big is not trace or k_max == k else None
    if mr_big is None:  # the greedy MR curve stays exact: one MR run at K_max
        mr_big = mr_sample(heatmap, k_max, f.resolution_m, f.radius_m, f.upsample)
    picks = {"nms": nms[:, :k], "kmeans": km, "mr": trace[0]}
    curve = {"nms": nms, "kmeans": km_big, "mr": mr_big}
    for i in range(trace.shape[0]):
        picks[f"fde_L{i}"], curve[f"fde_L{i}"] = trace[i], big[i]
    curve["fde_L0"] = mr_big
    return SampleSets(picks, curve)


def sample_sets(
    sampler: Sampler, heatmap: torch.Tensor, k_max: int, exact_curve: bool = False
) -> SampleSets:
    """Run ``sampler`` on ``heatmap`` (B, H, W) at its ``k`` and at ``k_max``.

    Args:
        sampler: one of the project's samplers (any other :class:`Sampler` is called once
            and its curve is its own K points).
        heatmap: (B, H, W) non-negative heatmap on ``Grid(H, sampler.resolution_m)``.
        k_max: the largest k of the MR_k curve (10).
        exact_curve: run FDE and KMeans again at ``k_max`` for their curve (else their
            curve is their K-point solution).

    Returns:
        :class:`SampleSets`; a curve never has fewer points than ``picks``.
    """
    if k_max < 1:
        raise ValueError(f"sample_sets: k_max must be >= 1, got {k_max}")
    k = sampler.k
    n = max(k, k_max)
    if isinstance(sampler, AllSamplers):
        return _all(sampler, heatmap, n, exact_curve)
    if isinstance(sampler, MRSampler):
        big = mr_sample(heatmap, n, sampler.resolution_m, sampler.radius_m, sampler.upsample)
        return SampleSets({"mr": big[:, :k]}, {"mr": big})
    if isinstance(sampler, NMSSampler):
        big = nms_sample(heatmap, n, sampler.resolution_m, sampler.radius_m)
        return SampleSets({"nms": big[:, :k]}, {"nms": big})
    if isinstance(sampler, FDESampler):
        label = f"fde_L{sampler.iterations}"
        small = _fde(sampler, heatmap, k)[-1]
        big = _fde(sampler, heatmap, n)[-1] if n > k and exact_curve else small
        return SampleSets({label: small}, {label: big})
    if isinstance(sampler, KMeansSampler):
        small = _kmeans(sampler, heatmap, k)
        big = _kmeans(sampler, heatmap, n) if n > k and exact_curve else small
        return SampleSets({"kmeans": small}, {"kmeans": big})
    picks = sampler(heatmap)
    return SampleSets(picks, dict(picks))

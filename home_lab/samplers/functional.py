"""Functional sampler API: pure batched functions from heatmaps to endpoints (metres).

Grid convention: every function takes ``heatmap`` (B, H, W) with ``H == W`` and its pixel
side ``resolution_m``, and reads it on the centred grid ``Grid(H, resolution_m)`` of
:mod:`home_lab.geometry` (the paper's output: ``PAPER_OUTPUT_GRID``, 288 px at
0.5 m). Endpoints are (B, K, 2) metres in the target frame (x forward, y left).

* :func:`mr_sample`: the paper's MR sampler (Algorithm 1), exact and incremental;
  :func:`mr_sample_literal` is the slow as-written reference.
* :func:`fde_sample` / :func:`fde_trace`: the paper's FDE sampler (Algorithm 2).
* :func:`nms_sample`, :func:`kmeans_sample`: the Table III baselines.
* :func:`endpoint_probabilities`: trajectory probabilities and expected miss rate.
"""

from __future__ import annotations

from typing import NamedTuple

import torch

from home_lab.samplers.baselines import kmeans_sample, nms_sample
from home_lab.samplers.fde import fde_sample, fde_step, fde_trace
from home_lab.samplers.mr import mr_sample
from home_lab.samplers.mr_literal import mr_sample_literal
from home_lab.samplers.windows import gather_windows, heatmap_grid, normalised, result_dtype

__all__ = [
    "EndpointProbabilities",
    "endpoint_probabilities",
    "fde_sample",
    "fde_step",
    "fde_trace",
    "kmeans_sample",
    "mr_sample",
    "mr_sample_literal",
    "nms_sample",
]


class EndpointProbabilities(NamedTuple):
    """Result of :func:`endpoint_probabilities`.

    Attributes:
        prob: (B, K) heatmap mass within the disk of each endpoint, normalised to sum 1
            over K (uniform 1/K where no endpoint covers any mass).
        miss: (B,) expected miss probability: 1 - mass covered by the union of the disks.
    """

    prob: torch.Tensor
    miss: torch.Tensor


def endpoint_probabilities(
    heatmap: torch.Tensor,
    endpoints: torch.Tensor,
    resolution_m: float,
    radius_m: float = 2.0,
) -> EndpointProbabilities:
    """Trajectory probabilities from the heatmap mass around each endpoint (paper Sec. III-D).

    A pixel is inside an endpoint's disk when its centre is at most ``radius_m`` away (the
    complement of a miss, which is strictly farther than 2 m). Overlapping disks share their
    pixels in ``prob`` but count once in ``miss``.

    Args:
        heatmap: (B, H, W) non-negative heatmap on ``Grid(H, resolution_m)``, any scale
            (normalised here; an all-zero map gives uniform ``prob`` and ``miss`` 1).
        endpoints: (B, K, 2) finite endpoints in metres.
        resolution_m: pixel side (m).
        radius_m: disk radius (m).

    Returns:
        :class:`EndpointProbabilities` in float32 (float64 for a float64 heatmap).
    """
    if endpoints.dim() != 3 or endpoints.shape[-1] != 2 or endpoints.shape[0] != heatmap.shape[0]:
        raise ValueError(
            f"endpoint_probabilities: endpoints must be (B, K, 2) with B = {heatmap.shape[0]}, "
            f"got {tuple(endpoints.shape)}"
        )
    if not bool(torch.isfinite(endpoints).all()):
        raise ValueError("endpoint_probabilities: endpoints must be finite")
    if radius_m <= 0:
        raise ValueError(f"endpoint_probabilities: radius_m must be positive, got {radius_m}")
    grid = heatmap_grid(heatmap, resolution_m, max(endpoints.shape[1], 1), "endpoint_probabilities")
    b, k, _ = endpoints.shape
    if b == 0:
        empty = torch.zeros(0, dtype=result_dtype(heatmap), device=heatmap.device)
        return EndpointProbabilities(empty.view(0, k), empty)
    mass = normalised(heatmap).contiguous()
    c = endpoints.to(torch.float64)
    reach = radius_m / resolution_m
    colrow = grid.to_pixels_t(c)
    col0 = torch.ceil(colrow[..., 0] - reach).to(torch.int64)
    row0 = torch.ceil(colrow[..., 1] - reach).to(torch.int64)
    n = int(2 * reach) + 2
    raw, _, inside = gather_windows(mass, row0, col0, n)  # (B, K, n, n)
    ar = torch.arange(n, device=heatmap.device)
    cols = (col0[..., None, None] + ar[None, :]).expand(*inside.shape)
    rows = (row0[..., None, None] + ar[:, None]).expand(*inside.shape)
    pos = grid.to_metres_t(torch.stack([cols, rows], dim=-1).to(torch.float64))
    d = torch.linalg.vector_norm(pos[..., None, :] - c[:, None, None, None], dim=-1)  # (B,K,n,n,K')
    within = (d <= radius_m) & inside[..., None]
    own = within.diagonal(dim1=1, dim2=-1).movedim(-1, 1)  # (B, K, n, n)
    earlier = torch.ones(k, k, dtype=torch.bool, device=heatmap.device).tril(-1)  # k' < k
    first = own & ~(within & earlier[None, :, None, None, :]).any(dim=-1)
    p = torch.where(inside, raw, torch.zeros((), dtype=raw.dtype, device=raw.device))
    covered = torch.where(own, p, 0.0).sum(dim=(-2, -1))  # (B, K)
    union = torch.where(first, p, 0.0).sum(dim=(-3, -2, -1))  # (B,)
    total = covered.sum(dim=1, keepdim=True)
    prob = torch.where(total > 0, covered / total.clamp_min(1e-300), 1.0 / max(k, 1))
    miss = (1.0 - union).clamp(0.0, 1.0)
    return EndpointProbabilities(prob.to(result_dtype(heatmap)), miss.to(result_dtype(heatmap)))

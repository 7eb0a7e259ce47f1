"""The paper's FDE sampler (Algorithm 2), started from the MR points.

The heatmap is the discrete distribution (x_i, p_i) of its pixel centres (original grid,
normalised). Each iteration moves every centroid ``c_k`` to

    c_k <- sum_i 1[d_ik <= 3 m] (p_i / d_ik) (m_i / d_ik) x_i / N_k,

``d_ik = ||x_i - c_k||``, ``m_i = min_k' d_ik'``, ``N_k`` the same sum without ``x_i``. For
pixels in the cell of ``c_k`` the weight is ``p_i / d_ik``: a Weiszfeld step towards the
weighted geometric median of the cell, which is why the update lowers the expected FDE.

The ``d_ik = 0`` case (a centroid exactly on a pixel centre, where the weight is infinite) is
handled as Vardi & Zhang (2000) handle it for Weiszfeld: with ``eta`` the mass of that pixel,
``T`` the update from all other pixels and ``r = N_k ||T - c_k||`` the pull of the others,
the centroid stays if ``r <= eta`` and moves to ``(1 - eta / r) T + (eta / r) c_k``
otherwise. A centroid with no mass within 3 m stays where it is, and a centroid whose update
would land on another centroid (closer than 1e-6 m) keeps its previous position, so the K
points stay distinct and finite.
"""

from __future__ import annotations

import torch

from home_lab.geometry import Grid
from home_lab.samplers.mr import mr_sample
from home_lab.samplers.windows import (
    COINCIDENT_M,
    gather_windows,
    heatmap_grid,
    keep_distinct,
    normalised,
    result_dtype,
)


def _neighbourhood(
    mass: torch.Tensor, grid: Grid, centroids: torch.Tensor, radius_m: float
) -> tuple[torch.Tensor, torch.Tensor]:
    """Pixels that may lie within ``radius_m`` of each centroid.

    Args:
        mass: (B, H, W) float64 normalised heatmap.
        grid: its grid.
        centroids: (B, K, 2) float64 metres.
        radius_m: neighbourhood radius.

    Returns:
        mass (B, K, n, n) of the window pixels (0 outside the image) and their centres
        (B, K, n, n, 2) in metres.
    """
    reach = radius_m / grid.resolution_m
    colrow = grid.to_pixels_t(centroids)  # (B, K, 2)
    col0 = torch.ceil(colrow[..., 0] - reach).to(torch.int64)
    row0 = torch.ceil(colrow[..., 1] - reach).to(torch.int64)
    n = int(2 * reach) + 2
    raw, _, inside = gather_windows(mass, row0, col0, n)
    ar = torch.arange(n, device=mass.device)
    cols = (col0[..., None, None] + ar[None, :]).expand(*inside.shape)
    rows = (row0[..., None, None] + ar[:, None]).expand(*inside.shape)
    pos = grid.to_metres_t(torch.stack([cols, rows], dim=-1).to(torch.float64))
    return torch.where(inside, raw, torch.zeros((), dtype=raw.dtype, device=raw.device)), pos


def fde_step(
    mass: torch.Tensor, grid: Grid, centroids: torch.Tensor, neighbourhood_m: float = 3.0
) -> torch.Tensor:
    """One iteration of the FDE update (see the module docstring).

    Args:
        mass: (B, H, W) float64 normalised heatmap on ``grid``.
        grid: the heatmap grid.
        centroids: (B, K, 2) float64 metres.
        neighbourhood_m: the 3 m neighbourhood radius.

    Returns:
        (B, K, 2) float64 updated centroids.
    """
    p, pos = _neighbourhood(mass, grid, centroids, neighbourhood_m)  # (B,K,n,n), (B,K,n,n,2)
    diff = pos[..., None, :] - centroids[:, None, None, None, :, :]  # (B, K, n, n, K', 2)
    d_all = torch.linalg.vector_norm(diff, dim=-1)  # (B, K, n, n, K')
    nearest = d_all.min(dim=-1).values  # m_i
    d_own = d_all.diagonal(dim1=1, dim2=-1).movedim(-1, 1)  # (B, K, n, n)
    coincident = d_own <= COINCIDENT_M
    use = (d_own <= neighbourhood_m) & ~coincident & (p > 0)
    safe_d = torch.where(use, d_own, torch.ones_like(d_own))
    w = torch.where(use, p * nearest / safe_d**2, torch.zeros_like(p))
    total = w.sum(dim=(-2, -1))  # (B, K)
    pulled = (w[..., None] * pos).sum(dim=(-3, -2)) / total.clamp_min(1e-300)[..., None]
    target = torch.where(total[..., None] > 0, pulled, centroids)
    eta = torch.where(coincident, p, torch.zeros_like(p)).sum(dim=(-2, -1))
    pull = total * torch.linalg.vector_norm(target - centroids, dim=-1)
    gamma = torch.where(pull > 0, (eta / pull.clamp_min(1e-300)).clamp(max=1.0), 1.0)
    moved = (1.0 - gamma)[..., None] * target + gamma[..., None] * centroids
    return keep_distinct(moved, centroids)


def fde_trace(
    heatmap: torch.Tensor,
    k: int,
    resolution_m: float,
    iterations: int,
    radius_m: float = 1.8,
    upsample: int = 2,
    neighbourhood_m: float = 3.0,
) -> torch.Tensor:
    """FDE sampling recording the points after every iteration, in one pass.

    Args:
        heatmap: (B, H, W) non-negative heatmap on ``Grid(H, resolution_m)``.
        k: number of endpoints K.
        resolution_m: pixel side (m).
        iterations: L >= 0.
        radius_m: MR disk radius (m) of the initialisation.
        upsample: MR upsampling factor of the initialisation.
        neighbourhood_m: the FDE neighbourhood radius (m).

    Returns:
        (L + 1, B, K, 2) endpoints in metres, float32 (float64 for a float64 heatmap);
        entry ``l`` is FDE with L = l (entry 0: the MR points). Degenerate maps: see the
        module docstring and :func:`~home_lab.samplers.mr.mr_sample`.
    """
    grid = heatmap_grid(heatmap, resolution_m, k, "fde_sample")
    if iterations < 0:
        raise ValueError(f"fde_sample: iterations must be >= 0, got {iterations}")
    if neighbourhood_m <= 0:
        raise ValueError(f"fde_sample: neighbourhood_m must be positive, got {neighbourhood_m}")
    c = mr_sample(heatmap, k, resolution_m, radius_m, upsample).to(torch.float64)
    if heatmap.shape[0] == 0:
        return c.expand(iterations + 1, -1, -1, -1).to(result_dtype(heatmap))
    mass = normalised(heatmap).contiguous()
    trace = [c]
    for _ in range(iterations):
        c = fde_step(mass, grid, c, neighbourhood_m)
        trace.append(c)
    return torch.stack(trace).to(result_dtype(heatmap))


def fde_sample(
    heatmap: torch.Tensor,
    k: int,
    resolution_m: float,
    iterations: int,
    radius_m: float = 1.8,
    upsample: int = 2,
    neighbourhood_m: float = 3.0,
) -> torch.Tensor:
    """The paper's FDE sampler with L = ``iterations``: (B, K, 2) metres.

    Same arguments as :func:`fde_trace`, of which this is the last entry.
    """
    return fde_trace(heatmap, k, resolution_m, iterations, radius_m, upsample, neighbourhood_m)[-1]

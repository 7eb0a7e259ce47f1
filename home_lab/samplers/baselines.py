"""The two samplers HOME compares against (paper Table III): pixel NMS and KMeans.

Both work on the heatmap's own grid (no upsampling).

* :func:`nms_sample` ranks pixels by value and keeps a pixel only if its centre is at least
  ``radius_m`` from every pixel kept before (non-maximum suppression).
* :func:`kmeans_sample` runs probability-weighted Lloyd iterations over all pixel centres,
  started from the NMS points.

Ties and degenerate maps: equal values go in row-major order; once only zero pixels are
left (an all-zero map, a single hot pixel, K above the number of non-zero pixels), NMS
takes the unsuppressed zero pixels nearest the grid centre (the target). NMS raises
``ValueError`` if suppression leaves fewer than K pixels. KMeans keeps a centroid whose
cluster carries no mass where it is, and a centroid that would land on another one
(closer than 1e-6 m) keeps its previous position, so its K points stay distinct.
"""

from __future__ import annotations

import math

import torch

from home_lab.geometry import Grid
from home_lab.samplers.windows import (
    centre_distance,
    disk_half_heights,
    disk_mask,
    fallback_key,
    heatmap_grid,
    keep_distinct,
    normalised,
    result_dtype,
    window_index,
)

#: Maps clustered together (bounds the (B, H * W, K) distance tensor).
KMEANS_CHUNK: int = 8


def nms_sample(
    heatmap: torch.Tensor, k: int, resolution_m: float, radius_m: float = 1.8
) -> torch.Tensor:
    """Pixel ranking with non-maximum suppression.

    Args:
        heatmap: (B, H, W) non-negative heatmap on ``Grid(H, resolution_m)``.
        k: number of endpoints K.
        resolution_m: pixel side (m).
        radius_m: suppression radius (m): pixels closer than this to a kept one are dropped.

    Returns:
        (B, K, 2) pixel centres in metres, in decreasing value; float32 (float64 for a
        float64 heatmap).
    """
    grid = heatmap_grid(heatmap, resolution_m, k, "nms_sample")
    if heatmap.shape[0] == 0:
        return torch.zeros(0, k, 2, dtype=result_dtype(heatmap), device=heatmap.device)
    heights = disk_half_heights(radius_m / resolution_m)
    q = len(heights) // 2
    b, h, w = heatmap.shape
    value = torch.nn.functional.pad(heatmap.to(torch.float64), (q,) * 4)
    dist = centre_distance(grid, q, heatmap.device)
    key = fallback_key(value, torch.zeros_like(value, dtype=torch.bool), dist.expand_as(value))
    key = key.contiguous()
    wk = w + 2 * q
    disk = disk_mask(heights, heatmap.device)
    picks = []
    for _ in range(k):
        flat = key.view(b, -1).argmax(dim=1)
        if bool((key.view(b, -1).gather(1, flat[:, None]) == -math.inf).any()):
            raise ValueError(
                f"nms_sample: k={k} exceeds the pixels left after {radius_m} m suppression"
            )
        rows, cols = flat // wk, flat % wk  # padded coordinates
        picks.append(torch.stack([cols - q, rows - q], dim=-1))
        idx = window_index(rows - q, cols - q, 2 * q + 1, wk).view(b, -1)
        win = key.view(b, -1).gather(1, idx).view(b, 2 * q + 1, 2 * q + 1)
        win = win.masked_fill(disk, -math.inf)
        key.view(b, -1).scatter_(1, idx, win.view(b, -1))
    colrow = torch.stack(picks, dim=1).to(torch.float64)
    return grid.to_metres_t(colrow).to(result_dtype(heatmap))


def _lloyd_step(
    mass: torch.Tensor, x: torch.Tensor, y: torch.Tensor, centroids: torch.Tensor
) -> tuple[torch.Tensor, torch.Tensor]:
    """Weighted Lloyd step on a pixel grid (distances built from rows and columns).

    Args:
        mass: (B, H, W) float64 normalised pixel masses.
        x: (W,) float64 pixel-centre x of each column (m).
        y: (H,) float64 pixel-centre y of each row (m).
        centroids: (B, K, 2) float64.

    Returns:
        new centroids (B, K, 2) and assignments (B, H * W) int64 (nearest centroid, the
        first of equal ones).
    """
    b, k, _ = centroids.shape
    dx2 = (x[None, :, None] - centroids[:, None, :, 0]) ** 2  # (B, W, K)
    dy2 = (y[None, :, None] - centroids[:, None, :, 1]) ** 2  # (B, H, K)
    assign = (dx2[:, None] + dy2[:, :, None]).argmin(dim=-1).view(b, -1)  # (B, H * W)
    flat = mass.reshape(b, -1)
    zeros = torch.zeros(b, k, dtype=mass.dtype, device=mass.device)
    weight = zeros.scatter_add(1, assign, flat)
    sx = zeros.scatter_add(1, assign, (mass * x[None, None, :]).reshape(b, -1))
    sy = zeros.scatter_add(1, assign, (mass * y[None, :, None]).reshape(b, -1))
    mean = torch.stack([sx, sy], dim=-1) / weight.clamp_min(1e-300)[..., None]
    return torch.where(weight[..., None] > 0, mean, centroids), assign


def kmeans_sample(
    heatmap: torch.Tensor,
    k: int,
    resolution_m: float,
    iterations: int = 10,
    radius_m: float = 1.8,
    power: float = 1.0,
) -> torch.Tensor:
    """Probability-weighted KMeans over the pixel centres, started from the NMS points.

    Args:
        heatmap: (B, H, W) non-negative heatmap on ``Grid(H, resolution_m)``.
        k: number of endpoints K.
        resolution_m: pixel side (m).
        iterations: maximum number of Lloyd iterations (stops early once no assignment
            changes in the whole batch).
        radius_m: NMS radius of the initialisation (m).
        power: the pixels are weighted by ``heatmap ** power`` (1: the paper's KMeans; above
            1 sharpens the map, so that a diffuse background pulls the centroids less).

    Returns:
        (B, K, 2) centroids in metres, float32 (float64 for a float64 heatmap).
    """
    grid: Grid = heatmap_grid(heatmap, resolution_m, k, "kmeans_sample")
    if iterations < 0:
        raise ValueError(f"kmeans_sample: iterations must be >= 0, got {iterations}")
    if not power > 0:
        raise ValueError(f"kmeans_sample: power must be > 0, got {power}")
    init = nms_sample(heatmap, k, resolution_m, radius_m).to(torch.float64)
    x, y = grid.pixel_centres_t(device=heatmap.device, dtype=torch.float64)
    out = []
    for lo in range(0, heatmap.shape[0], KMEANS_CHUNK):
        mass = normalised(heatmap[lo : lo + KMEANS_CHUNK].clamp_min(0) ** power)
        c, previous = init[lo : lo + KMEANS_CHUNK], None
        for _ in range(iterations):
            new, assign = _lloyd_step(mass, x, y, c)
            c = keep_distinct(new, c)
            if previous is not None and bool((assign == previous).all()):
                break
            previous = assign
        out.append(c)
    return torch.cat(out).to(result_dtype(heatmap)) if out else init.to(result_dtype(heatmap))

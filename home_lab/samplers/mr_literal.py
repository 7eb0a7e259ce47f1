"""The paper's MR sampler exactly as written: a full disk convolution after every pick.

The slow reference of :func:`home_lab.samplers.mr.mr_sample` (same picks, same tie and
no-mass rules) and the baseline of ``bench/bench_samplers.py``.
"""

from __future__ import annotations

import torch
import torch.nn.functional as F

from home_lab.samplers.mr import fine_grid, upsampled_mass
from home_lab.samplers.windows import (
    centre_distance,
    disk_half_heights,
    fallback_key,
    heatmap_grid,
    result_dtype,
)


def mr_sample_literal(
    heatmap: torch.Tensor,
    k: int,
    resolution_m: float,
    radius_m: float = 1.8,
    upsample: int = 2,
    dtype: torch.dtype = torch.float32,
) -> torch.Tensor:
    """The paper's MR sampler as written: a full disk convolution after every pick.

    Same arguments, result and degenerate-case rules as :func:`mr_sample`; ``dtype`` is the
    precision of the map and the convolution. Slow (K full-resolution convolutions); kept
    as the reference and the benchmark baseline.
    """
    grid = heatmap_grid(heatmap, resolution_m, k, "mr_sample_literal")
    fine = fine_grid(grid, upsample)
    if heatmap.shape[0] == 0:
        return torch.zeros(0, k, 2, dtype=result_dtype(heatmap), device=heatmap.device)
    u = upsampled_mass(heatmap, upsample, dtype)
    b, hf, wf = u.shape
    radius_px = radius_m / fine.resolution_m
    heights = disk_half_heights(radius_px)
    r = len(heights) // 2
    off = torch.arange(-r, r + 1, device=u.device, dtype=torch.float64)
    kernel = ((off[:, None] ** 2 + off[None, :] ** 2) < radius_px**2).to(dtype)[None, None]
    dist = centre_distance(fine, 0, u.device)
    rr = torch.arange(hf, device=u.device)[None, :, None]
    cc = torch.arange(wf, device=u.device)[None, None, :]
    blocked = torch.zeros(b, hf, wf, dtype=torch.bool, device=u.device)
    picks = []
    for _ in range(k):
        score = F.conv2d(u[:, None], kernel, padding=r)[:, 0].to(torch.float64)
        key = fallback_key(score, blocked, dist.expand(b, -1, -1))
        flat = key.reshape(b, -1).argmax(dim=1)
        rows, cols = flat // wf, flat % wf
        picks.append(torch.stack([cols, rows], dim=-1))
        d2 = ((rr - rows[:, None, None]) ** 2 + (cc - cols[:, None, None]) ** 2).to(torch.float64)
        inside = d2 < radius_px**2  # (B, Hf, Wf)
        u = u.masked_fill(inside, 0.0)
        blocked |= inside
    colrow = torch.stack(picks, dim=1).to(torch.float64)
    return fine.to_metres_t(colrow).to(result_dtype(heatmap))

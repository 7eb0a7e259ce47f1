"""The paper's MR (miss-rate) sampler: greedy disk-mass maximisation.

Algorithm 1 of the paper: normalise the heatmap, upsample it bilinearly (by 2: 0.5 m -> 0.25 m
per pixel), then K times: integrate it over the disk ``||c - x|| < R`` around every pixel
(R = 1.8 m), pick the argmax ``c_k``, and set the heatmap to zero inside that disk.

:func:`mr_sample` integrates once, then after each pick recomputes the integral only where it
changed (pixels within 2R of the pick), batched;
:func:`~home_lab.samplers.mr_literal.mr_sample_literal` re-convolves the whole map after
every pick, exactly as written, and serves as the slow reference.

Ties and degenerate maps (both functions behave identically):

* several pixels with the same largest positive disk mass: the first in row-major order;
* once no mass is left (an all-zero map from the start, a single hot pixel after its first
  pick, K larger than the mass allows): the next pick is the free pixel nearest the grid
  centre (the target's position), a pixel being free when it lies outside the disks of all
  earlier picks. So K picks are always distinct, finite, and at least R apart when placed
  by this rule.
"""

from __future__ import annotations

import math

import torch
import torch.nn.functional as F

from home_lab.geometry import Grid
from home_lab.samplers.windows import (
    centre_distance,
    disk_half_heights,
    disk_mask,
    disk_sum_valid,
    fallback_key,
    gather_windows,
    heatmap_grid,
    normalised,
    result_dtype,
    window_index,
)


def upsampled_mass(heatmap: torch.Tensor, upsample: int, dtype: torch.dtype) -> torch.Tensor:
    """(B, H, W) heatmap -> (B, sH, sW) map upsampled bilinearly (align_corners=False).

    The heatmap is normalised to unit mass in ``dtype``, then upsampled in ``dtype``; the
    result lives on ``Grid(H, resolution_m).upsampled(upsample)``.
    """
    if upsample < 1:
        raise ValueError(f"mr_sample: upsample must be an integer >= 1, got {upsample}")
    p = normalised(heatmap, dtype)
    if upsample == 1:
        return p
    return F.interpolate(p[:, None], scale_factor=upsample, mode="bilinear")[:, 0]


def fine_grid(grid: Grid, upsample: int) -> Grid:
    """The grid of the heatmap upsampled by ``upsample`` (metres stay exact)."""
    return grid.upsampled(upsample) if upsample > 1 else grid


#: Side (fine pixels) of the tiles whose mass bounds the disk integral (pruned path).
TILE_PX: int = 16
#: Tiles per map whose disk integrals are computed exactly, tried in turn (pruned path);
#: maps still unproven after the last try are redone on the whole map.
ACTIVE_TILES: tuple[int, ...] = (48, 192)
#: Maps processed together on CPU (keeps the working set in cache).
CPU_CHUNK: int = 4


def _greedy(
    mass: torch.Tensor,
    key: torch.Tensor,
    dist: torch.Tensor,
    heights: list[int],
    k: int,
) -> tuple[torch.Tensor, torch.Tensor]:
    """K greedy picks with incremental updates of the selection key.

    Args:
        mass: (B, Hf, Wf) float64 upsampled mass; its picked disks are zeroed in place.
        key: (B, Hf + 4r, Wf + 4r) float64 selection key (:func:`fallback_key`), padded by
            2r with -inf; updated in place.
        dist: (Hf + 4r, Wf + 4r) float64 distance to the grid centre, padded with inf.
        heights: disk half heights (r = len // 2).
        k: number of picks.

    Returns:
        picks (B, K, 2) int64 (col, row) fine pixels, and (B, K) float64 key value of each
        pick (its disk mass when positive).
    """
    b = mass.shape[0]
    r = len(heights) // 2
    wk = key.shape[-1]
    disk = disk_mask(heights, mass.device)
    disk_in_mass = F.pad(disk, (2 * r,) * 4)  # (6r + 1)^2 window, disk at its centre
    disk_in_key = F.pad(disk, (r,) * 4)  # (4r + 1)^2 window
    blocked = torch.zeros_like(key, dtype=torch.bool)
    zero = torch.zeros((), dtype=mass.dtype, device=mass.device)
    picks, values = [], []
    for step in range(k):
        flat = key.view(b, -1).argmax(dim=1)  # first (row-major) of equal maxima
        best = key.view(b, -1).gather(1, flat[:, None])[:, 0]
        rows, cols = flat // wk - 2 * r, flat % wk - 2 * r  # (B,) fine pixel of the pick
        picks.append(torch.stack([cols, rows], dim=-1))
        values.append(best)
        if step == k - 1:
            break
        # zero the disk in the mass map (amin: clamped duplicates never undo a zero)
        raw, idx, inside = gather_windows(
            mass, (rows - 3 * r)[:, None], (cols - 3 * r)[:, None], 6 * r + 1
        )
        src = torch.where(disk_in_mass & inside, zero, raw)
        mass.view(b, -1).scatter_reduce_(1, idx, src.view(b, -1), reduce="amin")
        win = torch.where(inside & ~disk_in_mass, raw, zero)[:, 0]  # (B, 6r + 1, 6r + 1)
        # new disk masses of the pixels within 2r of the pick
        new_score = disk_sum_valid(win, heights)  # (B, 4r + 1, 4r + 1)
        kidx = window_index(rows, cols, 4 * r + 1, wk).view(b, -1)
        blk = blocked.view(b, -1).gather(1, kidx).view_as(new_score) | disk_in_key
        blocked.view(b, -1).scatter_(1, kidx, blk.view(b, -1))
        new_key = fallback_key(new_score, blk, dist.view(-1)[kidx].view_as(new_score))
        key.view(b, -1).scatter_(1, kidx, new_key.view(b, -1))
    return torch.stack(picks, dim=1), torch.stack(values, dim=1)


def _full_key(mass: torch.Tensor, dist: torch.Tensor, heights: list[int]) -> torch.Tensor:
    """(B, Hf + 4r, Wf + 4r) key from the disk integral of the whole map."""
    r = len(heights) // 2
    score = F.pad(disk_sum_valid(F.pad(mass, (r,) * 4), heights), (2 * r,) * 4)
    return fallback_key(score, torch.zeros_like(score, dtype=torch.bool), dist.expand_as(score))


def _tile_bounds(mass: torch.Tensor) -> torch.Tensor:
    """(B, nr, nc) upper bound on the disk mass of every pixel of each TILE_PX tile.

    The disks centred in a tile lie in the tile grown by r <= TILE_PX / 2, hence in the
    4 x 4 half tiles around it; the bound is their mass.
    """
    b, hf, wf = mass.shape
    h = TILE_PX // 2
    nr, nc = hf // TILE_PX, wf // TILE_PX
    halves = F.avg_pool2d(mass[:, None], h)[:, 0] * float(h * h)  # (B, 2 nr, 2 nc) sums
    halves = F.pad(halves, (1, 1, 1, 1))
    bound = halves[:, 0 : 2 * nr : 2, 0 : 2 * nc : 2].clone()
    for i, j in [(i, j) for i in range(4) for j in range(4)][1:]:
        bound += halves[:, i : i + 2 * nr : 2, j : j + 2 * nc : 2]
    return bound


def _tile_scores(
    mass: torch.Tensor, row0: torch.Tensor, col0: torch.Tensor, side: int, heights: list[int]
) -> torch.Tensor:
    """(B, M, side, side) exact disk masses of the squares with top-left (row0, col0) (B, M)."""
    r = len(heights) // 2
    b, m = row0.shape
    raw, _, inside = gather_windows(mass, row0 - r, col0 - r, side + 2 * r)
    win = torch.where(inside, raw, torch.zeros((), dtype=mass.dtype, device=mass.device))
    return disk_sum_valid(win.view(b * m, side + 2 * r, side + 2 * r), heights).view(
        b, m, side, side
    )


def _pruned_greedy(
    mass: torch.Tensor, heights: list[int], k: int, active: int
) -> tuple[torch.Tensor, torch.Tensor]:
    """K greedy picks searched only among the ``active`` tiles of largest mass bound.

    A tile's bound (:func:`_tile_bounds`) holds every disk centred in the tile. Zeroing
    only lowers disk masses, so a pick whose value is unique among the candidates and
    exceeds the largest bound of the other tiles is the global row-major argmax. After a
    pick, the 3 x 3 tiles around it (which hold every pixel within 2r of it, 2r <=
    TILE_PX) are rescored.

    Args:
        mass: (B, Hf, Wf) float64 upsampled mass, Hf and Wf multiples of TILE_PX; its
            picked disks are zeroed in place.
        heights: disk half heights.
        k: number of picks.
        active: number of tiles scored exactly.

    Returns:
        picks (B, K, 2) int64 (col, row), and (B,) bool: whether they are proven exact.
    """
    b, hf, wf = mass.shape
    r, t = len(heights) // 2, TILE_PX
    nr, nc = hf // t, wf // t
    n = min(active, nr * nc)
    top = torch.topk(_tile_bounds(mass).view(b, -1), min(n + 1, nr * nc), dim=1)
    outside = top.values[:, n] if n < nr * nc else torch.zeros_like(top.values[:, 0])
    tile_r, tile_c = top.indices[:, :n] // nc, top.indices[:, :n] % nc  # (B, N)
    slot = torch.full((b, nr * nc), n, dtype=torch.int64, device=mass.device)  # n = dummy
    slot.scatter_(1, top.indices[:, :n], torch.arange(n, device=mass.device).expand(b, -1))
    key = torch.full((b, n + 1, t, t), -math.inf, dtype=mass.dtype, device=mass.device)
    key[:, :n] = _tile_scores(mass, tile_r * t, tile_c * t, t, heights)
    disk = disk_mask(heights, mass.device)
    zero = torch.zeros((), dtype=mass.dtype, device=mass.device)
    near = torch.arange(-1, 2, device=mass.device)
    ok = torch.ones(b, dtype=torch.bool, device=mass.device)
    picks = []
    for step in range(k):
        flat = key.view(b, -1).argmax(dim=1)
        best = key.view(b, -1).gather(1, flat[:, None])  # (B, 1)
        ok &= (best[:, 0] > outside * (1.0 + 1e-9)) & ((key.view(b, -1) == best).sum(1) == 1)
        s, pix = flat // (t * t), flat % (t * t)
        rows = tile_r.gather(1, s[:, None])[:, 0] * t + pix // t
        cols = tile_c.gather(1, s[:, None])[:, 0] * t + pix % t
        picks.append(torch.stack([cols, rows], dim=-1))
        if step == k - 1:
            break
        raw, idx, inside = gather_windows(mass, (rows - r)[:, None], (cols - r)[:, None], 2 * r + 1)
        src = torch.where(disk & inside, zero, raw)
        mass.view(b, -1).scatter_reduce_(1, idx, src.view(b, -1), reduce="amin")
        pr, pc = rows // t, cols // t
        score = _tile_scores(mass, ((pr - 1) * t)[:, None], ((pc - 1) * t)[:, None], 3 * t, heights)
        score = score.view(b, 3, t, 3, t).permute(0, 1, 3, 2, 4).reshape(b, 9, t * t)
        nbr_r = (pr[:, None] + near[None, :])[:, :, None].expand(-1, 3, 3).reshape(b, 9)
        nbr_c = (pc[:, None] + near[None, :])[:, None, :].expand(-1, 3, 3).reshape(b, 9)
        valid = (nbr_r >= 0) & (nbr_r < nr) & (nbr_c >= 0) & (nbr_c < nc)
        tid = nbr_r.clamp(0, nr - 1) * nc + nbr_c.clamp(0, nc - 1)
        dst = torch.where(valid, slot.gather(1, tid), n)  # (B, 9)
        key.view(b, n + 1, t * t).scatter_(1, dst[:, :, None].expand(-1, -1, t * t), score)
        key[:, n] = -math.inf
    return torch.stack(picks, dim=1), ok


def mr_sample(
    heatmap: torch.Tensor,
    k: int,
    resolution_m: float,
    radius_m: float = 1.8,
    upsample: int = 2,
) -> torch.Tensor:
    """Greedy MR sampling (paper Algorithm 1), incremental and batched.

    The disk integral is computed exactly on the tiles of largest mass first; a map whose
    picks cannot be proven to be the global argmax that way (a flat map, say) is redone
    with the integral of the whole map. Either way the picks are those of
    :func:`~home_lab.samplers.mr_literal.mr_sample_literal`.

    Args:
        heatmap: (B, H, W) non-negative heatmap (any scale) on ``Grid(H, resolution_m)``.
        k: number of endpoints K.
        resolution_m: heatmap pixel side (m).
        radius_m: disk radius R (m); a pixel is inside when its centre is closer than R.
        upsample: integer bilinear upsampling factor before integrating.

    Returns:
        (B, K, 2) endpoints in metres (target frame), in pick order, float32 (float64 for a
        float64 heatmap). They are centres of pixels of
        ``Grid(H, resolution_m).upsampled(upsample)``. See the module docstring for ties and
        maps without enough mass.
    """
    grid = heatmap_grid(heatmap, resolution_m, k, "mr_sample")
    fine = fine_grid(grid, upsample)
    heights = disk_half_heights(radius_m / fine.resolution_m)
    r = len(heights) // 2
    dist = centre_distance(fine, 2 * r, heatmap.device)
    pruned = 2 * r <= TILE_PX and fine.size_px % TILE_PX == 0  # (so r <= TILE_PX / 2)
    chunk = heatmap.shape[0] if heatmap.is_cuda else CPU_CHUNK
    picks = torch.zeros(heatmap.shape[0], k, 2, dtype=torch.int64, device=heatmap.device)
    for lo in range(0, heatmap.shape[0], chunk):
        part = heatmap[lo : lo + chunk]
        todo = torch.arange(part.shape[0], device=part.device)
        for active in ACTIVE_TILES if pruned else ():
            if todo.numel() == 0:
                break
            mass = upsampled_mass(part[todo], upsample, torch.float64).contiguous()
            found, ok = _pruned_greedy(mass, heights, k, active)
            picks[lo + todo[ok]] = found[ok]
            todo = todo[~ok]
        for i in todo.tolist():  # the whole map, one map at a time
            mass = upsampled_mass(part[i : i + 1], upsample, torch.float64).contiguous()
            key = _full_key(mass, dist, heights)
            picks[lo + i] = _greedy(mass, key, dist, heights, k)[0][0]
    return fine.to_metres_t(picks.to(torch.float64)).to(result_dtype(heatmap))

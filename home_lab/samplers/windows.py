"""Shared pieces of the samplers: input checks, disks, window gather/scatter.

Every sampler takes a heatmap ``(B, H, W)`` with ``H == W`` and its pixel side
``resolution_m``; the heatmap's grid is the centred :class:`~home_lab.geometry.Grid`
``Grid(H, resolution_m)`` (the target at the centre of pixel ``(H // 2, H // 2)``), and every
metres <-> pixels conversion goes through that grid (or ``grid.upsampled(s)`` for the
upsampled MR map). Nothing here knows another pixel convention.
"""

from __future__ import annotations

import math

import torch

from home_lab.geometry import Grid

#: Distance (m) below which a pixel centre counts as lying exactly on an endpoint.
COINCIDENT_M: float = 1e-6


def heatmap_grid(heatmap: torch.Tensor, resolution_m: float, k: int, func: str) -> Grid:
    """Validate a heatmap batch and return its centred grid.

    Args:
        heatmap: (B, H, W) non-negative finite values, any scale, ``H == W``.
        resolution_m: pixel side in metres.
        k: number of endpoints requested.
        func: name of the calling function, for error messages.

    Returns:
        ``Grid(H, resolution_m)``.

    Raises:
        ValueError: on a wrong shape, negative or non-finite values, or ``k < 1``.
    """
    if heatmap.dim() != 3 or heatmap.shape[-1] != heatmap.shape[-2]:
        raise ValueError(f"{func}: heatmap must be (B, H, W) with H == W, got {heatmap.shape}")
    if not heatmap.is_floating_point():
        raise ValueError(f"{func}: heatmap must be a floating tensor, got {heatmap.dtype}")
    if k < 1:
        raise ValueError(f"{func}: k must be >= 1, got {k}")
    # a NaN or inf anywhere makes the sum non-finite; a negative value shows in the minimum
    if heatmap.numel() and not bool(torch.isfinite(heatmap.sum()) & (heatmap.amin() >= 0)):
        raise ValueError(f"{func}: heatmap must be finite and non-negative")
    return Grid(int(heatmap.shape[-1]), float(resolution_m))


def result_dtype(heatmap: torch.Tensor) -> torch.dtype:
    """Dtype of returned endpoints: float64 for a float64 heatmap, else float32.

    (Half-precision heatmaps would round metres: bfloat16 cannot hold 71.875.)
    """
    return torch.float64 if heatmap.dtype == torch.float64 else torch.float32


def normalised(heatmap: torch.Tensor, dtype: torch.dtype = torch.float64) -> torch.Tensor:
    """(B, H, W) heatmap in ``dtype`` scaled to unit mass per map (an all-zero map stays zero)."""
    h = heatmap.to(dtype)
    total = h.sum(dim=(-2, -1), keepdim=True)
    return h * torch.where(total > 0, 1.0 / total.clamp_min(torch.finfo(dtype).tiny), 1.0)


def disk_half_heights(radius_px: float) -> list[int]:
    """Column half heights of the pixel disk ``{(dy, dx): dy^2 + dx^2 < radius_px^2}``.

    Returns:
        ``h`` with ``len(h) = 2 r + 1``: column ``dx = j - r`` of the disk holds the rows
        ``|dy| <= h[j]``; ``r`` is the largest ``|dx|`` inside the disk.
    """
    if radius_px <= 0:
        raise ValueError(f"disk radius must be positive, got {radius_px} px")
    r2 = radius_px * radius_px
    r = math.ceil(radius_px) - 1 if float(radius_px).is_integer() else math.floor(radius_px)
    heights = []
    for dx in range(-r, r + 1):
        h = math.floor(math.sqrt(r2 - dx * dx))
        while h * h + dx * dx >= r2:
            h -= 1
        heights.append(h)
    return heights


def disk_mask(half_heights: list[int], device: torch.device) -> torch.Tensor:
    """(2r+1, 2r+1) bool disk, centre at ``(r, r)``, rows = dy, cols = dx."""
    r = len(half_heights) // 2
    d = torch.arange(-r, r + 1, device=device)
    h = torch.tensor(half_heights, device=device)
    return d[:, None].abs() <= h[None, :]


def disk_sum_valid(x: torch.Tensor, half_heights: list[int]) -> torch.Tensor:
    """Sum of ``x`` over the pixel disk around every pixel ('valid' correlation).

    Each column of the disk is a vertical box; boxes of growing half height are built by
    adding two shifted rows at a time, then the 2r + 1 columns are added left to right. The
    order of the additions depends only on the disk, never on the size of ``x``, so a window
    gives bit for bit the values of the whole map. Equal to ``conv2d(x, disk)`` without
    padding, to rounding.

    Args:
        x: (N, h + 2r, w + 2r).
        half_heights: from :func:`disk_half_heights` (``r = len // 2``).

    Returns:
        (N, h, w).
    """
    r = len(half_heights) // 2
    _, hp, wp = x.shape
    h, w = hp - 2 * r, wp - 2 * r
    box = x[:, r : r + h]
    boxes = {0: box}
    for t in range(1, max(half_heights) + 1):
        box = box + x[:, r - t : r - t + h] + x[:, r + t : r + t + h]
        boxes[t] = box
    out = boxes[half_heights[0]][:, :, 0:w].clone()
    for j in range(1, 2 * r + 1):
        out += boxes[half_heights[j]][:, :, j : j + w]
    return out


def gather_windows(
    img: torch.Tensor, row0: torch.Tensor, col0: torch.Tensor, n: int
) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
    """Read ``n x n`` windows of a batch of images, clamping positions to the image.

    Args:
        img: (B, H, W) images.
        row0: (B, M) int64 top rows (may be negative or beyond the image).
        col0: (B, M) int64 left columns.
        n: window side.

    Returns:
        raw values (B, M, n, n) read at the clamped positions, their flat indices
        (B, M * n * n) into ``img.view(B, -1)``, and the (B, M, n, n) bool mask of pixels
        inside the image (use it to zero the others, or to write back with a reduction).
    """
    b, h, w = img.shape
    ar = torch.arange(n, device=img.device)
    rows = row0[..., None, None] + ar[:, None]  # (B, M, n, 1)
    cols = col0[..., None, None] + ar[None, :]  # (B, M, 1, n)
    inside = (rows >= 0) & (rows < h) & (cols >= 0) & (cols < w)
    idx = (rows.clamp(0, h - 1) * w + cols.clamp(0, w - 1)).reshape(b, -1)
    vals = img.reshape(b, -1).gather(1, idx).view(inside.shape)
    return vals, idx, inside


def window_index(row0: torch.Tensor, col0: torch.Tensor, n: int, width: int) -> torch.Tensor:
    """Flat indices of the ``n x n`` windows with top-left ``(row0, col0)``.

    Args:
        row0: (B, ...) int64 top rows.
        col0: (B, ...) int64 left columns.
        n: window side.
        width: row length of the flattened image.

    Returns:
        (B, ..., n, n) int64 indices into the flattened image.
    """
    ar = torch.arange(n, device=row0.device)
    rows = row0[..., None, None] + ar[:, None]
    cols = col0[..., None, None] + ar[None, :]
    return rows * width + cols


def centre_distance(grid: Grid, pad: int, device: torch.device) -> torch.Tensor:
    """(H + 2 pad, W + 2 pad) float64 distance (m) of each pixel centre to the grid centre.

    Padding pixels (outside the image) are ``+inf``, which keeps them out of every argmax.
    """
    x, y = grid.pixel_centres_t(device=device, dtype=torch.float64)
    d = torch.sqrt(y[:, None] ** 2 + x[None, :] ** 2)
    return torch.nn.functional.pad(d, (pad, pad, pad, pad), value=math.inf)


def fallback_key(score: torch.Tensor, blocked: torch.Tensor, dist: torch.Tensor) -> torch.Tensor:
    """Selection key: positive scores first, then free pixels nearest the centre.

    Args:
        score: (...) float64 scores (mass), >= 0.
        blocked: (...) bool, pixels that may not be chosen once no mass is left.
        dist: (...) float64 distance to the grid centre (inf outside the image).

    Returns:
        (...) float64 key whose argmax is the next pick: ``score`` where positive (and inside
        the image), else ``-(1 + dist)`` for free pixels, else ``-inf``.
    """
    free = torch.where(blocked, torch.full_like(dist, -math.inf), -(1.0 + dist))
    return torch.where((score > 0) & torch.isfinite(dist), score, free)


def keep_distinct(new: torch.Tensor, old: torch.Tensor) -> torch.Tensor:
    """(B, K, 2) ``new`` points, except that one landing on an earlier point keeps ``old``.

    A point clashes when it is closer than :data:`COINCIDENT_M` to a point of lower index
    (after that point's own correction); ``old`` is assumed distinct.
    """
    out = new.clone()
    for j in range(1, new.shape[1]):
        d = torch.linalg.vector_norm(out[:, :j] - out[:, j : j + 1], dim=-1)  # (B, j)
        out[:, j] = torch.where((d < COINCIDENT_M).any(dim=1)[:, None], old[:, j], out[:, j])
    return out

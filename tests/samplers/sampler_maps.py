"""Independent numpy helpers of the sampler tests: grids, synthetic heatmaps, upsampling."""

from __future__ import annotations

import numpy as np


def pixel_centres(size: int, resolution_m: float) -> tuple[np.ndarray, np.ndarray]:
    """x of each column and y of each row (m) of a centred grid, written out independently."""
    c = size // 2
    idx = np.arange(size, dtype=np.float64)
    return (idx - c) * resolution_m, -(idx - c) * resolution_m


def gaussian_mixture(
    rng: np.random.Generator,
    size: int,
    resolution_m: float,
    modes: int,
    sigma_m: tuple[float, float],
    floor: float = 1e-5,
) -> np.ndarray:
    """(size, size) float64 sum of random Gaussian bumps plus a small positive floor."""
    x, y = pixel_centres(size, resolution_m)
    half = 0.35 * size * resolution_m
    out = np.full((size, size), floor)
    for _ in range(modes):
        cx, cy = rng.uniform(-half, half, 2)
        s = rng.uniform(*sigma_m)
        w = rng.uniform(0.2, 1.0)
        out += w * np.exp(-((x[None, :] - cx) ** 2 + (y[:, None] - cy) ** 2) / (2 * s * s))
    return out


def upsample2(p: np.ndarray) -> np.ndarray:
    """Bilinear x2, half-pixel centres, edges clamped (torch align_corners=False)."""

    def axis(n: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        src = np.maximum((np.arange(2 * n) + 0.5) / 2 - 0.5, 0.0)
        i0 = np.floor(src).astype(int)
        return i0, np.minimum(i0 + 1, n - 1), src - i0

    r0, r1, lr = axis(p.shape[0])
    c0, c1, lc = axis(p.shape[1])
    rows = p[r0] * (1 - lr)[:, None] + p[r1] * lr[:, None]
    return rows[:, c0] * (1 - lc) + rows[:, c1] * lc

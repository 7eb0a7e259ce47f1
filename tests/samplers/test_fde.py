"""FDE sampler: the paper's update against numpy, the d = 0 case, the MR/FDE trade-off."""

from __future__ import annotations

import numpy as np
import torch
from sampler_maps import gaussian_mixture, pixel_centres

from home_lab.geometry import Grid
from home_lab.samplers import endpoint_probabilities, fde_sample, fde_trace, mr_sample
from home_lab.samplers.fde import fde_step


def numpy_fde(p: np.ndarray, c: np.ndarray, iterations: int, res: float) -> list[np.ndarray]:
    """Algorithm 2 over all pixels, written from the paper (no coincident pixels here)."""
    x, y = pixel_centres(p.shape[0], res)
    pts = np.stack(np.meshgrid(x, y), -1).reshape(-1, 2)
    w = p.reshape(-1) / p.sum()
    out = [c.copy()]
    for _ in range(iterations):
        d = np.linalg.norm(pts[:, None] - c[None], axis=-1)
        m = d.min(axis=1)
        new = c.copy()
        for k in range(len(c)):
            sel = d[:, k] <= 3.0
            coef = w[sel] / d[sel, k] * m[sel] / d[sel, k]
            new[k] = (coef[:, None] * pts[sel]).sum(0) / coef.sum()
        c = new
        out.append(c.copy())
    return out


def expected_min_fde(p: np.ndarray, c: np.ndarray, res: float) -> float:
    x, y = pixel_centres(p.shape[0], res)
    pts = np.stack(np.meshgrid(x, y), -1).reshape(-1, 2)
    d = np.linalg.norm(pts[:, None] - c[None], axis=-1).min(axis=1)
    return float((p.reshape(-1) / p.sum() * d).sum())


def test_trace_matches_numpy_algorithm(multimodal: torch.Tensor) -> None:
    h = multimodal.double()
    trace = fde_trace(h, 6, 0.5, 5).numpy()
    np.testing.assert_array_equal(trace[0], mr_sample(h, 6, 0.5).numpy())
    for b in range(h.shape[0]):
        want = numpy_fde(h[b].numpy(), trace[0, b], 5, 0.5)
        for level in range(6):
            np.testing.assert_allclose(trace[level, b], want[level], rtol=0, atol=1e-9)
    for level in (0, 2, 5):
        np.testing.assert_array_equal(fde_sample(h, 6, 0.5, level).numpy(), trace[level])


def test_centroid_on_a_pixel_centre() -> None:
    grid = Grid(16, 0.5)
    mass = torch.zeros(1, 16, 16, dtype=torch.float64)
    mass[0, 8, 8] = 0.7  # pixel (8, 8) is the origin
    mass[0, 8, 10] = 0.3  # 1 m ahead
    c = torch.zeros(1, 1, 2, dtype=torch.float64)
    # pull of the other pixel: N ||T - c|| = (0.3 / 1) * 1 = 0.3 <= eta = 0.7: stays
    torch.testing.assert_close(fde_step(mass, grid, c), c)
    mass[0, 8, 8] = 0.1  # now 0.3 > 0.1: moves (1 - 0.1/0.3) of the way to T = (1, 0)
    moved = fde_step(mass, grid, c)
    torch.testing.assert_close(moved, torch.tensor([[[2.0 / 3.0, 0.0]]], dtype=torch.float64))
    empty = torch.zeros_like(mass)
    torch.testing.assert_close(fde_step(empty, grid, c + 3.3), c + 3.3)  # no mass: stays


def test_iterations_trade_miss_rate_for_fde() -> None:
    rng = np.random.default_rng(11)
    maps = np.stack([gaussian_mixture(rng, 64, 0.5, 3, (0.5, 1.5)) for _ in range(16)])
    h = torch.tensor(maps)
    trace = fde_trace(h, 6, 0.5, 7)
    miss = torch.stack([endpoint_probabilities(h, trace[i], 0.5).miss for i in range(8)])
    fde = np.array(
        [[expected_min_fde(maps[b], trace[i, b].numpy(), 0.5) for b in range(16)] for i in range(8)]
    )
    # the paper's trade-off: every iteration raises the expected miss rate ...
    assert bool((miss.mean(1)[1:] >= miss.mean(1)[:-1]).all())
    # ... and the first ones lower the expected minFDE below the MR points' (L = 0)
    assert fde[1].mean() < fde[0].mean()
    assert (fde[1] < fde[0]).mean() >= 0.75
    assert bool(torch.isfinite(trace).all())
    gaps = torch.cdist(trace[-1], trace[-1]) + torch.eye(6) * 1e9
    assert float(gaps.min()) > 0

"""The heatmap as a probability distribution: where its mass lies against truth and modes.

A heatmap model's forecasts are its sampled endpoints, but its probabilities (and the
KMeans sampler) read the heatmap's mass. Per scene, on the normalised heatmap:

* ``mass_near_truth``: mass within ``radius_m`` (2 m, the miss threshold) of the true
  endpoint. A calibrated heatmap puts about as much mass there as its forecasts hit;
* ``mass_near_modes``: mass within ``radius_m`` of any of the K sampled endpoints (what the
  trajectory probabilities share);
* ``background_mass``: mass farther than ``background_m`` (5 m) from every sampled endpoint
  and from the truth: spread over the map, it pulls KMeans centroids off the modes.

>>> import torch
>>> from home_lab.geometry import Grid
>>> heat = torch.zeros(1, 21, 21); heat[0, 10, 10] = 1.0          # all mass on the target
>>> m = heatmap_mass(heat, Grid(21, 1.0), torch.zeros(1, 2), torch.zeros(1, 1, 2))
>>> float(m["mass_near_truth"][0]), float(m["background_mass"][0])
(1.0, 0.0)
"""

from __future__ import annotations

from typing import Final

import torch

from home_lab.geometry import Grid
from home_lab.types import MISS_THRESHOLD_M

BACKGROUND_M: Final = 5.0


def heatmap_mass(
    heatmap: torch.Tensor,
    grid: Grid,
    truth: torch.Tensor,
    modes: torch.Tensor,
    radius_m: float = MISS_THRESHOLD_M,
    background_m: float = BACKGROUND_M,
) -> dict[str, torch.Tensor]:
    """Mass of the normalised heatmap near the truth, near the modes, and far from both.

    Args:
        heatmap: (B, H, W) non-negative heatmap on ``grid``.
        grid: the heatmap's grid.
        truth: (B, 2) true endpoints, metres (target frame).
        modes: (B, K, 2) sampled endpoints, metres.
        radius_m: the "near" radius (m), pixel centres within it count (inclusive).
        background_m: the "far" distance (m) from every mode and from the truth.

    Returns:
        ``mass_near_truth``, ``mass_near_modes``, ``background_mass``: (B,) float64 in [0, 1].
    """
    if radius_m <= 0 or background_m < radius_m:
        raise ValueError(
            f"heatmap_mass: need 0 < radius_m <= background_m, got {radius_m}, {background_m}"
        )
    mass = heatmap.double()
    mass = mass / mass.sum(dim=(1, 2), keepdim=True).clamp_min(1e-300)  # (B, H, W)
    x, y = grid.pixel_centres_t(device=heatmap.device, dtype=torch.float64)
    px = x[None, None, :]  # (1, 1, W)
    py = y[None, :, None]  # (1, H, 1)

    def distance(points: torch.Tensor) -> torch.Tensor:
        """(B, P, 2) points -> (B, H, W) distance of each pixel centre to the nearest one."""
        best = None
        for j in range(points.shape[1]):
            p = points[:, j].double()
            d = torch.hypot(px - p[:, 0, None, None], py - p[:, 1, None, None])  # (B, H, W)
            best = d if best is None else torch.minimum(best, d)
        assert best is not None
        return best

    d_truth = distance(truth[:, None])
    d_modes = distance(modes)
    return {
        "mass_near_truth": (mass * (d_truth <= radius_m)).sum(dim=(1, 2)),
        "mass_near_modes": (mass * (d_modes <= radius_m)).sum(dim=(1, 2)),
        "background_mass": (mass * ((d_modes > background_m) & (d_truth > background_m))).sum(
            dim=(1, 2)
        ),
    }

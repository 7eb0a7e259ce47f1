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
from home_lab.samplers import endpoint_probabilities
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

    Each is the covered mass of disks (pixel centres within the radius, inclusive) as
    :func:`~home_lab.samplers.endpoint_probabilities` measures it: one minus its ``miss``.

    Args:
        heatmap: (B, H, W) non-negative heatmap on ``grid``.
        grid: the heatmap's grid.
        truth: (B, 2) true endpoints, metres (target frame).
        modes: (B, K, 2) sampled endpoints, metres.
        radius_m: the "near" radius (m).
        background_m: the "far" distance (m) from every mode and from the truth.

    Returns:
        ``mass_near_truth``, ``mass_near_modes``, ``background_mass``: (B,) float64 in [0, 1].
    """
    if radius_m <= 0 or background_m < radius_m:
        raise ValueError(
            f"heatmap_mass: need 0 < radius_m <= background_m, got {radius_m}, {background_m}"
        )
    heat, res = heatmap.double(), grid.resolution_m
    truth = truth.double()[:, None]  # (B, 1, 2)
    modes = modes.double()
    both = torch.cat([modes, truth], dim=1)  # (B, K + 1, 2)
    return {
        "mass_near_truth": 1.0 - endpoint_probabilities(heat, truth, res, radius_m).miss,
        "mass_near_modes": 1.0 - endpoint_probabilities(heat, modes, res, radius_m).miss,
        "background_mass": endpoint_probabilities(heat, both, res, background_m).miss,
    }

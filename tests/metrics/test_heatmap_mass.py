"""The heatmap's mass near the truth, near the modes and far from both, against numpy."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from home_lab.geometry import Grid
from home_lab.metrics.heatmap_mass import heatmap_mass


@pytest.mark.parametrize("resolution_m", [0.5, 1.0], ids=["0.5m", "1m"])
def test_masses_match_a_numpy_reference(resolution_m: float) -> None:
    rng = np.random.default_rng(0)
    grid = Grid(41, resolution_m)
    heat = rng.random((3, 41, 41))
    truth = rng.uniform(-8, 8, (3, 2))
    modes = rng.uniform(-8, 8, (3, 6, 2))
    got = heatmap_mass(torch.tensor(heat), grid, torch.tensor(truth), torch.tensor(modes))
    idx = (np.arange(41) - 20) * resolution_m
    xx, yy = np.meshgrid(idx, -idx)  # rows go down in y
    for b in range(3):
        p = heat[b] / heat[b].sum()
        dt = np.hypot(xx - truth[b, 0], yy - truth[b, 1])
        dm = np.min([np.hypot(xx - m[0], yy - m[1]) for m in modes[b]], axis=0)
        assert float(got["mass_near_truth"][b]) == pytest.approx(p[dt <= 2.0].sum())
        assert float(got["mass_near_modes"][b]) == pytest.approx(p[dm <= 2.0].sum())
        assert float(got["background_mass"][b]) == pytest.approx(p[(dm > 5) & (dt > 5)].sum())


def test_a_uniform_heatmap_is_mostly_background() -> None:
    """Analytic case: on a uniform map the mass near a point is its disk's share of pixels."""
    grid = Grid(101, 1.0)
    m = heatmap_mass(torch.ones(1, 101, 101), grid, torch.zeros(1, 2), torch.zeros(1, 1, 2))
    near = 13 / 101**2  # integer points within radius 2: 1 + 4 + 4 + 4 = 13
    assert float(m["mass_near_truth"][0]) == pytest.approx(near)
    assert float(m["background_mass"][0]) > 0.99
    with pytest.raises(ValueError, match="radius_m"):
        heatmap_mass(
            torch.ones(1, 5, 5), Grid(5, 1.0), torch.zeros(1, 2), torch.zeros(1, 1, 2), 3.0, 1.0
        )

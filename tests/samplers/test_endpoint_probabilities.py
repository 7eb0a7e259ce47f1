"""endpoint_probabilities against a brute-force numpy sum over every pixel."""

from __future__ import annotations

import numpy as np
import pytest
import torch
from sampler_maps import pixel_centres

from home_lab.samplers import endpoint_probabilities


def brute_force(p: np.ndarray, ends: np.ndarray, res: float, radius_m: float):
    x, y = pixel_centres(p.shape[0], res)
    w = p / p.sum() if p.sum() > 0 else p
    inside = [(x[None] - ex) ** 2 + (y[:, None] - ey) ** 2 <= radius_m**2 for ex, ey in ends]
    mass = np.array([w[m].sum() for m in inside])
    prob = mass / mass.sum() if mass.sum() > 0 else np.full(len(ends), 1 / len(ends))
    return prob, 1.0 - w[np.logical_or.reduce(inside)].sum()


def test_matches_brute_force(multimodal: torch.Tensor) -> None:
    rng = np.random.default_rng(0)
    ends = rng.uniform(-13, 13, (multimodal.shape[0], 6, 2))
    ends[:, 1] = ends[:, 0] + 1.0  # overlapping disks count once in the miss
    ends[:, 2] = [0.25, -0.5]  # exactly on pixel centres / edges
    ends[0, 3] = [30.0, 30.0]  # outside the map: covers nothing
    got = endpoint_probabilities(multimodal.double(), torch.tensor(ends), 0.5, 2.0)
    for b in range(multimodal.shape[0]):
        prob, miss = brute_force(multimodal[b].double().numpy(), ends[b], 0.5, 2.0)
        np.testing.assert_allclose(got.prob[b].numpy(), prob, rtol=1e-12, atol=1e-15)
        assert float(got.miss[b]) == pytest.approx(miss, abs=1e-12)


def test_radius_boundary_is_inclusive_and_zero_map_is_uniform() -> None:
    h = torch.zeros(1, 16, 16, dtype=torch.float64)
    h[0, 8, 12] = 1.0  # 2.0 m ahead of the target
    out = endpoint_probabilities(h, torch.tensor([[[0.0, 0.0], [10.0, 0.0]]]), 0.5, 2.0)
    assert out.prob[0].tolist() == [1.0, 0.0] and float(out.miss[0]) == 0.0
    zero = endpoint_probabilities(torch.zeros(1, 16, 16), torch.zeros(1, 3, 2), 0.5)
    torch.testing.assert_close(zero.prob, torch.full((1, 3), 1 / 3))
    assert float(zero.miss[0]) == 1.0


def test_rejects_bad_endpoints() -> None:
    with pytest.raises(ValueError, match="endpoints"):
        endpoint_probabilities(torch.ones(2, 8, 8), torch.zeros(1, 3, 2), 0.5)
    with pytest.raises(ValueError, match="finite"):
        endpoint_probabilities(torch.ones(1, 8, 8), torch.full((1, 3, 2), float("nan")), 0.5)

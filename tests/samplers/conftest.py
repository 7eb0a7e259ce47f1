"""Fixtures of the sampler tests."""

from __future__ import annotations

import numpy as np
import pytest
import torch
from sampler_maps import gaussian_mixture


@pytest.fixture
def multimodal() -> torch.Tensor:
    """(12, 48, 48) float32 random multimodal heatmaps at 0.5 m (fine grid 96 px)."""
    rng = np.random.default_rng(7)
    maps = [gaussian_mixture(rng, 48, 0.5, int(rng.integers(2, 6)), (0.5, 2.5)) for _ in range(12)]
    return torch.tensor(np.stack(maps), dtype=torch.float32)

"""Shared fixtures of the synthetic-world tests: one world and one tiny generated dataset."""

from __future__ import annotations

from pathlib import Path

import pytest

from home_lab.synth.generate import generate
from home_lab.synth.world import SynthWorld, build_world


@pytest.fixture(scope="session")
def world() -> SynthWorld:
    return build_world(0)


@pytest.fixture(scope="session")
def dataset(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A generated dataset: 6 train, 12 val (with a 32-rollout oracle), 4 test sequences."""
    out = tmp_path_factory.mktemp("synth") / "synth"
    generate(out, n_train=6, n_val=12, n_test=4, seed=0, oracle_rollouts=32, progress=False)
    return out

"""Scoring with the oracle: endpoint heatmaps, greedy cover, modes, oracle and sampler scores."""

from __future__ import annotations

from functools import partial
from pathlib import Path

import numpy as np
import pytest

from home_lab.evaluation.oracle_scoring import (
    count_modes,
    endpoint_heatmap,
    greedy_cover,
    multimodality_report,
    oracle_metrics,
    read_target_futures,
    sampler_metrics,
)
from home_lab.geometry import Grid
from home_lab.samplers import fde_sample
from home_lab.synth.generate import generate
from home_lab.synth.oracle import load_oracle


@pytest.fixture(scope="module")
def dataset(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A generated dataset: 6 train, 12 val (with a 32-rollout oracle), 4 test sequences."""
    out = tmp_path_factory.mktemp("synth") / "synth"
    generate(out, n_train=6, n_val=12, n_test=4, seed=0, oracle_rollouts=32, progress=False)
    return out


def test_heatmap_places_samples_on_the_grid() -> None:
    """Endpoints 10 m ahead and 5 m left of a target heading north land at the right pixel."""
    grid = Grid(64, 0.5)
    origin = np.array([100.0, 200.0])
    ends_city = np.array([[95.0, 210.0], [95.0, 210.0], [95.0, 210.0], [100.0, 1000.0]])
    fut = np.repeat(ends_city[:, None], 30, axis=1)
    heat = endpoint_heatmap(fut, origin, np.pi / 2, grid, sigma_px=0.0)
    col, row = grid.pixel_index(np.array([10.0, 5.0]))
    assert heat[row, col] == pytest.approx(0.75) and heat.sum() == pytest.approx(0.75)
    smooth = endpoint_heatmap(fut, origin, np.pi / 2, grid, sigma_px=2.0)
    assert smooth.sum() == pytest.approx(0.75, abs=1e-6) and smooth.argmax() == row * 64 + col


def test_greedy_cover_and_modes_on_clusters() -> None:
    rng = np.random.default_rng(0)
    sizes, centres = [60, 30, 10], np.array([[0.0, 0.0], [20.0, 0.0], [0.0, 15.0]])
    pts = np.concatenate(
        [c + rng.normal(0, 0.3, (n, 2)) for n, c in zip(sizes, centres, strict=True)]
    )
    picks = greedy_cover(pts, 3)
    for pick, c in zip(picks, centres, strict=True):  # largest cluster first
        assert np.linalg.norm(pick - c) < 1.5
    assert count_modes(pts) == 3
    assert count_modes(np.concatenate([pts[:60], pts[:60] + [3.0, 0.0]])) == 1  # < 4 m apart
    truth = {"a": np.tile([20.0, 0.0], (30, 1)), "b": np.tile([0.0, 15.0], (30, 1))}
    fut = {k: np.repeat(pts[:, None], 30, axis=1) for k in truth}
    m = oracle_metrics(fut, truth, ks=(1, 3))
    assert m["MR_1"] == 1.0 and m["MR_3"] == 0.0 and m["multimodal_share"] == 1.0
    assert m["expected_MR_1"] == pytest.approx(0.4) and m["expected_MR_3"] == pytest.approx(0.0)


def test_generated_oracle_matches_the_split(dataset: Path) -> None:
    oracle = load_oracle(dataset / "val" / "oracle.h5")
    truth = read_target_futures(dataset / "val" / "data")
    assert oracle.keys() == truth.keys()
    for k, fut in oracle.items():
        assert fut.shape == (32, 30, 2)
        # the realised future is one draw of the same process: it starts where the rollouts do
        assert np.linalg.norm(fut[:, 0] - truth[k][0], axis=-1).min() < 0.5
    m = multimodality_report(dataset / "val")
    assert 0.0 <= m["MR_6"] <= m["MR_1"] <= 1.0 and m["minFDE_6"] <= m["minFDE_1"]
    assert not (dataset / "test_obs" / "oracle.h5").exists()
    observable = load_oracle(dataset / "val" / "observable.h5")  # same sequences, same start
    assert observable.keys() == oracle.keys()
    for k, fut in observable.items():
        np.testing.assert_allclose(fut[:, 0], oracle[k][:, 0], atol=0.6)  # one step apart at most
    assert not (dataset / "test_obs" / "observable.h5").exists()


def test_the_world_is_ambiguous_beyond_what_the_oracle_knows(tmp_path: Path) -> None:
    """Issue 11's harder world: the oracle's MR_1 is at least 30% (the 1,000-sequence val
    figure is 34-36%); redrawing what the present state hides makes it worse still."""
    out = tmp_path / "w"
    generate(out, n_train=0, n_val=240, n_test=0, seed=5, oracle_rollouts=48, progress=False)
    truth = read_target_futures(out / "val" / "data")
    oracle = oracle_metrics(load_oracle(out / "val" / "oracle.h5"), truth)
    observable = oracle_metrics(load_oracle(out / "val" / "observable.h5"), truth)
    se = (0.3 * 0.7 / 240) ** 0.5
    assert oracle["MR_1"] > 0.30 - 2 * se  # 240 scenes: 3 points of noise
    assert observable["MR_1"] > oracle["MR_1"] + 0.05
    assert observable["minFDE_6"] > oracle["minFDE_6"]


def test_project_mr_sampler_on_the_oracle_heatmap() -> None:
    """Oracle endpoints at 10 m ahead: the MR sampler's first pick lands there."""
    grid = Grid(64, 0.5)
    track = np.stack([np.linspace(0.0, 20.0, 50) + 100.0, np.full(50, 50.0)], axis=1)  # east
    ends = np.array([100.0 + 10.0, 50.0]) + np.random.default_rng(0).normal(0, 0.2, (64, 2))
    fut = np.repeat(ends[:, None], 30, axis=1)
    hit = track.copy()
    hit[-1] = [110.0, 50.0]
    miss = track.copy()
    miss[-1] = [110.0, 57.0]  # 7 m to the left of every sample
    m = sampler_metrics({"hit": fut, "miss": fut}, {"hit": hit, "miss": miss}, ks=(1,), grid=grid)
    assert m["sampler_MR_1"] == 0.5  # one of the two sequences misses
    assert 3.0 < m["sampler_minFDE_1"] < 4.0  # (~0.2 + ~7) / 2


def test_any_sampler_on_the_oracle_heatmap() -> None:
    """Another sampler (here FDE with L = 2, unordered) is run once per k."""
    grid = Grid(64, 0.5)
    track = np.stack([np.linspace(0.0, 20.0, 50), np.zeros(50)], axis=1)
    rng = np.random.default_rng(1)
    ends = np.concatenate(
        [rng.normal([10.0, 0.0], 0.2, (40, 2)), rng.normal([8.0, 8.0], 0.2, (24, 2))]
    )
    fut = np.repeat(ends[:, None], 30, axis=1)
    track[-1] = [8.0, 8.0]  # the smaller mode happened
    m = sampler_metrics({"a": fut}, {"a": track}, ks=(1, 2), grid=grid,
                        sampler=partial(fde_sample, iterations=2))  # fmt: skip
    assert m["sampler_MR_1"] == 1.0 and m["sampler_MR_2"] == 0.0

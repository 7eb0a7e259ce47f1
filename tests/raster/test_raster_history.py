"""The agent-encoder tensor and motion headings against direct numpy references."""

from __future__ import annotations

import numpy as np
import pytest

from home_lab.raster.agents import agent_mask, box_corners, history_tensor, motion_headings
from home_lab.types import AgentSample, LocalMap, Polylines


def _empty_map() -> LocalMap:
    return LocalMap(
        centerlines=Polylines.from_list([]),
        left_boundaries=Polylines.from_list([]),
        right_boundaries=Polylines.from_list([]),
        turn_direction=np.zeros(0, np.int8),
        is_intersection=np.zeros(0, bool),
        has_traffic_control=np.zeros(0, bool),
        drivable=np.ones((4, 4), bool),
        drivable_transform=np.eye(3),
    )


def _random_sample(A: int, T: int, seed: int) -> AgentSample:
    rng = np.random.default_rng(seed)
    valid = rng.random((A, T)) < 0.7
    valid[0] = True
    history = np.where(valid[..., None], rng.normal(size=(A, T, 2)) * 20, 0.0)
    return AgentSample(
        seq_id="h",
        city="TEST",
        origin=np.zeros(2),
        heading=0.0,
        history=history.astype(np.float32),
        history_valid=valid,
        history_time=(0.1 * (np.arange(T) - T + 1)).astype(np.float32),
        agent_types=np.zeros(A, np.int8),
        track_ids=[str(a) for a in range(A)],
        map=_empty_map(),
    )


@pytest.mark.parametrize(("A", "max_agents"), [(5, 8), (12, 8), (1, 1)], ids=["pad", "cut", "one"])
def test_history_tensor_matches_reference(A: int, max_agents: int) -> None:
    sample = _random_sample(A, 20, seed=A)
    got = history_tensor(sample, max_agents)
    assert got.shape == (max_agents, 20, 4) and got.dtype == np.float32
    ref = np.zeros((max_agents, 20, 4), np.float32)
    ref[..., 2] = 1.0
    for a in range(min(A, max_agents)):
        for t in range(20):
            if sample.history_valid[a, t]:
                x, y = sample.history[a, t]
                ref[a, t] = [x, y, 0.0, sample.history_time[t]]
    np.testing.assert_array_equal(got, ref)
    np.testing.assert_array_equal(agent_mask(sample, max_agents), np.arange(max_agents) < A)
    assert got[0, -1, 3] == 0.0 and got[0, 0, 3] == pytest.approx(-1.9)


def test_history_tensor_errors() -> None:
    sample = _random_sample(3, 10, seed=0)
    with pytest.raises(ValueError, match="max_agents"):
        history_tensor(sample, 0)
    sample.history_time = sample.history_time[:4]
    with pytest.raises(ValueError, match="history_time"):
        history_tensor(sample, 4)


def test_motion_headings_fill_gaps_and_standstill() -> None:
    t = np.arange(8, dtype=np.float64)
    east = np.stack([t, 0 * t], axis=1)
    north_then_stop = np.stack([0 * t, np.minimum(t, 3.0)], axis=1)  # moves up, then stands
    still = np.zeros((8, 2))
    positions = np.stack([east, north_then_stop, still])
    valid = np.ones((3, 8), bool)
    valid[0, 3:5] = False  # a gap: filled from the last heading before it
    got = motion_headings(positions, valid, min_motion_m=0.5)
    np.testing.assert_allclose(got[0], 0.0, atol=1e-12)
    np.testing.assert_allclose(got[1], np.pi / 2)  # first step back-filled, standstill held
    np.testing.assert_allclose(got[2], 0.0)  # never moved: +x


def test_box_corners_rotate_about_the_centre() -> None:
    corners = box_corners(np.array([1.0, 2.0]), np.array(np.pi / 2), 4.0, 2.0)
    np.testing.assert_allclose(
        corners, [[0.0, 4.0], [0.0, 0.0], [2.0, 0.0], [2.0, 4.0]], atol=1e-12
    )

"""The paper raster of the real Argoverse 2 scenario in tests/fixtures/av2_sample."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from home_lab.raster.channels import CENTERLINE, DRIVABLE, PAPER_LAYOUT, heading_to_rgb
from home_lab.raster.rasterizer import Rasterizer
from home_lab.types import AgentSample

SCENARIO = (
    Path(__file__).resolve().parents[1]
    / "fixtures"
    / "av2_sample"
    / "0a1e6f0a-1817-4a98-b02e-db8c9327d151"
)


@pytest.fixture(scope="module")
def sample() -> AgentSample:
    reader = pytest.importorskip(
        "home_lab.data.sources.argoverse2",
        reason="the Argoverse 2 reader (home_lab.data.sources.argoverse2)",
    )
    builder = pytest.importorskip("home_lab.data.sample", reason="home_lab.data.sample")
    if not SCENARIO.is_dir():
        pytest.skip(f"the real Argoverse 2 scenario is missing: {SCENARIO}")
    scene = reader.load_scenario(SCENARIO)
    return builder.build_sample(scene, max_agents=32, map_radius_m=80.0)


@pytest.fixture(scope="module")
def image(sample: AgentSample) -> np.ndarray:
    return Rasterizer()(sample)


def _centroid(channel: np.ndarray) -> np.ndarray:
    w = channel.astype(np.float64)
    rows, cols = np.indices(channel.shape)
    return np.array([(w * cols).sum(), (w * rows).sum()]) / w.sum()


def test_target_now_at_the_centre_pixel(image: np.ndarray) -> None:
    now = image[PAPER_LAYOUT.target_channel(19)]
    assert now[112, 112] == now.max() == 255
    np.testing.assert_allclose(_centroid(now), [112.0, 112.0], atol=0.4)


def test_target_history_lies_behind(sample: AgentSample, image: np.ndarray) -> None:
    cols = []
    for k in range(19):
        channel = image[PAPER_LAYOUT.target_channel(k)]
        assert channel.any(), k  # the focal track is observed throughout
        col, row = _centroid(channel)
        assert abs(row - 112.0) < 2.0  # along the heading: no lateral drift
        cols.append(col)
    assert np.all(np.diff(cols) > 0)  # moving forward, step after step
    assert cols[-1] < 112.0 and cols[0] < 112.0 - 3  # behind the target: negative x
    assert np.all(sample.history[0, -20:-1, 0] < 0)


def test_centerline_lit_under_the_targets_lane(sample: AgentSample, image: np.ndarray) -> None:
    lines = sample.map.centerlines
    dist = np.linalg.norm(lines.points, axis=1)
    i = int(np.argmin(dist))
    assert dist[i] < 2.0  # the reader's map has the target's lane
    lane = int(np.searchsorted(lines.offsets, i, side="right") - 1)
    pts = lines[lane]
    j = min(i - int(lines.offsets[lane]), len(pts) - 2)
    direction = pts[j + 1] - pts[j]
    col, row = Rasterizer().grid.pixel_index(lines.points[i])
    patch = image[CENTERLINE, row - 1 : row + 2, col - 1 : col + 2].astype(np.float64)
    best = patch.reshape(3, -1)[:, patch.sum(axis=0).argmax()]
    assert best.max() > 150
    want = heading_to_rgb(np.arctan2(direction[1], direction[0])).astype(np.float64)
    np.testing.assert_allclose(best / best.max(), want / want.max(), atol=0.1)
    # the lane runs along the target's heading (+x): red dominates
    assert best[0] == best.max()


def test_drivable_area_covers_the_target(image: np.ndarray) -> None:
    footprint = image[PAPER_LAYOUT.target_channel(19)] > 127
    assert np.all(image[DRIVABLE][footprint] > 200)
    assert 0.05 < (image[DRIVABLE] > 127).mean() < 0.9


def test_neighbours_drawn_at_their_positions(sample: AgentSample, image: np.ndarray) -> None:
    grid = Rasterizer().grid
    others = image[PAPER_LAYOUT.others_channel(19)]
    now = sample.history[1:, -1]
    shown = sample.history_valid[1:, -1] & grid.contains(now)
    assert shown.sum() >= 3
    for col, row in grid.pixel_index(now[shown]):
        assert others[row, col] > 200
    assert others[112, 112] == 0  # the target is not among the others

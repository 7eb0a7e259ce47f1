"""The Rasterizer on hand-built analytic scenes: channels, positions, headings, augmentation."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from hydra.utils import instantiate
from omegaconf import OmegaConf

from home_lab.geometry import Grid
from home_lab.raster.channels import PAPER_LAYOUT, ChannelLayout, heading_to_rgb
from home_lab.raster.rasterizer import Rasterizer
from home_lab.types import AgentSample, AgentType, LocalMap, Polylines

CONF = Path(__file__).resolve().parents[2] / "conf" / "raster"
HALF_LANE = 1.9


def _straight_road_map(reverse_lane: bool = True) -> LocalMap:
    """A lane along +x at y = 0 (and its opposite lane at y = 3.8), drivable |y| < 6 m."""
    x = np.arange(-60.0, 61.0, 5.0)
    lane = np.stack([x, np.zeros_like(x)], axis=1)
    centers, lefts, rights = [lane], [lane + [0, HALF_LANE]], [lane - [0, HALF_LANE]]
    if reverse_lane:
        back = lane[::-1] + [0, 2 * HALF_LANE]
        centers.append(back)
        lefts.append(back - [0, HALF_LANE])
        rights.append(back + [0, HALF_LANE])
    mask_grid = Grid(161, 1.0)  # 1 m/px mask of +-80 m
    _, ys = mask_grid.pixel_centres_t()
    mask = np.repeat((np.abs(ys.numpy()) < 6.0)[:, None], 161, axis=1)
    n = len(centers)
    return LocalMap(
        centerlines=Polylines.from_list(centers),
        left_boundaries=Polylines.from_list(lefts),
        right_boundaries=Polylines.from_list(rights),
        turn_direction=np.zeros(n, np.int8),
        is_intersection=np.zeros(n, bool),
        has_traffic_control=np.zeros(n, bool),
        drivable=mask,
        drivable_transform=mask_grid.metres_to_pixels_affine(),
    )


def _sample(history: np.ndarray, valid: np.ndarray | None = None, **extra) -> AgentSample:
    """A sample on the straight road with the given (A, T_h, 2) history."""
    A, T, _ = history.shape
    valid = np.ones((A, T), bool) if valid is None else valid
    types = np.full(A, AgentType.VEHICLE, np.int8)
    types[0] = AgentType.TARGET
    return AgentSample(
        seq_id="analytic",
        city="TEST",
        origin=np.zeros(2),
        heading=0.0,
        history=np.where(valid[..., None], history, 0.0).astype(np.float32),
        history_valid=valid,
        history_time=(0.1 * (np.arange(T) - T + 1)).astype(np.float32),
        agent_types=types,
        track_ids=[str(a) for a in range(A)],
        map=_straight_road_map(),
        extra=extra,
    )


def _target_moving_x(steps: int = 20, speed: float = 10.0) -> np.ndarray:
    """(1, T, 2): the target driving along +x, at the origin at the last step."""
    t = 0.1 * (np.arange(steps) - steps + 1)
    return np.stack([speed * t, np.zeros(steps)], axis=1)[None]


def _centroid(image: np.ndarray) -> np.ndarray:
    w = image.astype(np.float64)
    rows, cols = np.indices(image.shape)
    return np.array([(w * cols).sum(), (w * rows).sum()]) / w.sum()


def _extent(image: np.ndarray) -> tuple[int, int]:
    """(cols, rows) spanned by the lit pixels (> half)."""
    rows, cols = np.nonzero(image > 127)
    return int(np.ptp(cols)) + 1, int(np.ptp(rows)) + 1


def _is_box(image: np.ndarray, along_x: bool) -> bool:
    """Whether the lit pixels span a 4.5 m x 2 m box at 0.5 m/px (9 x 4 px, +-1) along x / y."""
    cols, rows = _extent(image)
    long, short = (cols, rows) if along_x else (rows, cols)
    return abs(long - 9) <= 1 and abs(short - 4) <= 1


def test_layout_names_and_slices() -> None:
    assert PAPER_LAYOUT.num_channels == 45
    names = PAPER_LAYOUT.names()
    assert len(names) == len(set(names)) == 45
    assert names[:5] == ["drivable", "boundaries", "centerline_r", "centerline_g", "centerline_b"]
    assert names[PAPER_LAYOUT.target_channel(19)] == "target_t-0"
    assert names[PAPER_LAYOUT.others_channel(0)] == "others_t-19"
    assert PAPER_LAYOUT.target_history == slice(5, 25)
    assert PAPER_LAYOUT.others_history == slice(25, 45)
    with pytest.raises(IndexError):
        PAPER_LAYOUT.target_channel(20)
    with pytest.raises(ValueError, match="num_history"):
        ChannelLayout(0)


def test_target_history_positions_and_map() -> None:
    raster = Rasterizer()
    sample = _sample(_target_moving_x())
    image = raster(sample)
    grid, layout = raster.grid, raster.layout
    assert image.shape == (45, 224, 224) and image.dtype == np.uint8
    centre = grid.to_pixels(np.zeros(2))
    np.testing.assert_allclose(_centroid(image[layout.target_channel(19)]), centre, atol=0.3)
    for k in range(20):  # every box where the history says, behind the target (x < 0)
        ch = image[layout.target_channel(k)]
        np.testing.assert_allclose(_centroid(ch), grid.to_pixels(sample.history[0, k]), atol=0.3)
        assert _is_box(ch, along_x=True)
    assert _centroid(image[layout.target_channel(0)])[0] < centre[0] - 30
    assert not image[layout.others_history].any()  # no other agent
    col, row = grid.pixel_index(np.array([20.0, 0.0]))
    assert image[0, row, col] == 255 and image[0, row - 14, col] == 0  # |y| < 6 m drivable
    # lane boundaries at y = +-1.9 m (rows -+3.8 px), not between them
    assert image[1, row - 4 : row - 3, col].max() > 100 and image[1, row + 4, col] > 100
    assert image[1, row, col] == 0
    # the +x lane is red under the target, the opposite lane (y = 3.8 m) is cyan
    np.testing.assert_allclose(image[2:5, row, col] / image[2:5, row, col].max(), [1, 0, 0])
    back = image[2:5, grid.pixel_index(np.array([20.0, 3.8]))[1], col].astype(float)
    np.testing.assert_allclose(back / back.max(), heading_to_rgb(np.array(np.pi)) / 255.0)


def test_heading_from_motion_orients_boxes() -> None:
    t = 0.1 * (np.arange(20) - 19)
    up = np.stack([np.full(20, 10.0), 10.0 + 8.0 * t], axis=1)  # moving along +y
    parked = np.tile([[-20.0, -10.0]], (20, 1))  # never moves: heading 0 (+x)
    diag = np.stack([-10 + 6 * t, 20 + 6 * t], axis=1)  # 45 degrees
    image = Rasterizer()(_sample(np.stack([_target_moving_x()[0], up, parked, diag])))
    ch = image[PAPER_LAYOUT.others_channel(19)]
    grid = Grid(224, 0.5)

    def crop(xy: list[float]) -> np.ndarray:
        col, row = grid.pixel_index(np.array(xy))
        out = np.zeros_like(ch)
        out[row - 8 : row + 9, col - 8 : col + 9] = ch[row - 8 : row + 9, col - 8 : col + 9]
        return out

    assert _is_box(crop([10.0, 10.0]), along_x=False)
    assert _is_box(crop([-20.0, -10.0]), along_x=True)
    rows, cols = np.nonzero(crop([-10.0, 20.0]) > 127)
    slope = np.polyfit(cols, -rows, 1)[0]  # image rows grow downwards
    assert 0.7 < slope < 1.4


def test_measured_headings_override_motion() -> None:
    history = np.tile([[[0.0, 0.0]]], (1, 20, 1))  # a stationary target
    headings = np.full((1, 20), np.pi / 2)
    image = Rasterizer()(_sample(history, history_heading=headings))
    assert _is_box(image[PAPER_LAYOUT.target_channel(19)], along_x=False)
    with pytest.raises(ValueError, match="history_heading"):
        Rasterizer()(_sample(history, history_heading=np.zeros((1, 3))))


def test_missing_steps_and_short_history_leave_channels_empty() -> None:
    history = np.concatenate([_target_moving_x(5), _target_moving_x(5) + [0, 3.8]])
    valid = np.ones((2, 5), bool)
    valid[1, :2] = False  # the neighbour appears at step 2
    raster = Rasterizer(num_history=20)
    image = raster(_sample(history, valid))
    lit = image.reshape(45, -1).max(axis=1) > 0
    assert not lit[5:20].any() and lit[20:25].all()  # 5 observed steps -> last 5 channels
    assert not lit[25:42].any() and lit[42:45].all()  # the neighbour only where valid
    np.testing.assert_array_equal(raster.history_steps(5), np.arange(-15, 5))


def test_history_stride_picks_every_kth_step() -> None:
    history = _target_moving_x(50)
    raster = Rasterizer(size_px=112, resolution_m=1.0, num_history=10, history_stride=5)
    image = raster(_sample(history))
    assert image.shape == (25, 112, 112)
    steps = raster.history_steps(50)
    np.testing.assert_array_equal(steps, np.arange(4, 50, 5))
    for k, t in enumerate(steps):
        got = _centroid(image[raster.layout.target_channel(k)])
        np.testing.assert_allclose(got, raster.grid.to_pixels(history[0, t]), atol=0.35)


def test_channel_dropout_is_seeded_and_exact() -> None:
    sample = _sample(np.concatenate([_target_moving_x(), _target_moving_x() + [5, 3.8]]))
    full = Rasterizer(channel_dropout_p=0.5)(sample)
    assert np.array_equal(full, Rasterizer(channel_dropout_p=0.5)(sample, None))
    dropped_counts = []
    for seed in range(20):
        rng = np.random.default_rng(seed)
        expect_drop = np.random.default_rng(seed).random(45) < 0.5
        image = Rasterizer(channel_dropout_p=0.5)(sample, rng)
        assert not image[expect_drop].any()
        np.testing.assert_array_equal(image[~expect_drop], full[~expect_drop])
        dropped_counts.append(expect_drop.sum())
    assert 300 < sum(dropped_counts) < 600  # ~ 0.5 * 45 * 20 = 450
    assert not Rasterizer(channel_dropout_p=1.0)(sample, np.random.default_rng(0)).any()
    rng = np.random.default_rng(0)
    assert np.array_equal(Rasterizer(channel_dropout_p=0.0)(sample, rng), full)


def test_rotation_augmentation_composes() -> None:
    """A frame rotated by +90 degrees: the raster is the original turned a quarter turn."""
    sample = _sample(np.concatenate([_target_moving_x(), _target_moving_x() + [15, -3.8]]))
    raster = Rasterizer(channel_dropout_p=0.3)
    base = raster(sample)
    turned = raster(sample.rotated(np.pi / 2))
    # (x, y) -> (-y, x): pixel (row, col) -> (2c - col, row) with c = 112
    expect = np.zeros_like(base)
    expect[:, 1:, :] = np.rot90(base, k=1, axes=(1, 2))[:, :-1, :]
    for ch in [0, 1, *range(5, 45)]:
        a, b = turned[ch, 8:-8, 8:-8].astype(float), expect[ch, 8:-8, 8:-8].astype(float)
        if not b.any():
            assert not a.any(), ch
            continue
        assert np.minimum(a, b).sum() / np.maximum(a, b).sum() > 0.7, ch  # soft IoU
        np.testing.assert_allclose(_centroid(a), _centroid(b), atol=0.3)
    # the +x lane became +y: chartreuse (hue 1/4) instead of red
    col, row = raster.grid.pixel_index(np.array([0.0, 20.0]))
    got = turned[2:5, row, col].astype(float)
    np.testing.assert_allclose(got / got.max(), [0.5, 1.0, 0.0], atol=0.02)
    # dropout composes with the rotation: a seeded rng drops the same channels
    rng_a, rng_b = np.random.default_rng(7), np.random.default_rng(7)
    drop = np.random.default_rng(7).random(45) < 0.3
    out = raster(sample.rotated(np.pi / 2), rng_a)
    assert not out[drop].any()
    assert np.array_equal(out, raster(sample.rotated(np.pi / 2), rng_b))


@pytest.mark.parametrize(
    ("name", "shape"), [("paper", (45, 224, 224)), ("cpu", (25, 112, 112))], ids=["paper", "cpu"]
)
def test_configs_instantiate(name: str, shape: tuple[int, int, int]) -> None:
    cfg = OmegaConf.load(CONF / f"{name}.yaml")
    raster = instantiate(cfg)
    assert isinstance(raster, Rasterizer)
    assert raster.shape == shape
    image = raster(_sample(_target_moving_x()))
    assert image.shape == shape
    centre = raster.grid.to_pixels(np.zeros(2))
    np.testing.assert_allclose(
        _centroid(image[raster.layout.target_channel(raster.layout.num_history - 1)]),
        centre,
        atol=0.35,
    )


@pytest.mark.parametrize(
    ("field", "value"),
    [
        ("channel_dropout_p", 1.5),
        ("history_stride", 0),
        ("agent_width_m", 0.0),
        ("hue_bins", 0),
        ("size_px", 0),
        ("num_history", 0),
    ],
)
def test_bad_options_name_the_field(field: str, value: float) -> None:
    with pytest.raises(ValueError, match=field):
        Rasterizer(**{field: value})


def test_bad_history_shape_names_the_sample() -> None:
    sample = _sample(_target_moving_x())
    sample.history = sample.history[:, :5]
    with pytest.raises(ValueError, match="analytic.*history"):
        Rasterizer()(sample)


def test_nan_history_is_an_error() -> None:
    sample = _sample(_target_moving_x())
    sample.history[0, 3, 1] = np.nan
    with pytest.raises(ValueError, match="analytic.*NaN"):
        Rasterizer()(sample)


def test_empty_map_and_lone_target() -> None:
    """No lanes, an all-false drivable mask, no neighbours: only the target is drawn."""
    sample = _sample(_target_moving_x())
    empty = Polylines.from_list([])
    sample.map = LocalMap(
        centerlines=empty,
        left_boundaries=empty,
        right_boundaries=empty,
        turn_direction=np.zeros(0, np.int8),
        is_intersection=np.zeros(0, bool),
        has_traffic_control=np.zeros(0, bool),
        drivable=np.zeros((10, 10), np.uint8),
        drivable_transform=np.eye(3),
    )
    image = Rasterizer()(sample)
    assert not image[:5].any() and not image[PAPER_LAYOUT.others_history].any()
    assert image[PAPER_LAYOUT.target_history].reshape(20, -1).max(axis=1).min() == 255

"""Drawing primitives against numpy references: pixel round trips, lines, boxes, masks, hue."""

from __future__ import annotations

import colorsys

import numpy as np
import pytest

from home_lab.geometry import (
    Grid,
    pixels_to_mask_affine,
    to_cv_fixed_point,
)
from home_lab.raster.agents import box_corners
from home_lab.raster.channels import heading_to_rgb
from home_lab.raster.draw import (
    AA_FILL_INSET_PX,
    concat_polylines,
    draw_box_stack,
    draw_boxes,
    draw_centerlines,
    draw_drivable,
    draw_polylines,
)
from home_lab.types import Polylines

SHIFT = 4


def _centroid(image: np.ndarray) -> np.ndarray:
    """(col, row) intensity-weighted centroid of an (H, W) image."""
    w = image.astype(np.float64)
    rows, cols = np.indices(image.shape)
    return np.array([(w * cols).sum(), (w * rows).sum()]) / w.sum()


def _box_reference(grid: Grid, centre: np.ndarray, theta: float, length: float, width: float):
    """(H, W) exact-ish coverage of a rotated box: 8 x 8 supersampling of each pixel."""
    s = 8
    off = (np.arange(s) + 0.5) / s - 0.5
    rows, cols = np.indices((grid.size_px, grid.size_px))
    sub_c = cols[..., None, None] + off[None, None, None, :]
    sub_r = rows[..., None, None] + off[None, None, :, None]
    xy = grid.to_metres(np.stack(np.broadcast_arrays(sub_c, sub_r), axis=-1)) - centre
    u = xy[..., 0] * np.cos(theta) + xy[..., 1] * np.sin(theta)
    v = -xy[..., 0] * np.sin(theta) + xy[..., 1] * np.cos(theta)
    return ((np.abs(u) <= length / 2) & (np.abs(v) <= width / 2)).mean(axis=(-1, -2))


def test_fixed_point_round_trip() -> None:
    grid = Grid(224, 0.5)
    xy = np.random.default_rng(0).uniform(-60, 60, size=(500, 2))
    fixed = to_cv_fixed_point(grid, xy, SHIFT)
    assert fixed.dtype == np.int32
    np.testing.assert_allclose(fixed / 2**SHIFT, grid.to_pixels(xy), atol=0.5 / 2**SHIFT)
    # the pixel OpenCV puts a vertex in (nearest integer) is the one the grid says, except
    # within the 1/32 px that fixed-point rounding can move a point across a pixel border
    px = grid.to_pixels(xy)
    near_border = np.abs(px - np.floor(px) - 0.5) < 1.0 / 2 ** (SHIFT + 1)
    same = np.floor(fixed / 2**SHIFT + 0.5).astype(np.int64) == grid.pixel_index(xy)
    assert np.all(same | near_border)
    assert same.mean() > 0.9
    far = to_cv_fixed_point(grid, np.array([[1e7, -1e7]]), SHIFT)
    assert np.all(np.abs(far) < 2**31 // 2**SHIFT)


@pytest.mark.parametrize("resolution_m", [0.5, 1.0], ids=["0.5m", "1m"])
def test_box_lands_where_geometry_says(resolution_m: float) -> None:
    """Random poses: brightest pixel = grid.pixel_index, centroid unbiased, area ~ true."""
    grid = Grid(64, resolution_m)
    rng = np.random.default_rng(1)
    length, width = 4.5, 2.0
    inset = 2 * AA_FILL_INSET_PX * resolution_m
    errors, areas, cells = [], [], []
    for i in range(60):
        centre = np.zeros(2) if i == 0 else rng.uniform(-5, 5, size=2)
        theta = 0.0 if i == 0 else float(rng.uniform(-np.pi, np.pi))
        corners = box_corners(centre, np.array(theta), length - inset, width - inset)
        image = np.zeros((64, 64), np.uint8)
        draw_boxes(image, to_cv_fixed_point(grid, corners[None], SHIFT), SHIFT)
        ref = _box_reference(grid, centre, theta, length, width)
        col, row = grid.pixel_index(centre)
        assert image[row, col] >= 0.85 * image.max() and image.max() >= 250
        errors.append(_centroid(image) - grid.to_pixels(centre))
        areas.append(image.sum() / 255.0 / ref.sum())
        cells.append(np.abs(image / 255.0 - ref).mean() / ref.mean())
    err = np.array(errors)
    assert np.all(np.abs(err.mean(axis=0)) < 0.06), err.mean(axis=0)  # no half-pixel bias
    assert np.abs(err).max() < 0.5
    assert min(areas) > 0.75 and max(areas) < 1.3
    assert np.mean(cells) < 0.25  # per-pixel agreement with the supersampled reference


def test_aa_line_centre_and_footprint() -> None:
    grid = Grid(96, 0.5)
    rng = np.random.default_rng(2)
    for _ in range(30):
        p, q = rng.uniform(-18, 18, size=(2, 2))
        image = np.zeros((96, 96), np.uint8)
        draw_polylines(image, Polylines.from_list([np.stack([p, q])]), grid, 1, SHIFT)
        np.testing.assert_allclose(_centroid(image), grid.to_pixels((p + q) / 2), atol=0.1)
        # every lit pixel centre is within 2 px of the segment (numpy point-segment distance)
        rows, cols = np.nonzero(image)
        c = grid.to_pixels(np.stack([p, q]))
        d, pts = c[1] - c[0], np.stack([cols, rows], axis=1) - c[0]
        t = np.clip(pts @ d / (d @ d), 0, 1)
        assert np.max(np.linalg.norm(pts - t[:, None] * d, axis=1)) < 2.0


def test_polylines_do_not_join_separate_lines() -> None:
    grid = Grid(64, 1.0)
    lines = Polylines.from_list(
        [np.array([[-20.0, 10.0], [-10.0, 10.0]]), np.array([[10.0, -10.0], [20.0, -10.0]])]
    )
    image = np.zeros((64, 64), np.uint8)
    draw_polylines(image, lines, grid, 1, SHIFT)
    col, row = grid.pixel_index(np.array([0.0, 0.0]))  # the gap between the two lines
    assert image[row - 3 : row + 4, col - 3 : col + 4].max() == 0
    assert image[grid.pixel_index(np.array([-15.0, 10.0]))[::-1].tolist()[0], 17] > 0


@pytest.mark.parametrize(
    "theta",
    [0.0, np.pi / 2, np.pi, -np.pi / 2, 0.7, 2.5],
    ids=["+x", "+y", "-x", "-y", "0.7", "2.5"],
)
def test_centerline_colour_is_heading(theta: float) -> None:
    grid = Grid(64, 1.0)
    direction = np.array([np.cos(theta), np.sin(theta)])
    line = np.stack([-20 * direction, 20 * direction])
    rgb = np.zeros((64, 64, 3), np.uint8)
    draw_centerlines(rgb, Polylines.from_list([line]), grid, 1, 64, SHIFT)
    col, row = grid.pixel_index(np.zeros(2))
    bin_theta = np.round(theta / (2 * np.pi) * 64) * 2 * np.pi / 64
    expected = np.array(colorsys.hsv_to_rgb((bin_theta / (2 * np.pi)) % 1.0, 1.0, 1.0))
    # a 1 px anti-aliased line peaks at ~0.9 coverage on its axis: compare the colour's hue
    got = rgb[row, col].astype(np.float64)
    assert got.max() > 200
    np.testing.assert_allclose(got / got.max(), expected / expected.max(), atol=0.02)


def test_heading_to_rgb_matches_colorsys() -> None:
    theta = np.random.default_rng(3).uniform(-10, 10, size=200)
    expected = np.array([colorsys.hsv_to_rgb((t / (2 * np.pi)) % 1.0, 1.0, 1.0) for t in theta])
    np.testing.assert_allclose(heading_to_rgb(theta), np.rint(expected * 255), atol=1.0)


def test_centerline_per_segment_colours_on_a_turn() -> None:
    """An L-shaped lane: the +x leg is red, the +y leg chartreuse, one polyline."""
    grid = Grid(64, 1.0)
    line = np.array([[-20.0, -10.0], [0.0, -10.0], [0.0, 20.0]])
    rgb = np.zeros((64, 64, 3), np.uint8)
    draw_centerlines(rgb, Polylines.from_list([line]), grid, 1, 64, SHIFT)
    c1, r1 = grid.pixel_index(np.array([-10.0, -10.0]))
    c2, r2 = grid.pixel_index(np.array([0.0, 5.0]))
    for (c, r), theta in [((c1, r1), 0.0), ((c2, r2), np.pi / 2)]:
        got = rgb[r, c].astype(np.float64)
        want = heading_to_rgb(np.array(theta)).astype(np.float64)
        assert got.max() > 200
        np.testing.assert_allclose(got / got.max(), want / want.max(), atol=0.02)


def _bilinear(image: np.ndarray, colrow: np.ndarray) -> np.ndarray:
    """Reference bilinear lookup with pixel centres at integers, zero outside."""
    padded = np.pad(image.astype(np.float64), 1)
    c, r = colrow[..., 0] + 1, colrow[..., 1] + 1
    c0, r0 = np.floor(c).astype(int), np.floor(r).astype(int)
    fc, fr = c - c0, r - r0
    out = np.zeros(c.shape)
    for dr, dc, w in [(0, 0, (1 - fr) * (1 - fc)), (0, 1, (1 - fr) * fc), (1, 0, fr * (1 - fc))]:
        rr, cc = r0 + dr, c0 + dc
        ok = (rr >= 0) & (rr < padded.shape[0]) & (cc >= 0) & (cc < padded.shape[1])
        out += np.where(
            ok,
            w * padded[np.clip(rr, 0, padded.shape[0] - 1), np.clip(cc, 0, padded.shape[1] - 1)],
            0.0,
        )
    rr, cc = r0 + 1, c0 + 1
    ok = (rr >= 0) & (rr < padded.shape[0]) & (cc >= 0) & (cc < padded.shape[1])
    out += np.where(
        ok,
        fr * fc * padded[np.clip(rr, 0, padded.shape[0] - 1), np.clip(cc, 0, padded.shape[1] - 1)],
        0.0,
    )
    return out


@pytest.mark.parametrize("angle", [0.0, 0.3], ids=["aligned", "rotated"])
def test_drivable_warp_matches_bilinear_reference(angle: float) -> None:
    """A 1 m/px mask with its own origin (and rotation), warped to 0.5 m/px."""
    rng = np.random.default_rng(4)
    mask = rng.random((90, 110)) < 0.5
    c, s = np.cos(angle), np.sin(angle)
    transform = np.array([[c, s, 40.0], [s, -c, 47.0], [0.0, 0.0, 1.0]])  # metres -> mask px
    grid = Grid(96, 0.5)
    image = np.zeros((96, 96), np.uint8)
    draw_drivable(image, mask, transform, grid)
    rows, cols = np.indices(image.shape)
    xy = grid.to_metres(np.stack([cols, rows], axis=-1))
    src = xy @ transform[:2, :2].T + transform[:2, 2]  # mask (col, row) of each pixel centre
    ref = _bilinear(mask * 255.0, src)
    diff = np.abs(image - ref)
    assert diff.max() <= 10  # OpenCV quantises the sub-pixel position to 1/32 px
    assert diff.mean() < 1.0
    np.testing.assert_allclose(
        pixels_to_mask_affine(grid, transform) @ np.array([5.0, 7.0, 1.0]), src[7, 5]
    )


def test_draw_target_errors_name_what_was_expected() -> None:
    grid = Grid(32, 1.0)
    with pytest.raises(ValueError, match="uint8"):
        draw_polylines(np.zeros((32, 32), np.float32), Polylines.from_list([]), grid, 1, 4)
    with pytest.raises(ValueError, match="drivable"):
        draw_drivable(np.zeros((32, 32), np.uint8), np.zeros((0, 0), bool), np.eye(3), grid)


def test_box_stack_equals_one_call_per_channel() -> None:
    """The stacked fast path draws exactly what per-channel calls draw, edges included."""
    grid = Grid(48, 0.5)
    rng = np.random.default_rng(5)
    N = 6
    # per channel a 5 x 5 lattice of boxes 7 m apart (no two overlap), shifted at random so
    # that boxes cross every border of the 24 m image
    lattice = np.stack(np.meshgrid(np.arange(-2, 3), np.arange(-2, 3)), axis=-1).reshape(-1, 2)
    centres = 7.0 * lattice[None] + rng.uniform(-1.5, 1.5, size=(N, 1, 2))
    n = centres.shape[1]
    corners = box_corners(centres, rng.uniform(-np.pi, np.pi, size=(N, n)), 4.5, 2.0)
    fixed = to_cv_fixed_point(grid, corners, SHIFT)
    valid = rng.random((N, n)) < 0.8
    stacked = np.zeros((N, 48, 48), np.uint8)
    draw_box_stack(stacked, fixed[..., 0], fixed[..., 1], valid, SHIFT)
    reference = np.zeros_like(stacked)
    for k in range(N):
        draw_boxes(reference[k], fixed[k][valid[k]], SHIFT)
    np.testing.assert_array_equal(stacked, reference)
    assert stacked[:, 0].any() and stacked[:, -1].any()  # boxes at the top and bottom rows


def test_overlapping_boxes_make_a_union() -> None:
    """Two overlapping agents in one channel: no even-odd hole where they overlap."""
    grid = Grid(48, 0.5)
    centres = np.array([[[0.0, 0.0], [1.5, 0.8], [8.0, 8.0]]])  # two overlap, one apart
    corners = box_corners(centres, np.array([[0.0, 0.3, 0.0]]), 4.5, 2.0)
    stack = np.zeros((1, 48, 48), np.uint8)
    fixed = to_cv_fixed_point(grid, corners, SHIFT)
    draw_box_stack(stack, fixed[..., 0], fixed[..., 1], np.ones((1, 3), bool), SHIFT)
    union = np.maximum(
        _box_reference(grid, centres[0, 0], 0.0, 4.5, 2.0),
        _box_reference(grid, centres[0, 1], 0.3, 4.5, 2.0),
    )
    assert np.all(stack[0][union == 1.0] >= 250)  # every fully covered pixel is lit


def test_concat_polylines_keeps_every_line() -> None:
    a = Polylines.from_list([np.zeros((3, 2)), np.ones((2, 2))])
    b = Polylines.from_list([np.full((4, 2), 2.0)])
    both = concat_polylines(a, b, Polylines.from_list([]))
    assert len(both) == 3
    for got, want in zip(both.to_list(), a.to_list() + b.to_list(), strict=True):
        np.testing.assert_array_equal(got, want)

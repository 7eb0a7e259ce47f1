"""Lane geometry for the Argoverse 2 map: arc-length resampling and midpoint centerlines.

Argoverse 2 stores each lane segment as its left and right boundaries (polylines running in
the direction of travel, with different vertex counts). The centerline is the point-by-point
average of both boundaries after resampling each to a common number of vertices evenly
spaced in arc length. A scenario map holds tens to hundreds of segments, so the batched
:func:`midpoint_centerlines` packs every boundary into one array and resamples all of them
with a single ``np.interp`` per coordinate instead of a Python loop of small numpy calls.
"""

from __future__ import annotations

import numpy as np


def resample_polyline(points: np.ndarray, num_points: int) -> np.ndarray:
    """Resample one polyline to ``num_points`` vertices evenly spaced in arc length.

    Args:
        points: (N, 2) vertices, N >= 1, metres.
        num_points: output vertex count, >= 2.

    Returns:
        (num_points, 2) float64; the first and last vertices are kept exactly. A polyline of
        zero length yields ``num_points`` copies of its first vertex.
    """
    pts = np.asarray(points, np.float64)
    seg = np.linalg.norm(np.diff(pts, axis=0), axis=1)
    keep = np.concatenate([[True], seg > 0.0])  # drop repeated vertices: arc length must grow
    pts, arc = pts[keep], np.concatenate([[0.0], np.cumsum(seg[seg > 0.0])])
    if len(pts) < 2:
        return np.repeat(pts[:1], num_points, axis=0)
    s = np.linspace(0.0, arc[-1], num_points)
    return np.stack([np.interp(s, arc, pts[:, 0]), np.interp(s, arc, pts[:, 1])], axis=1)


def _pack(lines: list[np.ndarray]) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Concatenate (N_i, 2) lines: (P, 2) points, (L,) start offsets, (L,) counts."""
    counts = np.array([len(line) for line in lines], np.int64)
    starts = np.concatenate([[0], np.cumsum(counts)[:-1]]).astype(np.int64)
    return np.concatenate(lines).astype(np.float64), starts, counts


def _arc_fractions(
    points: np.ndarray, starts: np.ndarray, counts: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Per-vertex arc-length fraction in [0, 1] within its line, and each line's length.

    Args:
        points: (P, 2) packed vertices (every line has >= 2).
        starts: (L,) first vertex of each line.
        counts: (L,) vertices per line.

    Returns:
        (P,) fractions (a zero-length line spreads its vertices evenly) and (L,) lengths, m.
    """
    seg = np.sqrt(np.square(np.diff(points, axis=0)).sum(axis=1))
    seg[starts[1:] - 1] = 0.0  # the jump from one line's last vertex to the next line's first
    cum = np.concatenate([[0.0], np.cumsum(seg)])
    arc = cum - np.repeat(cum[starts], counts)
    length = arc[starts + counts - 1]
    total = np.repeat(length, counts)
    rank = np.arange(len(points)) - np.repeat(starts, counts)
    even = rank / np.repeat(counts - 1, counts)
    frac = np.where(total > 0.0, arc / np.where(total > 0.0, total, 1.0), even)
    return frac, length


def _resample_packed(
    points: np.ndarray, frac: np.ndarray, counts: np.ndarray, num_out: np.ndarray
) -> np.ndarray:
    """Resample every packed line ``i`` to ``num_out[i]`` vertices evenly spaced in arc length.

    Line ``i`` occupies [2 i, 2 i + 1] on one increasing axis, so one ``np.interp`` serves
    all lines. Returns (sum(num_out), 2) float64.
    """
    lines = np.arange(len(counts))
    xp = frac + 2.0 * np.repeat(lines, counts)
    out_starts = np.concatenate([[0], np.cumsum(num_out)[:-1]])
    rank = np.arange(int(num_out.sum())) - np.repeat(out_starts, num_out)
    q = rank / np.repeat(num_out - 1, num_out) + 2.0 * np.repeat(lines, num_out)
    return np.stack([np.interp(q, xp, points[:, 0]), np.interp(q, xp, points[:, 1])], axis=1)


def midpoint_centerlines(
    lefts: list[np.ndarray], rights: list[np.ndarray], spacing_m: float
) -> list[np.ndarray]:
    """Centerlines of lanes from their boundaries.

    Lane ``i``'s boundaries are both resampled to ``n_i = max(2, ceil(mean length /
    spacing_m) + 1)`` vertices evenly spaced in arc length and averaged point by point.

    Args:
        lefts: L left boundaries, (N_i, 2) metres, N_i >= 2, in the direction of travel.
        rights: L right boundaries, (M_i, 2) metres, M_i >= 2, same order.
        spacing_m: target distance between consecutive centerline vertices, metres.

    Returns:
        L centerlines, (n_i, 2) float64, first vertex at the lane start.
    """
    if not lefts:
        return []
    left_pts, left_starts, left_counts = _pack(lefts)
    right_pts, right_starts, right_counts = _pack(rights)
    left_frac, left_len = _arc_fractions(left_pts, left_starts, left_counts)
    right_frac, right_len = _arc_fractions(right_pts, right_starts, right_counts)
    num = np.maximum(2, np.ceil(0.5 * (left_len + right_len) / spacing_m).astype(np.int64) + 1)
    left_rs = _resample_packed(left_pts, left_frac, left_counts, num)
    right_rs = _resample_packed(right_pts, right_frac, right_counts, num)
    center = 0.5 * (left_rs + right_rs)
    return np.split(center, np.cumsum(num)[:-1])


def midpoint_centerline(left: np.ndarray, right: np.ndarray, spacing_m: float) -> np.ndarray:
    """Centerline of one lane; see :func:`midpoint_centerlines`. Returns (n, 2) float64."""
    return midpoint_centerlines([left], [right], spacing_m)[0]


def polyline_bboxes(lines: list[np.ndarray]) -> np.ndarray:
    """(L, 4) float64 (x_min, y_min, x_max, y_max) of each (N_i, 2) polyline, N_i >= 1."""
    if not lines:
        return np.zeros((0, 4), np.float64)
    points, starts, _ = _pack(lines)
    lo = np.minimum.reduceat(points, starts, axis=0)
    hi = np.maximum.reduceat(points, starts, axis=0)
    return np.concatenate([lo, hi], axis=1)

"""OpenCV drawing primitives of the rasterizer, in metres (conversion via :mod:`geometry`).

Every function draws into a preallocated uint8 image in place. Lines and boxes use
``cv2.LINE_AA`` with ``shift`` fractional bits, so a vertex keeps its sub-pixel position.
"""

from __future__ import annotations

import cv2
import numpy as np

from home_lab.raster.channels import heading_to_rgb
from home_lab.raster.geometry import Grid, pixels_to_mask_affine, to_cv_fixed_point
from home_lab.types import Polylines


def check_image(image: np.ndarray, grid: Grid, channels: int | None = None) -> None:
    """Raise ``ValueError`` unless ``image`` is a C-contiguous uint8 (H, W[, channels])."""
    shape = (grid.size_px, grid.size_px) + (() if channels is None else (channels,))
    if image.dtype != np.uint8 or image.shape != shape or not image.flags.c_contiguous:
        raise ValueError(
            f"draw target must be a C-contiguous uint8 array of shape {shape}, "
            f"got {image.dtype} {image.shape}"
        )


def draw_drivable(
    image: np.ndarray, mask: np.ndarray, metres_to_mask: np.ndarray, grid: Grid
) -> None:
    """Warp a drivable-area mask into ``image`` (H, W) uint8 (bilinear, 0 outside the mask).

    Args:
        image: (H, W) uint8 destination, overwritten.
        mask: (H_d, W_d) bool (or 0/1 integer) drivable-area mask.
        metres_to_mask: (3, 3) map from target-frame metres to mask (col, row).
        grid: the destination grid.
    """
    check_image(image, grid)
    if mask.ndim != 2 or mask.size == 0:
        raise ValueError(f"LocalMap.drivable must be a non-empty 2-D mask, got {mask.shape}")
    src = np.where(mask, np.uint8(255), np.uint8(0))
    cv2.warpAffine(
        src,
        pixels_to_mask_affine(grid, metres_to_mask),
        (grid.size_px, grid.size_px),
        dst=image,
        flags=cv2.INTER_LINEAR | cv2.WARP_INVERSE_MAP,
        borderMode=cv2.BORDER_CONSTANT,
        borderValue=0,
    )


def _segment_starts(lines: Polylines) -> np.ndarray:
    """(S,) int64 index of the first vertex of every segment of every polyline."""
    n = len(lines.points)
    if n < 2:
        return np.zeros(0, np.int64)
    keep = np.ones(n - 1, dtype=bool)
    starts = lines.offsets[1:-1]
    keep[starts[(starts >= 1) & (starts <= n - 1)] - 1] = False  # across two polylines
    return np.flatnonzero(keep)


def _visible(fixed: np.ndarray, seg: np.ndarray, grid: Grid, shift: int) -> np.ndarray:
    """(S,) bool: whether the bounding box of each segment touches the image (1 px margin)."""
    a, b = fixed[seg], fixed[seg + 1]  # (S, 2) fixed-point (col, row)
    lo = float(-1 << shift)
    hi = float(grid.size_px << shift)
    return np.all((np.maximum(a, b) >= lo) & (np.minimum(a, b) <= hi), axis=1)


def _runs(
    fixed: np.ndarray, seg: np.ndarray, lane: np.ndarray, key: np.ndarray
) -> tuple[list[np.ndarray], np.ndarray]:
    """Join consecutive segments of one polyline with the same ``key`` into polylines.

    Args:
        fixed: (N, 2) int32 vertices.
        seg: (S,) increasing index of each kept segment's first vertex.
        lane: (S,) polyline of each segment.
        key: (S,) int64 grouping key (e.g. heading bin).

    Returns:
        The R runs as (n_r + 1, 2) int32 arrays, and their (R,) keys.
    """
    if not len(seg):
        return [], np.zeros(0, np.int64)
    new_run = np.ones(len(seg), dtype=bool)
    new_run[1:] = (lane[1:] != lane[:-1]) | (key[1:] != key[:-1]) | (seg[1:] != seg[:-1] + 1)
    first = np.flatnonzero(new_run)
    last = np.append(first[1:], len(seg)) - 1
    lo, hi = seg[first].tolist(), (seg[last] + 2).tolist()  # vertices [lo, hi) of each run
    return [fixed[a:b] for a, b in zip(lo, hi, strict=True)], key[first]


def draw_polylines(
    image: np.ndarray, lines: Polylines, grid: Grid, thickness_px: int, shift: int
) -> None:
    """Draw every polyline into ``image`` (H, W) uint8 at value 255, anti-aliased.

    Args:
        image: (H, W) uint8 destination, drawn over.
        lines: L polylines in metres.
        grid: the destination grid.
        thickness_px: line thickness in pixels (1 = thinnest anti-aliased line).
        shift: fractional bits of the fixed-point vertices.
    """
    check_image(image, grid)
    fixed = to_cv_fixed_point(grid, lines.points, shift)
    seg = _segment_starts(lines)
    seg = seg[_visible(fixed, seg, grid, shift)]
    lane = np.searchsorted(lines.offsets, seg, side="right")
    runs, _ = _runs(fixed, seg, lane, np.zeros(len(seg), np.int64))
    if runs:
        cv2.polylines(image, runs, False, 255, thickness_px, cv2.LINE_AA, shift)


def segment_bins(lines: Polylines, seg: np.ndarray, hue_bins: int) -> np.ndarray:
    """(S,) int64 heading bin of each segment: bin b is centred on angle 2 pi b / hue_bins."""
    delta = (lines.points[seg + 1] - lines.points[seg]).astype(np.float64)
    theta = np.arctan2(delta[:, 1], delta[:, 0])
    return np.rint(theta * (hue_bins / (2.0 * np.pi))).astype(np.int64) % hue_bins


def draw_centerlines(
    image_rgb: np.ndarray,
    lines: Polylines,
    grid: Grid,
    thickness_px: int,
    hue_bins: int,
    shift: int,
) -> None:
    """Draw directed centerlines into ``image_rgb`` (H, W, 3), coloured by segment heading.

    Each segment is drawn in ``heading_to_rgb`` of its direction, the angle quantised to
    ``hue_bins`` bins (error at most pi / hue_bins); consecutive segments of one bin are drawn
    as one polyline and each bin by one OpenCV call. Zero-length segments (no heading) are
    skipped.

    Args:
        image_rgb: (H, W, 3) uint8 destination, drawn over.
        lines: L directed polylines in metres (first vertex = lane start).
        grid: the destination grid.
        thickness_px: line thickness in pixels.
        hue_bins: number of heading bins over the full circle.
        shift: fractional bits of the fixed-point vertices.
    """
    check_image(image_rgb, grid, channels=3)
    fixed = to_cv_fixed_point(grid, lines.points, shift)
    seg = _segment_starts(lines)
    moving = np.any(lines.points[seg + 1] != lines.points[seg], axis=1)
    seg = seg[moving & _visible(fixed, seg, grid, shift)]
    lane = np.searchsorted(lines.offsets, seg, side="right")
    runs, bins = _runs(fixed, seg, lane, segment_bins(lines, seg, hue_bins))
    if not runs:
        return
    order = np.argsort(bins, kind="stable")
    ordered = [runs[i] for i in order.tolist()]
    present, starts = np.unique(bins[order], return_index=True)
    colours = heading_to_rgb(present * (2.0 * np.pi / hue_bins)).tolist()
    ends = [*starts[1:].tolist(), len(order)]
    for colour, lo, hi in zip(colours, starts.tolist(), ends, strict=True):
        cv2.polylines(
            image_rgb, ordered[lo:hi], False, tuple(colour), thickness_px, cv2.LINE_AA, shift
        )


#: Inset (pixels) applied to each side of a filled box before ``cv2.fillPoly(..., LINE_AA)``.
#: OpenCV's anti-aliased fill covers the pixels its rounding puts inside the polygon *plus* an
#: anti-aliased outline, so it inflates a 9 x 4 px box to about 54 px^2 (true: 36). Measured over
#: random sub-pixel poses, a 0.6 px inset restores the area to within a few percent and keeps the
#: centroid within about 0.05 px on average, including boxes whose edges fall on pixel borders.
AA_FILL_INSET_PX = 0.6


def draw_boxes(image: np.ndarray, corners_fixed: np.ndarray, shift: int) -> None:
    """Fill oriented boxes into ``image`` (H, W) uint8 at value 255, anti-aliased.

    Args:
        image: (H, W) uint8 destination, drawn over.
        corners_fixed: (n, 4, 2) int32 fixed-point (col, row) corners, from
            :func:`geometry.to_cv_fixed_point`.
        shift: fractional bits of ``corners_fixed``.
    """
    if len(corners_fixed):
        cv2.fillPoly(image, list(corners_fixed), 255, cv2.LINE_AA, shift)

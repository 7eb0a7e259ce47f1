"""OpenCV drawing primitives of the rasterizer, in metres (conversion via :mod:`geometry`).

Every function draws into a preallocated uint8 image in place. Lines and boxes use
``cv2.LINE_AA`` with ``shift`` fractional bits, so a vertex keeps its sub-pixel position.
"""

from __future__ import annotations

import cv2
import numpy as np

from home_lab.geometry import Grid, pixels_to_mask_affine, to_cv_fixed_point
from home_lab.raster.channels import heading_to_rgb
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
    binary = mask if mask.dtype == np.bool_ else mask != 0
    src = np.multiply(binary.view(np.uint8), np.uint8(255), dtype=np.uint8)  # 0 / 255
    cv2.warpAffine(
        src,
        pixels_to_mask_affine(grid, metres_to_mask),
        (grid.size_px, grid.size_px),
        dst=image,
        flags=cv2.INTER_LINEAR | cv2.WARP_INVERSE_MAP,
        borderMode=cv2.BORDER_CONSTANT,
        borderValue=0,
    )


def concat_polylines(*parts: Polylines) -> Polylines:
    """One :class:`Polylines` holding the polylines of every part, in order."""
    points = np.concatenate([p.points for p in parts], axis=0)
    sizes = np.concatenate([np.diff(p.offsets) for p in parts])
    return Polylines(
        points=points, offsets=np.concatenate([[0], np.cumsum(sizes)]).astype(np.int64)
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
    lo, hi = -1 << shift, grid.size_px << shift
    col, row = fixed[:, 0], fixed[:, 1]  # planes: numpy is slow on a trailing axis of 2
    c0, c1, r0, r1 = col[seg], col[seg + 1], row[seg], row[seg + 1]
    inside = (np.maximum(c0, c1) >= lo) & (np.minimum(c0, c1) <= hi)
    return inside & (np.maximum(r0, r1) >= lo) & (np.minimum(r0, r1) <= hi)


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
    x, y = lines.points[:, 0], lines.points[:, 1]
    theta = np.arctan2(y[seg + 1] - y[seg], x[seg + 1] - x[seg]).astype(np.float64)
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
    x, y = lines.points[:, 0], lines.points[:, 1]
    moving = (x[seg + 1] != x[seg]) | (y[seg + 1] != y[seg])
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
#: random sub-pixel poses, a 0.6 px inset makes the mean area right (each box within about 20 %)
#: and keeps the centroid unbiased (mean error < 0.05 px, worst about 0.4 px), including boxes
#: whose edges fall on pixel borders (tests/raster/test_raster_draw.py).
AA_FILL_INSET_PX = 0.6


def draw_boxes(image: np.ndarray, corners_fixed: np.ndarray, shift: int) -> None:
    """Fill oriented boxes into ``image`` (H, W) uint8 at value 255, anti-aliased, one by one.

    One OpenCV call per box: a single ``fillPoly`` call with several polygons fills them with
    the even-odd rule, so two overlapping boxes would leave a hole where they overlap.

    Args:
        image: (H, W) uint8 destination, drawn over.
        corners_fixed: (n, 4, 2) int32 fixed-point (col, row) corners, from
            :func:`geometry.to_cv_fixed_point`.
        shift: fractional bits of ``corners_fixed``.
    """
    for box in corners_fixed:
        cv2.fillPoly(image, [box], 255, cv2.LINE_AA, shift)


def _min4(v: np.ndarray) -> np.ndarray:
    return np.minimum(np.minimum(v[..., 0], v[..., 1]), np.minimum(v[..., 2], v[..., 3]))


def _max4(v: np.ndarray) -> np.ndarray:
    return np.maximum(np.maximum(v[..., 0], v[..., 1]), np.maximum(v[..., 2], v[..., 3]))


def overlapping_boxes(x: np.ndarray, y: np.ndarray, valid: np.ndarray, margin: float) -> np.ndarray:
    """(N, n) bool: valid boxes that overlap (or come within ``margin`` of) another valid box
    of the same step ``k``, by the separating-axis test on convex quadrilaterals.

    Args:
        x: (N, n, 4) corner x (any units), corners in the order of :func:`agents.box_corners`.
        y: (N, n, 4) corner y.
        valid: (N, n) bool.
        margin: distance below which two boxes count as overlapping.
    """
    out = np.zeros(valid.shape, dtype=bool)
    if valid.shape[1] < 2:
        return out
    x, y = x.astype(np.float64), y.astype(np.float64)  # separate planes: long numpy loops
    cx, cy = 0.5 * (x[..., 0] + x[..., 2]), 0.5 * (y[..., 0] + y[..., 2])  # diagonal midpoint
    r = np.sqrt(_max4(np.square(x - cx[..., None]) + np.square(y - cy[..., None])))
    dx, dy = cx[:, :, None] - cx[:, None], cy[:, :, None] - cy[:, None]  # (N, n, n)
    reach = r[:, :, None] + r[:, None] + margin
    near = (dx * dx + dy * dy < reach * reach) & valid[:, :, None] & valid[:, None, :]
    near &= np.triu(np.ones(valid.shape[1], bool), k=1)
    k, i, j = np.nonzero(near)
    if not len(k):
        return out
    a = np.stack([x[k, i], y[k, i]], axis=-1)  # (M, 4, 2)
    b = np.stack([x[k, j], y[k, j]], axis=-1)
    axes = np.concatenate([a[:, :1] - a[:, 1:2], a[:, :1] - a[:, 3:], b[:, :1] - b[:, 1:2],
                           b[:, :1] - b[:, 3:]], axis=1)  # fmt: skip  # (M, 4, 2) edge normals
    axes /= np.maximum(np.linalg.norm(axes, axis=-1, keepdims=True), 1e-12)
    pa = np.einsum("mcd,mad->mac", a, axes)  # (M, 4 axes, 4 corners)
    pb = np.einsum("mcd,mad->mac", b, axes)
    apart = (pa.max(-1) + margin < pb.min(-1)) | (pb.max(-1) + margin < pa.min(-1))
    hit = ~apart.any(axis=1)
    out[k[hit], i[hit]] = True
    out[k[hit], j[hit]] = True
    return out


def draw_box_stack(
    stack: np.ndarray, cols: np.ndarray, rows: np.ndarray, valid: np.ndarray, shift: int
) -> None:
    """Fill boxes into a stack of channels, box ``j`` of step ``k`` into ``stack[k]``.

    Same pixels as :func:`draw_boxes` per channel, in fewer OpenCV calls: the C-contiguous
    (N, H, W) stack is one (N * H, W) image, so one call fills every box of every step (step
    ``k`` shifted down by ``k * H`` rows). A multi-polygon fill uses the even-odd rule, so boxes
    that overlap another box of their step (:func:`overlapping_boxes`) are drawn one by one
    instead, and so are boxes near a channel's top or bottom row, which would spill into the
    neighbouring channel. Boxes wholly outside the image are skipped.

    Args:
        stack: (N, H, W) C-contiguous uint8, drawn over.
        cols: (N, n, 4) int32 fixed-point corner columns (:func:`geometry.to_cv_fixed_point`).
        rows: (N, n, 4) int32 fixed-point corner rows.
        valid: (N, n) bool, which boxes to draw.
        shift: fractional bits of ``cols`` and ``rows``.
    """
    N, H, W = stack.shape
    if stack.dtype != np.uint8 or not stack.flags.c_contiguous:
        raise ValueError(f"box stack must be C-contiguous uint8, got {stack.dtype}")
    margin = 2 << shift  # anti-aliasing reaches about one pixel past the polygon
    top, bottom = _min4(rows), _max4(rows)
    valid = valid & (_max4(cols) >= -margin) & (_min4(cols) <= ((W - 1) << shift) + margin)
    valid &= (bottom >= -margin) & (top <= ((H - 1) << shift) + margin)  # in view
    clear = (top >= margin) & (bottom <= ((H - 1) << shift) - margin)
    fast = valid & clear
    crowded = np.flatnonzero(valid.sum(axis=1) >= 2)  # steps where boxes could overlap
    if len(crowded):
        hit = overlapping_boxes(cols[crowded], rows[crowded], valid[crowded], float(1 << shift))
        fast[crowded] &= ~hit
    if fast.any():
        band = (np.arange(N, dtype=np.int32) * (H << shift))[:, None, None]
        corners = np.stack([cols[fast], (rows + band)[fast]], axis=-1)  # (m, 4, 2)
        tall = stack.reshape(N * H, W)  # a view: the stack is contiguous
        cv2.fillPoly(tall, list(corners), 255, cv2.LINE_AA, shift)
    slow = valid & ~fast
    if slow.any():
        corners = np.stack([cols[slow], rows[slow]], axis=-1)
        for k, box in zip(np.nonzero(slow)[0].tolist(), corners, strict=True):
            cv2.fillPoly(stack[k], [box], 255, cv2.LINE_AA, shift)

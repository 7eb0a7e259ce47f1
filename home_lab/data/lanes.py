"""Lane geometry shared by the map sources: boundaries from centerlines, a spatial index."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from home_lab.types import Polylines


def offset_polyline(points: np.ndarray, offset_m: float) -> np.ndarray:
    """Shift a polyline sideways by ``offset_m`` (positive = to its left).

    Each vertex moves along the unit normal of the averaged direction of its adjacent
    segments (the left normal of direction (dx, dy) is (-dy, dx)).

    Args:
        points: (N, 2) vertices, N >= 1, metres.
        offset_m: signed lateral offset in metres.

    Returns:
        (N, 2) float32 shifted vertices (a single vertex is returned unchanged).
    """
    pts = np.asarray(points, dtype=np.float64)
    if len(pts) < 2:
        return pts.astype(np.float32)
    seg = np.diff(pts, axis=0)
    seg /= np.maximum(np.linalg.norm(seg, axis=1, keepdims=True), 1e-9)
    tangent = np.empty_like(pts)
    tangent[0], tangent[-1] = seg[0], seg[-1]
    tangent[1:-1] = seg[:-1] + seg[1:]
    tangent /= np.maximum(np.linalg.norm(tangent, axis=1, keepdims=True), 1e-9)
    normal = np.stack([-tangent[:, 1], tangent[:, 0]], axis=1)
    return (pts + offset_m * normal).astype(np.float32)


@dataclass
class LaneIndex:
    """Uniform-grid spatial index over lane bounding boxes (city frame).

    A query touches only the grid cells that overlap the query square, so its cost depends
    on the local lane density, not on the number of lanes in the city.

    Attributes:
        bboxes: (L, 4) float64 per-lane (x_min, y_min, x_max, y_max), metres.
        cell_m: grid cell side, metres.
        cells: map from (cell_x, cell_y) to the int64 indices of lanes touching the cell.
    """

    bboxes: np.ndarray
    cell_m: float
    cells: dict[tuple[int, int], np.ndarray]

    @staticmethod
    def build(bboxes: np.ndarray, cell_m: float = 25.0) -> LaneIndex:
        """Index (L, 4) bounding boxes."""
        buckets: dict[tuple[int, int], list[int]] = {}
        lo = np.floor(bboxes[:, :2] / cell_m).astype(np.int64)
        hi = np.floor(bboxes[:, 2:] / cell_m).astype(np.int64)
        for i in range(len(bboxes)):
            for cx in range(lo[i, 0], hi[i, 0] + 1):
                for cy in range(lo[i, 1], hi[i, 1] + 1):
                    buckets.setdefault((cx, cy), []).append(i)
        cells = {k: np.asarray(v, dtype=np.int64) for k, v in buckets.items()}
        return LaneIndex(bboxes=np.asarray(bboxes, np.float64), cell_m=cell_m, cells=cells)

    def query(self, center: np.ndarray, radius_m: float) -> np.ndarray:
        """Sorted indices of lanes whose bounding box comes within ``radius_m`` of ``center``."""
        cx0, cy0 = np.floor((center - radius_m) / self.cell_m).astype(np.int64)
        cx1, cy1 = np.floor((center + radius_m) / self.cell_m).astype(np.int64)
        found = [
            self.cells[(cx, cy)]
            for cx in range(cx0, cx1 + 1)
            for cy in range(cy0, cy1 + 1)
            if (cx, cy) in self.cells
        ]
        if not found:
            return np.zeros(0, dtype=np.int64)
        cand = np.unique(np.concatenate(found))
        box = self.bboxes[cand]
        # distance from the centre to each box (0 inside)
        dx = np.maximum(np.maximum(box[:, 0] - center[0], center[0] - box[:, 2]), 0.0)
        dy = np.maximum(np.maximum(box[:, 1] - center[1], center[1] - box[:, 3]), 0.0)
        return cand[dx * dx + dy * dy <= radius_m * radius_m]


def offset_polylines(lines: Polylines, offset_m: float) -> Polylines:
    """:func:`offset_polyline` applied to every polyline of a flat set at once (vectorised).

    Args:
        lines: L polylines, each with >= 1 vertex.
        offset_m: signed lateral offset in metres (positive = left).
    """
    pts = lines.points.astype(np.float64)
    n = len(pts)
    if n == 0:
        return lines
    starts, ends = lines.offsets[:-1], lines.offsets[1:] - 1  # first / last vertex of each
    seg = np.zeros_like(pts)  # seg[i] = direction from vertex i to i + 1 (0 at polyline ends)
    seg[:-1] = np.diff(pts, axis=0)
    seg[ends] = 0.0
    seg /= np.maximum(np.linalg.norm(seg, axis=1, keepdims=True), 1e-9)
    before = np.zeros_like(seg)  # direction of the segment arriving at vertex i
    before[1:] = seg[:-1]
    before[starts] = 0.0
    tangent = seg + before
    tangent /= np.maximum(np.linalg.norm(tangent, axis=1, keepdims=True), 1e-9)
    normal = np.stack([-tangent[:, 1], tangent[:, 0]], axis=1)
    return Polylines(points=(pts + offset_m * normal).astype(np.float32), offsets=lines.offsets)

"""Argoverse 2 scenario map: ``log_map_archive_<scenario_id>.json`` -> :class:`LocalMap` cuts.

The JSON (one per motion-forecasting scenario, city frame, metres) holds:

* ``lane_segments``: id -> ``{id, is_intersection, lane_type, left_lane_boundary,
  right_lane_boundary, left_lane_mark_type, right_lane_mark_type, predecessors, successors,
  left_neighbor_id, right_neighbor_id}``; boundaries are lists of ``{x, y, z}`` that run in the
  lane's direction of travel (some archives also carry a ``centerline``; it is not needed);
* ``drivable_areas``: id -> ``{id, area_boundary}``, one closed polygon of ``{x, y, z}`` each;
* ``pedestrian_crossings``: id -> ``{id, edge1, edge2}`` (not used by HOME).

The map has no turn directions and no traffic-control flags: the cut reports
``TurnDirection.NONE`` and ``False``. Centerlines are the average of the two boundaries after
resampling both to a common number of points, evenly spaced in arc length
(:mod:`home_lab.data.sources.argoverse2_lanes`).
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any, Final

import cv2
import numpy as np

from home_lab.data.errors import DataError
from home_lab.data.lanes import LaneIndex
from home_lab.data.sources.argoverse2_lanes import midpoint_centerlines, polyline_bboxes
from home_lab.geometry import Grid
from home_lab.types import LocalMap, Polylines, TurnDirection

#: Lane types of the Argoverse 2 map.
LANE_TYPES: Final = ("VEHICLE", "BIKE", "BUS")
#: Fixed-point bits of the sub-pixel vertex coordinates handed to ``cv2.fillPoly``.
_FILL_SHIFT: Final = 4


def _xy(value: Any, path: Path, field: str, min_points: int) -> np.ndarray:
    """(N, 2) float64 from a JSON list of ``{x, y, ...}`` points, validated."""
    if not isinstance(value, list) or len(value) < min_points:
        raise DataError(
            path, field, f"expected a list of >= {min_points} {{x, y}} points", "corrupt_map"
        )
    try:
        xy = np.array([(p["x"], p["y"]) for p in value], dtype=np.float64)
    except (KeyError, TypeError, ValueError) as exc:
        msg = f"expected points with numeric x, y: {exc}"
        raise DataError(path, field, msg, "corrupt_map") from exc
    if not np.isfinite(xy).all():
        raise DataError(path, field, "expected finite x, y, found NaN/inf", "corrupt_map")
    return xy


def _section(data: Any, path: Path, key: str) -> dict[str, Any]:
    if not isinstance(data, dict) or not isinstance(data.get(key), dict):
        raise DataError(path, key, "expected a JSON object under this top-level key", "corrupt_map")
    section: dict[str, Any] = data[key]
    return section


@dataclass(frozen=True)
class Av2LaneSegment:
    """One lane segment, city frame.

    Attributes:
        lane_id: the map's segment id.
        left: (N_l, 2) float64 left boundary, metres.
        right: (N_r, 2) float64 right boundary, metres.
        centerline: (n, 2) float64 midpoint centerline, metres.
        is_intersection: whether the segment lies in an intersection.
        lane_type: ``VEHICLE``, ``BIKE`` or ``BUS``.
    """

    lane_id: int
    left: np.ndarray
    right: np.ndarray
    centerline: np.ndarray
    is_intersection: bool
    lane_type: str


def parse_lane_segment(raw: Any, path: Path, key: str) -> Av2LaneSegment:
    """Validate one ``lane_segments`` entry (its centerline is left empty, (0, 2))."""
    where = f"lane_segments.{key}"
    if not isinstance(raw, dict):
        raise DataError(path, where, "expected a JSON object", "corrupt_map")
    left = _xy(raw.get("left_lane_boundary"), path, f"{where}.left_lane_boundary", 2)
    right = _xy(raw.get("right_lane_boundary"), path, f"{where}.right_lane_boundary", 2)
    inter = raw.get("is_intersection")
    if not isinstance(inter, bool):
        msg = f"expected true/false, got {inter!r}"
        raise DataError(path, f"{where}.is_intersection", msg, "corrupt_map")
    lane_type = raw.get("lane_type", "VEHICLE")
    if lane_type not in LANE_TYPES:
        msg = f"expected one of {LANE_TYPES}, got {lane_type!r}"
        raise DataError(path, f"{where}.lane_type", msg, "corrupt_map")
    try:
        lane_id = int(raw.get("id", key))
    except (TypeError, ValueError) as exc:
        msg = f"expected an integer id: {exc}"
        raise DataError(path, f"{where}.id", msg, "corrupt_map") from exc
    empty = np.zeros((0, 2), np.float64)
    return Av2LaneSegment(lane_id, left, right, empty, inter, str(lane_type))


def read_map_json(path: Path) -> dict[str, Any]:
    """Load a map archive JSON, turning I/O and syntax errors into :class:`DataError`."""
    try:
        with open(path, encoding="utf-8") as f:
            data = json.load(f)
    except FileNotFoundError as exc:
        raise DataError(path, "", "map archive file does not exist", "missing_map") from exc
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise DataError(path, "", f"cannot parse map JSON: {exc}", "corrupt_map") from exc
    if not isinstance(data, dict):
        raise DataError(path, "", "expected a JSON object at the top level", "corrupt_map")
    return data


class Argoverse2Map:
    """The lane segments and drivable areas of one Argoverse 2 scenario (city frame).

    Implements :class:`home_lab.types.MapSource`. Per-lane and per-area bounding boxes are
    indexed once at construction, so a :meth:`local_map` cut only touches nearby elements.

    Args:
        lanes: the lane segments.
        drivable_areas: closed drivable-area polygons, each (N_i, 2) float64 city metres.
        drivable_resolution_m: pixel side of the drivable mask of a cut (paper: 0.5 m).
        lane_types: lane types to keep (default: all of ``VEHICLE``, ``BIKE``, ``BUS``).
    """

    def __init__(
        self,
        lanes: list[Av2LaneSegment],
        drivable_areas: list[np.ndarray],
        drivable_resolution_m: float = 0.5,
        lane_types: tuple[str, ...] = LANE_TYPES,
    ) -> None:
        if drivable_resolution_m <= 0:
            raise ValueError(f"drivable_resolution_m must be > 0, got {drivable_resolution_m}")
        unknown = set(lane_types) - set(LANE_TYPES)
        if unknown:
            raise ValueError(f"lane_types: unknown {sorted(unknown)}, expected {LANE_TYPES}")
        self.lanes = [ln for ln in lanes if ln.lane_type in lane_types]
        self.drivable_areas = [np.asarray(a, np.float64) for a in drivable_areas]
        self.drivable_resolution_m = drivable_resolution_m
        self.lane_ids = np.array([ln.lane_id for ln in self.lanes], np.int64)
        self._inter = np.array([ln.is_intersection for ln in self.lanes], bool)
        left = polyline_bboxes([ln.left for ln in self.lanes])
        right = polyline_bboxes([ln.right for ln in self.lanes])
        lane_boxes = np.c_[
            np.minimum(left[:, :2], right[:, :2]), np.maximum(left[:, 2:], right[:, 2:])
        ]
        self._lane_index = LaneIndex.build(lane_boxes)
        self._area_index = LaneIndex.build(polyline_bboxes(self.drivable_areas))

    @staticmethod
    def from_json(
        path: Path,
        centerline_spacing_m: float = 1.0,
        drivable_resolution_m: float = 0.5,
        lane_types: tuple[str, ...] = LANE_TYPES,
    ) -> Argoverse2Map:
        """Read a ``log_map_archive_<scenario_id>.json`` file.

        Args:
            path: the map archive.
            centerline_spacing_m: vertex spacing of the derived centerlines, metres.
            drivable_resolution_m: pixel side of the drivable masks of cuts, metres.
            lane_types: lane types to keep.

        Raises:
            DataError: missing or unparsable file, missing sections, a lane or area with
                malformed points, or a map without lane segments or drivable areas.
        """
        path = Path(path)
        if centerline_spacing_m <= 0:
            raise ValueError(f"centerline_spacing_m must be > 0, got {centerline_spacing_m}")
        data = read_map_json(path)
        raw_lanes = _section(data, path, "lane_segments")
        raw_areas = _section(data, path, "drivable_areas")
        if not raw_lanes:
            raise DataError(path, "lane_segments", "map has no lane segments", "corrupt_map")
        if not raw_areas:
            raise DataError(path, "drivable_areas", "map has no drivable areas", "corrupt_map")
        lanes = [parse_lane_segment(v, path, k) for k, v in raw_lanes.items()]
        centers = midpoint_centerlines(
            [ln.left for ln in lanes], [ln.right for ln in lanes], centerline_spacing_m
        )
        lanes = [replace(ln, centerline=c) for ln, c in zip(lanes, centers, strict=True)]
        areas = []
        for key, raw in raw_areas.items():
            boundary = raw.get("area_boundary") if isinstance(raw, dict) else None
            areas.append(_xy(boundary, path, f"drivable_areas.{key}.area_boundary", 3))
        return Argoverse2Map(lanes, areas, drivable_resolution_m, lane_types)

    @property
    def lane_bboxes(self) -> np.ndarray:
        """(L, 4) float64 per-lane (x_min, y_min, x_max, y_max) over both boundaries, m."""
        return self._lane_index.bboxes

    def lanes_near(self, center: np.ndarray, radius_m: float) -> np.ndarray:
        """(L,) int64 indices into ``self.lanes`` whose bounding box is within ``radius_m``."""
        return self._lane_index.query(np.asarray(center, np.float64), radius_m)

    def local_map(self, origin: np.ndarray, heading: float, radius_m: float) -> LocalMap:
        """Lanes within ``radius_m`` of ``origin`` and the drivable mask, in the target frame.

        Args:
            origin: (2,) city metres, the frame origin.
            heading: radians, city angle of the frame's +x axis.
            radius_m: lanes whose bounding box comes this close are kept; the drivable mask
                covers the square of half-side ``radius_m`` (rounded up to whole pixels).

        Returns:
            The cut; ``drivable`` is (S, S) with ``S = 2 * ceil(radius_m / resolution) + 1``
            and the origin at the centre pixel.
        """
        origin = np.asarray(origin, np.float64)
        c, s = math.cos(heading), math.sin(heading)
        rot = np.array([[c, -s], [s, c]])  # local -> city; city -> local is (p - o) @ rot
        idx = self.lanes_near(origin, radius_m)
        lanes = [self.lanes[i] for i in idx]
        center = [(ln.centerline - origin) @ rot for ln in lanes]
        left = [(ln.left - origin) @ rot for ln in lanes]
        right = [(ln.right - origin) @ rot for ln in lanes]
        drivable, transform = self.drivable_mask(origin, rot, radius_m)
        return LocalMap(
            centerlines=Polylines.from_list(center),
            left_boundaries=Polylines.from_list(left),
            right_boundaries=Polylines.from_list(right),
            turn_direction=np.full(len(idx), TurnDirection.NONE, np.int8),
            is_intersection=self._inter[idx].copy(),
            has_traffic_control=np.zeros(len(idx), bool),
            drivable=drivable,
            drivable_transform=transform,
        )

    def drivable_mask(
        self, origin: np.ndarray, rot: np.ndarray, radius_m: float
    ) -> tuple[np.ndarray, np.ndarray]:
        """Rasterise the drivable areas around a pose.

        A pixel is drivable when its centre lies inside a polygon; ``cv2.fillPoly`` also fills
        the pixels the outline crosses, so areas grow by at most one pixel at their edges.

        Args:
            origin: (2,) city metres.
            rot: (2, 2) local -> city rotation.
            radius_m: half-side of the covered square, metres.

        Returns:
            (S, S) bool mask (pixel centres at integers, the origin at pixel (S // 2, S // 2))
            and the (3, 3) float64 target-frame metres -> (col, row) matrix.
        """
        half_px = math.ceil(radius_m / self.drivable_resolution_m)
        grid = Grid(2 * half_px + 1, self.drivable_resolution_m)
        mask = np.zeros((grid.size_px, grid.size_px), np.uint8)
        reach = grid.extent_m / math.sqrt(2.0) + self.drivable_resolution_m  # square's corners
        for i in self._area_index.query(origin, reach):
            colrow = grid.to_pixels((self.drivable_areas[i] - origin) @ rot)
            fixed = np.round(colrow * (1 << _FILL_SHIFT)).astype(np.int32).reshape(-1, 1, 2)
            # one call per polygon: a multi-polygon call would cancel overlaps (even-odd)
            cv2.fillPoly(mask, [fixed], 1, lineType=cv2.LINE_8, shift=_FILL_SHIFT)
        return mask.astype(bool), grid.metres_to_pixels_affine()

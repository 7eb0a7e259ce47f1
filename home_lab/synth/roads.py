"""Road network of a synthetic city: lane segments, their links, and the geometry helpers.

A :class:`RoadNetwork` is built by the city generators in :mod:`home_lab.synth.cities` from
*carriageways* (directed bundles of parallel lanes cut into aligned segments), *junction
connectors* (lanes inside an intersection, with a turn direction) and free lanes (roundabout
arcs, ramps). Coordinates are city metres; every vertex is rounded to a millimetre so that the
simulator and the written vector map use exactly the same centerlines.

Lane indexing inside a carriageway: ``k = 0`` is the leftmost lane (beside the road spine),
``k = n - 1`` the rightmost one. Traffic drives on the right.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Final

import numpy as np

from home_lab.types import TurnDirection

#: Lane width used by the generator (the Argoverse 1 reader assumes the same fixed width).
LANE_WIDTH_M: Final = 3.8
#: Paved shoulder right of the rightmost lane of a road carriageway (pull-over space).
SHOULDER_M: Final = 2.5
#: Spacing of centerline vertices on straight-ish roads.
VERTEX_SPACING_M: Final = 2.0


@dataclass
class Lane:
    """One lane segment (an Argoverse 1 ``way``).

    Attributes:
        lane_id: id written to the vector map.
        points: (n, 2) float64 centerline, city metres, in driving direction.
        turn: turn direction (only intersection lanes turn).
        is_intersection: True inside junctions and roundabouts.
        has_control: True for lanes governed by a stop control (approaches and connectors).
        left: index of the left neighbour (same direction) or -1.
        right: index of the right neighbour or -1.
        successors: indices of the lanes that follow.
        predecessors: indices of the lanes that precede.
        end_junction: junction whose stop line is at this lane's end, or -1.
        inside_junction: junction this connector lies in, or -1.
        approach: id of the approach (incoming carriageway) for approach lanes and connectors.
        shoulder: True for the rightmost lane of a road carriageway (a shoulder to its right).
        road_after_m: length of road carriageway that follows this segment without a junction.
        highway: True on highway lanes and ramps (faster drivers).
    """

    lane_id: int
    points: np.ndarray
    turn: TurnDirection = TurnDirection.NONE
    is_intersection: bool = False
    has_control: bool = False
    left: int = -1
    right: int = -1
    successors: list[int] = field(default_factory=list)
    predecessors: list[int] = field(default_factory=list)
    end_junction: int = -1
    inside_junction: int = -1
    approach: int = -1
    shoulder: bool = False
    road_after_m: float = 0.0
    highway: bool = False

    @property
    def length(self) -> float:
        """Arc length of the centerline in metres."""
        return float(np.sum(np.linalg.norm(np.diff(self.points, axis=0), axis=1)))


@dataclass
class Carriageway:
    """A directed bundle of parallel lanes, cut into aligned segments.

    Attributes:
        spine: (n, 2) road spine in driving direction (the left edge of lane 0).
        n_lanes: lanes in this direction.
        segments: ``segments[k][m]`` = lane index of lane ``k`` in segment ``m``.
        approach: approach id, used when the carriageway ends at a junction.
    """

    spine: np.ndarray
    n_lanes: int
    segments: list[list[int]]
    approach: int

    def first(self, k: int) -> int:
        return self.segments[k][0]

    def last(self, k: int) -> int:
        return self.segments[k][-1]


@dataclass
class Paint:
    """Drivable-area shapes, rendered by :func:`home_lab.synth.map_writer.rasterize_drivable`.

    Attributes:
        polygons: filled polygons (n, 2), city metres.
        strokes: (polyline (n, 2), width_m) thick polylines.
        discs: (centre (2,), radius_m) filled discs.
        holes: (centre (2,), radius_m) discs cleared after everything else (roundabout islands).
    """

    polygons: list[np.ndarray] = field(default_factory=list)
    strokes: list[tuple[np.ndarray, float]] = field(default_factory=list)
    discs: list[tuple[np.ndarray, float]] = field(default_factory=list)
    holes: list[tuple[np.ndarray, float]] = field(default_factory=list)


@dataclass
class RoadNetwork:
    """All lanes of one city plus what is needed to draw its drivable area.

    Attributes:
        city: three-letter city name.
        city_id: five-digit city id.
        lanes: lane segments; lane ``i`` has id ``lanes[i].lane_id``.
        paint: drivable-area shapes.
        junction_control: per junction, whether it is stop controlled.
    """

    city: str
    city_id: int
    lanes: list[Lane] = field(default_factory=list)
    paint: Paint = field(default_factory=Paint)
    junction_control: list[bool] = field(default_factory=list)
    _next_approach: int = 0

    def add_lane(self, lane: Lane) -> int:
        lane.points = np.round(lane.points, 3)
        self.lanes.append(lane)
        return len(self.lanes) - 1

    def new_approach(self) -> int:
        self._next_approach += 1
        return self._next_approach - 1

    def link(self, a: int, b: int) -> None:
        """Make lane ``b`` a successor of lane ``a``."""
        if b not in self.lanes[a].successors:
            self.lanes[a].successors.append(b)
            self.lanes[b].predecessors.append(a)

    def add_carriageway(self, spine: np.ndarray, n_lanes: int, seg_len_m: float) -> Carriageway:
        """Add ``n_lanes`` parallel lanes right of ``spine``, cut into ~``seg_len_m`` segments."""
        dense = resample(spine, VERTEX_SPACING_M)
        n_seg = max(1, int(round(polyline_length(dense) / seg_len_m)))
        cuts = np.linspace(0, len(dense) - 1, n_seg + 1).round().astype(int)
        cw = Carriageway(dense, n_lanes, [[] for _ in range(n_lanes)], self.new_approach())
        for k in range(n_lanes):
            line = offset_polyline(dense, -(k + 0.5) * LANE_WIDTH_M)
            for m in range(n_seg):
                pts = line[cuts[m] : cuts[m + 1] + 1]
                idx = self.add_lane(Lane(self.next_id(), pts, shoulder=k == n_lanes - 1))
                if m > 0:
                    self.link(cw.segments[k][m - 1], idx)
                cw.segments[k].append(idx)
        for m in range(n_seg):
            for k in range(n_lanes - 1):
                self.lanes[cw.segments[k][m]].right = cw.segments[k + 1][m]
                self.lanes[cw.segments[k + 1][m]].left = cw.segments[k][m]
        for k in range(n_lanes):
            after = 0.0
            for idx in reversed(cw.segments[k]):
                self.lanes[idx].road_after_m = after
                after += self.lanes[idx].length
        return cw

    def next_id(self) -> int:
        return self.city_id * 1000 + len(self.lanes)

    def connect(
        self, a: int, b: int, turn: TurnDirection, junction: int, approach: int, control: bool
    ) -> int:
        """Add a junction connector from the end of lane ``a`` to the start of lane ``b``."""
        pa, pb = self.lanes[a].points, self.lanes[b].points
        pts = hermite(pa[-1], pa[-1] - pa[-2], pb[0], pb[1] - pb[0], 1.0)
        lane = Lane(self.next_id(), pts, turn=turn, is_intersection=True, has_control=control)
        lane.inside_junction, lane.approach = junction, approach
        idx = self.add_lane(lane)
        self.link(a, idx)
        self.link(idx, b)
        return idx


# --- polyline geometry ------------------------------------------------------------------------


def polyline_length(points: np.ndarray) -> float:
    """Arc length of an (n, 2) polyline in metres."""
    return float(np.sum(np.linalg.norm(np.diff(points, axis=0), axis=1)))


def resample(points: np.ndarray, step_m: float) -> np.ndarray:
    """Resample an (n, 2) polyline at near-uniform spacing <= ``step_m``, keeping both ends."""
    seg = np.linalg.norm(np.diff(points, axis=0), axis=1)
    cum = np.concatenate([[0.0], np.cumsum(seg)])
    n = max(2, int(np.ceil(cum[-1] / step_m)) + 1)
    s = np.linspace(0.0, cum[-1], n)
    return np.stack([np.interp(s, cum, points[:, 0]), np.interp(s, cum, points[:, 1])], axis=1)


def vertex_normals(points: np.ndarray) -> np.ndarray:
    """(n, 2) unit left normals at the vertices of an (n, 2) polyline."""
    tang = np.gradient(points, axis=0)
    tang /= np.linalg.norm(tang, axis=1, keepdims=True)
    return np.stack([-tang[:, 1], tang[:, 0]], axis=1)


def offset_polyline(points: np.ndarray, offset_m: float) -> np.ndarray:
    """Shift an (n, 2) polyline sideways by ``offset_m`` (positive = to the left)."""
    return points + offset_m * vertex_normals(points)


def hermite(
    p0: np.ndarray, t0: np.ndarray, p1: np.ndarray, t1: np.ndarray, step_m: float
) -> np.ndarray:
    """Cubic curve from ``p0`` (direction ``t0``) to ``p1`` (direction ``t1``), (n, 2).

    Control points sit at 0.4 of the chord along each end direction, which keeps the curve
    close to a circular arc for turns up to 90 degrees.
    """
    chord = float(np.linalg.norm(p1 - p0))
    u0, u1 = t0 / np.linalg.norm(t0), t1 / np.linalg.norm(t1)
    c0, c1 = p0 + 0.4 * chord * u0, p1 - 0.4 * chord * u1
    n = max(3, int(np.ceil(chord * 1.3 / step_m)) + 1)
    t = np.linspace(0.0, 1.0, n)[:, None]
    pts = (1 - t) ** 3 * p0 + 3 * (1 - t) ** 2 * t * c0 + 3 * (1 - t) * t**2 * c1 + t**3 * p1
    return resample(pts, step_m)


def quadratic(p0: np.ndarray, p1: np.ndarray, bulge_m: float, step_m: float) -> np.ndarray:
    """Quadratic Bezier from ``p0`` to ``p1`` bowed sideways by ``bulge_m`` at its middle."""
    d = p1 - p0
    normal = np.array([-d[1], d[0]]) / np.linalg.norm(d)
    ctrl = (p0 + p1) / 2 + 2.0 * bulge_m * normal
    n = max(3, int(np.ceil(np.linalg.norm(d) / step_m)) + 1)
    t = np.linspace(0.0, 1.0, n)[:, None]
    return resample((1 - t) ** 2 * p0 + 2 * (1 - t) * t * ctrl + t**2 * p1, step_m)


def arc(centre: np.ndarray, radius_m: float, a0: float, a1: float, step_m: float) -> np.ndarray:
    """Counter-clockwise circular arc from angle ``a0`` to ``a1 > a0`` (radians), (n, 2)."""
    n = max(3, int(np.ceil((a1 - a0) * radius_m / step_m)) + 1)
    a = np.linspace(a0, a1, n)
    return centre + radius_m * np.stack([np.cos(a), np.sin(a)], axis=1)


def trim_polyline(points: np.ndarray, start_m: float, end_m: float) -> np.ndarray:
    """Cut ``start_m`` metres off the start and ``end_m`` off the end of a polyline."""
    seg = np.linalg.norm(np.diff(points, axis=0), axis=1)
    cum = np.concatenate([[0.0], np.cumsum(seg)])
    lo, hi = start_m, cum[-1] - end_m
    if hi - lo < 10.0:
        raise ValueError(f"road too short after trimming junctions: {hi - lo:.1f} m < 10 m")
    s = np.concatenate([[lo], cum[(cum > lo) & (cum < hi)], [hi]])
    return np.stack([np.interp(s, cum, points[:, 0]), np.interp(s, cum, points[:, 1])], axis=1)


def turn_of(heading_in: np.ndarray, heading_out: np.ndarray) -> TurnDirection:
    """Classify the turn between two direction vectors (straight within 35 degrees)."""
    cross = heading_in[0] * heading_out[1] - heading_in[1] * heading_out[0]
    dot = float(heading_in @ heading_out)
    angle = float(np.arctan2(cross, dot))
    if abs(angle) < np.deg2rad(35.0):
        return TurnDirection.NONE
    return TurnDirection.LEFT if angle > 0 else TurnDirection.RIGHT

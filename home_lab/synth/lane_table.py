"""Lane graphs packed into flat numpy arrays, the form the vectorised simulator reads.

Several cities share one table: lane ``g`` of the table is lane ``g - lane_offset[c]`` of city
``c``; junction indices are offset the same way. A position on a lane is ``(lane, s)`` with
``s`` the arc length from the lane start in metres; :meth:`LaneTable.pose` turns batches of
``(lane, s, d)`` (``d`` the signed lateral offset, + left) into city metres in one shot.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Final

import numpy as np
from numba import njit

from home_lab.synth.roads import RoadNetwork
from home_lab.types import TurnDirection

#: Lateral acceleration allowed in curves, m/s^2 (sets each lane's curve speed).
LATERAL_ACCEL: Final = 3.0
#: Relative weight of going straight vs turning when choosing a successor.
STRAIGHT_WEIGHT: Final = 2.0


@dataclass(frozen=True)
class LaneTable:
    """Flat lane arrays of one or more cities (L lanes, N vertices, S max successors).

    Attributes:
        points: (N, 2) vertices of all lanes, city metres.
        cum_s: (N,) arc length of each vertex from its lane's start.
        seg_dir: (N, 2) unit direction of the segment starting at each vertex.
        start: (L,) index of each lane's first vertex.
        n_points: (L,) vertices per lane.
        length: (L,) lane length, metres.
        succ: (L, S) successor lanes, -1 padded; n_succ (L,) their count.
        succ_cum_w: (L, S) cumulative route-choice probabilities (1.0 at the last real entry).
        single_succ: (L,) the successor if there is exactly one, else -1.
        single_pred: (L,) the predecessor if there is exactly one, else -1.
        fork_parent: (L,) the predecessor if it is unique and forks (>= 2 successors), else -1.
        merge_into: (L,) bool, the lane has two or more predecessors (traffic merges into it).
        left, right: (L,) neighbour lanes or -1.
        end_junction, inside_junction, approach: (L,) junction bookkeeping, -1 where none.
        junction_control: (J + 1,) bool per junction (last entry False, for index -1).
        conflict_s: (L + 1, L + 1) for connectors ``a``, ``b`` of different approaches of one
            junction whose vehicles could touch: the arc length on ``a`` past which a vehicle
            on ``a`` is clear of ``b``; -inf where they never conflict (row / column L is a
            padding lane).
        is_intersection, shoulder, highway: (L,) bool.
        road_after_m: (L,) road length after each lane before a junction.
        fork_ahead_m: (L,) distance from lane start to the next fork (inf beyond 200 m).
        v_curve: (L,) curve speed limit, m/s.
        v_curve_next: (L,) lowest curve speed among the successors, m/s (inf when none).
        city: (L,) city index; lane_offset: (C + 1,) first global lane of each city.
        lane_ids: (L,) vector-map lane ids.
    """

    points: np.ndarray
    cum_s: np.ndarray
    seg_dir: np.ndarray
    start: np.ndarray
    n_points: np.ndarray
    length: np.ndarray
    succ: np.ndarray
    n_succ: np.ndarray
    succ_cum_w: np.ndarray
    single_succ: np.ndarray
    single_pred: np.ndarray
    fork_parent: np.ndarray
    merge_into: np.ndarray
    left: np.ndarray
    right: np.ndarray
    end_junction: np.ndarray
    inside_junction: np.ndarray
    approach: np.ndarray
    junction_control: np.ndarray
    conflict_s: np.ndarray
    is_intersection: np.ndarray
    shoulder: np.ndarray
    highway: np.ndarray
    road_after_m: np.ndarray
    fork_ahead_m: np.ndarray
    v_curve: np.ndarray
    v_curve_next: np.ndarray
    city: np.ndarray
    lane_offset: np.ndarray
    lane_ids: np.ndarray

    @property
    def num_lanes(self) -> int:
        return len(self.length)

    def pose(self, lane: np.ndarray, s: np.ndarray, d: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """City position and lane direction of ``(lane, s, d)`` batches of any shape (...).

        Returns:
            xy: (..., 2) city metres; direction: (..., 2) unit lane direction.
        """
        lane, s, d = np.broadcast_arrays(lane, s, d)
        xy, u = np.empty(lane.shape + (2,)), np.empty(lane.shape + (2,))
        flat = (np.ravel(x) for x in (lane.astype(np.int64), s.astype(np.float64), d))
        _pose(self.points, self.cum_s, self.seg_dir, self.start, self.n_points, *flat,
              xy.reshape(-1, 2), u.reshape(-1, 2))  # type: ignore[call-arg]  # fmt: skip
        return xy, u


@njit(cache=True)
def _pose(points, cum_s, seg_dir, start, n_points, lane, s, d, xy, u):  # type: ignore[no-untyped-def]
    """Per position: the lane segment holding ``s`` (binary search), then offset by ``d``."""
    for n in range(lane.shape[0]):
        ln = lane[n]
        lo, hi = start[ln], start[ln] + n_points[ln] - 2  # the lane's segments
        while lo < hi:  # last segment starting at or before s (the first one if none)
            mid = (lo + hi + 1) // 2
            if cum_s[mid] <= s[n]:
                lo = mid
            else:
                hi = mid - 1
        t = s[n] - cum_s[lo]
        ux, uy = seg_dir[lo, 0], seg_dir[lo, 1]
        xy[n, 0] = points[lo, 0] + t * ux - d[n] * uy
        xy[n, 1] = points[lo, 1] + t * uy + d[n] * ux
        u[n, 0], u[n, 1] = ux, uy


def _curve_speed(points: np.ndarray) -> float:
    """Speed limit from the sharpest turn of an (n, 2) centerline (heading change / length)."""
    d = np.diff(points, axis=0)
    if len(d) < 2:
        return 40.0
    head = np.unwrap(np.arctan2(d[:, 1], d[:, 0]))
    seg = np.linalg.norm(d, axis=1)
    window = 6
    best = 0.0
    cum = np.concatenate([[0.0], np.cumsum(seg)])
    for i in range(len(head)):
        j = min(len(head) - 1, i + window)
        if j > i:
            best = max(best, abs(head[j] - head[i]) / max(cum[j + 1] - cum[i + 1], 1e-3))
    return float(np.clip(np.sqrt(LATERAL_ACCEL / max(best, 1e-6)), 2.5, 40.0))


def _conflicts(points: list[np.ndarray], junction: np.ndarray, approach: np.ndarray) -> np.ndarray:
    """(L + 1, L + 1) conflict matrix of junction connectors (see :class:`LaneTable`).

    Two connectors conflict when some pair of their vertices is closer than
    ``2.4 + 2.0 |sin(heading difference)|`` metres: side by side a car is ~1.9 m wide, across
    each other its corners reach ~2.5 m from its centre.
    """
    n = len(points)
    out = np.full((n + 1, n + 1), -np.inf)
    heads = []
    for p in points:
        d = np.diff(p, axis=0)
        h = np.arctan2(d[:, 1], d[:, 0])
        heads.append(np.concatenate([h, h[-1:]]))
    for j in np.unique(junction[junction >= 0]):
        lanes = np.flatnonzero(junction == j)
        for a in lanes:
            for b in lanes:
                if b <= a or approach[a] == approach[b]:
                    continue
                dist = np.linalg.norm(points[a][:, None] - points[b][None], axis=-1)
                sin = np.abs(np.sin(heads[a][:, None] - heads[b][None]))
                close = dist < 2.4 + 2.0 * sin  # (n_a, n_b)
                if close.any():
                    for x, y, axis in ((a, b, 1), (b, a, 0)):
                        cum = np.concatenate(
                            [[0.0], np.cumsum(np.linalg.norm(np.diff(points[x], axis=0), axis=1))]
                        )
                        out[x, y] = cum[close.any(axis)].max() + 1.0
    return out


def build_lane_table(networks: list[RoadNetwork]) -> LaneTable:
    """Pack the lanes of ``networks`` (one per city) into a :class:`LaneTable`."""
    lanes = [lane for net in networks for lane in net.lanes]
    lane_off = np.cumsum([0] + [len(net.lanes) for net in networks])
    junc_off = np.cumsum([0] + [len(net.junction_control) for net in networks])
    city = np.concatenate([np.full(len(n.lanes), c) for c, n in enumerate(networks)])
    L, S = len(lanes), max(max(len(ln.successors) for ln in lanes), 1)

    def glob(c: int, i: int) -> int:
        return int(lane_off[c] + i) if i >= 0 else -1

    def gj(c: int, j: int) -> int:
        return int(junc_off[c] + j) if j >= 0 else -1

    succ = np.full((L, S), -1, np.int64)
    cum_w = np.full((L, S), 2.0)
    arrays: dict[str, list[float]] = {k: [] for k in ("left", "right", "ej", "ij", "appr")}
    for g, ln in enumerate(lanes):
        c = int(city[g])
        if ln.successors:
            succ[g, : len(ln.successors)] = [glob(c, i) for i in ln.successors]
            w = np.array(
                [
                    STRAIGHT_WEIGHT if lanes[glob(c, i)].turn == TurnDirection.NONE else 1.0
                    for i in ln.successors
                ]
            )
            cw = np.cumsum(w / w.sum())
            cw[-1] = 1.0
            cum_w[g, : len(cw)] = cw
        arrays["left"].append(glob(c, ln.left))
        arrays["right"].append(glob(c, ln.right))
        arrays["ej"].append(gj(c, ln.end_junction))
        arrays["ij"].append(gj(c, ln.inside_junction))
        arrays["appr"].append(ln.approach + 100_000 * c if ln.approach >= 0 else -1)
    n_succ = (succ >= 0).sum(1)
    single = np.where(n_succ == 1, succ[:, 0], -1)
    fork_parent = np.full(L, -1, np.int64)
    for g, ln in enumerate(lanes):
        c = int(city[g])
        if len(ln.predecessors) == 1 and n_succ[glob(c, ln.predecessors[0])] >= 2:
            fork_parent[g] = glob(c, ln.predecessors[0])
    pts_list = [ln.points for ln in lanes]
    n_pts = np.array([len(p) for p in pts_list])
    start = np.concatenate([[0], np.cumsum(n_pts)[:-1]])
    points = np.concatenate(pts_list, axis=0)
    seg = [np.linalg.norm(np.diff(p, axis=0), axis=1) for p in pts_list]
    cum_s = np.concatenate([np.concatenate([[0.0], np.cumsum(x)]) for x in seg])
    dirs = []
    for p in pts_list:
        dd = np.diff(p, axis=0)
        dd = dd / np.linalg.norm(dd, axis=1, keepdims=True)
        dirs.append(np.concatenate([dd, dd[-1:]], axis=0))
    length = np.array([float(x.sum()) for x in seg])
    fork_ahead = np.full(L, np.inf)
    for g in range(L):
        dist, cur = 0.0, g
        while dist < 200.0 and cur >= 0:
            if n_succ[cur] >= 2:
                fork_ahead[g] = dist + length[cur]
                break
            dist += length[cur]
            cur = single[cur]
    v_curve = np.array([_curve_speed(p) for p in pts_list])
    return LaneTable(
        points=points,
        cum_s=cum_s,
        seg_dir=np.concatenate(dirs, axis=0),
        start=start,
        n_points=n_pts,
        length=length,
        succ=succ,
        n_succ=n_succ,
        succ_cum_w=cum_w,
        single_succ=single,
        single_pred=np.array(
            [
                glob(int(city[g]), ln.predecessors[0]) if len(ln.predecessors) == 1 else -1
                for g, ln in enumerate(lanes)
            ],
            np.int64,
        ),  # fmt: skip
        fork_parent=fork_parent,
        merge_into=np.array([len(ln.predecessors) >= 2 for ln in lanes]),
        left=np.array(arrays["left"], np.int64),
        right=np.array(arrays["right"], np.int64),
        end_junction=np.array(arrays["ej"], np.int64),
        inside_junction=np.array(arrays["ij"], np.int64),
        approach=np.array(arrays["appr"], np.int64),
        junction_control=np.array([c for n in networks for c in n.junction_control] + [False]),
        conflict_s=_conflicts(
            pts_list, np.array(arrays["ij"], np.int64), np.array(arrays["appr"], np.int64)
        ),
        is_intersection=np.array([ln.is_intersection for ln in lanes]),
        shoulder=np.array([ln.shoulder for ln in lanes]),
        highway=np.array([ln.highway for ln in lanes]),
        road_after_m=np.array([ln.road_after_m for ln in lanes]),
        fork_ahead_m=fork_ahead,
        v_curve=v_curve,
        v_curve_next=np.where(succ >= 0, v_curve[np.maximum(succ, 0)], np.inf).min(1),
        city=city,
        lane_offset=lane_off,
        lane_ids=np.array([ln.lane_id for ln in lanes], np.int64),
    )

"""Road networks -> :class:`~home_lab.synth.lane_table.LaneTable`: the lane graph in global
numbers, route-choice weights, lane geometry, junction conflicts and curve speeds."""

from __future__ import annotations

from typing import Final

import numpy as np

from home_lab.synth.lane_table import LaneTable
from home_lab.synth.roads import Lane, RoadNetwork
from home_lab.types import TurnDirection

#: Lateral acceleration allowed in curves, m/s^2 (sets each lane's curve speed).
LATERAL_ACCEL: Final = 3.0
#: Relative weight of going straight vs turning when choosing a successor.
STRAIGHT_WEIGHT: Final = 1.0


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
    pts_list = [ln.points for ln in lanes]
    graph = _lane_graph(lanes, city, lane_off, junc_off)
    geometry = _geometry(pts_list)
    succ = graph["succ"]
    v_curve = np.array([_curve_speed(p) for p in pts_list])
    return LaneTable(
        **geometry,
        **graph,
        junction_control=np.array([c for n in networks for c in n.junction_control] + [False]),
        conflict_s=_conflicts(pts_list, graph["inside_junction"], graph["approach"]),
        is_intersection=np.array([ln.is_intersection for ln in lanes]),
        shoulder=np.array([ln.shoulder for ln in lanes]),
        highway=np.array([ln.highway for ln in lanes]),
        road_after_m=np.array([ln.road_after_m for ln in lanes]),
        fork_ahead_m=_fork_ahead(graph["n_succ"], graph["single_succ"], geometry["length"]),
        v_curve=v_curve,
        v_curve_next=np.where(succ >= 0, v_curve[np.maximum(succ, 0)], np.inf).min(1),
        city=city,
        lane_offset=lane_off,
        lane_ids=np.array([ln.lane_id for ln in lanes], np.int64),
    )


def _lane_graph(
    lanes: list[Lane], city: np.ndarray, lane_off: np.ndarray, junc_off: np.ndarray
) -> dict[str, np.ndarray]:
    """The connectivity fields of :class:`LaneTable`, in global lane and junction numbers.

    Args:
        lanes: every city's lanes, city after city.
        city: (L,) city of each lane.
        lane_off / junc_off: (C + 1,) first global lane / junction of each city.

    Returns:
        ``succ``, ``n_succ``, ``succ_cum_w``, ``single_succ``, ``single_pred``,
        ``fork_parent``, ``merge_into``, ``left``, ``right``, ``end_junction``,
        ``inside_junction``, ``approach`` (see :class:`LaneTable`).
    """

    def glob(c: int, i: int) -> int:
        return int(lane_off[c] + i) if i >= 0 else -1

    def gj(c: int, j: int) -> int:
        return int(junc_off[c] + j) if j >= 0 else -1

    n_lanes, n_slots = len(lanes), max(max(len(ln.successors) for ln in lanes), 1)
    succ = np.full((n_lanes, n_slots), -1, np.int64)
    cum_w = np.full((n_lanes, n_slots), 2.0)
    cols: dict[str, list[int]] = {
        k: []
        for k in ("left", "right", "end_junction", "inside_junction", "approach", "single_pred")
    }
    for g, ln in enumerate(lanes):
        c = int(city[g])
        if ln.successors:
            succ[g, : len(ln.successors)] = [glob(c, i) for i in ln.successors]
            cum_w[g, : len(ln.successors)] = _route_choice(
                [lanes[glob(c, i)] for i in ln.successors]
            )
        cols["left"].append(glob(c, ln.left))
        cols["right"].append(glob(c, ln.right))
        cols["end_junction"].append(gj(c, ln.end_junction))
        cols["inside_junction"].append(gj(c, ln.inside_junction))
        cols["approach"].append(ln.approach + 100_000 * c if ln.approach >= 0 else -1)
        pred = glob(c, ln.predecessors[0]) if len(ln.predecessors) == 1 else -1
        cols["single_pred"].append(pred)
    n_succ = (succ >= 0).sum(1)
    fork_parent = np.full(n_lanes, -1, np.int64)
    for g, ln in enumerate(lanes):
        c = int(city[g])
        if len(ln.predecessors) == 1 and n_succ[glob(c, ln.predecessors[0])] >= 2:
            fork_parent[g] = glob(c, ln.predecessors[0])
    return {
        "succ": succ,
        "n_succ": n_succ,
        "succ_cum_w": cum_w,
        "single_succ": np.where(n_succ == 1, succ[:, 0], -1),
        "fork_parent": fork_parent,
        "merge_into": np.array([len(ln.predecessors) >= 2 for ln in lanes]),
        **{k: np.array(v, np.int64) for k, v in cols.items()},
    }


def _route_choice(successors: list[Lane]) -> np.ndarray:
    """Cumulative probabilities of taking each successor (straight ones weigh more)."""
    w = np.array(
        [STRAIGHT_WEIGHT if lane.turn == TurnDirection.NONE else 1.0 for lane in successors]
    )
    cw = np.cumsum(w / w.sum())
    cw[-1] = 1.0
    return cw


def _geometry(pts_list: list[np.ndarray]) -> dict[str, np.ndarray]:
    """``points``, ``cum_s``, ``seg_dir``, ``start``, ``n_points`` and ``length`` of
    :class:`LaneTable` from each lane's (n, 2) centerline, city metres."""
    n_pts = np.array([len(p) for p in pts_list])
    seg = [np.linalg.norm(np.diff(p, axis=0), axis=1) for p in pts_list]
    dirs = []
    for p in pts_list:
        dd = np.diff(p, axis=0)
        dd = dd / np.linalg.norm(dd, axis=1, keepdims=True)
        dirs.append(np.concatenate([dd, dd[-1:]], axis=0))
    return {
        "points": np.concatenate(pts_list, axis=0),
        "cum_s": np.concatenate([np.concatenate([[0.0], np.cumsum(x)]) for x in seg]),
        "seg_dir": np.concatenate(dirs, axis=0),
        "start": np.concatenate([[0], np.cumsum(n_pts)[:-1]]),
        "n_points": n_pts,
        "length": np.array([float(x.sum()) for x in seg]),
    }


def _fork_ahead(n_succ: np.ndarray, single: np.ndarray, length: np.ndarray) -> np.ndarray:
    """(L,) distance from each lane's start to the next fork (the end of a lane with two or
    more successors) along unique successors, metres; inf when none within 200 m."""
    fork_ahead = np.full(len(length), np.inf)
    for g in range(len(length)):
        dist, cur = 0.0, g
        while dist < 200.0 and cur >= 0:
            if n_succ[cur] >= 2:
                fork_ahead[g] = dist + length[cur]
                break
            dist += length[cur]
            cur = single[cur]
    return fork_ahead

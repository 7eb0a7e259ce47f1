"""Lane graphs packed into flat numpy arrays, the form the vectorised simulator reads.

Several cities share one table: lane ``g`` of the table is lane ``g - lane_offset[c]`` of city
``c``; junction indices are offset the same way. A position on a lane is ``(lane, s)`` with
``s`` the arc length from the lane start in metres; :meth:`LaneTable.pose` turns batches of
``(lane, s, d)`` (``d`` the signed lateral offset, + left) into city metres in one shot.
:func:`home_lab.synth.lane_packing.build_lane_table` builds the table from road networks.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numba import njit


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

"""Initial traffic of one world: vehicles scattered on the lanes around a random centre.

Each vehicle gets its driver parameters here; they stay fixed for the vehicle's life (and are
kept by the oracle's rollouts).
"""

from __future__ import annotations

from typing import Final

import numpy as np
from numba import njit

from home_lab.synth.lane_table import LaneTable
from home_lab.synth.state import SimState
from home_lab.synth.traffic import decide, leaders

#: Radius around the world centre in which vehicles are placed, metres.
SPAWN_RADIUS_M: Final = 110.0
#: Share of worlds centred on a fork (junction approach, roundabout exit, off-ramp): like
#: Argoverse, which mined its sequences for junctions and turns, most scenes are at one.
FORK_CENTRE_SHARE: Final = 0.8
#: Minimum centre distance between spawned vehicles, metres.
SPAWN_MIN_DIST_M: Final = 9.0


def driver_params(rng: np.random.Generator, n: int, highway: np.ndarray) -> dict[str, np.ndarray]:
    """The parameters of ``n`` new drivers (the prior), on highway lanes or not, (n,) each."""
    v0 = rng.uniform(8.0, 15.0, n) * np.where(highway, 1.7, 1.0)
    return {
        "v0_base": v0,
        "headway": rng.uniform(1.0, 2.0, n),
        "a_max": rng.uniform(1.0, 2.2, n),
        "b_comf": rng.uniform(1.5, 2.5, n),
        "s0": rng.uniform(1.5, 2.5, n),
        "veh_len": rng.uniform(4.2, 5.0, n),
        "lc_rate": rng.uniform(0.01, 0.06, n),
        "off_rate": np.where(rng.random(n) < 0.4, rng.uniform(0.03, 0.10, n), 0.0),
    }


def spawn_world(
    tab: LaneTable, city: int, rng: np.random.Generator, max_vehicles: int
) -> tuple[SimState, np.ndarray]:
    """Scatter vehicles around a random point of ``city``.

    Args:
        tab: lane table.
        city: city index in ``tab``.
        rng: the world's generator.
        max_vehicles: V, slots of the returned state.

    Returns:
        state: (1, V) state, slots beyond the spawned vehicles inactive;
        centre: (2,) city metres of the world centre.
    """
    lo, hi = int(tab.lane_offset[city]), int(tab.lane_offset[city + 1])
    lanes = np.arange(lo, hi)
    road = lanes[tab.inside_junction[lanes] < 0]
    centre = _world_centre(tab, lanes, road, rng)
    cl, cs = _candidates(tab, lo, hi, road, centre, rng)
    st = SimState.empty(1, max_vehicles)
    if len(cl) == 0:
        return st, centre
    xy, _ = tab.pose(cl, cs, np.zeros(len(cl)))
    d_centre = np.linalg.norm(xy - centre, axis=1)
    order = np.argsort(d_centre, kind="stable")
    k = np.empty(max_vehicles, np.int64)
    k = k[: _spread(xy, order, d_centre, k)]
    n = len(k)
    params = driver_params(rng, n, tab.highway[cl[k]])
    st.active[0, :n] = True
    st.lane[0, :n] = cl[k]
    st.s[0, :n] = cs[k]
    for name, val in params.items():
        getattr(st, name)[0, :n] = val
    st.v0[0, :n] = params["v0_base"]
    v_init = np.minimum(params["v0_base"], tab.v_curve[cl[k]]) * rng.uniform(0.5, 1.0, n)
    near_line = (tab.end_junction[cl[k]] >= 0) & (tab.length[cl[k]] - cs[k] < 45.0)
    st.v[0, :n] = np.where(near_line, 0.0, v_init)  # queued at the junction, no grant yet
    _settle(st, tab, rng)
    return st, centre


def _world_centre(
    tab: LaneTable, lanes: np.ndarray, road: np.ndarray, rng: np.random.Generator
) -> np.ndarray:
    """(2,) city metres: on a forking lane (:data:`FORK_CENTRE_SHARE` of worlds), else
    anywhere on a road lane (not inside a junction) with probability by length."""
    forks = lanes[tab.n_succ[lanes] >= 2]
    if len(forks) and rng.random() < FORK_CENTRE_SHARE:  # centred where routes split
        c_lane = int(rng.choice(forks))
        c_s = float(tab.length[c_lane]) * float(rng.uniform(0.3, 1.0))
    else:
        w = tab.length[road] / tab.length[road].sum()
        c_lane = int(rng.choice(road, p=w))
        c_s = float(rng.uniform(0, tab.length[c_lane]))
    centre, _ = tab.pose(np.array([c_lane]), np.array([c_s]), np.zeros(1))
    return centre[0]


def _candidates(
    tab: LaneTable,
    lo: int,
    hi: int,
    road: np.ndarray,
    centre: np.ndarray,
    rng: np.random.Generator,
) -> tuple[np.ndarray, np.ndarray]:
    """Candidate places ``(lane, s)``, (M,) each, on the road lanes of the city's lanes
    ``lo .. hi - 1`` that come within :data:`SPAWN_RADIUS_M` of ``centre``: one every
    spacing x U(0.6, 1.4) metres along each lane from a random start, for a spacing drawn
    per world."""
    spacing = rng.uniform(22.0, 60.0)
    # distance of every lane of the city to the centre (min over its vertices), vectorised
    p0, p1 = int(tab.start[lo]), int(tab.start[hi - 1] + tab.n_points[hi - 1])
    dist2 = ((tab.points[p0:p1] - centre) ** 2).sum(axis=1)
    lane_dist2 = np.minimum.reduceat(dist2, tab.start[lo:hi] - p0)
    near = road[lane_dist2[road - lo] <= SPAWN_RADIUS_M**2]
    length = tab.length[near]
    per_lane = int(np.ceil(length.max(initial=0.0) / (0.6 * spacing))) + 1
    steps = spacing * rng.uniform(0.6, 1.4, (len(near), per_lane))
    steps[:, 0] = rng.uniform(0.0, spacing, len(near))
    offsets = np.cumsum(steps, axis=1)
    fits = offsets < (length - 1.0)[:, None]
    return np.broadcast_to(near[:, None], fits.shape)[fits], offsets[fits]


@njit(cache=True)
def _spread(xy, order, d_centre, keep):  # type: ignore[no-untyped-def]
    """Greedily keep candidates nearest the centre first, none within SPAWN_MIN_DIST_M of a kept
    one, up to ``len(keep)`` and within SPAWN_RADIUS_M; returns how many (indices in keep)."""
    n = 0
    for i in order:
        if n == len(keep) or d_centre[i] > SPAWN_RADIUS_M:
            break
        free = True
        for m in range(n):
            dx, dy = xy[i, 0] - xy[keep[m], 0], xy[i, 1] - xy[keep[m], 1]
            if dx * dx + dy * dy < SPAWN_MIN_DIST_M**2:
                free = False
                break
        if free:
            keep[n] = i
            n += 1
    return n


def _settle(st: SimState, tab: LaneTable, rng: np.random.Generator) -> None:
    """Drop vehicles spawned too close behind another, and cap speeds to stoppable ones."""
    decide(st, tab, rng.random(st.shape))
    for _ in range(4):
        gap, _, _ = leaders(st, tab)
        bad = st.active & (gap < 4.0)
        if not bad.any():
            break
        st.active &= ~bad
    gap, v_lead, _ = leaders(st, tab)
    room = np.sqrt(2.0 * 2.5 * np.maximum(gap - 2.0, 0.0))
    st.v = np.where(st.active, np.minimum(st.v, v_lead + room), 0.0)

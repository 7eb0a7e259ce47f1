"""One 10 Hz simulator step for B worlds at once.

Longitudinal control is the Intelligent Driver Model (Treiber et al. 2000):
``a = a_max [1 - (v / v0)^4 - (s*(v, dv) / gap)^2]`` with
``s* = s0 + max(0, v T + v dv / (2 sqrt(a_max b)))``, taking the most restrictive of the
leader, a stop line the vehicle must hold at and its own pull-over stop point, and never
faster than the curve speed of the current lane or than what lets it slow to the next lane's
curve speed in time. Route choice happens when a vehicle gets within
:data:`~home_lab.synth.interactions.DECISION_M` of its lane's end (never earlier, so the
history does not reveal it), lane changes are spontaneous or triggered by a slow leader and
need acceptable gaps, desired speeds change now and then, and a few drivers pull over onto
the shoulder or park beside the road. All randomness comes from the tape row ``u``.
"""

from __future__ import annotations

from typing import Final

import numpy as np

from home_lab.synth.interactions import (
    DECISION_M,
    REQUEST_M,
    junction_wait,
    lane_change_safe,
)
from home_lab.synth.lane_table import LaneTable
from home_lab.synth.leaders import leaders
from home_lab.synth.roads import LANE_WIDTH_M, SHOULDER_M
from home_lab.synth.state import (
    EXIT,
    MODE_DRIVE,
    MODE_PARK,
    MODE_PULL_OVER,
    TAPE,
    UNDECIDED,
    SimState,
)

DT: Final = 0.1
MAX_DECEL: Final = 8.0
#: Lateral offsets of a pulled-over (on the shoulder) and a parked (off the road) vehicle.
PULL_OVER_D_M: Final = -(LANE_WIDTH_M / 2 + 1.6)
PARK_D_M: Final = -(LANE_WIDTH_M / 2 + SHOULDER_M + 3.0)
SPEED_CHANGE_RATE: Final = 0.08  # per second
PULL_DECEL: Final = 1.5
#: Largest lateral acceleration of lane changes and pull-overs, m/s^2.
LAT_ACCEL: Final = 0.6


def decide(st: SimState, tab: LaneTable, u: np.ndarray, only: np.ndarray | None = None) -> None:
    """Choose the next lane of vehicles that reach their decision point (in place).

    A lane with one successor (or none) is decided on entry: there is nothing to choose.

    Args:
        st: state.
        tab: lane table.
        u: (B, V) uniforms in [0, 1).
        only: (B, V) bool, restrict to these vehicles (None: all).
    """
    near = (tab.length[st.lane] - st.s < DECISION_M) | (tab.n_succ[st.lane] <= 1)
    need = st.active & (st.next == UNDECIDED) & near
    if only is not None:
        need &= only
    if not need.any():
        return
    k = (tab.succ_cum_w[st.lane] < u[..., None]).sum(-1)
    k = np.minimum(k, tab.succ.shape[1] - 1)
    choice = np.take_along_axis(tab.succ[st.lane], k[..., None], -1)[..., 0]
    choice = np.where(tab.n_succ[st.lane] > 0, choice, EXIT)
    st.next = np.where(need, choice, st.next)


def _interaction(v: np.ndarray, gap: np.ndarray, dv: np.ndarray, st: SimState) -> np.ndarray:
    """IDM interaction term (s* / gap)^2, (B, V)."""
    s_star = st.s0 + np.maximum(0.0, v * st.headway + v * dv / (2 * np.sqrt(st.a_max * st.b_comf)))
    return (s_star / np.maximum(gap, 0.1)) ** 2


def acceleration(st: SimState, tab: LaneTable) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """IDM acceleration with leaders, stop lines, stop points and curve limits.

    Returns:
        acc: (B, V) m/s^2; gap: (B, V) leader gap, metres; v_lead: (B, V) leader speed.
    """
    gap, v_lead, _ = leaders(st, tab)
    wait = junction_wait(st, tab)
    v = st.v
    rem = tab.length[st.lane] - st.s
    v0 = np.minimum(st.v0, tab.v_curve[st.lane])
    r = v / v0
    term = _interaction(v, gap, v - v_lead, st)
    line_gap = np.where(wait, rem - st.veh_len / 2 + 1.5, np.inf)
    term = np.maximum(term, _interaction(v, line_gap, v, st))
    stop_gap = np.where(st.mode != MODE_DRIVE, st.stop_dist, np.inf)
    term = np.maximum(term, _interaction(v, stop_gap, v, st))
    acc = st.a_max * (1.0 - (r * r) * (r * r) - term)
    nxt = np.maximum(st.next, 0)
    v_any = np.where(tab.succ >= 0, tab.v_curve[np.maximum(tab.succ, 0)], np.inf).min(1)
    v_next = np.where(st.next >= 0, tab.v_curve[nxt], v_any[st.lane])  # cautious before deciding
    need = (v**2 - v_next**2) / (2 * np.maximum(rem - 2.0, 1.0))  # braking to v_next in time
    acc = np.minimum(acc, np.where(need > 0.8 * st.b_comf, -need, np.inf))
    return np.clip(acc, -MAX_DECEL, st.a_max), gap, v_lead


def _lane_changes(
    st: SimState, tab: LaneTable, u: np.ndarray, gap: np.ndarray, v_lead: np.ndarray
) -> None:
    """Start at most one lane change per world (in place)."""
    lane = st.lane
    rem = tab.length[lane] - st.s
    has_l, has_r = tab.left[lane] >= 0, tab.right[lane] >= 0
    side = np.where(
        has_l & has_r,
        np.where(u[..., TAPE["lc_side"]] < 0.5, 1, -1),
        np.where(has_l, 1, np.where(has_r, -1, 0)),
    )
    ok = st.active & (st.mode == MODE_DRIVE) & (np.abs(st.d) < 0.3) & (side != 0)
    ok &= ~tab.is_intersection[lane] & (rem > 10.0) & (st.s > 8.0) & (st.v > 5.0)
    ok &= rem + tab.road_after_m[lane] > REQUEST_M + 5.0  # not on a junction approach
    press = np.clip(1.0 - v_lead / st.v0, 0.0, 1.0) * (gap < 50.0)
    trig = ok & (u[..., TAPE["lc_trigger"]] < st.lc_rate * (1.0 + 6.0 * press) * DT)
    if not trig.any():
        return
    trig &= np.cumsum(trig, axis=1) == 1
    target = np.where(side > 0, tab.left[lane], tab.right[lane])
    tsafe = np.maximum(target, 0)
    s_new = st.s * tab.length[tsafe] / tab.length[lane]
    go = lane_change_safe(st, tab, target, s_new, trig)
    st.lane = np.where(go, target, st.lane)
    st.s = np.where(go, s_new, st.s)
    st.d = np.where(go, st.d - side * LANE_WIDTH_M, st.d)
    st.next = np.where(go, UNDECIDED, st.next)


def _random_events(st: SimState, tab: LaneTable, u: np.ndarray) -> None:
    """Desired-speed changes and pull-over / parking starts (in place)."""
    change = st.active & (u[..., TAPE["speed_trigger"]] < SPEED_CHANGE_RATE * DT)
    st.v0 = np.where(change, st.v0_base * (0.7 + 0.6 * u[..., TAPE["speed_value"]]), st.v0)
    lane = st.lane
    room = tab.length[lane] - st.s + tab.road_after_m[lane]
    need = st.v**2 / (2 * PULL_DECEL) + 25.0
    ok = st.active & (st.mode == MODE_DRIVE) & tab.shoulder[lane] & ~tab.is_intersection[lane]
    ok &= (np.abs(st.d) < 0.3) & (room > need) & (st.v > 3.0)
    trig = ok & (u[..., TAPE["off_trigger"]] < st.off_rate * DT)
    if not trig.any():
        return
    park = u[..., TAPE["off_kind"]] < 0.35
    st.mode = np.where(trig, np.where(park, MODE_PARK, MODE_PULL_OVER), st.mode).astype(np.int8)
    st.d_target = np.where(trig, np.where(park, PARK_D_M, PULL_OVER_D_M), st.d_target)
    st.stop_dist = np.where(trig, st.v**2 / (2 * PULL_DECEL) + 15.0, st.stop_dist)


def _advance(st: SimState, tab: LaneTable, u: np.ndarray) -> None:
    """Move vehicles past their lane's end onto the chosen next lane, or off the map."""
    for _ in range(2):
        over = st.active & (st.s > tab.length[st.lane])
        if not over.any():
            return
        decide(st, tab, u[..., TAPE["route2"]], over)
        st.active &= ~(over & (st.next == EXIT))
        move = over & (st.next >= 0)
        st.s = np.where(move, st.s - tab.length[st.lane], st.s)
        st.lane = np.where(move, st.next, st.lane)
        st.next = np.where(move, UNDECIDED, st.next)
        st.granted &= ~move
        st.stopped &= ~move
        decide(st, tab, u[..., TAPE["route2"]], move)


def step(st: SimState, tab: LaneTable, u: np.ndarray) -> None:
    """Advance every world by one 0.1 s step (in place).

    Args:
        st: (B, V) state.
        tab: lane table.
        u: (B, V, N_TAPE) uniforms in [0, 1) for this step.
    """
    decide(st, tab, u[..., TAPE["route"]])
    acc, gap, v_lead = acceleration(st, tab)
    _random_events(st, tab, u)
    _lane_changes(st, tab, u, gap, v_lead)
    lat_max = np.minimum(1.0, 0.12 * st.v + 0.02)
    want = np.clip((st.d_target - st.d) / 1.2, -lat_max, lat_max)
    st.d_dot = st.d_dot + np.clip(want - st.d_dot, -LAT_ACCEL * DT, LAT_ACCEL * DT)
    st.d = st.d + st.d_dot * DT
    v_new = np.maximum(st.v + acc * DT, 0.0)
    ds = np.where(st.active, 0.5 * (st.v + v_new) * DT, 0.0)
    st.v = np.where(st.active, v_new, 0.0)
    st.s = st.s + ds
    st.stop_dist = st.stop_dist - ds
    _advance(st, tab, u)


def poses(st: SimState, tab: LaneTable) -> tuple[np.ndarray, np.ndarray]:
    """City positions (B, V, 2) and headings (B, V) radians of every slot."""
    xy, u = tab.pose(st.lane, st.s, st.d)
    heading = np.arctan2(u[..., 1], u[..., 0]) + np.arctan2(st.d_dot, np.maximum(st.v, 1.0))
    return xy, heading

"""One 10 Hz simulator step for B worlds at once, compiled with numba.

Longitudinal control is the Intelligent Driver Model (Treiber et al. 2000):
``a = a_max [1 - (v / v0)^4 - (s*(v, dv) / gap)^2]`` with
``s* = s0 + max(0, v T + v dv / (2 sqrt(a_max b)))``, taking the most restrictive of the
leader, a stop line the vehicle must hold at and its own pull-over stop point, and never
faster than the curve speed of the current lane or than what lets it slow to the next lane's
curve speed in time. Route choice happens when a vehicle gets within
:data:`~home_lab.synth.interactions.DECISION_M` of its lane's end (never earlier, so the
history does not reveal it), lane changes are spontaneous or triggered by a slow leader and
need acceptable gaps, desired speeds change now and then, and a few drivers pull over onto
the shoulder or park beside the road. All randomness comes from the tape row ``u`` (32-bit
tickets, see :func:`~home_lab.synth.state.draw_tape`).

A step, for each world in turn (worlds never see each other, so a world's evolution depends
only on its own state and tape, whatever else shares the batch):

1. route decisions of vehicles that reached their decision point (:func:`decide`);
2. leaders (:func:`leaders`): each vehicle is entered on the lanes it blocks, at a coordinate
   along that lane: its own lane at ``s`` (unless on the shoulder); the neighbour lane at ``s``
   while half-way through a lane change; the lane it merges into at ``-rem`` while within
   :data:`MERGE_ZONE_M` of it (zipper order); the sibling branches of a fork while within
   :data:`FORK_ZONE_M` of its start; the shoulder of its lane (a virtual lane ``lane + L``)
   while pulling over or parked. A vehicle looks for the nearest entry ahead on its own lane,
   on its next lane (all successors before its decision), on the lane after that, and (when
   off-lane) along the shoulders;
3. junction grants: a vehicle near its stop line may enter when none of the connectors it may
   take conflicts (:attr:`~home_lab.synth.lane_table.LaneTable.conflict_s`) with one held by a
   vehicle of another approach that has not yet cleared it; ties between new requests go to
   the one nearest its line; at stop-controlled junctions it must first (nearly) stop;
4. IDM acceleration; desired-speed changes and pull-over / parking starts;
5. at most one lane change per world, when the gaps on the target lane chain are acceptable;
6. lateral and longitudinal integration, and moving onto the next lane past a lane's end.

:func:`home_lab.synth.interactions.leaders_pairwise` computes step 2 with numpy by comparing
every pair of vehicles and serves as its reference in tests.

The kernels take the state as a :data:`KernelState` (the arrays of
:class:`~home_lab.synth.state.SimState`) and the lane arrays as a :data:`KernelTable`;
:func:`step`, :func:`decide` and :func:`leaders` are the numpy-facing entry points.
"""

from __future__ import annotations

from collections import namedtuple
from dataclasses import fields
from typing import Final

import numpy as np
from numba import njit

from home_lab.synth.interactions import (
    DECISION_M,
    FORK_ZONE_M,
    GHOST_D_M,
    MERGE_ZONE_M,
    OCCUPY_D_M,
    REQUEST_M,
)
from home_lab.synth.lane_table import LaneTable
from home_lab.synth.roads import LANE_WIDTH_M, SHOULDER_M
from home_lab.synth.state import (
    EXIT,
    MODE_DRIVE,
    MODE_PARK,
    MODE_PULL_OVER,
    TAPE,
    TICK,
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

#: State fields that :func:`run` records at every step (all a track needs, see :func:`poses`).
RECORDED: Final = ("lane", "s", "d", "d_dot", "v", "active", "mode")
_U_ROUTE, _U_ROUTE2 = TAPE["route"], TAPE["route2"]
_U_LC_TRIGGER, _U_LC_SIDE = TAPE["lc_trigger"], TAPE["lc_side"]
_U_SPEED_TRIGGER, _U_SPEED_VALUE = TAPE["speed_trigger"], TAPE["speed_value"]
_U_OFF_TRIGGER, _U_OFF_KIND = TAPE["off_trigger"], TAPE["off_kind"]
_STATE_FIELDS: Final = tuple(f.name for f in fields(SimState))
#: The state as the kernels see it: the arrays of :class:`SimState` under the same names.
KernelState = namedtuple("KernelState", _STATE_FIELDS)  # type: ignore[misc]
_TABLE_FIELDS: Final = tuple(f.name for f in fields(LaneTable))
#: The lane table as the kernels see it: the arrays of :class:`LaneTable` under the same names.
KernelTable = namedtuple("KernelTable", _TABLE_FIELDS)  # type: ignore[misc]


def kernel_table(tab: LaneTable) -> tuple[np.ndarray, ...]:
    return KernelTable(*(getattr(tab, name) for name in _TABLE_FIELDS))


def _state(st: SimState) -> tuple[np.ndarray, ...]:
    return KernelState(*(getattr(st, name) for name in _STATE_FIELDS))


# ---------------------------------------------------------------------------- kernels
#: Compiled without numba's reference counting (its ``_nrt`` option): the kernels allocate
#: nothing (their scratch arrays come from :func:`_scratch`), and counting the array
#: references that every helper call takes cost about 30x the work itself at these sizes.
_kernel = njit(cache=True, _nrt=False)  # type: ignore[call-overload]


@_kernel
def _decide_one(t, st, b, i, u):  # type: ignore[no-untyped-def]
    """Choose the next lane of vehicle (b, i) if it reached its decision point (in place)."""
    active, lane, s, nxt = st.active, st.lane, st.s, st.next
    ln = lane[b, i]
    if not active[b, i] or nxt[b, i] != UNDECIDED:
        return
    if not (t.length[ln] - s[b, i] < DECISION_M or t.n_succ[ln] <= 1):
        return
    if t.n_succ[ln] == 0:
        nxt[b, i] = EXIT
        return
    n_slots = t.succ.shape[1]
    k = 0
    for j in range(n_slots):
        if t.succ_cum_w[ln, j] < u:
            k += 1
    nxt[b, i] = t.succ[ln, min(k, n_slots - 1)]


@_kernel
def _decide_all(t, st, u):  # type: ignore[no-untyped-def]
    for b in range(u.shape[0]):
        for i in range(u.shape[1]):
            _decide_one(t, st, b, i, u[b, i])


@_kernel
def _sort_entries(e_lane, e_coord, e_slot, ne):  # type: ignore[no-untyped-def]
    """Sort the first ``ne`` entries by (lane, coordinate), in place (insertion sort: ne ~ 40)."""
    for a in range(1, ne):
        ln, c, sl = e_lane[a], e_coord[a], e_slot[a]
        k = a - 1
        while k >= 0 and (e_lane[k] > ln or (e_lane[k] == ln and e_coord[k] > c)):
            e_lane[k + 1], e_coord[k + 1], e_slot[k + 1] = e_lane[k], e_coord[k], e_slot[k]
            k -= 1
        e_lane[k + 1], e_coord[k + 1], e_slot[k + 1] = ln, c, sl


@_kernel
def _nearest(e_lane, e_coord, e_slot, ne, i, q_lane, q_coord, best, lead):  # type: ignore[no-untyped-def]
    """Nearest entry of another vehicle strictly ahead of ``q_coord`` on ``q_lane`` (entries
    sorted by lane and coordinate: a binary search, then the first that is not ``i``)."""
    lo, hi = 0, ne
    while lo < hi:
        mid = (lo + hi) // 2
        if e_lane[mid] < q_lane or (e_lane[mid] == q_lane and e_coord[mid] <= q_coord):
            lo = mid + 1
        else:
            hi = mid
    while lo < ne and e_lane[lo] == q_lane:
        if e_slot[lo] != i:
            g = e_coord[lo] - q_coord
            if g < best:
                return g, e_slot[lo]
            break
        lo += 1
    return best, lead


@_kernel
def _leaders_world(t, st, b, e_lane, e_coord, e_slot, gap, v_lead, lead):  # type: ignore[no-untyped-def]
    """Leaders of the vehicles of world ``b`` into ``gap``, ``v_lead``, ``lead`` (B, V)."""
    active, lane, s, d, v, nxt, mode, veh_len = (
        st.active, st.lane, st.s, st.d, st.v, st.next, st.mode, st.veh_len
    )  # fmt: skip
    n_v = lane.shape[1]
    n_lanes = t.length.shape[0]
    n_slots = t.succ.shape[1]
    ne = 0
    for j in range(n_v):  # the entries: every lane each vehicle blocks
        if not active[b, j]:
            continue
        ln, sj, dj = lane[b, j], s[b, j], d[b, j]
        if abs(dj) < OCCUPY_D_M:
            e_lane[ne], e_coord[ne], e_slot[ne] = ln, sj, j
            ne += 1
        ghost = t.left[ln] if dj > GHOST_D_M else (t.right[ln] if dj < -GHOST_D_M else -1)
        if ghost >= 0:
            e_lane[ne], e_coord[ne], e_slot[ne] = ghost, sj, j
            ne += 1
        nj = nxt[b, j]
        rem_j = t.length[ln] - sj
        if nj >= 0 and t.merge_into[nj] and rem_j < MERGE_ZONE_M:
            e_lane[ne], e_coord[ne], e_slot[ne] = nj, -rem_j, j
            ne += 1
        if mode[b, j] != MODE_DRIVE:
            e_lane[ne], e_coord[ne], e_slot[ne] = ln + n_lanes, sj, j
            ne += 1
        parent = t.fork_parent[ln]
        if parent >= 0 and sj < FORK_ZONE_M:
            for k in range(n_slots):
                sib = t.succ[parent, k]
                if sib >= 0 and sib != ln:
                    e_lane[ne], e_coord[ne], e_slot[ne] = sib, sj, j
                    ne += 1
    _sort_entries(e_lane, e_coord, e_slot, ne)
    for i in range(n_v):  # the queries: every place a vehicle looks
        gap[b, i], v_lead[b, i], lead[b, i] = np.inf, 0.0, -1
        if not active[b, i]:
            continue
        ln, si, ni = lane[b, i], s[b, i], nxt[b, i]
        rem = t.length[ln] - si
        best, ld = _nearest(e_lane, e_coord, e_slot, ne, i, ln, si, np.inf, -1)
        if ni >= 0:
            best, ld = _nearest(e_lane, e_coord, e_slot, ne, i, ni, -rem, best, ld)
            n2 = t.single_succ[ni]
            if n2 >= 0:
                q = -(rem + t.length[ni])
                best, ld = _nearest(e_lane, e_coord, e_slot, ne, i, n2, q, best, ld)
        if mode[b, i] != MODE_DRIVE:  # also along the shoulder
            best, ld = _nearest(e_lane, e_coord, e_slot, ne, i, ln + n_lanes, si, best, ld)
            if ni >= 0:
                q_lane = ni + n_lanes
                best, ld = _nearest(e_lane, e_coord, e_slot, ne, i, q_lane, -rem, best, ld)
        if ni == UNDECIDED:  # before the decision, every successor is a possible next lane
            for k in range(n_slots):
                sc = t.succ[ln, k]
                if sc >= 0:
                    best, ld = _nearest(e_lane, e_coord, e_slot, ne, i, sc, -rem, best, ld)
        if ld >= 0:
            gap[b, i] = best - (veh_len[b, i] + veh_len[b, ld]) / 2
            v_lead[b, i] = v[b, ld]
            lead[b, i] = ld


@_kernel
def _conflicts(t, conn, rear, i, j):  # type: ignore[no-untyped-def]
    """Vehicle ``i`` may take a connector conflicting with one ``j`` holds and has not cleared."""
    for a in range(conn.shape[1]):
        for c in range(conn.shape[1]):
            if t.conflict_s[conn[j, a], conn[i, c]] > rear[j]:
                return True
    return False


@_kernel
def _junction_world(t, st, b, wait, conn, rem, req, ctrl, holds, rear, cand):  # type: ignore[no-untyped-def]
    """Update the junction grants of world ``b``; ``wait[b]``: must hold at the line ahead."""
    active, lane, s, v, nxt, granted, stopped, mode, veh_len = (
        st.active, st.lane, st.s, st.v, st.next, st.granted, st.stopped, st.mode, st.veh_len
    )  # fmt: skip
    n_v = lane.shape[1]
    pad = t.length.shape[0]
    n_slots = t.succ.shape[1]
    any_req = False
    for i in range(n_v):
        ln = lane[b, i]
        rem[i] = t.length[ln] - s[b, i]
        ej = t.end_junction[ln] if active[b, i] else -1
        commit = min(v[b, i] ** 2 / 6.0 + 6.0, REQUEST_M)
        req[i] = ej >= 0 and rem[i] < commit and mode[b, i] == MODE_DRIVE
        ctrl[i] = req[i] and t.junction_control[ej]
        any_req |= req[i]
        inside = t.inside_junction[ln] if active[b, i] else -1
        holds[i] = inside >= 0 or (granted[b, i] and ej >= 0)
        rear[i] = s[b, i] - veh_len[b, i] / 2 if inside >= 0 else -np.inf
    if not any_req:
        for i in range(n_v):
            wait[b, i] = False
        return
    for i in range(n_v):  # the connectors each may use (all successors before its decision)
        if not (req[i] or holds[i]):
            continue  # never read
        ln = lane[b, i]
        for k in range(n_slots):
            sc = t.succ[ln, k]
            conn[i, k] = pad if (nxt[b, i] >= 0 or sc < 0) else sc
        if nxt[b, i] >= 0:
            conn[i, 0] = nxt[b, i]
        if t.end_junction[ln] < 0:  # (req and holds imply an active vehicle)
            for k in range(n_slots):
                conn[i, k] = pad
        if t.inside_junction[ln] >= 0:
            conn[i, 0] = ln
    for i in range(n_v):
        if ctrl[i] and rem[i] < veh_len[b, i] / 2 + 4.0 and v[b, i] < 1.0:
            stopped[b, i] = True  # a (rolling) stop at the line
    for i in range(n_v):  # asking and free of every connector held by others
        cand[i] = req[i] and not granted[b, i] and (not ctrl[i] or stopped[b, i])
        if cand[i]:
            for j in range(n_v):
                if j != i and holds[j] and _conflicts(t, conn, rear, i, j):
                    cand[i] = False
                    break
    for i in range(n_v):  # among new requests, the one nearest its line goes first
        if not cand[i]:
            continue
        beaten = False
        for j in range(n_v):
            first = rem[j] < rem[i] or (rem[j] == rem[i] and j < i)
            if j != i and cand[j] and first and _conflicts(t, conn, rear, i, j):
                beaten = True
                break
        if not beaten:
            granted[b, i] = True
    for i in range(n_v):
        wait[b, i] = req[i] and not granted[b, i]


@_kernel
def _interaction(st, b, i, gap, dv):  # type: ignore[no-untyped-def]
    """IDM interaction term (s* / gap)^2 of vehicle (b, i)."""
    v, headway, s0 = st.v[b, i], st.headway[b, i], st.s0[b, i]
    a_max, b_comf = st.a_max[b, i], st.b_comf[b, i]
    s_star = s0 + max(0.0, v * headway + v * dv / (2.0 * np.sqrt(a_max * b_comf)))
    return (s_star / max(gap, 0.1)) ** 2


@_kernel
def _acceleration(t, st, b, i, gap, v_lead, wait):  # type: ignore[no-untyped-def]
    """IDM acceleration with leader, stop line, stop point and curve limits, m/s^2."""
    lane, s, v, nxt, mode = st.lane[b, i], st.s[b, i], st.v[b, i], st.next[b, i], st.mode[b, i]
    v0, a_max, b_comf, veh_len = st.v0[b, i], st.a_max[b, i], st.b_comf[b, i], st.veh_len[b, i]
    rem = t.length[lane] - s
    r = v / min(v0, t.v_curve[lane])
    term = _interaction(st, b, i, gap, v - v_lead)
    if wait:
        term = max(term, _interaction(st, b, i, rem - veh_len / 2 + 1.5, v))
    if mode != MODE_DRIVE:
        term = max(term, _interaction(st, b, i, st.stop_dist[b, i], v))
    acc = a_max * (1.0 - (r * r) * (r * r) - term)
    v_next = t.v_curve[nxt] if nxt >= 0 else t.v_curve_next[lane]  # cautious before deciding
    need = (v * v - v_next * v_next) / (2.0 * max(rem - 2.0, 1.0))  # braking to v_next in time
    if need > 0.8 * b_comf:
        acc = min(acc, -need)
    return min(max(acc, -MAX_DECEL), a_max)


@_kernel
def _random_events(t, st, b, i, u):  # type: ignore[no-untyped-def]
    """Desired-speed change and pull-over / parking start of vehicle (b, i) (in place)."""
    active, lane, s, d, d_target, v, mode, stop_dist, v0, v0_base, off_rate = (
        st.active, st.lane, st.s, st.d, st.d_target, st.v, st.mode, st.stop_dist, st.v0,
        st.v0_base, st.off_rate,
    )  # fmt: skip
    if not active[b, i]:
        return
    if u[_U_SPEED_TRIGGER] * TICK < SPEED_CHANGE_RATE * DT:
        v0[b, i] = v0_base[b, i] * (0.7 + 0.6 * u[_U_SPEED_VALUE] * TICK)
    ln, vi = lane[b, i], v[b, i]
    room = t.length[ln] - s[b, i] + t.road_after_m[ln]
    ok = mode[b, i] == MODE_DRIVE and t.shoulder[ln] and not t.is_intersection[ln]
    ok = ok and abs(d[b, i]) < 0.3 and room > vi * vi / (2 * PULL_DECEL) + 25.0 and vi > 3.0
    if ok and u[_U_OFF_TRIGGER] * TICK < off_rate[b, i] * DT:
        park = u[_U_OFF_KIND] * TICK < 0.35
        mode[b, i] = MODE_PARK if park else MODE_PULL_OVER
        d_target[b, i] = PARK_D_M if park else PULL_OVER_D_M
        stop_dist[b, i] = vi * vi / (2 * PULL_DECEL) + 15.0


@_kernel
def _occupies(t, st, b, j, ln):  # type: ignore[no-untyped-def]
    """Vehicle (b, j) blocks lane ``ln`` (its own, or the neighbour during a lane change)."""
    if not st.active[b, j] or ln < 0:
        return False
    own, dj = st.lane[b, j], st.d[b, j]
    if abs(dj) < OCCUPY_D_M and own == ln:
        return True
    ghost = t.left[own] if dj > GHOST_D_M else (t.right[own] if dj < -GHOST_D_M else -1)
    return ghost == ln


@_kernel
def _gap_ok(t, st, b, i, target, s_new):  # type: ignore[no-untyped-def]
    """Gaps around ``s_new`` on ``target``, its unique successor and predecessor are acceptable."""
    s, v, veh_len = st.s, st.v, st.veh_len
    nxt, prv = t.single_succ[target], t.single_pred[target]
    vi = v[b, i]
    for j in range(s.shape[1]):
        vj = v[b, j]
        half = (veh_len[b, j] + veh_len[b, i]) / 2
        for k in range(3):
            if k == 0:
                ln, dg = target, s[b, j] - s_new
            elif k == 1:
                ln, dg = nxt, s[b, j] + (t.length[target] - s_new)
            else:
                ln, dg = prv, s[b, j] - (t.length[max(prv, 0)] + s_new)
            if not _occupies(t, st, b, j, ln):
                continue
            if dg >= 0 and dg < half + max(6.0, 0.8 * vi + 2.0 * (vi - vj)):
                return False
            if dg < 0 and -dg < half + max(6.0, 1.2 * vj + 2.0 * (vj - vi)):
                return False
    return True


@_kernel
def _lane_change(t, st, b, u, gap, v_lead):  # type: ignore[no-untyped-def]
    """Start at most one lane change in world ``b``: the first vehicle that wants one."""
    active, lane, s, d, v, nxt, mode, v0, lc_rate = (
        st.active, st.lane, st.s, st.d, st.v, st.next, st.mode, st.v0, st.lc_rate
    )  # fmt: skip
    for i in range(lane.shape[1]):
        ln = lane[b, i]
        has_l, has_r = t.left[ln] >= 0, t.right[ln] >= 0
        if has_l and has_r:
            side = 1 if u[b, i, _U_LC_SIDE] * TICK < 0.5 else -1
        else:
            side = 1 if has_l else (-1 if has_r else 0)
        rem = t.length[ln] - s[b, i]
        ok = active[b, i] and mode[b, i] == MODE_DRIVE and abs(d[b, i]) < 0.3 and side != 0
        ok = ok and not t.is_intersection[ln] and rem > 10.0 and s[b, i] > 8.0 and v[b, i] > 5.0
        ok = ok and rem + t.road_after_m[ln] > REQUEST_M + 5.0  # not on a junction approach
        if not ok:
            continue
        press = min(max(1.0 - v_lead[b, i] / v0[b, i], 0.0), 1.0) if gap[b, i] < 50.0 else 0.0
        if not u[b, i, _U_LC_TRIGGER] * TICK < lc_rate[b, i] * (1.0 + 6.0 * press) * DT:
            continue
        target = t.left[ln] if side > 0 else t.right[ln]
        s_new = s[b, i] * t.length[target] / t.length[ln]
        if _gap_ok(t, st, b, i, target, s_new):
            lane[b, i], s[b, i] = target, s_new
            d[b, i] -= side * LANE_WIDTH_M
            nxt[b, i] = UNDECIDED
        return


@_kernel
def _move(t, st, b, i, acc):  # type: ignore[no-untyped-def]
    """Integrate (b, i) over the step: lateral offset towards its target, then speed and s."""
    lat_max = min(1.0, 0.12 * st.v[b, i] + 0.02)
    want = min(max((st.d_target[b, i] - st.d[b, i]) / 1.2, -lat_max), lat_max)
    st.d_dot[b, i] += min(max(want - st.d_dot[b, i], -LAT_ACCEL * DT), LAT_ACCEL * DT)
    st.d[b, i] += st.d_dot[b, i] * DT
    if not st.active[b, i]:
        st.v[b, i] = 0.0
        return
    v_new = max(st.v[b, i] + acc * DT, 0.0)
    ds = 0.5 * (st.v[b, i] + v_new) * DT
    st.v[b, i] = v_new
    st.s[b, i] += ds
    st.stop_dist[b, i] -= ds


@_kernel
def _advance(t, st, b, i, u):  # type: ignore[no-untyped-def]
    """Move (b, i) past its lane's end onto the chosen next lane, or off the map."""
    for _ in range(2):
        if not st.active[b, i] or st.s[b, i] <= t.length[st.lane[b, i]]:
            return
        _decide_one(t, st, b, i, u)
        if st.next[b, i] == EXIT:
            st.active[b, i] = False
        if st.next[b, i] < 0:
            return
        st.s[b, i] -= t.length[st.lane[b, i]]
        st.lane[b, i], st.next[b, i] = st.next[b, i], UNDECIDED
        st.granted[b, i] = st.stopped[b, i] = False
        _decide_one(t, st, b, i, u)


@_kernel
def _step(t, st, u, work):  # type: ignore[no-untyped-def]
    e_lane, e_coord, e_slot, gap, v_lead, lead, wait = work[:7]
    conn, rem, rear, req, ctrl, holds, cand, acc = work[7:]
    n_b, n_v = st.lane.shape
    for b in range(n_b):
        for i in range(n_v):
            _decide_one(t, st, b, i, u[b, i, _U_ROUTE] * TICK)
        _leaders_world(t, st, b, e_lane, e_coord, e_slot, gap, v_lead, lead)
        _junction_world(t, st, b, wait, conn, rem, req, ctrl, holds, rear, cand)
        for i in range(n_v):
            acc[i] = _acceleration(t, st, b, i, gap[b, i], v_lead[b, i], wait[b, i])
            _random_events(t, st, b, i, u[b, i])
        _lane_change(t, st, b, u, gap, v_lead)
        for i in range(n_v):
            _move(t, st, b, i, acc[i])
            _advance(t, st, b, i, u[b, i, _U_ROUTE2] * TICK)


@_kernel
def _record(st, rec, k):  # type: ignore[no-untyped-def]
    """Copy the RECORDED fields of the state into row ``k`` of ``rec``."""
    lane, s, d, d_dot, v, active, mode = rec
    n_b, n_v = st.lane.shape
    for b in range(n_b):
        for i in range(n_v):
            lane[k, b, i], s[k, b, i], d[k, b, i] = st.lane[b, i], st.s[b, i], st.d[b, i]
            d_dot[k, b, i], v[k, b, i] = st.d_dot[b, i], st.v[b, i]
            active[k, b, i], mode[k, b, i] = st.active[b, i], st.mode[b, i]


@_kernel
def _run(t, st, tape, work, rec):  # type: ignore[no-untyped-def]
    for k in range(tape.shape[0]):
        _record(st, rec, k)
        _step(t, st, tape[k], work)
    _record(st, rec, tape.shape[0])


@_kernel
def _leaders_all(t, st, work):  # type: ignore[no-untyped-def]
    e_lane, e_coord, e_slot, gap, v_lead, lead = work[:6]
    for b in range(st.lane.shape[0]):
        _leaders_world(t, st, b, e_lane, e_coord, e_slot, gap, v_lead, lead)


def _scratch(st: SimState, tab: LaneTable) -> tuple[np.ndarray, ...]:
    """Work arrays of the kernels: leader entries, (B, V) leaders and waits, per-world rows
    (connectors, distances to the line, rears, junction flags, accelerations)."""
    b, v = st.shape
    n_slots = tab.succ.shape[1]
    cap = v * (4 + n_slots)
    return (
        np.empty(cap, np.int64), np.empty(cap), np.empty(cap, np.int64),
        np.empty((b, v)), np.empty((b, v)), np.empty((b, v), np.int64), np.empty((b, v), bool),
        np.empty((v, n_slots), np.int64), np.empty(v), np.empty(v),
        np.empty(v, bool), np.empty(v, bool), np.empty(v, bool), np.empty(v, bool), np.empty(v),
    )  # fmt: skip


# ---------------------------------------------------------------------------- entry points


def run(st: SimState, tab: LaneTable, tape: np.ndarray) -> dict[str, np.ndarray]:
    """Advance every world by ``len(tape)`` steps of 0.1 s (in place), in one kernel call.

    Args:
        st: (B, V) state.
        tab: lane table.
        tape: (T, B, V, N_TAPE) uint32 tape (:func:`~home_lab.synth.state.draw_tape`).

    Returns:
        The :data:`RECORDED` fields of the states before the first step and after each one,
        as (T + 1, B, V) arrays.
    """
    want = (len(tape),) + st.shape + (len(TAPE),)
    if tape.dtype != np.uint32 or tape.shape != want:
        raise TypeError(f"run: the tape must be uint32 {want}, got {tape.dtype} {tape.shape}")
    rec = tuple(np.empty((len(tape) + 1,) + st.shape, getattr(st, name).dtype) for name in RECORDED)
    _run(kernel_table(tab), _state(st), np.ascontiguousarray(tape), _scratch(st, tab), rec)
    return dict(zip(RECORDED, rec, strict=True))


def step(st: SimState, tab: LaneTable, u: np.ndarray) -> None:
    """Advance every world by one 0.1 s step (in place); ``u``: (B, V, N_TAPE) uint32 tape."""
    run(st, tab, u[None])


def decide(st: SimState, tab: LaneTable, u: np.ndarray) -> None:
    """Choose the next lane of vehicles that reach their decision point (in place).

    A lane with one successor (or none) is decided on entry: there is nothing to choose.

    Args:
        st: state.
        tab: lane table.
        u: (B, V) uniforms in [0, 1).
    """
    _decide_all(kernel_table(tab), _state(st), np.ascontiguousarray(u, np.float64))


def leaders(st: SimState, tab: LaneTable) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Nearest leader of every vehicle (step 2 of the module docstring).

    Returns:
        gap: (B, V) bumper-to-bumper distance to the leader, metres (inf when none).
        v_lead: (B, V) the leader's speed, m/s (0 when none).
        lead: (B, V) int64 slot of the leader (-1 when none).
    """
    work = _scratch(st, tab)
    _leaders_all(kernel_table(tab), _state(st), work)
    return work[3], work[4], work[5]


def warm_up(tab: LaneTable) -> None:
    """Compile (or load from numba's cache) every kernel, e.g. before forking workers."""
    st = SimState.empty(1, 1)
    step(st, tab, np.zeros((1, 1, len(TAPE)), np.uint32))
    decide(st, tab, np.zeros((1, 1)))
    leaders(st, tab)


def poses(st: SimState, tab: LaneTable) -> tuple[np.ndarray, np.ndarray]:
    """City positions (B, V, 2) and headings (B, V) radians of every slot."""
    return track_poses(tab, st.lane, st.s, st.d, st.d_dot, st.v)


def track_poses(
    tab: LaneTable, lane: np.ndarray, s: np.ndarray, d: np.ndarray, d_dot: np.ndarray, v: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """City positions (..., 2) and headings (...) of recorded lane positions and speeds."""
    xy, u = tab.pose(lane, s, d)
    heading = np.arctan2(u[..., 1], u[..., 0]) + np.arctan2(d_dot, np.maximum(v, 1.0))
    return xy, heading

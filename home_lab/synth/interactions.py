"""Vehicle-vehicle interactions within each world.

* :func:`leaders_pairwise`: the nearest vehicle ahead of each vehicle along its path (current
  lane, the chosen next lane, the one after it), including vehicles that are still half in
  this lane during a lane change, vehicles that just took a sibling branch of a fork, and the
  other side of a merge (zipper order by distance to the merge point), by comparing every
  (B, V, V) pair; the reference of the sorted :func:`home_lab.synth.leaders.leaders`.
* :func:`junction_wait`: who may enter a junction. A vehicle near its stop line may enter
  when none of the connectors it may take conflicts (geometrically, see
  :attr:`LaneTable.conflict_s`) with one held by a vehicle of another approach that has not
  yet cleared the conflict; ties between new requests go to the one nearest its line. At stop
  controlled junctions a vehicle must first come to a (rolling, < 1 m/s) stop at the line.
* :func:`lane_change_safe`: gap acceptance on the target lane and its neighbours in line.
"""

from __future__ import annotations

from typing import Final

import numpy as np

from home_lab.synth.lane_table import LaneTable
from home_lab.synth.state import SimState

#: |d| below which a vehicle still occupies its lane (beyond it is on the shoulder).
OCCUPY_D_M: Final = 2.9
#: |d| beyond which a vehicle also occupies the neighbour lane on that side.
GHOST_D_M: Final = 0.8
#: A vehicle within this distance of a fork's start still blocks the sibling branches.
FORK_ZONE_M: Final = 15.0
#: Merging vehicles order themselves (zipper) within this distance of the merge point.
MERGE_ZONE_M: Final = 80.0
#: Route decisions at a fork happen within this distance of the fork (the lane's end).
DECISION_M: Final = 3.0
#: Junction requests start within this distance of the stop line (or the stopping distance).
REQUEST_M: Final = 40.0
_NONE_I, _NONE_J, _NONE_G = -7, -8, -9


def occupancy(st: SimState, tab: LaneTable) -> tuple[np.ndarray, np.ndarray]:
    """Lanes each vehicle blocks: its own (unless on the shoulder) and a lane-change ghost.

    Returns:
        occ: (B, V) lane or a sentinel; ghost: (B, V) neighbour lane or a sentinel.
    """
    occ = np.where(st.active & (np.abs(st.d) < OCCUPY_D_M), st.lane, _NONE_J)
    ghost = np.where(st.d > GHOST_D_M, tab.left[st.lane], _NONE_G)
    ghost = np.where(st.d < -GHOST_D_M, tab.right[st.lane], ghost)
    ghost = np.where(st.active & (ghost >= 0), ghost, _NONE_G)
    return occ, ghost


def leaders_pairwise(st: SimState, tab: LaneTable) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Nearest leader of every vehicle, by comparing every pair of vehicles of a world.

    The reference for :func:`home_lab.synth.leaders.leaders` (same result, O(V^2) per world).
    Pair terms that no vehicle of the batch can need (no lane-change ghosts, nobody near a
    fork or a merge) are skipped; the result is the same.

    Returns:
        gap: (B, V) bumper-to-bumper distance to the leader, metres (inf when none).
        v_lead: (B, V) the leader's speed, m/s (0 when none).
        lead: (B, V) int64 slot of the leader (-1 when none).
    """
    b, v = st.shape
    occ, ghost = occupancy(st, tab)
    any_ghost = bool((ghost >= 0).any())
    rem = tab.length[st.lane] - st.s
    nxt_ok = st.next >= 0
    nxt_safe = np.maximum(st.next, 0)
    nxt = np.where(nxt_ok, st.next, _NONE_I)
    # before the decision, every successor is a possible next lane
    undecided = st.active & (st.next == -1)
    succ = np.where(undecided[..., None], tab.succ[st.lane], _NONE_I)
    succ = np.where(succ >= 0, succ, _NONE_I)
    nxt2 = np.where(nxt_ok, tab.single_succ[nxt_safe], _NONE_I)
    nxt2 = np.where(nxt2 >= 0, nxt2, _NONE_I)
    len_next = np.where(nxt_ok, tab.length[nxt_safe], 0.0)
    oj, gj = occ[:, None, :], ghost[:, None, :]
    sj = st.s[:, None, :].astype(np.float32)
    si, remi = st.s[:, :, None].astype(np.float32), rem[:, :, None].astype(np.float32)

    def on(lanes: np.ndarray) -> np.ndarray:
        li = lanes[:, :, None]
        return ((oj == li) | (gj == li)) if any_ghost else (oj == li)

    inf = np.float32(np.inf)
    rel = sj - si
    g = np.where(on(st.lane) & (rel > 0), rel, inf)
    g = np.minimum(g, np.where(on(nxt), remi + sj, inf))
    if undecided.any():
        for k in range(succ.shape[-1]):
            g = np.minimum(g, np.where(on(succ[..., k]), remi + sj, inf))
    g = np.minimum(g, np.where(on(nxt2), (remi + len_next[:, :, None]) + sj, inf))
    lane_j = st.lane[:, None, :]
    near_fork = st.active & (tab.fork_parent[st.lane] >= 0) & (st.s < FORK_ZONE_M)
    if near_fork.any():  # a sibling branch's vehicle near the fork start is still in the way
        par_j = np.where(near_fork, tab.fork_parent[st.lane], _NONE_J)[:, None, :]
        par_i = tab.fork_parent[st.lane][:, :, None]
        sib = (par_j == par_i) & (par_i >= 0) & (lane_j != st.lane[:, :, None]) & (rel > 0)
        g = np.minimum(g, np.where(sib, rel, inf))
        par_n = np.where(nxt_ok, tab.fork_parent[nxt_safe], _NONE_I)[:, :, None]
        sib_n = (par_j == par_n) & (par_n >= 0) & (lane_j != nxt[:, :, None])
        g = np.minimum(g, np.where(sib_n, remi + sj, inf))
    merging = st.active & nxt_ok & tab.merge_into[nxt_safe] & (rem < MERGE_ZONE_M)
    if merging.any():  # merges: the vehicle nearer the shared next lane goes first
        remj = rem[:, None, :].astype(np.float32)
        idx = np.arange(v)
        earlier = (remj < remi) | ((remj == remi) & (idx[None, None, :] < idx[None, :, None]))
        nm_i = np.where(nxt_ok, st.next, _NONE_I)[:, :, None]  # any vehicle behind sees them
        nm_j = np.where(merging, st.next, _NONE_J)[:, None, :]
        same_next = (nm_j == nm_i) & (lane_j != st.lane[:, :, None])
        g = np.minimum(g, np.where(same_next & earlier, remi - remj, inf))
    diag = np.arange(v)
    g[:, diag, diag] = inf
    lead = np.argmin(g, axis=-1)
    gmin = np.take_along_axis(g, lead[..., None], -1)[..., 0].astype(np.float64)
    has = np.isfinite(gmin)
    v_lead = np.where(has, np.take_along_axis(st.v, lead, -1), 0.0)
    len_lead = np.take_along_axis(st.veh_len, lead, -1)
    gap = np.where(has, gmin - (st.veh_len + len_lead) / 2, np.inf)
    return gap, v_lead, np.where(has, lead, -1)


def _connectors(st: SimState, tab: LaneTable, ej: np.ndarray, inside: np.ndarray) -> np.ndarray:
    """(B, V, S) junction connectors each vehicle may use (padding = ``tab.num_lanes``)."""
    pad = tab.num_lanes
    succ = tab.succ[st.lane]
    succ = np.where(succ >= 0, succ, pad)
    cand = np.where((st.next >= 0)[..., None], np.full_like(succ, pad), succ)
    cand[..., 0] = np.where(st.next >= 0, st.next, cand[..., 0])
    cand = np.where((ej >= 0)[..., None], cand, pad)
    cand[..., 0] = np.where(inside >= 0, st.lane, cand[..., 0])
    return cand


def _conflicting(
    tab: LaneTable,
    conn: np.ndarray,
    who: tuple[np.ndarray, np.ndarray],
    others: np.ndarray,
    rear_s: np.ndarray,
    rem: np.ndarray | None = None,
) -> np.ndarray:
    """(n,) bool: vehicle ``(b[k], i[k])`` may take a connector that conflicts with one that
    another vehicle of ``others`` in its world holds and has not yet cleared.

    Only (vehicle, other) pairs of the same world are formed, so the cost follows the number
    of such pairs, not n x V.

    Args:
        tab: lane table.
        conn: (B, V, S) connectors per vehicle.
        who: world and slot arrays (n,) of the vehicles in question.
        others: (B, V) bool, the vehicles that count.
        rear_s: (B, V) arc length of each vehicle's rear on its connector (-inf outside one).
        rem: (B, V) distance to the stop line; if given, only others nearer their line (ties:
            lower slot) count (new requests: the nearest goes first).
    """
    b, i = who
    ob, oi = np.nonzero(others)  # sorted by world
    counts = np.bincount(ob, minlength=conn.shape[0])
    starts = np.cumsum(counts) - counts
    per = counts[b]
    q = np.repeat(np.arange(len(b)), per)  # pair -> vehicle in question
    o = starts[b][q] + (np.arange(len(q)) - np.repeat(np.cumsum(per) - per, per))
    jb, ji, qb, qi = ob[o], oi[o], b[q], i[q]
    valid = ji != qi
    if rem is not None:
        rj, ri = rem[jb, ji], rem[qb, qi]
        valid &= (rj < ri) | ((rj == ri) & (ji < qi))
    clear_at = tab.conflict_s[conn[jb, ji][:, :, None], conn[qb, qi][:, None, :]]  # (P, S, S)
    hit = valid & (clear_at > rear_s[jb, ji][:, None, None]).any((-1, -2))
    return np.bincount(q[hit], minlength=len(b)) > 0


def junction_wait(st: SimState, tab: LaneTable) -> np.ndarray:
    """Update junction grants; return (B, V) bool: must hold at the stop line ahead.

    A vehicle near a stop line requests the junction; it is granted when none of the
    connectors it may take (all successors before its route decision, else the chosen one)
    conflicts with a connector held by another vehicle (inside the junction, or granted and
    approaching). Ties between new requests go to the one nearest its line. At stop-controlled
    junctions a vehicle must first come to a stop at the line.
    """
    rem = tab.length[st.lane] - st.s
    ej = np.where(st.active, tab.end_junction[st.lane], -1)
    commit = np.minimum(st.v**2 / 6.0 + 6.0, REQUEST_M)
    req = (ej >= 0) & (rem < commit) & (st.mode == 0)
    if not req.any():
        return req
    ctrl = tab.junction_control[ej] & req
    st.stopped |= ctrl & (rem < st.veh_len / 2 + 4.0) & (st.v < 1.0)  # (rolling) stop
    inside = np.where(st.active, tab.inside_junction[st.lane], -1)
    conn = _connectors(st, tab, ej, inside)
    holds = (inside >= 0) | (st.granted & (ej >= 0))
    rear = np.where(inside >= 0, st.s - st.veh_len / 2, -np.inf)
    asking = req & ~st.granted & (~ctrl | st.stopped)
    ab, ai = np.nonzero(asking)
    if len(ab) == 0:
        return req & ~st.granted
    ok = ~_conflicting(tab, conn, (ab, ai), holds, rear)
    cand = np.zeros_like(req)
    cand[ab, ai] = ok
    b, i = np.nonzero(cand)
    if len(b):
        beaten = _conflicting(tab, conn, (b, i), cand, rear, rem)
        st.granted[b[~beaten], i[~beaten]] = True
    return req & ~st.granted


def lane_change_safe(
    st: SimState, tab: LaneTable, target: np.ndarray, s_new: np.ndarray, asking: np.ndarray
) -> np.ndarray:
    """(B, V) bool: the gaps in ``target`` lane around ``s_new`` are acceptable.

    Vehicles on the target lane, on its (unique) successor and on its (unique) predecessor
    count, at their distance along that chain. Only the asking vehicles are checked (against
    the vehicles of their own world).

    Args:
        st: state.
        tab: lane table.
        target: (B, V) target lanes (ignored where ``asking`` is False).
        s_new: (B, V) arc length the vehicle would have on the target lane.
        asking: (B, V) bool, vehicles that want to change.
    """
    b, i = np.nonzero(asking)
    out = np.zeros_like(asking)
    if len(b) == 0:
        return out
    occ, ghost = occupancy(st, tab)
    oj, gj, sj = occ[b], ghost[b], st.s[b]  # (n, V): the others of each asking vehicle's world
    tl, sn = target[b, i], s_new[b, i]
    nxt, prv = tab.single_succ[tl], tab.single_pred[tl]
    half = (st.veh_len[b] + st.veh_len[b, i][:, None]) / 2
    vi, vj = st.v[b, i][:, None], st.v[b]
    bad = np.zeros(oj.shape, bool)
    chain = (
        (tl, sj - sn[:, None]),
        (nxt, sj + (tab.length[tl] - sn)[:, None]),
        (prv, sj - (tab.length[np.maximum(prv, 0)] + sn)[:, None]),
    )
    for lanes, dg in chain:
        li = np.where(lanes >= 0, lanes, _NONE_I)[:, None]
        on = (oj == li) | (gj == li)
        bad |= on & (dg >= 0) & (dg < half + np.maximum(6.0, 0.8 * vi + 2.0 * (vi - vj)))
        bad |= on & (dg < 0) & (-dg < half + np.maximum(6.0, 1.2 * vj + 2.0 * (vj - vi)))
    out[b, i] = ~bad.any(-1)
    return out

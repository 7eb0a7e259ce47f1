"""Leaders by sorting: the nearest vehicle ahead of every vehicle, O(N log N) per step.

Each vehicle is entered on the lanes it blocks, at a coordinate along that lane:

* its own lane at ``s`` (unless it is on the shoulder), and the neighbour lane at ``s``
  while it is half-way through a lane change (a *ghost*);
* the lane it merges into at ``s - length`` (negative: before the merge point), while within
  :data:`MERGE_ZONE_M` of it, so merging vehicles order themselves like a zipper;
* the sibling branches of a fork at ``s`` while within :data:`FORK_ZONE_M` of its start;
* the shoulder of its lane (a virtual lane ``lane + L``) while pulling over or parked, where
  only other vehicles pulling over or parked look, so they queue on the shoulder too.

After one sort of all entries by ``(world, lane, coordinate)``, each vehicle's leader on a lane
is the first entry past its own coordinate there, found by a binary search: on its own lane
from ``s``, on the next lane from ``s - length`` (all successors before its route decision),
and on the lane after that. :func:`home_lab.synth.interactions.leaders_pairwise` computes the
same by comparing every pair, and serves as the reference in tests.
"""

from __future__ import annotations

import numpy as np

from home_lab.synth.interactions import FORK_ZONE_M, GHOST_D_M, MERGE_ZONE_M, OCCUPY_D_M
from home_lab.synth.lane_table import KEY_STRIDE, LaneTable
from home_lab.synth.state import MODE_DRIVE, SimState

_Group = tuple[np.ndarray, np.ndarray, np.ndarray]  # (mask, lane, coordinate), each (B, V)


def _entries(st: SimState, tab: LaneTable, rem: np.ndarray) -> list[_Group]:
    """(mask, lane, coordinate) groups of entries, each array (B, V)."""
    act, lane, s = st.active, st.lane, st.s
    out: list[_Group] = [(act & (np.abs(st.d) < OCCUPY_D_M), lane, s)]
    ghost = np.where(st.d > GHOST_D_M, tab.left[lane], -1)
    ghost = np.where(st.d < -GHOST_D_M, tab.right[lane], ghost)
    out.append((act & (ghost >= 0), ghost, s))
    nxt = np.maximum(st.next, 0)
    merging = act & (st.next >= 0) & tab.merge_into[nxt] & (rem < MERGE_ZONE_M)
    out.append((merging, st.next, -rem))
    # the shoulder beside each lane is a lane of its own (index + L): vehicles pulling over or
    # parked line up there, whatever their lateral offset
    off = act & (st.mode != MODE_DRIVE)
    out.append((off, lane + tab.num_lanes, s))
    parent = tab.fork_parent[lane]
    near_fork = act & (parent >= 0) & (s < FORK_ZONE_M)
    if near_fork.any():
        for k in range(tab.succ.shape[1]):
            sib = tab.succ[np.maximum(parent, 0), k]
            out.append((near_fork & (sib >= 0) & (sib != lane), sib, s))
    return out


def _queries(st: SimState, tab: LaneTable, rem: np.ndarray) -> list[_Group]:
    """(mask, lane, coordinate) of every place a vehicle looks for its leader."""
    act, lane = st.active, st.lane
    nxt_ok = st.next >= 0
    nxt = np.maximum(st.next, 0)
    nxt2 = tab.single_succ[nxt]
    out: list[_Group] = [(act, lane, st.s), (act & nxt_ok, st.next, -rem)]
    out.append((act & nxt_ok & (nxt2 >= 0), nxt2, -(rem + tab.length[nxt])))
    off = act & (st.mode != MODE_DRIVE)  # also look along the shoulder
    out.append((off, lane + tab.num_lanes, st.s))
    out.append((off & nxt_ok, st.next + tab.num_lanes, -rem))
    undecided = act & (st.next == -1)
    if undecided.any():
        for k in range(tab.succ.shape[1]):
            succ = tab.succ[lane, k]
            out.append((undecided & (succ >= 0), succ, -rem))
    return out


def leaders(st: SimState, tab: LaneTable) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Nearest leader of every vehicle.

    Returns:
        gap: (B, V) bumper-to-bumper distance to the leader, metres (inf when none).
        v_lead: (B, V) the leader's speed, m/s (0 when none).
        lead: (B, V) int64 slot of the leader (-1 when none).
    """
    b, v = st.shape
    world = np.broadcast_to(np.arange(b)[:, None], (b, v))
    slot = np.broadcast_to(np.arange(v)[None, :], (b, v))
    rem = tab.length[st.lane] - st.s
    w_stride = (2 * tab.num_lanes + 1) * KEY_STRIDE  # lanes and their shoulders
    groups = _entries(st, tab, rem)
    e_lane = np.concatenate([ln[m] for m, ln, _ in groups])
    e_world = np.concatenate([world[m] for m, _, _ in groups])
    e_coord = np.concatenate([c[m] for m, _, c in groups])
    e_slot = np.concatenate([slot[m] for m, _, _ in groups])
    keys = e_world * w_stride + e_lane * KEY_STRIDE + e_coord
    order = np.argsort(keys, kind="stable")
    keys, e_world, e_lane = keys[order], e_world[order], e_lane[order]
    e_coord, e_slot = e_coord[order], e_slot[order]
    n = len(keys)
    best = np.full(b * v, np.inf)
    lead = np.full(b * v, -1, np.int64)
    if n == 0:
        return best.reshape(b, v), np.zeros((b, v)), lead.reshape(b, v)
    flat_world = world.ravel()
    for mask, q_lane, q_coord in _queries(st, tab, rem):
        idx = np.flatnonzero(mask)  # search only where the query applies
        qw, ql, qc = flat_world[idx], q_lane.ravel()[idx], q_coord.ravel()[idx]
        q = qw * w_stride + ql * KEY_STRIDE + qc
        k = np.minimum(np.searchsorted(keys, q, side="right"), n - 1)
        hit = (e_world[k] == qw) & (e_lane[k] == ql) & (keys[k] > q)
        gap = np.where(hit, e_coord[k] - qc, np.inf)
        better = gap < best[idx]
        best[idx[better]] = gap[better]
        lead[idx[better]] = e_slot[k[better]]
    best2, lead2 = best.reshape(b, v), lead.reshape(b, v)
    has = lead2 >= 0
    safe = np.maximum(lead2, 0)
    v_lead = np.where(has, np.take_along_axis(st.v, safe, -1), 0.0)
    len_lead = np.take_along_axis(st.veh_len, safe, -1)
    gap = np.where(has, best2 - (st.veh_len + len_lead) / 2, np.inf)
    return gap, v_lead, lead2

"""Vehicle-vehicle interaction zones, and a numpy reference for the compiled leader search.

The rules themselves (leaders, junction grants, lane-change gaps) are compiled in
:mod:`home_lab.synth.traffic`. :func:`leaders_pairwise` finds the nearest vehicle ahead of
each vehicle along its path (current lane, the chosen next lane, the one after it), including
vehicles that are still half in this lane during a lane change, vehicles that just took a
sibling branch of a fork, and the other side of a merge (zipper order by distance to the merge
point), by comparing every (B, V, V) pair with numpy: an independent formulation that tests
hold :func:`home_lab.synth.traffic.leaders` against.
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

    The reference for :func:`home_lab.synth.traffic.leaders` (O(V^2) per world).
    Pair terms that no vehicle of the batch can need (no lane-change ghosts, nobody near a
    fork or a merge) are skipped; the result is the same.

    Returns:
        gap: (B, V) bumper-to-bumper distance to the leader, metres (inf when none).
        v_lead: (B, V) the leader's speed, m/s (0 when none).
        lead: (B, V) int64 slot of the leader (-1 when none).
    """
    g = _path_gaps(st, tab)
    for extra in (_fork_gaps(st, tab), _merge_gaps(st, tab)):
        if extra is not None:
            g = np.minimum(g, extra)
    diag = np.arange(st.shape[1])
    g[:, diag, diag] = np.inf
    lead = np.argmin(g, axis=-1)
    gmin = np.take_along_axis(g, lead[..., None], -1)[..., 0].astype(np.float64)
    has = np.isfinite(gmin)
    v_lead = np.where(has, np.take_along_axis(st.v, lead, -1), 0.0)
    len_lead = np.take_along_axis(st.veh_len, lead, -1)
    gap = np.where(has, gmin - (st.veh_len + len_lead) / 2, np.inf)
    return gap, v_lead, np.where(has, lead, -1)


def _path_gaps(st: SimState, tab: LaneTable) -> np.ndarray:
    """(B, V, V) float32 distance from vehicle i (axis 1) ahead to vehicle j (axis 2) along
    i's path: its lane, its next lane (every successor before its decision) and the one
    after; inf where j blocks none of them (centre to centre, metres)."""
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
    return np.minimum(g, np.where(on(nxt2), (remi + len_next[:, :, None]) + sj, inf))


def _fork_gaps(st: SimState, tab: LaneTable) -> np.ndarray | None:
    """(B, V, V) float32 distances to vehicles on a sibling branch of a fork, within
    :data:`FORK_ZONE_M` of its start (still in the way); None when nobody is that near."""
    near_fork = st.active & (tab.fork_parent[st.lane] >= 0) & (st.s < FORK_ZONE_M)
    if not near_fork.any():
        return None
    nxt_ok = st.next >= 0
    nxt_safe = np.maximum(st.next, 0)
    nxt = np.where(nxt_ok, st.next, _NONE_I)
    rem = tab.length[st.lane] - st.s
    sj = st.s[:, None, :].astype(np.float32)
    si, remi = st.s[:, :, None].astype(np.float32), rem[:, :, None].astype(np.float32)
    rel = sj - si
    inf = np.float32(np.inf)
    lane_j = st.lane[:, None, :]
    par_j = np.where(near_fork, tab.fork_parent[st.lane], _NONE_J)[:, None, :]
    par_i = tab.fork_parent[st.lane][:, :, None]
    sib = (par_j == par_i) & (par_i >= 0) & (lane_j != st.lane[:, :, None]) & (rel > 0)
    g = np.where(sib, rel, inf)
    par_n = np.where(nxt_ok, tab.fork_parent[nxt_safe], _NONE_I)[:, :, None]
    sib_n = (par_j == par_n) & (par_n >= 0) & (lane_j != nxt[:, :, None])
    return np.minimum(g, np.where(sib_n, remi + sj, inf))


def _merge_gaps(st: SimState, tab: LaneTable) -> np.ndarray | None:
    """(B, V, V) float32 gaps at merges (zipper order: the vehicle nearer the shared next lane
    goes first), within :data:`MERGE_ZONE_M` of it; None when nobody is merging."""
    rem = tab.length[st.lane] - st.s
    nxt_ok = st.next >= 0
    nxt_safe = np.maximum(st.next, 0)
    merging = st.active & nxt_ok & tab.merge_into[nxt_safe] & (rem < MERGE_ZONE_M)
    if not merging.any():
        return None
    remi = rem[:, :, None].astype(np.float32)
    remj = rem[:, None, :].astype(np.float32)
    idx = np.arange(st.shape[1])
    earlier = (remj < remi) | ((remj == remi) & (idx[None, None, :] < idx[None, :, None]))
    nm_i = np.where(nxt_ok, st.next, _NONE_I)[:, :, None]  # any vehicle behind sees them
    nm_j = np.where(merging, st.next, _NONE_J)[:, None, :]
    same_next = (nm_j == nm_i) & (st.lane[:, None, :] != st.lane[:, :, None])
    return np.where(same_next & earlier, remi - remj, np.float32(np.inf))

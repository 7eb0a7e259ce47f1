"""Step 2: the nearest leader of every vehicle, by a sorted search over lane entries.

Each vehicle is entered on the lanes it blocks (at a coordinate along that lane); each
vehicle then looks up the nearest entry ahead on the lanes of its path (see the package
docstring for the entries and the queries).
"""

from __future__ import annotations

import numpy as np

from home_lab.synth.interactions import FORK_ZONE_M, GHOST_D_M, MERGE_ZONE_M, OCCUPY_D_M
from home_lab.synth.state import MODE_DRIVE, UNDECIDED
from home_lab.synth.traffic.jit import kernel


@kernel
def _sort_entries(e_lane, e_coord, e_slot, ne):  # type: ignore[no-untyped-def]
    """Sort the first ``ne`` entries by (lane, coordinate), in place (insertion sort: ne ~ 40)."""
    for a in range(1, ne):
        ln, c, sl = e_lane[a], e_coord[a], e_slot[a]
        k = a - 1
        while k >= 0 and (e_lane[k] > ln or (e_lane[k] == ln and e_coord[k] > c)):
            e_lane[k + 1], e_coord[k + 1], e_slot[k + 1] = e_lane[k], e_coord[k], e_slot[k]
            k -= 1
        e_lane[k + 1], e_coord[k + 1], e_slot[k + 1] = ln, c, sl


@kernel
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


@kernel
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


@kernel
def _leaders_all(t, st, work):  # type: ignore[no-untyped-def]
    e_lane, e_coord, e_slot, gap, v_lead, lead = work[:6]
    for b in range(st.lane.shape[0]):
        _leaders_world(t, st, b, e_lane, e_coord, e_slot, gap, v_lead, lead)

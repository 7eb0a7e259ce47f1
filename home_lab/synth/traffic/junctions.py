"""Step 3: junction grants, who may enter a junction without crossing a connector in use."""

from __future__ import annotations

import numpy as np

from home_lab.synth.interactions import REQUEST_M
from home_lab.synth.state import MODE_DRIVE, TAPE, TICK
from home_lab.synth.traffic.constants import DT, GO_RATE
from home_lab.synth.traffic.jit import kernel

_U_GO = TAPE["go"]


@kernel
def _conflicts(t, conn, rear, i, j):  # type: ignore[no-untyped-def]
    """Vehicle ``i`` may take a connector conflicting with one ``j`` holds and has not cleared."""
    for a in range(conn.shape[1]):
        for c in range(conn.shape[1]):
            if t.conflict_s[conn[j, a], conn[i, c]] > rear[j]:
                return True
    return False


@kernel
def _junction_world(t, st, b, u, wait, conn, rem, req, ctrl, holds, rear, cand):  # type: ignore[no-untyped-def]
    """Update the junction grants of world ``b``; ``wait[b]``: must hold at the line ahead.

    ``u``: (V, N_TAPE) tape row of the world; at a stop-controlled junction a driver who has
    stopped and is free to go takes its grant at the rate :data:`GO_RATE` (waiting at the line
    otherwise), so when it moves off is a choice the history does not reveal."""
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
        if ctrl[i]:  # after the stop, when to go is the driver's choice
            cand[i] = cand[i] and u[i, _U_GO] * TICK < GO_RATE * DT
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

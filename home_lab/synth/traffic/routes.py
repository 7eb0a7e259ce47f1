"""Step 1: route choice, the next lane of a vehicle near its decision point."""

from __future__ import annotations

from home_lab.synth.interactions import DECISION_M
from home_lab.synth.state import EXIT, UNDECIDED
from home_lab.synth.traffic.jit import kernel


@kernel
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


@kernel
def _decide_all(t, st, u):  # type: ignore[no-untyped-def]
    for b in range(u.shape[0]):
        for i in range(u.shape[1]):
            _decide_one(t, st, b, i, u[b, i])

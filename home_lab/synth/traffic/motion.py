"""Step 6: lateral and longitudinal integration, and moving on past a lane's end."""

from __future__ import annotations

from home_lab.synth.state import EXIT, UNDECIDED
from home_lab.synth.traffic.constants import DT, LAT_ACCEL
from home_lab.synth.traffic.jit import kernel
from home_lab.synth.traffic.routes import _decide_one


@kernel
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


@kernel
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

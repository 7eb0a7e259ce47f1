"""Step 4: what each driver does alone: IDM acceleration, desired-speed changes, pulling over."""

from __future__ import annotations

import numpy as np

from home_lab.synth.state import MODE_DRIVE, MODE_PARK, MODE_PULL_OVER, TAPE, TICK
from home_lab.synth.traffic.constants import (
    DT,
    MAX_DECEL,
    PARK_D_M,
    PULL_DECEL,
    PULL_OVER_D_M,
    SPEED_CHANGE_RATE,
    SPEED_HIGH,
    SPEED_LOW,
)
from home_lab.synth.traffic.jit import kernel

_U_SPEED_TRIGGER, _U_SPEED_VALUE = TAPE["speed_trigger"], TAPE["speed_value"]
_U_OFF_TRIGGER, _U_OFF_KIND = TAPE["off_trigger"], TAPE["off_kind"]


@kernel
def _interaction(st, b, i, gap, dv):  # type: ignore[no-untyped-def]
    """IDM interaction term (s* / gap)^2 of vehicle (b, i)."""
    v, headway, s0 = st.v[b, i], st.headway[b, i], st.s0[b, i]
    a_max, b_comf = st.a_max[b, i], st.b_comf[b, i]
    s_star = s0 + max(0.0, v * headway + v * dv / (2.0 * np.sqrt(a_max * b_comf)))
    return (s_star / max(gap, 0.1)) ** 2


@kernel
def _acceleration(t, st, b, i, gap, v_lead, wait):  # type: ignore[no-untyped-def]
    """IDM acceleration with leader, stop line, stop point and curve limits, m/s^2."""
    lane, s, v, nxt, mode = st.lane[b, i], st.s[b, i], st.v[b, i], st.next[b, i], st.mode[b, i]
    v0, a_max, b_comf, veh_len = st.v0[b, i], st.a_max[b, i], st.b_comf[b, i], st.veh_len[b, i]
    rem = t.length[lane] - s
    mood = v0 / st.v0_base[b, i]  # the driver's current speed choice, also through curves
    r = v / (min(st.v0_base[b, i], t.v_curve[lane]) * mood)
    term = _interaction(st, b, i, gap, v - v_lead)
    if wait:
        term = max(term, _interaction(st, b, i, rem - veh_len / 2 + 1.5, v))
    if mode != MODE_DRIVE:
        term = max(term, _interaction(st, b, i, st.stop_dist[b, i], v))
    acc = a_max * (1.0 - (r * r) * (r * r) - term)
    v_next = mood * (t.v_curve[nxt] if nxt >= 0 else t.v_curve_next[lane])  # cautious first
    need = (v * v - v_next * v_next) / (2.0 * max(rem - 2.0, 1.0))  # braking to v_next in time
    if need > 0.8 * b_comf:
        acc = min(acc, -need)
    return min(max(acc, -MAX_DECEL), a_max)


@kernel
def _random_events(t, st, b, i, u):  # type: ignore[no-untyped-def]
    """Desired-speed change and pull-over / parking start of vehicle (b, i) (in place)."""
    active, lane, s, d, d_target, v, mode, stop_dist, v0, v0_base, off_rate = (
        st.active, st.lane, st.s, st.d, st.d_target, st.v, st.mode, st.stop_dist, st.v0,
        st.v0_base, st.off_rate,
    )  # fmt: skip
    if not active[b, i]:
        return
    if u[_U_SPEED_TRIGGER] * TICK < SPEED_CHANGE_RATE * DT:
        v0[b, i] = v0_base[b, i] * (SPEED_LOW + (SPEED_HIGH - SPEED_LOW) * u[_U_SPEED_VALUE] * TICK)
    ln, vi = lane[b, i], v[b, i]
    room = t.length[ln] - s[b, i] + t.road_after_m[ln]
    ok = mode[b, i] == MODE_DRIVE and t.shoulder[ln] and not t.is_intersection[ln]
    ok = ok and abs(d[b, i]) < 0.3 and room > vi * vi / (2 * PULL_DECEL) + 25.0 and vi > 3.0
    if ok and u[_U_OFF_TRIGGER] * TICK < off_rate[b, i] * DT:
        park = u[_U_OFF_KIND] * TICK < 0.35
        mode[b, i] = MODE_PARK if park else MODE_PULL_OVER
        d_target[b, i] = PARK_D_M if park else PULL_OVER_D_M
        stop_dist[b, i] = vi * vi / (2 * PULL_DECEL) + 25.0

"""Step 5: at most one lane change per world, when the gaps on the target lane chain allow it."""

from __future__ import annotations

from home_lab.synth.interactions import GHOST_D_M, OCCUPY_D_M, REQUEST_M
from home_lab.synth.roads import LANE_WIDTH_M
from home_lab.synth.state import MODE_DRIVE, TAPE, TICK, UNDECIDED
from home_lab.synth.traffic.constants import DT
from home_lab.synth.traffic.jit import kernel

_U_LC_TRIGGER, _U_LC_SIDE = TAPE["lc_trigger"], TAPE["lc_side"]


@kernel
def _occupies(t, st, b, j, ln):  # type: ignore[no-untyped-def]
    """Vehicle (b, j) blocks lane ``ln`` (its own, or the neighbour during a lane change)."""
    if not st.active[b, j] or ln < 0:
        return False
    own, dj = st.lane[b, j], st.d[b, j]
    if abs(dj) < OCCUPY_D_M and own == ln:
        return True
    ghost = t.left[own] if dj > GHOST_D_M else (t.right[own] if dj < -GHOST_D_M else -1)
    return ghost == ln


@kernel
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


@kernel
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

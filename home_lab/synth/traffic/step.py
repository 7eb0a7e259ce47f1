"""The whole step and the numpy-facing entry points (:func:`run`, :func:`step`, ...).

The kernels take the state as a :data:`KernelState` (the arrays of
:class:`~home_lab.synth.state.SimState`) and the lane arrays as a :data:`KernelTable`.
"""

from __future__ import annotations

from collections import namedtuple
from dataclasses import fields
from typing import Final

import numpy as np

from home_lab.synth.lane_table import LaneTable
from home_lab.synth.state import TAPE, TICK, SimState
from home_lab.synth.traffic.driving import _acceleration, _random_events
from home_lab.synth.traffic.jit import kernel
from home_lab.synth.traffic.junctions import _junction_world
from home_lab.synth.traffic.lane_change import _lane_change
from home_lab.synth.traffic.leaders import _leaders_all, _leaders_world
from home_lab.synth.traffic.motion import _advance, _move
from home_lab.synth.traffic.routes import _decide_all, _decide_one

#: State fields that :func:`run` records at every step (all a track needs, see :func:`poses`).
RECORDED: Final = ("lane", "s", "d", "d_dot", "v", "active", "mode")
_U_ROUTE, _U_ROUTE2 = TAPE["route"], TAPE["route2"]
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


@kernel
def _step(t, st, u, work):  # type: ignore[no-untyped-def]
    e_lane, e_coord, e_slot, gap, v_lead, lead, wait = work[:7]
    conn, rem, rear, req, ctrl, holds, cand, acc = work[7:]
    n_b, n_v = st.lane.shape
    for b in range(n_b):
        for i in range(n_v):
            _decide_one(t, st, b, i, u[b, i, _U_ROUTE] * TICK)
        _leaders_world(t, st, b, e_lane, e_coord, e_slot, gap, v_lead, lead)
        _junction_world(t, st, b, u[b], wait, conn, rem, req, ctrl, holds, rear, cand)
        for i in range(n_v):
            acc[i] = _acceleration(t, st, b, i, gap[b, i], v_lead[b, i], wait[b, i])
            _random_events(t, st, b, i, u[b, i])
        _lane_change(t, st, b, u, gap, v_lead)
        for i in range(n_v):
            _move(t, st, b, i, acc[i])
            _advance(t, st, b, i, u[b, i, _U_ROUTE2] * TICK)


@kernel
def _record(st, rec, k):  # type: ignore[no-untyped-def]
    """Copy the RECORDED fields of the state into row ``k`` of ``rec``."""
    lane, s, d, d_dot, v, active, mode = rec
    n_b, n_v = st.lane.shape
    for b in range(n_b):
        for i in range(n_v):
            lane[k, b, i], s[k, b, i], d[k, b, i] = st.lane[b, i], st.s[b, i], st.d[b, i]
            d_dot[k, b, i], v[k, b, i] = st.d_dot[b, i], st.v[b, i]
            active[k, b, i], mode[k, b, i] = st.active[b, i], st.mode[b, i]


@kernel
def _run(t, st, tape, work, rec):  # type: ignore[no-untyped-def]
    for k in range(tape.shape[0]):
        _record(st, rec, k)
        _step(t, st, tape[k], work)
    _record(st, rec, tape.shape[0])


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

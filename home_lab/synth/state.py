"""Simulator state: every vehicle of B independent worlds as (B, V) arrays.

A world is one sequence's traffic (or one oracle rollout of it). Each vehicle has a lane
position ``(lane, s, d)``, a speed, its decision state (next lane once chosen, junction grant,
pull-over mode) and its driver parameters, which stay fixed for the vehicle's life. All random
choices are read from a per-step tape of uniforms (see :data:`TAPE_KINDS` and
:func:`draw_tape`), so a world's evolution depends on its own tape only, never on which other
worlds share the batch.
"""

from __future__ import annotations

from dataclasses import dataclass, fields
from typing import Final

import numpy as np

#: Uniform draws consumed per vehicle per step, by purpose (index into the tape's last axis).
TAPE_KINDS: Final = (
    "route",  # successor choice when a decision is reached
    "route2",  # same, for a lane entered within the step
    "lc_trigger",  # lane change happens
    "lc_side",  # left or right when both exist
    "speed_trigger",  # desired speed changes
    "speed_value",  # new desired speed
    "off_trigger",  # pull over / park starts
    "off_kind",  # pull over (stay on the shoulder) or park (leave the road)
    "go",  # a driver free to enter the junction ahead goes now (or hesitates a step more)
)
N_TAPE: Final = len(TAPE_KINDS)
TAPE = {name: i for i, name in enumerate(TAPE_KINDS)}
#: A tape entry is a 32-bit ticket ``k``, the uniform draw ``k * TICK`` in [0, 1).
TICK: Final = 2.0**-32


def draw_tape(rng: np.random.Generator, shape: tuple[int, ...]) -> np.ndarray:
    """(*shape, N_TAPE) uint32 tickets from the generator's raw bits (5x faster than floats)."""
    n = int(np.prod(shape)) * N_TAPE
    raw = rng.bit_generator.random_raw((n + 1) // 2)
    return raw.view(np.uint32)[:n].reshape(*shape, N_TAPE)


def tape_from_uniforms(u: np.ndarray) -> np.ndarray:
    """The tape of given uniforms in [0, 1) (..., N_TAPE), e.g. to script a scenario."""
    return np.floor(np.asarray(u, np.float64) / TICK).astype(np.uint32)


#: Modes of a vehicle.
MODE_DRIVE: Final = 0
MODE_PULL_OVER: Final = 1
MODE_PARK: Final = 2
#: ``next`` values: not decided yet / the lane leaves the map.
UNDECIDED: Final = -1
EXIT: Final = -2


@dataclass
class SimState:
    """State of V vehicle slots in each of B worlds; every field is a (B, V) array.

    Attributes:
        active: vehicle exists and is on the map.
        lane: current lane (global lane-table index).
        s: arc length along the lane, metres (vehicle centre).
        d: lateral offset from the centerline, metres, + left.
        d_target: lateral offset the vehicle steers to.
        d_dot: lateral speed of the last step, m/s.
        v: speed, m/s.
        next: chosen next lane, or UNDECIDED / EXIT.
        granted: allowed to enter the junction ahead.
        stopped: has come to a stop at the stop line ahead (stop-controlled junctions).
        mode: MODE_DRIVE / MODE_PULL_OVER / MODE_PARK.
        stop_dist: distance to the pull-over stop point, metres (inf when none).
        v0: current desired speed, m/s.
        v0_base: the driver's usual desired speed, m/s.
        headway: IDM time headway T, s.
        a_max: IDM maximum acceleration, m/s^2.
        b_comf: IDM comfortable deceleration, m/s^2.
        s0: IDM jam distance, metres.
        veh_len: vehicle length, metres.
        lc_rate: spontaneous lane changes per second.
        off_rate: pull-over / parking events per second.
    """

    active: np.ndarray
    lane: np.ndarray
    s: np.ndarray
    d: np.ndarray
    d_target: np.ndarray
    d_dot: np.ndarray
    v: np.ndarray
    next: np.ndarray
    granted: np.ndarray
    stopped: np.ndarray
    mode: np.ndarray
    stop_dist: np.ndarray
    v0: np.ndarray
    v0_base: np.ndarray
    headway: np.ndarray
    a_max: np.ndarray
    b_comf: np.ndarray
    s0: np.ndarray
    veh_len: np.ndarray
    lc_rate: np.ndarray
    off_rate: np.ndarray

    @property
    def shape(self) -> tuple[int, int]:
        b, v = self.lane.shape
        return b, v

    def copy(self) -> SimState:
        return SimState(**{f.name: getattr(self, f.name).copy() for f in fields(self)})

    def repeat(self, r: int) -> SimState:
        """(1, V) state -> (r, V): r identical worlds (oracle rollouts)."""
        if self.shape[0] != 1:
            raise ValueError(f"SimState.repeat expects one world, got {self.shape[0]}")
        return SimState(
            **{f.name: np.repeat(getattr(self, f.name), r, axis=0) for f in fields(self)}
        )

    def take(self, worlds: np.ndarray) -> SimState:
        """The sub-batch of the given world indices."""
        return SimState(**{f.name: getattr(self, f.name)[worlds] for f in fields(self)})

    @staticmethod
    def stack(states: list[SimState]) -> SimState:
        """Concatenate worlds (all with the same V)."""
        names = [f.name for f in fields(SimState)]
        return SimState(**{n: np.concatenate([getattr(s, n) for s in states]) for n in names})

    @staticmethod
    def empty(b: int, v: int) -> SimState:
        """All slots inactive (parked on lane 0, harmless defaults)."""
        z = np.zeros((b, v))
        i = np.zeros((b, v), np.int64)
        f = np.zeros((b, v), bool)
        one = np.ones((b, v))
        return SimState(
            active=f.copy(), lane=i.copy(), s=z.copy(), d=z.copy(), d_target=z.copy(),
            d_dot=z.copy(), v=z.copy(), next=i - 1, granted=f.copy(), stopped=f.copy(),
            mode=np.zeros((b, v), np.int8), stop_dist=np.full((b, v), np.inf), v0=one * 10,
            v0_base=one * 10, headway=one * 1.5, a_max=one * 1.5, b_comf=one * 2.0,
            s0=one * 2.0, veh_len=one * 4.6, lc_rate=z.copy(), off_rate=z.copy(),
        )  # fmt: skip

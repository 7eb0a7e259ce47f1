"""One 10 Hz simulator step for B worlds at once, compiled with numba.

Longitudinal control is the Intelligent Driver Model (Treiber et al. 2000):
``a = a_max [1 - (v / v0)^4 - (s*(v, dv) / gap)^2]`` with
``s* = s0 + max(0, v T + v dv / (2 sqrt(a_max b)))``, taking the most restrictive of the
leader, a stop line the vehicle must hold at and its own pull-over stop point, and never
faster than the curve speed of the current lane or than what lets it slow to the next lane's
curve speed in time. Route choice happens when a vehicle gets within
:data:`~home_lab.synth.interactions.DECISION_M` of its lane's end (never earlier, so the
history does not reveal it), lane changes are spontaneous or triggered by a slow leader and
need acceptable gaps, drivers choose and change their speed (a desired speed of 55-135% of
their usual one, through curves too, re-chosen at :data:`SPEED_CHANGE_RATE`), a driver stopped
at a stop line goes at a random moment once free (:data:`GO_RATE`), and a few drivers pull
over onto the shoulder or park beside the road. All randomness comes from the tape row ``u`` (32-bit
tickets, see :func:`~home_lab.synth.state.draw_tape`).

A step, for each world in turn (worlds never see each other, so a world's evolution depends
only on its own state and tape, whatever else shares the batch):

1. route decisions of vehicles that reached their decision point (:func:`decide`);
2. leaders (:func:`leaders`): each vehicle is entered on the lanes it blocks, at a coordinate
   along that lane: its own lane at ``s`` (unless on the shoulder); the neighbour lane at ``s``
   while half-way through a lane change; the lane it merges into at ``-rem`` while within
   :data:`MERGE_ZONE_M` of it (zipper order); the sibling branches of a fork while within
   :data:`FORK_ZONE_M` of its start; the shoulder of its lane (a virtual lane ``lane + L``)
   while pulling over or parked. A vehicle looks for the nearest entry ahead on its own lane,
   on its next lane (all successors before its decision), on the lane after that, and (when
   off-lane) along the shoulders;
3. junction grants: a vehicle near its stop line may enter when none of the connectors it may
   take conflicts (:attr:`~home_lab.synth.lane_table.LaneTable.conflict_s`) with one held by a
   vehicle of another approach that has not yet cleared it; ties between new requests go to
   the one nearest its line; at stop-controlled junctions it must first (nearly) stop, and
   then goes at the rate :data:`GO_RATE`;
4. IDM acceleration; desired-speed changes and pull-over / parking starts;
5. at most one lane change per world, when the gaps on the target lane chain are acceptable;
6. lateral and longitudinal integration, and moving onto the next lane past a lane's end.

:func:`home_lab.synth.interactions.leaders_pairwise` computes step 2 with numpy by comparing
every pair of vehicles and serves as its reference in tests.

The kernels take the state as a :data:`KernelState` (the arrays of
:class:`~home_lab.synth.state.SimState`) and the lane arrays as a :data:`KernelTable`;
:func:`run`, :func:`step`, :func:`decide` and :func:`leaders` are the numpy-facing entry
points.

Modules, one per step: ``routes`` (1), ``leaders`` (2), ``junctions`` (3), ``driving`` (4),
``lane_change`` (5), ``motion`` (6); ``step`` runs them in order and holds the entry points;
``constants`` (DT and the driving limits); ``jit`` (how the kernels are compiled and their
cache kept fresh across these files).
"""

from __future__ import annotations

from pathlib import Path

from home_lab.synth import interactions as _interactions
from home_lab.synth import roads as _roads
from home_lab.synth import state as _state
from home_lab.synth.traffic.constants import (
    DT,
    GO_RATE,
    LAT_ACCEL,
    MAX_DECEL,
    PARK_D_M,
    PULL_DECEL,
    PULL_OVER_D_M,
    SPEED_CHANGE_RATE,
    SPEED_HIGH,
    SPEED_LOW,
)
from home_lab.synth.traffic.jit import KERNELS, stamp_caches
from home_lab.synth.traffic.step import (
    RECORDED,
    KernelState,
    KernelTable,
    decide,
    kernel_table,
    leaders,
    poses,
    run,
    step,
    track_poses,
    warm_up,
)

#: Files the compiled kernels depend on: this package, and the modules whose constants they
#: freeze in when they compile.
KERNEL_SOURCES: tuple[Path, ...] = (
    *sorted(Path(__file__).parent.glob("*.py")),
    *(Path(m.__file__ or "") for m in (_interactions, _roads, _state)),
)
stamp_caches(KERNELS, KERNEL_SOURCES)

__all__ = [
    "DT",
    "GO_RATE",
    "KERNEL_SOURCES",
    "LAT_ACCEL",
    "MAX_DECEL",
    "PARK_D_M",
    "PULL_DECEL",
    "PULL_OVER_D_M",
    "RECORDED",
    "SPEED_CHANGE_RATE",
    "SPEED_HIGH",
    "SPEED_LOW",
    "KernelState",
    "KernelTable",
    "decide",
    "kernel_table",
    "leaders",
    "poses",
    "run",
    "step",
    "track_poses",
    "warm_up",
]

"""5 s sequences: simulate batches of worlds, pick the AV and the target, write CSVs.

A world is spawned around a random point, warmed up for :data:`WARMUP_STEPS` (3 s) so that
car following settles, then recorded for 50 steps at 10 Hz (20 observed + 30 future). Most
worlds are centred on a fork (see :mod:`home_lab.synth.spawn`). The AV is a moving
vehicle near the world centre; other tracks are written only while within
:data:`SENSOR_RANGE_M` of the AV, so they enter and leave like real ones. The target (AGENT) is
chosen as in Argoverse: a moving vehicle observed over the whole window, preferring ones with a
route decision within reach at the last observed step and free to go on to it (not held at a
junction): an "interesting" one. A world whose target is not is discarded with probability
:data:`REJECT_PLAIN` (in its first attempts).
The preference looks only at the state at the last observed step, never at what the future
then draws.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Final

import numpy as np

from home_lab.io import write_text
from home_lab.synth.spawn import spawn_world
from home_lab.synth.state import MODE_DRIVE, SimState, draw_tape
from home_lab.synth.traffic import run, track_poses
from home_lab.synth.world import GRID_CITY_SHARE, SynthWorld, sequence_id, sequence_rng
from home_lab.types import AV1_FUTURE_STEPS, AV1_HISTORY_STEPS

WARMUP_STEPS: Final = 30
NUM_STEPS: Final = AV1_HISTORY_STEPS + AV1_FUTURE_STEPS
SENSOR_RANGE_M: Final = 70.0
MAX_VEHICLES: Final = 24
OBS_NOISE_M: Final = 0.02
MAX_ATTEMPTS: Final = 64
#: Probability of discarding a world whose target has no route decision within reach that it
#: is free to go on to (judged from the state at the last observed step, not from the future).
REJECT_PLAIN: Final = 0.9
#: Attempts that may be discarded that way (later ones only need a valid target).
REJECT_ATTEMPTS: Final = 12
AV_TRACK_ID: Final = "00000000-0000-0000-0000-000000000000"


@dataclass
class SequenceRecord:
    """One generated sequence (city metres).

    Attributes:
        split: split name; index: 0-based index in the split; seq_id: CSV stem.
        city: city index in the world; city_name: its name.
        slots: (N,) simulator slots of the written tracks, AV first, target second.
        positions: (N, 50, 2) observed positions (with observation noise).
        visible: (N, 50) bool, rows written.
        clean: (N, 50, 2) noise-free positions; headings: (N, 50) radians.
        speeds: (N, 50) m/s.
        snapshot: (1, V) simulator state at the last observed step (oracle start).
        target_off_lane: the target pulled over or parked at some point of the window.
        attempt: how many worlds were discarded before this one.
    """

    split: str
    index: int
    seq_id: str
    city: int
    city_name: str
    slots: np.ndarray
    positions: np.ndarray
    visible: np.ndarray
    clean: np.ndarray
    headings: np.ndarray
    speeds: np.ndarray
    snapshot: SimState
    target_off_lane: bool
    attempt: int

    @property
    def target_future(self) -> np.ndarray:
        """(30, 2) noise-free target future, city metres."""
        return self.clean[1, AV1_HISTORY_STEPS:]


def _run(world: SynthWorld, st: SimState, tape: np.ndarray) -> dict[str, np.ndarray]:
    """Warm up and record ``st`` (B, V); returns (B, 50, V, ...) tracks and the t19 snapshot."""
    tab, w, t19 = world.table, WARMUP_STEPS, AV1_HISTORY_STEPS - 1
    run(st, tab, tape[:w])
    observed = run(st, tab, tape[w : w + t19])  # t = 0 .. 19
    snap = st.copy()
    future = run(st, tab, tape[w + t19 : w + NUM_STEPS - 1])  # t = 19 .. 49
    out = {k: np.concatenate([observed[k], future[k][1:]]).swapaxes(0, 1) for k in observed}
    out["xy"], out["heading"] = track_poses(
        tab, out["lane"], out["s"], out["d"], out["d_dot"], out["v"]
    )
    return {**out, "snapshot": snap}  # type: ignore[dict-item]


def _pick(
    world: SynthWorld,
    rec: dict,
    w: int,
    centre: np.ndarray,
    rng: np.random.Generator,
    reject_plain: float,
) -> tuple[int, int, np.ndarray] | None:
    """AV slot, target slot and (50, V) visibility of world ``w``; None if no valid target.

    Both are chosen from the state at the last observed step and the observation window's
    visibility only, never from the random choices the future draws. Interesting vehicles
    (a route decision ahead within reach that they are free to go on to) are kept for the
    target: the AV is the moving
    vehicle nearest the world centre among the others when there are any. A world whose
    target has no decision ahead that it is free to go on to is discarded with probability
    ``reject_plain``.
    """
    active = rec["active"][w] > 0
    xy = rec["xy"][w]
    snap: SimState = rec["snapshot"]
    tab = world.table
    t19 = AV1_HISTORY_STEPS - 1
    lane, s, v = snap.lane[w], snap.s[w], snap.v[w]
    to_fork = tab.fork_ahead_m[lane] - s
    soon = (to_fork < 2.0 * v + 5.0) & (snap.next[w] < 0) & (v > 3.0)  # decides in the future
    free = snap.granted[w] | (tab.end_junction[lane] < 0)  # not held at a junction now
    fork = to_fork < 3.0 * v + 15.0
    interesting = soon & free
    score = 1.0 + 3.0 * interesting + 1.0 * soon + 1.0 * fork + 0.5 * rng.random(len(v))
    moving = np.linalg.norm(xy[-1] - xy[0], axis=-1) > 4.0
    av_ok = active.all(axis=0) & moving
    if not av_ok.any():
        return None
    d0 = np.linalg.norm(xy[0] - centre, axis=-1)
    plain = av_ok & ~fork
    av = int(np.argmin(np.where(plain if plain.any() else av_ok, d0, np.inf)))
    dist_av = np.linalg.norm(xy - xy[:, av : av + 1], axis=-1)
    visible = active & (dist_av <= SENSOR_RANGE_M)
    ok = visible.all(axis=0) & moving & (rec["v"][w, t19] > 1.0)
    ok[av] = False
    if not ok.any():
        return None
    target = int(np.argmax(np.where(ok, score, -np.inf)))
    if not interesting[target] and rng.random() < reject_plain:
        return None  # keep more worlds whose target decides its route within the window
    return av, target, visible


def simulate_batch(world: SynthWorld, split: str, indices: list[int]) -> list[SequenceRecord]:
    """Generate sequences ``indices`` of ``split`` (each from its own seed; order-free).

    Sequence ``i`` is the first of its attempts 0, 1, ... (each a world from its own seed)
    that yields a valid target. Every round simulates the next attempt of each sequence still
    pending as one batch, so the result is the same as trying them one after the other.
    """
    done: dict[int, SequenceRecord] = {}
    for attempt in range(MAX_ATTEMPTS):
        jobs = [(i, attempt) for i in indices if i not in done]
        if not jobs:
            break
        found = _try_worlds(world, split, jobs)
        done.update({i: rec for (i, _), rec in found.items()})
    missing = [i for i in indices if i not in done]
    if missing:
        raise RuntimeError(f"no valid target after {MAX_ATTEMPTS} worlds for {split} {missing}")
    return [done[i] for i in indices]


def _try_worlds(
    world: SynthWorld, split: str, jobs: list[tuple[int, int]]
) -> dict[tuple[int, int], SequenceRecord]:
    """Simulate the worlds of (sequence, attempt) ``jobs`` as one batch; the valid ones."""
    rngs = [sequence_rng(world.seed, split, i, a) for i, a in jobs]
    cities = [0 if r.random() < GRID_CITY_SHARE else 1 for r in rngs]
    spawned = [
        spawn_world(world.table, c, r, MAX_VEHICLES) for c, r in zip(cities, rngs, strict=True)
    ]
    st = SimState.stack([s for s, _ in spawned])
    steps = WARMUP_STEPS + NUM_STEPS
    tape = np.stack([draw_tape(r, (steps, MAX_VEHICLES)) for r in rngs], axis=1)
    rec = _run(world, st, tape)
    found = {}
    for w, (i, a) in enumerate(jobs):
        reject = REJECT_PLAIN if a < REJECT_ATTEMPTS else 0.0
        pick = _pick(world, rec, w, spawned[w][1], rngs[w], reject)
        if pick is not None:
            found[(i, a)] = _record(world, split, i, cities[w], rec, w, pick, rngs[w], a)
    return found


def _record(
    world: SynthWorld,
    split: str,
    index: int,
    city: int,
    rec: dict,
    w: int,
    pick: tuple[int, int, np.ndarray],
    rng: np.random.Generator,
    attempt: int,
) -> SequenceRecord:
    av, target, visible = pick
    others = [j for j in np.flatnonzero(visible.any(axis=0)) if j not in (av, target)]
    slots = np.array([av, target] + others, np.int64)
    clean = rec["xy"][w][:, slots].transpose(1, 0, 2)
    noise = rng.normal(0.0, OBS_NOISE_M, clean.shape)
    return SequenceRecord(
        split=split, index=index, seq_id=sequence_id(split, index), city=city,
        city_name=world.city_names[city], slots=slots, positions=clean + noise,
        visible=visible[:, slots].T, clean=clean,
        headings=rec["heading"][w][:, slots].T, speeds=rec["v"][w][:, slots].T,
        snapshot=rec["snapshot"].take(np.array([w])),
        target_off_lane=bool((rec["mode"][w][:, target] != MODE_DRIVE).any()), attempt=attempt,
    )  # fmt: skip


def track_id(slot: int) -> str:
    """Track id of a simulator slot (the AV keeps the all-zero id, as in Argoverse 1)."""
    return f"00000000-0000-0000-0000-{slot + 1:012d}"


def csv_text(rec: SequenceRecord, num_steps: int = NUM_STEPS) -> str:
    """The Argoverse 1 CSV of a sequence, first ``num_steps`` steps (20 for the test split)."""
    t0 = 315_969_000.0 + 10.0 * int(rec.seq_id)
    ids = [AV_TRACK_ID, track_id(int(rec.slots[1]))] + [track_id(int(s)) for s in rec.slots[2:]]
    types = ["AV", "AGENT"] + ["OTHERS"] * (len(rec.slots) - 2)
    lines = ["TIMESTAMP,TRACK_ID,OBJECT_TYPE,X,Y,CITY_NAME"]
    city = rec.city_name
    prefix = [f",{ids[n]},{types[n]}," for n in range(len(ids))]
    xy = rec.positions.tolist()  # (N, T, 2) as Python floats: fast formatting
    vis = rec.visible[:, :num_steps].T.tolist()  # (T, N)
    for t in range(num_steps):
        ts = f"{t0 + 0.1 * t:.1f}"
        row = vis[t]
        lines.extend(
            f"{ts}{prefix[n]}{xy[n][t][0]:.4f},{xy[n][t][1]:.4f},{city}"
            for n in range(len(row))
            if row[n]
        )
    return "\n".join(lines) + "\n"


def write_csv(rec: SequenceRecord, folder: Path, num_steps: int = NUM_STEPS) -> Path:
    """Write ``<folder>/<seq_id>.csv`` atomically (:func:`home_lab.io.write_text`)."""
    path = folder / f"{rec.seq_id}.csv"
    write_text(path, csv_text(rec, num_steps))
    return path

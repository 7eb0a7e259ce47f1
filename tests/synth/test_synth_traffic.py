"""Simulator physics: no overlaps, plausible accelerations and yaw rates, IDM, route choice."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from home_lab.synth.interactions import DECISION_M
from home_lab.synth.spawn import spawn_world
from home_lab.synth.state import N_TAPE, SimState, draw_tape, tape_from_uniforms
from home_lab.synth.traffic import DT, poses, step
from home_lab.synth.world import SynthWorld

WIDTH_M = 1.8  # a car is ~1.8-1.9 m wide; boxes are checked at this width


def _simulate(world: SynthWorld, n_worlds: int, steps: int, seed: int) -> dict[str, np.ndarray]:
    rng = np.random.default_rng(seed)
    st = SimState.stack([spawn_world(world.table, i % 2, rng, 24)[0] for i in range(n_worlds)])
    keys = ("xy", "heading", "v", "active", "mode", "lane")
    out: dict[str, list[np.ndarray]] = {k: [] for k in keys}
    for _ in range(steps):
        xy, heading = poses(st, world.table)
        vals = (xy, heading, st.v, st.active, st.mode, st.lane)
        for k, val in zip(keys, vals, strict=True):
            out[k].append(np.array(val, copy=True))
        step(st, world.table, draw_tape(rng, st.shape))
    res = {k: np.stack(v, axis=1) for k, v in out.items()}  # (B, T, V, ...)
    res["veh_len"] = st.veh_len
    return res


@pytest.fixture(scope="module")
def traffic(world: SynthWorld) -> dict[str, np.ndarray]:
    res = _simulate(world, n_worlds=96, steps=130, seed=7)
    return {k: (v[:, 30:] if v.ndim >= 3 else v) for k, v in res.items()}  # skip the warm-up


def _corners(xy: np.ndarray, heading: np.ndarray, length: float) -> np.ndarray:
    c, s = np.cos(heading), np.sin(heading)
    u, n = np.array([c, s]), np.array([-s, c])
    half = [u * length / 2, n * WIDTH_M / 2]
    signs = ((1, 1), (1, -1), (-1, -1), (-1, 1))  # polygon order
    return np.array([xy + a * half[0] + b * half[1] for a, b in signs])


def _boxes_overlap(p: np.ndarray, q: np.ndarray) -> bool:
    """Separating-axis test for two rectangles given as (4, 2) corners."""
    for poly in (p, q):
        for k in range(4):
            edge = poly[(k + 1) % 4] - poly[k]
            axis = np.array([-edge[1], edge[0]])
            a, b = p @ axis, q @ axis
            if a.max() < b.min() or b.max() < a.min():
                return False
    return True


def test_no_two_vehicles_overlap(traffic: dict[str, np.ndarray]) -> None:
    xy, heading, active = traffic["xy"], traffic["heading"], traffic["active"]
    checked = 0
    for b, t in zip(*np.nonzero(active.sum(-1) > 1), strict=True):
        idx = np.flatnonzero(active[b, t])
        p = xy[b, t, idx]
        d = np.linalg.norm(p[:, None] - p[None], axis=-1)
        for i, j in zip(*np.nonzero(np.triu(d < 6.0, 1)), strict=True):
            vi, vj = idx[i], idx[j]
            ci = _corners(p[i], heading[b, t, vi], traffic["veh_len"][b, vi])
            cj = _corners(p[j], heading[b, t, vj], traffic["veh_len"][b, vj])
            assert not _boxes_overlap(ci, cj), (b, t, vi, vj)
            checked += 1
    assert checked > 100  # vehicles do come close (queues, adjacent lanes)


def test_accelerations_and_yaw_rates_are_plausible(traffic: dict[str, np.ndarray]) -> None:
    v, active = traffic["v"], traffic["active"]
    both = active[:, 1:] & active[:, :-1]
    acc = np.diff(v, axis=1) / DT
    assert acc[both].min() >= -8.0 - 1e-9 and acc[both].max() <= 2.2 + 1e-9
    # yaw rate of the motion direction (what a reader of the tracks sees), over 0.2 s steps
    xy = traffic["xy"]
    d = xy[:, 2:] - xy[:, :-2]
    course = np.unwrap(np.arctan2(d[..., 1], d[..., 0]), axis=1)
    yaw = (course[:, 2:] - course[:, :-2]) / (2 * DT)
    moving = active[:, 4:] & active[:, :-4] & (v[:, 2:-2] > 3.0)
    assert np.percentile(np.abs(yaw[moving]), 99.9) < 1.0 and np.abs(yaw[moving]).max() < 1.5
    assert 5.0 < v[active].mean() < 15.0  # m/s, urban-to-highway traffic
    step_m = np.linalg.norm(np.diff(xy, axis=1), axis=-1)  # (B, T - 1, V)
    mean_v = (v[:, 1:] + v[:, :-1]) / 2
    along = both & (v[:, 1:] > 3.0)
    # positions move by the integrated speed (lateral motion, polyline corners and offsets
    # from the centerline on curves aside)
    np.testing.assert_allclose(step_m[along] / DT, mean_v[along], rtol=0.12, atol=0.3)


def _lone_vehicle(world: SynthWorld, lane: int, s: float, v: float) -> SimState:
    st = SimState.empty(1, 2)
    st.active[0, 0], st.lane[0, 0], st.s[0, 0], st.v[0, 0] = True, lane, s, v
    st.v0[0, 0] = st.v0_base[0, 0] = 12.0
    return st


def _straight_lane(world: SynthWorld) -> int:
    tab = world.table
    ok = (tab.fork_ahead_m > 150) & (tab.length > 40) & (tab.v_curve >= 40) & (tab.left < 0)
    ok &= (tab.right < 0) & ~tab.highway & (tab.inside_junction < 0)
    return int(np.flatnonzero(ok)[0])


def test_idm_free_road_and_stopped_leader(world: SynthWorld) -> None:
    """IDM against the formula: free acceleration, then braking behind a standing car."""
    tab = world.table
    lane = _straight_lane(world)
    st = _lone_vehicle(world, lane, 2.0, 6.0)
    u = tape_from_uniforms(np.full((1, 2, N_TAPE), 0.999))  # no random events
    step(st, tab, u)
    a_free = 1.5 * (1 - (6.0 / 12.0) ** 4)  # a_max (1 - (v / v0)^4), defaults of SimState.empty
    np.testing.assert_allclose(st.v[0, 0], 6.0 + a_free * DT, rtol=1e-9)
    # a standing car 30 m ahead (bumper gap 30 - 4.6)
    st = _lone_vehicle(world, lane, 2.0, 8.0)
    st.active[0, 1], st.lane[0, 1], st.s[0, 1] = True, lane, 32.0
    st.v0[0, 1] = 1e-6  # the leader never moves
    v, gap = 8.0, 30.0 - 4.6
    s_star = 2.0 + v * 1.5 + v * v / (2 * np.sqrt(1.5 * 2.0))
    a = 1.5 * (1 - (v / 12.0) ** 4 - (s_star / gap) ** 2)
    step(st, tab, u)
    np.testing.assert_allclose(st.v[0, 0], v + a * DT, rtol=1e-9)
    for _ in range(200):
        step(st, tab, u)
    assert st.v[0, 0] < 0.2 and 1.0 < st.s[0, 1] - st.s[0, 0] - 4.6 < 2.5  # stops ~ s0 behind


def test_route_chosen_at_the_fork_with_the_table_weights(world: SynthWorld) -> None:
    """Route choice happens only within DECISION_M of a fork, with the lane-table weights."""
    tab = world.table
    fork = np.flatnonzero((tab.n_succ == 3) & (tab.end_junction >= 0)
                          & ~tab.junction_control[tab.end_junction])[0]  # fmt: skip
    r = 600
    st = _lone_vehicle(world, int(fork), tab.length[fork] - 25.0, 6.0).repeat(1)
    st = SimState.stack([st] * r)
    rng = np.random.default_rng(0)
    decided_early = False
    for _ in range(40):
        rem = tab.length[st.lane[:, 0]] - st.s[:, 0]
        on_fork = st.lane[:, 0] == fork
        decided_early |= bool(((st.next[:, 0] >= 0) & on_fork & (rem > DECISION_M + 1.5)).any())
        step(st, tab, draw_tape(rng, (r, 2)))
    assert not decided_early
    taken = st.lane[:, 0]
    succ = tab.succ[fork]
    probs = np.diff(np.r_[0.0, tab.succ_cum_w[fork]])
    for lane, p in zip(succ, probs, strict=True):
        share = np.mean(taken == lane) + np.mean(np.isin(taken, tab.succ[lane]))
        assert abs(share - p) < 0.07, (lane, share, p)


def test_sorted_leaders_match_the_pairwise_reference(world: SynthWorld) -> None:
    """The compiled leader search agrees with comparing every pair of vehicles in numpy."""
    from home_lab.synth.interactions import leaders_pairwise
    from home_lab.synth.traffic import leaders

    rng = np.random.default_rng(3)
    st = SimState.stack([spawn_world(world.table, i % 2, rng, 24)[0] for i in range(32)])
    n = same = 0
    for _ in range(60):
        g1, _, _ = leaders(st, world.table)
        g2, _, _ = leaders_pairwise(st, world.table)
        a = st.active
        eq = (np.isclose(g1, g2, atol=1e-3) | (np.isinf(g1) & np.isinf(g2))) & a
        n, same = n + a.sum(), same + eq.sum()
        # where they differ, the sorted search found a nearer vehicle (e.g. merging two lanes on)
        assert (g1[a] <= g2[a] + 0.5).all()
        step(st, world.table, draw_tape(rng, st.shape))
    assert same / n > 0.95


def test_only_parking_vehicles_leave_the_drivable_area(
    world: SynthWorld, traffic: dict[str, np.ndarray]
) -> None:
    """Off-lane behaviour is deliberate: off the drivable area means parking, and it happens."""
    from home_lab.synth.state import MODE_PARK, MODE_PULL_OVER

    xy, active, mode = traffic["xy"], traffic["active"], traffic["mode"]
    city = (np.arange(xy.shape[0]) % 2)[:, None, None]  # worlds alternate the two cities
    on = np.zeros(active.shape, bool)
    for c in (0, 1):
        sel = np.broadcast_to(city == c, active.shape)
        on[sel] = world.on_drivable(c, xy[sel])
    off = active & ~on
    assert (mode[off] == MODE_PARK).all()
    assert off.any() and (active & (mode == MODE_PULL_OVER) & on).any()  # both kinds occur


def test_lane_changes_and_stops_at_controlled_junctions(
    world: SynthWorld, traffic: dict[str, np.ndarray]
) -> None:
    """Vehicles change lanes, and enter stop-controlled junctions only after (nearly) stopping."""
    tab = world.table
    lane, v, active = traffic["lane"], traffic["v"], traffic["active"]
    a, b = lane[:, :-1], lane[:, 1:]
    both = active[:, 1:] & active[:, :-1]
    changes = both & ((b == tab.left[a]) | (b == tab.right[a]))
    assert changes.sum() >= 3
    controlled = tab.junction_control[tab.end_junction[a]] & (tab.end_junction[a] >= 0)
    entries = np.argwhere(both & controlled & (tab.inside_junction[b] >= 0))
    assert len(entries) >= 3
    for w, t, k in entries:
        window = v[w, max(0, t - 60) : t + 1, k]  # the last 6 s on the approach
        if t >= 60 and active[w, t - 60, k]:  # approached within the recording
            assert window.min() < 1.0, (w, t, k)


def test_tape_tickets_are_uniform_and_reproducible() -> None:
    """Tape tickets scaled by TICK are U[0, 1) draws (KS test), the same for the same seed."""
    from scipy.stats import kstest

    from home_lab.synth.state import TICK

    tape = draw_tape(np.random.default_rng(11), (30, 64, 5))
    assert tape.shape == (30, 64, 5, N_TAPE) and tape.dtype == np.uint32
    u = tape.ravel() * TICK
    assert kstest(u, "uniform").pvalue > 1e-3
    for k in range(N_TAPE):  # every purpose gets its own uniform stream
        assert abs(tape[..., k].mean() * TICK - 0.5) < 0.02
    np.testing.assert_array_equal(tape, draw_tape(np.random.default_rng(11), (30, 64, 5)))
    scripted = np.array([0.0, 0.25, 0.999, 0.5])
    np.testing.assert_allclose(tape_from_uniforms(scripted) * TICK, scripted, atol=TICK)


def test_kernel_caches_are_stamped_with_every_kernel_file() -> None:
    """numba checks a cached kernel only against its own file, but the traffic kernels call
    each other across files and freeze in constants of other modules: each one's cache must
    carry a digest of all those files, so that an edit to any of them recompiles them all."""
    import inspect

    from home_lab.synth import traffic
    from home_lab.synth.traffic.jit import KERNELS, source_digest

    files = {str(p) for p in traffic.KERNEL_SOURCES}
    for module in ("interactions", "roads", "state", "traffic/leaders", "traffic/step"):
        assert any(f.endswith(f"synth/{module}.py") for f in files), module
    digest = source_digest(traffic.KERNEL_SOURCES)
    assert len(KERNELS) >= 15  # every kernel of the step (19 today)
    for k in KERNELS:
        assert inspect.getfile(k.py_func) in files
        assert k._cache._cache_file._source_stamp == digest, k.py_func.__name__


_IN_BOUNDS_SCRIPT = """
from home_lab.synth.oracle import rollouts
from home_lab.synth.sequences import simulate_batch
from home_lab.synth.world import build_world, reference_rng
w = build_world(0)
recs = simulate_batch(w, "val", list(range(12)))
for r in recs[:4]:
    rollouts(w.table, r.snapshot, int(r.slots[1]), reference_rng(0, "val", r.index), 32)
print("in bounds")
"""


@pytest.mark.slow
def test_kernels_stay_in_bounds(tmp_path: Path) -> None:
    """The compiled simulator, recompiled with numba's bounds checks, indexes no array out of
    range while spawning, simulating and rolling out worlds (an error there would otherwise
    corrupt memory silently)."""
    env = {**os.environ, "NUMBA_BOUNDSCHECK": "1", "NUMBA_CACHE_DIR": str(tmp_path)}
    res = subprocess.run([sys.executable, "-c", _IN_BOUNDS_SCRIPT], env=env,
                         capture_output=True, text=True, timeout=600)  # fmt: skip
    assert res.returncode == 0 and "in bounds" in res.stdout, res.stderr[-3000:]

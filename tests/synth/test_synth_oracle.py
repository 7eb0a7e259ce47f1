"""The oracle: re-simulated futures and their storage (its scoring: tests/evaluation)."""

from __future__ import annotations

from pathlib import Path

import h5py
import numpy as np
import pytest

from home_lab.evaluation.oracle_scoring import count_modes
from home_lab.synth.oracle import OracleWriter, load_oracle, redraw_hidden, rollouts
from home_lab.synth.state import SimState
from home_lab.synth.world import SynthWorld


def _points(tab: object, lane: int) -> np.ndarray:
    start, n = tab.start[lane], tab.n_points[lane]  # type: ignore[attr-defined]
    return tab.points[start : start + n]  # type: ignore[attr-defined]


def _lone(lane: int, s: float, v: float) -> SimState:
    """One vehicle (slot 0) with fixed driver parameters, no pulling over."""
    st = SimState.empty(1, 1)
    st.active[0, 0], st.lane[0, 0], st.s[0, 0], st.v[0, 0] = True, lane, s, v
    st.v0[0, 0] = st.v0_base[0, 0] = 10.0
    st.lc_rate[0, 0] = 0.05
    return st


def test_single_possible_future_is_one_mode(world: SynthWorld) -> None:
    tab = world.table
    ok = (tab.fork_ahead_m > 120) & (tab.length > 30) & (tab.left < 0) & (tab.right < 0)
    ok &= ~tab.highway & (tab.inside_junction < 0) & (tab.end_junction < 0)
    lane = int(np.flatnonzero(ok)[0])
    fut = rollouts(tab, _lone(lane, 1.0, 8.0), 0, np.random.default_rng(0), 128)
    assert fut.shape == (128, 30, 2)
    ends = fut[:, -1]
    assert count_modes(ends) == 1
    assert np.linalg.norm(ends - ends.mean(0), axis=1).max() < 8.0  # only speed choices
    assert np.ptp(np.linalg.norm(fut[:, 0] - fut[0, 0], axis=-1)) < 0.05  # 1st step: no choice


def test_observable_reference_redraws_only_what_is_hidden(world: SynthWorld) -> None:
    """Redrawing keeps what a forecaster sees and draws the rest from the spawn priors."""
    tab = world.table
    lane = int(np.flatnonzero(~tab.highway & (tab.inside_junction < 0))[0])
    st = _lone(lane, 5.0, 7.0).repeat(400)
    st.next[:] = int(tab.succ[lane, 0])
    st.granted[:] = True
    seen = {k: getattr(st, k).copy() for k in ("lane", "s", "d", "d_dot", "v", "mode", "stopped")}
    redraw_hidden(st, tab, np.random.default_rng(0))
    for k, v in seen.items():
        np.testing.assert_array_equal(getattr(st, k), v)
    assert (st.next == -1).all() and not st.granted.any()
    # the city prior of spawn.driver_params: v0_base ~ U(8, 15), headway ~ U(1, 2)
    assert st.v0_base.min() >= 8.0 and st.v0_base.max() <= 15.0
    assert abs(st.v0_base.mean() - 11.5) < 0.4 and abs(st.headway.mean() - 1.5) < 0.06
    ratio = st.v0 / st.v0_base  # the current speed choice, U(SPEED_LOW, SPEED_HIGH)
    assert ratio.min() >= 0.55 and ratio.max() <= 1.35 and abs(ratio.mean() - 0.95) < 0.03


def test_three_exit_junction_gives_three_modes(world: SynthWorld) -> None:
    tab = world.table
    approach = (tab.n_succ == 3) & (tab.end_junction >= 0) & (tab.left < 0) & (tab.right < 0)
    approach &= ~tab.junction_control[tab.end_junction]
    lane = int(np.flatnonzero(approach)[0])
    st = _lone(lane, tab.length[lane] - 6.0, 6.0)
    # over 5 s: within 3 s the drivers' speed choices spread each exit's endpoints along its
    # path enough to chain the three exits by single linkage; 2 s later they are apart
    fut = rollouts(tab, st, 0, np.random.default_rng(1), 256, num_steps=50)
    ends = fut[:, -1]
    assert count_modes(ends) == 3
    # the three modes are the three exits, taken with the route-choice weights
    exits = [np.concatenate([_points(tab, int(c)), _points(tab, int(tab.succ[c, 0]))])
             for c in tab.succ[lane]]  # fmt: skip
    taken = np.array(
        [np.argmin([np.linalg.norm(x - e, axis=1).min() for x in exits]) for e in ends]
    )
    share = np.bincount(taken, minlength=3) / len(taken)
    np.testing.assert_allclose(share, np.diff(np.r_[0.0, tab.succ_cum_w[lane]]), atol=0.08)


def test_oracle_file_roundtrip(tmp_path: Path) -> None:
    rng = np.random.default_rng(0)
    fut = {"1": rng.normal(0, 20, (16, 30, 2)) + [3000.0, -200.0],
           "2": rng.normal(0, 20, (8, 30, 2)) + [10.0, 5.0]}  # fmt: skip
    w = OracleWriter(tmp_path / "oracle.h5", world_seed=0)
    for k, v in fut.items():
        w.add(k, "SYN", v[0, 0], v)
        assert not (tmp_path / "oracle.h5").exists()  # only the temporary file so far
    w.close()
    assert not [p for p in tmp_path.iterdir() if p.name != "oracle.h5"]  # no temporary left
    got = load_oracle(tmp_path / "oracle.h5")
    assert got.keys() == fut.keys()
    for k in fut:
        assert got[k].shape == fut[k].shape
        np.testing.assert_allclose(got[k], fut[k], atol=0.05)  # float16 offsets (< 64 m)
    with h5py.File(tmp_path / "bad.h5", "w") as f:
        f.attrs["format"] = "other"
    with pytest.raises(ValueError, match="bad.h5.*format"):
        load_oracle(tmp_path / "bad.h5")
    with pytest.raises(FileNotFoundError, match="missing.h5"):
        load_oracle(tmp_path / "missing.h5")

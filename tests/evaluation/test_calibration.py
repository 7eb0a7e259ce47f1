"""Power calibration of the mode probabilities and quantile reliability bins, against numpy
references (a grid search of the same objective, the re-normalised probabilities)."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import torch

from home_lab.evaluation.calibration import reliability, reliability_figure
from home_lab.evaluation.calibration_map import (
    FIT_MIN_PROB,
    PowerCalibration,
    apply_miss_power,
    apply_power,
    fit_miss_power,
    fit_power,
    load_calibration_fit,
    miss_nll,
)


def softmax(z: np.ndarray) -> np.ndarray:
    e = np.exp(z - z.max(axis=1, keepdims=True))
    return e / e.sum(axis=1, keepdims=True)


def numpy_nll(prob: np.ndarray, best: np.ndarray, a: float) -> float:
    """-log of p_best^a / sum_j p_j^a, written out independently."""
    p = np.maximum(prob, FIT_MIN_PROB) ** a
    return float(np.mean(-np.log(p[np.arange(len(p)), best] / p.sum(axis=1))))


def synthetic(n: int, true_power: float, seed: int) -> tuple[np.ndarray, np.ndarray]:
    """Reported probabilities softmax(z); the best mode drawn from softmax(true_power * z)."""
    rng = np.random.default_rng(seed)
    z = rng.normal(0.0, 1.0, (n, 6))
    truth = softmax(true_power * z)
    best = (rng.uniform(size=(n, 1)) > truth.cumsum(axis=1)).sum(axis=1)
    return softmax(z), np.minimum(best, 5)


@pytest.mark.parametrize("true_power", [0.5, 2.0], ids=["underconfident", "overconfident"])
def test_fit_power_recovers_the_true_temperature(true_power: float) -> None:
    prob, best = synthetic(20000, true_power, seed=1)
    fit = fit_power(prob, best)
    grid = np.linspace(0.05, 5.0, 991)  # step 0.005
    ref = grid[int(np.argmin([numpy_nll(prob, best, a) for a in grid]))]
    assert fit["power"] == pytest.approx(ref, abs=0.01)  # the same objective's minimum
    assert fit["power"] == pytest.approx(true_power, rel=0.1)  # sampling noise of N = 20000
    assert fit["objective"] == pytest.approx(numpy_nll(prob, best, fit["power"]), rel=1e-9)
    assert fit["objective"] < fit["objective_raw"] and fit["n"] == 20000


def test_fit_power_keeps_calibrated_probabilities() -> None:
    prob, best = synthetic(20000, 1.0, seed=2)
    assert fit_power(prob, best)["power"] == pytest.approx(1.0, abs=0.08)


def test_fit_power_rejects_bad_shapes() -> None:
    with pytest.raises(ValueError, match="K >= 2"):
        fit_power(np.ones((3, 1)), np.zeros(3, int))
    with pytest.raises(ValueError, match="best indices"):
        fit_power(np.full((3, 6), 1 / 6), np.array([0, 1, 6]))


def test_apply_power_is_the_renormalised_power() -> None:
    rng = np.random.default_rng(3)
    p = rng.uniform(0, 1, (50, 6))
    p[0] = 0.0
    p[1, :3] = 0.0
    q = apply_power(torch.from_numpy(p), 1.7).numpy()
    ref = p**1.7 / np.maximum((p**1.7).sum(axis=1, keepdims=True), 1e-300)
    np.testing.assert_allclose(q, ref, rtol=1e-12, atol=1e-15)
    assert (q[0] == 0).all() and (q[1, :3] == 0).all()
    order = np.argsort(-p[2:], axis=1, kind="stable")
    assert (np.argsort(-q[2:], axis=1, kind="stable") == order).all()  # the order is kept


def recorded(power: float, seed: int = 4) -> tuple[PowerCalibration, dict[str, np.ndarray]]:
    """A PowerCalibration fed two batches of random forecasts, and those forecasts."""
    rng = np.random.default_rng(seed)
    traj = rng.normal(0, 3, (40, 6, 5, 2))
    fut = rng.normal(0, 3, (40, 5, 2))
    prob = rng.dirichlet(np.ones(6) * 0.5, 40)
    prob[3] = 0.0  # an all-zero row: scored as uniform
    pc = PowerCalibration(6, {"mr": {"power": power}}, "val_run")
    for s in (slice(0, 25), slice(25, 40)):
        pc.add("mr", torch.from_numpy(traj[s]), torch.from_numpy(prob[s]), torch.from_numpy(fut[s]))
    return pc, {"traj": traj, "fut": fut, "prob": prob}


def numpy_prob_metrics(d: dict[str, np.ndarray], a: float) -> dict[str, float]:
    """brier-minFDE_6, p-minFDE_6, p-minADE_6 from p^a renormalised (K = k = 6)."""
    rows: dict[str, list[float]] = {"brier_minFDE_6": [], "p_minFDE_6": [], "p_minADE_6": []}
    for traj, fut, p in zip(d["traj"], d["fut"], d["prob"], strict=True):
        q = p**a / (p**a).sum() if p.sum() > 0 else np.full(6, 1 / 6)
        fde = np.linalg.norm(traj[:, -1] - fut[-1], axis=-1)
        j = int(np.argmin(fde))
        ade = np.linalg.norm(traj[j] - fut, axis=-1).mean()
        pen = min(-np.log(q[j]), -np.log(0.05))
        rows["brier_minFDE_6"].append(fde[j] + (1 - q[j]) ** 2)
        rows["p_minFDE_6"].append(fde[j] + pen)
        rows["p_minADE_6"].append(ade + pen)
    return {k: float(np.mean(v)) for k, v in rows.items()}


@pytest.mark.parametrize("power", [1.0, 0.4, 2.5], ids=["identity", "flatter", "sharper"])
def test_calibrated_metrics_match_numpy(power: float) -> None:
    pc, d = recorded(power)
    got = pc.calibrated()["mr"]
    assert got["power"] == power
    ref = numpy_prob_metrics(d, power)
    for key, value in ref.items():
        assert got[key] == pytest.approx(value, rel=1e-10), key
    if power == 1.0:  # the identity map leaves the raw metrics unchanged
        raw = numpy_prob_metrics(d, 1.0)
        assert all(got[k] == pytest.approx(v, rel=1e-12) for k, v in raw.items())
    fit = pc.fit()["mr"]
    best = np.linalg.norm(d["traj"][:, :, -1] - d["fut"][:, None, -1], axis=-1).argmin(axis=1)
    assert fit["objective_raw"] == pytest.approx(numpy_nll(d["prob"], best, 1.0))


def test_uncovered_label_is_a_clear_error() -> None:
    pc = PowerCalibration(6, {"mr": {"power": 2.0}}, "runs/val")
    x = torch.zeros(2, 6, 5, 2)
    with pytest.raises(ValueError, match="calibration_from: runs/val .*'nms'"):
        pc.add("nms", x, torch.full((2, 6), 1 / 6), torch.zeros(2, 5, 2))


def test_fit_miss_power_against_a_grid() -> None:
    rng = np.random.default_rng(5)
    e = rng.uniform(0.5, 0.9, 5000)  # the heatmap expects many misses
    o = (rng.uniform(size=5000) < apply_miss_power(e, 0.2)).astype(float)  # far fewer happen
    fit = fit_miss_power(e, o)
    grid = np.linspace(0.02, 1.0, 981)
    ref = grid[int(np.argmin([miss_nll(e, o, b) for b in grid]))]
    assert fit["power"] == pytest.approx(ref, abs=0.002)
    assert fit["power"] == pytest.approx(0.2, rel=0.15)
    h = 1 - e
    bern = -np.mean(np.where(o > 0.5, np.log(1 - h**0.3), np.log(h**0.3)))
    assert miss_nll(e, o, 0.3) == pytest.approx(bern)
    after = reliability(apply_miss_power(e, fit["power"]), o, 10, "quantile")
    assert after["ece"] < 0.5 * reliability(e, o, 10, "quantile")["ece"]  # type: ignore[operator]


@pytest.mark.parametrize("n", [1000, 1003, 7], ids=["even", "uneven", "fewer_than_bins"])
def test_quantile_bins_hold_equal_counts(n: int) -> None:
    rng = np.random.default_rng(6)
    e = np.concatenate([rng.beta(20, 2, n - n // 5), np.zeros(n // 5)])  # clustered, with ties
    o = (rng.uniform(size=n) < e).astype(float)
    t: dict[str, Any] = reliability(e, o, 10, "quantile")
    count = np.array(t["count"])
    assert count.sum() == n and count.max() - count.min() <= 1 and len(t["bins"]) == 11
    assert t["binning"] == "quantile"
    edges = np.array(t["bins"])
    assert edges[0] == 0.0 and edges[-1] == 1.0 and (np.diff(edges) >= 0).all()
    order = np.sort(e)
    sizes = [len(c) for c in np.array_split(np.arange(n), 10)]
    start = np.cumsum([0, *sizes])
    for i, (ex, c) in enumerate(zip(t["expected_miss"], sizes, strict=True)):
        if c:
            assert ex == pytest.approx(order[start[i] : start[i + 1]].mean())
    uniform: dict[str, Any] = reliability(e, o, 10, "uniform")
    assert sum(c == 0 for c in uniform["count"]) >= 5
    with pytest.raises(ValueError, match="calibration_binning"):
        reliability(e, o, 10, "log")


def test_before_after_figure(tmp_path: Path) -> None:
    rng = np.random.default_rng(7)
    e = rng.uniform(0.5, 1, 200)
    o = (rng.uniform(size=200) < 0.1).astype(float)
    before = reliability(e, o, 8, "quantile")
    after = reliability(apply_miss_power(e, 0.1), o, 8, "quantile")
    path = tmp_path / "calibration.png"
    reliability_figure(before, path, after=after)
    assert path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert [p.name for p in tmp_path.iterdir()] == ["calibration.png"]  # no temporary left


def test_load_calibration_fit_errors(tmp_path: Path) -> None:
    with pytest.raises(ValueError, match="calibration_from: no metrics.json"):
        load_calibration_fit(tmp_path)
    (tmp_path / "metrics.json").write_text(json.dumps({"kind": "evaluation"}))
    with pytest.raises(ValueError, match="calibration_from: .* no calibration_fit"):
        load_calibration_fit(tmp_path)
    fit = {"mr": {"power": 1.5, "objective": 0.9, "n": 10}}
    (tmp_path / "metrics.json").write_text(json.dumps({"calibration_fit": fit}))
    assert load_calibration_fit(tmp_path) == fit
    assert load_calibration_fit(tmp_path / "metrics.json") == fit


def test_calibration_lines() -> None:
    from home_lab.reporting.calibration_section import calibration_lines
    from home_lab.reporting.collect import RunRecord

    raw = {"p_minFDE_6": 4.0, "brier_minFDE_6": 2.5}
    cal = {"power": 2.0, "p_minFDE_6": 3.25, "brier_minFDE_6": 2.125, "p_minADE_6": 3.0}
    metrics = {
        "split": "test",
        "calibration_from": "runs/val",
        "samplers": {"mr": {**raw, "calibrated": cal}, "nms": raw},
        "calibration": {"ece": 0.73, "sampler": "mr", "binning": "quantile"},
        "calibration_after": {"ece": 0.05, "miss_power": 0.1},
    }
    val = RunRecord(Path("runs/val"), "evaluation", "ok", model="heatmap",
                    metrics={"split": "val", "samplers": {}})  # fmt: skip
    test = RunRecord(Path("runs/test"), "evaluation", "ok", model="heatmap", metrics=metrics)
    lines = calibration_lines([val, test])
    text = "\n".join(lines)
    assert "| mr | 2.000 | 4.000 -> 3.250 | 2.500 -> 2.125 |" in lines
    assert "| nms |" not in text  # no calibrated values
    assert "0.730 -> 0.050" in text and "runs/val" in text
    assert calibration_lines([val])[0].startswith("No calibrated evaluation")
    other = RunRecord(Path("runs/t2"), "evaluation", "ok", model="regression", metrics=metrics)
    assert calibration_lines([val, other])[0].startswith("No calibrated evaluation")  # heatmap's

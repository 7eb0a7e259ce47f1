"""Metric functions against analytic cases and a per-sample numpy reference."""

from __future__ import annotations

import math

import numpy as np
import pytest
import torch

from home_lab.metrics import functional as mf

NAMES = ("min_ade", "min_fde", "miss_rate", "p_min_ade", "p_min_fde", "brier_min_fde")


def reference(pred, target, prob, k, thr=2.0, min_prob=0.05):
    """Per-sample numpy implementation of the Argoverse 1 formulas."""
    out = {n: [] for n in NAMES}
    for b in range(pred.shape[0]):
        n = pred.shape[1]
        kk = min(k, n)
        if prob is None:
            idx, p = np.arange(kk), np.full(kk, 1.0 / kk)
        else:
            idx = np.argsort(-prob[b], kind="stable")[:kk]
            p = prob[b][idx]
            p = p / p.sum() if p.sum() > 0 else np.full(kk, 1.0 / kk)
        best, best_fde = 0, math.inf
        for j, i in enumerate(idx):
            fde = float(np.hypot(*(pred[b, i, -1] - target[b, -1])))
            if fde < best_fde:
                best, best_fde = j, fde
        ade = float(np.mean(np.hypot(*(pred[b, idx[best]] - target[b]).T)))
        pen = min(-math.log(p[best]) if p[best] > 0 else math.inf, -math.log(min_prob))
        out["min_ade"].append(ade)
        out["min_fde"].append(best_fde)
        out["miss_rate"].append(float(best_fde > thr))
        out["p_min_ade"].append(ade + pen)
        out["p_min_fde"].append(best_fde + pen)
        out["brier_min_fde"].append(best_fde + (1 - p[best]) ** 2)
    return {n: np.array(v) for n, v in out.items()}


def run_all(pred, target, prob, k):
    t = lambda a: None if a is None else torch.as_tensor(a)  # noqa: E731
    return {n: getattr(mf, n)(t(pred), t(target), t(prob), k).numpy() for n in NAMES}


@pytest.mark.parametrize("k", [1, 3, 6, 8], ids=lambda k: f"k{k}")
@pytest.mark.parametrize("with_prob", [True, False], ids=["prob", "noprob"])
def test_random_batches_match_numpy(k: int, with_prob: bool) -> None:
    rng = np.random.default_rng(k)
    pred = rng.normal(0, 3, (64, 6, 30, 2))
    target = rng.normal(0, 3, (64, 30, 2))
    prob = rng.dirichlet(np.ones(6), 64) if with_prob else None
    if with_prob:
        prob[:8, 2] = prob[:8, 1]  # ties in probability: stable order decides
    got, want = run_all(pred, target, prob, k), reference(pred, target, prob, k)
    for n in NAMES:
        np.testing.assert_allclose(got[n], want[n], rtol=1e-12, atol=1e-12, err_msg=n)


def test_stationary_perfect_forecast() -> None:
    pred, target = np.zeros((2, 6, 30, 2)), np.zeros((2, 30, 2))
    got = run_all(pred, target, np.full((2, 6), 1 / 6), 6)
    for n in ("min_ade", "min_fde", "miss_rate"):
        np.testing.assert_allclose(got[n], 0.0)
    np.testing.assert_allclose(got["p_min_fde"], math.log(6.0))  # 1/6 > 0.05: no clipping
    np.testing.assert_allclose(got["brier_min_fde"], (5 / 6) ** 2)


def test_straight_line_speed_errors() -> None:
    t = np.arange(1, 31, dtype=np.float64)
    target = np.stack([t, 0 * t], -1)[None]
    speeds = np.array([1.5, 0.9, 1.2])  # relative speeds of the three forecasts
    pred = np.stack([np.stack([s * t, 0 * t], -1) for s in speeds])[None]
    got = run_all(pred, target, None, 3)
    assert got["min_fde"][0] == pytest.approx(0.1 * 30)
    assert got["min_ade"][0] == pytest.approx(0.1 * t.mean())
    assert got["miss_rate"][0] == 1.0
    assert got["min_fde"][0] == pytest.approx(run_all(pred[:, 1:2], target, None, 1)["min_fde"][0])


def test_diagonal_offset_and_strict_miss() -> None:
    t = np.arange(1, 31, dtype=np.float64)
    target = np.stack([t, t], -1)[None]
    pred = (target[:, None] + np.array([2.0, 0.0])).repeat(2, 1)
    pred[0, 1] += np.array([0.0, 0.5])
    got = run_all(pred, target, None, 2)
    assert got["min_fde"][0] == 2.0 and got["min_ade"][0] == 2.0
    assert got["miss_rate"][0] == 0.0  # exactly 2.0 m is not a miss
    np.testing.assert_allclose(run_all(pred + 1e-9, target, None, 2)["miss_rate"], 1.0)


def test_fde_tie_first_wins_and_minade_is_of_best_fde() -> None:
    t = np.arange(1, 31, dtype=np.float64)
    target = np.stack([t, 0 * t], -1)[None]
    wobbly = target.copy()
    wobbly[0, :-1, 1] = 3.0  # far along the way, exact at the end
    close = target.copy()
    close[0, :, 1] = 0.1  # near all along, 0.1 off at the end
    exact = target.copy()
    pred = np.stack([wobbly[0], close[0], exact[0]])[None]
    got = run_all(pred, target, None, 3)
    assert got["min_fde"][0] == 0.0
    assert got["min_ade"][0] == pytest.approx(3.0 * 29 / 30)  # the wobbly one came first
    got = run_all(pred[:, ::-1].copy(), target, None, 3)
    assert got["min_ade"][0] == 0.0


def test_topk_by_probability_then_renormalised() -> None:
    t = np.arange(1, 31, dtype=np.float64)
    target = np.stack([t, 0 * t], -1)[None]
    offsets = np.array([0.0, 1.0, 5.0, 3.0])
    pred = np.stack([target[0] + np.array([o, 0.0]) for o in offsets])[None]
    prob = np.array([[0.1, 0.2, 0.4, 0.3]])
    got = run_all(pred, target, prob, 2)  # keeps forecasts 2 and 3 (p 0.4, 0.3)
    assert got["min_fde"][0] == 3.0
    p3 = 0.3 / 0.7
    assert got["brier_min_fde"][0] == pytest.approx(3.0 + (1 - p3) ** 2)
    assert got["p_min_fde"][0] == pytest.approx(3.0 - math.log(p3))
    low = run_all(pred, target, np.array([[0.001, 0.0, 0.9, 0.0]]), 4)
    assert low["p_min_fde"][0] == pytest.approx(0.0 - math.log(0.05))  # clipped penalty


@pytest.mark.parametrize(
    ("pred_shape", "target_shape", "prob", "k"),
    [
        ((2, 6, 30), (2, 30, 2), None, 6),
        ((2, 6, 30, 2), (2, 29, 2), None, 6),
        ((2, 6, 30, 2), (2, 30, 2), np.full((2, 5), 0.2), 6),
        ((2, 6, 30, 2), (2, 30, 2), np.full((2, 6), 1.5), 6),
        ((2, 6, 30, 2), (2, 30, 2), None, 0),
    ],
    ids=["pred-dims", "target-T", "prob-K", "prob-range", "k-zero"],
)
def test_bad_inputs_raise(pred_shape, target_shape, prob, k) -> None:
    with pytest.raises(ValueError, match="min_fde"):
        mf.min_fde(
            torch.zeros(pred_shape),
            torch.zeros(target_shape),
            None if prob is None else torch.as_tensor(prob),
            k,
        )

"""Evaluation parts against independent references: sampling sets, completion, scoring,
calibration, oracle trajectories."""

from __future__ import annotations

import math

import numpy as np
import pytest
import torch

from home_lab.evaluation.calibration import endpoint_nll, reliability
from home_lab.evaluation.completion import Completion, kinematic_completion
from home_lab.evaluation.oracle import OracleForecaster
from home_lab.evaluation.scoring import Scores, curve_values, headline_values
from home_lab.samplers import (
    AllSamplers,
    FDESampler,
    KMeansSampler,
    MRSampler,
    NMSSampler,
    fde_sample,
    kmeans_sample,
    mr_sample,
    nms_sample,
)

RES = 0.5


def mixture(seed: int, b: int = 4, size: int = 48) -> torch.Tensor:
    """(B, size, size) random sums of Gaussian bumps on a 0.5 m grid (numpy, seeded)."""
    rng = np.random.default_rng(seed)
    idx = (np.arange(size) - size // 2) * RES
    x, y = idx[None, :], -idx[:, None]
    maps = np.full((b, size, size), 1e-6)
    for i in range(b):
        for _ in range(int(rng.integers(2, 6))):
            cx, cy = rng.uniform(-8, 8, 2)
            s = rng.uniform(0.5, 2.0)
            maps[i] += rng.uniform(0.2, 1.0) * np.exp(-((x - cx) ** 2 + (y - cy) ** 2) / (2 * s**2))
    return torch.tensor(maps, dtype=torch.float32)


def test_greedy_samplers_are_prefix_consistent() -> None:
    """Taking the K-point run from the K_max run is exact for MR and NMS."""
    heat = mixture(0)
    assert torch.equal(mr_sample(heat, 10, RES)[:, :6], mr_sample(heat, 6, RES))
    assert torch.equal(nms_sample(heat, 10, RES)[:, :6], nms_sample(heat, 6, RES))


def test_all_sampler_sets_match_the_individual_samplers() -> None:
    heat = mixture(1)
    sets = AllSamplers(k=6, resolution_m=RES, max_iterations=7).sample_sets(heat, 6, 10, True)
    labels = {"nms", "kmeans", "mr", *(f"fde_L{i}" for i in range(8))}
    assert set(sets.picks) == set(sets.curve) == labels
    assert torch.equal(sets.picks["fde_L0"], sets.picks["mr"])
    assert torch.equal(sets.picks["mr"], mr_sample(heat, 6, RES))
    assert torch.allclose(sets.picks["fde_L6"], fde_sample(heat, 6, RES, 6))
    assert torch.allclose(sets.curve["fde_L6"], fde_sample(heat, 10, RES, 6))
    assert torch.allclose(sets.picks["kmeans"], kmeans_sample(heat, 6, RES))
    assert torch.allclose(sets.curve["kmeans"], kmeans_sample(heat, 10, RES))
    assert torch.equal(sets.curve["nms"], nms_sample(heat, 10, RES))
    for label in labels:
        assert sets.picks[label].shape == (4, 6, 2) and sets.curve[label].shape == (4, 10, 2)
    cheap = AllSamplers(k=6, resolution_m=RES, max_iterations=7).sample_sets(heat, 6, 10, False)
    assert torch.equal(cheap.curve["kmeans"], cheap.picks["kmeans"])
    assert torch.equal(cheap.curve["fde_L5"], sets.picks["fde_L5"])
    assert torch.equal(cheap.curve["mr"], sets.curve["mr"])  # greedy: exact either way


@pytest.mark.parametrize(
    "sampler,label",
    [(MRSampler(6, RES), "mr"), (NMSSampler(6, RES), "nms"),
     (FDESampler(6, RES, iterations=3), "fde_L3"), (KMeansSampler(6, RES), "kmeans")],
    ids=["mr", "nms", "fde", "kmeans"],
)  # fmt: skip
def test_single_sampler_sets(sampler: object, label: str) -> None:
    heat = mixture(2)
    sets = sampler.sample_sets(heat, 6, 10, exact_curve=True)  # type: ignore[attr-defined]
    assert list(sets.picks) == [label]
    assert torch.allclose(sets.picks[label], sampler(heat)[label])  # type: ignore[operator]
    assert torch.allclose(sets.curve[label], sampler(heat, 10)[label])  # type: ignore[operator]
    assert sets.curve[label].shape == (4, 10, 2)
    cheap = sampler.sample_sets(heat, 6, 10)  # type: ignore[attr-defined]
    greedy = label in ("mr", "nms")  # their 6-point run is the first 6 of the 10-point run
    assert cheap.curve[label].shape == ((4, 10, 2) if greedy else (4, 6, 2))
    assert torch.allclose(cheap.picks[label], sets.picks[label])


def history(v: np.ndarray, t_h: int = 20, missing_prev: bool = False) -> torch.Tensor:
    """(B, T_h, 4) constant-velocity histories ending at the origin."""
    t = (np.arange(t_h) - (t_h - 1)) * 0.1
    h = np.zeros((len(v), t_h, 4), np.float32)
    h[:, :, :2] = t[None, :, None] * v[:, None]
    h[:, :, 3] = t
    if missing_prev:
        h[:, -2, :2], h[:, -2, 2] = 0.0, 1.0
    return torch.from_numpy(h)


def test_constant_acceleration_completion_matches_kinematics() -> None:
    rng = np.random.default_rng(3)
    v = rng.uniform(-10, 10, (5, 2))
    ends = rng.uniform(-30, 30, (5, 3, 2))
    got = kinematic_completion(history(v), torch.tensor(ends, dtype=torch.float64), 30).numpy()
    t = np.arange(1, 31) * 0.1
    T = 3.0
    a = 2 * (ends - v[:, None] * T) / T**2  # p0 = 0
    ref = (
        v[:, None, None] * t[None, None, :, None]
        + 0.5 * a[:, :, None] * t[None, None, :, None] ** 2
    )
    np.testing.assert_allclose(got, ref, atol=1e-4)
    np.testing.assert_allclose(got[:, :, -1], ends, atol=1e-4)
    # constant velocity reaching v * T: a straight, uniform motion
    straight = kinematic_completion(history(v), torch.tensor(v[:, None] * T), 30).numpy()
    np.testing.assert_allclose(straight[:, 0], v[:, None] * t[None, :, None], atol=1e-4)


def test_linear_completion_and_missing_previous_step() -> None:
    v = np.array([[5.0, 0.0]])
    ends = torch.tensor([[[10.0, 6.0]]], dtype=torch.float64)
    lin = Completion(None, 30, fallback="linear")(history(v), ends).numpy()
    frac = (np.arange(1, 31) / 30)[:, None]
    np.testing.assert_allclose(lin[0, 0], frac * np.array([10.0, 6.0]), atol=1e-5)
    # previous step missing: velocity 0, so a = 2 p_end / T^2 (starts at rest)
    ca = kinematic_completion(history(v, missing_prev=True), ends, 30).numpy()
    t = np.arange(1, 31) * 0.1
    np.testing.assert_allclose(ca[0, 0], (t**2 / 9.0)[:, None] * np.array([10.0, 6.0]), atol=1e-5)
    assert Completion(None, 30).name == "constant_acceleration"


def test_scoring_matches_numpy() -> None:
    rng = np.random.default_rng(4)
    B, K, T = 7, 6, 5
    traj = rng.normal(0, 3, (B, K, T, 2))
    fut = rng.normal(0, 3, (B, T, 2))
    prob = rng.dirichlet(np.ones(K), B)
    got = headline_values(torch.tensor(traj), torch.tensor(prob), torch.tensor(fut))
    for b in range(B):
        for k in (1, 6):
            keep = np.argsort(-prob[b], kind="stable")[:k]
            fde = np.linalg.norm(traj[b, keep, -1] - fut[b, -1], axis=-1)
            j = int(np.argmin(fde))
            ade = np.linalg.norm(traj[b, keep[j]] - fut[b], axis=-1).mean()
            assert got[f"minFDE_{k}"][b].item() == pytest.approx(fde[j])
            assert got[f"minADE_{k}"][b].item() == pytest.approx(ade)
            assert got[f"MR_{k}"][b].item() == float(fde[j] > 2.0)
        p = prob[b, keep[j]] / prob[b, keep].sum()
        assert got["brier_minFDE_6"][b].item() == pytest.approx(fde[j] + (1 - p) ** 2)
        pen = min(-math.log(p), -math.log(0.05))
        assert got["p_minFDE_6"][b].item() == pytest.approx(fde[j] + pen)
    ends = rng.normal(0, 3, (B, 10, 2))
    curve = curve_values(torch.tensor(ends), torch.tensor(fut[:, -1]), None, 10)
    d = np.linalg.norm(ends - fut[:, None, -1], axis=-1)
    for k in range(1, 11):
        np.testing.assert_allclose(curve[f"minFDE_k@{k}"].numpy(), d[:, :k].min(1))
        np.testing.assert_array_equal(curve[f"MR_k@{k}"].numpy(), d[:, :k].min(1) > 2.0)
    scores = Scores()
    scores.add("x", {**got, **curve})
    s = scores.summary()["x"]
    assert s["minFDE_6"] == pytest.approx(got["minFDE_6"].mean().item())
    assert s["MR_k"] == {
        str(k): pytest.approx(float((d[:, :k].min(1) > 2).mean())) for k in range(1, 11)
    }  # type: ignore[operator]


def test_reliability_matches_a_loop() -> None:
    rng = np.random.default_rng(5)
    e = rng.uniform(0, 1, 300)
    e[:3] = [0.0, 1.0, 0.1]
    o = (rng.uniform(0, 1, 300) < e).astype(float)
    t = reliability(e, o, 5)
    assert t["bins"] == pytest.approx([0.0, 0.2, 0.4, 0.6, 0.8, 1.0])
    gap = 0.0
    for i in range(5):
        inb = (e >= 0.2 * i) & ((e < 0.2 * (i + 1)) if i < 4 else (e <= 1.0))
        assert t["count"][i] == inb.sum()  # type: ignore[index]
        assert t["expected_miss"][i] == pytest.approx(e[inb].mean())  # type: ignore[index]
        assert t["observed_miss"][i] == pytest.approx(o[inb].mean())  # type: ignore[index]
        gap += abs(e[inb].sum() - o[inb].sum())
    assert t["ece"] == pytest.approx(gap / 300)


def test_endpoint_nll_analytic() -> None:
    H, res = 20, 0.5
    uniform = torch.ones(2, H, H)
    ends = torch.tensor([[1.0, -2.0], [0.0, 0.0]])
    nll = endpoint_nll(uniform, ends, res)
    np.testing.assert_allclose(nll.numpy(), math.log(H * H * res * res), rtol=1e-6)
    peak = torch.zeros(1, H, H)
    peak[0, H // 2 + 4, H // 2 + 2] = 3.0  # the pixel of (x, y) = (1, -2) m
    assert endpoint_nll(peak, ends[:1], res).item() == pytest.approx(2 * math.log(res))
    far = endpoint_nll(peak, torch.tensor([[100.0, 0.0]]), res).item()
    assert far == pytest.approx(-math.log(1e-9) + 2 * math.log(res))


def test_oracle_trajectories_end_on_the_endpoints() -> None:
    rng = np.random.default_rng(6)
    fut = np.cumsum(rng.normal(1, 0.3, (2, 8, 30, 2)), axis=2)  # 2 samples, R = 8 rollouts
    fut[..., 1] += 10.0 * np.arange(8)[None, :, None]  # rollout ends far apart
    ends = torch.tensor(fut[:, :3, -1] + 0.5)  # near rollouts 0..2
    got = OracleForecaster.trajectories(list(fut), ends).numpy()
    np.testing.assert_allclose(got[:, :, -1], ends.numpy(), atol=1e-5)
    frac = (np.arange(1, 31) / 30)[None, None, :, None]
    np.testing.assert_allclose(got, fut[:, :3] + 0.5 * frac, atol=1e-4)


def test_mlp_completion_pins_the_endpoint() -> None:
    from home_lab.models.completion import TrajectoryCompletion

    torch.manual_seed(0)
    mlp = TrajectoryCompletion(history_steps=20, future_steps=30).eval()
    hist = history(np.array([[4.0, 1.0], [0.0, -3.0]]))
    ends = torch.randn(2, 4, 2) * 10
    raw = Completion(mlp, 30, pin_endpoint=False)(hist, ends)
    pinned = Completion(mlp, 30)(hist, ends)
    assert torch.equal(pinned[:, :, :-1], raw[:, :, :-1]) and torch.equal(pinned[:, :, -1], ends)
    with torch.no_grad():
        assert torch.allclose(raw, mlp(hist, ends))
    assert Completion(mlp, 30).name == "mlp"


def test_scores_record_standard_errors_and_paired_differences() -> None:
    """se = std(ddof=1) / sqrt(N); se_vs_mr the same of the per-scene difference to mr."""
    from home_lab.evaluation.scoring import Scores

    rng = np.random.default_rng(4)
    mr = (rng.random(50) < 0.3).astype(float)
    other = np.where(rng.random(50) < 0.1, 1.0 - mr, mr)  # mostly the same misses as mr
    scores = Scores()
    scores.add("mr", {"MR_6": torch.tensor(mr)})
    scores.add("nms", {"MR_6": torch.tensor(other)})
    out = scores.summary()
    assert out["mr"]["se"]["MR_6"] == pytest.approx(mr.std(ddof=1) / np.sqrt(50))  # type: ignore[index]
    paired = out["nms"]["se_vs_mr"]["MR_6"]  # type: ignore[index]
    assert paired == pytest.approx((other - mr).std(ddof=1) / np.sqrt(50))
    assert paired < out["nms"]["se"]["MR_6"]  # type: ignore[index]  # pairing removes shared noise
    assert "se_vs_mr" not in out["mr"]


def test_paired_se_is_the_error_of_the_per_scene_difference_to_a_reference() -> None:
    """paired_se(model, oracle) = std(model - oracle, ddof=1) / sqrt(N) per shared metric."""
    from home_lab.evaluation.scoring import Scores, paired_se

    rng = np.random.default_rng(5)
    model_fde = rng.gamma(2.0, 0.6, 40)
    oracle_fde = 0.5 * model_fde + rng.gamma(2.0, 0.1, 40)  # hard scenes hard for both
    model, oracle = Scores(), Scores()
    for half in (slice(0, 25), slice(25, 40)):  # two batches, concatenated in order
        model.add("mr", {"minFDE_6": torch.tensor(model_fde[half]), "MR_k@1": torch.zeros(1)})
        oracle.add("mr", {"minFDE_6": torch.tensor(oracle_fde[half])})
    out = paired_se(model, oracle, "mr")
    assert set(out) == {"minFDE_6"}  # curve points and metrics one side lacks are left out
    diff = model_fde - oracle_fde
    assert out["minFDE_6"] == pytest.approx(diff.std(ddof=1) / np.sqrt(40))
    se_m, se_o = model_fde.std(ddof=1) / np.sqrt(40), oracle_fde.std(ddof=1) / np.sqrt(40)
    assert out["minFDE_6"] < (se_m**2 + se_o**2) ** 0.5  # correlated scenes: pairing tightens
    assert paired_se(model, oracle, "nms") == {}

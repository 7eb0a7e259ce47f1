"""KMeans' heatmap power chosen on val (``sampler.kmeans_power=fit``), applied on test.

Unit cases against analytic heatmaps (six blobs under a flat background; six single pixels)
and a numpy NLL; then end to end through ``evaluate``: the val pass chooses, its evaluator
pass agrees with the fit's own score at that power, the test split takes the power from
``calibration_from``, and fitting on test is refused.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
import torch
from test_evaluate_e2e import common, compose_cfg, run_eval, trained  # noqa: F401

from home_lab.evaluation.kmeans_fit import KMeansPowerFit, power_key, resolve_kmeans_power
from home_lab.evaluation.pipeline import evaluate
from home_lab.geometry import Grid
from home_lab.samplers.baselines import kmeans_sample

GRID = Grid(41, 1.0)
#: six mode pixels (col, row) on a ring of radius about 12 px around the centre (20, 20)
MODES = [(20 + round(12 * math.cos(a)), 20 + round(12 * math.sin(a)))
         for a in np.arange(6) * math.pi / 3]  # fmt: skip


def _metres(col: int, row: int) -> tuple[float, float]:
    x, y = GRID.pixel_centres_t(dtype=torch.float64)
    return float(x[col]), float(y[row])


def _blobs(background: float, sigma_px: float = 0.7) -> tuple[torch.Tensor, torch.Tensor]:
    """Six scenes of the same six Gaussian blobs (peak 1) over a flat ``background``; scene i's
    truth is mode i's centre. Returns (6, 41, 41) heatmaps, (6, 2) truths."""
    rows, cols = np.mgrid[0:41, 0:41]
    heat = np.full((41, 41), background)
    for c, r in MODES:
        heat += np.exp(-((cols - c) ** 2 + (rows - r) ** 2) / (2 * sigma_px**2))
    truth = torch.tensor([_metres(c, r) for c, r in MODES])
    return torch.from_numpy(np.repeat(heat[None], 6, axis=0)), truth


def test_background_pulls_kmeans_off_the_modes_and_a_power_brings_it_back() -> None:
    heat, truth = _blobs(background=0.02)
    share = 0.02 * 41**2 / float(heat[0].sum())
    assert share > 0.5  # most of the mass is background
    fit = KMeansPowerFit(6, GRID.resolution_m, candidates=[4.0, 1.0, 2.0])
    fit.add(heat, truth)
    out = fit.result()
    assert out["candidates"] == [1.0, 2.0, 4.0] and out["n"] == 6 and out["k"] == 6
    mr = dict(zip(out["candidates"], out["MR_k"], strict=True))
    fde = dict(zip(out["candidates"], out["minFDE_k"], strict=True))
    # each cell holds more background than blob: most centroids are dragged > 2 m off
    assert mr[1.0] > 0.5
    assert mr[4.0] == 0.0 and fde[4.0] < 0.5  # background^4 is negligible: back on the modes
    hits = [p for p in out["candidates"] if mr[p] == 0.0]  # ties on MR: the lower minFDE
    assert out["best"] == min(hits, key=lambda p: fde[p]) and mr[2.0] == 0.0
    # the paired difference to power 1 (numpy): -1 on the scenes power 1 missed, else 0
    missed = round(6 * mr[1.0])
    d = np.array([-1.0] * missed + [0.0] * (6 - missed))
    se = dict(zip(out["candidates"], out["se_vs_reference"], strict=True))
    assert se[2.0] == pytest.approx(d.std(ddof=1) / math.sqrt(6)) and se[1.0] == 0.0
    assert out["reference"] == 1.0
    assert mr[1.0] - mr[out["best"]] > 2 * se[out["best"]]  # beyond noise: the best is taken
    assert out["power"] == out["best"]
    # the NLL column: -log of the normalised heatmap^p at the truth's pixel, per m^2 (numpy)
    h = heat[0].numpy()
    for p, nll in zip(out["candidates"], out["nll"], strict=True):
        hp = h**p
        ref = np.mean([-np.log(hp[r, c] / hp.sum()) for c, r in MODES])
        assert nll == pytest.approx(ref + 2 * math.log(GRID.resolution_m), rel=1e-9)


def test_a_clean_heatmap_keeps_the_papers_power() -> None:
    """Six single pixels, no background: every power gives the same six points, so the tie
    goes to the lowest power, the paper's 1."""
    heat = torch.zeros(6, 41, 41, dtype=torch.float64)
    for c, r in MODES:
        heat[:, r, c] = 1.0
    truth = torch.tensor([_metres(c, r) for c, r in MODES]) + torch.tensor([0.5, 0.0])
    fit = KMeansPowerFit(6, GRID.resolution_m, candidates=[3.0, 1.0, 1.5])
    fit.add(heat, truth)
    out = fit.result()
    assert out["MR_k"] == [0.0, 0.0, 0.0]
    assert out["minFDE_k"] == pytest.approx([0.5] * 3)
    assert out["power"] == 1.0


def test_a_gain_within_noise_keeps_the_papers_power() -> None:
    """Six clean scenes and one with background whose mode power 1 misses: power 2 is
    lower on MR_6 by one scene in seven, within two standard errors, so power 1 stays."""
    blobs, truths = _blobs(background=0.02)
    ends = kmeans_sample(blobs, 6, GRID.resolution_m)
    far = (ends - truths[:, None]).norm(dim=-1).min(dim=1).values > 2.0
    j = int(torch.nonzero(far)[0])  # a scene whose truth power 1 misses
    clean = torch.zeros(6, 41, 41, dtype=torch.float64)
    for c, r in MODES:
        clean[:, r, c] = 1.0
    heat = torch.cat([clean, blobs[j : j + 1]])
    truth = torch.cat([torch.tensor([_metres(c, r) for c, r in MODES]), truths[j : j + 1]])
    fit = KMeansPowerFit(6, GRID.resolution_m, candidates=[1.0, 2.0])
    fit.add(heat, truth)
    out = fit.result()
    assert out["MR_k"] == pytest.approx([1 / 7, 0.0]) and out["best"] == 2.0
    d = np.array([0.0] * 6 + [-1.0])
    assert out["se_vs_reference"][1] == pytest.approx(d.std(ddof=1) / math.sqrt(7))
    assert 2 * out["se_vs_reference"][1] > 1 / 7 and out["power"] == 1.0


def test_fit_needs_samples_and_positive_powers() -> None:
    with pytest.raises(ValueError, match="kmeans_power_candidates"):
        KMeansPowerFit(6, 1.0, candidates=[0.0, 1.0])
    with pytest.raises(ValueError, match="no labelled sample"):
        KMeansPowerFit(6, 1.0).result()


def test_resolve_kmeans_power() -> None:
    assert resolve_kmeans_power(2, "test", None, None) == 2.0  # a number is used as given
    assert resolve_kmeans_power("fit", "val", None, None) is None  # fit here
    assert resolve_kmeans_power("fit", "test", {"power": 1.5}, "runs/val") == 1.5
    with pytest.raises(ValueError, match="scored split"):
        resolve_kmeans_power("fit", "test", None, None)
    with pytest.raises(ValueError, match="calibration_from: runs/val chose no KMeans power"):
        resolve_kmeans_power("fit", "test", None, "runs/val")
    for bad in ("sharp", 0, -1.0):
        with pytest.raises(ValueError, match="sampler.kmeans_power"):
            resolve_kmeans_power(bad, "val", None, None)
    assert power_key({"_target_": "home_lab.samplers.samplers.AllSamplers"}) == "kmeans_power"
    assert power_key({"_target_": "home_lab.samplers.samplers.KMeansSampler"}) == "power"
    assert power_key({"_target_": "home_lab.samplers.samplers.MRSampler"}) is None


def test_chosen_on_val_applied_on_test(trained: tuple[Path, Path]) -> None:  # noqa: F811
    root, ckpt = trained
    cands = "evaluation.kmeans_power_candidates=[1.0,2.0,3.0]"
    base = [f"ckpt_path={ckpt}", "sampler=all", "sampler.kmeans_power=fit", cands]
    val = run_eval(root, "km_val", base)
    fit = val["kmeans_power_fit"]
    assert fit["candidates"] == [1.0, 2.0, 3.0] and fit["n"] == val["num_labelled"] == 8
    i = fit["candidates"].index(fit["power"])
    assert fit["MR_k"][fit["candidates"].index(fit["best"])] == min(fit["MR_k"])
    assert fit["power"] in (fit["best"], 1.0)
    assert val["sampler_config"]["kmeans_power"] == fit["power"]  # the evaluator ran with it
    # the evaluator's kmeans (AllSamplers, one pass) scores what the fit scored at that power
    assert val["samplers"]["kmeans"]["MR_6"] == pytest.approx(fit["MR_k"][i])
    assert val["samplers"]["kmeans"]["minFDE_6"] == pytest.approx(fit["minFDE_k"][i], rel=1e-5)
    one = run_eval(root, "km_val1", [f"ckpt_path={ckpt}", "sampler=all"])  # the paper's power
    assert one["kmeans_power_fit"] is None and one["sampler_config"]["kmeans_power"] == 1.0
    assert one["samplers"]["kmeans"]["MR_6"] == pytest.approx(fit["MR_k"][0])

    test = run_eval(root, "km_test", [*base, "split=test", f"calibration_from={root / 'km_val'}"])
    assert test["kmeans_power_fit"] == {"power": fit["power"], "from": str(root / "km_val")}
    assert test["sampler_config"]["kmeans_power"] == fit["power"]
    cfg = (root / "km_test" / "config.yaml").read_text()
    assert f"kmeans_power: {fit['power']}" in cfg  # the run's config records the number

    def fails(extra: list[str], match: str) -> None:
        over = common(root, root / "km_bad") + [*base, "split=test", *extra]
        with pytest.raises(ValueError, match=match):
            evaluate(compose_cfg("evaluate", over), over)

    fails([], "would choose the power on the scored split")
    # km_val1 has a probability calibration but no power fit
    fails([f"calibration_from={root / 'km_val1'}"], "chose no KMeans power")

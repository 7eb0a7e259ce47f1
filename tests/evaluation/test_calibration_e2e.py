"""End to end: ``evaluate`` on val writes the fitted powers; ``evaluate split=test
calibration_from=<val run>`` applies them; bad ``calibration_from`` values are clear errors."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest
import torch
from test_evaluate_e2e import LABELS, common, compose_cfg, run_eval, trained  # noqa: F401

from home_lab.evaluation.calibration_map import apply_power
from home_lab.evaluation.pipeline import evaluate


def test_fit_on_val_apply_on_test(trained: tuple[Path, Path]) -> None:  # noqa: F811
    root, ckpt = trained
    val = run_eval(root, "cal_val", [f"ckpt_path={ckpt}", "sampler=all"])
    fit = val["calibration_fit"]
    assert set(fit) == LABELS
    for entry in fit.values():
        assert entry["power"] > 0 and math.isfinite(entry["objective"]) and entry["n"] == 8
        assert entry["objective"] <= entry["objective_raw"] + 1e-9
    assert fit["mr"]["miss_power"] > 0 and fit["mr"]["miss_n"] == 8
    assert val["calibration_from"] is None and val["calibration_after"] is None
    assert val["calibration"]["binning"] == "quantile"
    assert all("calibrated" not in e for e in val["samplers"].values())

    over = [f"ckpt_path={ckpt}", "sampler=all", "split=test", "save_predictions=true"]
    test = run_eval(root, "cal_test", [*over, f"calibration_from={root / 'cal_val'}"])
    assert test["calibration_from"] == str(root / "cal_val")
    for label, entry in test["samplers"].items():
        cal = entry["calibrated"]
        assert cal["power"] == fit[label]["power"]
        assert set(cal) == {"power", "p_minFDE_6", "p_minADE_6", "brier_minFDE_6"}
        assert all(math.isfinite(v) for v in cal.values())
    after = test["calibration_after"]
    assert after["miss_power"] == fit["mr"]["miss_power"]
    assert after["count"] == test["calibration"]["count"]  # a monotone map keeps the bins
    assert (root / "cal_test" / "calibration.png").is_file()
    # brier-minFDE_6 of the mr label again, in numpy, from the saved predictions
    pred = dict(np.load(root / "cal_test" / "predictions.npz"))
    ok = pred["mr__labelled"]
    traj, fut = pred["mr__traj"][ok].astype(np.float64), pred["mr__future"][ok]
    q = apply_power(torch.from_numpy(pred["mr__prob"][ok]), fit["mr"]["power"])
    fde = np.linalg.norm(traj[:, :, -1] - fut[:, None, -1], axis=-1)
    j = fde.argmin(axis=1)
    qb = q.numpy()[np.arange(len(j)), j]
    ref = np.mean(fde[np.arange(len(j)), j] + (1 - qb) ** 2)
    assert test["samplers"]["mr"]["calibrated"]["brier_minFDE_6"] == pytest.approx(ref, rel=1e-5)


def test_bad_calibration_from(trained: tuple[Path, Path], tmp_path: Path) -> None:  # noqa: F811
    root, ckpt = trained
    base = [f"ckpt_path={ckpt}", "sampler=all", "split=test"]

    def fails(source: Path, match: str) -> None:
        over = common(root, root / "cal_bad") + [*base, f"calibration_from={source}"]
        with pytest.raises(ValueError, match=match):
            evaluate(compose_cfg("evaluate", over), over)

    fails(tmp_path / "nowhere", "calibration_from: no metrics.json")
    (tmp_path / "metrics.json").write_text(json.dumps({"kind": "evaluation", "samplers": {}}))
    fails(tmp_path, "calibration_from: .*no calibration_fit")
    partial = tmp_path / "partial"
    partial.mkdir()
    fit = {"mr": {"power": 1.2, "objective": 1.0, "n": 8}}
    (partial / "metrics.json").write_text(json.dumps({"calibration_fit": fit}))
    fails(partial, "calibration_from: .*no calibration_fit for sampler label")

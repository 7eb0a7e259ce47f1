"""The report's lines on KMeans' heatmap power: which power each KMeans cell used, and the
val scores by power behind a chosen one."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

from home_lab.reporting.collect import RunRecord
from home_lab.reporting.kmeans_section import kmeans_fit_lines

FIT = {
    "power": 2.0, "candidates": [1.0, 2.0, 3.0], "MR_k": [0.6, 0.1, 0.12],
    "minFDE_k": [3.0, 1.1, 1.2], "nll": [5.0, 5.4, 6.0], "k": 6, "n": 2000,
    "criterion": "lowest MR_k, then minFDE_k",
}  # fmt: skip


def fit_lines(metrics: dict[str, Any], path: Path = Path("evaluate")) -> list[str]:
    """kmeans_fit_lines of an evaluation at ``path`` with these metrics."""
    return kmeans_fit_lines(RunRecord(path, "evaluation", "ok", metrics=metrics))


def test_the_val_scores_behind_a_power_taken_from_calibration_from(tmp_path: Path) -> None:
    val = tmp_path / "calibrate"
    val.mkdir()
    (val / "metrics.json").write_text(json.dumps({"split": "val", "kmeans_power_fit": FIT}))
    (line,) = fit_lines({"split": "test", "kmeans_power_fit": {"power": 2.0, "from": str(val)}})
    assert "2000 scenes" in line and "KMeans MR_6: 2." in line
    assert "1: 60.0%, 2: 10.0%, 3: 12.0%" in line
    assert "lowest at 1 (5.000 nats" in line and "not miscalibration" in line


def test_fitted_on_its_own_split_and_a_flat_heatmap() -> None:
    flat = {**FIT, "nll": [6.0, 5.2, 5.5]}
    (line,) = fit_lines({"split": "val", "kmeans_power_fit": flat})
    assert "this val split" in line and "lowest at 2 (5.200 nats; 6.000 at 1)" in line
    assert "too flat as a distribution" in line


def test_a_best_power_within_noise_is_said_to_be_kept() -> None:
    fit = {**FIT, "power": 1.0, "best": 2.0, "reference": 1.0}
    (line,) = fit_lines({"split": "val", "kmeans_power_fit": fit})
    assert "MR_6: 1 (power 2 scored lowest, but not beyond two standard errors" in line
    assert "power 1, which is kept)" in line
    assert "lowest at 1 (5.000 nats):" in line and line.endswith("not miscalibration.")


def test_nothing_without_a_fit_and_a_missing_source(tmp_path: Path) -> None:
    assert fit_lines({"kmeans_power_fit": None}) == []
    (line,) = fit_lines({"kmeans_power_fit": {"power": 1.5, "from": str(tmp_path)}})
    assert "power 1.5" in line and "not here" in line


def test_a_packed_copy_reads_the_val_run_beside_it(tmp_path: Path) -> None:
    """The evaluation and its val run were moved together (a packed report): the scores come
    from the copy beside the evaluation, not from the recorded path, which is gone."""
    packed = tmp_path / "reports" / "runs" / "piece"
    for run in ("calibrate", "evaluate"):
        (packed / run).mkdir(parents=True)
    (packed / "calibrate" / "metrics.json").write_text(json.dumps({"kmeans_power_fit": FIT}))
    gone = tmp_path / "work" / "piece"  # where both ran
    metrics = {
        "split": "test",
        "run_dir": str(gone / "evaluate"),
        "kmeans_power_fit": {"power": 2.0, "from": str(gone / "calibrate")},
    }
    (line,) = fit_lines(metrics, packed / "evaluate")
    assert "1: 60.0%, 2: 10.0%, 3: 12.0%" in line and "piece/calibrate" in line
    assert str(gone) not in line

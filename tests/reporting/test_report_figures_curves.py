"""The learning-curve and data-scaling figures (issue 11): hand-written run folders with CSV
logs of known values; the plotted numbers are compared with those values, computed here."""

from __future__ import annotations

import json
import shutil
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
import pytest
import yaml
from report_runs import write_eval_run, write_train_run

from home_lab.reporting import curves as figs
from home_lab.reporting.build import build_report
from home_lab.reporting.collect import collect_runs, read_run

METRICS = ("MR_1", "MR_6", "minFDE_6")
EPOCHS = 3


def _set_config(run: Path, **data: Any) -> None:
    """Add ``data`` keys (e.g. ``max_train_samples``, ``source``) to a run's config.yaml."""
    cfg = yaml.safe_load((run / "config.yaml").read_text())
    cfg["data"].update(data)
    (run / "config.yaml").write_text(yaml.safe_dump(cfg))


def _write_log(run: Path, rng: np.random.Generator) -> np.ndarray:
    """A Lightning CSVLogger file: train-loss rows, one val row per epoch, then re-run
    validations of the best checkpoint (same epoch, or the epoch after the last: other
    values, not points of the curve).
    Returns the (EPOCHS, 3) per-epoch val values of METRICS."""
    values = rng.uniform(0.05, 3.0, (EPOCHS, len(METRICS)))
    rows: list[dict[str, float]] = []
    for epoch in range(EPOCHS):
        for s in range(2):
            rows.append({"epoch": epoch, "step": 2 * epoch + s, "train/loss": 1.0 / (s + 1)})
        val = {f"val/{m}": v for m, v in zip(METRICS, values[epoch], strict=True)}
        rows.append({"epoch": epoch, "step": 2 * epoch + 1, **val})
    rows.append({"epoch": EPOCHS - 1, "step": 2 * EPOCHS, **{f"val/{m}": 99.0 for m in METRICS}})
    # Lightning logs trainer.validate() after fit at epoch = max_epochs (seen in real runs)
    rows.append({"epoch": EPOCHS, "step": 2 * EPOCHS, **{f"val/{m}": 77.0 for m in METRICS}})
    (run / "logs").mkdir()
    pd.DataFrame(rows).to_csv(run / "logs" / "metrics.csv", index=False)
    return values


def _val(rng: np.random.Generator) -> dict[str, float]:
    return {m: float(v) for m, v in zip(METRICS, rng.uniform(0.05, 3.0, 3), strict=True)}


@pytest.fixture
def runs(tmp_path: Path) -> dict[str, Any]:
    """Two heatmap seeds and a regression K=6 run with logs, a K=1 regression run (left out),
    a heatmap run without a log, constant velocity, and an evaluation holding the oracle."""
    rng = np.random.default_rng(0)
    root = tmp_path / "runs"
    logs = {}
    specs = (("h0", "heatmap", 0, 6), ("h1", "heatmap", 1, 6), ("r0", "regression", 0, 6),
             ("r1k1", "regression", 0, 1))  # fmt: skip
    for name, head, seed, k in specs:
        run = write_train_run(root / name, head, "table2_output", seed, _val(rng), num_modes=k)
        _set_config(run, source={"n_train": 800})
        logs[name] = _write_log(run, rng)
    write_train_run(root / "nolog", "heatmap", "other", 0, _val(rng))
    cv_val = _val(rng)
    cv = write_train_run(root / "cv", "heatmap", None, 0, cv_val)
    metrics = json.loads((cv / "metrics.json").read_text())
    (cv / "metrics.json").write_text(json.dumps({**metrics, "model": "constant_velocity"}))
    ev = write_eval_run(root / "eval", root / "h0", "heatmap", 0, rng)
    return {"root": root, "logs": logs, "cv": cv_val, "oracle": ev["oracle"]["mr"]}


def _by_label(curves: list[figs.Curve]) -> dict[str, figs.Curve]:
    return {c.label: c for c in curves}


def test_learning_curves_are_the_csv_values(runs: dict[str, Any], tmp_path: Path) -> None:
    records = collect_runs([runs["root"]])
    curves, notes = figs.learning_curves(records)
    by = _by_label(curves)
    assert set(by) == {"table2_output/heatmap n=800", "table2_output/regression k=6 n=800"}
    heat, reg = by["table2_output/heatmap n=800"], by["table2_output/regression k=6 n=800"]
    both = np.stack([runs["logs"]["h0"], runs["logs"]["h1"]])  # (seeds, epochs, metrics)
    for j, m in enumerate(METRICS):
        np.testing.assert_array_equal(heat.x, np.arange(EPOCHS))
        np.testing.assert_allclose(heat.mean[m], both[:, :, j].mean(0))
        np.testing.assert_allclose(heat.low[m], both[:, :, j].min(0))
        np.testing.assert_allclose(heat.high[m], both[:, :, j].max(0))
        np.testing.assert_allclose(reg.mean[m], runs["logs"]["r0"][:, j])
    assert len(heat.runs) == 2 and len(reg.runs) == 1
    assert any("nolog" in n and "metrics.csv" in n for n in notes)
    refs, ref_notes = figs.reference_lines(records)
    assert not ref_notes
    assert refs["oracle (val)"] == {m: runs["oracle"][m] for m in METRICS}
    assert refs["constant velocity"] == pytest.approx(runs["cv"])
    fig = figs.learning_figure(records, tmp_path / "out")
    assert fig.name == "learning" and fig.path == tmp_path / "out" / "fig_learning.png"
    assert fig.path.stat().st_size > 0 and "nolog" in (fig.note or "")


def test_the_legend_names_every_curve_and_line_once(
    runs: dict[str, Any], tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """The background panel has the heatmap's curve only: the legend is the figure's, with
    both models and every reference line, whichever panel drew them."""
    drawn: list[Any] = []
    save = figs.save_figure

    def keep(fig: Any, path: Path) -> Path:
        drawn.append(fig)
        return save(fig, path)

    monkeypatch.setattr(figs, "save_figure", keep)
    records = collect_runs([runs["root"]])
    figs.learning_figure(records, tmp_path)
    (fig,) = drawn
    (legend,) = fig.legends
    labels = [t.get_text() for t in legend.get_texts()]
    refs = figs.reference_lines(records)[0]
    assert {"oracle (val)", "constant velocity"} <= set(refs)
    curves = ["table2_output/heatmap n=800", "table2_output/regression k=6 n=800"]
    assert sorted(labels) == sorted([*curves, *refs])  # each once
    assert all(ax.get_legend() is None for ax in fig.axes)


def test_learning_curves_draw_the_heatmaps_background_per_epoch(
    runs: dict[str, Any], tmp_path: Path
) -> None:
    """Heatmap runs log ``val/background_mass`` per epoch: its curve is those values; the
    regression run has none, and the figure gets a fourth panel."""
    log = runs["root"] / "h0" / "logs" / "metrics.csv"
    frame = pd.read_csv(log)
    background = np.array([0.4, 0.3, 0.25])
    for epoch, value in enumerate(background):  # the epoch's val row (the first of that epoch)
        row = frame.index[(frame["epoch"] == epoch) & frame["val/MR_6"].notna()][0]
        frame.loc[row, "val/background_mass"] = value
    frame.to_csv(log, index=False)
    (tmp_path / "h").mkdir()
    shutil.copytree(runs["root"] / "h0", tmp_path / "h" / "h0")
    shutil.copytree(runs["root"] / "r0", tmp_path / "h" / "r0")
    records = collect_runs([tmp_path / "h"])
    by = _by_label(figs.learning_curves(records)[0])
    np.testing.assert_allclose(
        by["table2_output/heatmap n=800"].mean["background_mass"], background
    )
    assert "background_mass" not in by["table2_output/regression k=6 n=800"].mean
    fig = figs.learning_figure(records, tmp_path / "out")
    assert fig.path is not None and fig.path.stat().st_size > 0


def _scaling_runs(root: Path, rng: np.random.Generator) -> dict[tuple[str, int], list[float]]:
    """data_scaling sweep runs (two seeds at 2000, one at 8000), the table2_output runs of the
    same world (32,000 sequences: the whole-training-set point, two seeds) and one of another
    world (20,000: not drawn); returns the val MR_6 of each (model, n) drawn."""
    mr6: dict[tuple[str, int], list[float]] = {}
    for head in ("heatmap", "regression"):
        for i, (n, seed) in enumerate(((2000, 0), (2000, 1), (8000, 0))):
            val = _val(rng)
            run = write_train_run(root / f"{head}{i}", head, "data_scaling", seed, val)
            _set_config(run, max_train_samples=n, source={"n_train": 32000})
            if head == "regression" and n == 2000:  # trained fewer steps (no fill_epoch)
                metrics = json.loads((run / "metrics.json").read_text())
                (run / "metrics.json").write_text(json.dumps({**metrics, "global_step": 250}))
            mr6.setdefault((head, n), []).append(val["MR_6"])
        for seed in (0, 1):
            val = _val(rng)
            run = write_train_run(root / f"{head}_t2_{seed}", head, "table2_output", seed, val)
            _set_config(run, source={"n_train": 32000})
            mr6.setdefault((head, 32000), []).append(val["MR_6"])
        run = write_train_run(root / f"{head}_other", head, "table2_output", 0, _val(rng))
        _set_config(run, source={"n_train": 20000}, name="synth_av2")
    return mr6


def test_data_scaling_points_are_the_runs_values(tmp_path: Path) -> None:
    rng = np.random.default_rng(1)
    mr6 = _scaling_runs(tmp_path / "runs", rng)
    records = collect_runs([tmp_path / "runs"])
    curves, notes = figs.scaling_curves(records)
    assert notes == [
        "heatmap n=32000: the table2_output runs",
        "regression n=32000: the table2_output runs",
        "regression: the points trained 2, 250 steps, not the same: the curve mixes more data "
        "with more steps (data.fill_epoch=true gives each the whole set's)",
    ]
    by = _by_label(curves)
    for head in ("heatmap", "regression"):
        np.testing.assert_array_equal(by[head].x, [2000, 8000, 32000])
        expected = [np.mean(mr6[(head, n)]) for n in (2000, 8000, 32000)]
        np.testing.assert_allclose(by[head].mean["MR_6"], expected)
        np.testing.assert_allclose(by[head].high["MR_6"][0], max(mr6[(head, 2000)]))
        np.testing.assert_allclose(by[head].low["MR_6"][2], min(mr6[(head, 32000)]))
    fig = figs.data_scaling_figure(records, tmp_path / "out")
    assert fig.path == tmp_path / "out" / "fig_data_scaling.png" and fig.path.is_file()
    assert "no oracle" in (fig.note or "")  # no evaluation: a note, not a crash


def test_scaling_lines_decide_the_last_step_in_data_beyond_noise(tmp_path: Path) -> None:
    """The diagnostics' data-scaling line: the points' means, and the last step in data
    (8,000 -> 32,000) decided against two binomial SEs over the 2,000 val scenes plus the
    32k seeds' spread, computed here with numpy."""
    rates = {
        (2000, 0): (0.70, 0.200),
        (8000, 0): (0.60, 0.0560),
        (32000, 0): (0.54, 0.055),
        (32000, 1): (0.55, 0.050),
        (32000, 2): (0.53, 0.060),
    }
    for i, ((n, seed), (mr1, mr6)) in enumerate(rates.items()):
        sweep = "data_scaling" if n < 32000 else "table2_output"
        val = {"MR_1": mr1, "MR_6": mr6, "minFDE_6": 1.0 + mr6}
        run = write_train_run(tmp_path / "runs" / f"h{i}", "heatmap", sweep, seed, val)
        _set_config(run, max_train_samples=n if n < 32000 else None,
                    source={"n_train": 32000, "n_val": 2000})  # fmt: skip
        metrics = json.loads((run / "metrics.json").read_text())
        (run / "metrics.json").write_text(json.dumps({**metrics, "global_step": 4000}))
    records = collect_runs([tmp_path / "runs"])
    (line,) = figs.scaling_lines(records)  # no regression run: no regression line
    assert line.startswith("- Data scaling, heatmap (val, final checkpoint; each point 4000 "
                           "steps): at 2,000 / 8,000 / 32,000 training sequences MR_1 70.0% / "
                           "60.0% / 54.0%; MR_6 20.0% / 5.6% / 5.5%; minFDE_6 1.20 m")  # fmt: skip

    def two_se(p8: float, seeds: list[float]) -> float:
        p32 = float(np.mean(seeds))
        var32 = p32 * (1 - p32) / 2000 + np.var(seeds, ddof=1) / len(seeds)
        return 2 * float(np.sqrt(p8 * (1 - p8) / 2000 + var32))

    mr1 = two_se(0.60, [0.54, 0.55, 0.53])
    mr6 = two_se(0.056, [0.055, 0.050, 0.060])
    assert f"MR_1 -6.0 points (2 SE {100 * mr1:.1f}, beyond noise)" in line
    assert f"MR_6 -0.1 points (2 SE {100 * mr6:.1f}, within noise)" in line
    assert figs.scaling_lines([r for r in records if r.sweep != "data_scaling"]) == []


def test_sample_count_falls_back_to_the_world_size(tmp_path: Path) -> None:
    run = write_train_run(tmp_path / "a", "heatmap", None, 0, _val(np.random.default_rng(2)))
    assert read_run(run).train_samples is None  # neither key: unknown
    _set_config(run, max_train_samples=None, source={"n_train": 800})
    assert read_run(run).train_samples == 800
    _set_config(run, max_train_samples=2000)
    assert read_run(run).train_samples == 2000


def test_missing_pieces_are_notes_not_crashes(runs: dict[str, Any], tmp_path: Path) -> None:
    records = [r for r in collect_runs([runs["root"]]) if r.kind == "train"]
    records = [r for r in records if r.model != "constant_velocity"]
    fig = figs.learning_figure(records, tmp_path / "out")
    assert fig.path is not None and fig.path.is_file()
    assert "no oracle" in (fig.note or "") and "no constant velocity" in (fig.note or "")
    for make, name in ((figs.learning_figure, "learning"),
                       (figs.data_scaling_figure, "data_scaling")):  # fmt: skip
        empty = make([], tmp_path / "empty")
        assert empty.name == name and empty.path is None and empty.note


def test_the_report_lists_both_figures(runs: dict[str, Any], tmp_path: Path) -> None:
    report = build_report([runs["root"]], tmp_path / "report", with_qualitative=False)
    names = [f.name for f in report.figures]
    assert names[-2:] == ["learning", "data_scaling"] and "training" in names
    text = report.readme.read_text()
    assert "![learning](fig_learning.png)" in text
    assert "![data_scaling](fig_data_scaling.png)" in text


def test_training_loss_keeps_the_resumed_attempts_rows() -> None:
    """A log resumed from a checkpoint at step 20 repeats steps 20-30 (logged after that
    checkpoint by the attempt that was killed): one row per step, the later attempt's."""
    log = pd.DataFrame({
        "epoch": [0, 0, 0, 0, 0, 0, 0, 0],
        "step": [0, 10, 20, 30, 19, 20, 30, 40],
        "train/loss": [5.0, 4.0, 3.0, 2.0, np.nan, 3.5, 2.5, 1.5],
        "val/MR_6": [np.nan, np.nan, np.nan, np.nan, 0.4, np.nan, np.nan, np.nan],
    })  # fmt: skip
    rows = figs.train_rows(log)
    assert rows is not None
    assert rows["step"].tolist() == [0, 10, 20, 30, 40]
    assert rows["train/loss"].tolist() == [5.0, 4.0, 3.5, 2.5, 1.5]
    assert figs.train_rows(log.drop(columns="train/loss")) is None


def test_no_oracle_note_says_why_when_only_regression_was_scored(tmp_path: Path) -> None:
    """A regression model's evaluation has no oracle (the references are rasterized on a
    heatmap head's grid): the note says so, not that nothing was evaluated."""
    rng = np.random.default_rng(5)
    train = write_train_run(tmp_path / "runs" / "r0", "regression", 6, 0, _val(rng))
    ev = tmp_path / "runs" / "eval"
    metrics = write_eval_run(ev, train, "regression", 0, rng)
    metrics["oracle"] = None  # what evaluate writes for a model without a heatmap grid
    (ev / "metrics.json").write_text(json.dumps(metrics))
    refs, notes = figs.reference_lines(collect_runs([tmp_path / "runs"]))
    assert not [k for k in refs if k.startswith("oracle")]
    assert any("none of the 1 evaluations" in n and "heatmap model" in n for n in notes)
    assert not any("no evaluation on the synthetic world" in n for n in notes)


def _write_epochs(run: Path, per_epoch: list[tuple[float, float]]) -> None:
    """A CSV log whose epoch e validated MR_1, MR_6 = per_epoch[e] (after its training rows)."""
    rows: list[dict[str, float]] = []
    for epoch, (mr1, mr6) in enumerate(per_epoch):
        rows.append({"epoch": epoch, "step": 2 * epoch, "train/loss": 1.0})
        rows.append({"epoch": epoch, "step": 2 * epoch + 1, "val/MR_1": mr1, "val/MR_6": mr6,
                     "val/minFDE_6": 1.0})  # fmt: skip
    (run / "logs").mkdir()
    pd.DataFrame(rows).to_csv(run / "logs" / "metrics.csv", index=False)


def test_learning_lines_judge_the_last_epoch_against_two_standard_errors(tmp_path: Path) -> None:
    """The diagnostics' learning-curve lines: the last epoch's change of MR_1 and MR_6 (the
    seeds' mean change) against two SEs (binomial over the 2,000 val scenes at both epochs
    plus the spread of the seeds' changes), computed here with numpy; a falling, a flat, a
    rising and an unfinished curve."""
    curves = {  # sweep -> runs -> (MR_1, MR_6) per epoch
        "falling": [[(0.70, 0.20), (0.60, 0.100), (0.55, 0.060)],
                    [(0.70, 0.20), (0.62, 0.110), (0.56, 0.068)]],
        "flat": [[(0.70, 0.20), (0.56, 0.061), (0.55, 0.060)]],
        "rising": [[(0.70, 0.20), (0.50, 0.040), (0.51, 0.070)]],
        "stopped": [[(0.70, 0.20), (0.60, 0.100)]],
    }  # fmt: skip
    for sweep, members in curves.items():
        for seed, per_epoch in enumerate(members):
            error = "killed" if sweep == "stopped" else None
            val = None if error else {"MR_1": per_epoch[-1][0], "MR_6": per_epoch[-1][1]}
            run = write_train_run(tmp_path / "runs" / f"{sweep}{seed}", "heatmap", sweep, seed,
                                  val, error=error)  # fmt: skip
            _set_config(run, source={"n_train": 32000, "n_val": 2000})
            _write_epochs(run, per_epoch)
    lines = {line.split(" (val")[0]: line for line in figs.learning_lines(
        collect_runs([tmp_path / "runs"]))}  # fmt: skip
    assert set(lines) == {f"- Learning curve, {s}/heatmap n=32000" for s in curves}

    def two_se(before: list[float], last: list[float]) -> float:
        b, a = np.array(before), np.array(last)
        var = sum(p * (1 - p) / 2000 for p in (b.mean(), a.mean()))
        if len(b) > 1:
            var += np.var(a - b, ddof=1) / len(b)
        return 2 * float(np.sqrt(var))

    falling = lines["- Learning curve, falling/heatmap n=32000"]
    assert falling.startswith("- Learning curve, falling/heatmap n=32000 (val, 2 runs, 3 epochs): "
                              "MR_6 per epoch 20.0% / 10.5% / 6.4%.")  # fmt: skip
    se1, se6 = two_se([0.60, 0.62], [0.55, 0.56]), two_se([0.10, 0.11], [0.06, 0.068])
    assert f"MR_1 -5.5 points (2 SE {100 * se1:.1f}, beyond noise)" in falling
    assert f"MR_6 -4.1 points (2 SE {100 * se6:.1f}, beyond noise)" in falling
    assert falling.endswith("still falling when training stopped (a longer schedule would gain).")
    flat = lines["- Learning curve, flat/heatmap n=32000"]
    assert f"MR_6 -0.1 points (2 SE {100 * two_se([0.061], [0.060]):.1f}, within noise)" in flat
    assert flat.endswith("flat at this resolution (no change beyond noise).")
    rising = lines["- Learning curve, rising/heatmap n=32000"]
    assert f"MR_6 +3.0 points (2 SE {100 * two_se([0.04], [0.07]):.1f}, beyond noise)" in rising
    assert "rising: it overfits its last epoch" in rising
    assert lines["- Learning curve, stopped/heatmap n=32000"].endswith("unfinished; not judged.")

"""Figures over training, from run records (metrics.json, config.yaml and CSV logs only).

* training curves: train loss and validation MR_6 / minFDE_6 from ``logs/metrics.csv``;
* learning curves: val MR_1, MR_6, minFDE_6 per epoch, heatmap and regression, beside the
  oracle and constant velocity, and the heatmap runs' background mass per epoch;
* data scaling: final val MR_1, MR_6, minFDE_6 against the number of training samples.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pandas as pd  # noqa: E402
from matplotlib.ticker import MaxNLocator, NullLocator  # noqa: E402

from home_lab.reporting.cells import SCALING_SWEEP  # noqa: E402
from home_lab.reporting.collect import RunRecord, read_log  # noqa: E402
from home_lab.reporting.figures import Figure, run_labels, save_figure  # noqa: E402


def train_rows(frame: pd.DataFrame) -> pd.DataFrame | None:
    """The training-loss rows of a CSV log, one per step in step order (None: no such rows).

    A run resumed from ``last.ckpt`` logs again the steps its earlier attempt had logged after
    that checkpoint; the later attempt's row is the one the run continued from, so it wins."""
    if "train/loss" not in frame:
        return None
    t = frame.dropna(subset=["train/loss"])
    return t.drop_duplicates("step", keep="last").sort_values("step", kind="stable")


def training_figure(records: Sequence[RunRecord], out: Path) -> Figure:
    """Train loss per step and validation MR_6 per epoch of every training run with a log."""
    runs = [r for r in records if r.kind == "train" and r.model != "completion"]
    logs: list[tuple[RunRecord, pd.DataFrame]] = []
    for r in runs:
        frame = read_log(r.path)
        if frame is not None:
            logs.append((r, frame))
    if not logs:
        return Figure("training", None, "no training run with logs/metrics.csv")
    fig, (ax, bx) = plt.subplots(1, 2, figsize=(10, 4))
    for run, frame in logs:
        name = f"{run.sweep or '-'}/{run.model}" + (f" k={run.num_modes}" if run.num_modes else "")
        t = train_rows(frame)
        if t is not None:
            ax.plot(t["step"], t["train/loss"], label=name, lw=1)
        if "val/MR_6" in frame:
            v = frame.dropna(subset=["val/MR_6"]).drop_duplicates("epoch")
            bx.plot(v["epoch"], 100 * v["val/MR_6"], "o-", label=name)
    ax.set(xlabel="step", ylabel="training loss", yscale="log", title="training loss")
    bx.set(xlabel="epoch", ylabel="val MR$_6$ (%)", title="validation MR$_6$")
    for a in (ax, bx):
        if a.get_legend_handles_labels()[0]:
            a.legend(fontsize=6)
    return Figure("training", save_figure(fig, out / "fig_training.png"), None, run_labels(runs))


# Learning curves and data scaling (issue 11): val MR_1 / MR_6 / minFDE_6 of the heatmap and
# the regression (K = 6) training runs, beside the oracle and constant velocity.

CURVE_METRICS: tuple[str, ...] = ("MR_1", "MR_6", "minFDE_6")
#: The learning curves add the heatmap's background mass per epoch (heatmap runs log it).
LEARNING_METRICS: tuple[str, ...] = (*CURVE_METRICS, "background_mass")
CURVE_MODELS: tuple[str, ...] = ("heatmap", "regression")
#: Its whole-training-set point: Table II's runs of the same scale (not trained twice).
FULL_DATA_SWEEP = "table2_output"


@dataclass
class Curve:
    """One line of a curve figure: the mean over the runs (seeds) of a group, and their range.

    Attributes:
        label: the legend entry.
        x: (P,) epochs (learning curves) or training-sample counts (data scaling).
        mean / low / high: metric -> (P,) mean, min and max over the runs (metrics.json units:
            miss rates as fractions, distances in metres; NaN where no run has the point).
        runs: the runs behind it.
    """

    label: str
    x: np.ndarray
    mean: dict[str, np.ndarray]
    low: dict[str, np.ndarray]
    high: dict[str, np.ndarray]
    runs: tuple[str, ...]


def _curve(
    label: str, points: pd.DataFrame, runs: Sequence[RunRecord], metrics: Sequence[str]
) -> Curve:
    """``points`` (columns ``x`` and the metrics): one row per run and x."""
    stats = points.groupby("x").agg(["mean", "min", "max"]).sort_index()
    cols = [m for m in metrics if m in points]
    return Curve(
        label,
        stats.index.to_numpy(),
        {m: stats[(m, "mean")].to_numpy(float) for m in cols},
        {m: stats[(m, "min")].to_numpy(float) for m in cols},
        {m: stats[(m, "max")].to_numpy(float) for m in cols},
        run_labels(runs),
    )


def curve_runs(records: Sequence[RunRecord], model: str) -> list[RunRecord]:
    """The training runs of ``model`` a curve figure draws (regression: K = 6 only)."""
    return [
        r for r in records if r.kind == "train" and r.model == model and r.num_modes in (None, 6)
    ]


def reference_lines(records: Sequence[RunRecord]) -> tuple[dict[str, dict[str, float]], list[str]]:
    """The horizontal lines: ``oracle`` and ``observable`` (their ``mr`` numbers in the first
    evaluation on the synthetic world that has the oracle, val split preferred) and
    ``constant velocity`` (the mean val metrics of the ``constant_velocity`` training runs);
    the notes say which are missing."""
    refs: dict[str, dict[str, float]] = {}
    notes: list[str] = []
    synth = [r for r in records if r.kind == "evaluation" and r.ok and r.data == "synth"]
    evs = [e for e in synth if isinstance((e.metrics.get("oracle") or {}).get("mr"), dict)]
    evs.sort(key=lambda e: e.metrics.get("split") != "val")
    if evs:
        split = evs[0].metrics.get("split", "?")
        for name in ("oracle", "observable"):
            mr = (evs[0].metrics.get(name) or {}).get("mr")
            if isinstance(mr, dict):
                refs[f"{name} ({split})"] = {m: float(mr[m]) for m in CURVE_METRICS if m in mr}
    elif synth:  # the references are rasterized on the model's heatmap grid
        notes.append(
            f"no oracle: none of the {len(synth)} evaluations on the synthetic world has "
            "oracle numbers (they are scored beside a heatmap model only)"
        )
    else:
        notes.append(
            "no oracle: no evaluation on the synthetic world (python -m home_lab.evaluate)"
        )
    cv = [r for r in records if r.kind == "train" and r.ok and r.model == "constant_velocity"]
    cv_mean = {}
    for m in CURVE_METRICS:
        found = [(r.metrics.get("val") or {}).get(f"val/{m}") for r in cv]
        numbers = [float(v) for v in found if v is not None]
        if numbers and len(numbers) == len(found):
            cv_mean[m] = float(np.mean(numbers))
    if cv_mean:
        refs["constant velocity"] = cv_mean
    else:
        notes.append(
            "no constant velocity: no run of python -m home_lab.train model=constant_velocity"
        )
    return refs, notes


def _group_label(run: RunRecord, n: int | None) -> str:
    name = f"{run.sweep or '-'}/{run.model}" + (f" k={run.num_modes}" if run.num_modes else "")
    return name + (f" n={n}" if n is not None else "")


def _epoch_points(frame: pd.DataFrame) -> pd.DataFrame:
    """Columns ``x`` (epoch) and the metrics logged of a CSV log: the first val row of each
    epoch that trained (the fit's; the re-validation of the best checkpoint after the fit,
    logged at the epoch after the last, is left out)."""
    cols = {f"val/{m}": m for m in LEARNING_METRICS if f"val/{m}" in frame}
    v = frame.dropna(subset=list(cols), how="all").drop_duplicates("epoch")
    if "train/loss" in frame:  # the epochs that trained (constant velocity has none: keep all)
        trained = frame.dropna(subset=["train/loss"])["epoch"].unique()
        if len(trained):
            v = v[v["epoch"].isin(trained)]
    return v[["epoch", *cols]].rename(columns={"epoch": "x", **cols})


def _learning_groups(
    records: Sequence[RunRecord],
) -> tuple[dict[str, list[tuple[RunRecord, pd.DataFrame]]], list[str]]:
    """The per-epoch val points (:func:`_epoch_points`) of each training run a learning curve
    draws, grouped by sweep, model, K and training-sample count; and the runs left out."""
    groups: dict[str, list[tuple[RunRecord, pd.DataFrame]]] = {}
    notes: list[str] = []
    missing: list[str] = []
    for model in CURVE_MODELS:
        for run in curve_runs(records, model):
            frame = read_log(run.path)
            if frame is None or not any(f"val/{m}" in frame for m in CURVE_METRICS):
                missing.append(run.label())
                continue
            label = _group_label(run, run.train_samples)
            groups.setdefault(label, []).append((run, _epoch_points(frame)))
    if missing:
        notes.append(f"{len(missing)} run(s) without val metrics in logs/metrics.csv "
                     f"(e.g. {missing[0]})")  # fmt: skip
    return groups, notes


def learning_curves(records: Sequence[RunRecord]) -> tuple[list[Curve], list[str]]:
    """Val MR_1 / MR_6 / minFDE_6 per epoch from ``logs/metrics.csv``: one curve per sweep,
    model, K and training-sample count (its seeds averaged; a label says how many of them are
    unfinished, still training or stopped); and the runs left out."""
    groups, notes = _learning_groups(records)
    curves = []
    for label, members in groups.items():
        unfinished = sum(not r.ok for r, _ in members)
        if unfinished:  # still training or stopped: its last epochs are still to come
            label += f" ({unfinished} of {len(members)} unfinished)"
        points = pd.concat([p for _, p in members])
        curves.append(_curve(label, points, [r for r, _ in members], LEARNING_METRICS))
    return curves, notes


def _draw_metric(ax: plt.Axes, metric: str, curves: Sequence[Curve], refs: dict) -> None:
    scale = 1.0 if metric.startswith("minFDE") else 100.0  # miss rates, mass: percent
    for i, c in enumerate(curves):
        if metric not in c.mean:
            continue
        colour = f"C{i}"
        ax.plot(c.x, scale * c.mean[metric], "o-", color=colour, label=c.label, ms=3)
        if len(c.runs) > 1:
            ax.fill_between(c.x, scale * c.low[metric], scale * c.high[metric], color=colour,
                            alpha=0.2, lw=0)  # fmt: skip
    for (name, values), style in zip(refs.items(), ("--", "-.", ":"), strict=False):
        if metric in values:
            ax.axhline(scale * values[metric], ls=style, color="k", lw=1, label=name)
    unit = "(%)" if scale == 100.0 else "(m)"
    if metric == "background_mass":  # not a leaderboard metric: say what it is
        ax.set(ylabel=f"heatmap mass > 5 m from truth and modes {unit}",
               title="validation background mass")  # fmt: skip
        return
    ax.set(ylabel=f"val {metric.replace('_', '$_')}$ {unit}", title=f"validation {metric}")


def legend_entries(axes: Sequence[plt.Axes]) -> dict[str, Any]:
    """Label -> handle of every labelled line of ``axes``, each label once, in drawing order."""
    entries: dict[str, Any] = {}
    for ax in axes:
        for handle, label in zip(*ax.get_legend_handles_labels(), strict=True):
            entries.setdefault(label, handle)
    return entries


def _curve_figure(name: str, curves: list[Curve], refs: dict, xlabel: str, log_x: bool,
                  path: Path, notes: list[str],
                  metrics: Sequence[str] = CURVE_METRICS) -> Figure:  # fmt: skip
    metrics = [m for m in metrics if m in CURVE_METRICS or any(m in c.mean for c in curves)]
    fig, axes = plt.subplots(1, len(metrics), figsize=(5 * len(metrics), 4))
    for ax, metric in zip(axes, metrics, strict=True):
        _draw_metric(ax, metric, curves, refs)
        ax.set(xlabel=xlabel)
        ax.set_ylim(bottom=0)  # rates, distances and masses: a zero-based axis, no zoomed dips
        if log_x:  # ticks at the sample counts drawn
            xs = sorted({int(x) for c in curves for x in c.x})
            ax.set_xscale("log")
            ax.set_xticks(xs, [f"{x:,}" for x in xs])
            ax.xaxis.set_minor_locator(NullLocator())
        else:
            ax.xaxis.set_major_locator(MaxNLocator(integer=True))
    entries = legend_entries(axes)
    if entries:  # one legend for every panel, below them (a panel may lack a curve or a line)
        fig.legend(
            list(entries.values()), list(entries), loc="upper center", fontsize=7,
            bbox_to_anchor=(0.5, 0.0), ncols=min(len(entries), 4), frameon=False,
        )  # fmt: skip
    runs = tuple(r for c in curves for r in c.runs)
    note = "partial: " + "; ".join(notes) if notes else None
    return Figure(name, save_figure(fig, path), note, runs)


def learning_figure(records: Sequence[RunRecord], out: Path) -> Figure:
    """Val MR_1, MR_6, minFDE_6 per epoch of the heatmap and regression training runs (seeds:
    mean and min-max band), with the oracle and constant velocity as horizontal lines."""
    curves, notes = learning_curves(records)
    if not curves:
        why = "; ".join(notes) or "no heatmap or regression training run"
        return Figure("learning", None, f"no learning curves: {why}")
    refs, ref_notes = reference_lines(records)
    path = out / "fig_learning.png"
    return _curve_figure(
        "learning", curves, refs, "epoch", False, path, notes + ref_notes, LEARNING_METRICS
    )


@dataclass
class ScalingPoints:
    """The runs one data-scaling curve draws: ``rows`` (``x`` = distinct training samples and
    the val metrics of each run's metrics.json), and the runs behind them, in the same order."""

    model: str
    rows: pd.DataFrame
    runs: list[RunRecord]


def scaling_points(records: Sequence[RunRecord]) -> tuple[list[ScalingPoints], list[str]]:
    """Final val MR_1 / MR_6 / minFDE_6 (``metrics.json``) against the training-sample count,
    one set per model: the ``data_scaling`` sweep's runs, and the ``table2_output`` runs of
    the same scale as its whole-training-set point (the same model: trained once, drawn in
    both), or every run when there is no sweep run."""
    points, notes = [], []
    for model in CURVE_MODELS:
        runs = [r for r in curve_runs(records, model) if r.ok]
        sweep = [r for r in runs if r.sweep == SCALING_SWEEP]
        if sweep:
            counts, scales = {r.train_samples for r in sweep}, {(r.scale, r.data) for r in sweep}
            whole = [r for r in runs if r.sweep == FULL_DATA_SWEEP
                     and (r.scale, r.data) in scales and r.train_samples not in counts]  # fmt: skip
            if whole:
                sizes = sorted({r.train_samples for r in whole if r.train_samples is not None})
                notes.append(f"{model} n={', '.join(map(str, sizes))}: the {FULL_DATA_SWEEP} runs")
            runs = sweep + whole
        elif runs:
            notes.append(f"{model}: no {SCALING_SWEEP} sweep run; every run drawn")
        rows, used = [], []
        for run in runs:
            n, val = run.train_samples, run.metrics.get("val") or {}
            if n is None:
                notes.append(f"{run.label()}: training-sample count unknown (config.yaml)")
                continue
            rows.append({"x": n, **{m: val.get(f"val/{m}", np.nan) for m in CURVE_METRICS}})
            used.append(run)
        if rows:
            points.append(ScalingPoints(model, pd.DataFrame(rows).astype(float), used))
            warning = steps_note(model, used)
            if warning:
                notes.append(warning)
    return points, notes


def scaling_curves(records: Sequence[RunRecord]) -> tuple[list[Curve], list[str]]:
    """:func:`scaling_points` as curves (seeds: mean and range), and the notes."""
    points, notes = scaling_points(records)
    return [_curve(p.model, p.rows, p.runs, CURVE_METRICS) for p in points], notes


def trained_steps(runs: Sequence[RunRecord]) -> list[int]:
    """The distinct optimizer steps the runs trained (``global_step`` of their metrics.json)."""
    return sorted({int(r.metrics["global_step"]) for r in runs if "global_step" in r.metrics})


def steps_note(model: str, runs: Sequence[RunRecord]) -> str | None:
    """None when every run of a data-scaling curve trained the same steps; else a warning
    that the curve mixes more data with more steps (a sweep run without ``data.fill_epoch``)."""
    steps = trained_steps(runs)
    if len(steps) < 2:
        return None
    return (f"{model}: the points trained {', '.join(map(str, steps))} steps, not the same: "
            "the curve mixes more data with more steps (data.fill_epoch=true gives each the "
            "whole set's)")  # fmt: skip


def scaling_lines(records: Sequence[RunRecord]) -> list[str]:
    """The data-scaling points in numbers, and whether the largest step in data still moves
    MR_1 and MR_6 beyond two standard errors (binomial over the val scenes, plus the seeds'
    spread where a point has several; unpaired, so conservative). Nothing without a
    ``data_scaling`` sweep run."""
    if not any(r.sweep == SCALING_SWEEP for r in records if r.kind == "train"):
        return []
    points, _ = scaling_points(records)
    lines = []
    for p in points:
        stats = p.rows.groupby("x")
        if stats.ngroups < 2:
            continue
        mean = stats.mean()
        xs = [int(x) for x in mean.index]
        values = "; ".join(f"{m} " + " / ".join(_fmt(m, v) for v in mean[m]) for m in CURVE_METRICS)
        steps = trained_steps(p.runs)
        trained = f"each point {steps[0]} steps" if len(steps) == 1 else (
            f"steps differ: {', '.join(map(str, steps))}")  # fmt: skip
        line = (f"- Data scaling, {p.model} (val, final checkpoint; {trained}): at "
                f"{' / '.join(f'{x:,}' for x in xs)} training sequences {values}.")  # fmt: skip
        a, b = xs[-2], xs[-1]
        moves = []
        for m in ("MR_1", "MR_6"):
            se = [_point_se(p, x, m) for x in (a, b)]
            if se[0] is None or se[1] is None:
                continue
            drop = float(mean[m].to_numpy(float)[-2] - mean[m].to_numpy(float)[-1])
            two_se = 2 * (se[0] ** 2 + se[1] ** 2) ** 0.5
            verdict = "beyond noise" if abs(drop) > two_se else "within noise"
            moves.append(f"{m} {100 * -drop:+.1f} points (2 SE {100 * two_se:.1f}, {verdict})")
        if moves:
            line += f" From {a:,} to {b:,}: {', '.join(moves)}."
        lines.append(line)
    return lines


def learning_lines(records: Sequence[RunRecord]) -> list[str]:
    """Whether each learning curve has flattened: its per-epoch val MR_6 (the seeds' mean) and
    how far its last epoch moved MR_1 and MR_6 (the mean over the seeds of each seed's change),
    against two standard errors: binomial over the val scenes at each of the two epochs
    (unpaired, so conservative: both are scored on the same scenes), plus the spread of the
    seeds' changes over their count. A curve whose runs have not all finished, or that has
    fewer than two epochs, says so instead."""
    groups, _ = _learning_groups(records)
    lines = []
    for label, members in groups.items():
        runs = [r for r, _ in members]
        points = pd.concat([p for _, p in members])
        epochs = sorted(points["x"].unique())
        head = f"- Learning curve, {label} (val, {len(runs)} run{'s' * (len(runs) > 1)}"
        if any(not r.ok for r in runs) or len(epochs) < 2:
            why = "unfinished" if any(not r.ok for r in runs) else "a single epoch"
            lines.append(f"{head}): {why}; not judged.")
            continue
        mr6 = points.groupby("x")["MR_6"].mean() if "MR_6" in points else pd.Series()
        per_epoch = " / ".join(_fmt("MR_6", mr6.get(e, np.nan)) for e in epochs)
        line = f"{head}, {len(epochs)} epochs): MR_6 per epoch {per_epoch}."
        scenes = {r.val_samples for r in runs}
        n = scenes.pop() if len(scenes) == 1 else None
        moves, signs = [], set()
        for m in ("MR_1", "MR_6"):
            pairs = np.array([
                [v.get(e, np.nan) for e in epochs[-2:]]
                for v in (p.set_index("x")[m] for _, p in members if m in p)
            ]).reshape(-1, 2)  # fmt: skip
            pairs = pairs[~np.isnan(pairs).any(axis=1)]  # (seeds, [before, last])
            if n is None or len(pairs) == 0:
                continue
            changes = pairs[:, 1] - pairs[:, 0]
            change = float(changes.mean())
            rates = pairs.mean(axis=0)
            var = float((rates * (1 - rates)).sum()) / n
            if len(changes) > 1:
                var += float(changes.var(ddof=1)) / len(changes)
            two_se = 2 * var**0.5
            beyond = abs(change) > two_se
            signs |= {np.sign(change)} if beyond else set()
            verdict = "beyond noise" if beyond else "within noise"
            moves.append(f"{m} {100 * change:+.1f} points (2 SE {100 * two_se:.1f}, {verdict})")
        if moves:
            verdict = "flat at this resolution (no change beyond noise)"
            if -1 in signs:
                verdict = "still falling when training stopped (a longer schedule would gain)"
            elif 1 in signs:
                verdict = (
                    "rising: it overfits its last epoch (the best-on-val checkpoint is scored)"
                )
            line += f" Its last epoch: {', '.join(moves)}: {verdict}."
        lines.append(line)
    return lines


def _fmt(metric: str, value: float) -> str:
    if np.isnan(value):
        return "-"
    return f"{value:.2f} m" if metric.startswith("minFDE") else f"{100 * value:.1f}%"


def _point_se(p: ScalingPoints, x: int, metric: str) -> float | None:
    """SE of a point's mean rate: binomial over the val scenes the runs were scored on
    (``val_samples``; the seeds share them), plus the seeds' variance over their count."""
    at = p.rows["x"] == x
    vals = p.rows.loc[at, metric].dropna().to_numpy(float)
    scenes = {r.val_samples for r, here in zip(p.runs, at, strict=True) if here}
    n = scenes.pop() if len(scenes) == 1 else None
    if len(vals) == 0 or n is None:
        return None
    rate = float(vals.mean())
    var = rate * (1 - rate) / n
    if len(vals) > 1:
        var += float(vals.var(ddof=1)) / len(vals)
    return var**0.5


def data_scaling_figure(records: Sequence[RunRecord], out: Path) -> Figure:
    """Final val MR_1, MR_6, minFDE_6 against the number of training samples (log x), heatmap
    and regression (seeds: mean and min-max band), with the oracle as a horizontal line."""
    curves, notes = scaling_curves(records)
    if not curves:
        why = "; ".join(notes) or f"no heatmap or regression training run ({SCALING_SWEEP} sweep)"
        return Figure("data_scaling", None, why)
    refs, ref_notes = reference_lines(records)
    refs = {k: v for k, v in refs.items() if k.startswith(("oracle", "observable"))}
    notes += [n for n in ref_notes if n.startswith("no oracle")]
    path = out / "fig_data_scaling.png"
    return _curve_figure("data_scaling", curves, refs, "training samples", True, path, notes)

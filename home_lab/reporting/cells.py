"""From run records to table cells: pick the runs of a row, read a metric, average seeds.

A row is a set of runs (one per seed) of one model, and one sampler label. A run's metrics for
a sampler come from its evaluation (``python -m home_lab.evaluate``, ``samplers[label]``); for
the MR sampler (the validation sampler of training) and for regression heads, the training
run's own ``metrics.json`` (``val/...``) serves when no evaluation exists. A cell averages the
runs that have the metric; a cell no run has is missing, with the reasons.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from home_lab.reporting.collect import RunRecord


@dataclass
class Cell:
    """One table cell.

    Attributes:
        value: mean over the runs that have the metric (metrics.json units), None if missing.
        values: the per-run values averaged.
        note: why it is missing (or which runs were left out), None if complete.
    """

    value: float | None
    values: list[float] = field(default_factory=list)
    note: str | None = None


def units(records: Sequence[RunRecord]) -> list[RunRecord]:
    """The experiment units: training runs, and evaluations of runs not found."""
    trained = {r.path.resolve() for r in records if r.kind == "train"}
    orphans = [
        r
        for r in records
        if r.kind == "evaluation" and (r.train_run is None or r.train_run.resolve() not in trained)
    ]
    return [r for r in records if r.kind == "train"] + orphans


def paper_records(records: Sequence[RunRecord]) -> list[RunRecord]:
    """The records whose numbers follow the paper's metric rules (Argoverse 1: the synthetic
    world in its layout, Argoverse 1 itself; a run that names no rules is kept): the figures,
    the claims and the oracle, calibration and diagnostics sections compare with the paper,
    so an Argoverse 2 run (6 s futures) never enters them; the AV2 table has its own."""
    return [r for r in records if r.rules in (None, "argoverse1")]


#: The data-scaling sweep: its runs train on parts of the training split (2k, 8k, 32k).
SCALING_SWEEP = "data_scaling"
#: Sweeps whose runs train on a subset of the training split: never a fallback for a row or a
#: figure of models trained on all of it (the data-scaling figure asks for them by name).
SUBSET_SWEEPS = (SCALING_SWEEP,)


def pick_runs(
    records: Sequence[RunRecord],
    model: str,
    sweeps: Sequence[str],
    num_modes: int | None = None,
) -> list[RunRecord]:
    """The runs of one row: those of ``model`` from the first of ``sweeps`` that has any.

    Falls back to runs of that model from any sweep (or none) but :data:`SUBSET_SWEEPS` when no
    preferred sweep has one;
    regression runs must have ``num_modes`` modes when it is given (6 for Table II). Of several
    folders of the same sweep, only the newest counts.
    """
    pool = [
        r
        for r in units(records)
        if r.model == model and (num_modes is None or r.num_modes in (None, num_modes))
    ]
    for sweep in sweeps:
        chosen = [r for r in pool if r.sweep == sweep]
        if chosen:
            return newest_sweep(chosen)
    return [r for r in pool if r.sweep not in SUBSET_SWEEPS]  # (trained on part of the data)


def unattributed(records: Sequence[RunRecord], sweeps: Sequence[str]) -> list[RunRecord]:
    """Failed or incomplete runs of ``sweeps`` whose model kind is unknown (no metrics.json):
    they may be the runs a row misses."""
    return [r for r in units(records) if not r.ok and r.model == "unknown" and r.sweep in sweeps]


def newest_sweep(runs: Sequence[RunRecord]) -> list[RunRecord]:
    """Of several Hydra sweep folders among ``runs``, for each seed the runs of the most recent
    folder that has that seed: a re-run of a seed replaces the older one instead of being
    averaged with it as if it were another seed, and a folder of other seeds (a reproduction
    run seed by seed, :mod:`home_lab.reporting.pack`) adds to it. A folder's time is the
    latest start its jobs recorded (``job_status.json``; a copied or checked-out folder keeps
    it), else its ``multirun.yaml``'s modification time."""
    dirs = {r.sweep_dir for r in runs if r.sweep_dir is not None}
    if len(dirs) <= 1:
        return list(runs)

    def when(d: Path) -> tuple[str, float, str]:
        started = [r.started for r in runs if r.sweep_dir == d and r.started]
        return (max(started, default=""), (d / "multirun.yaml").stat().st_mtime, str(d))

    newest: dict[int | None, Path] = {}
    for d in sorted(dirs, key=when):  # oldest first: a later folder replaces the seed's
        for seed in {r.seed for r in runs if r.sweep_dir == d}:
            newest[seed] = d
    return [r for r in runs if r.sweep_dir is None or newest.get(r.seed) == r.sweep_dir]


def sampler_order(label: str) -> tuple[int, str]:
    """Sort key of sampler labels in report tables: NMS, KMeans, MR, regression, then FDE L."""
    order = {"nms": 0, "kmeans": 1, "mr": 2, "regression": 3}
    return (order.get(label, 4), label)


def scored_scenes(ev: RunRecord) -> int:
    """The scenes an evaluation scored (those with a future; 0 when it records none)."""
    return int(ev.metrics.get("num_labelled") or ev.metrics.get("num_samples") or 0)


def evaluations(runs: Sequence[RunRecord]) -> list[RunRecord]:
    """The finished evaluations of ``runs`` (units), the test split first (the protocol scores
    it where it has futures), then the most scored scenes (a larger test split of the same
    world: ``test_scenes``), then the newest folder name first."""
    found = [e for r in runs for e in ([r] if r.kind == "evaluation" else r.evaluations) if e.ok]

    def key(e: RunRecord) -> tuple[bool, int, str]:
        return (e.metrics.get("split") == "test", scored_scenes(e), str(e.path))

    return sorted(found, key=key, reverse=True)


def metrics_evaluation(run: RunRecord, label: str) -> RunRecord | None:
    """The evaluation whose metrics :func:`run_metrics` reads for ``run`` under sampler
    ``label`` (None: none has them; the training run's own val metrics may serve)."""
    for ev in evaluations([run]):
        samplers = ev.metrics.get("samplers") or {}
        if label in samplers or (run.model == "regression" and "regression" in samplers):
            return ev
    return None


def metrics_source(run: RunRecord, label: str) -> RunRecord:
    """The record whose metrics.json a cell of ``run`` under ``label`` reads: its evaluation
    with that sampler, else the run itself."""
    return metrics_evaluation(run, label) or run


def scored_evaluations(runs: Sequence[RunRecord], label: str = "mr") -> list[RunRecord]:
    """The evaluation that the cells of each finished run under ``label`` read, one per run
    (per seed; the test split first): what the sections describing a model beyond its table
    cells (oracle, calibration, diagnostics) read, so that they describe the same runs."""
    found = [metrics_evaluation(r, label) for r in runs if r.ok]
    return sorted((e for e in found if e is not None), key=lambda e: (e.seed is None, e.seed or 0))


def sources(evs: Sequence[RunRecord]) -> str:
    """Where a section's numbers come from: one evaluation's metrics.json, or, for several
    (one per seed), that the numbers are their means, with the seeds and the runs."""
    names = ", ".join(f"`{e.label()}/metrics.json`" for e in evs)
    if len(evs) == 1:
        return f"From {names}"
    seeds = ", ".join(str(e.seed) for e in evs)
    return f"Mean of {len(evs)} models (seeds {seeds}), from {names}"


def mean_block(blocks: Sequence[Any], keys: Sequence[str]) -> dict[str, float]:
    """Per key, the mean of ``block[key]`` over the dicts of ``blocks`` that have a number
    there (other entries and keys no block has are left out)."""
    out: dict[str, float] = {}
    for key in keys:
        values = [float(b[key]) for b in blocks
                  if isinstance(b, dict) and isinstance(b.get(key), int | float)]  # fmt: skip
        if values:
            out[key] = sum(values) / len(values)
    return out


def scored_split(run: RunRecord, label: str) -> str:
    """The split a cell of ``run`` under ``label`` was scored on: its evaluation's, else
    ``val`` (the training run's own validation metrics)."""
    source = metrics_source(run, label)
    return str(source.metrics.get("split") or "val") if source.kind == "evaluation" else "val"


def split_words(splits: set[str]) -> str | None:
    """``{"test"}`` -> "test split", ``{"val"}`` -> "validation set", several -> "val and test
    splits"; None for none."""
    if not splits:
        return None
    if len(splits) > 1:
        return " and ".join(sorted(splits)) + " splits"
    (split,) = splits
    return "validation set" if split == "val" else f"{split} split"


def _evaluation(run: RunRecord, label: str) -> dict[str, Any] | None:
    ev = metrics_evaluation(run, label)
    if ev is None:
        return None
    samplers = ev.metrics.get("samplers") or {}
    return dict(samplers[label] if label in samplers else samplers["regression"])


def run_metrics(run: RunRecord, label: str) -> tuple[dict[str, Any] | None, str | None]:
    """(metrics of ``run`` under sampler ``label``, or None, and why not)."""
    if not run.ok:
        return None, f"{run.label()}: {run.status}: {run.error}"
    found = _evaluation(run, label)
    if found is not None:
        return found, None
    if run.kind == "train" and (label == "mr" or run.model in ("regression", "constant_velocity")):
        val = run.metrics.get("val") or {}
        return {k.removeprefix("val/"): v for k, v in val.items()}, None
    return (
        None,
        f"{run.label()}: no evaluation with sampler '{label}' (python -m home_lab.evaluate)",
    )


def lookup(metrics: dict[str, Any], key: str) -> float | None:
    """A metric by key; ``MR_k.3`` style keys read the per-k dicts (``MR_k["3"]``)."""
    if "." in key:
        group, k = key.split(".", 1)
        value = (metrics.get(group) or {}).get(k)
        if value is None and group in ("MR_k", "minFDE_k"):  # training runs: val/MR_3 etc.
            value = metrics.get(f"{group[:-2]}_{k}")
    else:
        value = metrics.get(key)
    if value is None:
        return None
    value = float(value)
    return None if math.isnan(value) else value


def cell(runs: Sequence[RunRecord], label: str, key: str) -> Cell:
    """The mean of metric ``key`` under sampler ``label`` over ``runs``, with missing reasons."""
    values: list[float] = []
    reasons: list[str] = []
    for run in runs:
        metrics, why = run_metrics(run, label)
        value = None if metrics is None else lookup(metrics, key)
        if value is None:
            reasons.append(why or f"{run.label()}: no '{key}' for sampler '{label}'")
        else:
            values.append(value)
    if not runs:
        reasons.append("no run of this row was found")
    if not values:
        return Cell(None, [], "; ".join(reasons))
    note = ("left out " + "; ".join(reasons)) if reasons else None
    return Cell(sum(values) / len(values), values, note)


def row(runs: Sequence[RunRecord], label: str, keys: Sequence[str]) -> list[Cell]:
    """The cells of one row."""
    return [cell(runs, label, key) for key in keys]


def cell_se(
    runs: Sequence[RunRecord], label: str, key: str, paired_with: str | None = None
) -> float | None:
    """Standard error of a cell's mean (or of its difference to ``paired_with``'s cell).

    Each evaluation records the scene-sampling SE of its means (``se``) and of its paired
    differences to the MR label on the same scenes (``se_vs_mr``); over several runs (seeds)
    the cell is their mean. Every seed is scored on the same scenes, so their sampling error
    is shared (a hard scene is hard for each seed) and does not shrink with the number of
    seeds; the seeds' spread adds to it: ``SE^2 = mean(se_i^2) + var(values) / n``, an upper
    bound (``var(values)`` also holds the part of the scenes' error that the seeds do not
    share). None if no run recorded an SE.
    """
    group = "se" if paired_with is None else f"se_vs_{paired_with}"
    ses: list[float] = []
    values: list[float] = []
    for run in runs:
        metrics, _ = run_metrics(run, label)
        se = None if metrics is None else lookup(metrics, f"{group}.{key}")
        if metrics is None or se is None:
            continue
        value = lookup(metrics, key)
        if paired_with is not None:
            ref, _ = run_metrics(run, paired_with)
            base = None if ref is None else lookup(ref, key)
            value = None if value is None or base is None else value - base
        if value is not None:
            ses.append(se)
            values.append(value)
    return seeds_se([s * s for s in ses], values)


def seeds_se(variances: Sequence[float], values: Sequence[float]) -> float | None:
    """Standard error of the mean over seeds of ``values`` whose scene-sampling variances
    are ``variances``: the seeds share the scenes, so that error does not average out, and
    their spread adds to it (``mean(variances) + var(values) / n``; :func:`cell_se`). None
    for no seed."""
    n = len(values)
    if n == 0:
        return None
    var = max(sum(variances) / n, 0.0)
    if n >= 2:
        mean = sum(values) / n
        var += sum((v - mean) ** 2 for v in values) / (n - 1) / n
    return math.sqrt(var)

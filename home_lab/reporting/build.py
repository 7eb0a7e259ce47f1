"""Build the whole report: collect runs -> ``out/*.tex``, ``out/fig_*.png``, ``out/README.md``.

    >>> build_report([Path("multirun"), Path("runs")], Path("reports"))  # doctest: +SKIP

``make demo`` ends with ``python -m home_lab.report runs=runs/demo out=reports/demo``.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

from home_lab.io import read_json, write_json, write_text
from home_lab.reporting import curves
from home_lab.reporting import figures as figs
from home_lab.reporting.cells import paper_records, pick_runs
from home_lab.reporting.collect import RunRecord, collect_runs
from home_lab.reporting.readme import render_readme
from home_lab.reporting.tables import HEATMAP_SWEEPS, TableResult, render_markdown, write_tables
from home_lab.version import code_version


@dataclass
class Report:
    """What :func:`build_report` wrote."""

    readme: Path
    tables: dict[str, TableResult]
    figures: list[figs.Figure]
    records: list[RunRecord]


def qualitative(
    records: Sequence[RunRecord], out: Path, scenes: Sequence[int], scene: Path | None = None
) -> figs.Figure:
    """The qualitative panels of the first heatmap training run with a checkpoint (its
    validation ``scenes``, and the Argoverse 2 scenario folder ``scene`` when given).

    Drawn panels are described in ``out/fig_qualitative.json`` (the sweep job, the scenes);
    a later report over the packed copies of the same job (which keep no checkpoints: a
    piece's report, a rebuild on a clone) keeps that figure rather than dropping it.
    """
    from home_lab.reporting.qualitative import qualitative_figure

    picked = [r for r in pick_runs(records, "heatmap", HEATMAP_SWEEPS) if r.kind == "train"]
    # A packed copy read beside its original (a piece's report redone from its work folder):
    # the newest-folder rule picks the copy, which has no checkpoints; the original is the same
    # job (its sweep, seed and recorded start), so the panels are drawn from its checkpoint.
    jobs = [_job(r) for r in picked if r.started]
    chosen = {r.path for r in picked}
    originals = [
        r for r in records
        if r.kind == "train" and r.model == "heatmap" and r.path not in chosen
        and _job(r) in jobs
    ]  # fmt: skip
    runs = [r for r in picked + originals if r.ok and any((r.path / "checkpoints").glob("*.ckpt"))]
    wanted: dict[str, object] = {"scenes": list(scenes), "scene": scene and scene.name}
    if not runs:  # (packed runs have no checkpoints: a piece without Table II's heatmap)
        return _earlier_qualitative(out, picked, wanted)
    try:
        path = qualitative_figure(runs[0].path, out, scenes, scene)
    except (OSError, ValueError, KeyError, RuntimeError) as exc:
        return figs.Figure("qualitative", None, f"{runs[0].label()}: {type(exc).__name__}: {exc}")
    write_json(out / QUALITATIVE_RECORD, {**_job(runs[0]), **wanted, "code": code_version()})
    return figs.Figure("qualitative", path, None, (runs[0].label(),))


#: Beside ``fig_qualitative.png``: the job and the scenes its panels were drawn from.
QUALITATIVE_RECORD = "fig_qualitative.json"


def _job(r: RunRecord) -> dict[str, object]:
    """The sweep job a run came from: its packed copy and its original share it."""
    return {"sweep": r.sweep, "seed": r.seed, "started": r.started}


def _earlier_qualitative(
    out: Path, picked: Sequence[RunRecord], wanted: dict[str, object]
) -> figs.Figure:
    """The ``fig_qualitative.png`` an earlier report drew in ``out`` when it shows ``wanted``
    (the same scenes) of one of the ``picked`` runs' jobs; else the figure, missing."""
    why = "no heatmap training run with a checkpoint"
    png, record = out / "fig_qualitative.png", out / QUALITATIVE_RECORD
    if not png.is_file():
        return figs.Figure("qualitative", None, why)
    drawn: dict[str, object] = {}
    if record.is_file():
        try:
            drawn = read_json(record)
        except ValueError as exc:
            why += f"; {exc}"
    same = [
        r for r in picked
        if r.started and {**_job(r), **wanted} == {k: drawn.get(k) for k in (*_job(r), *wanted)}
    ]  # fmt: skip
    if not same:  # kept, but not vouched for by this report
        why += "; the fig_qualitative.png in this folder is an earlier report's"
        return figs.Figure("qualitative", None, why)
    note = (
        f"drawn by an earlier report (code {drawn.get('code')}) from this job's checkpoint, "
        "which its copy here does not keep"
    )
    return figs.Figure("qualitative", png, note, (same[0].label(),))


def build_report(
    roots: Sequence[Path],
    out: Path,
    with_qualitative: bool = True,
    scenes: Sequence[int] = (0, 1, 2),
    report_cmd: str = "python -m home_lab.report",
    qualitative_scene: Path | None = None,
    records: Sequence[RunRecord] | None = None,
    drawn: figs.Figure | None = None,
) -> Report:
    """Collect the runs under ``roots`` and write every table, figure and the README to ``out``.

    Args:
        roots: folders holding run directories (searched recursively).
        out: report folder (created).
        with_qualitative: draw the qualitative panels (loads one heatmap checkpoint).
        scenes: validation scene indices of the qualitative panels.
        report_cmd: the command recorded in the README.
        qualitative_scene: an Argoverse 2 scenario folder drawn beside those scenes (e.g. the
            real sample scene ``tests/fixtures/av2_sample/<id>`` of a checkout); None: none.
        records: the runs, already collected (``roots`` then unused).
        drawn: the qualitative panels drawn before (by an earlier pass that had the
            checkpoints), kept instead of drawing them.
    """
    out.mkdir(parents=True, exist_ok=True)
    records = collect_runs(list(roots)) if records is None else list(records)
    version = code_version()
    tables = {t.spec.name: t for t in write_tables(records, out, version)}
    markdown = {name: render_markdown(t) for name, t in tables.items()}
    paper = paper_records(records)  # the figures compare with the paper: Argoverse 1 rules
    figures = [
        figs.tradeoff_figure(paper, out),
        figs.modalities_figure(paper, out),
        figs.calibration_figure(paper, out),
        curves.training_figure(paper, out),
        curves.learning_figure(paper, out),
        curves.data_scaling_figure(paper, out),
    ]
    if drawn is not None:
        figures.append(drawn)
    elif with_qualitative:
        figures.append(qualitative(paper, out, scenes, qualitative_scene))
    text = render_readme(tables, markdown, figures, records, report_cmd, version, out)
    readme = out / "README.md"
    write_text(readme, text)
    return Report(readme, tables, figures, records)

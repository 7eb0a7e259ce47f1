"""The paper's tables (I, II, III) from run records, as LaTeX and Markdown.

Each ``reports/<name>.tex`` holds a comment naming the runs (configs, seeds, overrides) and
code version behind every row, our table in the paper's layout (same rows, columns, bold
best values), the cells that are missing and why, and the paper's values in a second table.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path

from home_lab.io import write_text
from home_lab.reporting import paper_values as pv
from home_lab.reporting.cells import Cell, pick_runs, row, unattributed
from home_lab.reporting.collect import RunRecord
from home_lab.reporting.latex import Layout, comment_block, escape, format_value, tabular

#: Sweeps whose image-heatmap run the sampling tables and figures read, preferred first
#: (``sampling`` today; ``table3_sampling``, ``tradeoff``, ``table1``: runs of earlier versions).
HEATMAP_SWEEPS = ("sampling", "table3_sampling", "tradeoff", "table1", "table2_output")


@dataclass(frozen=True)
class RowSpec:
    """One row: its label cells, the model and sampler label it reads, preferred sweeps."""

    heads: tuple[str, ...]
    model: str
    sampler: str
    sweeps: tuple[str, ...]
    paper_key: str
    num_modes: int | None = None


@dataclass(frozen=True)
class TableSpec:
    """One paper table: layout, rows and the paper's values (row paper_key -> metrics)."""

    name: str
    layout: Layout
    rows: tuple[RowSpec, ...]
    paper: dict[str, dict[str, float]]
    paper_note: str


@dataclass
class TableResult:
    """A built table: cells per row, the runs behind each row."""

    spec: TableSpec
    cells: list[list[Cell]]
    runs: list[list[RunRecord]]
    notes: list[str] = field(default_factory=list)


K16 = r" & \multicolumn{2}{c|}{K=1} & \multicolumn{2}{c}{K=6}"
TABLE2 = TableSpec(
    name="table2_output",
    layout=Layout(
        caption="Ablation study on output representation (validation set)",
        label="tab:ablation_output",
        col_spec="l|c|c c|c c",
        header=("Bottleneck & Output" + K16, " & & minFDE & MR & minFDE & MR"),
        keys=("minFDE_1", "MR_1", "minFDE_6", "MR_6"),
    ),
    rows=(
        RowSpec(("Scalar", "Regression"), "regression", "mr", ("table2_output",), "regression", 6),
        RowSpec(
            ("Scalar", "Heatmap"),
            "scalar_bottleneck",
            "mr",
            ("table2_output",),
            "scalar_bottleneck",
        ),
        RowSpec(("Image", "Heatmap"), "heatmap", "mr", ("table2_output",), "heatmap"),
    ),  # fmt: skip
    paper=pv.TABLE2,
    paper_note="Argoverse 1 validation set, MR sampler",
)
TABLE3 = TableSpec(
    name="table3_sampling",
    layout=Layout(
        caption="Ablation study on trajectory sampling (validation set)",
        label="tab:ablation_sampling",
        col_spec="l|c c|c c",
        header=(
            r"Sampling & \multicolumn{2}{c|}{K=1} & \multicolumn{2}{c}{K=6}",
            " & minFDE & MR & minFDE & MR",
        ),
        keys=("minFDE_1", "MR_1", "minFDE_6", "MR_6"),
    ),
    rows=tuple(
        RowSpec((name,), "heatmap", label, HEATMAP_SWEEPS, label)
        for name, label in (
            ("Pixel ranking with NMS", "nms"),
            ("KMeans", "kmeans"),
            ("Ours (MR)", "mr"),
            ("Ours (FDE L=6)", "fde_L6"),
        )
    ),  # fmt: skip
    paper=pv.TABLE3,
    paper_note="Argoverse 1 validation set, one image-heatmap model",
)
TABLE1 = TableSpec(
    name="table1",
    layout=Layout(
        caption="HOME in the Argoverse leaderboard layout (validation set)",
        label="tab:argo_val",
        col_spec="l|c c c|c c c c c",
        header=(
            r" & \multicolumn{3}{c|}{K=1} & \multicolumn{5}{c}{K=6}",
            " & minADE & minFDE & MR & minADE & minFDE & p-minADE & p-minFDE & MR",
        ),
        keys=(
            "minADE_1",
            "minFDE_1",
            "MR_1",
            "minADE_6",
            "minFDE_6",
            "p_minADE_6",
            "p_minFDE_6",
            "MR_6",
        ),
    ),
    rows=(
        RowSpec(
            ("Ours-HOME (FDE L=4)",), "heatmap", "fde_L4", ("table1",) + HEATMAP_SWEEPS, "fde_L4"
        ),
        RowSpec(("Ours-HOME (MR)",), "heatmap", "mr", ("table1",) + HEATMAP_SWEEPS, "mr"),
    ),  # fmt: skip
    paper=pv.TABLE1,
    paper_note="Argoverse 1 TEST set (leaderboard; its server is gone, ours is on val)",
)
TABLES = (TABLE2, TABLE3, TABLE1)


def build_table(records: Sequence[RunRecord], spec: TableSpec) -> TableResult:
    """Cells of ``spec`` from the run records (missing cells keep their reasons)."""
    cells, runs, notes = [], [], []
    for r in spec.rows:
        chosen = pick_runs(records, r.model, r.sweeps, r.num_modes)
        cells.append(row(chosen, r.sampler, spec.layout.keys))
        runs.append(chosen)
        reasons = sorted({c.note for c in cells[-1] if c.note})
        if not chosen:
            reasons += [f"maybe {u.label()} (model unknown): {u.status}: {u.error}"
                        for u in unattributed(records, r.sweeps)]  # fmt: skip
        notes += [f"{' '.join(r.heads)}: {why}" for why in reasons]
    return TableResult(spec, cells, runs, notes)


def _provenance(result: TableResult, code_version: str) -> list[str]:
    lines = [
        f"Generated by `python -m home_lab.report` (code {code_version}); do not edit.",
        f"{result.spec.layout.caption}: built only from the runs' metrics.json.",
        "Values: mean over the runs (seeds) of each row; MR in percent; distances in metres.",
    ]
    for spec, runs in zip(result.spec.rows, result.runs, strict=True):
        lines.append(f"row '{' '.join(spec.heads)}' (sampler {spec.sampler}):")
        if not runs:
            lines.append("  no run found")
        for run in runs:
            evs = ", ".join(f"{e.label()} (git {e.git})" for e in run.evaluations) or "none"
            lines.append(
                f"  run {run.label()} [{run.status}] sweep={run.sweep} model={run.model} "
                f"seed={run.seed} data={run.data} config={run.label()}/config.yaml "
                f"overrides={' '.join(run.overrides) or '-'} evaluations={evs}"
            )
    return lines


def render_tex(result: TableResult, code_version: str) -> str:
    """The .tex text: provenance comment, our table, missing notes, the paper's table."""
    spec = result.spec
    heads = [[escape(h) for h in r.heads] for r in spec.rows]
    ours = [[c.value for c in cells] for cells in result.cells]
    paper = [[spec.paper[r.paper_key].get(k) for k in spec.layout.keys] for r in spec.rows]
    paper_layout = Layout(
        caption=f"{spec.layout.caption}: the paper's values ({spec.paper_note})",
        label=spec.layout.label + "_paper",
        col_spec=spec.layout.col_spec,
        header=spec.layout.header,
        keys=spec.layout.keys,
    )
    parts = [comment_block(_provenance(result, code_version)), tabular(spec.layout, heads, ours)]
    if result.notes:
        parts.append(comment_block(["Missing or partial cells (--):", *result.notes]))
        parts.append(
            r"\par\noindent{\footnotesize Missing cells (--): "
            + escape("; ".join(result.notes))
            + "}"
        )
    parts += [comment_block([f"The paper's values: {pv.PAPER_CITATION}"])]
    parts.append(tabular(paper_layout, heads, paper))
    return "\n\n".join(parts) + "\n"


def render_markdown(result: TableResult) -> str:
    """A Markdown version (ours beside the paper's value in each cell) for the README."""
    spec = result.spec
    keys = spec.layout.keys
    cols = ["row", *(f"{k} (ours / paper)" for k in keys)]
    lines = ["| " + " | ".join(cols) + " |", "|---" + "|---:" * len(keys) + "|"]
    for r, cells in zip(spec.rows, result.cells, strict=True):
        paper = spec.paper[r.paper_key]
        text = [f"{format_value(k, c.value)} / {format_value(k, paper.get(k))}"
                for k, c in zip(keys, cells, strict=True)]  # fmt: skip
        lines.append("| " + " | ".join([" ".join(r.heads), *text]) + " |")
    if result.notes:
        lines += ["", "Missing or partial cells:", *(f"- {n}" for n in result.notes)]
    return "\n".join(lines)


def write_tables(records: Sequence[RunRecord], out: Path, code_version: str) -> list[TableResult]:
    """Write ``out/<table>.tex`` for every paper table; returns the built tables."""
    out.mkdir(parents=True, exist_ok=True)
    results = []
    for spec in TABLES:
        result = build_table(records, spec)
        write_text(out / f"{spec.name}.tex", render_tex(result, code_version))
        results.append(result)
    return results

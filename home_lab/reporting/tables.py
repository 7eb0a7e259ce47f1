"""The paper's tables (I, II, III) and an Argoverse 2 table from run records, as LaTeX and
Markdown.

Each ``reports/<name>.tex`` holds a comment naming the runs (configs, seeds, overrides, metric
rules) and code version behind every row, our table in the paper's layout (same rows, columns,
bold best values), the cells that are missing and why, and the paper's values in a second
table.

Every table names the metric rules it uses (:mod:`home_lab.metrics.rules`) in its caption and
provenance; a run whose metrics follow other rules (its metrics.json ``rules``, else its data
set's) is refused: left out of its row, with the reason under the table. The paper's tables
use the Argoverse 1 rules. ``table_av2`` (the Argoverse 2 leaderboard layout) uses the
Argoverse 2 rules, reads the runs of the ``av2`` sweep on Argoverse 2 data (``argoverse2`` or
``synth_av2``), names the data of every row in its own column, and prints published Argoverse 2
validation numbers (QCNet, DenseTNT; real data) in a second table with their sources: the HOME
paper has no Argoverse 2 numbers.
"""

from __future__ import annotations

from collections.abc import Iterator, Sequence
from dataclasses import dataclass, field
from pathlib import Path

from home_lab.io import write_text
from home_lab.metrics.rules import DATA_SETS, RULES, MetricRules, get_rules, rules_name
from home_lab.reporting import paper_values as pv
from home_lab.reporting.cells import (
    Cell,
    metrics_source,
    pick_runs,
    row,
    scored_evaluations,
    scored_split,
    split_words,
    unattributed,
)
from home_lab.reporting.collect import RunRecord
from home_lab.reporting.latex import Layout, comment_block, escape, format_value, tabular

#: Sweeps whose image-heatmap run the sampling tables and figures read, preferred first
#: (``sampling`` today; ``table3_sampling``, ``tradeoff``, ``table1``: runs of earlier versions).
HEATMAP_SWEEPS = ("sampling", "table3_sampling", "tradeoff", "table1", "table2_output")


def heatmap_evaluations(records: Sequence[RunRecord]) -> list[RunRecord]:
    """The evaluations that the image-heatmap cells of the sampling tables read, one per seed."""
    return scored_evaluations(pick_runs(records, "heatmap", HEATMAP_SWEEPS))


@dataclass(frozen=True)
class RowSpec:
    """One row: its label cells, the model and sampler label it reads, preferred sweeps.

    ``data``: the data names (``RunRecord.data``) the row reads, preferred first; a row takes
    the runs of one data set only (None: any data, as the paper's tables). ``optional``: the
    row is left out of the table when no run of its model is found.
    """

    heads: tuple[str, ...]
    model: str
    sampler: str
    sweeps: tuple[str, ...]
    paper_key: str
    num_modes: int | None = None
    data: tuple[str, ...] | None = None
    optional: bool = False


@dataclass(frozen=True)
class Published:
    """A published row beside ours: method, the data its numbers are on, values, source."""

    method: str
    data: str
    values: dict[str, float]
    source: str


@dataclass(frozen=True)
class TableSpec:
    """One table: layout, rows, the paper's values (row paper_key -> metrics; empty: the paper
    has none), the metric rules its cells follow, and published rows of other methods.

    ``data_column``: a column after the row labels names the data of each row.
    """

    name: str
    layout: Layout
    rows: tuple[RowSpec, ...]
    paper: dict[str, dict[str, float]]
    paper_note: str
    rules: str = "argoverse1"
    published: tuple[Published, ...] = ()
    data_column: bool = False


@dataclass
class TableResult:
    """A built table: the rows shown (optional rows without runs left out), cells per row,
    the runs behind each row, the data each row is on."""

    spec: TableSpec
    cells: list[list[Cell]]
    runs: list[list[RunRecord]]
    notes: list[str] = field(default_factory=list)
    rows: list[RowSpec] = field(default_factory=list)
    data: list[str] = field(default_factory=list)

    def __post_init__(self) -> None:
        if not self.rows:
            self.rows = list(self.spec.rows[: len(self.cells)])


K16 = r" & \multicolumn{2}{c|}{K=1} & \multicolumn{2}{c}{K=6}"
TABLE2 = TableSpec(
    name="table2_output",
    layout=Layout(
        caption="Ablation study on output representation",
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
        caption="Ablation study on trajectory sampling",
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
        caption="HOME in the Argoverse leaderboard layout",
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
    paper_note="Argoverse 1 TEST set (leaderboard; its server is gone)",
)
AV2_KEYS = (
    "minADE_1", "minFDE_1", "MR_1", "minADE_6", "minFDE_6", "MR_6", "brier_minFDE_6",
)  # fmt: skip
#: The sweep of the Argoverse 2 table (``conf/sweep/av2.yaml``) and the data names it reads,
#: preferred first (real Argoverse 2 over the synthetic world in its layout).
AV2_SWEEPS = ("av2",)
AV2_DATA = ("argoverse2", "synth_av2")
TABLE_AV2 = TableSpec(
    name="table_av2",
    layout=Layout(
        caption="HOME-lab in the Argoverse 2 leaderboard layout",
        label="tab:av2",
        col_spec="l|l|c c c|c c c c",
        header=(
            r" & & \multicolumn{3}{c|}{K=1} & \multicolumn{4}{c}{K=6}",
            " & Data & minADE & minFDE & MR & minADE & minFDE & MR & brier-minFDE",
        ),
        keys=AV2_KEYS,
    ),
    rows=(
        RowSpec(("Ours-HOME (MR)",), "heatmap", "mr", AV2_SWEEPS, "mr", data=AV2_DATA),
        RowSpec(("Ours-HOME (FDE L=4)",), "heatmap", "fde_L4", AV2_SWEEPS, "fde_L4", data=AV2_DATA),
        RowSpec(
            ("Ours regression",),
            "regression",
            "regression",
            AV2_SWEEPS,
            "regression",
            6,
            data=AV2_DATA,
        ),
        RowSpec(
            ("Constant velocity",),
            "constant_velocity",
            "constant_velocity",
            AV2_SWEEPS,
            "constant_velocity",
            data=AV2_DATA,
            optional=True,
        ),
    ),  # fmt: skip
    paper={},
    paper_note="the HOME paper has no Argoverse 2 numbers",
    rules="argoverse2",
    published=tuple(
        Published(name, "real Argoverse 2, val", values, pv.AV2_SOURCES[name])
        for name, values in pv.AV2_PUBLISHED.items()
    ),
    data_column=True,
)
TABLES = (TABLE2, TABLE3, TABLE1, TABLE_AV2)


def _row_candidates(
    records: Sequence[RunRecord], r: RowSpec
) -> tuple[list[RunRecord], list[RunRecord]]:
    """(the runs of row ``r``, runs of its model on the other data sets it reads): one data
    set per row, the first of ``r.data`` that has runs."""
    if r.data is None:
        return pick_runs(records, r.model, r.sweeps, r.num_modes), []
    on = [x for x in records if x.data in r.data]
    found = pick_runs(on, r.model, r.sweeps, r.num_modes)
    for name in r.data:
        mine = [x for x in found if x.data == name]
        if mine:
            return mine, [x for x in found if x.data != name]
    return [], []


def rules_check(
    runs: Sequence[RunRecord], label: str, rules: MetricRules
) -> tuple[list[RunRecord], list[str]]:
    """(the runs whose metrics under sampler ``label`` follow ``rules``, the reasons the others
    are refused). The metrics.json those cells read must not name other rules (``"rules"``),
    and its data set must not be scored under other rules; a run that says neither is kept."""
    kept, refused = [], []
    for run in runs:
        source = metrics_source(run, label)
        recorded = source.metrics.get("rules")
        by_data = rules_name(source.data)
        why = []
        if isinstance(recorded, str) and recorded != rules.name:
            why.append(f"its metrics.json says rules = {recorded}")
        if by_data is not None and by_data != rules.name:
            why.append(f"its data {source.data} is scored under the {RULES[by_data].title}")
        if why:
            refused.append(
                f"refused {source.label()}: {'; '.join(why)}; this table uses the {rules.title}"
            )
        else:
            kept.append(run)
    return kept, refused


def data_text(runs: Sequence[RunRecord], label: str) -> str:
    """What the numbers of a row are on: data set and split of the metrics its cells read
    (``synthetic world (AV2 layout), val``); ``--`` without runs."""
    seen: list[str] = []
    for run in runs:
        source = metrics_source(run, label)
        known = DATA_SETS.get(source.data)
        split = source.metrics.get("split", "val") if source.kind == "evaluation" else "val"
        text = f"{known.description if known else source.data}, {split}"
        if text not in seen:
            seen.append(text)
    return "; ".join(seen) or "--"


def build_table(records: Sequence[RunRecord], spec: TableSpec) -> TableResult:
    """Cells of ``spec`` from the run records (missing cells keep their reasons)."""
    rules = get_rules(spec.rules, f"table {spec.name}")
    result = TableResult(spec, [], [], [])
    for r in spec.rows:
        found, elsewhere = _row_candidates(records, r)
        if r.optional and not found:
            continue
        chosen, refused = rules_check(found, r.sampler, rules)
        cells = row(chosen, r.sampler, spec.layout.keys)
        reasons = sorted({c.note for c in cells if c.note})
        if not chosen:
            reasons += [f"maybe {u.label()} (model unknown): {u.status}: {u.error}"
                        for u in unattributed(records, r.sweeps)]  # fmt: skip
        reasons += refused
        reasons += [f"left out {x.label()} (data {x.data}): one data set per row"
                    for x in elsewhere]  # fmt: skip
        result.notes += [f"{' '.join(r.heads)}: {why}" for why in reasons]
        result.rows.append(r)
        result.cells.append(cells)
        result.runs.append(chosen)
        result.data.append(data_text(chosen, r.sampler))
    return result


def finished_runs(result: TableResult) -> Iterator[tuple[RowSpec, RunRecord]]:
    """Each row's finished runs with the row (an unfinished run gives no cell)."""
    for spec, runs in zip(result.rows, result.runs, strict=True):
        yield from ((spec, run) for run in runs if run.ok)


def scored_on(result: TableResult) -> str | None:
    """The split(s) our cells were scored on, in words (None: no finished run found)."""
    return split_words({scored_split(run, spec.sampler) for spec, run in finished_runs(result)})


def rules_line(spec: TableSpec) -> str:
    """The metric rules a table uses, in one line."""
    rules = get_rules(spec.rules)
    return f"Metric rules: {rules.title} (`{rules.name}`)."


def _provenance(result: TableResult, code_version: str) -> list[str]:
    rules = get_rules(result.spec.rules)
    lines = [
        f"Generated by `python -m home_lab.report` (code {code_version}); do not edit.",
        f"{result.spec.layout.caption}: built only from the runs' metrics.json.",
        "Values: mean over the runs (seeds) of each row; MR in percent; distances in metres.",
        f"{rules_line(result.spec)} {rules.summary()}. Runs under other rules are refused.",
    ]
    for spec, runs in zip(result.rows, result.runs, strict=True):
        lines.append(f"row '{' '.join(spec.heads)}' (sampler {spec.sampler}):")
        if not runs:
            lines.append("  no run found")
        for run in runs:
            evs = ", ".join(
                f"{e.label()} (git {e.git}, rules {e.rules or 'unknown'})" for e in run.evaluations
            )
            lines.append(
                f"  run {run.label()} [{run.status}] sweep={run.sweep} model={run.model} "
                f"seed={run.seed} data={run.data} rules={run.rules or 'unknown'} "
                f"config={run.label()}/config.yaml "
                f"overrides={' '.join(run.overrides) or '-'} evaluations={evs or 'none'}"
            )
    for pub in result.spec.published:
        lines.append(f"published row '{pub.method}' ({pub.data}): {pub.source}")
    return lines


def _heads(result: TableResult) -> list[list[str]]:
    """The escaped label cells of our rows (with the data cell where the table has one)."""
    heads = []
    for r, data in zip(result.rows, result.data, strict=True):
        cells = [*r.heads, data] if result.spec.data_column else list(r.heads)
        heads.append([escape(h) for h in cells])
    return heads


def comparison_note(result: TableResult, where: str = "in the comment above") -> str | None:
    """What the published rows are on, against ours (None: the table has no published rows)."""
    spec = result.spec
    if not spec.published:
        return None
    theirs = sorted({p.data for p in spec.published})
    ours = sorted({d for d in result.data if d != "--"}) or ["no run found"]
    synthetic = any(
        DATA_SETS[x.data].synthetic for runs in result.runs for x in runs if x.data in DATA_SETS
    )
    warn = (
        " Rows on the synthetic world are not comparable with the published ones on real data."
        if synthetic
        else ""
    )
    return (
        f"Published rows: {', '.join(p.method for p in spec.published)} on "
        f"{'; '.join(theirs)}, copied from their READMEs (sources {where}). "
        f"Our rows: {'; '.join(ours)}.{warn}"
    )


def render_tex(result: TableResult, code_version: str) -> str:
    """The .tex text: provenance comment, our table, missing notes, the paper's table (or the
    published rows of other methods)."""
    spec = result.spec
    rules = get_rules(spec.rules)
    ours = [[c.value for c in cells] for cells in result.cells]
    split = scored_on(result)
    layout = Layout(
        caption=f"{spec.layout.caption}{f' ({split})' if split else ''}; {rules.title}",
        label=spec.layout.label,
        col_spec=spec.layout.col_spec,
        header=spec.layout.header,
        keys=spec.layout.keys,
    )
    parts = [
        comment_block(_provenance(result, code_version)),
        tabular(layout, _heads(result), ours),
    ]
    if result.notes:
        parts.append(comment_block(["Missing or partial cells (--):", *result.notes]))
        parts.append(
            r"\par\noindent{\footnotesize Missing cells (--): "
            + escape("; ".join(result.notes))
            + "}"
        )
    if spec.paper:
        heads = [[escape(h) for h in r.heads] for r in result.rows]
        paper = [[spec.paper[r.paper_key].get(k) for k in spec.layout.keys] for r in result.rows]
        paper_layout = Layout(
            caption=f"{spec.layout.caption}: the paper's values ({spec.paper_note})",
            label=spec.layout.label + "_paper",
            col_spec=spec.layout.col_spec,
            header=spec.layout.header,
            keys=spec.layout.keys,
        )
        parts += [comment_block([f"The paper's values: {pv.PAPER_CITATION}"])]
        parts.append(tabular(paper_layout, heads, paper))
    if spec.published:
        note = comparison_note(result) or ""
        parts.append(comment_block([f"Published values ({rules.title}):", note]))
        parts.append(r"\par\noindent{\footnotesize " + escape(note) + "}")
        pub_layout = Layout(
            caption=f"{spec.layout.caption}: published values, real Argoverse 2 validation set "
            f"({rules.title})",
            label=spec.layout.label + "_published",
            col_spec=spec.layout.col_spec,
            header=spec.layout.header,
            keys=spec.layout.keys,
        )
        pub_heads = [[escape(p.method), escape(p.data)] for p in spec.published]
        values = [[p.values.get(k) for k in spec.layout.keys] for p in spec.published]
        parts.append(tabular(pub_layout, pub_heads, values))
    return "\n\n".join(parts) + "\n"


def render_markdown(result: TableResult) -> str:
    """A Markdown version for the README: ours beside the paper's value in each cell, or (a
    table without the paper's values) ours with the data of each row, then the published
    rows; the metric rules below."""
    spec = result.spec
    keys = spec.layout.keys
    if spec.paper:
        cols = ["row", *(f"{k} (ours / paper)" for k in keys)]
        lines = ["| " + " | ".join(cols) + " |", "|---" + "|---:" * len(keys) + "|"]
        for r, cells in zip(result.rows, result.cells, strict=True):
            paper = spec.paper.get(r.paper_key, {})
            text = [f"{format_value(k, c.value)} / {format_value(k, paper.get(k))}"
                    for k, c in zip(keys, cells, strict=True)]  # fmt: skip
            lines.append("| " + " | ".join([" ".join(r.heads), *text]) + " |")
    else:
        lines = ["| " + " | ".join(["row", "data", *keys]) + " |",
                 "|---|---" + "|---:" * len(keys) + "|"]  # fmt: skip
        for r, data, cells in zip(result.rows, result.data, result.cells, strict=True):
            text = [format_value(k, c.value) for k, c in zip(keys, cells, strict=True)]
            lines.append("| " + " | ".join([" ".join(r.heads), data, *text]) + " |")
        for p in spec.published:
            text = [format_value(k, p.values.get(k)) for k in keys]
            lines.append("| " + " | ".join([f"{p.method} (published)", p.data, *text]) + " |")
    lines += ["", rules_line(spec)]
    note = comparison_note(result, "below")
    if note:
        lines += ["", note, "", *(f"- {p.method}: {p.source}" for p in spec.published)]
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

"""The generated ``reports/README.md``: tables, figures, expectations, oracle, commands."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

from home_lab.reporting.cells import Cell, cell_se, pick_runs, run_metrics
from home_lab.reporting.collect import RunRecord
from home_lab.reporting.figures import Figure, tradeoff_points
from home_lab.reporting.latex import format_value
from home_lab.reporting.tables import HEATMAP_SWEEPS, TableResult

ORACLE_KEYS = ("minFDE_1", "MR_1", "minFDE_6", "MR_6")


def _value(result: TableResult, row: int, col: str) -> float | None:
    cell: Cell = result.cells[row][result.spec.layout.keys.index(col)]
    return cell.value


def _pct(v: float | None) -> str:
    return "--" if v is None else f"{100 * v:.1f}%"


#: The scale that decides what the demo cannot: ``make reproduce SCALE=medium`` scores this
#: many test scenes (three seeds with ``--seeds 0,1,2``).
MEDIUM_SCENES = 2000


@dataclass
class Comparison:
    """``margin`` (> 0: the claim's direction) and its standard error ``se`` (None: unknown),
    a rate (printed in percentage points) or a distance in metres (``metres``)."""

    name: str
    margin: float
    se: float | None
    metres: bool = False

    def text(self) -> str:
        scale, unit, digits = (1.0, "m", 3) if self.metres else (100.0, "points", 1)
        two_se = "2 SE unknown" if self.se is None else f"2 SE = {2 * scale * self.se:.{digits}f}"
        return f"{self.name} margin {scale * self.margin:+.{digits}f} {unit}, {two_se}"


def _scenes(records: Sequence[RunRecord]) -> int:
    runs = pick_runs(records, "heatmap", HEATMAP_SWEEPS)
    evs = [e for r in runs for e in ([r] if r.kind == "evaluation" else r.evaluations) if e.ok]
    return (
        int(evs[0].metrics.get("num_labelled") or evs[0].metrics.get("num_samples") or 0)
        if evs
        else 0
    )


def decide(comparisons: Sequence[Comparison], n_scenes: int) -> str:
    """``holds`` when every margin is beyond two SE in the claim's direction, ``does not hold``
    when one is beyond two SE against it, otherwise undecided at this scale (with the scale
    that would decide it); followed by each margin and its 2 SE."""
    detail = "; ".join(c.text() for c in comparisons)
    known = [c for c in comparisons if c.se is not None]
    if len(known) == len(comparisons) and all(c.margin > 2 * c.se for c in known):  # type: ignore[operator]
        return f"**holds** beyond noise ({detail})"
    if any(c.margin < -2 * c.se for c in known):  # type: ignore[operator]
        return f"**does not hold** beyond noise ({detail})"
    hint = ""
    if n_scenes and n_scenes < MEDIUM_SCENES:
        shrink = (n_scenes / MEDIUM_SCENES) ** 0.5
        hint = (
            f"; {MEDIUM_SCENES} scenes shrink 2 SE by {1 / shrink:.1f}x: "
            "`make reproduce SCALE=medium` is the scale that decides it"
        )
    why = "within noise" if len(known) == len(comparisons) else "no standard error recorded"
    return f"**undecided at this scale** ({n_scenes} scenes, {why}: {detail}{hint})"


def _row_runs(result: TableResult, i: int) -> tuple[Sequence[RunRecord], str]:
    return result.runs[i], result.spec.rows[i].sampler


def expectations(tables: dict[str, TableResult], records: Sequence[RunRecord]) -> list[str]:
    """The paper's three qualitative claims, decided only beyond two standard errors."""
    lines = []
    n = _scenes(records)
    t2 = tables["table2_output"]
    reg, scal, img = (_value(t2, i, "MR_6") for i in range(3))
    if reg is None or (scal is None and img is None):
        lines.append("- Heatmap heads beat regression on MR_6: **cannot tell** (cells missing).")
    else:
        runs_reg, label_reg = _row_runs(t2, 0)
        se_reg = cell_se(runs_reg, label_reg, "MR_6")
        comps = []
        for i, (name, v) in enumerate((("scalar-bottleneck", scal), ("image", img)), start=1):
            if v is None:
                continue
            se = cell_se(*_row_runs(t2, i), "MR_6")
            both = None if se is None or se_reg is None else (se**2 + se_reg**2) ** 0.5
            comps.append(Comparison(f"{name} heatmap", reg - v, both))
        lines.append(
            f"- Heatmap heads beat regression on MR_6 (regression {_pct(reg)}, scalar-bottleneck "
            f"heatmap {_pct(scal)}, image heatmap {_pct(img)}): {decide(comps, n)}."
        )
    t3 = tables["table3_sampling"]
    mr6 = [_value(t3, i, "MR_6") for i in range(4)]
    names = ("NMS", "KMeans", "MR", "FDE L=6")
    if any(v is None for v in mr6):
        lines.append("- MR sampler has the lowest MR_6 of the four: **cannot tell** (missing).")
    else:
        vals = ", ".join(f"{n_} {_pct(v)}" for n_, v in zip(names, mr6, strict=True))
        comps = []
        for i in (0, 1, 3):
            runs, label = _row_runs(t3, i)
            se = cell_se(runs, label, "MR_6", paired_with="mr")
            comps.append(Comparison(f"vs {names[i]}", mr6[i] - mr6[2], se))  # type: ignore[operator]
        lines.append(f"- MR sampler has the lowest MR_6 of the four ({vals}): {decide(comps, n)}.")
    points, _ = tradeoff_points(records)
    if len(points) < 2:
        lines.append("- Each FDE iteration lowers minFDE_6 and raises MR_6: **cannot tell**.")
    else:
        steps = list(zip(points[:-1], points[1:], strict=True))
        lower = sum(b[1] < a[1] for a, b in steps)
        raise_ = sum(b[2] >= a[2] for a, b in steps)
        curve = ", ".join(f"L={L}: {f:.3f} m / {_pct(m)}" for L, f, m in points)
        runs = pick_runs(records, "heatmap", ("tradeoff",) + HEATMAP_SWEEPS)
        (l0, f0, m0), (ll, fl, ml) = points[0], points[-1]
        label = f"fde_L{ll}"
        comps = [
            Comparison(
                f"minFDE_6 L={l0}->{ll}", f0 - fl, cell_se(runs, label, "minFDE_6", "mr"), True
            ),
            Comparison(f"MR_6 L={l0}->{ll}", ml - m0, cell_se(runs, label, "MR_6", "mr")),
        ]
        lines.append(
            f"- FDE iterations trade MR_6 for minFDE_6 (lower minFDE_6, higher MR_6 from L={l0} "
            f"to L={ll}): {decide(comps, n)}; step by step {lower}/{len(steps)} lower minFDE_6, "
            f"{raise_}/{len(steps)} do not lower MR_6 ({curve})."
        )
    return lines


def oracle_section(records: Sequence[RunRecord]) -> list[str]:
    """Model vs oracle (synthetic world: the best any forecaster can do), per sampler."""
    runs = pick_runs(records, "heatmap", HEATMAP_SWEEPS)
    evs = [e for r in runs for e in ([r] if r.kind == "evaluation" else r.evaluations)]
    evs = [e for e in evs if e.ok and e.metrics.get("oracle")]
    if not evs:
        return ["No evaluation with oracle numbers (synthetic world, `python -m home_lab.evaluate"
                " ... sampler=all`) was found."]  # fmt: skip
    ev = evs[0]
    lines = [
        f"From `{ev.label()}/metrics.json` (model = HOME-lab heatmap model, oracle = the same "
        "sampler on the oracle's heatmap of re-simulated futures).",
        "",
        "| sampler | " + " | ".join(f"{k} model / oracle" for k in ORACLE_KEYS) + " |",
        "|---" + "|---:" * len(ORACLE_KEYS) + "|",
    ]
    oracle = ev.metrics["oracle"]
    samplers = ev.metrics.get("samplers") or {}
    for label in sorted(samplers, key=_sampler_order):
        ours = samplers[label]
        theirs = oracle.get(label) or {}
        cells = [f"{format_value(k, ours.get(k))} / {format_value(k, theirs.get(k))}"
                 for k in ORACLE_KEYS]  # fmt: skip
        lines.append(f"| {label} | " + " | ".join(cells) + " |")
    for cv in pick_runs(records, "constant_velocity", ()):
        base, _ = run_metrics(cv, "mr")
        if base:
            cells = [format_value(k, base.get(k)) for k in ORACLE_KEYS]
            lines.append(f"| constant velocity (`{cv.label()}`) | " + " | ".join(cells) + " |")
    if ev.metrics.get("nll") is not None:
        lines += ["", f"Endpoint NLL under the model's heatmap: {ev.metrics['nll']:.3f} nats."]
    return lines


def _sampler_order(label: str) -> tuple[int, str]:
    order = {"nms": 0, "kmeans": 1, "mr": 2, "regression": 3}
    return (order.get(label, 4), label)


def diagnostics(records: Sequence[RunRecord]) -> list[str]:
    """Numbers that tell noise, model and data apart when a claim does not show."""
    runs = pick_runs(records, "heatmap", HEATMAP_SWEEPS)
    evs = [e for r in runs for e in ([r] if r.kind == "evaluation" else r.evaluations) if e.ok]
    if not evs:
        return ["No heatmap evaluation: nothing to diagnose."]
    m = evs[0].metrics
    n = int(m.get("num_samples") or 0)
    mr = (m.get("samplers") or {}).get("mr") or {}
    lines = [f"From `{evs[0].label()}/metrics.json`:", ""]
    if n and "MR_6" in mr:
        p = float(mr["MR_6"])
        se = (p * (1 - p) / n) ** 0.5
        lines.append(
            f"- Sampling noise: {n} scenes, so MR_6 = {_pct(p)} has a standard error of "
            f"{100 * se:.1f} points; differences between samplers under about "
            f"{200 * se:.1f} points are within noise (they share the scenes, so this is "
            "conservative)."
        )
    oracle = (m.get("oracle") or {}).get("mr") or {}
    if "MR_1" in oracle and "MR_6" in oracle and "MR_6" in mr:
        lines.append(
            f"- Multimodality of the world: the oracle (MR sampler on the re-simulated "
            f"futures) has MR_1 = {_pct(oracle['MR_1'])} and MR_6 = {_pct(oracle['MR_6'])}; on "
            "Argoverse 1 even the best models have MR_1 near 50-60% (the paper's tables). A "
            "small oracle MR_1 means one endpoint covers most futures: the world is not very "
            "multimodal, which leaves the K = 6 samplers little to win over each other."
        )
        lines.append(
            f"- Model against oracle: MR_6 {_pct(mr['MR_6'])} vs {_pct(oracle['MR_6'])}: the "
            "gap is what the model (size, training length) leaves on the table."
        )
    return lines


def _portable(override: str) -> str:
    """``key=/abs/path`` under the working directory -> ``key=relative/path``."""
    key, sep, value = override.partition("=")
    path = Path(value)
    if sep and path.is_absolute():
        try:
            return f"{key}={path.relative_to(Path.cwd())}"
        except ValueError:
            return override
    return override


def run_command(run: RunRecord) -> str:
    """The command that made a run (its entry point and recorded overrides)."""
    entry = "home_lab.evaluate" if run.kind == "evaluation" else "home_lab.train"
    return f"python -m {entry} " + " ".join(_portable(o) for o in run.overrides)


def _commands(runs: Sequence[Sequence[RunRecord]]) -> list[str]:
    seen: list[str] = []
    for row in runs:
        for run in row:
            for r in (run, *run.evaluations):
                cmd = f"`{run_command(r)}`"
                if cmd not in seen:
                    seen.append(cmd)
    return [f"  - {c}" for c in seen] or ["  - (no runs found)"]


def failures(records: Sequence[RunRecord]) -> list[str]:
    """One line per failed or incomplete run, with the reason."""
    bad = [r for r in records if not r.ok]
    if not bad:
        return ["None: every run found has its metrics.json."]
    return [f"- `{r.label()}` ({r.sweep or 'no sweep'}, {r.model}): {r.status}: {r.error}"
            for r in bad]  # fmt: skip


def protocol_line(runs: Sequence[Sequence[RunRecord]]) -> str:
    """Which split the table's evaluations scored, and which checkpoint they took."""
    seen = set()
    for row in runs:
        for rec in row:
            if rec.kind == "evaluation" and rec.metrics:
                ckpt = Path(str(rec.metrics.get("checkpoint", ""))).name
                which = (
                    "the last checkpoint" if ckpt == "last.ckpt" else "the checkpoint chosen on val"
                )
                seen.add(f"the {rec.metrics.get('split', '?')} split ({which})")
    if not seen:
        return "Scored on: validation metrics of the training runs (no evaluation run)."
    return "Scored on: " + "; ".join(sorted(seen)) + "."


def render_readme(
    tables: dict[str, TableResult],
    markdown: dict[str, str],
    figures: Sequence[Figure],
    records: Sequence[RunRecord],
    report_cmd: str,
    code_version: str,
    out: Path,
) -> str:
    """The whole README text."""
    lines = [
        "# HOME-lab report",
        "",
        f"Generated by `{report_cmd}` (code {code_version}) from the runs' `metrics.json`,",
        "configs and CSV logs only; do not edit. Miss rates in percent in tables, distances in m.",
        "Each table cell is ours / the paper's value (Argoverse 1; the paper's Table I is on",
        "its test set, Tables II and III on val; the split and checkpoint of ours are named",
        "under each table). Missing cells (--) say why below their table.",
        "",
        "## What the paper leads us to expect, measured",
        "",
        *expectations(tables, records),
        "",
    ]
    for name, result in tables.items():
        lines += [
            f"## {result.spec.layout.caption}",
            "",
            f"LaTeX: [`{name}.tex`]({name}.tex). Runs behind it:",
            *_commands(result.runs),
            "",
            protocol_line(result.runs),
            "",
            markdown[name],
            "",
        ]
    lines += ["## Synthetic world: model against the oracle", "", *oracle_section(records), ""]
    lines += ["## Diagnostics", "", *diagnostics(records), ""]
    lines += ["## Figures", ""]
    for fig in figures:
        if fig.path is not None:
            rel = fig.path.relative_to(out) if fig.path.is_relative_to(out) else fig.path
            lines += [f"### {fig.name}", "", f"![{fig.name}]({rel})", ""]
            if fig.runs:
                lines.append("From: " + ", ".join(f"`{r}`" for r in fig.runs))
        else:
            lines += [f"### {fig.name}", "", f"Missing: {fig.note}"]
        if fig.path is not None and fig.note:
            lines += ["", f"Note: {fig.note}"]
        lines.append("")
    lines += ["## Failed or incomplete runs", "", *failures(records), ""]
    return "\n".join(lines)

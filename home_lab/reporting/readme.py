"""The generated ``reports/README.md``: tables, figures, expectations, oracle, commands."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

from home_lab.reporting.cells import Cell, pick_runs, run_metrics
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


def _noise(records: Sequence[RunRecord], p: float | None, margin: float) -> str:
    """`` (within noise)`` when ``margin`` is under two standard errors of an MR of ``p``."""
    runs = pick_runs(records, "heatmap", HEATMAP_SWEEPS)
    evs = [e for r in runs for e in ([r] if r.kind == "evaluation" else r.evaluations) if e.ok]
    n = int(evs[0].metrics.get("num_samples") or 0) if evs else 0
    if p is None or n == 0:
        return ""
    two_se = 2 * (p * (1 - p) / n) ** 0.5
    within = "within" if abs(margin) < two_se else "beyond"
    return f"; margin {100 * margin:.1f} points, {within} 2 SE = {100 * two_se:.1f} points"


def expectations(tables: dict[str, TableResult], records: Sequence[RunRecord]) -> list[str]:
    """The paper's three qualitative claims, checked on the measured values."""
    lines = []
    t2 = tables["table2_output"]
    reg, scal, img = (_value(t2, i, "MR_6") for i in range(3))
    if reg is None or (scal is None and img is None):
        lines.append("- Heatmap heads beat regression on MR_6: **cannot tell** (cells missing).")
    else:
        beats = [v < reg for v in (scal, img) if v is not None]
        verdict = "holds" if all(beats) else "does not hold"
        margin = min(reg - v for v in (scal, img) if v is not None)
        lines.append(
            f"- Heatmap heads beat regression on MR_6: **{verdict}** (regression {_pct(reg)}, "
            f"scalar-bottleneck heatmap {_pct(scal)}, image heatmap {_pct(img)}"
            f"{_noise(records, reg, margin)})."
        )
    t3 = tables["table3_sampling"]
    mr6 = [_value(t3, i, "MR_6") for i in range(4)]
    names = ("NMS", "KMeans", "MR", "FDE L=6")
    if any(v is None for v in mr6):
        lines.append("- MR sampler has the lowest MR_6 of the four: **cannot tell** (missing).")
    else:
        best = min(v for v in mr6 if v is not None)
        ties = sum(v == best for v in mr6)
        verdict = "does not hold" if mr6[2] != best else ("holds" if ties == 1 else "ties")
        vals = ", ".join(f"{n} {_pct(v)}" for n, v in zip(names, mr6, strict=True))
        others = min(v for i, v in enumerate(mr6) if i != 2 and v is not None)
        assert mr6[2] is not None
        vals += _noise(records, mr6[2], others - mr6[2])
        lines.append(f"- MR sampler has the lowest MR_6 of the four: **{verdict}** ({vals}).")
    points, _ = tradeoff_points(records)
    if len(points) < 2:
        lines.append("- Each FDE iteration lowers minFDE_6 and raises MR_6: **cannot tell**.")
    else:
        steps = list(zip(points[:-1], points[1:], strict=True))
        lower = sum(b[1] < a[1] for a, b in steps)
        raise_ = sum(b[2] >= a[2] for a, b in steps)
        verdict = "holds" if lower == raise_ == len(steps) else "does not hold everywhere"
        curve = ", ".join(f"L={L}: {f:.3f} m / {_pct(m)}" for L, f, m in points)
        lines.append(
            f"- Each FDE iteration lowers minFDE_6 and raises MR_6: **{verdict}** "
            f"({lower}/{len(steps)} steps lower minFDE_6, {raise_}/{len(steps)} do not lower "
            f"MR_6; {curve})."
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
        "the test set, ours on val). Missing cells (--) say why below their table.",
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

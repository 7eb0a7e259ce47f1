"""Markdown of a ``bench.gpu`` result: one table per section (and the search's batches)."""

from __future__ import annotations

from typing import Any

#: Column headings of the row keys.
LABELS = {
    "case": "case", "name": "check", "batch": "batch", "precision": "precision",
    "channels_last": "channels-last", "fits": "fits", "samples_per_s": "samples/s",
    "ms_per_step": "ms/step", "peak_mib": "peak MiB", "wall_s": "case wall s",
    "vs_baseline": "speed vs baseline", "time_vs_baseline": "time vs baseline",
    "vs_prebuilt": "speed vs pre-built", "loading_samples_per_s": "loading alone, samples/s",
    "ms_per_sample": "ms/sample", "cpu_ms_per_sample": "CPU ms/sample", "maps": "maps",
    "ms_per_map": "ms/map", "maps_per_s": "maps/s", "max_abs_diff": "max abs diff",
    "tolerance": "tolerance", "passed": "passed",
}  # fmt: skip
_STEP = "samples_per_s ms_per_step peak_mib"
#: (section key, title, its tables as (rows path, column keys)), in the order of the report.
SECTIONS: tuple[tuple[str, str, tuple[tuple[str, str], ...]], ...] = (
    ("agreement", "Agreement: device vs CPU", (("checks", "name max_abs_diff tolerance passed"),)),
    ("train_step", "Train step", (
        ("cases", f"case batch precision channels_last {_STEP} vs_baseline"),
        ("max_batch.tried", f"batch fits {_STEP}"))),
    ("compile", "Train step: torch.compile", (
        ("cases", f"case batch precision {_STEP} wall_s vs_baseline"),)),
    ("pipeline", "Input pipeline", (
        ("cases", "case samples_per_s ms_per_step vs_prebuilt loading_samples_per_s"),)),
    ("evaluation", "Evaluation", (
        ("cases", "case ms_per_sample cpu_ms_per_sample samples_per_s time_vs_baseline"),)),
    ("mr_sampler", "MR sampler", (("cases", "case maps ms_per_map maps_per_s vs_baseline"),)),
)  # fmt: skip


def fmt(value: Any) -> str:
    """A table cell: 3 significant digits below 100, thousands separators above."""
    if value is None:
        return "-"
    if isinstance(value, bool):
        return "yes" if value else "no"
    if isinstance(value, int):
        return f"{value:,}"
    if isinstance(value, float):
        if value == 0 or abs(value) >= 100:
            return f"{value:,.0f}"
        return f"{value:.3g}"
    return str(value).replace("|", "/")


def _rows(section: dict[str, Any], path: str) -> list[dict[str, Any]]:
    node: Any = section
    for key in path.split("."):
        node = node.get(key) if isinstance(node, dict) else None
    return node if isinstance(node, list) else []


def table(rows: list[dict[str, Any]], columns: list[str]) -> list[str]:
    """Markdown lines of ``rows`` (``columns``: row keys); skipped and failed rows say why in
    the last column."""
    lines = [
        "| " + " | ".join(LABELS[key] for key in columns) + " | note |",
        "|" + "---|" * (len(columns) + 1),
    ]
    for row in rows:
        note = row.get("note", "")
        if "skipped" in row:
            note = f"skipped: {row['skipped']}"
        elif "error" in row:
            note = f"error: {row['error']}"
        cells = [fmt(row.get(key)) for key in columns]
        lines.append("| " + " | ".join([*cells, fmt(note)]) + " |")
    return lines


def section_markdown(key: str, section: dict[str, Any]) -> list[str]:
    """The lines of one section: title, elapsed time, summary, its tables (or why it has none)."""
    title, tables = next((t, tabs) for k, t, tabs in SECTIONS if k == key)
    lines = [f"## {title}", "", f"Elapsed: {section.get('elapsed_s', 0.0):.1f} s", ""]
    if "error" in section:
        return [*lines, f"**error**: {fmt(section['error'])}", ""]
    if "skipped" in section:
        return [*lines, f"skipped: {fmt(section['skipped'])}", ""]
    lines += [f"- {line}" for line in section.get("summary", [])]
    for path, columns in tables:
        lines += ["", *table(_rows(section, path), columns.split())]
    return [*lines, ""]


def markdown(result: dict[str, Any]) -> str:
    """The whole report: the run's description, then every section that ran."""
    meta = result["meta"]
    smoke = " (CPU smoke run: tiny sizes, figures not meaningful)" if meta["smoke"] else ""
    head = [
        f"# GPU benchmark{smoke}",
        "",
        f"Device: {meta['device']} ({meta['device_name']}), torch {meta['torch']}, CUDA "
        f"{meta['cuda']}, {meta['cpu_count']} CPU cores; code {meta['code_version']}; "
        f"started {meta['started']}; total {meta.get('elapsed_s', 0.0):.1f} s of a "
        f"{meta['budget_s']:.0f} s budget.",
        "",
        "Peak memory: CUDA `max_memory_allocated` on a GPU; on the CPU the process's peak RSS "
        "(a high-water mark of the run so far, not of the case).",
        "",
    ]
    body = []
    for key, _, _ in SECTIONS:
        if key in result["sections"]:
            body += section_markdown(key, result["sections"][key])
    return "\n".join(head + body)

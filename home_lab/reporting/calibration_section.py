"""README section: the probability calibration fitted on val, applied on test (issue 11).

Reads evaluation runs made with ``calibration_from=<val run>`` (``samplers.<label>.calibrated``
and ``calibration_after`` in their ``metrics.json``, see
:mod:`home_lab.evaluation.calibration_map`).
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

from home_lab.reporting.cells import mean_block, sampler_order, sources
from home_lab.reporting.collect import RunRecord, recorded_path, short_path
from home_lab.reporting.tables import heatmap_evaluations

KEYS = ("p_minFDE_6", "brier_minFDE_6")


def _calibrated(metrics: dict[str, Any]) -> bool:
    samplers = metrics.get("samplers") or {}
    return any(isinstance(s, dict) and "calibrated" in s for s in samplers.values())


def _num(x: Any, digits: int = 3) -> str:
    return f"{x:.{digits}f}" if isinstance(x, int | float) else "-"


def calibration_lines(records: Sequence[RunRecord]) -> list[str]:
    """Markdown lines for the test evaluations with calibrated probabilities of the image
    heatmap model that the sampling tables read (one per seed; the means over seeds).

    Per sampler label: the fitted power (each seed's), p-minFDE_6 and brier-minFDE_6 raw ->
    calibrated; then the ECE of the expected miss before -> after. ``["no calibrated
    evaluation ..."]`` when no such evaluation has ``calibrated`` values.

    Args:
        records: the run records (:func:`home_lab.reporting.collect.collect_runs`).
    """
    evs = [e for e in heatmap_evaluations(records) if _calibrated(e.metrics)]
    if not evs:
        return [
            "No calibrated evaluation of the image heatmap model (run `python -m "
            "home_lab.evaluate ckpt_path=RUN split=test sampler=all calibration_from=<val "
            "evaluation run dir>`)."
        ]
    fitted = ", ".join(
        f"`{short_path(recorded_path(e, e.metrics['calibration_from']))}`"
        if e.metrics.get("calibration_from")
        else "`?`"
        for e in evs
    )
    lines = [
        f"{sources(evs)} ({', '.join(sorted({str(e.metrics.get('split', '?')) for e in evs}))} "
        f"split), probabilities calibrated with the powers fitted on {fitted} "
        "(p_k^a / sum_j p_j^a, a by the NLL of the best mode).",
        "",
        "| sampler | power a | " + " | ".join(f"{k} raw -> calibrated" for k in KEYS) + " |",
        "|---|---:" + "|---:" * len(KEYS) + "|",
    ]
    for label in sorted(evs[0].metrics.get("samplers") or {}, key=sampler_order):
        entries = [(e.metrics.get("samplers") or {}).get(label) for e in evs]
        cals = [x["calibrated"] for x in entries
                if isinstance(x, dict) and isinstance(x.get("calibrated"), dict)]  # fmt: skip
        if len(cals) < len(evs):  # some seed has no calibrated values for this sampler
            continue
        raw, cal = mean_block(entries, KEYS), mean_block(cals, KEYS)
        cells = [f"{_num(raw.get(k))} -> {_num(cal.get(k))}" for k in KEYS]
        powers = " / ".join(_num(c.get("power")) for c in cals)
        lines.append(f"| {label} | {powers} | " + " | ".join(cells) + " |")
    before = mean_block([e.metrics.get("calibration") for e in evs], ("ece",))
    after = mean_block([e.metrics.get("calibration_after") for e in evs], ("ece",))
    first = evs[0].metrics.get("calibration") or {}
    if "ece" in before:
        b = " / ".join(_num((e.metrics.get("calibration_after") or {}).get("miss_power"))
                       for e in evs)  # fmt: skip
        lines += [
            "",
            f"Expected-miss ECE ({first.get('sampler', 'mr')} sampler, "
            f"{first.get('binning', 'uniform')} bins): {_num(before.get('ece'))} -> "
            f"{_num(after.get('ece'))} (covered mass h -> h^b, b = {b}).",
        ]
    return lines

"""README section: the probability calibration fitted on val, applied on test (issue 11).

Reads evaluation runs made with ``calibration_from=<val run>`` (``samplers.<label>.calibrated``
and ``calibration_after`` in their ``metrics.json``, see
:mod:`home_lab.evaluation.calibration_map`).
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

from home_lab.reporting.cells import evaluations, sampler_order, units
from home_lab.reporting.collect import RunRecord, short_path

KEYS = ("p_minFDE_6", "brier_minFDE_6")


def _calibrated(metrics: dict[str, Any]) -> bool:
    samplers = metrics.get("samplers") or {}
    return any(isinstance(s, dict) and "calibrated" in s for s in samplers.values())


def _num(x: Any, digits: int = 3) -> str:
    return f"{x:.{digits}f}" if isinstance(x, int | float) else "-"


def calibration_lines(records: Sequence[RunRecord]) -> list[str]:
    """Markdown lines for the first test evaluation with calibrated probabilities.

    Per sampler label: the fitted power, p-minFDE_6 and brier-minFDE_6 raw -> calibrated;
    then the ECE of the expected miss before -> after. ``["no calibrated evaluation ..."]``
    when no evaluation has ``calibrated`` values.

    Args:
        records: the run records (:func:`home_lab.reporting.collect.collect_runs`).
    """
    evs = [e for e in evaluations(units(records)) if _calibrated(e.metrics)]
    if not evs:
        return [
            "No calibrated evaluation (run `python -m home_lab.evaluate ckpt_path=RUN "
            "split=test sampler=all calibration_from=<val evaluation run dir>`)."
        ]
    ev = evs[0]
    m = ev.metrics
    lines = [
        f"From `{ev.label()}/metrics.json` ({m.get('split', '?')} split), probabilities "
        f"calibrated with the powers fitted on `{short_path(m.get('calibration_from') or '?')}` "
        "(p_k^a / sum_j p_j^a, a by the NLL of the best mode).",
        "",
        "| sampler | power a | " + " | ".join(f"{k} raw -> calibrated" for k in KEYS) + " |",
        "|---|---:" + "|---:" * len(KEYS) + "|",
    ]
    samplers = m.get("samplers") or {}
    for label in sorted(samplers, key=sampler_order):
        entry = samplers[label]
        cal = entry.get("calibrated") if isinstance(entry, dict) else None
        if not isinstance(cal, dict):
            continue
        cells = [f"{_num(entry.get(k))} -> {_num(cal.get(k))}" for k in KEYS]
        lines.append(f"| {label} | {_num(cal.get('power'))} | " + " | ".join(cells) + " |")
    before, after = m.get("calibration") or {}, m.get("calibration_after") or {}
    if before.get("ece") is not None:
        lines += [
            "",
            f"Expected-miss ECE ({before.get('sampler', 'mr')} sampler, "
            f"{before.get('binning', 'uniform')} bins): {_num(before.get('ece'))} -> "
            f"{_num(after.get('ece'))} (covered mass h -> h^b, b = "
            f"{_num(after.get('miss_power'))}).",
        ]
    return lines

"""Report lines on KMeans' heatmap power (``sampler.kmeans_power``; chosen on val with ``fit``).

The paper's KMeans weights the pixels by the heatmap itself (power 1). Our reports say which
power every KMeans cell used, and, where it was chosen on val
(:mod:`home_lab.evaluation.kmeans_fit`), what each candidate scored there.
"""

from __future__ import annotations

from typing import Any

from home_lab.io import read_json
from home_lab.reporting.cells import metrics_evaluation
from home_lab.reporting.collect import RunRecord, recorded_path, short_path
from home_lab.reporting.tables import TableResult


def _power(metrics: dict[str, Any]) -> float | None:
    cfg = metrics.get("sampler_config") or {}
    value = cfg.get("kmeans_power", cfg.get("power"))
    return float(value) if isinstance(value, int | float) else None


def _fitted_on(rec: RunRecord) -> str | None:
    """The val run the power came from, "this split" when fitted here, None if given."""
    fit = rec.metrics.get("kmeans_power_fit")
    if not isinstance(fit, dict):
        return None
    return short_path(recorded_path(rec, fit["from"])) if fit.get("from") else "this split"


def kmeans_power_line(result: TableResult) -> str | None:
    """ "KMeans: ..." for a table with a KMeans row: the power its cells used and where it
    came from (None: no KMeans row or no evaluation behind it)."""
    seen = set()
    for spec, row in zip(result.rows, result.runs, strict=True):
        if spec.sampler != "kmeans":
            continue
        for unit in row:
            rec = unit if unit.kind == "evaluation" else metrics_evaluation(unit, "kmeans")
            power = None if rec is None else _power(rec.metrics)
            if rec is None or power is None:
                continue
            where = _fitted_on(rec)
            seen.add(
                f"heatmap^{power:g}, the power chosen on val (`{where}`)"
                if where
                else f"heatmap^{power:g}, as configured"
            )
    if not seen:
        return None
    return (
        "KMeans weighs the pixels by " + "; ".join(sorted(seen)) + ". The paper's KMeans is "
        "power 1; a power above 1 suppresses the heatmap's background (its mass far from every "
        "mode, see Diagnostics), which pulls the centroids off the modes."
    )


def kmeans_fit_lines(rec: RunRecord) -> list[str]:
    """The candidates' val scores behind the KMeans power of evaluation ``rec`` (read from
    its ``calibration_from`` run when it came from there); [] when none."""
    metrics = rec.metrics
    fit = metrics.get("kmeans_power_fit")
    if not isinstance(fit, dict):
        return []
    source = recorded_path(rec, fit["from"]) if fit.get("from") else None
    if source:
        path = source / "metrics.json"
        val = read_json(path).get("kmeans_power_fit") if path.is_file() else None
        if not isinstance(val, dict) or "candidates" not in val:
            return [f"- KMeans' heatmap power {fit.get('power')}: from `{short_path(source)}` "
                    "(its scores by power are not here)."]  # fmt: skip
        fit, where = dict(val), f"`{short_path(source)}`"
    else:
        where = f"this {metrics.get('split', '?')} split"
    cands, mr, nll = fit["candidates"], fit["MR_k"], fit["nll"]
    k = fit.get("k", 6)
    scores = ", ".join(f"{p:g}: {100 * m:.1f}%" for p, m in zip(cands, mr, strict=True))
    best_nll = min(range(len(cands)), key=lambda i: nll[i])
    best = fit["best"] if "best" in fit else fit["power"]
    kept = (
        f" (power {float(best):g} scored lowest, but not beyond two standard errors of the "
        f"paired difference to power {float(fit.get('reference', 1.0)):g}, which is kept)"
        if best != fit["power"]
        else ""
    )
    low = f"{cands[best_nll]:g} ({nll[best_nll]:.3f} nats" + (
        f"; {nll[0]:.3f} at {cands[0]:g})" if best_nll else ")"
    )
    if cands[best_nll] > 1.25:
        meaning = "the heatmap is too flat as a distribution too, not only for KMeans."
    else:
        meaning = "near power 1 the background is mass the truth does land on (the misses), " + (
            "not miscalibration; KMeans needs it suppressed all the same."
            if float(fit["power"]) > 1
            else "not miscalibration."
        )
    return [
        f"- KMeans' heatmap power, chosen on {where} ({fit.get('n')} scenes) by the lowest "
        f"KMeans MR_{k}: {float(fit['power']):g}{kept}. MR_{k} by power: {scores}. The "
        f"endpoint NLL of the true endpoint under the normalised heatmap^power is lowest at "
        f"{low}: {meaning}"
    ]

"""The paper's three qualitative claims, decided on the measured values beyond their noise.

A claim holds (or does not) only when every margin is beyond two standard errors (the
evaluations record them: ``se`` per metric, ``se_vs_mr`` for paired differences on the same
scenes); otherwise the report says it is undecided at this scale and which scale decides it.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

from home_lab.reporting.cells import Cell, cell_se, evaluations, pick_runs, scored_scenes
from home_lab.reporting.collect import RunRecord
from home_lab.reporting.figures import tradeoff_points
from home_lab.reporting.tables import HEATMAP_SWEEPS, TableResult


def _value(result: TableResult, row: int, col: str) -> float | None:
    cell: Cell = result.cells[row][result.spec.layout.keys.index(col)]
    return cell.value


def pct(v: float | None) -> str:
    return "--" if v is None else f"{100 * v:.1f}%"


#: The scale that decides what the demo cannot: ``make reproduce SCALE=medium`` scores this
#: many test scenes (three seeds with ``seeds=[0,1,2]``).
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
    evs = evaluations(runs)
    return scored_scenes(evs[0]) if evs else 0


#: Beyond this factor on the scenes x seeds a margin is taken as nil, not as undecided.
MAX_SCALE = 100.0


def _factor(margin: float, se: float) -> float:
    return (2 * se / abs(margin)) ** 2 if margin else float("inf")


def scale_to_decide(margin: float, se: float) -> str:
    """How much more data decides ``margin`` if it stays this size: the SE over seeds is
    ``mean(scene variances) + spread / seeds`` (:func:`~home_lab.reporting.cells.seeds_se`),
    so k times the test scenes and the seeds divide it by sqrt(k); two SE fall below
    ``|margin|`` at ``k = (2 se / margin)^2``."""
    k = _factor(margin, se)
    if k > MAX_SCALE:
        return f"over {MAX_SCALE:g}x the scenes x seeds to decide a margin this small: nil here"
    return f"about {k:.1f}x the scenes x seeds would decide a margin this size"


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
    within = [(c, c.se) for c in known if c.se is not None and abs(c.margin) <= 2 * c.se]
    if within and n_scenes >= MEDIUM_SCENES:  # the one that needs the most data
        worst, se = max(within, key=lambda cs: _factor(cs[0].margin, cs[1]))
        hint = f"; {worst.name}: {scale_to_decide(worst.margin, se)}"
    elif n_scenes and n_scenes < MEDIUM_SCENES:
        shrink = (n_scenes / MEDIUM_SCENES) ** 0.5
        hint = (
            f"; {MEDIUM_SCENES} scenes shrink 2 SE by {1 / shrink:.1f}x: "
            "`make reproduce SCALE=medium` is the scale that decides it"
        )
    why = "within noise" if len(known) == len(comparisons) else "no standard error recorded"
    return f"**undecided at this scale** ({n_scenes} scenes, {why}: {detail}{hint})"


def _row_runs(result: TableResult, i: int) -> tuple[Sequence[RunRecord], str]:
    return result.runs[i], result.rows[i].sampler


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
            f"- Heatmap heads beat regression on MR_6 (regression {pct(reg)}, scalar-bottleneck "
            f"heatmap {pct(scal)}, image heatmap {pct(img)}): {decide(comps, n)}."
        )
    t3 = tables["table3_sampling"]
    mr6 = [_value(t3, i, "MR_6") for i in range(4)]
    names = ("NMS", "KMeans", "MR", "FDE L=6")
    if any(v is None for v in mr6):
        lines.append("- MR sampler has the lowest MR_6 of the four: **cannot tell** (missing).")
    else:
        vals = ", ".join(f"{n_} {pct(v)}" for n_, v in zip(names, mr6, strict=True))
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
        curve = ", ".join(f"L={L}: {f:.3f} m / {pct(m)}" for L, f, m in points)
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
    seeds = {r.seed for r in pick_runs(records, "heatmap", HEATMAP_SWEEPS) if r.ok}  # finished
    if len(seeds) < 2:
        lines.append(
            "- One seed: the standard errors cover the scenes, not the spread between training "
            "runs; `seeds=[0,1,2]` adds it (the paper's claims need both)."
        )
    return lines

"""The paper's figures from run records (metrics.json and CSV logs only).

* trade-off: minFDE_6 vs MR_6 for FDE L = 0..7 (one heatmap model), with NMS / KMeans, beside
  the paper's leaderboard points (Argoverse 1 test set);
* modalities: MR_1, MR_3, MR_6 and MR_k against the trained k of regression models (solid),
  and one heatmap model sampled at the same k (dashed);
* calibration: expected miss probability (from the heatmap) against the observed miss rate.

The curves over training (loss, learning curves, data scaling) are in
:mod:`home_lab.reporting.curves`. Each function returns a :class:`Figure` with the PNG path,
or None and why it is missing.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from home_lab.io import atomic_path  # noqa: E402
from home_lab.reporting import paper_values as pv  # noqa: E402
from home_lab.reporting.cells import cell, pick_runs, scored_split  # noqa: E402
from home_lab.reporting.collect import RunRecord  # noqa: E402
from home_lab.reporting.tables import HEATMAP_SWEEPS, heatmap_evaluations  # noqa: E402

FIXED_K = (1, 3, 6)


@dataclass
class Figure:
    """A written figure (``path``) or a missing one (``path`` None, ``note`` says why)."""

    name: str
    path: Path | None
    note: str | None = None
    runs: tuple[str, ...] = ()


def save_figure(
    fig: plt.Figure, path: Path, dpi: int = 110, tight: bool = True, facecolor: str = "white"
) -> Path:
    """Write ``fig`` to the PNG ``path`` atomically (parents created) and close it.

    Args:
        fig: the figure.
        path: the PNG file.
        dpi: resolution.
        tight: crop to the drawn area (``bbox_inches="tight"``).
        facecolor: background colour.
    """
    try:
        with atomic_path(path, suffix=".png") as tmp:
            fig.savefig(tmp, dpi=dpi, bbox_inches="tight" if tight else None, facecolor=facecolor)
    finally:
        plt.close(fig)
    return path


def tradeoff_points(records: Sequence[RunRecord]) -> tuple[list[tuple[int, float, float]], str]:
    """[(L, minFDE_6 m, MR_6)] for the L with both values, and the missing reasons."""
    runs = pick_runs(records, "heatmap", ("tradeoff",) + HEATMAP_SWEEPS)
    points: list[tuple[int, float, float]] = []
    missing: dict[str, list[int]] = {}
    for L in range(8):
        fde, mr = cell(runs, f"fde_L{L}", "minFDE_6"), cell(runs, f"fde_L{L}", "MR_6")
        if fde.value is None or mr.value is None:
            missing.setdefault(str(fde.note or mr.note), []).append(L)
        else:
            points.append((L, fde.value, mr.value))
    if not points and missing and all("no evaluation with sampler" in n for n in missing):
        return (
            points,
            "no evaluation with sampler=all of a heatmap model (python -m home_lab.evaluate)",
        )
    # one line per reason, with the L it holds for (every L of an unfinished run shares one)
    return points, "; ".join(f"L={_ranges(Ls)}: {why}" for why, Ls in missing.items())


def _ranges(values: Sequence[int]) -> str:
    """[0, 1, 2, 5] -> "0-2, 5"."""
    runs: list[list[int]] = []  # [first, last] of each run of consecutive values
    for v in values:
        if runs and runs[-1][1] == v - 1:
            runs[-1][1] = v
        else:
            runs.append([v, v])
    return ", ".join(str(a) if a == b else f"{a}-{b}" for a, b in runs)


def tradeoff_figure(records: Sequence[RunRecord], out: Path) -> Figure:
    """MR_6 vs minFDE_6 over the FDE iterations L, ours beside the paper's leaderboard."""
    points, why = tradeoff_points(records)
    if not points:
        return Figure("tradeoff", None, why or "no heatmap evaluation with sampler=all")
    runs = pick_runs(records, "heatmap", ("tradeoff",) + HEATMAP_SWEEPS)
    split = "/".join(sorted({scored_split(r, f"fde_L{points[0][0]}") for r in runs if r.ok}))
    fig, (zx, ax, bx) = plt.subplots(1, 3, figsize=(15, 4))
    L, fde, mr = (np.array(v) for v in zip(*points, strict=True))
    for a in (zx, ax):
        a.plot(fde, 100 * mr, "o-", color="tab:blue", label="HOME-lab, FDE L = 0..7")
        a.set(xlabel="minFDE$_6$ (m)", ylabel="MR$_6$ (%)")
    for i, l_i in enumerate(L):
        zx.annotate(f"L={l_i}", (fde[i], 100 * mr[i]), textcoords="offset points", xytext=(4, 4))
    zx.set_title(f"ours: the FDE iterations ({split})")
    for label, marker in (("nms", "s"), ("kmeans", "^")):
        f, m = cell(runs, label, "minFDE_6").value, cell(runs, label, "MR_6").value
        if f is not None and m is not None:
            ax.plot([f], [100 * m], marker, color="tab:green", label=label.upper())
    ax.set_title(f"ours: every sampler ({split}; lower-left is better)")
    ax.legend(fontsize=8)
    for name, (f, m) in pv.LEADERBOARD.items():
        colour = "tab:blue" if name.startswith("HOME") else "tab:orange"
        bx.plot([f], [100 * m], "o", color=colour)
        bx.annotate(name, (f, 100 * m), fontsize=6, textcoords="offset points", xytext=(3, 2))
    if any(r.data == "argoverse1" for r in runs):  # same dataset: our curve beside theirs
        bx.plot(fde, 100 * mr, "o-", color="tab:purple", label=f"HOME-lab ({split}), L = 0..7")
        bx.legend(fontsize=7)
    bx.set(
        xlabel="minFDE$_6$ (m)", ylabel="MR$_6$ (%)", title="paper: Argoverse 1 test leaderboard"
    )
    note = f"partial: {why}" if why else None
    drawn = run_labels([r for r in runs if r.ok])  # an unfinished run is a note, not a source
    return Figure("tradeoff", save_figure(fig, out / "fig_tradeoff.png"), note, drawn)


def run_labels(runs: Sequence[RunRecord]) -> tuple[str, ...]:
    return tuple(r.label() for r in runs)


def modalities_figure(records: Sequence[RunRecord], out: Path) -> Figure:
    """MR at fixed k and at the trained k, regression (solid) vs one heatmap model (dashed)."""
    reg = pick_runs(records, "regression", ("modalities",))
    trained = sorted({r.num_modes for r in reg if r.num_modes is not None})
    heat = pick_runs(records, "heatmap", HEATMAP_SWEEPS)
    fig, ax = plt.subplots(figsize=(6, 4))
    colours = {"k": "tab:blue", 1: "tab:orange", 3: "tab:green", 6: "tab:red"}
    drawn, notes = 0, []
    for fixed in ("k", *FIXED_K):
        ks, reg_mr, heat_mr = [], [], []
        for k in trained:
            kk = k if fixed == "k" else fixed
            if isinstance(fixed, int) and fixed > k:
                continue
            runs_k = [r for r in reg if r.num_modes == k]
            c = cell(runs_k, "regression", f"MR_k.{kk}")
            h = cell(heat, "mr", f"MR_k.{kk}")
            ks.append(k)
            reg_mr.append(np.nan if c.value is None else 100 * c.value)
            heat_mr.append(np.nan if h.value is None else 100 * h.value)
            notes += [n for n in (c.note, h.note) if n]
        label = "MR$_k$" if fixed == "k" else f"MR$_{fixed}$"
        if ks and not np.all(np.isnan(reg_mr)):
            ax.plot(ks, reg_mr, "o-", color=colours[fixed], label=f"regression {label}")
            drawn += 1
        if ks and not np.all(np.isnan(heat_mr)):
            ax.plot(ks, heat_mr, "o--", color=colours[fixed], label=f"heatmap {label}")
            drawn += 1
    if not drawn:
        plt.close(fig)
        return Figure("modalities", None, "; ".join(sorted(set(notes))) or "no regression runs")
    ax.set(xlabel="number of modalities k trained (regression) / sampled (heatmap)",
           ylabel="miss rate (%)", xticks=trained)  # fmt: skip
    ax.legend(fontsize=7, ncol=2)
    note = "partial: " + "; ".join(sorted(set(notes))) if notes else None
    path = save_figure(fig, out / "fig_modalities.png")
    return Figure("modalities", path, note, run_labels([r for r in reg + heat if r.ok]))


def calibration_figure(records: Sequence[RunRecord], out: Path) -> Figure:
    """Reliability diagram of the heatmap's expected miss probability; an evaluation with a
    fitted calibration applied (``calibration_after``) is preferred and drawn before / after."""
    evs = [e for e in heatmap_evaluations(records) if e.metrics.get("calibration")]
    if not evs:
        return Figure("calibration", None, "no heatmap evaluation with calibration")
    ev = next((e for e in evs if e.metrics.get("calibration_after")), evs[0])
    cal = ev.metrics["calibration"]
    fig, ax = plt.subplots(figsize=(4.5, 4.5))
    ax.plot([0, 1], [0, 1], ":", color="grey", label="perfect calibration")
    curves = [("HOME-lab", cal), ("calibrated", ev.metrics.get("calibration_after"))]
    for name, table in curves:
        if not table:
            continue
        expected = np.asarray(table["expected_miss"], float)
        observed = np.asarray(table["observed_miss"], float)
        count = np.asarray(table.get("count", np.ones_like(expected)), float)
        keep = count > 0
        ece = table.get("ece")
        label = f"{name}, ECE {ece:.3f}" if isinstance(ece, int | float) else name
        ax.plot(expected[keep], observed[keep], "o-", label=label)
        for x, y, n in zip(expected[keep], observed[keep], count[keep], strict=True):
            ax.annotate(f"{int(n)}", (x, y), fontsize=6, textcoords="offset points", xytext=(3, -8))
    nll = ev.metrics.get("nll")
    seed = f", seed {ev.seed}" if len(evs) > 1 else ""  # one seed's bins: theirs differ
    title = f"calibration of the miss probability ({cal.get('sampler', 'mr')} sampler{seed})"
    if isinstance(nll, int | float):
        title += f"\nendpoint NLL = {nll:.3f} nats"
    ax.set(xlabel="expected miss probability (heatmap)", ylabel="observed miss rate",
           xlim=(0, 1), ylim=(0, 1), title=title)  # fmt: skip
    ax.legend(fontsize=8)
    return Figure("calibration", save_figure(fig, out / "fig_calibration.png"), None, (ev.label(),))

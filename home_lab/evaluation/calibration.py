"""Calibration of heatmap forecasts: expected vs observed miss, and endpoint NLL.

* Expected miss of a sample: the heatmap mass outside the union of the 2 m disks around its
  K endpoints (:func:`home_lab.samplers.endpoint_probabilities`); observed miss: whether the
  nearest of the K endpoints is more than 2 m from the truth. :func:`reliability` bins the
  samples by expected miss (equal-count bins, or equal-width bins on [0, 1]) and reports, per
  bin, the mean expected miss, the observed miss rate and the count, plus the expected
  calibration error (count-weighted mean |expected - observed|). A calibrated heatmap lies
  on the diagonal.
* NLL: ``-log(q / r^2)`` nats, with q the normalised heatmap mass of the pixel holding the
  true endpoint and r the pixel side (m): the negative log of a density per square metre.
  Endpoints outside the grid (or on empty pixels) get q = ``MIN_MASS``.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Final

import numpy as np
import torch

from home_lab.geometry import Grid
from home_lab.io import atomic_path

#: Floor on the pixel mass in the NLL (outside the grid / zero pixels).
MIN_MASS: Final = 1e-9


def endpoint_nll(
    heatmap: torch.Tensor, target_end: torch.Tensor, resolution_m: float
) -> torch.Tensor:
    """(B,) NLL (nats) of the true endpoints under the normalised heatmaps.

    Args:
        heatmap: (B, H, W) non-negative heatmap on ``Grid(H, resolution_m)``.
        target_end: (B, 2) true endpoints, metres (target frame).
        resolution_m: pixel side (m).
    """
    B, H, W = heatmap.shape
    grid = Grid(H, resolution_m)
    mass = heatmap.double()
    mass = mass / mass.sum(dim=(1, 2), keepdim=True).clamp_min(1e-300)
    colrow = torch.floor(grid.to_pixels_t(target_end.double()) + 0.5).long()  # (B, 2)
    col, row = colrow[:, 0], colrow[:, 1]
    inside = (col >= 0) & (col < W) & (row >= 0) & (row < H)
    q = mass[torch.arange(B, device=mass.device), row.clamp(0, H - 1), col.clamp(0, W - 1)]
    q = torch.where(inside, q, torch.zeros_like(q)).clamp_min(MIN_MASS)
    return -torch.log(q) + 2.0 * math.log(resolution_m)


BINNINGS: Final = ("quantile", "uniform")


def _bin_index(e: np.ndarray, num_bins: int, binning: str) -> tuple[np.ndarray, np.ndarray]:
    """(N,) bin of every sample and the num_bins + 1 edges."""
    if binning == "uniform":
        idx = np.minimum((e * num_bins).astype(np.int64), num_bins - 1)
        return idx, np.linspace(0.0, 1.0, num_bins + 1)
    order = np.argsort(e, kind="stable")
    idx = np.empty(len(e), np.int64)
    chunks = np.array_split(order, num_bins)  # equal counts (+-1), ties split by position
    for i, chunk in enumerate(chunks):
        idx[chunk] = i
    starts = [float(e[c[0]]) if len(c) else 1.0 for c in chunks[1:]]
    return idx, np.maximum.accumulate(np.array([0.0, *starts, 1.0]))


def reliability(
    expected_miss: np.ndarray,
    observed_miss: np.ndarray,
    num_bins: int = 10,
    binning: str = "uniform",
) -> dict[str, object]:
    """Reliability table of expected vs observed miss.

    Args:
        expected_miss: (N,) expected miss probabilities in [0, 1].
        observed_miss: (N,) 0 / 1 observed misses.
        num_bins: number of bins.
        binning: ``uniform`` (equal-width bins on [0, 1]) or ``quantile`` (equal-count bins:
            the samples sorted by expected miss, split into ``num_bins`` runs of N / num_bins
            (+-1), so every bin is populated even where the probabilities cluster; the edges
            are the first expected miss of each bin, 0 and 1 at the ends).

    Returns:
        ``bins`` (num_bins + 1 edges), ``binning``, and per bin ``expected_miss`` (mean, None
        if empty), ``observed_miss`` (rate, None if empty), ``count``; ``ece`` (float, NaN if
        N = 0).
    """
    if num_bins < 1:
        raise ValueError(f"reliability: num_bins must be >= 1, got {num_bins}")
    if binning not in BINNINGS:
        raise ValueError(
            f"evaluation.calibration_binning: expected one of {BINNINGS}, got {binning!r}"
        )
    e = np.clip(np.asarray(expected_miss, np.float64), 0.0, 1.0)
    o = np.asarray(observed_miss, np.float64)
    if e.shape != o.shape:
        raise ValueError(f"reliability: shapes differ, {e.shape} vs {o.shape}")
    idx, edges = _bin_index(e, num_bins, binning)
    count = np.bincount(idx, minlength=num_bins)
    sum_e = np.bincount(idx, weights=e, minlength=num_bins)
    sum_o = np.bincount(idx, weights=o, minlength=num_bins)
    mean_e = [float(s / c) if c else None for s, c in zip(sum_e, count, strict=True)]
    mean_o = [float(s / c) if c else None for s, c in zip(sum_o, count, strict=True)]
    gap = np.abs(sum_e - sum_o).sum()
    return {
        "bins": [float(x) for x in edges],
        "binning": binning,
        "expected_miss": mean_e,
        "observed_miss": mean_o,
        "count": [int(c) for c in count],
        "ece": float(gap / len(e)) if len(e) else float("nan"),
    }


def reliability_figure(
    table: dict[str, object],
    path: str | Path,
    title: str = "",
    after: dict[str, object] | None = None,
) -> None:
    """Write the reliability diagram (observed vs expected miss per bin) to the PNG ``path``.

    Args:
        table: the :func:`reliability` table of the raw heatmap.
        path: the PNG file (written atomically).
        title: the title (default: the ECE before, and after when ``after`` is given).
        after: the table of the calibrated expected miss, drawn on the same axes.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(4.5, 4.5))
    ax.plot([0, 1], [0, 1], "k--", lw=1, label="calibrated")
    curves = [("heatmap", table)] + ([("after calibration", after)] if after is not None else [])
    for name, tab in curves:
        exp, obs, cnt = tab["expected_miss"], tab["observed_miss"], tab["count"]
        assert isinstance(exp, list) and isinstance(obs, list) and isinstance(cnt, list)
        pts = [(e, o, c) for e, o, c in zip(exp, obs, cnt, strict=True) if c]
        if not pts:
            continue
        x, y, _ = zip(*pts, strict=True)
        ax.plot(x, y, "o-", ms=4, label=f"{name} (ECE {tab.get('ece', float('nan')):.3f})")
        for xi, yi, ci in pts:
            ax.annotate(str(ci), (xi, yi), fontsize=6, xytext=(3, -8), textcoords="offset points")
    ax.set(xlim=(0, 1), ylim=(0, 1), xlabel="expected miss", ylabel="observed miss")
    binning = table.get("binning", "uniform")
    ax.set_title(title or f"reliability ({binning} bins)")
    ax.legend(loc="upper left", fontsize=8)
    fig.tight_layout()
    try:
        with atomic_path(path, suffix=".png") as tmp:
            fig.savefig(tmp, dpi=120)
    finally:
        plt.close(fig)

"""Scoring with the oracle: endpoint heatmaps, oracle MR_k / minFDE_k, multimodality.

The oracle forecaster of a sequence knows its R re-simulated futures. Its heatmap is the
endpoint density on the model's output grid (:func:`endpoint_heatmap`), to which the project's
samplers apply like to any model heatmap. Without a sampler, :func:`greedy_cover` picks K
endpoints that each cover the most not yet covered samples within the 2 m miss radius (the
MR-optimal greedy choice on the samples), which is what :func:`oracle_metrics` scores. Miss and
FDE are those of :mod:`home_lab.metrics.functional` (forecasts of one step: the endpoints).
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path
from typing import Final

import numpy as np
import pandas as pd
import torch
from scipy.cluster.hierarchy import fcluster, linkage
from scipy.ndimage import gaussian_filter

from home_lab.geometry import PAPER_OUTPUT_GRID, Grid
from home_lab.metrics.functional import min_fde, miss_rate
from home_lab.samplers import mr_sample
from home_lab.types import AV1_HISTORY_STEPS, MISS_THRESHOLD_M, rotation_matrix

MODE_SEPARATION_M: Final = 4.0
MODE_MIN_SHARE: Final = 0.05


def to_target_frame(xy: np.ndarray, origin: np.ndarray, heading: float) -> np.ndarray:
    """(..., 2) city metres -> target frame (origin at ``origin``, +x along ``heading``)."""
    return (np.asarray(xy, np.float64) - origin) @ rotation_matrix(heading)


def endpoint_heatmap(
    futures: np.ndarray, origin: np.ndarray, heading: float, grid: Grid, sigma_px: float = 1.0
) -> np.ndarray:
    """Oracle heatmap: density of the R endpoint samples on ``grid``.

    Args:
        futures: (R, T_f, 2) city-frame oracle futures.
        origin: (2,) city position of the target frame.
        heading: city heading of the target frame, radians.
        grid: output grid (e.g. ``PAPER_OUTPUT_GRID``).
        sigma_px: Gaussian smoothing in pixels (0: a plain histogram).

    Returns:
        (H, W) float64 summing to the share of samples inside the grid.
    """
    local = to_target_frame(futures[:, -1], origin, heading)
    idx = grid.pixel_index(local)
    inside = grid.contains(local)
    heat = np.zeros((grid.size_px, grid.size_px))
    np.add.at(heat, (idx[inside, 1], idx[inside, 0]), 1.0 / len(local))
    if sigma_px > 0:
        heat = gaussian_filter(heat, sigma_px, mode="constant")
    return heat


def greedy_cover(points: np.ndarray, k: int, radius_m: float = MISS_THRESHOLD_M) -> np.ndarray:
    """K centres among ``points`` (R, 2), each covering the most uncovered points within radius.

    Once every point is covered, later centres repeat the best remaining candidate (so the
    result always has K rows).
    """
    if k < 1:
        raise ValueError(f"greedy_cover: k must be >= 1, got {k}")
    near = np.linalg.norm(points[:, None] - points[None], axis=-1) <= radius_m  # (R, R)
    left = np.ones(len(points), bool)
    out = []
    for _ in range(k):
        gain = (near & left[None]).sum(1)
        c = int(np.argmax(gain))
        out.append(points[c])
        left &= ~near[c]
    return np.stack(out)


def count_modes(
    endpoints: np.ndarray,
    separation_m: float = MODE_SEPARATION_M,
    min_share: float = MODE_MIN_SHARE,
) -> int:
    """Modes of (R, 2) endpoint samples: single-linkage clusters more than ``separation_m``
    apart holding at least ``min_share`` of the samples each."""
    if len(endpoints) < 2:
        return len(endpoints)
    labels = fcluster(linkage(endpoints, method="single"), t=separation_m, criterion="distance")
    shares = np.bincount(labels)[1:] / len(endpoints)
    return int((shares >= min_share).sum())


def endpoint_scores(
    forecasts: np.ndarray, truth: np.ndarray, ks: tuple[int, ...], prefix: str = ""
) -> dict[str, list[float]]:
    """Per-sequence MR_k and minFDE_k of endpoint forecasts, by :mod:`home_lab.metrics.functional`.

    Args:
        forecasts: (N, K, 2) endpoints in metres, in pick order (the first k are scored for k).
        truth: (N, 2) realised endpoints, same frame.
        ks: numbers of forecasts (each at most K).
        prefix: prepended to the keys (``"sampler_"``).

    Returns:
        ``{prefix}MR_k`` and ``{prefix}minFDE_k`` -> N values each.
    """
    pred = torch.from_numpy(np.asarray(forecasts, np.float64))[:, :, None]  # (N, K, 1, 2)
    target = torch.from_numpy(np.asarray(truth, np.float64))[:, None]  # (N, 1, 2)
    out: dict[str, list[float]] = {}
    for k in ks:
        out[f"{prefix}MR_{k}"] = miss_rate(pred, target, None, k, MISS_THRESHOLD_M).tolist()
        out[f"{prefix}minFDE_{k}"] = min_fde(pred, target, None, k).tolist()
    return out


def covered_share(points: np.ndarray, centres: np.ndarray) -> float:
    """Share of (R, 2) ``points`` within the miss radius of any of the (K, 2) ``centres``."""
    near = np.linalg.norm(points[:, None] - centres[None], axis=-1) <= MISS_THRESHOLD_M  # (R, K)
    return float(near.any(axis=1).mean())


def oracle_metrics(
    oracle: dict[str, np.ndarray], truth: dict[str, np.ndarray], ks: tuple[int, ...] = (1, 6)
) -> dict[str, float]:
    """Oracle MR_k / minFDE_k (greedy cover) against the realised futures, plus modality.

    Args:
        oracle: seq_id -> (R, T_f, 2) oracle futures.
        truth: seq_id -> (T_f, 2) realised futures (same frame).
        ks: numbers of forecasts.

    Returns:
        ``MR_k``, ``minFDE_k``, ``expected_MR_k`` (uncovered sample share), ``multimodal_share``
        (share of sequences with >= 2 modes more than 4 m apart), ``mean_modes``, ``count``.
    """
    ids = [i for i in oracle if i in truth]
    if not ids:
        raise ValueError("oracle_metrics: no sequence id is in both the oracle and the truth")
    ends = [oracle[i][:, -1] for i in ids]  # N x (R, 2)
    # greedy picks are sequential: the first k of max(ks) centres are the k-centre cover
    centres = np.stack([greedy_cover(e, max(ks)) for e in ends])  # (N, K, 2)
    res = endpoint_scores(centres, np.stack([truth[i][-1] for i in ids]), ks)
    for k in ks:
        res[f"expected_MR_{k}"] = [
            1.0 - covered_share(e, c[:k]) for e, c in zip(ends, centres, strict=True)
        ]
    modes = [count_modes(e) for e in ends]
    out = {k: float(np.mean(v)) for k, v in res.items()}
    out["multimodal_share"] = float(np.mean(np.array(modes) >= 2))
    out["mean_modes"] = float(np.mean(modes))
    out["count"] = float(len(ids))
    return out


def read_target_tracks(data_dir: Path) -> dict[str, np.ndarray]:
    """AGENT tracks (T, 2) of every CSV in an Argoverse 1 ``data/`` folder, city metres."""
    out = {}
    for path in sorted(Path(data_dir).glob("*.csv")):
        df = pd.read_csv(path)
        if "OBJECT_TYPE" not in df.columns:
            raise ValueError(f"{path}: no OBJECT_TYPE column")
        agent = df[df["OBJECT_TYPE"] == "AGENT"].sort_values("TIMESTAMP")
        out[path.stem] = agent[["X", "Y"]].to_numpy(np.float64)
    return out


def read_target_futures(data_dir: Path, num_history: int = 20) -> dict[str, np.ndarray]:
    """Realised AGENT futures (T_f, 2) of every CSV in an Argoverse 1 ``data/`` folder."""
    return {k: v[num_history:] for k, v in read_target_tracks(data_dir).items()}


def sampler_metrics(
    oracle: dict[str, np.ndarray],
    tracks: dict[str, np.ndarray],
    ks: tuple[int, ...] = (1, 6),
    grid: Grid = PAPER_OUTPUT_GRID,
    num_history: int = AV1_HISTORY_STEPS,
    batch: int = 32,
    sampler: Callable[[torch.Tensor, int, float], torch.Tensor] | None = None,
) -> dict[str, float]:
    """Oracle MR_k / minFDE_k with a project sampler applied to the oracle heatmap.

    The heatmap of each sequence is :func:`endpoint_heatmap` on ``grid`` in the target frame
    (origin: last observed position, heading: the last observed 0.2 s of motion); the first
    k picks of the sampler (default :func:`home_lab.samplers.mr_sample`, greedy, in pick
    order; any ``(heatmap (B, H, W), k, resolution_m) -> (B, k, 2)`` function, e.g. the FDE
    sampler via ``functools.partial``) are the k forecasts; an unordered sampler is run once
    per k instead.

    Args:
        oracle: seq_id -> (R, T_f, 2) oracle futures.
        tracks: seq_id -> (T_h + T_f, 2) realised target tracks.
        ks: numbers of forecasts.
        grid: output grid of the model (default: the paper's 288 px at 0.5 m).
        num_history: observed steps T_h.
        batch: heatmaps per sampler call.
        sampler: the sampler (None: the MR sampler, whose picks are in greedy order).

    Returns:
        ``sampler_MR_k`` and ``sampler_minFDE_k`` for each k.
    """
    ordered = sampler is None
    fn = mr_sample if sampler is None else sampler
    ids = [i for i in oracle if i in tracks]
    res: dict[str, list[float]] = {}
    for lo in range(0, len(ids), batch):
        chunk = ids[lo : lo + batch]
        frames = []
        for i in chunk:
            hist = tracks[i][:num_history]
            d = hist[-1] - hist[-3]
            frames.append((hist[-1], float(np.arctan2(d[1], d[0]))))
        heat = np.stack(
            [
                endpoint_heatmap(oracle[i], o, h, grid)
                for i, (o, h) in zip(chunk, frames, strict=True)
            ]
        )
        hm = torch.from_numpy(heat)  # (B, H, W)
        gt = np.stack(
            [to_target_frame(tracks[i][-1], o, h) for i, (o, h) in zip(chunk, frames, strict=True)]
        )  # (B, 2)
        if ordered:  # one call: its first k picks are the k forecasts
            picks = fn(hm, max(ks), grid.resolution_m).double().numpy()  # (B, K, 2)
            scores = [endpoint_scores(picks, gt, ks, "sampler_")]
        else:
            scores = [endpoint_scores(fn(hm, k, grid.resolution_m).double().numpy(), gt, (k,),
                                      "sampler_") for k in ks]  # fmt: skip
        for part in scores:
            for key, values in part.items():
                res.setdefault(key, []).extend(values)
    return {k: float(np.mean(v)) for k, v in res.items()}


def multimodality_report(split_dir: Path, reference: str = "oracle") -> dict[str, float]:
    """Metrics of a reference (``oracle`` or ``observable``) of a generated split folder
    (``<out>/val``) with its ``<reference>.h5``.

    Greedy-cover scores and modality (:func:`oracle_metrics`) plus the project's MR sampler
    on the reference's heatmap (:func:`sampler_metrics`).
    """
    from home_lab.synth.oracle import load_oracle

    split_dir = Path(split_dir)
    oracle = load_oracle(split_dir / f"{reference}.h5")
    tracks = read_target_tracks(split_dir / "data")
    futures = {k: v[AV1_HISTORY_STEPS:] for k, v in tracks.items()}
    return {**oracle_metrics(oracle, futures), **sampler_metrics(oracle, tracks)}


def format_report(metrics: dict[str, float], reference: str = "oracle") -> str:
    """A small text table of :func:`oracle_metrics` output."""
    rows = [f"{k:>18s}  {v:8.3f}" for k, v in metrics.items()]
    return f"{reference} report\n" + "\n".join(rows)

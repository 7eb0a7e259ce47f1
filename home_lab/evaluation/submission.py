"""Leaderboard submission files from evaluated forecasts (city frame, written atomically).

* Argoverse 1 (:func:`write_argoverse1`): an HDF5 file with one dataset
  ``argoverse_forecasting`` of float64 rows ``[seq_id, x, y, prob]``: for every sequence its
  n trajectories one after the other, T_f (30) rows each, so n x 30 rows per sequence; the
  n probabilities of a sequence sum to 1 (each repeated on its 30 rows).
* Argoverse 2 (:func:`write_argoverse2`): a parquet table with one row per (scenario,
  track, mode): ``scenario_id`` (str), ``track_id`` (str), ``probability`` (float, summing
  to 1 per scenario and track), ``predicted_trajectory_x`` / ``predicted_trajectory_y``
  (lists of T_f floats, city metres).

Both write through :func:`home_lab.io.atomic_path` (a temporary name, then a rename), so a
failed run never leaves a half-written file.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Final

import h5py
import numpy as np
import pandas as pd

from home_lab.io import atomic_path
from home_lab.types import AV1_FUTURE_STEPS, AV2_FUTURE_STEPS

AV1_DATASET: Final = "argoverse_forecasting"


def to_city(traj: np.ndarray, origin: np.ndarray, heading: np.ndarray) -> np.ndarray:
    """(N, K, T, 2) target-frame metres -> city metres, with (N, 2) origins, (N,) headings."""
    c, s = np.cos(heading), np.sin(heading)
    rot = np.stack([np.stack([c, -s], -1), np.stack([s, c], -1)], -2)  # (N, 2, 2)
    return np.einsum("nij,nktj->nkti", rot, traj.astype(np.float64)) + origin[:, None, None]


def normalised(prob: np.ndarray, path: Path) -> np.ndarray:
    """(N, K) probabilities renormalised to sum 1 per row (uniform where a row sums to 0)."""
    p = np.asarray(prob, np.float64)
    if not np.all(np.isfinite(p)) or np.any(p < 0):
        raise ValueError(f"{path}: probabilities must be finite and non-negative")
    total = p.sum(axis=1, keepdims=True)
    return np.where(total > 0, p / np.where(total > 0, total, 1.0), 1.0 / p.shape[1])


def _check(
    traj: np.ndarray, prob: np.ndarray, ids: Sequence[str], path: Path, steps: int, name: str
) -> None:
    """What the official loader of ``name`` would reject, refused before anything is written:
    the layout, a horizon other than ``steps``, non-finite values, duplicate ids."""
    if traj.ndim != 4 or traj.shape[-1] != 2:
        raise ValueError(f"{path}: trajectories must be (N, K, T, 2), got {traj.shape}")
    if traj.shape[2] != steps:
        raise ValueError(
            f"{path}: {name} forecasts have {steps} future steps ({steps / 10:g} s at 10 Hz); "
            f"these have {traj.shape[2]}: evaluate a model trained for {name}'s horizon"
        )
    if not (np.isfinite(traj).all() and np.isfinite(prob).all()):
        raise ValueError(f"{path}: the trajectories or probabilities hold NaN or inf")
    if prob.shape != traj.shape[:2] or len(ids) != traj.shape[0]:
        raise ValueError(
            f"{path}: need (N, K) = {traj.shape[:2]} probabilities and N = {traj.shape[0]} "
            f"ids, got {prob.shape} and {len(ids)}"
        )
    if len(set(ids)) != len(ids):
        raise ValueError(f"{path}: duplicate sequence ids")


def write_argoverse1(
    path: Path, seq_ids: Sequence[str], traj_city: np.ndarray, prob: np.ndarray
) -> Path:
    """Write an Argoverse 1 forecasting submission.

    Args:
        path: output ``.h5`` file.
        seq_ids: N sequence ids (Argoverse 1 ids are integers).
        traj_city: (N, K, T_f, 2) trajectories, city metres.
        prob: (N, K) probabilities (renormalised per sequence here).
    """
    path = Path(path)
    _check(traj_city, prob, seq_ids, path, AV1_FUTURE_STEPS, "Argoverse 1")
    try:
        ids = np.array([int(s) for s in seq_ids], np.float64)
    except ValueError as err:
        raise ValueError(f"{path}: Argoverse 1 seq_id must be integers ({err})") from err
    n, k, t, _ = traj_city.shape
    p = normalised(prob, path)
    rows = np.empty((n, k, t, 4), np.float64)
    rows[..., 0] = ids[:, None, None]
    rows[..., 1:3] = traj_city
    rows[..., 3] = p[:, :, None]
    with atomic_path(path) as tmp, h5py.File(tmp, "w") as f:
        f.create_dataset(AV1_DATASET, data=rows.reshape(-1, 4), compression="gzip")
        f.attrs["rows_per_trajectory"] = t
        f.attrs["trajectories_per_sequence"] = k
    return path


def write_argoverse2(
    path: Path,
    scenario_ids: Sequence[str],
    track_ids: Sequence[str],
    traj_city: np.ndarray,
    prob: np.ndarray,
) -> Path:
    """Write an Argoverse 2 single-agent forecasting submission (parquet).

    Args:
        path: output ``.parquet`` file.
        scenario_ids: N scenario ids.
        track_ids: N focal track ids.
        traj_city: (N, K, T_f, 2) trajectories, city metres.
        prob: (N, K) probabilities (renormalised per scenario here).
    """
    path = Path(path)
    _check(traj_city, prob, scenario_ids, path, AV2_FUTURE_STEPS, "Argoverse 2")
    if len(track_ids) != len(scenario_ids):
        raise ValueError(f"{path}: {len(track_ids)} track ids for {len(scenario_ids)} scenarios")
    n, k, _, _ = traj_city.shape
    p = normalised(prob, path)
    table = pd.DataFrame(
        {
            "scenario_id": np.repeat(np.asarray(scenario_ids, dtype=object), k),
            "track_id": np.repeat(np.asarray(track_ids, dtype=object), k),
            "probability": p.reshape(-1),
            "predicted_trajectory_x": list(traj_city[..., 0].reshape(n * k, -1)),
            "predicted_trajectory_y": list(traj_city[..., 1].reshape(n * k, -1)),
        }
    )
    with atomic_path(path) as tmp:
        table.to_parquet(tmp, index=False)
    return path

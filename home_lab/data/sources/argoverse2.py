"""Argoverse 2 motion-forecasting scenarios: parquet tracks + JSON map -> :class:`Scene`.

Layout (official download): ``<root>/{train,val,test}/<scenario_id>/`` holding
``scenario_<scenario_id>.parquet`` and ``log_map_archive_<scenario_id>.json``. The parquet has
one row per (track, timestep): ``track_id``, ``object_type``, ``timestep`` (0 .. 109 at 10 Hz;
50 observed + 60 future, the test split stops at 50), ``position_x`` / ``position_y`` (city
metres), ``heading`` (rad), and per-scenario constants ``focal_track_id``, ``city``,
``scenario_id``, ``start_timestamp`` / ``end_timestamp`` (ns), ``num_timestamps``. The AV's
track id is ``"AV"``. Read with pandas / pyarrow; the ``av2`` package is not needed.
"""

from __future__ import annotations

from pathlib import Path
from typing import Final

import numpy as np
import pandas as pd
import pyarrow as pa
import pyarrow.parquet as pq

from home_lab.data.errors import DataError
from home_lab.data.sources.argoverse2_map import LANE_TYPES, Argoverse2Map
from home_lab.types import AV2_HISTORY_STEPS, AgentType, Scene

SPLITS: Final = ("train", "val", "test")
#: Columns that hold one value for the whole scenario.
_CONSTANT_COLUMNS: Final = (
    "focal_track_id",
    "city",
    "scenario_id",
    "start_timestamp",
    "end_timestamp",
    "num_timestamps",
)
COLUMNS: Final = (
    "track_id",
    "object_type",
    "timestep",
    "position_x",
    "position_y",
    "heading",
) + _CONSTANT_COLUMNS
_FLOAT_COLUMNS: Final = ("position_x", "position_y", "heading", "start_timestamp", "end_timestamp")
#: The track id Argoverse 2 gives the autonomous vehicle.
AV_TRACK_ID: Final = "AV"
#: Argoverse 2 object types -> :class:`AgentType` (the focal track becomes TARGET).
OBJECT_TYPES: Final = {
    "vehicle": AgentType.VEHICLE,
    "bus": AgentType.VEHICLE,
    "motorcyclist": AgentType.VEHICLE,
    "pedestrian": AgentType.PEDESTRIAN,
    "cyclist": AgentType.CYCLIST,
    "riderless_bicycle": AgentType.OTHER,
    "static": AgentType.OTHER,
    "background": AgentType.OTHER,
    "construction": AgentType.OTHER,
    "unknown": AgentType.OTHER,
}


def discover_scenarios(root: Path, split: str | None = None) -> list[Path]:
    """Sorted scenario folders (those holding a ``scenario_*.parquet``) of a split.

    Args:
        root: the split folder itself, or the dataset root when ``split`` is given.
        split: ``train``, ``val`` or ``test`` to look in ``root / split``.

    Raises:
        DataError: unknown split, a missing folder, or a folder without scenarios.
    """
    if split is not None and split not in SPLITS:
        raise DataError(root, "split", f"expected one of {SPLITS}, got {split!r}", "empty_split")
    folder = Path(root) if split is None else Path(root) / split
    if not folder.is_dir():
        raise DataError(folder, "", "scenario folder does not exist", "empty_split")
    found = sorted(d for d in folder.iterdir() if d.is_dir() and any(d.glob("scenario_*.parquet")))
    if not found:
        raise DataError(
            folder,
            "",
            "holds no scenario folders (expected <scenario_id>/scenario_<scenario_id>.parquet)",
            "empty_split",
        )
    return found


def scenario_files(scenario_dir: Path) -> tuple[Path, Path]:
    """The (parquet, map JSON) pair of a scenario folder.

    Raises:
        DataError: the folder is missing, or holds no or several files of either kind.
    """
    scenario_dir = Path(scenario_dir)
    if not scenario_dir.is_dir():
        raise DataError(scenario_dir, "", "scenario folder does not exist", "missing_scenario")
    found = []
    for pattern, reason in (
        ("scenario_*.parquet", "missing_scenario"),
        ("log_map_archive_*.json", "missing_map"),
    ):
        files = sorted(scenario_dir.glob(pattern))
        if len(files) != 1:
            raise DataError(
                scenario_dir, pattern, f"expected exactly one such file, found {len(files)}", reason
            )
        found.append(files[0])
    return found[0], found[1]


def read_tracks_table(path: Path) -> pd.DataFrame:
    """Read and validate a scenario parquet (columns, numbers, no NaN, constant columns)."""
    try:
        table = pq.read_table(path)
    except (OSError, ValueError, pa.ArrowException) as exc:
        raise DataError(path, "", f"cannot read parquet: {exc}", "unreadable") from exc
    missing = [c for c in COLUMNS if c not in table.column_names]
    if missing:
        raise DataError(
            path, ",".join(missing), f"missing columns; expected {COLUMNS}", "missing_column"
        )
    df = table.select(list(COLUMNS)).to_pandas()
    if df.empty:
        raise DataError(path, "", "the table has no rows", "empty")
    for col in (*_FLOAT_COLUMNS, "timestep", "num_timestamps"):
        values = df[col]
        if not pd.api.types.is_numeric_dtype(values) or pd.api.types.is_bool_dtype(values):
            raise DataError(path, col, f"expected numbers, got dtype {values.dtype}", "non_numeric")
        if values.isna().any() or not np.isfinite(values.to_numpy(np.float64)).all():
            bad = int((~np.isfinite(values.to_numpy(np.float64))).sum())
            raise DataError(path, col, f"expected finite numbers, found {bad} NaN/inf", "nan")
    for col in ("timestep", "num_timestamps"):
        if not pd.api.types.is_integer_dtype(df[col]):
            raise DataError(path, col, f"expected integers, got {df[col].dtype}", "non_numeric")
    for col in _CONSTANT_COLUMNS:
        distinct = df[col].nunique()
        if distinct != 1:
            msg = f"expected one value for the whole scenario, found {distinct}"
            raise DataError(path, col, msg, "inconsistent")
    return df


def _check_ids(scenario_dir: Path, parquet: Path, map_json: Path, content_id: str) -> None:
    """The folder, both file names and the table's ``scenario_id`` name one scenario (a copy
    of another scenario's file would otherwise give two samples the same id, or a map of
    another place)."""
    folder_id = scenario_dir.name
    for path, found, what in (
        (parquet, content_id, "its scenario_id column"),
        (parquet, parquet.stem.removeprefix("scenario_"), "its file name"),
        (map_json, map_json.stem.removeprefix("log_map_archive_"), "its file name"),
    ):
        if found != folder_id:
            raise DataError(
                path,
                "scenario_id",
                f"{what} names scenario {found!r}, but it lies in the folder of {folder_id!r}",
                "id_mismatch",
            )


def _time_grid(df: pd.DataFrame, path: Path, num_history: int) -> np.ndarray:
    """(T,) float64 seconds of the scenario's steps, validated against ``timestep``."""
    num = int(df["num_timestamps"].iloc[0])
    if num < num_history:
        raise DataError(
            path, "num_timestamps", f"{num} steps, the history needs {num_history}", "short_history"
        )
    steps = df["timestep"].to_numpy(np.int64)
    if steps.min() < 0 or steps.max() >= num:
        raise DataError(
            path,
            "timestep",
            f"expected values in [0, {num}), got {steps.min()}..{steps.max()}",
            "bad_timestep",
        )
    start, end = float(df["start_timestamp"].iloc[0]), float(df["end_timestamp"].iloc[0])
    if end < start:
        msg = "expected end_timestamp >= start_timestamp"
        raise DataError(path, "end_timestamp", msg, "bad_timestep")
    return np.linspace(start, end, num) * 1e-9  # ns -> s


def _agent_types(
    df: pd.DataFrame, path: Path, codes: np.ndarray, track_ids: list[str], focal_id: str
) -> np.ndarray:
    """(N,) int8 :class:`AgentType` of each track (first row's ``object_type``)."""
    first_row = np.unique(codes, return_index=True)[1]
    obj = df["object_type"].to_numpy()[first_row]
    types = np.empty(len(track_ids), np.int8)
    for i, (tid, name) in enumerate(zip(track_ids, obj, strict=True)):
        if tid == focal_id:
            types[i] = AgentType.TARGET
        elif tid == AV_TRACK_ID:
            types[i] = AgentType.AV
        elif name in OBJECT_TYPES:
            types[i] = OBJECT_TYPES[name]
        else:
            raise DataError(
                path,
                "object_type",
                f"track {tid}: unknown type {name!r}, expected one of {sorted(OBJECT_TYPES)}",
                "unknown_type",
            )
    return types


def _check_focal(
    path: Path,
    focal_id: str,
    track_ids: list[str],
    valid: np.ndarray,
    num_history: int,
    min_focal_history: int,
) -> int:
    """Row of the focal track, after checking it is observed enough."""
    if focal_id not in track_ids:
        raise DataError(path, "focal_track_id", f"focal track {focal_id!r} has no rows", "no_agent")
    target = track_ids.index(focal_id)
    observed = int(valid[target, :num_history].sum())
    if observed < min_focal_history or not valid[target, num_history - 1]:
        raise DataError(
            path,
            "timestep",
            f"focal track {focal_id!r} has {observed} of {num_history} observed steps "
            f"(needs {min_focal_history}, including the last one, {num_history - 1})",
            "short_history",
        )
    return target


def _track_arrays(
    df: pd.DataFrame, path: Path, n_steps: int
) -> tuple[list[str], np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Scatter the rows onto the (track, step) grid.

    Returns:
        track ids (N, in order of first appearance), (rows,) int64 track code of each row,
        positions (N, T, 2) and headings (N, T) float64 zero where not valid, valid (N, T).

    Raises:
        DataError: a track with two rows for one timestep.
    """
    codes, uniques = pd.factorize(df["track_id"].astype(str), sort=False)
    codes = codes.astype(np.int64)
    n = len(uniques)
    slot = codes * n_steps + df["timestep"].to_numpy(np.int64)
    uniq, counts = np.unique(slot, return_counts=True)
    if (counts > 1).any():
        dup = int(uniq[np.argmax(counts > 1)])
        msg = f"track {uniques[dup // n_steps]} has several rows for timestep {dup % n_steps}"
        raise DataError(path, "timestep", msg, "duplicate_timestamp")
    positions = np.zeros((n * n_steps, 2), np.float64)
    headings = np.zeros(n * n_steps, np.float64)
    valid = np.zeros(n * n_steps, bool)
    positions[slot, 0] = df["position_x"].to_numpy(np.float64)
    positions[slot, 1] = df["position_y"].to_numpy(np.float64)
    headings[slot] = df["heading"].to_numpy(np.float64)
    valid[slot] = True
    return (
        [str(t) for t in uniques],
        codes,
        positions.reshape(n, n_steps, 2),
        headings.reshape(n, n_steps),
        valid.reshape(n, n_steps),
    )


def load_scenario(
    scenario_dir: Path,
    num_history: int = AV2_HISTORY_STEPS,
    min_focal_history: int = AV2_HISTORY_STEPS,
    centerline_spacing_m: float = 1.0,
    drivable_resolution_m: float = 0.5,
    lane_types: tuple[str, ...] = LANE_TYPES,
) -> Scene:
    """Read one Argoverse 2 scenario folder into a :class:`Scene` (city frame).

    Args:
        scenario_dir: folder with ``scenario_<id>.parquet`` and ``log_map_archive_<id>.json``.
        num_history: observed steps T_h (50 for Argoverse 2); the rest is future.
        min_focal_history: observed steps the focal track must have (always the last one).
        centerline_spacing_m: vertex spacing of the lane centerlines, metres.
        drivable_resolution_m: pixel side of the drivable masks of local maps, metres.
        lane_types: lane types to keep in the map.

    Returns:
        The scene: positions (N, T, 2) and headings (N, T) zero where not valid, the focal
        track as the target (``AgentType.TARGET``), the ``"AV"`` track as ``AgentType.AV``.

    Raises:
        DataError: missing files or columns, non-numeric / NaN values, duplicate timesteps,
            no or too short focal track, or a missing or corrupt map.
    """
    if not 1 <= min_focal_history <= num_history:
        raise ValueError(
            f"min_focal_history must be in [1, {num_history}], got {min_focal_history}"
        )
    parquet, map_json = scenario_files(Path(scenario_dir))
    df = read_tracks_table(parquet)
    _check_ids(Path(scenario_dir), parquet, map_json, str(df["scenario_id"].iloc[0]))
    timestamps = _time_grid(df, parquet, num_history)
    track_ids, codes, positions, headings, valid = _track_arrays(df, parquet, len(timestamps))
    focal_id = str(df["focal_track_id"].iloc[0])
    target = _check_focal(parquet, focal_id, track_ids, valid, num_history, min_focal_history)
    types = _agent_types(df, parquet, codes, track_ids, focal_id)
    city_map = Argoverse2Map.from_json(
        map_json, centerline_spacing_m, drivable_resolution_m, lane_types
    )
    return Scene(
        seq_id=str(df["scenario_id"].iloc[0]),
        city=str(df["city"].iloc[0]),
        timestamps=timestamps,
        track_ids=track_ids,
        agent_types=types,
        positions=positions,
        valid=valid,
        target_index=target,
        num_history=num_history,
        map=city_map,
        headings=headings,
    )

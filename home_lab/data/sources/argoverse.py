"""Sources of the official Argoverse 1 and Argoverse 2 motion-forecasting downloads."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any

from home_lab.data.sources.argoverse1 import SPLIT_DIRS, discover_split, load_maps, read_sequence
from home_lab.data.sources.argoverse1_map import Argoverse1Map
from home_lab.types import AV1_HISTORY_STEPS, AV2_HISTORY_STEPS, DEFAULT_LANE_WIDTH_M, Scene


class Argoverse1Source:
    """Argoverse 1 (and the synthetic world, which writes the same format).

    Args:
        root: folder holding ``train/data``, ``val/data``, ``test_obs/data``.
        map_dir: the ``map_files/`` folder.
        num_history: observed steps.
        lane_width_m: lane width used to derive boundaries.
    """

    def __init__(
        self,
        root: str | Path,
        map_dir: str | Path,
        num_history: int = AV1_HISTORY_STEPS,
        lane_width_m: float = DEFAULT_LANE_WIDTH_M,
    ) -> None:
        self.root = Path(root)
        self.map_dir = Path(map_dir)
        self.num_history = num_history
        self.derived_lane_width_m: float | None = lane_width_m
        self._maps: dict[str, Argoverse1Map] | None = None

    def __getstate__(self) -> dict[str, Any]:
        state = self.__dict__.copy()
        state["_maps"] = None  # workers load their own
        return state

    @property
    def maps(self) -> dict[str, Argoverse1Map]:
        if self._maps is None:
            self._maps = load_maps(self.map_dir)
        return self._maps

    def options(self) -> dict[str, Any]:
        return {"num_history": self.num_history, "lane_width_m": self.derived_lane_width_m}

    def discover(self, split: str) -> list[Path]:
        return discover_split(self.root, split)

    def shared_inputs(self) -> list[Path]:
        """The files of ``map_dir`` (the city maps)."""
        if not self.map_dir.is_dir():
            return []
        return sorted(p for p in self.map_dir.iterdir() if p.is_file())

    def load(self, item: Path) -> Scene:
        # train / val carry their futures; the test split may (the synthetic world's does)
        test = Path(item).parent.parent.name == SPLIT_DIRS["test"].split("/")[0]
        return read_sequence(item, self.maps, self.num_history, labelled=None if test else True)


class Argoverse2Source:
    """Argoverse 2 motion forecasting: ``<root>/<split>/<scenario_id>/`` folders.

    The parquet reader (pyarrow) is imported on first use, not with this class.

    Args:
        root: folder holding ``train``, ``val``, ``test``.
        num_history: observed steps (50 in Argoverse 2).
        min_focal_history: fewest observed focal-track steps a scenario may have.
        centerline_spacing_m: vertex spacing of the derived centerlines.
        drivable_resolution_m: pixel size of the local drivable-area mask.
        lane_types: lane types kept in the local map.
    """

    def __init__(
        self,
        root: str | Path,
        num_history: int = AV2_HISTORY_STEPS,
        min_focal_history: int = AV2_HISTORY_STEPS,
        centerline_spacing_m: float = 1.0,
        drivable_resolution_m: float = 0.5,
        lane_types: Sequence[str] = ("VEHICLE", "BIKE", "BUS"),
    ) -> None:
        self.root = Path(root)
        self.num_history = num_history
        self.min_focal_history = min_focal_history
        self.centerline_spacing_m = centerline_spacing_m
        self.drivable_resolution_m = drivable_resolution_m
        self.lane_types = tuple(lane_types)
        self.derived_lane_width_m: float | None = None

    def options(self) -> dict[str, Any]:
        return {
            "num_history": self.num_history,
            "min_focal_history": self.min_focal_history,
            "centerline_spacing_m": self.centerline_spacing_m,
            "drivable_resolution_m": self.drivable_resolution_m,
            "lane_types": list(self.lane_types),
        }

    def discover(self, split: str) -> list[Path]:
        from home_lab.data.sources.argoverse2 import discover_scenarios

        return discover_scenarios(self.root / split)

    def shared_inputs(self) -> list[Path]:
        """None: each scenario folder holds its own map (part of its inputs)."""
        return []

    def load(self, item: Path) -> Scene:
        from home_lab.data.sources.argoverse2 import load_scenario

        return load_scenario(
            item,
            num_history=self.num_history,
            min_focal_history=self.min_focal_history,
            centerline_spacing_m=self.centerline_spacing_m,
            drivable_resolution_m=self.drivable_resolution_m,
            lane_types=self.lane_types,
        )

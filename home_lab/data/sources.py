"""Sequence sources: where the sequences of a split are and how one becomes a Scene.

A source is a small picklable object; it loads heavy state (city maps) lazily, once per
process, so a preprocessing worker pays for the maps once.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any, Protocol

from home_lab.data.argoverse1 import discover_split, load_maps, read_sequence
from home_lab.data.argoverse1_map import Argoverse1Map
from home_lab.types import AV1_HISTORY_STEPS, AV2_HISTORY_STEPS, DEFAULT_LANE_WIDTH_M, Scene


class SequenceSource(Protocol):
    """What preprocessing needs from a dataset."""

    #: Lane width if lane boundaries are derived from centerlines (not stored in the cache).
    derived_lane_width_m: float | None

    def discover(self, split: str) -> list[Path]:
        """Sorted items (files or folders), one per sequence."""
        ...

    def load(self, item: Path) -> Scene:
        """Read one sequence; raises DataError on bad input."""
        ...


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

    def discover(self, split: str) -> list[Path]:
        return discover_split(self.root, split)

    def load(self, item: Path) -> Scene:
        return read_sequence(item, self.maps, self.num_history)


class Argoverse2Source:
    """Argoverse 2 motion forecasting: ``<root>/<split>/<scenario_id>/`` folders.

    Args:
        root: folder holding ``train``, ``val``, ``test``.
    """

    def __init__(self, root: str | Path, num_history: int = AV2_HISTORY_STEPS) -> None:
        self.root = Path(root)
        self.num_history = num_history
        self.derived_lane_width_m: float | None = None

    def discover(self, split: str) -> list[Path]:
        from home_lab.data.argoverse2 import discover_scenarios

        return discover_scenarios(self.root / split)

    def load(self, item: Path) -> Scene:
        from home_lab.data.argoverse2 import load_scenario

        scene = load_scenario(item)
        if scene.num_history != self.num_history:
            raise ValueError(
                f"{item}: Argoverse 2 scenarios observe {scene.num_history} steps; "
                f"data.source.num_history={self.num_history} is not supported"
            )
        return scene

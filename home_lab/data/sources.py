"""Sequence sources: where the sequences of a split are and how one becomes a Scene.

A source is a small picklable object; it loads heavy state (city maps) lazily, once per
process, so a preprocessing worker pays for the maps once.
"""

from __future__ import annotations

import json
import os
import shutil
from collections.abc import Sequence
from pathlib import Path
from typing import Any, Protocol

from home_lab.data.argoverse1 import discover_split, load_maps, read_sequence
from home_lab.data.argoverse1_map import Argoverse1Map
from home_lab.data.errors import DataError
from home_lab.synth import GENERATOR_VERSION
from home_lab.types import AV1_HISTORY_STEPS, AV2_HISTORY_STEPS, DEFAULT_LANE_WIDTH_M, Scene


class SequenceSource(Protocol):
    """What preprocessing needs from a dataset."""

    #: Lane width if lane boundaries are derived from centerlines (not stored in the cache).
    derived_lane_width_m: float | None

    def options(self) -> dict[str, Any]:
        """Every option that changes the scenes it reads (part of the cache key)."""
        ...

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

    def options(self) -> dict[str, Any]:
        return {"num_history": self.num_history, "lane_width_m": self.derived_lane_width_m}

    def discover(self, split: str) -> list[Path]:
        return discover_split(self.root, split)

    def load(self, item: Path) -> Scene:
        return read_sequence(item, self.maps, self.num_history)


class Argoverse2Source:
    """Argoverse 2 motion forecasting: ``<root>/<split>/<scenario_id>/`` folders.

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
        from home_lab.data.argoverse2 import discover_scenarios

        return discover_scenarios(self.root / split)

    def load(self, item: Path) -> Scene:
        from home_lab.data.argoverse2 import load_scenario

        return load_scenario(
            item,
            num_history=self.num_history,
            min_focal_history=self.min_focal_history,
            centerline_spacing_m=self.centerline_spacing_m,
            drivable_resolution_m=self.drivable_resolution_m,
            lane_types=self.lane_types,
        )


class SynthSource(Argoverse1Source):
    """The built-in synthetic world (Argoverse 1 format), generated on first use.

    The world is generated into a temporary folder and renamed to ``root`` when complete,
    with its generation options in ``root/world.json``; a ``root`` made with other options
    is an error rather than silently reused, and so is one made by another version of the
    generator (:data:`home_lab.synth.GENERATOR_VERSION`).

    Args:
        root: folder of the generated world (``map_files/``, ``train/``, ``val/``, ...).
        n_train / n_val / n_test: sequences per split.
        seed: world seed.
        oracle_rollouts: oracle rollouts per val sequence (0 = no oracle).
        workers: generator processes (the output does not depend on it).
        num_history: observed steps.
        lane_width_m: lane width of the generated maps.
    """

    def __init__(
        self,
        root: str | Path,
        n_train: int = 2000,
        n_val: int = 400,
        n_test: int = 100,
        seed: int = 0,
        oracle_rollouts: int = 256,
        workers: int = 2,
        num_history: int = AV1_HISTORY_STEPS,
        lane_width_m: float = DEFAULT_LANE_WIDTH_M,
    ) -> None:
        super().__init__(root, Path(root) / "map_files", num_history, lane_width_m)
        self.world = {
            "generator": GENERATOR_VERSION,
            "n_train": n_train,
            "n_val": n_val,
            "n_test": n_test,
            "seed": seed,
            "oracle_rollouts": oracle_rollouts,
        }
        self.workers = workers

    def options(self) -> dict[str, Any]:
        return {**super().options(), **self.world}

    def ensure(self) -> None:
        """Generate the world if ``root`` does not hold it yet."""
        marker = self.root / "world.json"
        if marker.exists():
            found = json.loads(marker.read_text())
            if found != self.world:
                raise DataError(
                    marker,
                    "generate",
                    f"world made with {found}, config asks for "
                    f"{self.world}: delete {self.root} or set data.root elsewhere",
                    "world_mismatch",
                )
            return
        if self.root.exists() and any(self.root.iterdir()):
            raise DataError(self.root, "", "exists but holds no generated world (world.json)")
        from home_lab.synth.generate import generate

        tmp = self.root.with_name(f"{self.root.name}.tmp-{os.getpid()}")
        shutil.rmtree(tmp, ignore_errors=True)
        w = self.world
        generate(
            out=tmp,
            n_train=w["n_train"],
            n_val=w["n_val"],
            n_test=w["n_test"],
            seed=w["seed"],
            oracle_rollouts=w["oracle_rollouts"],
            oracle_splits=("val",),
            workers=self.workers,
        )
        (tmp / "world.json").write_text(json.dumps(self.world, indent=2))
        if self.root.exists():
            self.root.rmdir()
        os.replace(tmp, self.root)

    def discover(self, split: str) -> list[Path]:
        self.ensure()
        return super().discover(split)

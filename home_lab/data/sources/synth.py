"""The built-in synthetic world as a source: generated on first use, then read as Argoverse 1."""

from __future__ import annotations

import os
import shutil
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from home_lab.data.errors import DataError
from home_lab.data.sources.argoverse import Argoverse1Source
from home_lab.data.sources.argoverse1 import SPLIT_DIRS
from home_lab.io import read_json, write_json
from home_lab.processes import folder_lock
from home_lab.synth import GENERATOR_VERSION
from home_lab.types import AV1_HISTORY_STEPS, DEFAULT_LANE_WIDTH_M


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
        oracle_rollouts: oracle rollouts per sequence of ``oracle_splits`` (0 = no oracle).
        oracle_splits: the splits that get the oracle (``<split>/oracle.h5``).
        test_futures: the test split holds whole sequences, so it is scored like val (the
            protocol: checkpoints chosen on val, results reported on test); False: the
            Argoverse 1 test layout (20 observed steps, nothing to score).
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
        oracle_splits: Sequence[str] = ("val", "test"),
        test_futures: bool = True,
        workers: int = 2,
        num_history: int = AV1_HISTORY_STEPS,
        lane_width_m: float = DEFAULT_LANE_WIDTH_M,
    ) -> None:
        super().__init__(root, Path(root) / "map_files", num_history, lane_width_m)
        self.world: dict[str, Any] = {
            "generator": GENERATOR_VERSION,
            "n_train": n_train,
            "n_val": n_val,
            "n_test": n_test,
            "seed": seed,
            "oracle_rollouts": oracle_rollouts,
            "oracle_splits": list(oracle_splits),
            "test_futures": test_futures,
        }
        self.workers = workers

    def options(self) -> dict[str, Any]:
        return {**super().options(), **self.world}

    def ensure(self) -> None:
        """Generate the world if ``root`` does not hold it yet (once, if several jobs of a
        sweep ask at the same time: the others wait for it)."""
        with folder_lock(self.root):
            self._ensure()

    def _ensure(self) -> None:
        marker = self.root / "world.json"
        if marker.exists():
            found = read_json(marker)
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
        try:
            generate(
                out=tmp,
                n_train=w["n_train"],
                n_val=w["n_val"],
                n_test=w["n_test"],
                seed=w["seed"],
                oracle_rollouts=w["oracle_rollouts"],
                oracle_splits=tuple(w["oracle_splits"]),
                test_futures=w["test_futures"],
                workers=self.workers,
                progress=True,
            )
            write_json(tmp / "world.json", self.world, sort_keys=False)
        except BaseException:
            shutil.rmtree(tmp, ignore_errors=True)
            raise
        if self.root.exists():
            self.root.rmdir()
        # A whole folder, not a file: home_lab.io.atomic_path does files only, so the finished
        # world is renamed onto ``root`` by hand (atomic on one file system, like a file's).
        os.replace(tmp, self.root)

    def oracle_path(self, split: str) -> Path | None:
        """``<split folder>/oracle.h5`` if ``split`` has the oracle, else None."""
        if split not in self.world["oracle_splits"] or self.world["oracle_rollouts"] <= 0:
            return None
        return (self.root / SPLIT_DIRS[split]).parent / "oracle.h5"

    def discover(self, split: str) -> list[Path]:
        self.ensure()
        return super().discover(split)

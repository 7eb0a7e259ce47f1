"""The built-in world is generated on first use, atomically, and never silently reused."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from home_lab.data.errors import DataError
from home_lab.data.sources import SynthSource
from home_lab.synth import GENERATOR_VERSION


def test_generated_on_first_use_then_reused(tmp_path: Path) -> None:
    root = tmp_path / "world"
    src = SynthSource(root, n_train=3, n_val=2, n_test=1, seed=1, oracle_rollouts=4, workers=1)
    files = src.discover("train")
    assert len(files) == 3 and (root / "world.json").exists()
    assert not list(tmp_path.glob("world.tmp-*"))  # the temporary folder was renamed
    stamp = (root / "map_files").stat().st_mtime_ns
    assert len(src.discover("val")) == 2 and (root / "val" / "oracle.h5").exists()
    assert (root / "map_files").stat().st_mtime_ns == stamp  # not generated again
    scene = src.load(files[0])
    assert scene.num_history == 20 and scene.positions.shape[1] == 50
    other = SynthSource(root, n_train=3, n_val=2, n_test=1, seed=2, oracle_rollouts=4, workers=1)
    with pytest.raises(DataError, match="seed"):
        other.discover("train")
    marker = root / "world.json"  # a world from an older generator is not reused either
    old = json.loads(marker.read_text()) | {"generator": GENERATOR_VERSION - 1}
    marker.write_text(json.dumps(old))
    with pytest.raises(DataError, match="generator"):
        src.discover("train")


def test_refuses_a_folder_that_is_not_a_world(tmp_path: Path) -> None:
    (tmp_path / "keep.txt").write_text("user data")
    with pytest.raises(DataError, match="world.json"):
        SynthSource(tmp_path, n_train=1, n_val=1, n_test=1, workers=1).discover("train")
    assert (tmp_path / "keep.txt").read_text() == "user data"

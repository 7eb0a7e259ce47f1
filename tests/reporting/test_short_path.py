"""A report names a run folder relative to where it runs, however the command gave it."""

from __future__ import annotations

from pathlib import Path

import pytest

from home_lab.reporting.collect import short_path


def test_paths_under_the_working_directory_are_shown_relative(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.chdir(tmp_path)
    assert short_path(tmp_path / "multirun" / "calibrate") == "multirun/calibrate"
    assert short_path("runs/demo/calibrate") == "runs/demo/calibrate"
    outside = tmp_path.parent / "elsewhere" / "run"
    assert short_path(outside) == str(outside)

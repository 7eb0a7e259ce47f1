"""Every documented ``python -m home_lab.report`` / ``home_lab.viz`` command runs as written.

The commands are read from the README files, the entry points' docstrings and their configs,
and run through the real Hydra entry point in a scratch working directory that holds tiny
``multirun/`` and ``runs/`` folders and a link to the repository's ``tests/`` (for the
fixture paths the commands name). A documented command that fails is a bug.
"""

from __future__ import annotations

from pathlib import Path

import matplotlib.image as mpimg
import numpy as np
import pytest
from report_runs import (
    REPO,
    documented_commands,
    run_entry_point,
    write_eval_run,
    write_train_run,
)

from home_lab.report import main as report_main
from home_lab.viz import main as viz_main

DOCS = ("README.md", "sweeps/README.md")
REPORT_COMMANDS = documented_commands(
    "home_lab.report", (*DOCS, "home_lab/report.py", "conf/report.yaml")
)
VIZ_COMMANDS = documented_commands("home_lab.viz", (*DOCS, "home_lab/viz.py", "conf/viz.yaml"))


def _value(args: list[str], key: str, default: str) -> str:
    return next((a.split("=", 1)[1] for a in args if a.startswith(f"{key}=")), default)


@pytest.fixture
def workdir(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> Path:
    """A scratch working directory: a heatmap training run, its evaluation, ``tests/``."""
    rng = np.random.default_rng(0)
    val = {"minFDE_1": 3.0, "MR_1": 0.5, "minFDE_6": 1.2, "MR_6": 0.1}
    train = write_train_run(tmp_path / "multirun" / "t" / "0", "heatmap", "table2_output", 0, val)
    write_eval_run(tmp_path / "runs" / "evaluate" / "e0", train, "heatmap", 0, rng)
    (tmp_path / "tests").symlink_to(REPO / "tests")
    monkeypatch.chdir(tmp_path)
    monkeypatch.delenv("HYDRA_FULL_ERROR", raising=False)
    return tmp_path


def test_the_commands_are_found() -> None:
    assert len(REPORT_COMMANDS) >= 3 and len(VIZ_COMMANDS) >= 3
    assert [] in REPORT_COMMANDS  # the bare command (README, Makefile): the defaults


@pytest.mark.parametrize("args", REPORT_COMMANDS, ids=" ".join)
def test_documented_report_command(args: list[str], workdir: Path) -> None:
    run_entry_point(report_main, "home_lab.report", args)
    out = workdir / _value(args, "out", "reports")
    top = Path(_value(args, "out", "reports")).parts[0]
    text = (out / "README.md").read_text()
    assert "python -m home_lab.report" in text and (out / "table2_output.tex").is_file()
    left = {p.name for p in workdir.iterdir()} - {"multirun", "runs", "tests", top}
    assert not left, f"the entry point wrote {left} into the working directory"


@pytest.mark.parametrize("args", VIZ_COMMANDS, ids=" ".join)
def test_documented_viz_command(args: list[str], workdir: Path) -> None:
    run_entry_point(viz_main, "home_lab.viz", args)
    out = Path(_value(args, "out", "raster.png"))
    picture = mpimg.imread(workdir / out)
    assert picture.shape[:2] == (820, 1800) and picture[..., :3].std() > 0.05
    left = {p.name for p in workdir.iterdir()} - {"multirun", "runs", "tests", out.parts[0]}
    assert not left, f"the entry point wrote {left} into the working directory"

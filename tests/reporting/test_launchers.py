"""Every documented Hydra launcher runs a two-job sweep with DataLoader workers, and the
report reads its jobs as it reads the basic launcher's.

Each sweep is the user's command (``python -m home_lab.train -m +sweep=table2_output
hydra/launcher=...``) at tiny size, with the presets' default of two DataLoader workers and two
preprocessing processes (``debug=fast`` alone would use none), and both jobs sharing one world
that neither has generated yet: the jobs of a parallel launcher start at the same moment.
"""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest
from report_runs import run_entry_point
from test_report_tables import parse_tabulars

from home_lab.report import main as report_main

REPO = Path(__file__).resolve().parents[2]
pytestmark = pytest.mark.slow  # three sweeps of two tiny training jobs: about a minute

LAUNCHERS = ("basic", "joblib", "submitit_local")


def _sweep(launcher: str, root: Path) -> tuple[Path, subprocess.CompletedProcess[str]]:
    if launcher.startswith("submitit"):
        pytest.importorskip("hydra_plugins.hydra_submitit_launcher", reason="the slurm extra")
    out = root / "multirun" / "table2_output"
    cmd = [sys.executable, "-m", "home_lab.train", "-m", "+sweep=table2_output",
           "head=heatmap,regression", f"hydra/launcher={launcher}", "debug=fast",
           f"data.root={root / 'world'}", "preset.num_workers=2", "data.preprocess_workers=2",
           "preset.width_mult=0.0625", "+trainer.enable_progress_bar=false",
           f"hydra.sweep.dir={out}"]  # fmt: skip
    done = subprocess.run(cmd, cwd=REPO, capture_output=True, text=True, timeout=600)
    return out, done


@pytest.fixture(scope="module")
def reports(tmp_path_factory: pytest.TempPathFactory) -> dict[str, tuple[Path, Path, str]]:
    """launcher -> (sweep folder, report folder, the sweep's log)."""
    found = {}
    for launcher in LAUNCHERS:
        root = tmp_path_factory.mktemp(launcher)
        sweep, done = _sweep(launcher, root)
        log = done.stdout + done.stderr
        assert done.returncode == 0, f"{launcher}:\n{log[-4000:]}"
        out = root / "reports"
        run_entry_point(report_main, "home_lab.report", [f"runs=[{root / 'multirun'}]",
                                                         f"out={out}"])  # fmt: skip
        found[launcher] = (sweep, out, log)
    return found


@pytest.mark.parametrize("launcher", LAUNCHERS)
def test_both_jobs_train_with_workers(
    launcher: str, reports: dict[str, tuple[Path, Path, str]]
) -> None:
    sweep, _, log = reports[launcher]
    assert "no attribute 'env'" not in log and "Traceback" not in log, log[-3000:]
    for job, model in (("0", "heatmap"), ("1", "regression")):
        status = json.loads((sweep / job / "job_status.json").read_text())
        assert status["status"] == "COMPLETED", status
        metrics = json.loads((sweep / job / "metrics.json").read_text())
        assert metrics["model"] == model and 0.0 <= metrics["val"]["val/MR_6"] <= 1.0
        config = (sweep / job / "config.yaml").read_text()
        assert "num_workers: 2" in config  # the loaders really had workers
    world = sweep.parents[1] / "world"
    assert (world / "world.json").is_file()  # one world, built once, for both jobs
    assert not list(world.parent.glob("world.tmp-*"))


@pytest.mark.parametrize("launcher", LAUNCHERS[1:])
def test_the_report_reads_every_launcher_like_the_basic_one(
    launcher: str, reports: dict[str, tuple[Path, Path, str]]
) -> None:
    rows = {}
    for name in ("basic", launcher):
        sweep, out, _ = reports[name]
        tex = (out / "table2_output.tex").read_text()
        table = parse_tabulars(tex)[0]
        heat = json.loads((sweep / "0" / "metrics.json").read_text())["val"]
        cells = table[-1][0]  # the image-heatmap row, from this launcher's own job
        assert cells[:2] == ["Image", "Heatmap"]
        assert float(cells[3]) == pytest.approx(round(100 * heat["val/MR_1"], 1), abs=1e-9)
        readme = (out / "README.md").read_text()
        assert "None: every run found has its metrics.json." in readme
        rows[name] = [(c[:2], [x == "--" for x in c[2:]]) for c, _ in table]
    assert rows[launcher] == rows["basic"]  # the same rows, filled in the same places

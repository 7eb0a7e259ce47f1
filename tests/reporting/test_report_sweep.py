"""End to end on a tiny synthetic world: Hydra multirun sweeps (one job fails on purpose),
evaluation with every sampler (when ``home_lab.evaluate`` exists), then the report."""

from __future__ import annotations

import importlib.util
import json
import subprocess
import sys
from pathlib import Path
from typing import Any

import pytest
from report_runs import run_entry_point
from test_report_tables import parse_tabulars

from home_lab.report import main as report_main

REPO = Path(__file__).resolve().parents[2]
pytestmark = pytest.mark.slow  # a real train + evaluate + report: ~50 s of CPU
HAS_EVALUATE = importlib.util.find_spec("home_lab.evaluate") is not None
AV2_SCENE = REPO / "tests/fixtures/av2_sample/0a1e6f0a-1817-4a98-b02e-db8c9327d151"


def tiny(world: Path) -> list[str]:
    """Overrides for a tiny world and model: a few seconds per training job on a CPU."""
    return ["debug=fast", f"data.root={world}", "preset.width_mult=0.0625"]


def run(args: list[str]) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [sys.executable, "-m", *args], cwd=REPO, capture_output=True, text=True, timeout=300
    )


@pytest.fixture(scope="module")
def sweeps(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Any]:
    root = tmp_path_factory.mktemp("e2e")
    world = root / "world"
    # modalities sweep: job 0 asks for 0 regression modes (fails), job 1 for 2 (trains)
    bad = run(
        [
            "home_lab.train",
            "-m",
            "+sweep=modalities",
            "head.num_modes=0,2",
            f"hydra.sweep.dir={root / 'multirun' / 'modalities'}",
            *tiny(world),
        ]
    )
    good = run(
        [
            "home_lab.train",
            "-m",
            "+sweep=table2_output",
            "head=heatmap",
            f"hydra.sweep.dir={root / 'multirun' / 'table2_output'}",
            *tiny(world),
        ]
    )
    assert good.returncode == 0, good.stderr[-3000:]
    heat = root / "multirun" / "table2_output" / "0"
    evaluation = None
    if HAS_EVALUATE:
        ckpt = json.loads((heat / "metrics.json").read_text())["best_checkpoint"]
        ev = run(
            [
                "home_lab.evaluate",
                f"ckpt_path={ckpt}",
                "sampler=all",
                f"hydra.run.dir={root / 'runs' / 'eval'}",
                *tiny(world),
            ]
        )
        assert ev.returncode == 0, ev.stderr[-3000:]
        evaluation = json.loads((root / "runs" / "eval" / "metrics.json").read_text())
    report = [f"runs=[{root / 'multirun'},{root / 'runs'}]", f"out={root / 'reports'}"]
    report += ["scenes=[0]", f"qualitative_scene={AV2_SCENE}"]
    run_entry_point(report_main, "home_lab.report", report)  # in-process: torch is imported
    return {"root": root, "bad": bad, "heat": heat, "evaluation": evaluation}


def test_one_failing_job_does_not_lose_the_others(sweeps: dict[str, Any]) -> None:
    mod = sweeps["root"] / "multirun" / "modalities"
    assert sweeps["bad"].returncode != 0  # Hydra re-raises the failure after the batch
    status = json.loads((mod / "0" / "job_status.json").read_text())
    assert status["status"] == "FAILED" and "num_modes must be >= 1, got 0" in status["error"]
    assert json.loads((mod / "1" / "job_status.json").read_text())["status"] == "COMPLETED"
    assert "val/MR_10" in json.loads((mod / "1" / "metrics.json").read_text())["val"]
    readme = (sweeps["root"] / "reports" / "README.md").read_text()
    failed = readme.split("## Failed or incomplete runs")[1]
    assert "modalities/0" in failed and "num_modes must be >= 1, got 0" in failed
    assert (sweeps["root"] / "reports" / "fig_modalities.png").is_file()


def test_table2_equals_the_training_metrics(sweeps: dict[str, Any]) -> None:
    tex = (sweeps["root"] / "reports" / "table2_output.tex").read_text()
    rows = parse_tabulars(tex)[0]
    val = json.loads((sweeps["heat"] / "metrics.json").read_text())["val"]
    if sweeps["evaluation"] is not None:  # the evaluation's MR sampler takes precedence
        val = {f"val/{k}": v for k, v in sweeps["evaluation"]["samplers"]["mr"].items()}
    cells, _ = rows[-1]
    assert cells[:2] == ["Image", "Heatmap"]
    expected = [
        round(val["val/minFDE_1"], 2),
        round(100 * val["val/MR_1"], 1),
        round(val["val/minFDE_6"], 2),
        round(100 * val["val/MR_6"], 1),
    ]
    assert [float(c) for c in cells[2:]] == pytest.approx(expected, abs=1e-9)
    assert rows[-3][0][2:] == ["--"] * 4  # no 6-mode regression run: missing, and says why
    assert "Scalar Regression: no run of this row was found" in tex


def test_figures_of_the_tiny_run(sweeps: dict[str, Any]) -> None:
    reports = sweeps["root"] / "reports"
    for name in ("fig_training.png", "fig_qualitative.png"):  # qualitative: with the AV2 scene
        assert (reports / name).stat().st_size > 1000, name


@pytest.mark.skipif(not HAS_EVALUATE, reason="home_lab.evaluate is not in this checkout yet")
def test_table3_equals_the_evaluation(sweeps: dict[str, Any]) -> None:
    rows = parse_tabulars((sweeps["root"] / "reports" / "table3_sampling.tex").read_text())[0]
    samplers = sweeps["evaluation"]["samplers"]
    for (cells, _), label in zip(rows[-4:], ("nms", "kmeans", "mr", "fde_L6"), strict=True):
        m = samplers[label]
        expected = [
            round(m["minFDE_1"], 2),
            round(100 * m["MR_1"], 1),
            round(m["minFDE_6"], 2),
            round(100 * m["MR_6"], 1),
        ]
        assert [float(c) for c in cells[1:]] == pytest.approx(expected, abs=1e-9), label

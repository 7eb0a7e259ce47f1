"""``make demo``: a fresh clone -> synthetic world -> trained model -> a small report.

Steps (each an ordinary HOME-lab command, run here in sequence):

1. ``python -m home_lab.train preset=demo``: generates the demo world on first use
   (``data/synth_demo``), preprocesses it, trains the CPU-sized HOME model, validates the best
   checkpoint;
2. ``python -m home_lab.train preset=demo model=constant_velocity``: the baseline;
3. ``python -m home_lab.evaluate ckpt_path=<best> sampler=all``: one network pass over the val
   split, every sampler, the oracle of the synthetic world, calibration;
4. ``reports/demo/``: the generated report (tables, figures, README) of these runs, built from
   their ``metrics.json`` by :func:`home_lab.reporting.build.build_report`.
"""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path
from typing import Any

RUNS = Path("runs/demo")
REPORT_DIR = Path("reports/demo")
# The real Argoverse 2 scene of the qualitative figure's last panel (CC BY-NC-SA 4.0, NOTICE
# beside it).
AV2_SAMPLE = Path("tests/fixtures/av2_sample/0a1e6f0a-1817-4a98-b02e-db8c9327d151")


def run(module: str, name: str, overrides: list[str]) -> dict[str, Any]:
    """Run one HOME-lab entry point into ``runs/demo/<name>``; returns its metrics.json."""
    run_dir = RUNS / name
    cmd = [sys.executable, "-m", module, *overrides, f"hydra.run.dir={run_dir}"]
    print("+", " ".join(cmd[1:]), flush=True)
    subprocess.run(cmd, check=True)
    return json.loads((run_dir / "metrics.json").read_text())


def main() -> None:
    home = run("home_lab.train", "home", ["preset=demo"])
    run("home_lab.train", "constant_velocity", ["preset=demo", "model=constant_velocity"])
    run("home_lab.evaluate", "evaluate", [f"ckpt_path={home['best_checkpoint']}", "sampler=all"])
    from home_lab.reporting.build import build_report

    scene = AV2_SAMPLE if AV2_SAMPLE.is_dir() else None  # in a clone of the repository
    report = build_report(
        [RUNS], REPORT_DIR, report_cmd="python -m home_lab.demo", qualitative_scene=scene
    )
    print(report.readme.read_text())


if __name__ == "__main__":
    main()

"""A report of a reproduction in progress: its unfinished runs say how far they got, a job
rerun after a failure does not read as failed, and the learning curves draw the epochs done.

Hand-written run folders (``report_runs.write_train_run``) with CSV logs of known rows; the
job-status hooks are called with a config composed by Hydra from ``conf/``."""

from __future__ import annotations

import json
import os
from datetime import UTC, datetime
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
import yaml
from hydra import compose, initialize_config_dir
from hydra.core.hydra_config import HydraConfig
from hydra.core.utils import JobReturn, JobStatus
from omegaconf import open_dict
from report_runs import REPO, set_run_data, write_eval_run, write_train_run

from home_lab.reporting import curves
from home_lab.reporting.build import build_report
from home_lab.reporting.collect import read_run
from home_lab.reporting.figures import tradeoff_points
from home_lab.reporting.job_status import STATUS_FILE, JobStatusCallback


def unfinished_run(run: Path, head: str, seed: int, steps: int, epochs_validated: int) -> Path:
    """A training run stopped mid-fit: config (16 epochs planned; also in ``.hydra/``, which
    is what makes a folder without metrics.json a run), no metrics.json, a CSV log
    with a train-loss row every 10 steps and a val row at the end of each validated epoch."""
    write_train_run(run, head, "table2_output", seed, {"MR_6": 0.1})
    (run / "metrics.json").unlink()
    (run / STATUS_FILE).unlink()
    cfg = yaml.safe_load((run / "config.yaml").read_text())
    cfg["trainer"] = {"max_epochs": 16}
    for path in (run / "config.yaml", run / ".hydra" / "config.yaml"):  # as a Hydra job has
        path.parent.mkdir(exist_ok=True)
        path.write_text(yaml.safe_dump(cfg))
    rows: list[dict[str, float]] = []
    per_epoch = 1000
    for step in range(9, steps + 1, 10):
        rows.append({"epoch": step // per_epoch, "step": step, "train/loss": 1.0})
    for epoch in range(epochs_validated):
        step = (epoch + 1) * per_epoch - 1
        val = {"MR_1": 0.7 - 0.05 * epoch, "MR_6": 0.2 - 0.01 * epoch}
        val["minFDE_6"] = 1.8 - 0.1 * epoch
        rows.append({"epoch": epoch, "step": step, **{f"val/{k}": v for k, v in val.items()}})
    (run / "logs").mkdir()
    pd.DataFrame(rows).to_csv(run / "logs" / "metrics.csv", index=False)
    return run


def test_an_unfinished_run_says_how_far_its_log_got(tmp_path: Path) -> None:
    run = unfinished_run(tmp_path / "0", "heatmap", 0, steps=2829, epochs_validated=2)
    running = {"status": "RUNNING", "started": "S", "overrides": []}
    (run / STATUS_FILE).write_text(json.dumps(running))
    written = datetime(2026, 12, 17, 19, 5, tzinfo=UTC).timestamp()
    os.utime(run / "logs" / "metrics.csv", (written, written))
    rec = read_run(run)
    assert (rec.status, rec.model, rec.seed) == ("incomplete", "heatmap", 0)
    assert rec.error == (
        "no metrics.json: running or stopped; its job started S; 2 of 16 epochs validated, "
        "training step 2,829 of 16,000 logged (log written 2026-12-17 19:05 UTC) "
        "(resume=true continues it from last.ckpt)"
    )


def test_a_failure_before_the_runs_latest_log_is_an_earlier_attempts(tmp_path: Path) -> None:
    """A job that failed, then was rerun by code that did not mark it running: the status file
    is older than the log, so the run is unfinished, not failed; a failure after the last log
    line is the run's."""
    run = unfinished_run(tmp_path / "0", "regression", 1, steps=500, epochs_validated=0)
    status, log = run / STATUS_FILE, run / "logs" / "metrics.csv"
    status.write_text(json.dumps({"status": "FAILED", "error": "RuntimeError: killed"}))
    os.utime(status, (1.0e9, 1.0e9))
    os.utime(log, (2.0e9, 2.0e9))
    rec = read_run(run)
    assert rec.status == "incomplete" and rec.model == "regression"
    assert "an earlier attempt failed (RuntimeError: killed) and the run has logged since" in (
        rec.error or ""
    )
    assert "0 of 16 epochs validated, training step 499 logged" in (rec.error or "")
    os.utime(status, (3.0e9, 3.0e9))
    assert (read_run(run).status, read_run(run).error) == ("failed", "RuntimeError: killed")


@pytest.fixture
def job_config(tmp_path: Path):  # type: ignore[no-untyped-def]
    """The composed config of a table2_output sweep job whose output dir is ``tmp_path``, set
    as Hydra's current config (what a launcher sets before the job's callbacks run)."""
    overrides = ["+sweep=table2_output", "head=regression", "seed=2"]
    with initialize_config_dir(str(REPO / "conf"), version_base="1.3"):
        cfg = compose("config", overrides=overrides, return_hydra_config=True)
    with open_dict(cfg):
        cfg.hydra.runtime.output_dir = str(tmp_path)
    HydraConfig.instance().set_config(cfg)
    yield cfg
    HydraConfig.instance().cfg = None


def test_a_job_rerun_after_a_failure_reads_running_until_it_ends(
    tmp_path: Path, job_config
) -> None:  # type: ignore[no-untyped-def]
    (tmp_path / STATUS_FILE).write_text(json.dumps({"status": "FAILED", "error": "E: before"}))
    callback = JobStatusCallback()
    before = datetime.now(UTC).replace(microsecond=0)
    callback.on_job_start(job_config, task_function=lambda cfg: None)
    record = json.loads((tmp_path / STATUS_FILE).read_text())
    started = datetime.strptime(record["started"], "%Y-%m-%d %H:%M:%S UTC").replace(tzinfo=UTC)
    assert record["status"] == "RUNNING" and before <= started <= datetime.now(UTC)
    assert record["overrides"] == ["+sweep=table2_output", "head=regression", "seed=2"]
    rec = read_run(tmp_path)
    assert rec.status == "incomplete"
    assert f"its job started {record['started']}" in (rec.error or "")
    done = JobReturn(record["overrides"], hydra_cfg=job_config, status=JobStatus.COMPLETED)
    callback.on_job_end(job_config, done)
    end = json.loads((tmp_path / STATUS_FILE).read_text())
    assert (end["status"], end["error"], end["started"]) == ("COMPLETED", None, record["started"])


def test_the_learning_curves_draw_the_epochs_an_unfinished_run_validated(tmp_path: Path) -> None:
    """Seed 0 finished its 3 epochs (metrics.json), seed 1 stopped after 2: the curve averages
    what each epoch has, and its label says one of the two is unfinished."""
    done = unfinished_run(tmp_path / "0", "heatmap", 0, steps=2999, epochs_validated=3)
    (done / "metrics.json").write_text(json.dumps({"model": "heatmap", "val": {}, "seed": 0}))
    unfinished_run(tmp_path / "1", "heatmap", 1, steps=2500, epochs_validated=2)
    found, _ = curves.learning_curves([read_run(done), read_run(tmp_path / "1")])
    (curve,) = found
    assert curve.label == "table2_output/heatmap (1 of 2 unfinished)"
    assert list(curve.x) == [0, 1, 2]
    assert list(curve.mean["MR_6"]) == pytest.approx([0.2, 0.19, 0.18])  # both seeds' rows agree


def test_an_unfinished_seed_is_not_counted_as_a_seed_of_the_claims(tmp_path: Path) -> None:
    """Seed 0 finished, seed 1 is training: the report still says it has one seed, and names
    seed 1 as unfinished under the image-heatmap row."""
    val = {"minFDE_1": 3.0, "MR_1": 0.5, "minFDE_6": 1.2, "MR_6": 0.1}
    write_train_run(tmp_path / "runs" / "0", "heatmap", "table2_output", 0, val)
    unfinished_run(tmp_path / "runs" / "1", "heatmap", 1, steps=2500, epochs_validated=2)
    build_report([tmp_path / "runs"], tmp_path / "report", with_qualitative=False)
    text = (tmp_path / "report" / "README.md").read_text()
    assert "- One seed: the standard errors cover the scenes" in text
    assert f"Image Heatmap: left out {tmp_path / 'runs' / '1'}: incomplete" in text


def test_the_tradeoff_note_names_an_unfinished_runs_reason_once(tmp_path: Path) -> None:
    """Every L of the trade-off misses for the same reason while the heatmap model trains:
    the note gives it once, for L=0-7, not eight times."""
    unfinished_run(tmp_path / "0", "heatmap", 0, steps=2829, epochs_validated=2)
    points, note = tradeoff_points([read_run(tmp_path / "0")])
    assert points == []
    assert note.startswith("L=0-7: ") and note.count("L=") == 1
    assert "2 of 16 epochs validated" in note


def test_an_unfinished_run_adds_no_split_to_a_caption(tmp_path: Path) -> None:
    """The regression model is scored on test; the heatmap models train: Table II's caption
    and "Scored on" line name the test split only (an unfinished run gives no cell, so no
    "val" from its missing evaluation), and Table III, with no finished run, names none."""
    val = {"minFDE_1": 3.0, "MR_1": 0.5, "minFDE_6": 1.2, "MR_6": 0.1}
    reg = write_train_run(tmp_path / "runs" / "1", "regression", "table2_output", 0, val)
    ev = tmp_path / "runs" / "evaluate" / "table2_output-1"
    write_eval_run(ev, reg, "regression", 0, np.random.default_rng(0), ("regression",))
    set_run_data(ev, "synth", split="test")
    unfinished_run(tmp_path / "runs" / "0", "heatmap", 0, steps=2500, epochs_validated=2)
    build_report([tmp_path / "runs"], tmp_path / "report", with_qualitative=False)
    t2 = (tmp_path / "report" / "table2_output.tex").read_text()
    assert r"\caption{Ablation study on output representation (test split); Argoverse 1" in t2
    t3 = (tmp_path / "report" / "table3_sampling.tex").read_text()
    assert r"\caption{Ablation study on trajectory sampling; Argoverse 1 metric rules}" in t3
    text = (tmp_path / "report" / "README.md").read_text()
    table2 = text.split("## Ablation study on output representation\n")[1].split("\n## ")[0]
    assert "Scored on: the test split (the checkpoint chosen on val) of 40 scenes.\n" in table2
    table3 = text.split("## Ablation study on trajectory sampling\n")[1].split("\n## ")[0]
    assert "Scored on: nothing yet (no finished run).\n" in table3

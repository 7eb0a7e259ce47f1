"""Training faults: a kill -9 mid-epoch, then a resume into the same run folder; truncated and
foreign checkpoints. Each through ``python -m home_lab.train`` as a user runs it."""

from __future__ import annotations

import csv
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
import torch
from procs import alive, children

REPO = Path(__file__).resolve().parents[2]
pytestmark = [pytest.mark.slow, pytest.mark.faults]


def _train(args: list[str], **kw: object) -> subprocess.Popen[str]:
    cmd = [sys.executable, "-m", "home_lab.train", "debug=fast", "preset.width_mult=0.0625",
           "+trainer.enable_progress_bar=false", *args]  # fmt: skip
    return subprocess.Popen(cmd, cwd=REPO, stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                            text=True, **kw)  # type: ignore[call-overload]  # fmt: skip


def _rows(run: Path) -> list[dict[str, str]]:
    with (run / "logs" / "metrics.csv").open(newline="") as f:
        return list(csv.DictReader(f))


def test_a_kill_mid_epoch_loses_minutes_and_the_resume_keeps_the_log(tmp_path: Path) -> None:
    world, run = tmp_path / "world", tmp_path / "run"
    args = [f"data.root={world}", f"hydra.run.dir={run}", "preset.world.n_train=400",
            "trainer.limit_train_batches=100", "preset.checkpoint_every_n_steps=5",
            "trainer.log_every_n_steps=1", "preset.num_workers=2"]  # fmt: skip
    first = _train(args)
    last = run / "checkpoints" / "last.ckpt"
    deadline = time.monotonic() + 300
    step = 0
    while time.monotonic() < deadline and first.poll() is None:
        if last.is_file():
            step = torch.load(last, map_location="cpu", weights_only=True)["global_step"]
            if step >= 10:
                break
        time.sleep(0.2)
    assert first.poll() is None, (first.stdout.read() if first.stdout else "")[-3000:]
    workers = children(first.pid)
    assert len(workers) >= 2, workers  # the DataLoader's
    os.kill(first.pid, signal.SIGKILL)  # the trainer alone: its workers must follow it
    first.wait(30)
    deadline = time.monotonic() + 10
    while time.monotonic() < deadline and alive(workers):
        time.sleep(0.1)
    assert not alive(workers), f"DataLoader workers outlived the trainer: {alive(workers)}"
    # what survives: a whole last.ckpt from mid-epoch (every 5 steps), no epoch-end checkpoint
    ckpt = torch.load(last, map_location="cpu", weights_only=True)
    assert ckpt["global_step"] % 5 == 0 and 10 <= ckpt["global_step"] < 100
    assert not list((run / "checkpoints").glob("epoch*.ckpt"))
    before = _rows(run)
    logged = sorted({int(r["step"]) for r in before if r.get("train/loss")})
    assert logged, "the killed run had logged its steps"

    resumed = _train([*args, f"ckpt_path={last}"])
    out, _ = resumed.communicate(timeout=600)
    assert resumed.returncode == 0, out[-3000:]
    after = _rows(run)
    kept = [{k: row[k] for k in before[0]} for row in after[: len(before)]]
    assert kept == before  # the killed run's rows are kept (new columns added), not truncated
    steps = [int(r["step"]) for r in after if r.get("train/loss")]
    assert max(steps) == 99 and min(steps) == min(logged)
    metrics = json.loads((run / "metrics.json").read_text())
    assert metrics["global_step"] == 100 and metrics["epochs"] == 1


@pytest.fixture(scope="module")
def checkpoints(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Path]:
    """A world and the last checkpoints of a heatmap and a regression run on it."""
    root = tmp_path_factory.mktemp("ckpts")
    found = {"world": root / "world"}
    for head in ("heatmap", "regression"):
        run = _train(
            [f"data.root={root / 'world'}", f"hydra.run.dir={root / head}", f"head={head}"]
        )
        out, _ = run.communicate(timeout=600)
        assert run.returncode == 0, out[-3000:]
        found[head] = root / head / "checkpoints" / "last.ckpt"
    return found


@pytest.mark.parametrize("fault", ["truncated", "foreign", "not_a_checkpoint"])
def test_a_bad_checkpoint_on_resume_names_the_path_and_the_fault(
    tmp_path: Path, fault: str, checkpoints: dict[str, Path]
) -> None:
    ckpt, bad = checkpoints["heatmap"], tmp_path / "bad.ckpt"
    if fault == "truncated":
        bad.write_bytes(ckpt.read_bytes()[: ckpt.stat().st_size // 2])
        expected = "is not a readable checkpoint (truncated or corrupt?)"
    elif fault == "not_a_checkpoint":
        torch.save({"weights": torch.zeros(3)}, bad)
        expected = "is not a Lightning checkpoint"
    else:  # trained with another head
        bad.write_bytes(checkpoints["regression"].read_bytes())
        expected = "checkpoint does not match the configured model"
    run = _train([f"data.root={checkpoints['world']}", f"hydra.run.dir={tmp_path / 'resume'}",
                  f"ckpt_path={bad}"])  # fmt: skip
    out, _ = run.communicate(timeout=600)
    assert run.returncode != 0
    assert expected in out and f"ckpt_path: {bad}" in out, out[-3000:]
    assert not (tmp_path / "resume" / "metrics.json").exists()  # nothing trained


def test_a_diverging_run_stops_at_the_first_nan_and_keeps_the_good_checkpoints(
    checkpoints: dict[str, Path],
) -> None:
    """A learning rate of 1e30 makes the loss NaN within a few steps, in the folder of a run
    that trained well: NanGuard stops it naming the batch, and the good last.ckpt is kept."""
    ckpt = checkpoints["heatmap"]
    good = ckpt.read_bytes()
    run = _train([f"data.root={checkpoints['world']}", f"hydra.run.dir={ckpt.parents[1]}",
                  "model.optimizer.lr=1e30", "trainer.limit_train_batches=6"])  # fmt: skip
    out, _ = run.communicate(timeout=600)
    assert run.returncode != 0
    assert "NonFiniteLossError: training loss is nan at epoch 0, batch" in out, out[-3000:]
    assert "sequences ['" in out and f"checkpoints are in {ckpt.parent}" in out
    assert ckpt.read_bytes() == good


def test_tensorboard_keeps_the_first_runs_events_when_resumed(
    checkpoints: dict[str, Path], tmp_path: Path
) -> None:
    world, run = checkpoints["world"], tmp_path / "tb"
    args = [f"data.root={world}", f"hydra.run.dir={run}", "logger=tensorboard"]
    first = _train(args)
    out, _ = first.communicate(timeout=600)
    assert first.returncode == 0, out[-3000:]
    events = sorted((run / "tensorboard").glob("events.out.tfevents.*"))
    kept = {p: p.read_bytes() for p in events}
    ckpt = run / "checkpoints" / "last.ckpt"
    resumed = _train([*args, f"ckpt_path={ckpt}", "preset.max_epochs=2"])
    out, _ = resumed.communicate(timeout=600)
    assert resumed.returncode == 0, out[-3000:]
    after = sorted((run / "tensorboard").glob("events.out.tfevents.*"))
    assert len(events) >= 1 and len(after) > len(events)
    assert all(p.read_bytes() == data for p, data in kept.items())
    assert len(_rows(run)) > 0

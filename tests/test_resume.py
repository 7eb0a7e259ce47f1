"""``resume=true``: the README's command, through the training entry point at tiny size.

A finished run is kept byte for byte; a stopped one (its metrics.json not written, its
last.ckpt from epoch 0) continues to the end and lands where the uninterrupted run landed; a
folder of another config is refused, naming what differs; one stopped before its first
checkpoint starts afresh, its earlier log set aside.
"""

from __future__ import annotations

import json
import shutil
from collections.abc import Callable
from pathlib import Path

import pandas as pd
import pytest
from omegaconf import DictConfig, OmegaConf
from reporting.report_runs import documented_commands, run_entry_point

from home_lab.train import main as train_main
from home_lab.train import resume_state

Compose = Callable[..., DictConfig]  # conftest's compose_config fixture

RESUME = [a for a in documented_commands("home_lab.train", ("README.md",)) if "resume=true" in a]


def _train(args: list[str], run: Path) -> dict:
    run_entry_point(train_main, "home_lab.train", [*args, f"hydra.run.dir={run}"])  # type: ignore[arg-type]
    return json.loads((run / "metrics.json").read_text())


@pytest.fixture(scope="module")
def command(tmp_path_factory: pytest.TempPathFactory) -> list[str]:
    """The README's resume command, minus its run folder, at tiny size over two epochs."""
    assert len(RESUME) == 1, RESUME
    world = tmp_path_factory.mktemp("resume") / "world"
    args = [a for a in RESUME[0] if not a.startswith("hydra.run.dir=")]
    return [*args, "debug=fast", f"data.root={world}", "+trainer.enable_progress_bar=false",
            "preset.max_epochs=2", "callbacks.checkpoint.save_top_k=-1"]  # fmt: skip


@pytest.mark.slow
def test_a_finished_run_is_kept(
    command: list[str], tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    run = tmp_path / "run"
    first = _train(command, run)
    # every file of the run (Hydra's own record of the latest command, .hydra/, aside)
    files = {p: p.read_bytes() for p in run.rglob("*") if p.is_file() and ".hydra" not in p.parts}
    stamps = {p: p.stat().st_mtime_ns for p in files}
    capsys.readouterr()
    again = _train(command, run)
    assert again == first
    assert "finished already" in capsys.readouterr().out
    assert {p: p.stat().st_mtime_ns for p in files} == stamps  # nothing rewritten
    assert all(p.read_bytes() == b for p, b in files.items())


@pytest.mark.slow
def test_a_stopped_run_continues_where_it_stopped(
    command: list[str], tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    whole = _train(command, tmp_path / "whole")
    # the same run, stopped after epoch 0: its epoch-0 checkpoint is last.ckpt, no metrics.json
    run = tmp_path / "stopped"
    _train(command, run)
    ckpts = run / "checkpoints"
    shutil.copyfile(next(ckpts.glob("epoch00-*.ckpt")), ckpts / "last.ckpt")
    for later in ckpts.glob("epoch01-*.ckpt"):
        later.unlink()
    (run / "metrics.json").unlink()
    log = pd.read_csv(run / "logs" / "metrics.csv")
    log[log["epoch"] == 0].to_csv(run / "logs" / "metrics.csv", index=False)
    capsys.readouterr()
    resumed = _train(command, run)
    assert "continuing" in capsys.readouterr().out
    assert resumed["global_step"] == whole["global_step"]  # epoch 1 only, not from scratch
    assert resumed["epochs"] == whole["epochs"] == 2
    for key, value in whole["val"].items():  # the same data order and weights
        assert resumed["val"][key] == pytest.approx(value, rel=1e-4, abs=1e-6), key

    def val_epochs(folder: Path) -> list[int]:  # each epoch's validation, then the final one's
        log = pd.read_csv(folder / "logs" / "metrics.csv").dropna(subset=["val/MR_6"])
        return [int(e) for e in log["epoch"]]

    assert val_epochs(run) == val_epochs(tmp_path / "whole") == [0, 1, 2]  # continued, once each


@pytest.mark.slow
def test_a_run_stopped_before_its_first_checkpoint_starts_afresh(
    command: list[str], tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """Its config.yaml and CSV log are there, no checkpoint: the rerun trains from scratch into
    a log of its own rows (not appended to the earlier attempt's), and the old log is kept."""
    run = tmp_path / "run"
    _train(command, run)
    shutil.rmtree(run / "checkpoints")
    (run / "metrics.json").unlink()
    old = (run / "logs" / "metrics.csv").read_bytes()
    capsys.readouterr()
    _train(command, run)
    assert "earlier attempt's log moved to" in capsys.readouterr().out
    (aside,) = (run / "logs").glob("metrics.replaced-*.csv")
    assert aside.read_bytes() == old
    steps = pd.read_csv(run / "logs" / "metrics.csv").dropna(subset=["train/loss"])["step"]
    old_steps = pd.read_csv(aside).dropna(subset=["train/loss"])["step"]
    assert steps.is_unique and steps.tolist() == old_steps.tolist()  # one attempt's rows


@pytest.mark.slow
def test_another_config_is_refused(
    command: list[str], tmp_path: Path, capsys: pytest.CaptureFixture[str],
    monkeypatch: pytest.MonkeyPatch,
) -> None:  # fmt: skip
    """What the user sees: the command fails, naming the folder's config and the keys."""
    monkeypatch.delenv("HYDRA_FULL_ERROR", raising=False)
    run = tmp_path / "run"
    _train(command, run)
    before = (run / "metrics.json").read_bytes()
    capsys.readouterr()
    with pytest.raises(SystemExit):
        _train([*command, "head=regression"], run)
    err = capsys.readouterr().err
    assert f"{run / 'config.yaml'}: resume=true found a run of another config" in err
    assert "head._target_: 'home_lab.models.heads.HeatmapHead' -> " in err
    assert "new hydra.run.dir" in err
    assert (run / "metrics.json").read_bytes() == before  # nothing overwritten


def test_how_often_last_ckpt_is_written_may_change_on_resume(compose_config: Compose) -> None:
    """Mid-epoch checkpoints (their class, their spacing) are not what a run computes: a run
    started with others resumes; anything else that differs is still refused."""
    cfg = compose_config(["preset=medium"])
    run = Path(cfg.run_dir)
    (run / "checkpoints").mkdir(parents=True)
    (run / "checkpoints" / "last.ckpt").write_bytes(b"")
    saved = OmegaConf.to_container(cfg, resolve=True)
    periodic = saved["callbacks"]["periodic_checkpoint"]  # type: ignore[index]
    periodic["_target_"] = "lightning.pytorch.callbacks.ModelCheckpoint"
    periodic["every_n_train_steps"] = 100
    saved["preset"]["checkpoint_every_n_steps"] = 100  # type: ignore[index]
    OmegaConf.save(OmegaConf.create(saved), run / "config.yaml")
    assert resume_state(cfg) == ("resume", None)
    saved["callbacks"]["checkpoint"]["monitor"] = "val/MR_1"  # type: ignore[index]  # chooses another best checkpoint
    saved["preset"]["checkpoint_every_n_stepsX"] = 1  # type: ignore[index]  # starts like one
    OmegaConf.save(OmegaConf.create(saved), run / "config.yaml")
    refused = r"callbacks\.checkpoint\.monitor.*checkpoint_every_n_stepsX"
    with pytest.raises(ValueError, match=refused):
        resume_state(cfg)

"""A run stopped during an epoch-end validation validates that epoch when resumed: the
configured checkpoints (``conf/callbacks/default.yaml``) never leave a ``last.ckpt`` written
on an epoch's last batch, before its validation (Lightning resumes such a one at the next
epoch, and the stopped epoch would have no validation row)."""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

import lightning as L
import pytest
import torch
from hydra.utils import instantiate
from lightning.pytorch.demos.boring_classes import BoringModel
from omegaconf import DictConfig

from home_lab.callbacks import StepCheckpoint

Compose = Callable[..., DictConfig]  # conftest's compose_config fixture

pytestmark = pytest.mark.faults

EPOCH = 8  # training batches an epoch; the step checkpoints fall every 4, so on its last too


class Stop(RuntimeError):
    """Stands in for a kill: raised inside a validation step."""


class Recorder(BoringModel):
    """Logs val/MR_6 (what the configured checkpoint monitors) and records each validation."""

    def __init__(self, stop_in_epoch: int | None = None) -> None:
        super().__init__()
        self.stop_in_epoch = stop_in_epoch
        self.validated: list[tuple[int, int]] = []  # (epoch, global step)
        self.trained = 0

    def training_step(self, batch: torch.Tensor, batch_idx: int) -> dict[str, torch.Tensor]:
        self.trained += 1
        return super().training_step(batch, batch_idx)

    def validation_step(self, batch: torch.Tensor, batch_idx: int) -> dict[str, torch.Tensor]:
        if self.current_epoch == self.stop_in_epoch:
            raise Stop(f"stopped in the validation of epoch {self.current_epoch}")
        self.log("val/MR_6", 1.0 / (1 + self.current_epoch))
        return super().validation_step(batch, batch_idx)

    def on_validation_epoch_end(self) -> None:
        if not self.trainer.sanity_checking:
            self.validated.append((self.current_epoch, self.global_step))


def _fit(compose: Compose, run: Path, module: Recorder, ckpt: Path | None = None) -> None:
    cfg = compose(["preset.checkpoint_every_n_steps=4"])
    callbacks = [instantiate(cfg.callbacks[k], dirpath=run / "checkpoints")
                 for k in ("checkpoint", "periodic_checkpoint")]  # fmt: skip
    assert isinstance(callbacks[1], StepCheckpoint)
    L.Trainer(
        accelerator="cpu", max_epochs=3, limit_train_batches=EPOCH, limit_val_batches=2,
        num_sanity_val_steps=0, logger=False, enable_progress_bar=False,
        enable_model_summary=False, default_root_dir=run, callbacks=callbacks,
    ).fit(module, ckpt_path=ckpt)  # fmt: skip


@pytest.mark.parametrize("epoch", [0, 1])
def test_a_run_stopped_in_its_validation_validates_that_epoch_on_resume(
    compose_config: Compose, tmp_path: Path, epoch: int
) -> None:
    whole = Recorder()
    _fit(compose_config, tmp_path / "whole", whole)
    assert whole.validated == [(0, 8), (1, 16), (2, 24)]

    run = tmp_path / "stopped"
    stopped = Recorder(stop_in_epoch=epoch)
    with pytest.raises(Stop):
        _fit(compose_config, run, stopped)
    last = run / "checkpoints" / "last.ckpt"
    step = torch.load(last, map_location="cpu", weights_only=False)["global_step"]
    assert step == EPOCH * (epoch + 1) - 4  # the step checkpoint before the epoch's end

    resumed = Recorder()
    _fit(compose_config, run, resumed, ckpt=last)
    assert stopped.validated + resumed.validated == whole.validated
    assert step + resumed.trained == 3 * EPOCH

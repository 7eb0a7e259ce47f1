"""Lightning callbacks of HOME-lab's own (the rest come from Lightning itself)."""

from __future__ import annotations

import math
from typing import Any

import lightning as L
import torch
from lightning.pytorch.callbacks import ModelCheckpoint


class NonFiniteLossError(RuntimeError):
    """Training stopped because the loss became NaN or infinite."""


class NanGuard(L.Callback):
    """Stops training at the first non-finite training loss and names the batch.

    Checkpoints already written (the best and the last good epoch) are left untouched:
    the exception is raised before anything else is saved.
    """

    def on_train_batch_end(
        self,
        trainer: L.Trainer,
        pl_module: L.LightningModule,
        outputs: Any,
        batch: Any,
        batch_idx: int,
    ) -> None:
        loss = outputs["loss"] if isinstance(outputs, dict) else outputs
        if loss is None:
            return
        value = float(loss.detach()) if isinstance(loss, torch.Tensor) else float(loss)
        if not math.isfinite(value):
            ids = getattr(batch, "seq_id", None)
            raise NonFiniteLossError(
                f"training loss is {value} at epoch {trainer.current_epoch}, batch {batch_idx} "
                f"(global step {trainer.global_step}, sequences {ids}); the last good "
                f"checkpoints are in {trainer.default_root_dir}/checkpoints"
            )


class StepCheckpoint(ModelCheckpoint):
    """``last.ckpt`` every ``every_n_train_steps`` training steps, except on an epoch's last batch.

    A checkpoint written on an epoch's last batch comes before that epoch's validation, and
    Lightning resumes from such a checkpoint at the next epoch: a run stopped during the
    validation would never validate that epoch. Without it, a run stopped during (or soon after)
    the validation resumes from the step checkpoint before, a few minutes earlier, and trains and
    validates the epoch's end again (the same steps and numbers: the resume is exact); the
    best-model checkpoint also writes ``last.ckpt`` after a validation that improved it.
    """

    def on_train_batch_end(
        self,
        trainer: L.Trainer,
        pl_module: L.LightningModule,
        outputs: Any,
        batch: Any,
        batch_idx: int,
    ) -> None:
        if batch_idx + 1 >= trainer.num_training_batches:
            return
        super().on_train_batch_end(trainer, pl_module, outputs, batch, batch_idx)

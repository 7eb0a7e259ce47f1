"""Lightning callbacks of HOME-lab's own (the rest come from Lightning itself)."""

from __future__ import annotations

import math
from typing import Any

import lightning as L
import torch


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

"""A run killed mid-epoch and resumed trains on every sample of that epoch exactly once, in
the order an uninterrupted run would have: the datamodule keeps where its epoch stood."""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

import lightning as L
import pytest
import torch
from lightning.pytorch.callbacks import ModelCheckpoint

from home_lab.data.datamodule import HomeDataModule
from home_lab.data.dataset import Augmentation
from home_lab.data.sources import Argoverse1Source
from home_lab.raster.rasterizer import Rasterizer
from home_lab.types import Batch

pytestmark = pytest.mark.faults


class Crash(RuntimeError):
    """Stands in for a kill: raised inside a training step."""


class Recorder(L.LightningModule):
    """Trains nothing; records the sequence ids of every training batch, in order."""

    def __init__(self, crash_at: int | None = None) -> None:
        super().__init__()
        self.w = torch.nn.Parameter(torch.zeros(1))
        self.seen: list[list[str]] = []
        self.crash_at = crash_at

    def training_step(self, batch: Batch, batch_idx: int) -> torch.Tensor:
        if self.global_step == self.crash_at:
            raise Crash(f"killed at step {self.global_step}")
        self.seen.append(list(batch.seq_id))
        return (self.w * batch.history.sum()).sum() * 0.0 + self.w.sum()

    def configure_optimizers(self) -> torch.optim.Optimizer:
        return torch.optim.SGD(self.parameters(), lr=0.0)


def _datamodule(root: Path, cache: Path, workers: int) -> HomeDataModule:
    return HomeDataModule(
        source=Argoverse1Source(root, root / "map_files"), cache_root=cache,
        rasterizer=Rasterizer(size_px=32, resolution_m=2.0, num_history=20), batch_size=4,
        num_workers=workers, augmentation=Augmentation(), seed=3,
    )  # fmt: skip


def _trainer(root: Path, **kw: object) -> L.Trainer:
    return L.Trainer(
        accelerator="cpu", max_epochs=2, logger=False, enable_progress_bar=False,
        enable_model_summary=False, limit_val_batches=0, default_root_dir=root, **kw,
    )  # type: ignore[arg-type]  # fmt: skip


@pytest.mark.parametrize("workers", [0, 2])
def test_a_mid_epoch_resume_goes_on_where_the_epoch_stopped(
    av1_world: Callable[[int], Path], tmp_path: Path, workers: int
) -> None:
    root = av1_world(40)  # 10 batches of 4 an epoch
    whole = Recorder()
    _trainer(tmp_path / "a", enable_checkpointing=False).fit(
        whole, datamodule=_datamodule(root, tmp_path / "cache", workers)
    )
    assert len(whole.seen) == 20 and len({tuple(b) for b in whole.seen}) == 20

    every3 = ModelCheckpoint(dirpath=tmp_path / "ck", every_n_train_steps=3, save_top_k=-1,
                             filename="{step}")  # fmt: skip
    killed = Recorder(crash_at=14)  # epoch 1, after its 4th batch; checkpoints at 3, 6, ..., 12
    with pytest.raises(Crash):
        _trainer(tmp_path / "b", callbacks=[every3]).fit(
            killed, datamodule=_datamodule(root, tmp_path / "cache", workers)
        )
    for step, epoch_batches in ((12, 2), (6, 6)):  # mid-epoch 1, and mid-epoch 0
        resumed = Recorder()
        _trainer(tmp_path / f"c{step}", enable_checkpointing=False).fit(
            resumed, datamodule=_datamodule(root, tmp_path / "cache", workers),
            ckpt_path=tmp_path / "ck" / f"step={step}.ckpt",
        )  # fmt: skip
        assert killed.seen[:step] == whole.seen[:step]
        assert killed.seen[:step] + resumed.seen == whole.seen, (step, epoch_batches)

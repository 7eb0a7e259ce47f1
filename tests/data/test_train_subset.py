"""``data.max_train_samples``: an epoch trains on exactly the first N samples of the cache, the
same N every epoch and whatever the workers, each epoch in a fresh order (issue 11)."""

from __future__ import annotations

from pathlib import Path

import lightning as L
import pytest
import torch
from hydra import compose, initialize_config_dir
from hydra.core.hydra_config import HydraConfig
from hydra.errors import InstantiationException
from hydra.utils import instantiate
from omegaconf import DictConfig, OmegaConf

from home_lab.data.datamodule import HomeDataModule
from home_lab.types import Batch

CONF = Path(__file__).resolve().parents[2] / "conf"
EPOCHS = 3


@pytest.fixture(scope="module")
def data_cfg(tmp_path_factory: pytest.TempPathFactory) -> DictConfig:
    """The real ``data`` config at ``debug=fast`` (a 24-sequence world), its train cache built."""
    tmp = tmp_path_factory.mktemp("subset")
    with initialize_config_dir(config_dir=str(CONF), version_base="1.3"):
        cfg = compose("config", ["debug=fast", f"data.root={tmp / 'world'}"], True)
    cfg.hydra.runtime.output_dir = str(tmp / "run")
    cfg.hydra.runtime.cwd = str(tmp)
    HydraConfig.instance().set_config(cfg)
    data = OmegaConf.masked_copy(cfg, ["data", "raster", "preset"])
    OmegaConf.resolve(data)
    dm = instantiate(data.data)
    dm.prepare_split("train")
    return data


def _datamodule(data_cfg: DictConfig, n: int | None, num_workers: int = 0) -> HomeDataModule:
    dm = instantiate(data_cfg.data, max_train_samples=n, num_workers=num_workers, batch_size=2)
    assert isinstance(dm, HomeDataModule)
    return dm


class _Recorder(L.LightningModule):
    """The sequence ids of every training batch, per epoch, in the order they came."""

    def __init__(self) -> None:
        super().__init__()
        self.w = torch.nn.Parameter(torch.zeros(1))
        self.seen: dict[int, list[str]] = {}

    def training_step(self, batch: Batch, batch_idx: int) -> torch.Tensor:
        self.seen.setdefault(self.current_epoch, []).extend(batch.seq_id)
        return self.w.sum() * 0.0

    def configure_optimizers(self) -> torch.optim.Optimizer:
        return torch.optim.SGD(self.parameters(), lr=0.0)


def _fit(dm: HomeDataModule) -> dict[int, list[str]]:
    """Fit EPOCHS epochs through a real Trainer (which calls the sampler's set_epoch)."""
    rec = _Recorder()
    trainer = L.Trainer(
        max_epochs=EPOCHS, accelerator="cpu", devices=1, logger=False, limit_val_batches=0,
        enable_checkpointing=False, enable_progress_bar=False, enable_model_summary=False,
    )  # fmt: skip
    trainer.fit(rec, train_dataloaders=dm.train_dataloader())
    return rec.seen


def test_an_epoch_trains_on_exactly_the_first_n_samples(data_cfg: DictConfig) -> None:
    n = 8
    full = _datamodule(data_cfg, None).dataset("train")
    assert len(full) == data_cfg.preset.world.n_train == 24
    first_n = {full.sample(i).seq_id for i in range(n)}  # the cache's first N, read directly
    assert len(first_n) == n
    alone = _fit(_datamodule(data_cfg, n))
    workers = _fit(_datamodule(data_cfg, n, num_workers=2))
    assert sorted(alone) == list(range(EPOCHS))
    for epoch, ids in alone.items():
        assert len(ids) == n and set(ids) == first_n, epoch  # N distinct samples, those N
        assert workers[epoch] == ids  # the same order whoever loads them
    assert len({tuple(ids) for ids in alone.values()}) > 1  # a fresh order each epoch


def test_without_the_option_every_sample_trains(data_cfg: DictConfig) -> None:
    dm = _datamodule(data_cfg, None)
    loader = dm.train_dataloader()
    assert len(loader.sampler) == 24  # type: ignore[arg-type]
    assert dm.num_train_samples(24) == 24


@pytest.mark.parametrize("n", [25, 10_000], ids=["one-too-many", "far-too-many"])
def test_more_than_the_split_is_an_error(data_cfg: DictConfig, n: int) -> None:
    dm = _datamodule(data_cfg, n)
    with pytest.raises(ValueError, match=r"max_train_samples: .*\b24 samples\b"):
        dm.train_dataloader()


def test_a_non_positive_count_is_an_error(data_cfg: DictConfig) -> None:
    with pytest.raises(InstantiationException, match="max_train_samples: expected >= 1") as info:
        _datamodule(data_cfg, 0)
    assert isinstance(info.value.__cause__, ValueError)


def test_fill_epoch_trains_the_subset_for_the_whole_splits_steps(data_cfg: DictConfig) -> None:
    """``data.fill_epoch``: an epoch over the first N draws as many samples as the split holds
    (24 here: each of the 8 three times), so the run has the whole split's steps."""
    n, split = 8, 24
    full = _datamodule(data_cfg, None).dataset("train")
    first_n = {full.sample(i).seq_id for i in range(n)}
    dm = instantiate(data_cfg.data, max_train_samples=n, fill_epoch=True, num_workers=0,
                     batch_size=2)  # fmt: skip
    assert len(dm.train_dataloader()) == split // 2  # the whole split's batches
    alone = _fit(dm)
    workers = _fit(instantiate(data_cfg.data, max_train_samples=n, fill_epoch=True,
                               num_workers=2, batch_size=2))  # fmt: skip
    for epoch, ids in alone.items():
        assert len(ids) == split and set(ids) == first_n, epoch
        assert all(ids.count(i) == split // n for i in first_n)  # three whole passes
        assert workers[epoch] == ids

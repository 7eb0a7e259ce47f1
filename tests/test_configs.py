"""Every option of every config group composes with the top-level config and instantiates."""

from __future__ import annotations

from pathlib import Path

import pytest
import torch
from hydra import compose, initialize_config_dir
from hydra.core.hydra_config import HydraConfig
from hydra.errors import MissingConfigException
from hydra.utils import instantiate
from omegaconf import DictConfig, OmegaConf

from home_lab.data.preprocess import SampleOptions
from home_lab.raster.rasterizer import Rasterizer

CONF = Path(__file__).parents[1] / "conf"


def options(group: str) -> list[str]:
    return sorted(p.stem for p in (CONF / group).glob("*.yaml"))


def compose_cfg(overrides: list[str], tmp_path: Path) -> DictConfig:
    with initialize_config_dir(config_dir=str(CONF), version_base="1.3"):
        cfg = compose("config", overrides=overrides, return_hydra_config=True)
    # resolve ${hydra:...} without a running Hydra app
    cfg.hydra.runtime.output_dir = str(tmp_path / "run")
    cfg.hydra.runtime.cwd = str(tmp_path)
    HydraConfig.instance().set_config(cfg)
    out = OmegaConf.masked_copy(cfg, [str(k) for k in cfg if k != "hydra"])
    OmegaConf.resolve(out)
    return out


@pytest.mark.parametrize("name", options("data"))
def test_data_options(name: str, tmp_path: Path) -> None:
    cfg = compose_cfg([f"data={name}", f"data.root={tmp_path}/d"], tmp_path)
    source = instantiate(cfg.data.source)
    assert isinstance(instantiate(cfg.data.sample_options), SampleOptions)
    assert str(source.root) == f"{tmp_path}/d"
    assert cfg.data.num_history + cfg.data.num_future in (50, 110)


@pytest.mark.parametrize("name", options("raster"))
def test_raster_options(name: str, tmp_path: Path) -> None:
    r = instantiate(compose_cfg([f"raster={name}"], tmp_path).raster)
    assert isinstance(r, Rasterizer) and r.num_channels == 5 + 2 * r.layout.num_history


@pytest.mark.parametrize("name", options("sampler"))
def test_sampler_options(name: str, tmp_path: Path) -> None:
    cfg = compose_cfg([f"sampler={name}"], tmp_path)
    sampler = instantiate(cfg.sampler)
    assert sampler.resolution_m == cfg.raster.resolution_m
    heat = torch.rand(2, 32, 32)
    picks = sampler(heat)
    for pts in picks.values():
        assert pts.shape == (2, cfg.sampler.k, 2) and torch.isfinite(pts).all()


@pytest.mark.parametrize("name", [n for n in options("trainer") if "gpu" not in n and n != "ddp"])
def test_cpu_trainer_options(name: str, tmp_path: Path) -> None:
    cfg = compose_cfg([f"trainer={name}", "logger=csv"], tmp_path)
    callbacks = [instantiate(c) for c in cfg.callbacks.values()]
    loggers = [instantiate(c) for c in cfg.logger.values()]
    trainer = instantiate(cfg.trainer, callbacks=callbacks, logger=loggers)
    assert trainer.max_epochs == cfg.trainer.max_epochs


@pytest.mark.parametrize("name", ["gpu", "ddp"])
def test_gpu_trainer_options_compose(name: str, tmp_path: Path) -> None:
    cfg = compose_cfg([f"trainer={name}"], tmp_path)
    assert cfg.trainer.accelerator == "gpu" and cfg.trainer.precision == "bf16-mixed"


@pytest.mark.parametrize("name", options("logger"))
def test_logger_options(name: str, tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv("WANDB_MODE", "offline")
    cfg = compose_cfg([f"logger={name}"], tmp_path)
    assert all(instantiate(c) is not None for c in cfg.logger.values())


@pytest.mark.parametrize("head", options("head"))
@pytest.mark.parametrize("backbone", options("backbone"))
def test_module_for_every_head_and_backbone(head: str, backbone: str, tmp_path: Path) -> None:
    cfg = compose_cfg([f"head={head}", f"backbone={backbone}"], tmp_path)
    module = instantiate(cfg.module)
    opt = module.configure_optimizers()
    assert opt["lr_scheduler"]["scheduler"].milestones == {3: 1, 6: 1, 9: 1, 13: 1}


@pytest.mark.parametrize("name", options("experiment"))
def test_experiments_compose(name: str, tmp_path: Path) -> None:
    cfg = compose_cfg([f"experiment={name}"], tmp_path)
    if cfg.model._target_.endswith("TrajectoryCompletion"):  # no raster: kept by val/FDE
        assert cfg.callbacks.checkpoint.monitor == "val/FDE"
        assert cfg.model.future_steps == cfg.data.num_future
        return
    assert cfg.model.in_channels == instantiate(cfg.raster).num_channels
    assert cfg.model.input_size == cfg.raster.size_px


def test_experiment_overrides_top_level_values(tmp_path: Path) -> None:
    cfg = compose_cfg(["experiment=demo"], tmp_path)
    assert cfg.datamodule.batch_size == 16 and cfg.trainer.max_epochs == 3
    assert (
        compose_cfg(["experiment=demo", "datamodule.batch_size=4"], tmp_path).datamodule.batch_size
        == 4
    )
    paper = compose_cfg(["experiment=paper"], tmp_path)
    assert paper.raster.size_px == 224 and paper.model.in_channels == 45


def test_unknown_option_lists_the_choices(tmp_path: Path) -> None:
    with pytest.raises(MissingConfigException) as info:
        compose_cfg(["head=nonexistent"], tmp_path)
    for choice in options("head"):
        assert choice in str(info.value)

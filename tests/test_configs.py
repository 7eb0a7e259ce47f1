"""Every option of every config group composes with the top-level config and instantiates."""

from __future__ import annotations

import re
from collections.abc import Callable
from pathlib import Path

import pytest
import torch
from hydra.errors import MissingConfigException
from hydra.utils import instantiate
from omegaconf import DictConfig, OmegaConf

from home_lab.config import CONFIG_DIR, run_id
from home_lab.data.datamodule import HomeDataModule
from home_lab.data.preprocess import SampleOptions
from home_lab.models.forecasts import KINDS
from home_lab.raster.rasterizer import Rasterizer

CONF = Path(__file__).resolve().parents[1] / "conf"
Compose = Callable[..., DictConfig]  # the compose_config fixture (tests/conftest.py)


def options(group: str) -> list[str]:
    return sorted(p.stem for p in (CONF / group).glob("*.yaml"))


@pytest.mark.parametrize("name", options("data"))
def test_data_options(name: str, compose_config: Compose, tmp_path: Path) -> None:
    """Each data option is one object, the DataModule, with its source and rasterizer."""
    cfg = compose_config([f"data={name}", f"data.root={tmp_path}/d"])
    dm = instantiate(cfg.data)
    assert isinstance(dm, HomeDataModule) and isinstance(dm.sample_options, SampleOptions)
    assert isinstance(dm.rasterizer, Rasterizer) and dm.name == name
    assert str(dm.source.root) == f"{tmp_path}/d" and dm.root == tmp_path / "d"
    assert cfg.data.num_history + cfg.data.num_future in (50, 110)
    assert dm.num_future == cfg.data.num_future and dm.batch_size == cfg.preset.batch_size


@pytest.mark.parametrize("name", options("raster"))
def test_raster_options(name: str, compose_config: Compose) -> None:
    r = instantiate(compose_config([f"raster={name}"]).raster)
    assert isinstance(r, Rasterizer) and r.num_channels == 5 + 2 * r.layout.num_history


@pytest.mark.parametrize("name", options("sampler"))
def test_sampler_options(name: str, compose_config: Compose) -> None:
    cfg = compose_config([f"sampler={name}"])
    sampler = instantiate(cfg.sampler)
    assert sampler.resolution_m == cfg.raster.resolution_m
    heat = torch.rand(2, 32, 32)
    picks = sampler(heat)
    for pts in picks.values():
        assert pts.shape == (2, cfg.sampler.k, 2) and torch.isfinite(pts).all()


@pytest.mark.parametrize("name", [n for n in options("trainer") if "gpu" not in n and n != "ddp"])
def test_cpu_trainer_options(name: str, compose_config: Compose) -> None:
    cfg = compose_config([f"trainer={name}", "logger=csv"])
    callbacks = [instantiate(c) for c in cfg.callbacks.values()]
    loggers = [instantiate(c) for c in cfg.logger.values()]
    trainer = instantiate(cfg.trainer, callbacks=callbacks, logger=loggers)
    assert trainer.max_epochs == cfg.trainer.max_epochs


@pytest.mark.parametrize("name", ["gpu", "ddp"])
def test_gpu_trainer_options_compose(name: str, compose_config: Compose) -> None:
    cfg = compose_config([f"trainer={name}"])
    assert cfg.trainer.accelerator == "gpu" and cfg.trainer.precision == "bf16-mixed"


@pytest.mark.parametrize("name", options("logger"))
def test_logger_options(
    name: str, compose_config: Compose, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.setenv("WANDB_MODE", "offline")
    cfg = compose_config([f"logger={name}"])
    assert all(instantiate(c) is not None for c in cfg.logger.values())


def test_the_wandb_run_is_named_by_its_run_folder(compose_config: Compose) -> None:
    """Resuming into a run folder continues its W&B run; another folder is another run."""
    cfg = compose_config(["logger=wandb"])
    run = Path(cfg.run_dir)
    assert cfg.logger.wandb.id == run_id(str(run)) and cfg.logger.wandb.resume == "allow"
    assert cfg.logger.csv._target_ == "home_lab.loggers.AppendingCSVLogger"
    assert re.fullmatch(r"[0-9a-f]{12}", run_id(str(run)))
    assert run_id(str(run / "x" / "..")) == run_id(str(run))  # the folder, however spelt
    assert run_id(str(run.parent / "other")) != run_id(str(run))


@pytest.mark.parametrize("head", options("head"))
@pytest.mark.parametrize("backbone", options("backbone"))
def test_module_for_every_head_and_backbone(
    head: str, backbone: str, compose_config: Compose
) -> None:
    cfg = compose_config([f"head={head}", f"backbone={backbone}", "preset=paper"])
    module = instantiate(cfg.model)
    assert module.kind == head
    opt = module.configure_optimizers()
    assert opt["lr_scheduler"]["scheduler"].milestones == {3: 1, 6: 1, 9: 1, 13: 1}
    assert opt["lr_scheduler"]["interval"] == "epoch"


@pytest.mark.parametrize("schedule", options("schedule"))
def test_schedule_options(schedule: str, compose_config: Compose) -> None:
    """Each schedule option is the scheduler of model=home and when Lightning steps it."""
    cfg = compose_config([f"schedule={schedule}"])
    module = instantiate(cfg.model)
    assert module.scheduler_interval == cfg.schedule.interval in ("epoch", "step")
    opt = torch.optim.Adam(module.net.parameters(), lr=1e-3)
    extra = {"total_steps": 10} if cfg.schedule.interval == "step" else {}
    assert isinstance(module.scheduler_factory(opt, **extra), torch.optim.lr_scheduler.LRScheduler)


def test_the_medium_preset_anneals_every_step(compose_config: Compose) -> None:
    cfg = compose_config(["preset=medium"])
    assert cfg.model.scheduler._target_ == "torch.optim.lr_scheduler.OneCycleLR"
    assert cfg.model.scheduler_interval == "step"
    module = instantiate(cfg.model)
    assert module.scheduler_interval == "step"
    for preset in ("demo", "paper"):  # the paper's halving schedule
        assert compose_config([f"preset={preset}"]).model.scheduler_interval == "epoch"


@pytest.mark.parametrize("value", [False, True])
def test_memory_format_and_compile_reach_the_module(value: bool, compose_config: Compose) -> None:
    module = instantiate(compose_config([f"channels_last={value}", f"compile={value}"]).model)
    assert module.channels_last is value and module.compile_net is value


@pytest.mark.parametrize("preset", options("preset"))
@pytest.mark.parametrize("data", options("data"))
@pytest.mark.parametrize("model", options("model"))
def test_every_model_on_every_dataset_and_preset(
    model: str, data: str, preset: str, compose_config: Compose, tmp_path: Path
) -> None:
    """No pairing by hand: the network's sizes follow the raster and the data set."""
    cfg = compose_config(
        [f"model={model}", f"data={data}", f"preset={preset}", f"data.root={tmp_path}"]
    )
    raster = instantiate(cfg.raster)
    net = cfg.model.net
    if model == "home":
        assert net.in_channels == raster.num_channels and net.input_size == cfg.raster.size_px
        assert net.resolution_m == cfg.sampler.resolution_m == cfg.raster.resolution_m
    if model == "completion":
        assert (net.history_steps, net.future_steps) == (cfg.data.num_history, cfg.data.num_future)
    if model == "constant_velocity":
        assert net.future_steps == cfg.data.num_future
    assert cfg.trainer.max_epochs == cfg.preset.max_epochs
    assert instantiate(cfg.model).kind in KINDS


@pytest.mark.parametrize("preset", options("preset"))
@pytest.mark.parametrize("name", options("experiment"))
def test_every_stage_composes_with_every_scale(
    name: str, preset: str, compose_config: Compose
) -> None:
    cfg = compose_config([f"experiment={name}", f"preset={preset}"])
    assert cfg.preset.name == preset
    if name == "completion":
        assert cfg.callbacks.checkpoint.monitor == "val/minADE_1"
        assert instantiate(cfg.model).kind == "completion"


def test_presets_set_scale_in_one_place(compose_config: Compose) -> None:
    demo = compose_config(["preset=demo"])
    assert demo.data.batch_size == 16 and demo.trainer.max_epochs == 3
    assert demo.data.source.n_train == 800 and demo.data.root.endswith("synth_demo")
    assert compose_config(["preset=demo", "data.batch_size=4"]).data.batch_size == 4
    medium = compose_config(["preset=medium"])
    assert medium.data.source.n_train >= 20000 and medium.data.source.n_test >= 2000
    paper = compose_config(["preset=paper"])
    assert paper.raster.size_px == 224 and paper.model.net.in_channels == 45
    assert paper.model.net.width_mult == 1.0 == paper.head.width_mult == paper.backbone.width_mult


def test_debug_shrinks_any_run(compose_config: Compose) -> None:
    cfg = compose_config(["debug=fast", "preset=medium"])
    assert cfg.trainer.limit_train_batches == 2 and cfg.data.num_workers == 0
    assert cfg.data.source.n_train < 100


def test_physical_options_are_in_metres(compose_config: Compose) -> None:
    """sigma and the sampler radii keep their meaning in metres across presets."""
    for preset in ("demo", "paper"):
        cfg = compose_config([f"preset={preset}", "sampler=all"])
        module = instantiate(cfg.model)
        head = module.net.head
        assert head.sigma_m == 2.0
        sampler = instantiate(cfg.sampler)
        assert sampler.fde.radius_m == 1.8 and sampler.fde.neighbourhood_m == 3.0
        # MR / FDE work at 0.25 m/px whatever the heatmap's resolution
        assert cfg.raster.resolution_m / sampler.mr.upsample == 0.25


@pytest.mark.parametrize(
    ("data", "preset", "channels", "heatmap_px"),
    [
        ("synth", "demo", 25, 144),  # 2 s at 5 Hz; +-72 m at 1 m/px
        ("synth", "paper", 45, 288),  # 2 s at 10 Hz; +-72 m at 0.5 m/px (the paper)
        ("argoverse2", "demo", 55, 208),  # 5 s at 5 Hz; +-104 m: 3 cells of 16 m past 56 m
        ("argoverse2", "paper", 105, 416),  # 5 s at 10 Hz; +-104 m: 6 cells of 8 m
    ],
)
def test_history_and_range_follow_the_data_set_in_seconds_and_metres(
    data: str, preset: str, channels: int, heatmap_px: int, compose_config: Compose, tmp_path: Path
) -> None:
    """The data set says how many seconds the raster draws and how far the heatmap reaches;
    the presets keep their rate (5 or 10 Hz) and resolution, so a channel is the same time
    and the heatmap the same metres on every preset."""
    cfg = compose_config([f"data={data}", f"preset={preset}", f"data.root={tmp_path}"])
    raster = instantiate(cfg.raster)
    assert raster.num_channels == channels == cfg.model.net.in_channels
    drawn_s = raster.layout.num_history * raster.history_stride * 0.1
    assert drawn_s == pytest.approx(cfg.data.raster_history_s)
    net = instantiate(cfg.model).net
    assert net.output_size == heatmap_px
    assert net.output_range_m == pytest.approx(heatmap_px * cfg.raster.resolution_m / 2)
    assert net.output_range_m >= cfg.data.output_range_m
    assert instantiate(cfg.data).rasterizer.num_channels == channels


def test_a_raster_longer_than_the_history_is_refused(
    compose_config: Compose, tmp_path: Path
) -> None:
    with pytest.raises(Exception, match="not a whole number of steps"):  # 12.5 steps at 5 Hz
        cfg = compose_config(["data=synth", f"data.root={tmp_path}", "data.raster_history_s=2.5"])
        instantiate(cfg.raster)
    cfg = compose_config(["data=synth", f"data.root={tmp_path}", "data.raster_history_s=4.0"])
    with pytest.raises(Exception, match="draws 20 steps every 2 .40 steps.*num_history = 20"):
        instantiate(cfg.data)


@pytest.mark.faults
def test_unknown_option_lists_the_choices(compose_config: Compose) -> None:
    with pytest.raises(MissingConfigException) as info:
        compose_config(["head=nonexistent"])
    for choice in options("head"):
        assert choice in str(info.value)


@pytest.mark.parametrize(
    ("flags", "precision"),
    [({"avx2", "amx_bf16"}, "bf16-mixed"), ({"avx512_bf16"}, "bf16-mixed"), ({"avx2"}, "32-true")],
    ids=["amx", "avx512-bf16", "no-bf16-units"],
)
def test_cpu_trainer_uses_bf16_only_where_the_cpu_has_it(
    flags: set[str], precision: str, compose_config: Compose, monkeypatch: pytest.MonkeyPatch
) -> None:
    import home_lab.config

    monkeypatch.setattr(home_lab.config, "cpu_flags", lambda: frozenset(flags))
    assert compose_config(["trainer=cpu"]).trainer.precision == precision


@pytest.mark.parametrize(
    "sweep", sorted(p.stem for p in (Path(CONFIG_DIR) / "sweep").glob("*.yaml"))
)
def test_sweeps_run_a_whole_seed_before_the_next(sweep: str) -> None:
    """Hydra's basic sweeper varies the last parameter fastest: with ``seed`` first, a sweep
    stopped part-way (a medium reproduction run in pieces) has whole seeds, not one head's
    seeds. The job order comes from Hydra's own sweeper on the config's params + seed=0,1,2."""
    from hydra._internal.core_plugins.basic_sweeper import BasicSweeper
    from hydra.core.override_parser.overrides_parser import OverridesParser

    params = OmegaConf.load(Path(CONFIG_DIR) / "sweep" / f"{sweep}.yaml").hydra.sweeper.params
    args = [f"{k}={v}" for k, v in params.items()] + ["seed=0,1,2"]
    overrides = OverridesParser.create().parse_overrides(args)
    jobs = BasicSweeper.split_arguments(overrides, None)[0]
    seeds = [next(o for o in job if o.startswith("seed=")) for job in jobs]
    per_seed = len(jobs) // 3
    assert seeds == [f"seed={s}" for s in (0, 1, 2) for _ in range(per_seed)]

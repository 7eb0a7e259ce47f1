"""Compose and instantiate every backbone / head / model option from the real Hydra configs."""

from __future__ import annotations

from pathlib import Path

import pytest
import torch
from hydra import compose, initialize_config_dir
from hydra.utils import instantiate

from home_lab.models.baseline import ConstantVelocityForecaster
from home_lab.models.completion import TrajectoryCompletion
from home_lab.models.home import HomeModel

CONF = Path(__file__).resolve().parents[2] / "conf"


def _compose(overrides: list[str]):
    with initialize_config_dir(config_dir=str(CONF), version_base="1.3"):
        return compose("config", overrides=overrides)


def _groups(name: str) -> list[str]:
    return sorted(p.stem for p in (CONF / name).glob("*.yaml"))


def test_expected_options_exist() -> None:
    assert _groups("backbone") == ["paper_cnn", "resnet"]
    assert _groups("head") == ["heatmap", "regression", "scalar_bottleneck"]
    assert {"home", "constant_velocity", "completion"} <= set(_groups("model"))
    assert {"demo", "medium", "paper"} <= set(_groups("preset"))


@pytest.mark.parametrize("backbone", _groups("backbone"))
@pytest.mark.parametrize("head", _groups("head"))
def test_every_option_instantiates_cpu_preset(backbone: str, head: str) -> None:
    cfg = _compose([f"backbone={backbone}", f"head={head}", "model=home", "preset=demo"])
    model = instantiate(cfg.model).net
    assert isinstance(model, HomeModel) and model.kind == head
    assert model.backbone.out_channels == 128 and model.encoding_size == 7
    raster = torch.zeros(1, 25, 112, 112, dtype=torch.uint8)  # the raster=cpu layout
    with torch.no_grad():
        out = model.eval()(raster, torch.zeros(1, 2, 20, 4), torch.tensor([[True, False]]))
    if head == "regression":
        assert out.endpoints is not None and out.endpoints.shape == (1, 6, 2)
    else:
        assert out.heatmap_logits is not None
        assert out.heatmap_logits.shape == (1, 1, 144, 144)  # 144 / 112 = 288 / 224
        assert model.heatmap_grid is not None and model.heatmap_grid.extent_m == 144.0


def test_paper_sizes_are_the_config_defaults() -> None:
    cfg = _compose(["backbone=paper_cnn", "head=heatmap", "model=home", "preset=paper"])
    model = instantiate(cfg.model).net
    assert model.in_channels == 45 and model.input_size == 224
    assert model.backbone.out_channels == 512 and model.encoding_size == 14
    assert model.output_size == 288 and model.heatmap_grid.resolution_m == 0.5


@pytest.mark.parametrize(
    ("data", "steps"), [("synth", (20, 30)), ("argoverse2", (50, 60))], ids=["av1-format", "av2"]
)
def test_baseline_and_completion_configs(data: str, steps: tuple[int, int]) -> None:
    """Their history and future lengths follow the data set (no hard-coded 20 / 30 steps)."""
    t_h, t_f = steps
    extra = [f"data={data}", "data.root=/nonexistent"]
    cv = instantiate(_compose(["model=constant_velocity", *extra]).model).net
    assert isinstance(cv, ConstantVelocityForecaster) and cv.future_steps == t_f
    comp = instantiate(_compose(["experiment=completion", *extra]).model).net
    assert isinstance(comp, TrajectoryCompletion)
    assert comp(torch.zeros(2, t_h, 4), torch.zeros(2, 6, 2)).shape == (2, 6, t_f, 2)

"""From a composed evaluation config to the objects the evaluator needs.

The training run's ``config.yaml`` (next to ``checkpoints/``) is the authority on what the
checkpoint is: :func:`merge_train_config` copies its ``data``, ``raster``, ``model``,
``backbone`` and ``head`` sections into the evaluation config, except those the user set on
the command line (a command-line ``model=`` / ``head=`` / ``backbone=`` keeps all three of
the evaluation config's own).
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Final

import torch
from hydra.utils import instantiate
from omegaconf import DictConfig, OmegaConf

from home_lab.lit_module import HomeLitModule, check_state_dict, describe
from home_lab.models.baseline import ConstantVelocityForecaster
from home_lab.models.completion import TrajectoryCompletion
from home_lab.models.heads import HeatmapHead, RegressionHead, ScalarBottleneckHead
from home_lab.models.home import HomeModel

INHERITED: Final = ("data", "raster", "model", "backbone", "head")
MODEL_GROUPS: Final = ("model", "backbone", "head")


def train_run_of(ckpt_path: Path) -> Path | None:
    """The training run dir of ``<run>/checkpoints/x.ckpt`` if it holds a config.yaml."""
    run = Path(ckpt_path).resolve().parent.parent
    return run if (run / "config.yaml").is_file() else None


def chosen_keys(overrides: Sequence[str]) -> set[str]:
    """Top-level keys / groups set by command-line overrides (``a.b=1`` -> ``a``)."""
    return {o.lstrip("+~").split("=")[0].split(".")[0].split("@")[0] for o in overrides}


def merge_train_config(
    cfg: DictConfig, train_cfg: DictConfig, overrides: Sequence[str]
) -> list[str]:
    """Copy the model-defining sections of ``train_cfg`` into ``cfg`` (in place).

    Returns:
        The keys copied.
    """
    chosen = chosen_keys(overrides)
    skip = set(MODEL_GROUPS) if chosen & set(MODEL_GROUPS) else set()
    copied = []
    OmegaConf.set_struct(cfg, False)
    for key in INHERITED:
        if key in chosen or key in skip or key not in train_cfg:
            continue
        cfg[key] = train_cfg[key]
        copied.append(key)
    return copied


def load_module(cfg: DictConfig, ckpt_path: Path) -> HomeLitModule:
    """Instantiate ``cfg.module`` and load the checkpoint's weights (constant velocity: none)."""
    module: HomeLitModule = instantiate(cfg.module)
    if isinstance(module.model, ConstantVelocityForecaster) and not Path(ckpt_path).exists():
        return module.eval()
    if not Path(ckpt_path).is_file():
        raise FileNotFoundError(f"ckpt_path: checkpoint file not found: {ckpt_path}")
    ckpt = torch.load(ckpt_path, map_location="cpu", weights_only=True)
    if "state_dict" not in ckpt:
        raise ValueError(f"{ckpt_path}: not a Lightning checkpoint (no 'state_dict')")
    check_state_dict(ckpt, module.state_dict(), describe(module.model))
    module.load_state_dict(ckpt["state_dict"])
    return module.eval()


def load_completion(
    ckpt_path: Path | None, history_steps: int, future_steps: int
) -> TrajectoryCompletion | None:
    """The completion MLP of a ``model=completion`` training checkpoint, or None.

    Its architecture comes from that run's ``config.yaml`` when present, else from the
    paper's sizes with ``history_steps`` / ``future_steps``.
    """
    if ckpt_path is None:
        return None
    path = Path(ckpt_path)
    if not path.is_file():
        raise FileNotFoundError(f"completion_ckpt: checkpoint file not found: {path}")
    run = train_run_of(path)
    if run is not None:
        model_cfg = OmegaConf.load(run / "config.yaml").model
        model = instantiate(model_cfg)
    else:
        model = TrajectoryCompletion(history_steps=history_steps, future_steps=future_steps)
    if not isinstance(model, TrajectoryCompletion):
        raise ValueError(f"completion_ckpt: {path} was trained with {type(model).__name__}")
    state = torch.load(path, map_location="cpu", weights_only=True).get("state_dict", {})
    own = {k.removeprefix("model."): v for k, v in state.items() if k.startswith("model.")}
    try:
        model.load_state_dict(own)
    except RuntimeError as err:
        raise ValueError(
            f"completion_ckpt: {path} does not fit TrajectoryCompletion: {err}"
        ) from err
    return model.eval()


def model_name(module: HomeLitModule) -> str:
    """heatmap | scalar_bottleneck | regression | constant_velocity | <class name>."""
    model = module.model
    if isinstance(model, ConstantVelocityForecaster):
        return "constant_velocity"
    head = getattr(model, "head", None) if isinstance(model, HomeModel) else None
    names = {ScalarBottleneckHead: "scalar_bottleneck", HeatmapHead: "heatmap",
             RegressionHead: "regression"}  # fmt: skip
    for cls, name in names.items():
        if isinstance(head, cls):
            return name
    return type(head or model).__name__

"""From a composed evaluation config to the objects the evaluator needs.

The training run's ``config.yaml`` (next to ``checkpoints/``) is the authority on what the
checkpoint is: :func:`merge_train_config` copies its ``data``, ``raster`` and ``model``
sections (resolved: the network's sizes, backbone and head are inside ``model``) into the
evaluation config, except those the user set on the command line (a command-line ``model=`` /
``head=`` / ``backbone=`` / ``preset=`` keeps the evaluation config's own model).
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Final

from hydra.utils import instantiate
from omegaconf import DictConfig, OmegaConf

from home_lab.checkpoints import load_checkpoint, read_checkpoint
from home_lab.io import read_json
from home_lab.lit_module import HomeLitModule
from home_lab.models.completion import TrajectoryCompletion

INHERITED: Final = ("data", "raster", "model")
MODEL_GROUPS: Final = ("model", "backbone", "head", "preset")


def train_run_of(ckpt_path: Path) -> Path | None:
    """The training run dir of ``<run>/checkpoints/x.ckpt`` if it holds a config.yaml."""
    run = Path(ckpt_path).resolve().parent.parent
    return run if (run / "config.yaml").is_file() else None


def resolve_checkpoint(path: str | Path, field: str = "ckpt_path") -> Path:
    """A checkpoint file, or a training run folder -> the checkpoint it chose on val.

    A run folder's ``metrics.json`` names its best checkpoint (by the monitored val metric);
    without one, its ``checkpoints/last.ckpt``. A constant-velocity run has no parameters and
    writes no checkpoint: its folder stands for itself (``checkpoints/last.ckpt`` inside it,
    never read, so that the run's config is found beside it). Other paths are returned as
    they are.
    """
    p = Path(path)
    if not p.is_dir():
        return p
    metrics = p / "metrics.json"
    run = read_json(metrics) if metrics.is_file() else {}
    if run.get("model") == "constant_velocity":
        return p / "checkpoints" / "last.ckpt"
    best = run.get("best_checkpoint")
    if best and Path(best).is_file():
        return Path(best)
    last = p / "checkpoints" / "last.ckpt"
    if last.is_file():
        return last
    raise FileNotFoundError(
        f"{field}: {p} is a folder without a best checkpoint in metrics.json and without "
        "checkpoints/last.ckpt (expected a .ckpt file or a training run folder)"
    )


def chosen_keys(overrides: Sequence[str]) -> set[str]:
    """Top-level keys / groups set by command-line overrides (``a.b=1`` -> ``a``)."""
    return {o.lstrip("+~").split("=")[0].split(".")[0].split("@")[0] for o in overrides}


def _changes_model(overrides: Sequence[str]) -> bool:
    """Whether an override picks or edits the network: ``model=``, ``head=``, ``backbone=``,
    ``preset=`` or a value under them (``preset.world.*``, the world's size, does not)."""
    for o in overrides:
        key = o.lstrip("+~").split("=")[0].split("@")[0]
        if key.split(".")[0] in MODEL_GROUPS and not key.startswith("preset.world"):
            return True
    return False


def merge_train_config(
    cfg: DictConfig, train_cfg: DictConfig, overrides: Sequence[str]
) -> list[str]:
    """Copy the model-defining sections of ``train_cfg`` into ``cfg`` (in place).

    Returns:
        The keys copied.
    """
    chosen = chosen_keys(overrides)
    skip = {"model"} if _changes_model(overrides) else set()
    copied = []
    OmegaConf.set_struct(cfg, False)
    for key in INHERITED:
        if key in chosen or key in skip or key not in train_cfg:
            continue
        if key == "model" and "net" not in train_cfg.model:
            raise ValueError(
                "train_config: this run's config.yaml predates the wiring redesign (its "
                "`model` is the network, not the LightningModule). Evaluate it with the "
                "matching options on the command line (e.g. head=heatmap), or pass "
                "train_config=null; its checkpoint loads as it is."
            )
        cfg[key] = train_cfg[key]
        copied.append(key)
    return copied


def extend_test_split(cfg: DictConfig) -> None:
    """``test_scenes=N``: score the first N test scenes of the synthetic world (in place).

    The generator seeds each sequence by (world seed, split, index), so a world of the same
    options with only a test split of N sequences holds the training world's test split as
    its first ``n_test`` scenes and N - n_test more. It is generated on first use beside the
    training world, at ``<data.root>-test<N>`` (its cache beside it likewise), with the oracle
    where the training world's test split has one (nothing changes when N is the world's own
    ``n_test``). The data section is the training run's resolved one
    (:func:`merge_train_config`), so each path that names the root is moved here.
    """
    n = cfg.get("test_scenes")
    if n is None:
        return
    if isinstance(n, bool) or not isinstance(n, int) or n < 1:
        raise ValueError(f"test_scenes: expected null or a number of scenes >= 1, got {n!r}")
    if cfg.split != "test":
        raise ValueError(f"test_scenes={n}: it sizes the test split; got split={cfg.split}")
    data, source = cfg.data, cfg.data.get("source")
    if source is None or "n_test" not in source or not source.get("test_futures"):
        raise ValueError(
            f"test_scenes={n}: data.source must be a generated synthetic world with test "
            f"futures (data=synth or synth_av2), got {OmegaConf.select(cfg, 'data.name')!r}"
        )
    if int(source.n_test) == n:
        return
    old, cache = str(data.root), str(data.cache_root)
    root = f"{old}-test{n}"
    data.root = source.root = root
    inside = Path(cache) == Path(old) / "cache"
    data.cache_root = str(Path(root) / "cache") if inside else f"{cache}-test{n}"
    source.n_train, source.n_val, source.n_test = 0, 0, n
    source.oracle_splits = [s for s in source.oracle_splits if s == "test"]


def load_module(cfg: DictConfig, ckpt_path: Path) -> HomeLitModule:
    """Instantiate ``cfg.model`` and load the checkpoint's weights (no parameters: none)."""
    module: HomeLitModule = instantiate(cfg.model)
    if not any(True for _ in module.parameters()) and not Path(ckpt_path).exists():
        return module.eval()  # the constant-velocity baseline needs no checkpoint
    load_checkpoint(module, ckpt_path)
    return module


def load_completion(
    ckpt_path: Path | None, history_steps: int, future_steps: int
) -> TrajectoryCompletion | None:
    """The completion network of an ``experiment=completion`` training checkpoint, or None.

    Its architecture comes from that run's ``config.yaml`` when present, else from the
    paper's sizes with ``history_steps`` / ``future_steps``.
    """
    if ckpt_path is None:
        return None
    path = Path(ckpt_path)
    ckpt = read_checkpoint(path, "completion_ckpt")
    run = train_run_of(path)
    if run is not None:
        model_cfg = OmegaConf.load(run / "config.yaml").model
        net = instantiate(model_cfg.get("net", model_cfg))
    else:
        net = TrajectoryCompletion(history_steps=history_steps, future_steps=future_steps)
    if getattr(net, "kind", None) != "completion":
        raise ValueError(f"completion_ckpt: {path} was trained with {type(net).__name__}")
    own = {k.removeprefix("net."): v for k, v in ckpt["state_dict"].items() if k.startswith("net.")}
    try:
        net.load_state_dict(own)
    except RuntimeError as err:
        raise ValueError(
            f"completion_ckpt: {path} does not fit TrajectoryCompletion: {err}"
        ) from err
    return net.eval()

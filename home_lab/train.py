"""Train a HOME-lab model: ``python -m home_lab.train [group=option ...] [key=value ...]``.

Composes ``conf/config.yaml``, instantiates the groups (``data``: the DataModule, ``model``:
the LightningModule with its network, sampler, optimiser and scheduler, callbacks, loggers,
trainer), fits, and writes in the run directory: ``config.yaml`` (resolved),
``checkpoints/`` (best by val MR_6 and last), logs, and ``metrics.json`` (validation metrics
of the best checkpoint, and the model's ``kind``; written last, so it marks a finished run).

``resume=true`` makes a rerun into the same run directory pick up where it stopped: a run
that finished (its ``metrics.json``) is kept as it is, one that stopped continues from
``checkpoints/last.ckpt`` (epoch, optimiser, scheduler, the CSV log appended); either only
when the folder's ``config.yaml`` is the config composed now (:func:`resume_state`).
"""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path
from typing import Any

import hydra
import lightning as L
from hydra.core.hydra_config import HydraConfig
from hydra.utils import instantiate
from omegaconf import DictConfig, OmegaConf

from home_lab.checkpoints import check_checkpoint
from home_lab.config import CONFIG_DIR
from home_lab.io import read_json, write_json, write_text
from home_lab.loggers import AppendingCSVLogger

#: Keys (and the sections under them) that may differ between a run and its resumption: how
#: it is started and how often it keeps a mid-epoch ``last.ckpt``, not what it computes (a
#: resume goes on exactly where the checkpoint stood, wherever that was).
RESUME_IGNORED = ("ckpt_path", "resume", "callbacks.periodic_checkpoint",
                  "preset.checkpoint_every_n_steps")  # fmt: skip


def _ignored_on_resume(key: str) -> bool:
    return any(key == k or key.startswith(f"{k}.") for k in RESUME_IGNORED)


def build(cfg: DictConfig) -> tuple[L.LightningDataModule, L.LightningModule, L.Trainer]:
    """Instantiate the DataModule, the LightningModule and the trainer of a composed config."""
    datamodule = instantiate(cfg.data)
    module = instantiate(cfg.model)
    callbacks = [instantiate(c) for c in (cfg.get("callbacks") or {}).values()]
    loggers = [instantiate(c) for c in (cfg.get("logger") or {}).values()]
    trainer = instantiate(cfg.trainer, callbacks=callbacks, logger=loggers or False)
    return datamodule, module, trainer


def scalar_metrics(metrics: Mapping[str, Any]) -> dict[str, float]:
    return {k: float(v) for k, v in metrics.items()}


def _flat(tree: Any, prefix: str = "") -> dict[str, Any]:
    if isinstance(tree, Mapping):
        out: dict[str, Any] = {}
        for k, v in tree.items():
            out.update(_flat(v, f"{prefix}{k}."))
        return out
    return {prefix[:-1]: tree}


def resume_state(cfg: DictConfig) -> tuple[str, dict[str, Any] | None]:
    """What ``resume=true`` finds in ``cfg.run_dir``: ``("done", metrics)`` for a finished run,
    ``("resume", None)`` for one with ``checkpoints/last.ckpt``, ``("fresh", None)`` else.

    Raises:
        ValueError: the folder holds a run of another config (naming the keys that differ),
            or a finished run whose best checkpoint is gone.
    """
    run_dir = Path(cfg.run_dir)
    metrics, last = run_dir / "metrics.json", run_dir / "checkpoints" / "last.ckpt"
    saved_path = run_dir / "config.yaml"
    if not (metrics.is_file() or last.is_file()):
        return "fresh", None
    if not saved_path.is_file():
        raise ValueError(f"{run_dir}: resume=true found a run without its config.yaml")
    saved = _flat(OmegaConf.to_container(OmegaConf.load(saved_path), resolve=False))
    now = _flat(OmegaConf.to_container(cfg, resolve=True))
    unset = "<unset>"
    differ = sorted(
        k for k in set(saved) | set(now)
        if not _ignored_on_resume(k) and saved.get(k, unset) != now.get(k, unset)
    )  # fmt: skip
    if differ:
        shown = ", ".join(f"{k}: {saved.get(k, unset)!r} -> {now.get(k, unset)!r}"
                          for k in differ[:6])  # fmt: skip
        more = f" (and {len(differ) - 6} more)" if len(differ) > 6 else ""
        raise ValueError(
            f"{saved_path}: resume=true found a run of another config ({shown}{more}); "
            "rerun with the config it was started with, or give a new hydra.run.dir"
        )
    if metrics.is_file():
        done = read_json(metrics)
        best = done.get("best_checkpoint")
        if best and not Path(best).is_file():
            raise ValueError(f"{metrics}: field best_checkpoint names {best}, which is gone")
        return "done", done
    return "resume", None


def train(cfg: DictConfig, overrides: list[str] | None = None) -> dict[str, Any]:
    """Fit and validate; returns what goes into ``metrics.json``.

    Args:
        cfg: the composed config.
        overrides: the command-line overrides that made it (recorded in metrics.json).
    """
    run_dir = Path(cfg.run_dir)
    state, done = resume_state(cfg) if cfg.get("resume") else ("fresh", None)
    if done is not None:
        print(f"resume=true: {run_dir} finished already; its metrics.json is kept", flush=True)
        return done
    if state == "resume" and cfg.ckpt_path is None:  # (a ckpt_path given wins)
        cfg = cfg.copy()
        cfg.ckpt_path = str(run_dir / "checkpoints" / "last.ckpt")
        print(f"resume=true: continuing {run_dir} from {cfg.ckpt_path}", flush=True)
    L.seed_everything(cfg.seed, workers=True)
    run_dir.mkdir(parents=True, exist_ok=True)
    datamodule, module, trainer = build(cfg)
    if trainer.is_global_zero:
        write_text(run_dir / "config.yaml", OmegaConf.to_yaml(cfg, resolve=True))
    trainable = any(p.requires_grad for p in module.parameters())
    if cfg.ckpt_path is not None:  # a truncated or foreign checkpoint: say so before training
        check_checkpoint(module, cfg.ckpt_path)
    elif trainable and trainer.is_global_zero:  # from scratch: an earlier attempt's log aside
        for logger in trainer.loggers:
            aside = logger.start_afresh() if isinstance(logger, AppendingCSVLogger) else None
            if aside is not None:
                print(f"{run_dir}: an earlier attempt's log moved to {aside}", flush=True)
    if trainable:
        trainer.fit(module, datamodule=datamodule, ckpt_path=cfg.ckpt_path)
    best = getattr(trainer.checkpoint_callback, "best_model_path", "") if trainable else ""
    results = trainer.validate(module, datamodule=datamodule, ckpt_path=best or None)
    out = {
        "kind": "train",
        "model": module.kind,
        "data": str(cfg.data.name),
        "val": scalar_metrics(results[0]) if results else {},
        "best_checkpoint": best,
        "epochs": trainer.current_epoch,
        "global_step": trainer.global_step,
        "seed": cfg.seed,
        "overrides": list(overrides or []),
    }
    if trainer.is_global_zero:
        write_json(run_dir / "metrics.json", out)
    return out


@hydra.main(version_base="1.3", config_path=CONFIG_DIR, config_name="config")
def main(cfg: DictConfig) -> float | None:
    out = train(cfg, list(HydraConfig.get().overrides.task))
    return out["val"].get("val/MR_6")  # the value a Hydra sweeper would minimise


if __name__ == "__main__":
    main()

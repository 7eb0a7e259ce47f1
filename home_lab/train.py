"""Train a HOME-lab model: ``python -m home_lab.train [group=option ...] [key=value ...]``.

Composes ``conf/config.yaml``, instantiates the groups (``data``: the DataModule, ``model``:
the LightningModule with its network, sampler, optimiser and scheduler, callbacks, loggers,
trainer), fits, and writes in the run directory: ``config.yaml`` (resolved),
``checkpoints/`` (best by val MR_6 and last), logs, and ``metrics.json`` (validation metrics
of the best checkpoint, and the model's ``kind``).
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
from home_lab.io import write_json, write_text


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


def train(cfg: DictConfig, overrides: list[str] | None = None) -> dict[str, Any]:
    """Fit and validate; returns what goes into ``metrics.json``.

    Args:
        cfg: the composed config.
        overrides: the command-line overrides that made it (recorded in metrics.json).
    """
    L.seed_everything(cfg.seed, workers=True)
    run_dir = Path(cfg.run_dir)
    run_dir.mkdir(parents=True, exist_ok=True)
    datamodule, module, trainer = build(cfg)
    if trainer.is_global_zero:
        write_text(run_dir / "config.yaml", OmegaConf.to_yaml(cfg, resolve=True))
    trainable = any(p.requires_grad for p in module.parameters())
    if cfg.ckpt_path is not None:  # a truncated or foreign checkpoint: say so before training
        check_checkpoint(module, cfg.ckpt_path)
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

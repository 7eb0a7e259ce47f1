"""Evaluate a checkpoint: ``python -m home_lab.evaluate ckpt_path=... sampler=all``.

Composes ``conf/evaluate.yaml`` (the training config plus evaluation options), takes the
model options from the training run's ``config.yaml`` when the checkpoint has one, runs the
network once over the split and every requested sampler on the same heatmaps
(:class:`~home_lab.evaluation.runner.Evaluator`), and writes to the run directory:
``metrics.json`` (the contract of :mod:`home_lab.evaluation`), ``calibration.png``,
``predictions.npz`` (``save_predictions=true``) and submission files (``submission.format``).
"""

from __future__ import annotations

from typing import Any

import hydra
import lightning as L
from hydra.core.hydra_config import HydraConfig
from omegaconf import DictConfig

from home_lab.config import CONFIG_DIR
from home_lab.evaluation.pipeline import evaluate


@hydra.main(version_base="1.3", config_path=CONFIG_DIR, config_name="evaluate")
def main(cfg: DictConfig) -> float | None:
    L.seed_everything(cfg.seed, workers=True)
    out: dict[str, Any] = evaluate(cfg, list(HydraConfig.get().overrides.task))
    first: dict[str, Any] = next(iter(out["samplers"].values()), {})
    mr6 = first.get("MR_6")
    return None if mr6 is None else float(mr6)


if __name__ == "__main__":
    main()

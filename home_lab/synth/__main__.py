"""CLI: ``python -m home_lab.synth out=DIR n_train=N n_val=N n_test=N seed=S [workers=W]``.

Config: ``conf/synth.yaml`` (Hydra; any key can be overridden as ``key=value``).
"""

from __future__ import annotations

from pathlib import Path

import hydra
from omegaconf import DictConfig

from home_lab.config import CONFIG_DIR
from home_lab.evaluation.oracle_scoring import format_report, multimodality_report
from home_lab.synth.generate import generate
from home_lab.synth.oracle import REFERENCES


@hydra.main(version_base="1.3", config_path=CONFIG_DIR, config_name="synth")
def main(cfg: DictConfig) -> None:
    """Generate the synthetic world described by ``cfg`` and print the oracle report."""
    out = Path(str(cfg.out))
    counts = generate(
        out=out,
        n_train=int(cfg.n_train),
        n_val=int(cfg.n_val),
        n_test=int(cfg.n_test),
        seed=int(cfg.seed),
        oracle_rollouts=int(cfg.oracle_rollouts),
        oracle_splits=tuple(str(s) for s in cfg.oracle_splits),
        test_futures=bool(cfg.test_futures),
        workers=int(cfg.workers),
        progress=bool(cfg.progress),
    )
    print(f"wrote {counts} to {out}")
    if cfg.report and cfg.oracle_rollouts > 0 and "val" in cfg.oracle_splits and counts["val"]:
        for ref in REFERENCES:
            print(format_report(multimodality_report(out / "val", ref), ref))


if __name__ == "__main__":
    main()

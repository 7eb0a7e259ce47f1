"""Shared fixtures: the real Hydra configs, composed as the entry points compose them."""

from __future__ import annotations

import shutil
from collections.abc import Callable
from pathlib import Path

import pytest
from hydra import compose, initialize_config_dir
from hydra.core.hydra_config import HydraConfig
from omegaconf import DictConfig, OmegaConf

CONF = Path(__file__).resolve().parents[1] / "conf"

Compose = Callable[..., DictConfig]


@pytest.fixture
def compose_config(tmp_path: Path) -> Compose:
    """``compose_config(overrides, name="config")``: the composed, resolved config.

    ``${hydra:...}`` values resolve as in a run started in ``tmp_path`` with its run
    directory ``tmp_path / "run"`` (no Hydra app needed).
    """

    def _compose(overrides: list[str], name: str = "config") -> DictConfig:
        with initialize_config_dir(config_dir=str(CONF), version_base="1.3"):
            cfg = compose(name, overrides=overrides, return_hydra_config=True)
        cfg.hydra.runtime.output_dir = str(tmp_path / "run")
        cfg.hydra.runtime.cwd = str(tmp_path)
        HydraConfig.instance().set_config(cfg)
        out = OmegaConf.masked_copy(cfg, [str(k) for k in cfg if k != "hydra"])
        OmegaConf.resolve(out)
        return out

    return _compose


AV1_FIXTURE = Path(__file__).resolve().parent / "fixtures" / "av1"


@pytest.fixture
def av1_world(tmp_path: Path) -> Callable[[int], Path]:
    """``av1_world(n)``: a copy of ``tests/fixtures/av1`` (in ``tmp_path / "av1"``) whose train
    split holds ``n`` sequences: 1.csv and copies of it shifted 2 m a copy along the road."""

    def make(n: int) -> Path:
        root = tmp_path / "av1"
        shutil.copytree(AV1_FIXTURE, root)
        base = (root / "train/data/1.csv").read_text().splitlines()
        for k in range(2, n + 1):
            rows = [base[0]]
            for line in base[1:]:
                f = line.split(",")
                f[3] = f"{float(f[3]) + 2.0 * k:.4f}"
                rows.append(",".join(f))
            (root / f"train/data/{k}.csv").write_text("\n".join(rows) + "\n")
        return root

    return make

r"""Pictures of HOME-lab inputs: ``python -m home_lab.viz [what=raster] [key=value ...]``.

Examples (from the repository root; options in ``conf/viz.yaml``, ``--help`` lists them)::

    python -m home_lab.viz out=reports/raster_synthetic.png         # the built-in scene
    python -m home_lab.viz what=raster source=av2 \
        path=tests/fixtures/av2_sample/0a1e6f0a-1817-4a98-b02e-db8c9327d151 \
        out=reports/raster_av2_sample.png
    python -m home_lab.viz source=av1 path=tests/fixtures/av1/val/data/1.csv \
        map_dir=tests/fixtures/av1/map_files raster=cpu out=av1.png

The rasterizer is the ``raster`` config group (``raster=paper`` by default, ``raster=cpu``,
any ``raster.<field>=``) or a raster yaml file outside ``conf/`` (``raster_yaml=FILE``). The
PNG shows the channels composited in colour and every channel on its own
(:mod:`home_lab.reporting.raster_picture`).
"""

from __future__ import annotations

from dataclasses import dataclass
from enum import Enum
from pathlib import Path
from typing import Any

import hydra
from hydra.utils import instantiate
from omegaconf import MISSING, DictConfig, OmegaConf
from omegaconf.errors import OmegaConfBaseException

from home_lab.config import CONFIG_DIR
from home_lab.raster.rasterizer import Rasterizer
from home_lab.reporting.raster_picture import (
    composite,
    load_rasterizer,
    load_sample,
    render_raster_png,
)

__all__ = ["CONF_DIR", "composite", "draw", "load_rasterizer", "load_sample", "main"]

#: The configs (absolute: Hydra reads a relative config_path as a package when ``main`` is
#: called in-process instead of as ``python -m``).
CONFIGS = Path(CONFIG_DIR)
CONF_DIR = CONFIGS / "raster"


class Picture(Enum):
    """What ``home_lab.viz`` draws."""

    raster = "raster"  # the raster input of one sample


class Source(Enum):
    """Where the sample comes from."""

    synthetic = "synthetic"  # the built-in synthetic scene (home_lab.raster.demo_scene)
    av2 = "av2"  # an Argoverse 2 scenario folder
    av1 = "av1"  # an Argoverse 1 sequence CSV (with its map_files/)


@dataclass
class VizOptions:
    """The types of ``conf/viz.yaml`` (its values are the defaults)."""

    what: Picture = MISSING
    source: Source = MISSING
    path: str | None = MISSING
    map_dir: str | None = MISSING
    raster_yaml: str | None = MISSING
    seed: int = MISSING
    out: str = MISSING
    raster: Any = MISSING


def options(cfg: DictConfig) -> VizOptions:
    """``cfg`` checked against :class:`VizOptions`: a wrong type or unknown key raises a
    ValueError naming the key."""
    try:
        opts = OmegaConf.to_object(OmegaConf.merge(OmegaConf.structured(VizOptions), cfg))
    except OmegaConfBaseException as exc:
        raise ValueError(f"home_lab.viz: bad option: {exc}") from exc
    assert isinstance(opts, VizOptions)
    return opts


def draw(opts: VizOptions) -> Path:
    """Draw the picture ``opts`` asks for; returns the written PNG path."""
    if opts.raster_yaml is not None:
        raster = load_rasterizer(Path(opts.raster_yaml))
    else:
        raster = instantiate(opts.raster)
        if not isinstance(raster, Rasterizer):
            raise ValueError(f"raster: _target_ must be a Rasterizer, got {type(raster).__name__}")
    sample = load_sample(
        opts.source.value,
        None if opts.path is None else Path(opts.path),
        None if opts.map_dir is None else Path(opts.map_dir),
        opts.seed,
    )
    image = raster(sample)  # (C, H, W) uint8
    C, H, W = image.shape
    title = (
        f"{opts.source.value} {sample.seq_id[:13]}: {C} x {H} x {W} at "
        f"{raster.grid.resolution_m} m/px, {sample.map.num_lanes} lanes, "
        f"{sample.num_agents} agents"
    )
    out = Path(opts.out)
    render_raster_png(image, raster.layout, raster.grid, out, title)
    return out


@hydra.main(version_base="1.3", config_path=CONFIG_DIR, config_name="viz")
def main(cfg: DictConfig) -> None:
    """Entry point: draw the picture of ``conf/viz.yaml`` with the command-line overrides."""
    print(f"wrote {draw(options(cfg))}")


if __name__ == "__main__":
    main()

"""OmegaConf resolvers the configs use (registered when ``home_lab`` is imported).

* ``${raster_channels:${raster.num_history}}``: the raster's channel count C (5 map channels
  + one per drawn step for the target and for the others), so the network's ``in_channels``
  follows the raster preset instead of being kept in step by hand.
"""

from __future__ import annotations

from pathlib import Path
from typing import Final

from omegaconf import OmegaConf

from home_lab.raster.channels import ChannelLayout

#: The repository's Hydra config folder, which every entry point composes from (an absolute
#: path, so that the entry points also run when called in-process, e.g. from tests).
CONFIG_DIR: Final = str(Path(__file__).resolve().parents[1] / "conf")


def raster_channels(num_history: int) -> int:
    """C of a raster drawing ``num_history`` steps (``ChannelLayout.num_channels``)."""
    return ChannelLayout(int(num_history)).num_channels


def register_resolvers() -> None:
    """Register the resolvers (idempotent)."""
    if not OmegaConf.has_resolver("raster_channels"):
        OmegaConf.register_new_resolver("raster_channels", raster_channels)

"""OmegaConf resolvers the configs use (registered when ``home_lab`` is imported).

* ``${raster_channels:${raster.num_history}}``: the raster's channel count C (5 map channels
  + one per drawn step for the target and for the others), so the network's ``in_channels``
  follows the raster preset instead of being kept in step by hand.
"""

from __future__ import annotations

from omegaconf import OmegaConf

from home_lab.raster.channels import ChannelLayout


def raster_channels(num_history: int) -> int:
    """C of a raster drawing ``num_history`` steps (``ChannelLayout.num_channels``)."""
    return ChannelLayout(int(num_history)).num_channels


def register_resolvers() -> None:
    """Register the resolvers (idempotent)."""
    if not OmegaConf.has_resolver("raster_channels"):
        OmegaConf.register_new_resolver("raster_channels", raster_channels)

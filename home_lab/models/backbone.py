"""Raster encoders: the paper's CoordConv CNN and a residual CoordConv variant.

Both map a (B, C, H, W) float raster to a (B, C_out, H / 2^P, W / 2^P) encoding, P the number of
max-pooling stages; with the paper's sizes (B, 45, 224, 224) -> (B, 512, 14, 14). The paper says
"a classic CNN alternating convolutional layers and max-pooling" without depths; the default
here is two CoordConv 3x3 + BatchNorm + ReLU per stage and four stages of 64, 128, 256, 512
channels (``convs_per_stage`` and ``channels`` change it).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence

import torch
from torch import nn

from home_lab.models.layers import ConvBnRelu, CoordConv2d, scaled


def _check_stages(name: str, channels: Sequence[int], per_stage: Sequence[int]) -> None:
    if len(channels) == 0:
        raise ValueError(f"{name}.channels must list at least one stage, got {list(channels)}")
    if len(per_stage) != len(channels):
        raise ValueError(
            f"{name}: expected one entry of convs_per_stage/blocks_per_stage per stage "
            f"({len(channels)} stages), got {list(per_stage)}"
        )
    if any(n < 1 for n in per_stage):
        raise ValueError(f"{name}: every stage needs at least one conv/block, got {per_stage}")


class RasterBackbone(nn.Module):
    """Base class: a stem, then stages of units each ended by a 2x2 max-pool.

    Subclasses call :meth:`_build_stages`, which records the output channels and the total
    downsampling factor.
    """

    out_channels: int
    downsample: int

    def _build_stages(
        self,
        stem: list[nn.Module],
        unit: Callable[[int, int, bool], nn.Module],
        c_in: int,
        channels: Sequence[int],
        per_stage: Sequence[int],
        coord: bool,
        width_mult: float,
    ) -> None:
        layers = list(stem)
        for c, n in zip(channels, per_stage, strict=True):
            c_out = scaled(c, width_mult)
            for _ in range(n):
                layers.append(unit(c_in, c_out, coord))
                c_in = c_out
            layers.append(nn.MaxPool2d(2))
        self.layers = nn.Sequential(*layers)
        self.out_channels = c_in
        self.downsample = 2 ** len(channels)

    def forward(self, raster: torch.Tensor) -> torch.Tensor:
        """(B, C, H, W) float raster in [0, 1] -> (B, C_out, H / 2^P, W / 2^P)."""
        return self.layers(raster)

    def encoding_size(self, input_size: int) -> int:
        """Side of the encoding for a square input of ``input_size`` pixels."""
        if input_size % self.downsample:
            raise ValueError(
                f"raster size {input_size} px is not divisible by the backbone's downsampling "
                f"factor {self.downsample} (one per max-pool stage)"
            )
        return input_size // self.downsample


class PaperCNN(RasterBackbone):
    """The paper's raster encoder: stages of CoordConv 3x3 + BN + ReLU, each ended by a max-pool.

    Args:
        in_channels: raster channels C (45 in the paper).
        channels: output channels of each stage (before ``width_mult``).
        convs_per_stage: number of conv units in each stage.
        coord: CoordConv (paper) or plain convolutions.
        width_mult: multiplies every channel count (1.0 = paper; the CPU preset uses less).
    """

    def __init__(
        self,
        in_channels: int = 45,
        channels: Sequence[int] = (64, 128, 256, 512),
        convs_per_stage: Sequence[int] = (2, 2, 2, 2),
        coord: bool = True,
        width_mult: float = 1.0,
    ) -> None:
        super().__init__()
        _check_stages("PaperCNN", channels, convs_per_stage)
        self._build_stages(
            [], ConvBnRelu, in_channels, channels, convs_per_stage, coord, width_mult
        )


class ResidualBlock(nn.Module):
    """Two CoordConv 3x3 + BN with an identity (or 1x1 projection) shortcut, then ReLU."""

    def __init__(self, in_channels: int, out_channels: int, coord: bool) -> None:
        super().__init__()
        self.conv1 = ConvBnRelu(in_channels, out_channels, coord)
        self.conv2 = CoordConv2d(out_channels, out_channels, 3, 1, 1, bias=False, coord=coord)
        self.bn2 = nn.BatchNorm2d(out_channels)
        self.shortcut: nn.Module = nn.Identity()
        if in_channels != out_channels:
            self.shortcut = nn.Sequential(
                nn.Conv2d(in_channels, out_channels, 1, bias=False), nn.BatchNorm2d(out_channels)
            )
        self.relu = nn.ReLU(inplace=True)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        """(B, C_in, H, W) -> (B, C_out, H, W)."""
        return self.relu(self.bn2(self.conv2(self.conv1(x))) + self.shortcut(x))


class ResidualCoordNet(RasterBackbone):
    """A residual CoordConv encoder with the same output shape as :class:`PaperCNN`.

    A stem conv unit, then per stage ``blocks_per_stage[i]`` residual blocks and a max-pool.

    Args:
        in_channels: raster channels C.
        channels: output channels of each stage (before ``width_mult``).
        blocks_per_stage: residual blocks per stage.
        stem_channels: channels of the stem conv unit (before ``width_mult``).
        coord: CoordConv or plain convolutions.
        width_mult: multiplies every channel count.
    """

    def __init__(
        self,
        in_channels: int = 45,
        channels: Sequence[int] = (64, 128, 256, 512),
        blocks_per_stage: Sequence[int] = (1, 1, 1, 1),
        stem_channels: int = 32,
        coord: bool = True,
        width_mult: float = 1.0,
    ) -> None:
        super().__init__()
        _check_stages("ResidualCoordNet", channels, blocks_per_stage)
        stem = scaled(stem_channels, width_mult)
        self._build_stages(
            [ConvBnRelu(in_channels, stem, coord)],
            ResidualBlock, stem, channels, blocks_per_stage, coord, width_mult,
        )  # fmt: skip

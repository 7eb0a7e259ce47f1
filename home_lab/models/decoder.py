"""Range extension and the heatmap decoder.

Range extension: stride-1 3x3 transpose convolutions without padding grow the encoding by one
pixel on every side each (paper: two of them take 14 x 14 to 18 x 18), so the decoded heatmap
covers more ground than the input (288 px vs 224 px at the same 0.5 m/px) while every
encoding pixel keeps its place. :class:`~home_lab.models.home.HomeModel` applies it to the
context encoding, before the head. The decoder then alternates stride-2 3x3 transpose
convolutions (exact 2x upsampling) and CoordConv 3x3 units, and ends in a 1x1 conv to one
logit per pixel (the sigmoid is applied by the caller; losses use the logits).
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import torch
from torch import nn

from home_lab.models.layers import ConvBnRelu, scaled


def _tconv_bn_relu(c_in: int, c_out: int, stride: int) -> nn.Sequential:
    pad, out_pad = (1, 1) if stride == 2 else (0, 0)
    return nn.Sequential(
        nn.ConvTranspose2d(c_in, c_out, 3, stride, pad, output_padding=out_pad, bias=False),
        nn.BatchNorm2d(c_out),
        nn.ReLU(inplace=True),
    )


class RangeExtension(nn.Sequential):
    """R stride-1 3x3 transpose convs + BN + ReLU: (B, C, S, S) -> (B, C_out, S + 2R, S + 2R).

    Args:
        in_channels: channels C of the context encoding.
        out_channels: channels of every layer's output.
        num_layers: R (2 in the paper; 0 makes this the identity).
    """

    def __init__(self, in_channels: int, out_channels: int, num_layers: int = 2) -> None:
        if num_layers < 0:
            raise ValueError(f"range extension num_layers must be >= 0, got {num_layers}")
        layers = [
            _tconv_bn_relu(in_channels if i == 0 else out_channels, out_channels, stride=1)
            for i in range(num_layers)
        ]
        super().__init__(*layers)
        self.num_layers = num_layers
        self.out_channels = out_channels if num_layers > 0 else in_channels


class HeatmapDecoder(nn.Module):
    """Upsampling decoder: (B, C, S, S) -> (B, 1, S 2^U, S 2^U) heatmap logits.

    Args:
        in_channels: channels C of its input.
        channels: output channels of each of the U upsampling stages (before ``width_mult``).
        coord: CoordConv for the 3x3 convs after each upsampling.
        prior_prob: initial sigmoid output (bias of the last layer), as in focal-loss detectors;
            it sets the background floor (see conf/head/heatmap.yaml).
        width_mult: multiplies every channel count.
    """

    def __init__(
        self,
        in_channels: int,
        channels: Sequence[int] = (256, 128, 64, 32),
        coord: bool = True,
        prior_prob: float = 1e-6,
        width_mult: float = 1.0,
    ) -> None:
        super().__init__()
        if not 0.0 < prior_prob < 1.0:
            raise ValueError(f"prior_prob must be in (0, 1), got {prior_prob}")
        layers: list[nn.Module] = []
        c = in_channels
        for c_stage in channels:
            c_out = scaled(c_stage, width_mult)
            layers.append(_tconv_bn_relu(c, c_out, stride=2))
            layers.append(ConvBnRelu(c_out, c_out, coord))
            c = c_out
        self.layers = nn.Sequential(*layers)
        self.logits = nn.Conv2d(c, 1, 1)
        assert self.logits.bias is not None
        nn.init.constant_(self.logits.bias, math.log(prior_prob / (1.0 - prior_prob)))
        self.upsample = 2 ** len(channels)

    def output_size(self, encoding_size: int) -> int:
        """Side of the output heatmap for an encoding of ``encoding_size`` pixels."""
        return encoding_size * self.upsample

    def forward(self, context: torch.Tensor) -> torch.Tensor:
        """(B, C, S, S) context -> (B, 1, H_out, W_out) heatmap logits."""
        return self.logits(self.layers(context))

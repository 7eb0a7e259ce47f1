"""Shared layers: CoordConv (2D and 1D) and conv + BatchNorm + ReLU units.

CoordConv (Liu et al. 2018) appends normalised coordinate channels to the input of a convolution
so that the filter can tell where it is. The paper uses CoordConv for every convolution; here
``coord=False`` turns the coordinate channels off (an ablation), the convolution is otherwise the
same.
"""

from __future__ import annotations

import torch
import torch.nn.functional as F
from torch import nn


def zero_touch(module: nn.Module) -> torch.Tensor:
    """A zero scalar that depends on every parameter of ``module``.

    Adding it to an output keeps a module that a batch happens not to use (e.g. the neighbour
    encoder when no sample has a neighbour) in the autograd graph with zero gradients, so DDP
    does not wait forever for its gradients.
    """
    params = list(module.parameters())
    total = params[0].reshape(-1)[:1].sum() * 0.0
    for p in params[1:]:
        total = total + p.reshape(-1)[:1].sum() * 0.0
    return total


def scaled(channels: int, width_mult: float) -> int:
    """``channels`` scaled by ``width_mult``, rounded, at least 1."""
    if width_mult <= 0:
        raise ValueError(f"width_mult must be positive, got {width_mult}")
    return max(1, round(channels * width_mult))


class CoordConv2d(nn.Module):
    """A 2D convolution whose input gets two extra channels: x and y in [-1, 1].

    Computed without building the (B, C_in + 2, H, W) input: a convolution is linear, so
    ``conv([x, coords]) = conv_x(x) + conv_c(coords)``, and ``conv_c(coords)`` is the same
    (1, C_out, H', W') map for the whole batch (zero padding is the same in both forms). The
    weights live in one ``conv`` of C_in + 2 input channels (the last two are x and y).

    Args:
        in_channels: input channels C_in (without the coordinate channels).
        out_channels: output channels C_out.
        kernel_size: square kernel side.
        stride: convolution stride.
        padding: zero padding on each side.
        bias: whether the convolution has a bias (off when a BatchNorm follows).
        coord: append the coordinate channels (True: CoordConv, False: plain conv).
    """

    def __init__(
        self,
        in_channels: int,
        out_channels: int,
        kernel_size: int = 3,
        stride: int = 1,
        padding: int = 1,
        bias: bool = False,
        coord: bool = True,
    ) -> None:
        super().__init__()
        self.coord = coord
        self.in_channels = in_channels
        extra = 2 if coord else 0
        self.conv = nn.Conv2d(
            in_channels + extra, out_channels, kernel_size, stride, padding, bias=bias
        )

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        """(B, C_in, H, W) -> (B, C_out, H', W')."""
        if not self.coord:
            return self.conv(x)
        _, _, H, W = x.shape
        c = self.in_channels
        w, conv = self.conv.weight, self.conv
        ys = torch.linspace(-1.0, 1.0, H, device=x.device, dtype=x.dtype)
        xs = torch.linspace(-1.0, 1.0, W, device=x.device, dtype=x.dtype)
        grid = torch.stack([xs.view(1, W).expand(H, W), ys.view(H, 1).expand(H, W)])[None]
        out = F.conv2d(x, w[:, :c], conv.bias, conv.stride, conv.padding)
        return out + F.conv2d(grid, w[:, c:], None, conv.stride, conv.padding)


class CoordConv1d(nn.Module):
    """A 1D convolution whose input gets one extra channel: the position in [-1, 1].

    Args:
        in_channels: input channels C_in (without the coordinate channel).
        out_channels: output channels C_out.
        kernel_size: kernel length.
        padding: zero padding on each side.
        bias: whether the convolution has a bias.
        coord: append the coordinate channel.
    """

    def __init__(
        self,
        in_channels: int,
        out_channels: int,
        kernel_size: int = 3,
        padding: int = 1,
        bias: bool = False,
        coord: bool = True,
    ) -> None:
        super().__init__()
        self.coord = coord
        self.conv = nn.Conv1d(
            in_channels + (1 if coord else 0), out_channels, kernel_size, padding=padding, bias=bias
        )

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        """(N, C_in, T) -> (N, C_out, T)."""
        if self.coord:
            N, _, T = x.shape
            pos = torch.linspace(-1.0, 1.0, T, device=x.device, dtype=x.dtype)
            x = torch.cat([x, pos.view(1, 1, T).expand(N, 1, T)], dim=1)
        return self.conv(x)


class ConvBnRelu(nn.Sequential):
    """CoordConv 3x3 (or plain conv) + BatchNorm2d + ReLU.

    Args:
        in_channels: input channels.
        out_channels: output channels.
        coord: CoordConv (True) or plain conv (False).
        stride: convolution stride.
    """

    def __init__(self, in_channels: int, out_channels: int, coord: bool, stride: int = 1) -> None:
        super().__init__(
            CoordConv2d(in_channels, out_channels, 3, stride, 1, bias=False, coord=coord),
            nn.BatchNorm2d(out_channels),
            nn.ReLU(inplace=True),
        )

"""Output heads (the paper's Table II ablation): image heatmap, scalar bottleneck, regression.

Every head is built as ``head(in_channels, encoding_size)`` by :class:`HomeModel` (Hydra
configs mark heads ``_partial_: true`` and HomeModel supplies those two numbers) and maps the
context encoding E_context (B, C, S, S) to a :class:`HeadOutput`.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import torch
from torch import nn

from home_lab.geometry import Grid
from home_lab.losses import focal_loss, gaussian_target, regression_losses
from home_lab.models.decoder import HeatmapDecoder
from home_lab.models.forecasts import ForecastQuery, Forecasts, LabelForecast, from_sample_sets
from home_lab.models.layers import scaled
from home_lab.types import Batch

Losses = tuple[torch.Tensor, dict[str, torch.Tensor]]


@dataclass
class HeadOutput:
    """What a head returns; fields a head does not produce are None.

    Attributes:
        heatmap_logits: (B, 1, H, W) pre-sigmoid heatmap (heatmap heads).
        endpoints: (B, K, 2) endpoint modes, metres in the target frame (regression head).
        mode_logits: (B, K) unnormalised log-probabilities of the modes (regression head).
    """

    heatmap_logits: torch.Tensor | None = None
    endpoints: torch.Tensor | None = None
    mode_logits: torch.Tensor | None = None

    @property
    def heatmap(self) -> torch.Tensor:
        """(B, H, W) heatmap probabilities (sigmoid of the logits)."""
        if self.heatmap_logits is None:
            raise ValueError("this head produces no heatmap (regression head: use endpoints)")
        return torch.sigmoid(self.heatmap_logits.float()).squeeze(1)

    @property
    def mode_probabilities(self) -> torch.Tensor:
        """(B, K) softmax of the mode logits."""
        if self.mode_logits is None:
            raise ValueError("this head produces no modes (heatmap head: sample the heatmap)")
        return torch.softmax(self.mode_logits.float(), dim=-1)


class _HeatmapOutput(nn.Module):
    """Loss and forecasts of the heatmap heads (their ``sigma_m`` and ``output_size``)."""

    kind: str
    sigma_m: float
    output_size: int

    def loss(self, out: HeadOutput, batch: Batch, grid: Grid | None) -> Losses:
        """The paper's focal loss on a ``sigma_m`` Gaussian at each known endpoint."""
        assert out.heatmap_logits is not None and grid is not None
        target = gaussian_target(batch.future[:, -1], grid, self.sigma_m)
        loss = focal_loss(out.heatmap_logits, target, batch.labelled)
        return loss, {"focal": loss}

    def forecasts(self, out: HeadOutput, grid: Grid | None, query: ForecastQuery) -> Forecasts:
        """The sampler's endpoints of the heatmap (every label it returns)."""
        if query.sampler is None:
            raise ValueError(f"a {self.kind} head needs a sampler to forecast (set sampler=...)")
        heat = out.heatmap.float()  # (B, H, W)
        sets = query.sampler.sample_sets(heat, query.k, query.k_max, query.exact_curve)
        return Forecasts(from_sample_sets(*sets), heat, grid)


class HeatmapHead(_HeatmapOutput):
    """Image bottleneck: the decoder runs on the spatial context encoding itself.

    Args:
        in_channels: context channels C (raster encoding + trajectory encoding).
        encoding_size: side S of the context encoding (unused: the decoder is convolutional).
        decoder_channels: channels of each 2x upsampling stage.
        coord: CoordConv in the decoder.
        prior_prob: initial heatmap value.
        width_mult: multiplies every channel count.
        sigma_m: standard deviation of the training target's Gaussian, metres (paper: 2 m).
    """

    kind = "heatmap"

    def __init__(
        self,
        in_channels: int,
        encoding_size: int,
        decoder_channels: Sequence[int] = (256, 128, 64, 32),
        coord: bool = True,
        prior_prob: float = 1e-6,
        width_mult: float = 1.0,
        sigma_m: float = 2.0,
    ) -> None:
        super().__init__()
        self.sigma_m = sigma_m
        self.decoder = HeatmapDecoder(in_channels, decoder_channels, coord, prior_prob, width_mult)
        self.output_size = self.decoder.output_size(encoding_size)

    def forward(self, context: torch.Tensor) -> HeadOutput:
        """(B, C, S, S) -> HeadOutput with heatmap_logits (B, 1, H_out, W_out)."""
        return HeadOutput(heatmap_logits=self.decoder(context))


class ScalarBottleneckHead(_HeatmapOutput):
    """Scalar bottleneck: global-average-pool the context, map it back to an image, decode.

    The pooled (B, C) vector goes through a linear layer to ``bottleneck_channels x S x S``,
    is reshaped to (B, bottleneck_channels, S, S) and decoded by the same decoder as
    :class:`HeatmapHead`: all spatial information must pass through the vector.

    Args:
        in_channels: context channels C.
        encoding_size: side S of the image the vector is reshaped to.
        bottleneck_channels: channels of that image (before ``width_mult``).
        decoder_channels, coord, prior_prob, sigma_m: as HeatmapHead.
        width_mult: multiplies every channel count.
    """

    kind = "scalar_bottleneck"

    def __init__(
        self,
        in_channels: int,
        encoding_size: int,
        bottleneck_channels: int = 32,
        decoder_channels: Sequence[int] = (256, 128, 64, 32),
        coord: bool = True,
        prior_prob: float = 1e-6,
        width_mult: float = 1.0,
        sigma_m: float = 2.0,
    ) -> None:
        super().__init__()
        self.sigma_m = sigma_m
        c_b = scaled(bottleneck_channels, width_mult)
        self.shape = (c_b, encoding_size, encoding_size)
        self.fc = nn.Linear(in_channels, c_b * encoding_size * encoding_size)
        self.norm = nn.Sequential(nn.BatchNorm2d(c_b), nn.ReLU(inplace=True))
        self.decoder = HeatmapDecoder(c_b, decoder_channels, coord, prior_prob, width_mult)
        self.output_size = self.decoder.output_size(encoding_size)

    def forward(self, context: torch.Tensor) -> HeadOutput:
        """(B, C, S, S) -> HeadOutput with heatmap_logits (B, 1, H_out, W_out)."""
        pooled = context.mean(dim=(2, 3))  # (B, C)
        image = self.norm(self.fc(pooled).view(-1, *self.shape))  # (B, c_b, S, S)
        return HeadOutput(heatmap_logits=self.decoder(image))


class RegressionHead(nn.Module):
    """Regression: global-average-pool, an MLP, K endpoint modes and K mode logits.

    Args:
        in_channels: context channels C.
        encoding_size: side S of the encoding (unused: the context is pooled).
        num_modes: K endpoint modalities (6 in the paper's Table II).
        hidden_dims: hidden layer sizes of the MLP (before ``width_mult``).
        position_scale_m: the MLP predicts endpoints in units of this many metres.
        width_mult: multiplies every hidden size.
        temperature_m: temperature of the classification target (softmax over -d / T), m.
        classification_weight: weight of the classification loss beside the WTA L1.
    """

    kind = "regression"

    def __init__(
        self,
        in_channels: int,
        encoding_size: int,
        num_modes: int = 6,
        hidden_dims: Sequence[int] = (512, 256),
        position_scale_m: float = 10.0,
        width_mult: float = 1.0,
        temperature_m: float = 1.0,
        classification_weight: float = 1.0,
    ) -> None:
        super().__init__()
        if num_modes < 1:
            raise ValueError(f"num_modes must be >= 1, got {num_modes}")
        layers: list[nn.Module] = []
        c = in_channels
        for h in hidden_dims:
            layers += [nn.Linear(c, scaled(h, width_mult)), nn.ReLU(inplace=True)]
            c = scaled(h, width_mult)
        self.mlp = nn.Sequential(*layers)
        self.endpoints = nn.Linear(c, num_modes * 2)
        self.logits = nn.Linear(c, num_modes)
        self.num_modes = num_modes
        self.position_scale_m = position_scale_m
        self.temperature_m = temperature_m
        self.classification_weight = classification_weight

    def forward(self, context: torch.Tensor) -> HeadOutput:
        """(B, C, S, S) -> HeadOutput with endpoints (B, K, 2) metres and mode_logits (B, K)."""
        h = self.mlp(context.mean(dim=(2, 3)))
        endpoints = self.endpoints(h).view(-1, self.num_modes, 2) * self.position_scale_m
        return HeadOutput(endpoints=endpoints, mode_logits=self.logits(h))

    def loss(self, out: HeadOutput, batch: Batch, grid: Grid | None) -> Losses:
        """Winner-takes-all L1 + the classification of the modes (known endpoints only)."""
        assert out.endpoints is not None and out.mode_logits is not None
        wta, cls = regression_losses(
            out.endpoints, out.mode_logits, batch.future[:, -1], batch.labelled,
            self.temperature_m,
        )  # fmt: skip
        return wta + self.classification_weight * cls, {"wta_l1": wta, "classification": cls}

    def forecasts(self, out: HeadOutput, grid: Grid | None, query: ForecastQuery) -> Forecasts:
        """Its K modes with their probabilities (label ``regression``; metrics keep the top k)."""
        assert out.endpoints is not None
        ends, prob = out.endpoints.float(), out.mode_probabilities
        return Forecasts({"regression": LabelForecast(ends, prob, ends, prob)})

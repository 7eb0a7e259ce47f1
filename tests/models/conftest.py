"""Tiny model builders and inputs shared by the model tests."""

from __future__ import annotations

from collections.abc import Callable
from functools import partial

import pytest
import torch

from home_lab.models.backbone import PaperCNN, ResidualCoordNet
from home_lab.models.heads import HeatmapHead, RegressionHead, ScalarBottleneckHead
from home_lab.models.home import HomeModel

TINY_SIZE = 32  # 3 pools -> 4 x 4 -> range 2 -> 8 x 8 -> 3 ups -> 64 px output
TINY_CHANNELS = 5


def build_tiny_model(backbone: str = "paper_cnn", head: str = "heatmap", **kw: object) -> HomeModel:
    """A HomeModel at test sizes (same code as the paper preset)."""
    backbones: dict[str, Callable[..., torch.nn.Module]] = {
        "paper_cnn": partial(PaperCNN, channels=(8, 8, 16), convs_per_stage=(1, 1, 1)),
        "resnet": partial(
            ResidualCoordNet, channels=(8, 8, 16), blocks_per_stage=(1, 1, 1), stem_channels=8
        ),
    }
    heads = {
        "heatmap": partial(HeatmapHead, decoder_channels=(16, 8, 8)),
        "scalar_bottleneck": partial(
            ScalarBottleneckHead, bottleneck_channels=4, decoder_channels=(16, 8, 8)
        ),
        "regression": partial(RegressionHead, num_modes=3, hidden_dims=(16,)),
    }
    args: dict = dict(
        in_channels=TINY_CHANNELS, input_size=TINY_SIZE, range_channels=16,
        history_conv_channels=8, history_dim=8, attention_dim=8,
    )  # fmt: skip
    args.update(kw)
    return HomeModel(backbones[backbone], heads[head], **args)  # type: ignore[arg-type]


def make_tiny_inputs(
    batch: int = 3, agents: int = 4, steps: int = 6, seed: int = 0
) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
    """Random raster (uint8), history (B, A, T_h, 4) and an agent mask with 0..A-1 neighbours."""
    g = torch.Generator().manual_seed(seed)
    raster = torch.randint(0, 256, (batch, TINY_CHANNELS, TINY_SIZE, TINY_SIZE), generator=g)
    history = torch.randn(batch, agents, steps, 4, generator=g) * 5.0
    history[..., 2] = (torch.rand(batch, agents, steps, generator=g) < 0.2).float()
    history[..., 3] = torch.linspace(-(steps - 1) * 0.1, 0.0, steps)
    mask = torch.zeros(batch, agents, dtype=torch.bool)
    for b in range(batch):
        mask[b, : 1 + (b % agents)] = True  # sample 0 has no neighbour at all
    return raster.to(torch.uint8), history, mask


@pytest.fixture(autouse=True)
def _seed() -> None:
    torch.manual_seed(0)


@pytest.fixture
def tiny_model() -> Callable[..., HomeModel]:
    """``tiny_model(backbone, head, **HomeModel kwargs)`` builder."""
    return build_tiny_model


@pytest.fixture
def tiny_inputs() -> Callable[..., tuple[torch.Tensor, torch.Tensor, torch.Tensor]]:
    """``tiny_inputs(batch, agents, steps, seed)`` -> raster, history, agent_mask."""
    return make_tiny_inputs

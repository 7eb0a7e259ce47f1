"""Agent history encoders: CoordConv1d + BatchNorm + ReLU, then a GRU.

The paper uses a custom "UGRU" (a Kaggle competition's GRU variant); HOME-lab uses PyTorch's
standard ``nn.GRU`` (documented substitute). Each agent's (T_h, 4) input (x, y, padding flag,
time) goes through a 1D conv over time, then the GRU; the last hidden state is the agent's
feature. The target has its own weights; all neighbours share one encoder.

Padded agents (``agent_mask`` False) are never run through an encoder: they are removed before
the encoder and their features are zeros, so they do not touch BatchNorm statistics either.
"""

from __future__ import annotations

import torch
from torch import nn

from home_lab.models.layers import CoordConv1d

HISTORY_FEATURES = 4  # x, y, padding flag, time


class HistoryEncoder(nn.Module):
    """One agent encoder: CoordConv1d(k=3) + BatchNorm1d + ReLU, then a GRU.

    Args:
        conv_channels: channels of the 1D conv.
        hidden_dim: GRU hidden size D (the agent feature size).
        num_layers: GRU layers.
        coord: CoordConv1d (paper) or a plain Conv1d.
        position_scale_m: x and y are divided by this before the conv (metres).
    """

    def __init__(
        self,
        conv_channels: int = 64,
        hidden_dim: int = 128,
        num_layers: int = 1,
        coord: bool = True,
        position_scale_m: float = 10.0,
    ) -> None:
        super().__init__()
        if position_scale_m <= 0:
            raise ValueError(f"position_scale_m must be positive, got {position_scale_m}")
        self.position_scale_m = position_scale_m
        self.conv = CoordConv1d(HISTORY_FEATURES, conv_channels, 3, 1, bias=False, coord=coord)
        self.bn = nn.BatchNorm1d(conv_channels)
        self.gru = nn.GRU(conv_channels, hidden_dim, num_layers=num_layers, batch_first=True)
        self.hidden_dim = hidden_dim

    def forward(self, history: torch.Tensor) -> torch.Tensor:
        """(N, T_h, 4) histories -> (N, D) features (last GRU hidden state)."""
        scale = history.new_tensor([self.position_scale_m, self.position_scale_m, 1.0, 1.0])
        x = (history / scale).transpose(1, 2)  # (N, 4, T_h)
        x = torch.relu(self.bn(self.conv(x))).transpose(1, 2)  # (N, T_h, C)
        _, h_n = self.gru(x)  # (layers, N, D)
        return h_n[-1]


class AgentEncoder(nn.Module):
    """Target encoder + shared neighbour encoder over a padded agent set.

    Args:
        conv_channels: channels of the 1D convs.
        hidden_dim: feature size D of each agent.
        num_layers: GRU layers.
        coord: CoordConv1d or plain Conv1d.
        position_scale_m: normalisation of x and y, metres.
    """

    def __init__(
        self,
        conv_channels: int = 64,
        hidden_dim: int = 128,
        num_layers: int = 1,
        coord: bool = True,
        position_scale_m: float = 10.0,
    ) -> None:
        super().__init__()
        self.target = HistoryEncoder(conv_channels, hidden_dim, num_layers, coord, position_scale_m)
        self.neighbour = HistoryEncoder(
            conv_channels, hidden_dim, num_layers, coord, position_scale_m
        )
        self.hidden_dim = hidden_dim

    def forward(
        self, history: torch.Tensor, agent_mask: torch.Tensor
    ) -> tuple[torch.Tensor, torch.Tensor]:
        """Encode the target and its neighbours.

        Args:
            history: (B, A, T_h, 4) per agent: x, y (m), padding flag, time (s); agent 0 = target.
            agent_mask: (B, A) bool, True for real agents.

        Returns:
            target: (B, D) target feature.
            neighbours: (B, A - 1, D) neighbour features, zeros for padded agents.
        """
        B, A, T, F = history.shape
        target = self.target(history[:, 0])
        nb_mask = agent_mask[:, 1:].reshape(-1)  # (B * (A - 1),)
        flat = history[:, 1:].reshape(-1, T, F)
        feats = target.new_zeros(B * (A - 1), self.hidden_dim)
        idx = nb_mask.nonzero().squeeze(1)
        if idx.numel() > 0:
            enc = self.neighbour(flat.index_select(0, idx))
            feats = feats.index_copy(0, idx, enc.to(feats.dtype))
        elif self.training:
            # No neighbour in the whole batch. Run the shared encoder anyway, on the targets'
            # histories, and discard its output: every DDP process then makes the same
            # (Sync)BatchNorm calls and every parameter gets a (zero) gradient.
            dummy = self.neighbour(history[:, 0])
            feats = feats + 0.0 * dummy.sum().to(feats)
        return target, feats.view(B, A - 1, self.hidden_dim)

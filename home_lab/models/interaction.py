"""Target-to-neighbours attention (the paper's inter-agent interaction module)."""

from __future__ import annotations

import math

import torch
from torch import nn

from home_lab.models.layers import zero_touch


class TargetAttention(nn.Module):
    """Scaled dot-product attention from the target (query) to its neighbours (keys, values).

    The context vector is added to the target feature (residual) and the sum layer-normalised:
    ``out = LayerNorm(target + W_o softmax(q k^T / sqrt(d)) v)``. Padded neighbours get zero
    attention weight; a sample without any real neighbour gets no context at all
    (``out = LayerNorm(target)`` exactly).

    Args:
        dim: feature size D of the target and neighbour features.
        attention_dim: size of queries, keys and values (all heads together).
        num_heads: attention heads (the paper uses one).
    """

    def __init__(self, dim: int = 128, attention_dim: int = 128, num_heads: int = 1) -> None:
        super().__init__()
        if attention_dim % num_heads:
            raise ValueError(
                f"attention_dim ({attention_dim}) must be divisible by num_heads ({num_heads})"
            )
        self.num_heads = num_heads
        self.query = nn.Linear(dim, attention_dim)
        self.key = nn.Linear(dim, attention_dim)
        self.value = nn.Linear(dim, attention_dim)
        self.out = nn.Linear(attention_dim, dim)
        self.norm = nn.LayerNorm(dim)

    def attention_weights(
        self, target: torch.Tensor, neighbours: torch.Tensor, mask: torch.Tensor
    ) -> torch.Tensor:
        """(B, D), (B, N, D), (B, N) bool -> weights (B, heads, N), zero where masked."""
        B, N, _ = neighbours.shape
        h = self.num_heads
        q = self.query(target).view(B, h, 1, -1)  # (B, h, 1, d)
        k = self.key(neighbours).view(B, N, h, -1).transpose(1, 2)  # (B, h, N, d)
        scores = (q @ k.transpose(-1, -2)).squeeze(2) / math.sqrt(q.shape[-1])  # (B, h, N)
        m = mask[:, None, :]
        scores = scores.masked_fill(~m, torch.finfo(scores.dtype).min)
        # all-masked rows give uniform weights; zeroing them keeps every value finite
        return torch.softmax(scores, dim=-1) * m.to(scores.dtype)

    def forward(
        self, target: torch.Tensor, neighbours: torch.Tensor, mask: torch.Tensor
    ) -> torch.Tensor:
        """Attend from the target to its real neighbours.

        Args:
            target: (B, D) target features.
            neighbours: (B, N, D) neighbour features (N may be 0).
            mask: (B, N) bool, True for real neighbours.

        Returns:
            (B, D) trajectory encoding E_trajectory.
        """
        B, N, _ = neighbours.shape
        if N == 0:
            return self.norm(target + zero_touch(self).to(target))
        w = self.attention_weights(target, neighbours, mask)  # (B, h, N)
        v = self.value(neighbours).view(B, N, self.num_heads, -1).transpose(1, 2)  # (B, h, N, d)
        context = (w.unsqueeze(2) @ v).squeeze(2).reshape(B, -1)  # (B, attention_dim)
        has_any = mask.any(dim=1, keepdim=True).to(target.dtype)  # (B, 1)
        return self.norm(target + self.out(context) * has_any)

"""Dataset over a preprocessed cache split, augmentation and batch collation."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import torch
from torch.utils.data import Dataset

from home_lab.data.cache import ShardReader
from home_lab.data.errors import DataError
from home_lab.raster.agents import agent_mask, history_tensor
from home_lab.raster.rasterizer import Rasterizer
from home_lab.types import AgentSample, Batch


@dataclass(frozen=True)
class Augmentation:
    """The paper's training augmentation (channel dropout lives in the rasterizer).

    Attributes:
        rotation_p: probability of rotating a sample's frame.
        max_rotation_rad: the angle is drawn from U(-max, max).
    """

    rotation_p: float = 0.5
    max_rotation_rad: float = float(np.pi / 4)


class CachedSampleDataset(Dataset[dict[str, Any]]):
    """Items of a cache split: rasterised scene, agent history tensor and target future.

    Only the shard footers are held in memory (a few bytes a sample); records are read from
    disk on demand, so memory stays flat in the dataset size and the dataset can be used by
    several DataLoader workers (each reopens the shard files).

    Args:
        cache_dir: a split folder written by :func:`home_lab.data.preprocess.preprocess_split`.
        rasterizer: draws the (C, H, W) uint8 input.
        max_agents: A, rows of the history tensor (target first).
        num_future: T_f of the future tensor (the sample's future is cut or zero-padded).
        augmentation: train-time augmentation, None for evaluation (never augmented).
        seed: with ``augmentation``, the draws of item ``(tag, index)`` come from
            ``(seed, tag, index)`` (see :mod:`home_lab.data.sampler`).
    """

    def __init__(
        self,
        cache_dir: str | Path,
        rasterizer: Rasterizer,
        max_agents: int = 32,
        num_future: int = 30,
        augmentation: Augmentation | None = None,
        seed: int = 0,
    ) -> None:
        if seed < 0:
            raise ValueError(f"seed: expected >= 0, got {seed}")
        self.cache_dir = Path(cache_dir)
        paths = sorted(self.cache_dir.glob("shard_*.bin"))
        if not paths:
            raise DataError(
                self.cache_dir, "", "no cache shards: run home_lab.preprocess first", "empty_cache"
            )
        self.shards = [ShardReader(p) for p in paths]
        sizes = np.array([len(s) for s in self.shards], np.int64)
        self._shard_of = np.repeat(np.arange(len(self.shards), dtype=np.int32), sizes)
        self._local = (np.arange(sizes.sum()) - np.repeat(np.cumsum(sizes) - sizes, sizes)).astype(
            np.int32
        )
        self.rasterizer = rasterizer
        self.max_agents = max_agents
        self.num_future = num_future
        self.augmentation = augmentation
        self.seed = seed

    def __len__(self) -> int:
        return len(self._shard_of)

    def sample(self, index: int) -> AgentSample:
        """The decoded (un-augmented) sample at ``index``."""
        return self.shards[self._shard_of[index]].get(int(self._local[index]))

    def __getitem__(self, key: int | tuple[int, int]) -> dict[str, Any]:
        """Model inputs of one sample (see :meth:`item`), augmented if the dataset augments.

        Args:
            key: ``(tag, index)`` as :class:`~home_lab.data.sampler.EpochSampler` yields
                (the tag: the epoch, or the pass over a repeated subset), or an index alone
                (tag 0). The augmentation's draws (rotation, then the rasterizer's channel
                dropout) come from ``(seed, tag, index)`` only.
        """
        tag, index = key if isinstance(key, tuple) else (0, key)
        sample = self.sample(index)
        rng = None
        if self.augmentation is not None:
            rng = np.random.default_rng([self.seed, int(tag), int(index)])
            aug = self.augmentation
            if rng.random() < aug.rotation_p:
                sample = sample.rotated(
                    float(rng.uniform(-aug.max_rotation_rad, aug.max_rotation_rad))
                )
        return self.item(sample, rng)

    def item(self, sample: AgentSample, rng: np.random.Generator | None = None) -> dict[str, Any]:
        """Model inputs of one sample (numpy), as :func:`collate` stacks them."""
        t_f = self.num_future
        future = np.zeros((t_f, 2), np.float32)
        future_valid = np.zeros(t_f, bool)
        if sample.future is not None and sample.future_valid is not None:
            n = min(t_f, len(sample.future))
            future[:n] = sample.future[:n]
            future_valid[:n] = sample.future_valid[:n]
        return {
            "raster": self.rasterizer(sample, rng),
            "history": history_tensor(sample, self.max_agents),
            "agent_mask": agent_mask(sample, self.max_agents),
            "future": future,
            "future_valid": future_valid,
            "has_future": bool(future_valid.any()),
            "origin": sample.origin,
            "heading": sample.heading,
            "seq_id": sample.seq_id,
            "city": sample.city,
        }


def collate(items: list[dict[str, Any]]) -> Batch:
    """Stack dataset items into a :class:`Batch`."""

    def stack(key: str, dtype: torch.dtype | None = None) -> torch.Tensor:
        t = torch.from_numpy(np.stack([it[key] for it in items]))
        return t if dtype is None else t.to(dtype)

    return Batch(
        raster=stack("raster"),
        history=stack("history"),
        agent_mask=stack("agent_mask"),
        future=stack("future"),
        future_valid=stack("future_valid"),
        has_future=torch.tensor([it["has_future"] for it in items]),
        origin=stack("origin", torch.float64),
        heading=torch.tensor([it["heading"] for it in items], dtype=torch.float64),
        seq_id=[it["seq_id"] for it in items],
        city=[it["city"] for it in items],
    )

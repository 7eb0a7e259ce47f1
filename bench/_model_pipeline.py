"""Helper of ``bench_model --pipeline``: the CPU preset trained from the real data layer."""

from __future__ import annotations

import shutil
import tempfile
import time
from functools import partial
from pathlib import Path

import torch
from torch.utils.data import DataLoader

from home_lab.data.dataset import Augmentation, CachedSampleDataset, collate
from home_lab.data.preprocess import SampleOptions, preprocess_split
from home_lab.data.sources import SynthSource
from home_lab.models.backbone import PaperCNN
from home_lab.models.heads import HeatmapHead
from home_lab.models.home import HomeModel
from home_lab.raster.rasterizer import Rasterizer
from home_lab.types import Batch


class PipelineBench:
    """A small synthetic world, its cache, the CPU rasterizer and the CPU-preset model.

    Args:
        batch: samples per step.
        steps: timed steps per case (after one warm-up step).
    """

    def __init__(self, batch: int, steps: int) -> None:
        self.batch, self.steps = batch, steps
        self.tmp = Path(tempfile.mkdtemp(prefix="bench_model_"))
        n = batch * (steps + 1)
        src = SynthSource(self.tmp / "synth", n_train=n, n_val=2, n_test=0, oracle_rollouts=0)
        opts = SampleOptions(max_agents=32)
        cache = preprocess_split(src, "train", self.tmp / "cache", opts, workers=2).cache_dir
        raster = Rasterizer(size_px=112, resolution_m=1.0, num_history=10, history_stride=2)
        self.dataset = CachedSampleDataset(cache, raster, 32, 30, Augmentation())
        torch.manual_seed(0)
        self.model = HomeModel(
            partial(PaperCNN, width_mult=0.25),
            partial(HeatmapHead, width_mult=0.25),
            in_channels=raster.num_channels,
            input_size=112,
            range_layers=1,
            width_mult=0.25,
            resolution_m=1.0,
        ).train()
        self.opt = torch.optim.Adam(self.model.parameters(), lr=1e-3)

    def close(self) -> None:
        """Delete the generated world and its cache."""
        shutil.rmtree(self.tmp, ignore_errors=True)

    def step(self, b: Batch) -> None:
        loss, _ = self.model.loss(b)
        self.opt.zero_grad(set_to_none=True)
        loss.backward()
        self.opt.step()

    def _loader(self, workers: int) -> DataLoader:
        return DataLoader(
            self.dataset, self.batch, shuffle=True, drop_last=True, num_workers=workers,
            collate_fn=collate,
        )  # fmt: skip

    def prebuilt(self) -> float:
        """Seconds per step on batches loaded beforehand."""
        batches = list(self._loader(0))
        self.step(batches[0])
        t0 = time.perf_counter()
        for b in batches[1 : self.steps + 1]:
            self.step(b)
        return (time.perf_counter() - t0) / self.steps

    def data_only(self, workers: int) -> float:
        """Seconds per batch of the DataLoader alone (read, augment, rasterise, collate)."""
        it = iter(self._loader(workers))
        next(it)
        t0 = time.perf_counter()
        for _ in range(self.steps):
            next(it)
        return (time.perf_counter() - t0) / self.steps

    def loader(self, workers: int) -> float:
        """Seconds per step when every batch comes through the DataLoader."""
        it = iter(self._loader(workers))
        self.step(next(it))  # warm-up (and worker start-up)
        t0 = time.perf_counter()
        for _ in range(self.steps):
            self.step(next(it))
        return (time.perf_counter() - t0) / self.steps

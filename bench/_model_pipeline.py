"""Helper of ``bench_model --pipeline`` and ``bench.gpu``: a preset trained from the data layer.

A small synthetic world is generated and preprocessed on the spot; its cache is rasterised by
the preset's rasterizer (``conf/raster/<preset>.yaml``) in DataLoader workers and the batches
feed the preset's train step (focal loss, Adam), on the CPU or on a GPU (bf16 autocast and
channels-last optional, host batches pinned by the loader's pin-memory thread).
"""

from __future__ import annotations

import dataclasses
import shutil
import tempfile
import time
from pathlib import Path

import torch
from hydra.utils import instantiate
from omegaconf import OmegaConf
from torch.utils.data import DataLoader

from bench.bench_model import PRESETS, build_home
from home_lab.data.datamodule import single_threaded_worker
from home_lab.data.dataset import Augmentation, CachedSampleDataset, collate
from home_lab.data.preprocess import SampleOptions, preprocess_split
from home_lab.data.sources import SynthSource
from home_lab.raster.rasterizer import Rasterizer
from home_lab.types import Batch

CONF = Path(__file__).parents[1] / "conf"


def preset_rasterizer(preset: str) -> Rasterizer:
    """The rasterizer of a :data:`~bench.bench_model.PRESETS` name (``conf/raster/<preset>``)."""
    raster = instantiate(OmegaConf.load(CONF / "raster" / f"{preset}.yaml"))
    assert isinstance(raster, Rasterizer)
    return raster


class PipelineBench:
    """A small synthetic world, its cache, the preset's rasterizer, model and train step.

    Args:
        batch: samples per step.
        steps: timed steps per case (after one warm-up step).
        preset: a :data:`~bench.bench_model.PRESETS` name (``cpu`` or ``paper``).
        device: where the model trains.
        bf16: bf16 autocast (as ``precision=bf16-mixed``).
        channels_last: the network and its input rasters in channels-last memory format.
        pin_memory: the loaders pin their batches (a pin-memory thread, as on a GPU trainer).
        prep_workers: processes generating and preprocessing the world.
    """

    def __init__(
        self,
        batch: int,
        steps: int,
        preset: str = "cpu",
        device: str = "cpu",
        bf16: bool = False,
        channels_last: bool = False,
        pin_memory: bool = False,
        prep_workers: int = 2,
    ) -> None:
        self.batch, self.steps = batch, steps
        self.device = torch.device(device)
        self.bf16, self.pin_memory = bf16, pin_memory
        self.fmt = torch.channels_last if channels_last else torch.contiguous_format
        self.tmp = Path(tempfile.mkdtemp(prefix="bench_model_"))
        n = batch * (steps + 1)
        src = SynthSource(
            self.tmp / "synth", n_train=n, n_val=2, n_test=0, oracle_rollouts=0,
            workers=prep_workers,
        )  # fmt: skip
        opts = SampleOptions(max_agents=32)
        cache = preprocess_split(
            src, "train", self.tmp / "cache", opts, workers=prep_workers
        ).cache_dir
        raster = preset_rasterizer(preset)
        if raster.num_channels != PRESETS[preset][0]:
            raise ValueError(f"conf/raster/{preset}.yaml has {raster.num_channels} channels, "
                             f"bench_model.PRESETS[{preset!r}] {PRESETS[preset][0]}")  # fmt: skip
        self.dataset = CachedSampleDataset(cache, raster, 32, 30, Augmentation())
        torch.manual_seed(0)
        self.model = build_home(preset).to(self.device).train()
        self.model.to(memory_format=self.fmt)  # type: ignore[call-overload]
        self.opt = torch.optim.Adam(self.model.parameters(), lr=1e-3)
        self._prebuilt: list[Batch] | None = None

    def close(self) -> None:
        """Delete the generated world and its cache."""
        shutil.rmtree(self.tmp, ignore_errors=True)

    def _sync(self) -> None:
        if self.device.type == "cuda":
            torch.cuda.synchronize(self.device)

    def step(self, b: Batch) -> None:
        """One train step on ``b`` (moved to the device first if it is not there)."""
        b = b.to_device(self.device)
        b = dataclasses.replace(b, raster=b.raster.contiguous(memory_format=self.fmt))
        with torch.autocast(self.device.type, dtype=torch.bfloat16, enabled=self.bf16):
            loss, _ = self.model.loss(b)
        self.opt.zero_grad(set_to_none=True)
        loss.backward()
        self.opt.step()

    def _loader(self, workers: int) -> DataLoader:
        return DataLoader(
            self.dataset, self.batch, shuffle=True, drop_last=True, num_workers=workers,
            collate_fn=collate, pin_memory=self.pin_memory,
            worker_init_fn=single_threaded_worker if workers > 0 else None,
        )  # fmt: skip

    def prebuilt(self) -> float:
        """Seconds per step on batches loaded (and moved to the device) beforehand."""
        if self._prebuilt is None:
            self._prebuilt = [b.to_device(self.device) for b in self._loader(0)]
        batches = self._prebuilt
        self.step(batches[0])
        self._sync()
        t0 = time.perf_counter()
        for b in batches[1 : self.steps + 1]:
            self.step(b)
        self._sync()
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
        self._sync()
        t0 = time.perf_counter()
        for _ in range(self.steps):
            self.step(next(it))
        self._sync()
        return (time.perf_counter() - t0) / self.steps

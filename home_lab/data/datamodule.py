"""LightningDataModule: preprocess once (rank 0), then serve cached samples."""

from __future__ import annotations

import os
import warnings
from pathlib import Path

import cv2
import lightning as L
import torch
from torch.utils.data import DataLoader

from home_lab.data.dataset import Augmentation, CachedSampleDataset, collate
from home_lab.data.preprocess import OnError, SampleOptions, cache_dir_for, preprocess_split
from home_lab.data.sampler import EpochSampler
from home_lab.data.sources import SequenceSource
from home_lab.processes import die_with_parent, mp_context
from home_lab.raster.rasterizer import Rasterizer
from home_lab.types import STEP_S


def single_threaded_worker(worker_id: int) -> None:
    """One OpenCV / torch thread per DataLoader worker: workers are the parallelism; the
    worker dies with the training process (a kill -9 of it leaves no worker behind)."""
    cv2.setNumThreads(1)
    torch.set_num_threads(1)
    die_with_parent(os.getppid())


class HomeDataModule(L.LightningDataModule):
    """Train / val / test loaders over the preprocessed cache of a source.

    Args:
        source: the sequences (Argoverse 1, Argoverse 2, synthetic world).
        cache_root: cache folder; each split lives in a hashed subfolder.
        rasterizer: draws the model input.
        sample_options: how scenes are cut into samples.
        batch_size: samples per batch (per process under DDP).
        num_workers: DataLoader worker processes.
        max_agents: A rows of the history tensor.
        num_future: T_f.
        augmentation: train-time augmentation (None disables it); drawn afresh every epoch
            from ``(seed, epoch, index)`` (:mod:`home_lab.data.sampler`), never in val / test.
        preprocess_workers: processes for preprocessing a missing cache.
        on_error: what preprocessing does with a bad sequence (``raise`` / ``skip``).
        train_split / val_split / test_split: split names of the source.
        name: the data set's name (``synth``, ``argoverse1``, ``argoverse2``: the config choice).
        root: the data set's folder (what the config's ``data.root`` names).
        num_history: T_h observed steps of the data set (the configs interpolate it into the
            networks that must agree with it).
        seed: seeds the training order and augmentation; None: Lightning's global seed
            (``PL_GLOBAL_SEED``, set by ``L.seed_everything``; 0 without one), like the
            ``DistributedSampler`` Lightning makes. Under DDP every rank must get the same one.
        max_train_samples: train on the first N samples of the training cache only (the
            data-scaling sweep); the epoch sampler permutes those N every epoch, so the subset
            does not depend on the seed, the epoch or the workers. None: every sample.
        fill_epoch: with ``max_train_samples``, an epoch still draws as many samples as the
            whole training split, passing over the N again and again (each pass a fresh order
            and augmentation), so a run on a subset trains the same steps under the same
            schedule as a run on the whole split; False: an epoch is one pass over the N.
        raster_history_s: seconds of history the raster draws (the configs derive the
            raster's drawn steps from it and its stride; ``${drawn_steps:...}``); checked
            against the rasterizer and ``num_history`` here.
        output_range_m: half-width in metres the heatmap must cover for this data set's
            horizon (the model config reads it; kept here as a property of the data set).
    """

    def __init__(
        self,
        source: SequenceSource,
        cache_root: str | Path,
        rasterizer: Rasterizer,
        sample_options: SampleOptions | None = None,
        batch_size: int = 32,
        num_workers: int = 0,
        max_agents: int = 32,
        num_future: int = 30,
        augmentation: Augmentation | None = None,
        preprocess_workers: int = 1,
        shard_size: int = 1000,
        on_error: OnError = "skip",
        train_split: str = "train",
        val_split: str = "val",
        test_split: str = "test",
        name: str = "data",
        root: str | Path | None = None,
        num_history: int = 20,
        seed: int | None = None,
        max_train_samples: int | None = None,
        fill_epoch: bool = False,
        raster_history_s: float | None = None,
        output_range_m: float | None = None,
    ) -> None:
        super().__init__()
        drawn = rasterizer.layout.num_history * rasterizer.history_stride
        if drawn > num_history:
            raise ValueError(
                f"data {name}: the rasterizer draws {rasterizer.layout.num_history} steps every "
                f"{rasterizer.history_stride} ({drawn} steps), but the data set observes "
                f"num_history = {num_history}"
            )
        if raster_history_s is not None and abs(drawn * STEP_S - raster_history_s) > 1e-6:
            raise ValueError(
                f"data {name}: raster_history_s = {raster_history_s} s, but the rasterizer "
                f"draws {drawn} steps of {STEP_S} s ({drawn * STEP_S:g} s)"
            )
        self.raster_history_s = raster_history_s
        self.output_range_m = output_range_m
        self.name = name
        self.root = None if root is None else Path(root)
        self.num_history = num_history
        self.source = source
        self.cache_root = Path(cache_root)
        self.rasterizer = rasterizer
        self.sample_options = sample_options or SampleOptions(max_agents=max_agents)
        self.batch_size = batch_size
        self.num_workers = num_workers
        self.max_agents = max_agents
        self.num_future = num_future
        self.augmentation = augmentation
        self.preprocess_workers = preprocess_workers
        self.shard_size = shard_size
        self.on_error: OnError = on_error
        self.splits = {"train": train_split, "val": val_split, "test": test_split}
        self.seed = seed
        if max_train_samples is not None and max_train_samples < 1:
            raise ValueError(f"max_train_samples: expected >= 1 or None, got {max_train_samples}")
        self.max_train_samples = max_train_samples
        self.fill_epoch = fill_epoch
        self._resume_at: tuple[int, int, int] | None = None

    def split_dir(self, split: str) -> Path:
        return cache_dir_for(self.cache_root, self.splits[split], self.source, self.sample_options)

    def prepare_split(self, split: str) -> Path:
        """Bring ``split``'s cache up to date with its source; returns the cache dir.

        Runs every time: the cache must match its source, not merely exist. Shards whose
        inputs are unchanged are reused after reading their footers (each record's checksum
        is checked as training reads it), so an up-to-date cache costs a stat per file.
        """
        preprocess_split(
            self.source,
            self.splits[split],
            self.cache_root,
            self.sample_options,
            shard_size=self.shard_size,
            workers=self.preprocess_workers,
            on_error=self.on_error,
            verify=False,
        )
        return self.split_dir(split)

    def prepare_data(self) -> None:
        for split in ("train", "val"):
            self.prepare_split(split)

    def resolved_seed(self) -> int:
        """The seed of the training order and augmentation (see ``seed``)."""
        return self.seed if self.seed is not None else int(os.environ.get("PL_GLOBAL_SEED", 0))

    def dataset(self, split: str, augment: bool = False) -> CachedSampleDataset:
        return CachedSampleDataset(
            self.split_dir(split),
            self.rasterizer,
            max_agents=self.max_agents,
            num_future=self.num_future,
            augmentation=self.augmentation if augment else None,
            seed=self.resolved_seed() if augment else 0,
        )

    def num_train_samples(self, split_size: int) -> int:
        """How many samples of a training split of ``split_size`` an epoch draws: the first
        ``max_train_samples`` (an error if the split is smaller), else all of them."""
        n = self.max_train_samples
        if n is None:
            return split_size
        if n > split_size:
            raise ValueError(
                f"max_train_samples: {n} is more than the {split_size} samples of the training "
                f"split {self.splits['train']!r} ({self.split_dir('train')})"
            )
        return n

    def loader(self, split: str, train: bool = False, pin_memory: bool | None = None) -> DataLoader:
        """Train: a fresh order and augmentation each epoch (:class:`EpochSampler`, whose
        ``set_epoch`` Lightning calls) over the first :meth:`num_train_samples` indices (with
        ``fill_epoch``, as many draws of them as the split holds);
        val / test: in order, never augmented. ``pin_memory``: page-locked batches for fast
        copies to a GPU; None: where the trainer this module is attached to trains on CUDA."""
        if pin_memory is None:
            trainer = getattr(self, "trainer", None)
            pin_memory = trainer is not None and trainer.strategy.root_device.type == "cuda"
        ds = self.dataset(split, augment=train)
        n = self.num_train_samples(len(ds)) if train else len(ds)
        return DataLoader(
            ds,
            batch_size=self.batch_size,
            sampler=EpochSampler(n, self.resolved_seed(), length=len(ds) if self.fill_epoch else n)
            if train
            else None,
            drop_last=train,
            num_workers=self.num_workers,
            collate_fn=collate,
            persistent_workers=self.num_workers > 0,
            worker_init_fn=single_threaded_worker,
            multiprocessing_context=mp_context() if self.num_workers > 0 else None,
            pin_memory=pin_memory,
        )

    def train_dataloader(self) -> DataLoader:
        loader = self.loader("train", train=True)
        if self._resume_at is not None:  # a checkpoint from mid-epoch: go on where it stopped
            epoch, batches, world = self._resume_at
            sampler = loader.sampler
            assert isinstance(sampler, EpochSampler)
            # Lightning makes its first iterator before it sets the epoch, and resuming
            # mid-epoch it trains on that one: it must already hold the resumed epoch's order
            sampler.set_epoch(epoch)
            sampler.resume(epoch, min(batches * self.batch_size * world, len(sampler)))
            self._resume_at = None
        return loader

    def state_dict(self) -> dict[str, int]:
        """What a checkpoint keeps of the data: where in its epoch training is (Lightning
        calls this when it saves one)."""
        trainer = getattr(self, "trainer", None)
        if trainer is None:
            return {}
        done = trainer.fit_loop.epoch_loop.batch_progress.current.processed
        if not 0 < done < trainer.num_training_batches:
            return {}  # at an epoch's end (or before its start) the next epoch is whole
        return {"epoch": trainer.current_epoch, "batches_done": done,
                "world_size": trainer.world_size}  # fmt: skip

    def load_state_dict(self, state: dict[str, int]) -> None:
        """Lightning calls this when it resumes from a checkpoint, before the loaders exist."""
        if "batches_done" in state:
            self._resume_at = (state["epoch"], state["batches_done"], state["world_size"])
            # Lightning warns that a plain DataLoader cannot resume mid-epoch: this one does
            warnings.filterwarnings("ignore", message="You're resuming from a checkpoint that "
                                    "ended before the epoch ended")  # fmt: skip

    def val_dataloader(self) -> DataLoader:
        return self.loader("val")

    def test_dataloader(self) -> DataLoader:
        return self.loader("test")

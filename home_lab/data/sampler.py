"""Training order: a fresh, reproducible permutation each epoch, each index tagged with it.

The augmentation of a sample (rotation, channel dropout) must change from epoch to epoch and
depend on nothing but the seed: not on which DataLoader worker loads it, nor on whether the
workers persist. :class:`EpochSampler` yields ``(tag, index)`` pairs, the tag being the epoch
(or, over a subset repeated to fill an epoch, the pass); the training dataset
(:class:`~home_lab.data.dataset.CachedSampleDataset`) seeds each draw from
``(seed, tag, index)``. Lightning calls :meth:`EpochSampler.set_epoch` before every epoch
(also after resuming from a checkpoint); the pairs travel to the workers through the
DataLoader's index queue, so persistent workers see every epoch's tags.

Under DDP with ``use_distributed_sampler=True`` (Lightning's default) Lightning wraps this
sampler in its ``DistributedSamplerWrapper``, which forwards ``set_epoch`` and gives each rank
a disjoint share of the pairs; every rank must then use the same ``seed`` (the datamodule's
default, Lightning's ``PL_GLOBAL_SEED``, is the same on every rank).

A run resumed from a checkpoint written mid-epoch (``preset.checkpoint_every_n_steps``) goes
on where it stopped: the datamodule saves how many batches of the epoch were done, and
:meth:`EpochSampler.resume` leaves out the samples they held (Lightning would otherwise
start the epoch's order again, training twice on its first batches and never on its last).
"""

from __future__ import annotations

from collections.abc import Iterator

import numpy as np
from torch.utils.data import Sampler


class EpochSampler(Sampler[tuple[int, int]]):
    """``(tag, index)`` pairs, ``length`` of them an epoch, in an order fixed by (seed, epoch).

    An epoch is one pass over the N indices (the tag is the epoch), or, when ``length`` is
    more than N, ``ceil(length / N)`` passes cut to ``length`` pairs (a subset of the data
    trained for as many steps as the whole set: the data-scaling sweep). Each pass is its own
    permutation and has its own tag, ``epoch * passes + pass``, so no sample is drawn twice
    with the same augmentation.

    Args:
        num_samples: N, the dataset's length.
        seed: seeds the order (and, through the tags, the augmentation draws).
        shuffle: a permutation drawn from ``(seed, tag)``; False: 0 .. N - 1.
        length: pairs an epoch yields (None: N).

    >>> s = EpochSampler(4, seed=0, shuffle=False)
    >>> s.set_epoch(2)
    >>> list(s)
    [(2, 0), (2, 1), (2, 2), (2, 3)]
    >>> s = EpochSampler(2, seed=0, shuffle=False, length=5)
    >>> s.set_epoch(1)
    >>> list(s)
    [(3, 0), (3, 1), (4, 0), (4, 1), (5, 0)]
    """

    def __init__(
        self, num_samples: int, seed: int = 0, shuffle: bool = True, length: int | None = None
    ) -> None:
        if num_samples < 0:
            raise ValueError(f"num_samples: expected >= 0, got {num_samples}")
        if seed < 0:
            raise ValueError(f"seed: expected >= 0, got {seed}")
        if length is not None and length < num_samples:
            raise ValueError(f"length: expected >= num_samples ({num_samples}), got {length}")
        if length and not num_samples:
            raise ValueError(f"length: {length} draws from no samples (num_samples = 0)")
        self.num_samples = num_samples
        self.length = num_samples if length is None else length
        self.seed = seed
        self.shuffle = shuffle
        self.epoch = 0
        self._skip: tuple[int, int] | None = None

    def set_epoch(self, epoch: int) -> None:
        """Select the epoch whose order and tags the next iteration yields."""
        self.epoch = int(epoch)
        if self._skip is not None and self._skip[0] != self.epoch:
            self._skip = None  # the resumed epoch is over: the next ones are whole

    def resume(self, epoch: int, done: int) -> None:
        """Iterations of ``epoch`` leave out its first ``done`` pairs, those a run killed
        mid-epoch had trained on (until :meth:`set_epoch` selects another epoch)."""
        if not 0 <= done <= self.length:
            raise ValueError(f"done: expected 0..{self.length}, got {done}")
        self._skip = (int(epoch), int(done))

    def __len__(self) -> int:
        return self.length  # a resumed epoch too: Lightning counts its batches from it

    def __iter__(self) -> Iterator[tuple[int, int]]:
        n = self.num_samples
        passes = -(-self.length // n) if n else 0
        pairs: list[tuple[int, int]] = []
        for tag in range(self.epoch * passes, (self.epoch + 1) * passes):
            if self.shuffle:
                order = np.random.default_rng([self.seed, tag]).permutation(n).tolist()
            else:
                order = list(range(n))
            pairs += [(tag, i) for i in order]
        pairs = pairs[: self.length]
        if self._skip is not None and self._skip[0] == self.epoch:
            pairs = pairs[self._skip[1] :]
        return iter(pairs)

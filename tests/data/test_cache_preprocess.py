"""Sample cache round trip, preprocessing (parallel, resumable, skip counting), dataset."""

from __future__ import annotations

import shutil
from collections.abc import Callable
from pathlib import Path

import lightning as L
import numpy as np
import pytest
import torch

from home_lab.data.cache import (
    ShardReader,
    decode_sample,
    encode_sample,
    read_footer,
    write_shard,
)
from home_lab.data.datamodule import HomeDataModule
from home_lab.data.dataset import Augmentation, CachedSampleDataset, collate
from home_lab.data.errors import DataError
from home_lab.data.preprocess import SampleOptions, cache_dir_for, preprocess_split
from home_lab.data.sample import build_sample
from home_lab.data.sampler import EpochSampler
from home_lab.data.sources import Argoverse1Source
from home_lab.raster.rasterizer import Rasterizer
from home_lab.types import Batch

FIXTURE = Path(__file__).parents[1] / "fixtures" / "av1"


def _source(root: Path) -> Argoverse1Source:
    return Argoverse1Source(root, root / "map_files")


def test_encode_decode_round_trip() -> None:
    src = _source(FIXTURE)
    sample = build_sample(src.load(src.discover("val")[0]))
    for width in (3.8, None):
        back = decode_sample(encode_sample(sample, width))
        np.testing.assert_array_equal(back.history, sample.history)
        np.testing.assert_array_equal(back.history_valid, sample.history_valid)
        np.testing.assert_array_equal(back.future, sample.future)
        np.testing.assert_array_equal(back.map.drivable, sample.map.drivable)
        np.testing.assert_array_equal(back.map.turn_direction, sample.map.turn_direction)
        np.testing.assert_array_equal(back.map.is_intersection, sample.map.is_intersection)
        # float16 vertices: within 0.07 m at 80 m
        for a, b in (
            (back.map.centerlines, sample.map.centerlines),
            (back.map.left_boundaries, sample.map.left_boundaries),
            (back.map.right_boundaries, sample.map.right_boundaries),
        ):
            np.testing.assert_array_equal(a.offsets, b.offsets)
            np.testing.assert_allclose(a.points, b.points, atol=0.07)
        assert back.track_ids[0] == sample.track_ids[0] and back.heading == sample.heading


def test_preprocess_parallel_equals_serial(
    av1_world: Callable[[int], Path], tmp_path: Path
) -> None:
    root = av1_world(7)
    opts = SampleOptions(max_agents=8)
    a = preprocess_split(_source(root), "train", tmp_path / "c1", opts, shard_size=2, workers=1)
    b = preprocess_split(_source(root), "train", tmp_path / "c2", opts, shard_size=2, workers=2)
    assert a.written == b.written == 7 and a.shards == 4
    for p in sorted(Path(a.cache_dir).glob("shard_*.bin")):
        assert p.read_bytes() == (Path(b.cache_dir) / p.name).read_bytes()


@pytest.mark.faults
def test_preprocess_skips_and_counts_bad_sequences(
    av1_world: Callable[[int], Path], tmp_path: Path
) -> None:
    root = av1_world(4)
    (root / "train/data/3.csv").write_text("TIMESTAMP,TRACK_ID\n1,2\n")
    bad = root / "train/data/4.csv"
    bad.write_text(bad.read_text().replace(",AGENT,", ",OTHERS,"))
    s = preprocess_split(_source(root), "train", tmp_path / "c", SampleOptions(), on_error="skip")
    assert s.written == 2 and s.skipped == {"missing_column": 1, "no_agent": 1}
    assert any("3.csv" in e for e in s.examples) and any("4.csv" in e for e in s.examples)
    with pytest.raises(DataError, match="3.csv"):
        preprocess_split(_source(root), "train", tmp_path / "c3", SampleOptions(), on_error="raise")


@pytest.mark.faults
def test_every_kind_of_bad_file_is_skipped_and_counted(
    av1_world: Callable[[int], Path], tmp_path: Path
) -> None:
    """Binary garbage, a track beside the road but 150 m from any lane, and a reader failure
    nobody foresaw: each a counted skip under ``on_error=skip``, the split goes on."""
    root = av1_world(5)
    (root / "train/data/2.csv").write_bytes(b"TIMESTAMP,X\n" + bytes(range(128, 256)) * 4)
    lines = (root / "train/data/3.csv").read_text().splitlines()
    off = [lines[0]] + [",".join([*f[:4], f"{float(f[4]) - 150:.4f}", f[5]])
                        for f in (line.split(",") for line in lines[1:])]  # fmt: skip
    (root / "train/data/3.csv").write_text("\n".join(off) + "\n")

    class Flaky(Argoverse1Source):
        def load(self, item: Path):  # type: ignore[no-untyped-def]
            if item.name == "4.csv":
                raise RuntimeError("a reader failure nobody foresaw")
            return super().load(item)

    s = preprocess_split(Flaky(root, root / "map_files"), "train", tmp_path / "c", SampleOptions(),
                         on_error="skip")  # fmt: skip
    assert s.written == 2 and s.skipped == {"unreadable": 2, "no_map": 1}
    assert any("3.csv [map]: no lane within 80 m" in e for e in s.examples), s.examples
    assert any("4.csv: cannot read: RuntimeError" in e for e in s.examples), s.examples
    with pytest.raises(DataError, match="2.csv"):
        preprocess_split(_source(root), "train", tmp_path / "c2", SampleOptions(), on_error="raise")


@pytest.mark.faults
def test_preprocess_resumes_after_interruption(
    av1_world: Callable[[int], Path], tmp_path: Path
) -> None:
    root = av1_world(5)
    bad = root / "train/data/3.csv"
    good_text = bad.read_text()
    bad.write_text(good_text.replace(",AGENT,", ",OTHERS,"))
    opts = SampleOptions()
    with pytest.raises(DataError):  # stops at 3.csv (shard 2 of 1 sequence each)
        preprocess_split(
            _source(root), "train", tmp_path / "c", opts, shard_size=1, on_error="raise"
        )
    out = cache_dir_for(tmp_path / "c", "train", _source(root), opts)
    done = sorted(p.name for p in out.glob("shard_*.bin"))
    assert done == ["shard_00000.bin", "shard_00001.bin"]
    first = (out / done[0]).read_bytes()
    # a crash mid-write leaves a temporary file and maybe a truncated shard: both are redone
    (out / ".shard_00003.bin.12345.tmp").write_bytes(b"partial")  # home_lab.io's temporary
    (out / "shard_00004.bin").write_bytes(first[: len(first) // 2])
    bad.write_text(good_text)
    s = preprocess_split(_source(root), "train", tmp_path / "c", opts, shard_size=1)
    assert s.written == 5 and s.shards_reused == 2
    assert (out / done[0]).read_bytes() == first
    assert len(ShardReader(out / "shard_00004.bin")) == 1


@pytest.mark.faults
def test_failed_shard_write_leaves_no_file(tmp_path: Path) -> None:
    blobs: list = [b"record", "not bytes"]  # the second write fails
    with pytest.raises(TypeError):
        write_shard(tmp_path / "shard_00000.bin", blobs, ["1", "2"], {})
    assert list(tmp_path.iterdir()) == []  # neither the shard nor its temporary file


@pytest.mark.faults
def test_truncated_shard_is_rejected(tmp_path: Path) -> None:
    p = tmp_path / "shard_00000.bin"
    p.write_bytes(b"\x00" * 40)
    with pytest.raises(DataError, match="shard"):
        read_footer(p)


@pytest.fixture
def datamodule(av1_world: Callable[[int], Path], tmp_path: Path) -> HomeDataModule:
    root = av1_world(6)
    shutil.copy(root / "train/data/2.csv", root / "val/data/2.csv")
    return HomeDataModule(
        source=_source(root),
        cache_root=tmp_path / "cache",
        rasterizer=Rasterizer(size_px=64, resolution_m=1.0, num_history=20),
        batch_size=2,
        num_workers=2,
        max_agents=4,
        augmentation=Augmentation(rotation_p=1.0),
    )


def test_datamodule_batches_with_workers(datamodule: HomeDataModule) -> None:
    datamodule.prepare_data()
    batches = list(datamodule.train_dataloader())
    assert len(batches) == 3
    b = batches[0]
    assert isinstance(b, Batch)
    assert b.raster.shape == (2, 45, 64, 64) and b.raster.dtype == torch.uint8
    assert b.history.shape == (2, 4, 20, 4) and b.agent_mask.shape == (2, 4)
    assert b.future.shape == (2, 30, 2) and bool(b.has_future.all())
    val = next(iter(datamodule.val_dataloader()))
    # un-augmented: the target history ends at the origin, the future runs along +x
    np.testing.assert_allclose(val.history[:, 0, -1, :2].numpy(), 0, atol=1e-5)
    np.testing.assert_allclose(val.future[:, :, 1].numpy(), 0, atol=1e-4)


def test_rotation_augmentation_keeps_distances(datamodule: HomeDataModule) -> None:
    datamodule.prepare_data()
    plain = datamodule.dataset("train")
    aug = datamodule.dataset("train", augment=True)
    torch.manual_seed(3)
    a, b = plain[0], aug[0]
    # rotation about the origin: norms are kept, directions are not
    np.testing.assert_allclose(
        np.linalg.norm(a["future"], axis=1), np.linalg.norm(b["future"], axis=1), atol=1e-4
    )
    angle = np.arctan2(b["future"][-1, 1], b["future"][-1, 0])
    assert 1e-3 < abs(angle) <= np.pi / 4 + 1e-6


class _AugmentationRecorder(L.LightningModule):
    """Records, per (epoch, seq_id), the target's last future point: where the rotation put it."""

    def __init__(self) -> None:
        super().__init__()
        self.w = torch.nn.Parameter(torch.zeros(1))
        self.seen: dict[tuple[int, str], np.ndarray] = {}

    def training_step(self, batch: Batch, batch_idx: int) -> torch.Tensor:
        for seq_id, end in zip(batch.seq_id, batch.future[:, -1], strict=True):
            self.seen[(self.current_epoch, seq_id)] = end.numpy().copy()
        return self.w.sum() * 0.0

    def configure_optimizers(self) -> torch.optim.Optimizer:
        return torch.optim.SGD(self.parameters(), lr=0.0)


def _augmented_ends(dm: HomeDataModule, num_workers: int, epochs: int = 3, seed: int = 0) -> dict:
    """Fit ``epochs`` epochs through a real Trainer (which calls the samplers' set_epoch)."""
    L.seed_everything(seed)
    dm.num_workers = num_workers  # persistent workers whenever there are workers
    rec = _AugmentationRecorder()
    trainer = L.Trainer(
        max_epochs=epochs, accelerator="cpu", devices=1, logger=False, limit_val_batches=0,
        enable_checkpointing=False, enable_progress_bar=False, enable_model_summary=False,
    )  # fmt: skip
    trainer.fit(rec, datamodule=dm)
    return rec.seen


def test_augmentation_is_drawn_afresh_every_epoch(datamodule: HomeDataModule) -> None:
    """Issue 11: each epoch rotates a sample by a new angle, reproducibly from the seed, and
    the same whether the loader has no workers or persistent ones."""
    datamodule.prepare_data()
    alone = _augmented_ends(datamodule, num_workers=0)
    again = _augmented_ends(datamodule, num_workers=0)
    workers = _augmented_ends(datamodule, num_workers=1)
    other = _augmented_ends(datamodule, num_workers=0, seed=1)
    ids = sorted({seq_id for _, seq_id in alone})
    assert len(ids) == 6 and len(alone) == 3 * 6
    for seq_id in ids:
        ends = [alone[(epoch, seq_id)] for epoch in range(3)]
        for a in range(3):  # the same distance from the origin, rotated by another angle
            for b in range(a):
                assert not np.allclose(ends[a], ends[b], atol=1e-3), (seq_id, a, b)
                assert np.linalg.norm(ends[a]) == pytest.approx(np.linalg.norm(ends[b]), 1e-4)
    for key, end in alone.items():
        np.testing.assert_array_equal(again[key], end)  # the same seed: the same draws
        np.testing.assert_array_equal(workers[key], end)  # whoever loads the sample
        assert not np.allclose(other[key], end, atol=1e-3)  # another seed, other draws


def test_epoch_sampler_orders_and_tags_each_epoch() -> None:
    a, b = EpochSampler(50, seed=4), EpochSampler(50, seed=4)
    orders = []
    for epoch in range(3):
        a.set_epoch(epoch)
        b.set_epoch(epoch)
        items = list(a)
        assert items == list(b) and {e for e, _ in items} == {epoch}
        assert sorted(i for _, i in items) == list(range(50))
        orders.append([i for _, i in items])
    assert orders[0] != orders[1] != orders[2]
    assert [i for _, i in EpochSampler(5, shuffle=False)] == [0, 1, 2, 3, 4]


def test_epoch_sampler_fills_an_epoch_with_fresh_passes() -> None:
    """``length`` > N: whole passes, each its own permutation and tag, cut to ``length``; the
    tags of two epochs never meet (an augmentation is never drawn twice)."""
    n, length, seen = 10, 25, set()
    s = EpochSampler(n, seed=1, length=length)
    assert len(s) == length
    for epoch in range(3):
        s.set_epoch(epoch)
        items = list(s)
        assert len(items) == length
        tags = sorted({t for t, _ in items})
        assert tags == [3 * epoch, 3 * epoch + 1, 3 * epoch + 2]  # ceil(25 / 10) passes
        passes = [[i for t, i in items if t == tag] for tag in tags]
        assert sorted(passes[0]) == sorted(passes[1]) == list(range(n))  # whole passes
        assert len(passes[2]) == length - 2 * n and passes[0] != passes[1]
        assert not seen & set(items)
        seen |= set(items)
    s.resume(1, 12)  # a run stopped 12 draws into epoch 1 goes on at its 13th
    s.set_epoch(1)
    full = EpochSampler(n, seed=1, length=length)
    full.set_epoch(1)
    assert list(s) == list(full)[12:]
    with pytest.raises(ValueError, match="length: expected >= num_samples"):
        EpochSampler(n, length=n - 1)
    with pytest.raises(ValueError, match="draws from no samples"):
        EpochSampler(0, length=4)


def test_epoch_sampler_under_lightnings_distributed_wrapper() -> None:
    """Under DDP Lightning wraps the train sampler (DistributedSamplerWrapper): the ranks share
    the epoch's indices without overlap, and set_epoch reaches the tags."""
    from lightning.fabric.utilities.distributed import DistributedSamplerWrapper

    ranks = [
        DistributedSamplerWrapper(EpochSampler(10, seed=0), num_replicas=2, rank=r, shuffle=True)
        for r in range(2)
    ]
    for epoch in (0, 3):
        parts = []
        for wrapper in ranks:
            wrapper.set_epoch(epoch)
            parts.append(list(wrapper))
        assert {e for part in parts for e, _ in part} == {epoch}
        idx = [i for part in parts for _, i in part]
        assert sorted(idx) == list(range(10))  # disjoint and complete (10 = 2 x 5, no padding)


@pytest.mark.faults
def test_dataset_without_cache_says_what_to_do(tmp_path: Path) -> None:
    with pytest.raises(DataError, match="preprocess"):
        CachedSampleDataset(tmp_path, Rasterizer(size_px=32, resolution_m=1.0))


def test_collate_stacks_in_order(datamodule: HomeDataModule) -> None:
    datamodule.prepare_data()
    ds = datamodule.dataset("train")
    batch = collate([ds[0], ds[1]])
    assert batch.seq_id == [ds.sample(0).seq_id, ds.sample(1).seq_id]
    assert batch.origin.dtype == torch.float64

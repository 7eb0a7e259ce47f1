"""Sample cache round trip, preprocessing (parallel, resumable, skip counting), dataset."""

from __future__ import annotations

import shutil
from pathlib import Path

import numpy as np
import pytest
import torch

from home_lab.data.cache import ShardReader, decode_sample, encode_sample, read_footer
from home_lab.data.datamodule import HomeDataModule
from home_lab.data.dataset import Augmentation, CachedSampleDataset, collate
from home_lab.data.errors import DataError
from home_lab.data.preprocess import SampleOptions, cache_dir_for, preprocess_split
from home_lab.data.sample import build_sample
from home_lab.data.sources import Argoverse1Source
from home_lab.raster.rasterizer import Rasterizer
from home_lab.types import Batch

FIXTURE = Path(__file__).parents[1] / "fixtures" / "av1"


def _world(tmp_path: Path, n: int) -> Path:
    """The fixture with ``n`` train sequences: copies of 1.csv shifted along the road."""
    root = tmp_path / "av1"
    shutil.copytree(FIXTURE, root)
    base = (root / "train/data/1.csv").read_text().splitlines()
    for k in range(2, n + 1):
        rows = [base[0]]
        for line in base[1:]:
            f = line.split(",")
            f[3] = f"{float(f[3]) + 2.0 * k:.4f}"
            rows.append(",".join(f))
        (root / f"train/data/{k}.csv").write_text("\n".join(rows) + "\n")
    return root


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


def test_preprocess_parallel_equals_serial(tmp_path: Path) -> None:
    root = _world(tmp_path, 7)
    opts = SampleOptions(max_agents=8)
    a = preprocess_split(_source(root), "train", tmp_path / "c1", opts, shard_size=2, workers=1)
    b = preprocess_split(_source(root), "train", tmp_path / "c2", opts, shard_size=2, workers=2)
    assert a.written == b.written == 7 and a.shards == 4
    for p in sorted(Path(a.cache_dir).glob("shard_*.bin")):
        assert p.read_bytes() == (Path(b.cache_dir) / p.name).read_bytes()


def test_preprocess_skips_and_counts_bad_sequences(tmp_path: Path) -> None:
    root = _world(tmp_path, 4)
    (root / "train/data/3.csv").write_text("TIMESTAMP,TRACK_ID\n1,2\n")
    bad = root / "train/data/4.csv"
    bad.write_text(bad.read_text().replace(",AGENT,", ",OTHERS,"))
    s = preprocess_split(_source(root), "train", tmp_path / "c", SampleOptions(), on_error="skip")
    assert s.written == 2 and s.skipped == {"missing_column": 1, "no_agent": 1}
    assert any("3.csv" in e for e in s.examples) and any("4.csv" in e for e in s.examples)
    with pytest.raises(DataError, match="3.csv"):
        preprocess_split(_source(root), "train", tmp_path / "c3", SampleOptions(), on_error="raise")


def test_preprocess_resumes_after_interruption(tmp_path: Path) -> None:
    root = _world(tmp_path, 5)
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
    (out / "shard_00003.bin.tmp").write_bytes(b"partial")
    (out / "shard_00004.bin").write_bytes(first[: len(first) // 2])
    bad.write_text(good_text)
    s = preprocess_split(_source(root), "train", tmp_path / "c", opts, shard_size=1)
    assert s.written == 5 and s.shards_reused == 2
    assert (out / done[0]).read_bytes() == first
    assert len(ShardReader(out / "shard_00004.bin")) == 1


def test_truncated_shard_is_rejected(tmp_path: Path) -> None:
    p = tmp_path / "shard_00000.bin"
    p.write_bytes(b"\x00" * 40)
    with pytest.raises(DataError, match="shard"):
        read_footer(p)


@pytest.fixture
def datamodule(tmp_path: Path) -> HomeDataModule:
    root = _world(tmp_path, 6)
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


def test_dataset_without_cache_says_what_to_do(tmp_path: Path) -> None:
    with pytest.raises(DataError, match="preprocess"):
        CachedSampleDataset(tmp_path, Rasterizer(size_px=32, resolution_m=1.0))


def test_collate_stacks_in_order(datamodule: HomeDataModule) -> None:
    datamodule.prepare_data()
    ds = datamodule.dataset("train")
    batch = collate([ds[0], ds[1]])
    assert batch.seq_id == [ds.sample(0).seq_id, ds.sample(1).seq_id]
    assert batch.origin.dtype == torch.float64

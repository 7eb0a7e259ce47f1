"""Cache faults: flipped bits, edited / added / removed inputs, fixed maps, a kill -9 of a
preprocessing run. Each asserts what survives and what the message says."""

from __future__ import annotations

import os
import re
import shutil
import signal
import subprocess
import sys
import time
from collections.abc import Callable
from pathlib import Path

import pytest
from procs import alive, children

from home_lab.data.cache import ShardReader, read_footer, verify_shard
from home_lab.data.errors import DataError
from home_lab.data.preprocess import SampleOptions, preprocess_split
from home_lab.data.sources import Argoverse1Source

OPTS = SampleOptions(max_agents=8)
pytestmark = pytest.mark.faults


def _run(root: Path, cache: Path, verify: bool = True):  # type: ignore[no-untyped-def]
    src = Argoverse1Source(root, root / "map_files")
    return preprocess_split(src, "train", cache, OPTS, shard_size=2, on_error="skip",
                            verify=verify)  # fmt: skip


def _flip(path: Path, offset: int) -> None:
    data = bytearray(path.read_bytes())
    data[offset] ^= 0x10
    path.write_bytes(bytes(data))


def test_a_flipped_bit_in_a_record_names_shard_and_record_and_a_rerun_replaces_it(
    av1_world: Callable[[int], Path],
    tmp_path: Path,
) -> None:
    root = av1_world(4)
    first = _run(root, tmp_path / "c")
    shard = Path(first.cache_dir) / "shard_00001.bin"
    good = shard.read_bytes()
    offsets = read_footer(shard)["offsets"]
    _flip(shard, int(offsets[1]) + 7)  # inside record 1
    reader = ShardReader(shard)
    reader.get(0)  # the other record still reads
    with pytest.raises(DataError) as info:
        reader.get(1)
    assert str(shard) in str(info.value) and "record 1" in str(info.value)
    assert "rerun preprocessing" in str(info.value) and info.value.reason == "corrupt_cache"
    with pytest.raises(DataError, match="record 1"):
        verify_shard(shard)
    again = _run(root, tmp_path / "c")
    assert again.shards_reused == first.shards - 1 and shard.read_bytes() == good


def test_a_flipped_bit_in_the_footer_is_caught(
    av1_world: Callable[[int], Path], tmp_path: Path
) -> None:
    root = av1_world(2)
    shard = Path(_run(root, tmp_path / "c").cache_dir) / "shard_00000.bin"
    good = shard.read_bytes()
    _flip(shard, len(good) - 40)  # inside the footer pickle
    with pytest.raises(DataError, match="footer.*checksum mismatch"):
        ShardReader(shard)
    assert _run(root, tmp_path / "c").shards_reused == 0 and shard.read_bytes() == good


def test_a_fixed_input_is_read_again_and_its_skip_retried(
    av1_world: Callable[[int], Path], tmp_path: Path
) -> None:
    root = av1_world(4)
    csv = root / "train/data/3.csv"
    fixed = csv.read_text()
    csv.write_text(fixed.replace(",AGENT,", ",OTHERS,"))
    first = _run(root, tmp_path / "c")
    assert first.written == 3 and first.skipped == {"no_agent": 1}
    csv.write_text(fixed)
    again = _run(root, tmp_path / "c", verify=False)  # what training runs
    assert again.written == 4 and again.skipped == {} and again.shards_reused == 1


def test_added_and_removed_inputs_change_the_cache(
    av1_world: Callable[[int], Path], tmp_path: Path
) -> None:
    root = av1_world(5)
    assert _run(root, tmp_path / "c").written == 5
    (root / "train/data/5.csv").unlink()
    (root / "train/data/4.csv").unlink()
    shrunk = _run(root, tmp_path / "c")
    shards = sorted(Path(shrunk.cache_dir).glob("shard_*.bin"))
    assert shrunk.written == 3 and len(shards) == shrunk.shards == 2  # the third shard is gone
    shutil.copy(root / "train/data/1.csv", root / "train/data/0.csv")  # sorts first
    grown = _run(root, tmp_path / "c")
    assert grown.written == 4 and grown.shards_reused == 0  # every chunk moved by one


def test_fixed_maps_redo_a_split_that_skipped_everything(
    av1_world: Callable[[int], Path], tmp_path: Path
) -> None:
    root = av1_world(3)
    xml = next((root / "map_files").glob("*.xml"))
    good = xml.read_text()
    moved = re.sub(r'y="([0-9.]+)"', lambda m: f'y="{float(m.group(1)) + 150:.4f}"', good)
    xml.write_text(moved)  # every lane 150 m north of the tracks: no lane under any target
    first = _run(root, tmp_path / "c")
    assert first.written == 0 and first.skipped == {"no_map": 3}
    xml.write_text(good)
    fixed = _run(root, tmp_path / "c", verify=False)
    assert fixed.written == 3 and fixed.shards_reused == 0


@pytest.mark.slow
def test_a_kill_9_of_preprocessing_leaves_no_worker_and_no_corrupt_shard(
    av1_world: Callable[[int], Path], tmp_path: Path
) -> None:
    root = av1_world(60)
    cache = tmp_path / "c"
    code = (
        "import sys; from pathlib import Path; "
        "from home_lab.data.preprocess import SampleOptions, preprocess_split; "
        "from home_lab.data.sources import Argoverse1Source; "
        f"r = Path({str(root)!r}); "
        "preprocess_split(Argoverse1Source(r, r / 'map_files'), 'train', "
        f"Path({str(cache)!r}), SampleOptions(max_agents=8), shard_size=1, workers=2)"
    )
    proc = subprocess.Popen([sys.executable, "-c", code], stderr=subprocess.DEVNULL)
    deadline = time.monotonic() + 120
    while time.monotonic() < deadline and len(list(cache.glob("*/shard_*.bin"))) < 5:
        time.sleep(0.05)
    kids = children(proc.pid)
    assert kids, "the pool's workers were running"
    os.kill(proc.pid, signal.SIGKILL)
    proc.wait(30)
    deadline = time.monotonic() + 10
    while time.monotonic() < deadline and alive(kids):
        time.sleep(0.1)
    assert not alive(kids), f"workers outlived their parent: {alive(kids)}"
    for shard in cache.glob("*/shard_*.bin"):
        verify_shard(shard)  # every shard that exists is whole
    rerun = _run(root, cache)
    assert rerun.written == 60


@pytest.fixture
def small_disk(tmp_path: Path):  # type: ignore[no-untyped-def]
    """A 24 KiB tmpfs (root and mount rights needed: skipped elsewhere), unmounted after."""
    disk = tmp_path / "disk"
    disk.mkdir()
    mount = subprocess.run(["mount", "-t", "tmpfs", "-o", "size=24k", "tmpfs", str(disk)],
                           capture_output=True, text=True)  # fmt: skip
    if mount.returncode != 0:
        pytest.skip(f"cannot mount a small tmpfs here: {mount.stderr.strip()}")
    yield disk
    subprocess.run(["umount", "-l", str(disk)], check=False)


def test_a_full_disk_names_the_shard_keeps_what_was_written_and_recovers(
    av1_world: Callable[[int], Path], tmp_path: Path, small_disk: Path
) -> None:
    root = av1_world(30)
    with pytest.raises(OSError, match="No space left on device") as info:
        _run(root, small_disk / "c")
    assert "cannot write the cache shard" in str(info.value)
    split = next((small_disk / "c").iterdir())
    whole = sorted(split.glob("shard_*.bin"))
    assert whole and not list(split.glob(".shard_*"))  # no partial shard left behind
    for shard in whole:
        verify_shard(shard)
    subprocess.run(["mount", "-o", "remount,size=4m", str(small_disk)], check=True)
    done = _run(root, small_disk / "c")
    assert done.written == 30 and done.shards_reused == len(whole)


def test_no_input_file_is_ever_modified(av1_world: Callable[[int], Path], tmp_path: Path) -> None:
    root = av1_world(4)
    (root / "train/data/3.csv").write_bytes(b"\xff\xfe garbage")

    def snapshot() -> dict[str, tuple[bytes, int]]:
        return {str(p.relative_to(root)): (p.read_bytes(), p.stat().st_mtime_ns)
                for p in sorted(root.rglob("*")) if p.is_file()}  # fmt: skip

    before = snapshot()
    s = _run(root, tmp_path / "c")
    _run(root, tmp_path / "c", verify=False)
    assert s.skipped == {"unreadable": 1} and snapshot() == before

"""Preprocessing: a split of a source -> cache shards of AgentSamples, in parallel, resumable."""

from __future__ import annotations

import hashlib
import json
import os
from collections import Counter
from collections.abc import Iterable, Iterator
from concurrent.futures import ProcessPoolExecutor, as_completed
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any, Final, Literal

from rich.console import Console
from rich.progress import Progress

from home_lab.data.cache import VERSION, encode_sample, read_footer, verify_shard, write_shard
from home_lab.data.errors import DataError
from home_lab.data.sample import build_sample
from home_lab.data.sources import SequenceSource
from home_lab.io import write_json
from home_lab.processes import die_with_parent, folder_lock, mp_context
from home_lab.types import AgentSample

OnError = Literal["raise", "skip"]
_MAX_EXAMPLES = 5


@dataclass(frozen=True)
class SampleOptions:
    """How a Scene is cut into an AgentSample (see :func:`build_sample`)."""

    max_agents: int = 32
    map_radius_m: float = 80.0
    neighbour_radius_m: float = 100.0


#: Raised whenever a reader or :func:`build_sample` changes what it accepts or produces, so
#: that caches made under the old rules are not reused (2: the strict readers of issue 15).
READERS_VERSION: Final = 2


@dataclass
class Summary:
    """What a preprocessing run wrote and skipped."""

    split: str
    cache_dir: str
    written: int = 0
    skipped: dict[str, int] = field(default_factory=dict)
    examples: list[str] = field(default_factory=list)
    shards: int = 0
    shards_reused: int = 0
    bytes: int = 0


def cache_dir_for(
    cache_root: Path, split: str, source: SequenceSource, opts: SampleOptions
) -> Path:
    """Folder of one split's cache; its name hashes everything that changes the samples."""
    key = json.dumps(
        {
            "version": VERSION,
            "readers": READERS_VERSION,
            "source": type(source).__name__,
            "source_options": source.options(),
            **asdict(opts),
        },
        sort_keys=True,
    )
    return Path(cache_root) / f"{split}-{hashlib.sha1(key.encode()).hexdigest()[:10]}"


def process_shard(
    source: SequenceSource, items: list[Path], out: Path, opts: SampleOptions, on_error: OnError
) -> dict[str, Any]:
    """Turn ``items`` into one shard at ``out``; returns the shard's statistics."""
    inputs = fingerprint(items)  # before reading: an edit during the read redoes the shard
    blobs, ids = [], []
    skipped: Counter[str] = Counter()
    examples: list[str] = []
    for item in items:
        try:
            sample = _read_sample(source, item, opts)
        except DataError as exc:
            if on_error == "raise":
                raise
            skipped[exc.reason] += 1
            if len(examples) < _MAX_EXAMPLES:
                examples.append(str(exc))
            continue
        blobs.append(encode_sample(sample, source.derived_lane_width_m))
        ids.append(sample.seq_id)
    stats = {
        "first_item": items[0].name,
        "n_items": len(items),
        "inputs": inputs,
        "shared_inputs": fingerprint(source.shared_inputs()),
        "written": len(blobs),
        "skipped": dict(skipped),
        "examples": examples,
    }
    write_shard(out, blobs, ids, stats)
    return stats


def _read_sample(source: SequenceSource, item: Path, opts: SampleOptions) -> AgentSample:
    """One item's sample; whatever goes wrong in reading it is a :class:`DataError` naming
    the item (a reader's own errors name the file and field; anything else, such as a decode
    or IO error a reader did not expect, is wrapped with its type)."""
    try:
        scene = source.load(item)
        sample = build_sample(scene, opts.max_agents, opts.map_radius_m, opts.neighbour_radius_m)
    except DataError:
        raise
    except Exception as exc:
        msg = f"cannot read: {type(exc).__name__}: {exc}"
        raise DataError(item, "", msg, "unreadable") from exc
    if len(sample.map.centerlines.offsets) <= 1:
        x, y = sample.origin
        raise DataError(
            item,
            "map",
            f"no lane within {opts.map_radius_m:g} m of the target's last observed position "
            f"({x:.1f}, {y:.1f}) in {sample.city}: the track is not on its map",
            "no_map",
        )
    return sample


def fingerprint(paths: Iterable[Path]) -> list[list[Any]]:
    """``[name, size, mtime_ns]`` of each file (a folder: of each file in it), what a shard
    records of its inputs: a file edited, added or removed since changes it."""
    out: list[list[Any]] = []
    for p in paths:
        files = sorted(q for q in p.iterdir() if q.is_file()) if p.is_dir() else [p]
        for f in files:
            name = f"{p.name}/{f.name}" if f != p else f.name
            try:
                st = f.stat()
                out.append([name, st.st_size, st.st_mtime_ns])
            except OSError:
                out.append([name, -1, -1])
    return out


def _shard_done(
    path: Path, inputs: list[list[Any]], shared: list[list[Any]], verify: bool
) -> dict[str, Any] | None:
    """The stats of an existing, whole shard made from the same inputs (``inputs``: its
    sequences' :func:`fingerprint`, ``shared``: the source's maps'), else None. ``verify``:
    also check every record's checksum (reads the shard)."""
    if not path.exists():
        return None
    try:
        stats = (verify_shard(path) if verify else read_footer(path))["stats"]
    except DataError:
        return None
    same = stats.get("inputs") == inputs and stats.get("shared_inputs") == shared
    return stats if same else None


def preprocess_split(
    source: SequenceSource,
    split: str,
    cache_root: Path,
    opts: SampleOptions,
    shard_size: int = 1000,
    workers: int = 1,
    on_error: OnError = "raise",
    console: Console | None = None,
    verify: bool = True,
) -> Summary:
    """Convert one split into cache shards; a rerun redoes only the shards that are missing,
    corrupt, or whose inputs changed.

    A shard is reused only if it is whole and its sequences' files and the source's shared
    inputs (city maps) have the size and modification time they had when it was written, so
    a fixed, added or removed file is read again, and the sequences it skipped are retried.
    Shards beyond the split's new count are removed.

    Args:
        source: where sequences come from.
        split: train / val / test.
        cache_root: the data set's cache folder; the split goes into a hashed subfolder.
        opts: sample options.
        shard_size: sequences per shard.
        workers: processes (1 = in this process).
        on_error: ``raise`` stops at the first bad sequence; ``skip`` counts and goes on.
        console: where progress and the summary go.
        verify: check every record's checksum of a shard before reusing it (reads the
            cache; training skips it, since it checks each record as it reads it).
    """
    if on_error not in ("raise", "skip"):
        raise ValueError(f"on_error: expected 'raise' or 'skip', got {on_error!r}")
    if shard_size < 1:
        raise ValueError(f"shard_size: expected >= 1, got {shard_size}")
    items = source.discover(split)
    out_dir = cache_dir_for(cache_root, split, source, opts)
    with folder_lock(out_dir):  # jobs of one sweep share a cache: one writes, the rest reuse it
        return _preprocess_locked(
            source, items, split, out_dir, opts, shard_size, workers, on_error, console, verify
        )


def _preprocess_locked(
    source: SequenceSource,
    items: list[Path],
    split: str,
    out_dir: Path,
    opts: SampleOptions,
    shard_size: int,
    workers: int,
    on_error: OnError,
    console: Console | None,
    verify: bool,
) -> Summary:
    out_dir.mkdir(parents=True, exist_ok=True)
    chunks = [items[i : i + shard_size] for i in range(0, len(items), shard_size)]
    paths = [out_dir / f"shard_{i:05d}.bin" for i in range(len(chunks))]
    for stale in set(out_dir.glob("shard_*.bin")) - set(paths):  # the split has shrunk
        stale.unlink()
    shared = fingerprint(source.shared_inputs())
    stats: dict[int, dict[str, Any]] = {}
    for i, (p, chunk) in enumerate(zip(paths, chunks, strict=True)):
        done = _shard_done(p, fingerprint(chunk), shared, verify)
        if done is not None:
            stats[i] = done
    todo = [i for i in range(len(chunks)) if i not in stats]
    summary = Summary(split=split, cache_dir=str(out_dir), shards=len(chunks))
    summary.shards_reused = len(stats)
    console = console or Console(stderr=True)
    with Progress(console=console, transient=False) as bar:
        task = bar.add_task(f"preprocess {split}", total=len(items))
        bar.advance(task, sum(len(chunks[i]) for i in stats))
        jobs = [(chunks[i], paths[i]) for i in todo]
        for k, shard_stats in _process_shards(source, jobs, opts, on_error, workers):
            stats[todo[k]] = shard_stats
            bar.advance(task, len(jobs[k][0]))
    _tally(summary, list(stats.values()))
    summary.bytes = sum(p.stat().st_size for p in paths)
    write_json(out_dir / "manifest.json", asdict(summary), sort_keys=False)
    return summary


def _process_shards(
    source: SequenceSource,
    jobs: list[tuple[list[Path], Path]],
    opts: SampleOptions,
    on_error: OnError,
    workers: int,
) -> Iterator[tuple[int, dict[str, Any]]]:
    """Write one shard per ``(items, path)`` job; yields ``(job, stats)`` as each finishes
    (in order with one worker, in completion order with several processes)."""
    if workers <= 1:
        for k, (items, path) in enumerate(jobs):
            yield k, process_shard(source, items, path, opts, on_error)
        return
    pool = ProcessPoolExecutor(
        workers, mp_context=mp_context(), initializer=die_with_parent, initargs=(os.getpid(),)
    )
    with pool:
        futs = {
            pool.submit(process_shard, source, items, path, opts, on_error): k
            for k, (items, path) in enumerate(jobs)
        }
        for fut in as_completed(futs):
            yield futs[fut], fut.result()


def _tally(summary: Summary, shard_stats: list[dict[str, Any]]) -> None:
    """Add the shards' counts (written, skipped by reason, a few examples) to ``summary``."""
    skipped: Counter[str] = Counter()
    for s in shard_stats:
        summary.written += s["written"]
        skipped.update(s["skipped"])
        summary.examples += s["examples"][: _MAX_EXAMPLES - len(summary.examples)]
    summary.skipped = dict(skipped)

"""Compact on-disk cache of AgentSamples: append-only shard files with a footer index.

Shard layout (``shard_00000.bin``)::

    [record 0][record 1]...[record n-1][footer][footer length: uint64 LE][footer CRC32][MAGIC]

Each record is one zlib-compressed pickle of a dict of small numpy arrays (see
:func:`encode_sample`); the footer is a pickle holding the record offsets, their CRC32s,
sequence ids and the shard's preprocessing statistics (with what its inputs were: see
:mod:`home_lab.data.preprocess`). Every record's checksum is verified when it is read
(:meth:`ShardReader.read`) and every record's by :func:`verify_shard`, so a flipped bit is an
error naming the shard and the record, never a garbled sample. A shard is written under a
temporary name and renamed when complete (:func:`home_lab.io.atomic_path`), so a shard file
that exists is whole; a failed write removes its temporary file, and one left by a killed
run (``.shard_*.tmp``) is never read.

Storage choices (to stay well under 20 KB a sample): map vertices as float16 (0.06 m steps
at 80 m, far below the 0.5 m raster pixel); lane boundaries that the source derives from the
centerline (Argoverse 1, the synthetic world) are not stored but derived again on load;
the drivable mask bit-packed; only the target's track id kept.
"""

from __future__ import annotations

import os
import pickle
import struct
import zlib
from pathlib import Path
from typing import Any, Final

import numpy as np

from home_lab.data.errors import DataError
from home_lab.data.lanes import offset_polylines
from home_lab.io import atomic_path
from home_lab.types import AgentSample, LocalMap, Polylines

MAGIC: Final = b"HOMECACH"
VERSION: Final = 2  # 2: record and footer checksums
_TAIL = struct.Struct("<QI8s")
_REPAIR: Final = "the shard is corrupt; rerun preprocessing, which replaces it"


def _pack_lines(lines: Polylines) -> tuple[np.ndarray, np.ndarray]:
    return lines.points.astype(np.float16), lines.offsets.astype(np.int32)


def _unpack_lines(points: np.ndarray, offsets: np.ndarray) -> Polylines:
    return Polylines(points=points.astype(np.float32), offsets=offsets.astype(np.int64))


def encode_sample(sample: AgentSample, derived_lane_width_m: float | None) -> bytes:
    """Serialise a sample to bytes.

    Args:
        sample: the sample.
        derived_lane_width_m: if the source derives lane boundaries as the centerline offset
            by half this width, boundaries are not stored and are derived on decode.
    """
    m = sample.map
    rec: dict[str, Any] = {
        "v": VERSION,
        "seq_id": sample.seq_id,
        "city": sample.city,
        "origin": sample.origin.astype(np.float64),
        "heading": float(sample.heading),
        "history": sample.history.astype(np.float32),
        "history_valid": np.packbits(sample.history_valid, axis=-1),
        "history_time": sample.history_time.astype(np.float32),
        "agent_types": sample.agent_types.astype(np.int8),
        "target_id": sample.track_ids[0],
        "future": sample.future,
        "future_valid": sample.future_valid,
        "center": _pack_lines(m.centerlines),
        "lane_width": derived_lane_width_m,
        "turn": m.turn_direction.astype(np.int8),
        "inter": np.packbits(m.is_intersection),
        "ctrl": np.packbits(m.has_traffic_control),
        "drivable": np.packbits(m.drivable, axis=None),
        "drivable_shape": m.drivable.shape,
        "drivable_transform": m.drivable_transform,
        "extra": sample.extra,
    }
    if derived_lane_width_m is None:
        rec["left"] = _pack_lines(m.left_boundaries)
        rec["right"] = _pack_lines(m.right_boundaries)
    return zlib.compress(pickle.dumps(rec, protocol=5), 1)


def decode_sample(blob: bytes) -> AgentSample:
    """Inverse of :func:`encode_sample` (float16 map vertices come back as float32)."""
    rec = pickle.loads(zlib.decompress(blob))
    center = _unpack_lines(*rec["center"])
    n_lanes = len(center)
    if rec["lane_width"] is None:
        left, right = _unpack_lines(*rec["left"]), _unpack_lines(*rec["right"])
    else:
        half = 0.5 * rec["lane_width"]
        left, right = offset_polylines(center, half), offset_polylines(center, -half)
    shape = tuple(rec["drivable_shape"])
    drivable = np.unpackbits(rec["drivable"], count=int(np.prod(shape))).reshape(shape).astype(bool)
    a, t_h = rec["history"].shape[:2]
    local = LocalMap(
        centerlines=center,
        left_boundaries=left,
        right_boundaries=right,
        turn_direction=rec["turn"],
        is_intersection=np.unpackbits(rec["inter"], count=n_lanes).astype(bool),
        has_traffic_control=np.unpackbits(rec["ctrl"], count=n_lanes).astype(bool),
        drivable=drivable,
        drivable_transform=rec["drivable_transform"],
    )
    return AgentSample(
        seq_id=rec["seq_id"],
        city=rec["city"],
        origin=rec["origin"],
        heading=rec["heading"],
        history=rec["history"],
        history_valid=np.unpackbits(rec["history_valid"], axis=-1, count=t_h).astype(bool),
        history_time=rec["history_time"],
        agent_types=rec["agent_types"],
        track_ids=[rec["target_id"]] + [""] * (a - 1),
        map=local,
        future=rec["future"],
        future_valid=rec["future_valid"],
        extra=rec["extra"],
    )


def write_shard(path: Path, blobs: list[bytes], seq_ids: list[str], stats: dict[str, Any]) -> None:
    """Write a complete shard atomically (:func:`home_lab.io.atomic_path`, flushed to disk)."""
    offsets = np.zeros(len(blobs) + 1, np.int64)
    np.cumsum([len(b) for b in blobs], out=offsets[1:])
    crc = np.array([zlib.crc32(b) for b in blobs], np.uint32)
    footer = pickle.dumps(
        {"version": VERSION, "offsets": offsets, "crc": crc, "seq_ids": seq_ids, "stats": stats}
    )
    try:
        with atomic_path(path) as tmp, open(tmp, "wb") as f:
            for b in blobs:
                f.write(b)
            f.write(footer)
            f.write(_TAIL.pack(len(footer), zlib.crc32(footer), MAGIC))
            f.flush()
            os.fsync(f.fileno())  # on disk before the rename: a shard that exists is whole
    except OSError as exc:  # disk full, quota, permissions: name the shard (none is left)
        raise OSError(exc.errno, f"cannot write the cache shard {path}: {exc.strerror}") from exc


def read_footer(path: Path) -> dict[str, Any]:
    """The footer of a shard; raises DataError if the file is not a whole shard."""
    try:
        with open(path, "rb") as f:
            f.seek(0, os.SEEK_END)
            size = f.tell()
            if size < _TAIL.size:
                raise DataError(path, "", "truncated cache shard", "corrupt_cache")
            f.seek(size - _TAIL.size)
            n, footer_crc, magic = _TAIL.unpack(f.read(_TAIL.size))
            if magic != MAGIC or n > size - _TAIL.size:
                raise DataError(
                    path, "", "not a HOME-lab cache shard (bad footer)", "corrupt_cache"
                )
            f.seek(size - _TAIL.size - n)
            raw = f.read(n)
    except OSError as exc:
        raise DataError(path, "", f"cannot read cache shard: {exc}", "corrupt_cache") from exc
    if zlib.crc32(raw) != footer_crc:
        raise DataError(path, "footer", f"checksum mismatch: {_REPAIR}", "corrupt_cache")
    footer = pickle.loads(raw)
    if footer.get("version") != VERSION:
        raise DataError(
            path, "version", f"cache version {footer.get('version')}, expected {VERSION}"
        )
    return footer


def verify_shard(path: Path) -> dict[str, Any]:
    """The footer of a shard whose every record matches its checksum (reads the whole file);
    raises DataError naming the shard and the first bad record otherwise."""
    footer = read_footer(path)
    offsets, crc = footer["offsets"], footer["crc"]
    with open(path, "rb") as f:
        for i in range(len(offsets) - 1):
            if zlib.crc32(f.read(int(offsets[i + 1] - offsets[i]))) != crc[i]:
                raise _bad_record(path, i, len(offsets) - 1)
    return footer


def _bad_record(path: Path, i: int, n: int) -> DataError:
    return DataError(path, f"record {i}", f"checksum mismatch (record {i} of {n}): {_REPAIR}",
                     "corrupt_cache")  # fmt: skip


class ShardReader:
    """Random access to the records of one shard; safe to use after fork (reopens per pid)."""

    def __init__(self, path: Path) -> None:
        self.path = Path(path)
        footer = read_footer(self.path)
        self.offsets: np.ndarray = footer["offsets"]  # seq ids are not kept: memory stays small
        self.crc: np.ndarray = footer["crc"]
        self.stats: dict[str, Any] = footer["stats"]
        self._file: Any = None
        self._pid = -1

    def __len__(self) -> int:
        return len(self.offsets) - 1

    def __getstate__(self) -> dict[str, Any]:
        state = self.__dict__.copy()
        state["_file"], state["_pid"] = None, -1
        return state

    def read(self, i: int) -> bytes:
        if self._file is None or self._pid != os.getpid():
            self._file = open(self.path, "rb")  # noqa: SIM115 - kept open for fast reads
            self._pid = os.getpid()
        start, end = int(self.offsets[i]), int(self.offsets[i + 1])
        self._file.seek(start)
        blob = self._file.read(end - start)
        if zlib.crc32(blob) != self.crc[i]:
            raise _bad_record(self.path, i, len(self))
        return blob

    def get(self, i: int) -> AgentSample:
        return decode_sample(self.read(i))

"""What preprocessing needs from a dataset: the :class:`SequenceSource` protocol."""

from __future__ import annotations

from pathlib import Path
from typing import Any, Protocol

from home_lab.types import Scene


class SequenceSource(Protocol):
    """Where the sequences of a split are and how one becomes a :class:`Scene`.

    A source is a small picklable object; it loads heavy state (city maps) lazily, once per
    process, so a preprocessing worker pays for the maps once.
    """

    #: Lane width if lane boundaries are derived from centerlines (not stored in the cache).
    derived_lane_width_m: float | None

    def options(self) -> dict[str, Any]:
        """Every option that changes the scenes it reads (part of the cache key)."""
        ...

    def discover(self, split: str) -> list[Path]:
        """Sorted items (files or folders), one per sequence."""
        ...

    def load(self, item: Path) -> Scene:
        """Read one sequence; raises DataError on bad input."""
        ...

    def shared_inputs(self) -> list[Path]:
        """Files every sequence is read with (city maps): a change to one redoes the cache."""
        ...

"""How the simulator's kernels are compiled, and how their numba cache stays fresh.

Kernels are compiled without numba's reference counting (its ``_nrt`` option): they allocate
nothing (their scratch arrays come from :func:`~home_lab.synth.traffic.step._scratch`), and
counting the array references that every helper call takes cost about 30x the work itself at
these sizes.

numba's on-disk cache (``cache=True``) checks a cached kernel against the source file that
defines it, not against the files of the kernels it calls or of the module constants it
freezes in when it compiles: after an edit of ``leaders.py`` alone it would still load the old
``_step`` that has the old leader search compiled into it. :func:`stamp_caches` therefore
stamps every kernel of this package with one digest of all the files they depend on, so any
edit to any of them recompiles them all.
"""

from __future__ import annotations

import hashlib
import warnings
from collections.abc import Callable, Iterable
from pathlib import Path
from typing import Any

from numba import njit

_njit = njit(cache=True, _nrt=False)  # type: ignore[call-overload]
#: Every kernel made by :func:`kernel`, in definition order.
KERNELS: list[Any] = []


def kernel(fn: Callable[..., Any]) -> Any:
    """Compile ``fn`` as a simulator kernel (cached, no reference counting); lazily, on the
    first call."""
    dispatcher = _njit(fn)
    KERNELS.append(dispatcher)
    return dispatcher


def source_digest(files: Iterable[str | Path]) -> bytes:
    """SHA-256 over the contents of ``files`` (sorted by path)."""
    h = hashlib.sha256()
    for f in sorted(str(p) for p in files):
        h.update(f.encode())
        h.update(Path(f).read_bytes())
    return h.digest()


def stamp_caches(kernels: Iterable[Any], files: Iterable[str | Path]) -> bytes:
    """Make the numba cache of each of ``kernels`` valid only for the current ``files``.

    Must run before the kernels' first call (when numba loads or compiles them). Uses numba's
    ``Dispatcher._cache._cache_file._source_stamp`` (numba 0.5x-0.6x); if a numba version
    lacks it this warns and leaves numba's own, per-file check in place.

    Returns:
        The digest stamped.
    """
    digest = source_digest(files)
    for k in kernels:
        cache_file = getattr(getattr(k, "_cache", None), "_cache_file", None)
        if cache_file is None or not hasattr(cache_file, "_source_stamp"):
            warnings.warn(
                f"numba {type(k).__name__} has no _cache._cache_file._source_stamp: the "
                "simulator's kernel cache is checked per file only (clear __pycache__ after "
                "editing home_lab/synth/traffic)",
                RuntimeWarning,
                stacklevel=2,
            )
            return digest
        cache_file._source_stamp = digest
    return digest

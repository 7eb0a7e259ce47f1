"""Child processes and shared folders that work under every launcher.

Hydra's joblib launcher runs each job in a loky worker, where loky has made its own start
method the process default; a DataLoader or process pool that takes the default then fails to
start its workers (loky's ``Process`` lacks what they need). Several jobs of one sweep also
share the generated world and its cache, and may build them at the same moment.
"""

from __future__ import annotations

import multiprocessing as mp
from multiprocessing.context import BaseContext
from pathlib import Path

from filelock import FileLock

STANDARD_METHODS = ("fork", "spawn", "forkserver")


def mp_context() -> BaseContext:
    """The process's start method where it is a standard one, else the platform's default
    (what a plain ``python`` process would use)."""
    method = mp.get_start_method(allow_none=True)
    if method not in STANDARD_METHODS:
        method = mp.get_all_start_methods()[0]
    return mp.get_context(method)


def folder_lock(folder: Path) -> FileLock:
    """An inter-process lock for building ``folder`` (``<folder>.lock`` beside it), so that
    concurrent jobs build it once and the others wait, then reuse it."""
    folder.parent.mkdir(parents=True, exist_ok=True)
    return FileLock(folder.with_name(f"{folder.name}.lock"))

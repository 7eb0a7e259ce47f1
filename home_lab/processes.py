"""Child processes and shared folders that work under every launcher.

Hydra's joblib launcher runs each job in a loky worker, where loky has made its own start
method the process default; a DataLoader or process pool that takes the default then fails to
start its workers (loky's ``Process`` lacks what they need). Several jobs of one sweep also
share the generated world and its cache, and may build them at the same moment.
"""

from __future__ import annotations

import ctypes
import multiprocessing as mp
import os
import signal
import sys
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


_PR_SET_PDEATHSIG = 1  # linux/prctl.h


def die_with_parent(parent_pid: int) -> None:
    """Ask the kernel to kill this process when its parent dies (Linux ``prctl``), so that
    a ``kill -9`` of a preprocessing or generation run leaves no worker behind; a no-op
    elsewhere. ``parent_pid``: the parent as the worker was started, to catch a parent that
    died before the request."""
    if sys.platform != "linux":
        return
    try:
        libc = ctypes.CDLL(None, use_errno=True)
        libc.prctl(_PR_SET_PDEATHSIG, signal.SIGKILL, 0, 0, 0)
    except (OSError, AttributeError):  # no libc prctl: the worker still ends with its queue
        return
    if os.getppid() != parent_pid:
        os._exit(1)

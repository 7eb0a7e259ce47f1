"""The code version recorded in metrics.json files and reports."""

from __future__ import annotations

import subprocess
from pathlib import Path


def code_version(repo: Path | None = None) -> str:
    """``git describe --always --dirty`` of the code, or ``unknown`` outside a git checkout."""
    root = repo or Path(__file__).resolve().parents[1]
    try:
        out = subprocess.run(
            ["git", "describe", "--always", "--dirty"],
            cwd=root, capture_output=True, text=True, timeout=10, check=True,
        )  # fmt: skip
    except (OSError, subprocess.SubprocessError):
        return "unknown"
    return out.stdout.strip() or "unknown"

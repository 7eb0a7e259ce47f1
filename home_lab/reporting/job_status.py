"""Hydra callback recording each job's outcome, so a report can say why a cell is missing.

Every sweep config (``conf/sweep/*.yaml``) installs it under ``hydra.callbacks``. Hydra calls
its hooks inside the job's own process (also under the joblib and submitit launchers):
:meth:`JobStatusCallback.on_job_start` before the task function, which writes
``<job output dir>/job_status.json`` as ``{"status": "RUNNING", "started": "<UTC time>",
"overrides": [...]}`` (so a job rerun after a failure, ``resume=true``, no longer reads as
failed while it runs), and :meth:`JobStatusCallback.on_job_end` after it returned or raised::

    {"status": "COMPLETED" | "FAILED", "error": "<exception type: message>" | null,
     "traceback": "<formatted traceback>" | null, "started": "<UTC time>", "overrides": [...]}

A job killed outright (SIGKILL, a machine that goes away) never reaches ``on_job_end``: its file
stays ``RUNNING``, and the report says what its log shows it did.

The basic sweeper re-raises the first failure only after every job of the batch has run, so
one failing job does not lose the others; this file is what the report reads to mark the
failed job's cells missing and to print the reason.
"""

from __future__ import annotations

import traceback
from datetime import UTC, datetime
from pathlib import Path
from typing import Any

from hydra.core.hydra_config import HydraConfig
from hydra.core.utils import JobReturn, JobStatus
from hydra.experimental.callback import Callback
from omegaconf import DictConfig, OmegaConf

from home_lab.io import write_json

STATUS_FILE = "job_status.json"


def job_status_record(job_return: JobReturn) -> dict[str, Any]:
    """The JSON record of one finished Hydra job."""
    failed = job_return.status == JobStatus.FAILED
    error: str | None = None
    trace: str | None = None
    if failed:
        exc = job_return._return_value  # the raised exception (reading .return_value re-raises)
        if isinstance(exc, BaseException):
            error = f"{type(exc).__name__}: {exc}".strip()
            trace = "".join(traceback.format_exception(type(exc), exc, exc.__traceback__))
        else:
            error = f"job failed: {exc!r}"
    return {
        "status": "FAILED" if failed else "COMPLETED",
        "error": error,
        "traceback": trace,
        "overrides": list(job_return.overrides or []),
    }


class JobStatusCallback(Callback):
    """Writes ``job_status.json`` in every Hydra job's output directory, at its start and end."""

    def __init__(self) -> None:
        self.started: str | None = None

    def on_job_start(self, config: DictConfig, **kwargs: Any) -> None:
        """Hydra hook: the job is running (replaces the record of an earlier attempt)."""
        self.started = datetime.now(UTC).strftime("%Y-%m-%d %H:%M:%S UTC")
        overrides = list(OmegaConf.select(config, "hydra.overrides.task", default=[]) or [])
        record = {"status": "RUNNING", "started": self.started, "overrides": overrides}
        write_json(Path(HydraConfig.get().runtime.output_dir) / STATUS_FILE, record)

    def on_job_end(self, config: DictConfig, job_return: JobReturn, **kwargs: Any) -> None:
        """Hydra hook (its signature: ``**kwargs`` is Hydra's, nothing is passed on)."""
        hydra_cfg = job_return.hydra_cfg
        if hydra_cfg is not None:
            out_dir = str(hydra_cfg.hydra.runtime.output_dir)
        else:  # pragma: no cover - Hydra always sets it for launched jobs
            out_dir = str(HydraConfig.get().runtime.output_dir)
        record = {**job_status_record(job_return), "started": self.started}
        write_json(Path(out_dir) / STATUS_FILE, record)

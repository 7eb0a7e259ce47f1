"""Hydra callback recording each job's outcome, so a report can say why a cell is missing.

Every sweep config (``conf/sweep/*.yaml``) installs it under ``hydra.callbacks``. Hydra calls
:meth:`JobStatusCallback.on_job_end` inside the job's own process (also under the joblib and
submitit launchers), after the task function returned or raised; it writes
``<job output dir>/job_status.json``::

    {"status": "COMPLETED" | "FAILED", "error": "<exception type: message>" | null,
     "traceback": "<formatted traceback>" | null, "overrides": [...]}

The basic sweeper re-raises the first failure only after every job of the batch has run, so
one failing job does not lose the others; this file is what the report reads to mark the
failed job's cells missing and to print the reason.
"""

from __future__ import annotations

import traceback
from pathlib import Path
from typing import Any

from hydra.core.hydra_config import HydraConfig
from hydra.core.utils import JobReturn, JobStatus
from hydra.experimental.callback import Callback
from omegaconf import DictConfig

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
    """Writes ``job_status.json`` in every Hydra job's output directory."""

    def on_job_end(self, config: DictConfig, job_return: JobReturn, **kwargs: Any) -> None:
        """Hydra hook (its signature: ``**kwargs`` is Hydra's, nothing is passed on)."""
        hydra_cfg = job_return.hydra_cfg
        if hydra_cfg is not None:
            out_dir = str(hydra_cfg.hydra.runtime.output_dir)
        else:  # pragma: no cover - Hydra always sets it for launched jobs
            out_dir = str(HydraConfig.get().runtime.output_dir)
        write_json(Path(out_dir) / STATUS_FILE, job_status_record(job_return))

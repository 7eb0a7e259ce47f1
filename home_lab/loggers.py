"""Loggers that keep a run's history when it is resumed into its own folder.

Lightning's ``CSVLogger`` deletes an existing ``metrics.csv`` when its writer starts, so a run
resumed with ``ckpt_path=`` into the same ``hydra.run.dir`` would lose the rows of the epochs
before the checkpoint. :class:`AppendingCSVLogger` appends to it instead, and a run that
starts from scratch in a folder with an earlier attempt's log (one stopped before its first
checkpoint, or rerun without ``ckpt_path``) sets that log aside instead of appending to it or
deleting it: :meth:`AppendingCSVLogger.start_afresh`. (TensorBoard keeps every event file of
its folder, so it appends already; W&B resumes the run whose id the config derives from the
run folder, ``${run_id:}``.)
"""

from __future__ import annotations

import csv
import time
from pathlib import Path

from lightning.fabric.loggers.csv_logs import _ExperimentWriter
from lightning.pytorch.loggers import CSVLogger
from lightning.pytorch.loggers.csv_logs import ExperimentWriter
from lightning.pytorch.loggers.logger import rank_zero_experiment


class _AppendingWriter(ExperimentWriter):
    """Lightning's writer, which continues an existing ``metrics.csv`` under its header."""

    def _check_log_dir_exists(self) -> None:  # Lightning's deletes metrics.csv here
        path = Path(self.metrics_file_path)
        if path.is_file():
            with path.open(newline="") as f:
                self.metrics_keys = next(csv.reader(f), [])


class AppendingCSVLogger(CSVLogger):
    """``CSVLogger`` (same arguments and files) that appends to a resumed run's metrics.csv."""

    @property
    @rank_zero_experiment
    def experiment(self) -> _ExperimentWriter:
        if self._experiment is None:
            self._fs.makedirs(self.root_dir, exist_ok=True)
            self._experiment = _AppendingWriter(log_dir=self.log_dir)
        return self._experiment

    def start_afresh(self) -> Path | None:
        """Before a fit from scratch: move an earlier attempt's ``metrics.csv`` aside, to
        ``metrics.replaced-<its mtime>.csv`` beside it, so that the new log holds this run's
        rows only and the old rows are not lost. Returns where it went (None: no old log)."""
        path = Path(self.log_dir) / ExperimentWriter.NAME_METRICS_FILE
        if not path.is_file():
            return None
        stamp = time.strftime("%Y%m%dT%H%M%S", time.gmtime(path.stat().st_mtime))
        aside = path.with_name(f"{path.stem}.replaced-{stamp}{path.suffix}")
        n = 1
        while aside.exists():  # two attempts in one second
            n += 1
            aside = path.with_name(f"{path.stem}.replaced-{stamp}-{n}{path.suffix}")
        path.rename(aside)
        if self._experiment is not None:  # the writer read the old header: forget it
            self._experiment.metrics_keys = []
        return aside

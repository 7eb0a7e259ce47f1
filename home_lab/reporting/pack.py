"""Pack a report's runs: what the report reads of each finished run, without checkpoints,
data or predictions (kilobytes a run), copied under ``<out>/runs/``::

    python -m home_lab.report runs=multirun/reproduce/medium-synth out=reports/medium pack=true
    python -m home_lab.report runs=reports/medium/runs out=reports/medium   # on any clone

A reproduction run in pieces (a seed at a time, on machines that keep nothing between them)
adds each piece to the same packed folder, the piece in its own work folder::

    python -m home_lab.report runs=[reports/medium/runs,multirun/reproduce/medium-seed1] \\
        out=reports/medium pack=true

Each root's runs go to ``<out>/runs/<the root's folder name>/<their path under the root>``;
a root under ``<out>/runs`` is what was packed before and stays as it is. A packed run is
never replaced: a run already packed with the same files is kept, and one whose packed files
differ (another piece that used the same work folder name) is left as it was and reported
(:attr:`Packed.conflicts`); ``home_lab.report`` looks for conflicts first (``dry_run``) and
writes nothing when it finds one. An evaluation finds its training run in the packed tree through
the ``run_dir`` it recorded (:func:`home_lab.reporting.collect.moved_path`); a sweep's runs
keep their order through the start times of their ``job_status.json``
(:func:`home_lab.reporting.cells.newest_sweep`).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path

from home_lab.io import write_bytes
from home_lab.reporting.collect import RunRecord
from home_lab.reporting.job_status import STATUS_FILE

#: What the report reads of a run (:mod:`home_lab.reporting.collect`), relative to it.
RUN_FILES = (
    "metrics.json",
    "config.yaml",
    STATUS_FILE,
    "logs/metrics.csv",
    ".hydra/config.yaml",
    ".hydra/overrides.yaml",
)
#: What it reads of a Hydra sweep folder: the file that marks it one.
SWEEP_FILES = ("multirun.yaml",)


@dataclass
class Packed:
    """What :func:`pack_runs` did, run folders by their packed path."""

    dest: Path
    dry_run: bool = False  # what packing would do; nothing copied
    copied: list[Path] = field(default_factory=list)  # packed now
    kept: list[Path] = field(default_factory=list)  # packed before, the same files
    conflicts: list[Path] = field(default_factory=list)  # packed before from another run

    def summary(self) -> str:
        verb = "would pack" if self.dry_run else "packed"
        text = (
            f"{verb} {len(self.copied)} runs into {self.dest} "
            f"({len(self.kept)} already there, unchanged)"
        )
        if self.conflicts:
            text += (
                f"; {len(self.conflicts)} left as they were: already packed with other files "
                f"(another run packed from a root of the same name; give each piece of a "
                f"reproduction its own work folder): " + ", ".join(map(str, self.conflicts))
            )
        return text


def _under(path: Path, root: Path) -> bool:
    return path == root or root in path.parents


def _copy_files(src: Path, dst: Path, names: Sequence[str], dry_run: bool = False) -> str:
    """Copy ``names`` (those present) from ``src`` to ``dst``: ``copied``, ``kept`` (all
    there with the same bytes) or ``conflict`` (one there with other bytes: nothing copied).
    ``dry_run``: say which, copying nothing."""
    present = [n for n in names if (src / n).is_file()]
    there = [n for n in present if (dst / n).is_file()]
    if any((dst / n).read_bytes() != (src / n).read_bytes() for n in there):
        return "conflict"
    if len(there) == len(present):
        return "kept"
    if dry_run:
        return "copied"
    for name in present:
        if name not in there:
            write_bytes(dst / name, (src / name).read_bytes())  # atomic: temp name, rename
    return "copied"


def pack_runs(
    records: Sequence[RunRecord], roots: Sequence[Path], dest: Path, dry_run: bool = False
) -> Packed:
    """Copy the finished runs of ``records`` found under ``roots`` to ``dest`` (see the
    module's docstring for the layout); unfinished and failed runs are not packed.
    ``dry_run``: what packing would do (its conflicts above all), copying nothing."""
    packed = Packed(dest, dry_run)
    dest_abs = dest.resolve()
    done: set[Path] = set()
    for root in roots:
        root_abs = root.resolve()
        if _under(root_abs, dest_abs):
            continue  # packed before
        for rec in records:
            path = rec.path.resolve()
            if not rec.ok or path in done or _under(path, dest_abs) or not _under(path, root_abs):
                continue
            done.add(path)
            target = dest / root_abs.name / path.relative_to(root_abs)
            how = _copy_files(path, target, RUN_FILES, dry_run)
            if how == "conflict":
                packed.conflicts.append(target)
                continue
            (packed.copied if how == "copied" else packed.kept).append(target)
            if rec.sweep_dir is not None:
                _copy_files(rec.sweep_dir, target.parent, SWEEP_FILES, dry_run)
    return packed

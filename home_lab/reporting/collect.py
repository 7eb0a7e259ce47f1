"""Collect HOME-lab run directories into records the tables and figures are built from.

A run directory is any folder holding a ``metrics.json`` (training or evaluation, see
``home_lab.train`` and ``home_lab.evaluate``), a ``job_status.json`` (written by the sweep
configs' Hydra callback) or a Hydra ``.hydra/config.yaml``. Reports read only these files: the
runs' ``metrics.json``, their configs and job status; never a checkpoint.

The model kind of a run is the ``"model"`` field of its ``metrics.json`` (one of
:data:`MODEL_KINDS`); a run without one (a failed, stopped or running job) takes the ``kind`` of
the network class its config names (:func:`config_kind`), else it is ``"unknown"``. An
unfinished training run's record says how far its CSV log shows it got (:func:`progress`).
"""

from __future__ import annotations

import os
from dataclasses import dataclass, field
from datetime import UTC, datetime
from pathlib import Path
from typing import Any, Final

import pandas as pd
from hydra.utils import get_class
from omegaconf import DictConfig, ListConfig, OmegaConf
from omegaconf.errors import OmegaConfBaseException

from home_lab.io import read_json
from home_lab.metrics.rules import rules_name
from home_lab.reporting.job_status import STATUS_FILE

#: The ``"model"`` values of ``metrics.json`` the tables and figures know.
MODEL_KINDS: Final = ("heatmap", "scalar_bottleneck", "regression", "completion",
                      "constant_velocity")  # fmt: skip


class ReportError(ValueError):
    """A run directory holds a file the report cannot read (names the file and field)."""


@dataclass
class RunRecord:
    """One training or evaluation run, as the report sees it.

    Attributes:
        path: the run directory.
        kind: ``"train"`` or ``"evaluation"``.
        status: ``"ok"`` (metrics.json present), ``"failed"`` (its job raised) or
            ``"incomplete"`` (no metrics.json and no failure recorded: stopped or running).
        error: why it failed or is incomplete, with how far an incomplete training run got
            (None when ok).
        sweep: the ``sweep_name`` of the sweep config that launched it (None outside sweeps).
        model: ``heatmap``, ``scalar_bottleneck``, ``regression``, ``constant_velocity``,
            ``completion`` or ``unknown``.
        num_modes: K of a regression head (None otherwise).
        data: data name (``synth``, ``synth_av2``, ``argoverse1``, ``argoverse2``).
        rules: the metric rules of its numbers: the ``"rules"`` of its metrics.json, else
            those of its data set (:data:`home_lab.metrics.rules.DATA_SETS`); None if unknown.
        seed: the run's seed (None if unknown).
        git: code version recorded by the run (``unknown`` if none).
        overrides: the command-line overrides that made it.
        metrics: the parsed metrics.json ({} unless ok).
        train_run: for an evaluation, the training run directory it evaluated.
        evaluations: for a training run, the evaluations of its checkpoints.
        sweep_dir: the Hydra sweep folder (holding ``multirun.yaml``) of a multirun job.
        started: when its sweep job started (``job_status.json``: ``YYYY-MM-DD HH:MM:SS UTC``).
        scale: what the run's preset sets, in physical units (see :func:`describe_scale`).
        train_samples: distinct training samples (``data.max_train_samples``, else the
            synthetic world's ``data.source.n_train``; None when neither is known).
        val_samples: val sequences its val metrics cover (the synthetic world's
            ``data.source.n_val``; None when unknown).
    """

    path: Path
    kind: str
    status: str
    error: str | None = None
    sweep: str | None = None
    model: str = "unknown"
    num_modes: int | None = None
    data: str = "unknown"
    rules: str | None = None
    seed: int | None = None
    git: str = "unknown"
    overrides: list[str] = field(default_factory=list)
    metrics: dict[str, Any] = field(default_factory=dict)
    train_run: Path | None = None
    evaluations: list[RunRecord] = field(default_factory=list)
    sweep_dir: Path | None = None
    scale: str | None = None
    train_samples: int | None = None
    val_samples: int | None = None
    started: str | None = None

    @property
    def ok(self) -> bool:
        return self.status == "ok"

    def label(self) -> str:
        """A short name: the directory relative to the working directory when possible."""
        return short_path(self.path)


def short_path(path: str | Path) -> str:
    """``path`` relative to the working directory when it lies under it, else as given (a
    report names its runs the same way whether a command gave them absolute or not)."""
    try:
        return str(Path(path).resolve().relative_to(Path.cwd().resolve()))
    except ValueError:
        return str(path)


def _read_json(path: Path) -> dict[str, Any]:
    try:
        obj = read_json(path)
    except ValueError as exc:
        raise ReportError(str(exc)) from exc
    if not isinstance(obj, dict):
        raise ReportError(f"{path}: expected a JSON object at the top level")
    return obj


def _load_config(run: Path) -> DictConfig | None:
    for name in ("config.yaml", ".hydra/config.yaml"):
        path = run / name
        if path.is_file():
            cfg = OmegaConf.load(path)
            if not isinstance(cfg, DictConfig):
                raise ReportError(f"{path}: expected a mapping at the top level")
            return cfg
    return None


def _find(node: Any, key: str) -> Any:
    """The first value of ``key`` in a config subtree (depth first, interpolations resolved;
    a value that does not resolve outside its Hydra job is skipped), None if absent."""
    if isinstance(node, DictConfig):
        items: list[Any] = list(node.keys())
    elif isinstance(node, ListConfig):
        items = list(range(len(node)))
    else:
        return None
    for k in items:
        try:
            child = node[k]
        except OmegaConfBaseException:
            continue
        found = child if k == key else _find(child, key)
        if found is not None:
            return found
    return None


def describe_config(cfg: DictConfig) -> dict[str, Any]:
    """Regression K (``num_modes`` under ``model``), data name, seed and sweep of a run config."""
    num_modes = _find(cfg.get("model"), "num_modes")
    data = cfg.get("data")
    seed = cfg.get("seed")
    return {
        "num_modes": int(num_modes) if isinstance(num_modes, int) else None,
        "data": str(data.get("name", "unknown")) if isinstance(data, DictConfig) else "unknown",
        "seed": int(seed) if isinstance(seed, int) else None,
        "sweep": cfg.get("sweep_name"),
        "scale": describe_scale(cfg),
        "train_samples": _first_int(cfg, ("data.max_train_samples", "data.source.n_train")),
        "val_samples": _first_int(cfg, ("data.source.n_val",)),
    }


def _first_int(cfg: DictConfig, keys: tuple[str, ...]) -> int | None:
    """The first of ``keys`` that holds an int in ``cfg`` (None if none does)."""
    for key in keys:
        value = OmegaConf.select(cfg, key, default=None, throw_on_resolution_failure=False)
        if isinstance(value, int):
            return value
    return None


def describe_scale(cfg: DictConfig) -> str | None:
    """What a run's preset sets, in physical units: ``preset=demo: raster 112 px at 1.0 m/px,
    width 0.25, target sigma 2.0 m, sampling at 0.25 m/px, world 800/200/200, 3 epochs,
    MultiStepLR per epoch (x0.5 at 2)``."""
    try:
        preset = OmegaConf.select(cfg, "preset.name")
        if preset is None:
            return None
        parts = []
        size, res = (
            OmegaConf.select(cfg, "raster.size_px"),
            OmegaConf.select(cfg, "raster.resolution_m"),
        )
        if size is not None:
            parts.append(f"raster {size} px at {res} m/px")
        width = OmegaConf.select(cfg, "preset.width_mult")
        if width is not None:
            parts.append(f"width {width}")
        sigma = OmegaConf.select(cfg, "head.sigma_m")
        if sigma is not None:
            parts.append(f"target sigma {sigma} m")
        sample = OmegaConf.select(cfg, "sampler.sample_resolution_m")
        if sample is not None:
            parts.append(f"sampling at {sample} m/px")
        n = [OmegaConf.select(cfg, f"data.source.n_{s}") for s in ("train", "val", "test")]
        if all(v is not None for v in n):
            parts.append("world " + "/".join(str(v) for v in n))
        epochs = OmegaConf.select(cfg, "trainer.max_epochs")
        if epochs is not None:
            parts.append(f"{epochs} epochs")
        schedule = describe_schedule(cfg)
        if schedule is not None:
            parts.append(schedule)
    except OmegaConfBaseException:
        return None
    return f"preset={preset}: " + ", ".join(parts)


def describe_schedule(cfg: DictConfig) -> str | None:
    """A run's learning-rate schedule: its scheduler's class, when it steps, and its factor and
    milestones where it has them (``MultiStepLR per epoch (x0.5 at 3/6/9/13)``); None if the
    model has none (constant velocity)."""
    target = OmegaConf.select(cfg, "model.scheduler._target_")
    if not isinstance(target, str):
        return None
    interval = OmegaConf.select(cfg, "model.scheduler_interval", default="epoch")
    text = f"{target.rsplit('.', 1)[-1]} per {interval}"
    milestones = OmegaConf.select(cfg, "model.scheduler.milestones")
    if milestones is not None:
        gamma = OmegaConf.select(cfg, "model.scheduler.gamma", default=0.1)
        text += f" (x{gamma} at {'/'.join(str(m) for m in milestones)})"
    return text


def read_log(run: Path) -> pd.DataFrame | None:
    """The run directory's ``logs/metrics.csv`` (None if absent or empty)."""
    path = run / "logs" / "metrics.csv"
    if not path.is_file():
        return None
    frame = pd.read_csv(path)
    return None if frame.empty else frame


def config_kind(cfg: DictConfig) -> str | None:
    """The model kind a run's config builds: the ``kind`` of its network class
    (``model.net._target_``), or of its head's class where the network's kind is its head's
    (HomeModel); None when the config names no importable class with a known kind."""
    for key in ("model.net._target_", "model.net.head._target_"):
        target = OmegaConf.select(cfg, key, default=None, throw_on_resolution_failure=False)
        if not isinstance(target, str):
            continue
        try:
            kind = getattr(get_class(target), "kind", None)
        except (ImportError, ValueError, AttributeError):
            continue
        if isinstance(kind, str) and kind in MODEL_KINDS:
            return kind
    return None


def progress(run: Path, cfg: DictConfig) -> str:
    """How far an unfinished training run got, from its CSV log: ``2 of 16 epochs validated,
    training step 2,829 of 16,000 logged (log written 2026-12-17 19:05 UTC)``. The steps of an
    epoch are read off its first validation row (logged at the epoch's last step)."""
    frame = read_log(run)
    if frame is None:
        return "nothing logged yet (logs/metrics.csv)"
    val_cols = [c for c in frame.columns if c.startswith("val/")]
    val = frame.dropna(subset=val_cols, how="all") if val_cols else frame.iloc[:0]
    planned = _first_int(cfg, ("trainer.max_epochs",))
    epochs = val["epoch"].nunique()
    text = f"{epochs} of {planned} epochs validated" if planned else f"{epochs} epochs validated"
    if "train/loss" in frame and frame["train/loss"].notna().any():
        text += f", training step {int(frame.dropna(subset=['train/loss'])['step'].max()):,}"
        if planned and len(val):
            first = val.iloc[0]
            text += f" of {planned * round((first['step'] + 1) / (first['epoch'] + 1)):,}"
        text += " logged"
    written = datetime.fromtimestamp((run / "logs" / "metrics.csv").stat().st_mtime, UTC)
    return text + f" (log written {written:%Y-%m-%d %H:%M} UTC)"


def _status(
    run: Path, job: dict[str, Any], has_metrics: bool, train_cfg: DictConfig | None
) -> tuple[str, str | None, list[str]]:
    """(status, why it is not ok, the job's overrides); ``job``: the run's ``job_status.json``
    (empty if it has none); ``train_cfg``: a training run's config (its unfinished record says
    how far it got)."""
    status_file = run / STATUS_FILE
    overrides = [str(o) for o in job.get("overrides", [])]
    failed = job.get("status") == "FAILED"
    error = str(job.get("error") or "job failed (no message)")
    log = run / "logs" / "metrics.csv"
    rerun = failed and log.is_file() and log.stat().st_mtime > status_file.stat().st_mtime
    if failed and not rerun:
        return "failed", error, overrides
    if has_metrics:
        return "ok", None, overrides
    why = "no metrics.json: running or stopped"
    if rerun:  # a job rerun by code that did not mark it running (see job_status)
        why += f"; an earlier attempt failed ({error}) and the run has logged since"
    if job.get("started"):
        why += f"; its job started {job['started']}"
    if train_cfg is not None:
        why += f"; {progress(run, train_cfg)} (resume=true continues it from last.ckpt)"
    return "incomplete", why, overrides


def read_run(run: Path) -> RunRecord:
    """The record of one run directory (raises ReportError on unreadable files)."""
    metrics_path = run / "metrics.json"
    metrics = _read_json(metrics_path) if metrics_path.is_file() else {}
    cfg = _load_config(run)
    task = metrics.get("kind") or (cfg is not None and cfg.get("task_name"))
    kind = "evaluation" if task in ("evaluation", "evaluate") else "train"
    trains = kind == "train" and cfg is not None and cfg.get("task_name", "train") == "train"
    train_cfg = cfg if trains else None
    job = _read_json(run / STATUS_FILE) if (run / STATUS_FILE).is_file() else {}
    status, error, overrides = _status(run, job, bool(metrics), train_cfg)
    rec = RunRecord(path=run, kind=kind, status=status, error=error, overrides=overrides)
    if (run.parent / "multirun.yaml").is_file():
        rec.sweep_dir = run.parent
    rec.started = str(job.get("started") or "") or None
    if status == "ok":
        rec.metrics = metrics
    if cfg is not None:
        for key, value in describe_config(cfg).items():
            setattr(rec, key, value)
    rec.model = str(metrics.get("model") or (cfg is not None and config_kind(cfg)) or "unknown")
    if rec.model != "regression":
        rec.num_modes = None
    if isinstance(metrics.get("num_modes"), int):
        rec.num_modes = int(metrics["num_modes"])
    if kind == "evaluation":
        rec.data = str(metrics.get("data", rec.data))
        rec.git = str(metrics.get("git", "unknown"))
        if metrics.get("train_run"):
            rec.train_run = Path(str(metrics["train_run"]))
        elif metrics.get("checkpoint"):
            rec.train_run = Path(str(metrics["checkpoint"])).parent.parent
    if isinstance(metrics.get("seed"), int):
        rec.seed = int(metrics["seed"])
    if isinstance(metrics.get("model_seed"), int):  # an evaluation: its model's (else above,
        rec.seed = int(metrics["model_seed"])  # the evaluator's; its training run's if found)
    rec.overrides = [str(o) for o in metrics.get("overrides", [])] or rec.overrides
    recorded = metrics.get("rules")
    rec.rules = str(recorded) if isinstance(recorded, str) else rules_name(rec.data)
    return rec


def moved_path(rec: RunRecord, recorded: str | Path) -> Path | None:
    """Where a path that run ``rec`` recorded lies now if it kept its place beside ``rec``
    (the tree holding both was moved: a packed report, :mod:`home_lab.reporting.pack`), by
    the run folder ``rec`` recorded as its own; None when it recorded none."""
    run_dir = rec.metrics.get("run_dir")
    if not run_dir:
        return None
    return Path(os.path.normpath(rec.path / os.path.relpath(recorded, str(run_dir))))


def recorded_path(rec: RunRecord, recorded: str | Path) -> Path:
    """A path that run ``rec`` recorded (an evaluation's ``calibration_from``, say), where it
    lies now: beside ``rec`` when it is there (:func:`moved_path`), else where recorded."""
    moved = moved_path(rec, recorded)
    return moved if moved is not None and moved.exists() else Path(recorded)


def _is_run_dir(path: Path) -> bool:
    return any((path / n).is_file() for n in ("metrics.json", STATUS_FILE, ".hydra/config.yaml"))


def collect_runs(roots: list[Path]) -> list[RunRecord]:
    """Every run under ``roots`` (sorted by path); evaluations attached to their training run.

    Args:
        roots: folders to search recursively (missing ones are skipped).

    Returns:
        All records, training runs first; each training run lists its evaluations.
    """
    dirs: set[Path] = set()
    for root in roots:
        if not root.exists():
            continue
        candidates = [root, *(p.parent for p in root.rglob("*.json"))]
        candidates += [p.parent.parent for p in root.rglob(".hydra/config.yaml")]
        dirs.update(d.resolve() for d in candidates if _is_run_dir(d))
    records = [read_run(d) for d in sorted(dirs)]
    by_path = {r.path.resolve(): r for r in records if r.kind == "train"}
    for rec in records:
        if rec.kind == "evaluation" and rec.train_run is not None:
            # first where the training run lies beside the evaluation now (a moved or packed
            # tree: a packed copy read beside its original keeps its own evaluations)
            moved = moved_path(rec, rec.train_run)
            train = None if moved is None else by_path.get(moved.resolve())
            if train is None:
                train = by_path.get(rec.train_run.resolve())
            rec.train_run = rec.train_run if train is None else train.path
            if train is not None:
                train.evaluations.append(rec)
                rec.sweep = rec.sweep or train.sweep
                # the model's seed: an evaluation records its own (the evaluator's, 0 unless set)
                rec.seed = train.seed if train.seed is not None else rec.seed
                if rec.model == "unknown":
                    rec.model = train.model
                rec.num_modes = rec.num_modes or train.num_modes
    records.sort(key=lambda r: (r.kind != "train", str(r.path)))
    return records

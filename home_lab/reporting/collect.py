"""Collect HOME-lab run directories into records the tables and figures are built from.

A run directory is any folder holding a ``metrics.json`` (training or evaluation, see
``home_lab.train`` and ``home_lab.evaluate``), a ``job_status.json`` (written by the sweep
configs' Hydra callback) or a Hydra ``.hydra/config.yaml``. Reports read only these files: the
runs' ``metrics.json``, their configs and job status; never a checkpoint.
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from omegaconf import DictConfig, OmegaConf

from home_lab.reporting.job_status import STATUS_FILE

HEAD_NAMES = {
    "HeatmapHead": "heatmap",
    "ScalarBottleneckHead": "scalar_bottleneck",
    "RegressionHead": "regression",
}
MODEL_NAMES = {
    "ConstantVelocityForecaster": "constant_velocity",
    "TrajectoryCompletion": "completion",
}


class ReportError(ValueError):
    """A run directory holds a file the report cannot read (names the file and field)."""


@dataclass
class RunRecord:
    """One training or evaluation run, as the report sees it.

    Attributes:
        path: the run directory.
        kind: ``"train"`` or ``"evaluation"``.
        status: ``"ok"`` (metrics.json present), ``"failed"`` (its job raised) or
            ``"incomplete"`` (no metrics.json and no failure recorded: killed or running).
        error: why it failed or is incomplete (None when ok).
        sweep: the ``sweep_name`` of the sweep config that launched it (None outside sweeps).
        model: ``heatmap``, ``scalar_bottleneck``, ``regression``, ``constant_velocity``,
            ``completion`` or ``unknown``.
        num_modes: K of a regression head (None otherwise).
        data: data name (``synth``, ``argoverse1``, ``argoverse2``).
        seed: the run's seed (None if unknown).
        git: code version recorded by the run (``unknown`` if none).
        overrides: the command-line overrides that made it.
        metrics: the parsed metrics.json ({} unless ok).
        train_run: for an evaluation, the training run directory it evaluated.
        evaluations: for a training run, the evaluations of its checkpoints.
        sweep_dir: the Hydra sweep folder (holding ``multirun.yaml``) of a multirun job.
    """

    path: Path
    kind: str
    status: str
    error: str | None = None
    sweep: str | None = None
    model: str = "unknown"
    num_modes: int | None = None
    data: str = "unknown"
    seed: int | None = None
    git: str = "unknown"
    overrides: list[str] = field(default_factory=list)
    metrics: dict[str, Any] = field(default_factory=dict)
    train_run: Path | None = None
    evaluations: list[RunRecord] = field(default_factory=list)
    sweep_dir: Path | None = None

    @property
    def ok(self) -> bool:
        return self.status == "ok"

    def label(self) -> str:
        """A short name: the directory relative to the working directory when possible."""
        try:
            return str(self.path.resolve().relative_to(Path.cwd().resolve()))
        except ValueError:
            return str(self.path)


def _read_json(path: Path) -> dict[str, Any]:
    try:
        obj = json.loads(path.read_text())
    except json.JSONDecodeError as exc:
        raise ReportError(f"{path}: not valid JSON ({exc})") from exc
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


def _class_name(node: Any) -> str:
    target = node.get("_target_", "") if isinstance(node, DictConfig) else ""
    return str(target).rsplit(".", 1)[-1]


def describe_config(cfg: DictConfig) -> dict[str, Any]:
    """Model name, regression K, data name, seed and sweep name of a (raw) run config."""
    model_cfg = cfg.get("model")
    model = MODEL_NAMES.get(_class_name(model_cfg), "unknown")
    num_modes = None
    if model == "unknown" and isinstance(model_cfg, DictConfig):
        head = model_cfg.get("head")
        head_cfg = cfg.get("head") if not isinstance(head, DictConfig) else head
        model = HEAD_NAMES.get(_class_name(head_cfg), "unknown")
        if model == "regression" and isinstance(head_cfg, DictConfig):
            num_modes = int(head_cfg.get("num_modes", 6))
    data = cfg.get("data")
    seed = cfg.get("seed")
    return {
        "model": model,
        "num_modes": num_modes,
        "data": str(data.get("name", "unknown")) if isinstance(data, DictConfig) else "unknown",
        "seed": int(seed) if isinstance(seed, int) else None,
        "sweep": cfg.get("sweep_name"),
    }


def _status(run: Path, has_metrics: bool) -> tuple[str, str | None, list[str]]:
    status_file = run / STATUS_FILE
    job = _read_json(status_file) if status_file.is_file() else {}
    overrides = [str(o) for o in job.get("overrides", [])]
    if job.get("status") == "FAILED":
        return "failed", str(job.get("error") or "job failed (no message)"), overrides
    if has_metrics:
        return "ok", None, overrides
    return "incomplete", "no metrics.json (the job was killed or has not finished)", overrides


def read_run(run: Path) -> RunRecord:
    """The record of one run directory (raises ReportError on unreadable files)."""
    metrics_path = run / "metrics.json"
    metrics = _read_json(metrics_path) if metrics_path.is_file() else {}
    status, error, overrides = _status(run, bool(metrics))
    kind = "evaluation" if metrics.get("kind") == "evaluation" else "train"
    rec = RunRecord(path=run, kind=kind, status=status, error=error, overrides=overrides)
    if (run.parent / "multirun.yaml").is_file():
        rec.sweep_dir = run.parent
    if status == "ok":
        rec.metrics = metrics
    cfg = _load_config(run)
    if cfg is not None:
        for key, value in describe_config(cfg).items():
            setattr(rec, key, value)
    if kind == "evaluation":
        rec.model = str(metrics.get("model", rec.model))
        rec.data = str(metrics.get("data", rec.data))
        rec.git = str(metrics.get("git", "unknown"))
        if metrics.get("train_run"):
            rec.train_run = Path(str(metrics["train_run"]))
        elif metrics.get("checkpoint"):
            rec.train_run = Path(str(metrics["checkpoint"])).parent.parent
    if isinstance(metrics.get("seed"), int):
        rec.seed = int(metrics["seed"])
    rec.overrides = [str(o) for o in metrics.get("overrides", [])] or rec.overrides
    return rec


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
            train = by_path.get(rec.train_run.resolve())
            if train is not None:
                train.evaluations.append(rec)
                rec.sweep = rec.sweep or train.sweep
                rec.seed = rec.seed if rec.seed is not None else train.seed
                if rec.model == "unknown":
                    rec.model = train.model
                rec.num_modes = rec.num_modes or train.num_modes
    records.sort(key=lambda r: (r.kind != "train", str(r.path)))
    return records

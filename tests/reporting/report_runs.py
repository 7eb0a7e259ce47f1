"""Hand-written run directories in the formats of home_lab.train and home_lab.evaluate, and
helpers to run the Hydra entry points in-process and find their documented commands."""

from __future__ import annotations

import json
import re
import shlex
import sys
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
import yaml

REPO = Path(__file__).resolve().parents[2]

HEADS = {
    "heatmap": "home_lab.models.heads.HeatmapHead",
    "scalar_bottleneck": "home_lab.models.heads.ScalarBottleneckHead",
    "regression": "home_lab.models.heads.RegressionHead",
}
SAMPLERS = ("nms", "kmeans", "mr", *(f"fde_L{i}" for i in range(8)))


def write_train_run(
    run: Path,
    head: str,
    sweep: str | None,
    seed: int,
    val: dict[str, float] | None,
    num_modes: int = 6,
    error: str | None = None,
) -> Path:
    """A training run: config.yaml (resolved, the layout of conf/config.yaml: the network
    under ``model.net``, its head under ``model.net.head``), metrics.json unless it failed,
    job_status.json. The report reads the model kind from metrics.json (``"model"``), and from
    the config's head class when there is none (a failed job)."""
    run.mkdir(parents=True)
    head_cfg: dict[str, Any] = {"_target_": HEADS[head], "_partial_": True}
    if head == "regression":
        head_cfg["num_modes"] = num_modes
    cfg = {
        "seed": seed,
        "sweep_name": sweep,
        "data": {"name": "synth"},
        "head": head_cfg,
        "model": {
            "_target_": "home_lab.lit_module.HomeLitModule",
            "net": {"_target_": "home_lab.models.home.HomeModel", "head": head_cfg},
        },
    }
    (run / "config.yaml").write_text(yaml.safe_dump(cfg))
    overrides = [f"head={head}", f"seed={seed}", f"+sweep={sweep}"]
    status = {"status": "FAILED" if error else "COMPLETED", "error": error, "overrides": overrides}
    (run / "job_status.json").write_text(json.dumps(status))
    if error is None:
        assert val is not None
        metrics = {
            "model": head,
            "val": {f"val/{k}": v for k, v in val.items()},
            "seed": seed,
            "overrides": overrides,
            "best_checkpoint": "",
            "epochs": 1,
            "global_step": 2,
        }
        (run / "metrics.json").write_text(json.dumps(metrics))
    return run


def sampler_metrics(rng: np.random.Generator, k_max: int = 10) -> dict[str, Any]:
    """One sampler's metrics in the evaluation contract, random but plausible."""
    out: dict[str, Any] = {}
    for key in (
        "minADE_1",
        "minFDE_1",
        "minADE_6",
        "minFDE_6",
        "p_minADE_6",
        "p_minFDE_6",
        "brier_minFDE_6",
    ):
        out[key] = float(rng.uniform(0.5, 5.0))
    out["MR_1"], out["MR_6"] = float(rng.uniform(0.3, 0.7)), float(rng.uniform(0.02, 0.2))
    mr_k = np.sort(rng.uniform(0.0, 0.7, k_max))[::-1]
    out["MR_k"] = {str(k + 1): float(v) for k, v in enumerate(mr_k)}
    out["minFDE_k"] = {
        str(k + 1): float(v) for k, v in enumerate(np.sort(rng.uniform(0.5, 4, k_max))[::-1])
    }
    headline = [k for k in out if "_k" not in k]
    out["se"] = {k: float(rng.uniform(0.001, 0.02)) for k in headline}
    out["se_vs_mr"] = {k: float(rng.uniform(0.001, 0.02)) for k in headline}
    return out


def write_eval_run(
    run: Path,
    train_run: Path,
    model: str,
    seed: int,
    rng: np.random.Generator,
    labels: tuple[str, ...] = SAMPLERS,
) -> dict[str, Any]:
    """An evaluation run's metrics.json (the evaluation contract); returns it."""
    run.mkdir(parents=True)
    metrics = {
        "kind": "evaluation",
        "checkpoint": str(train_run / "checkpoints" / "best.ckpt"),
        "train_run": str(train_run),
        "run_dir": str(run),
        "model": model,
        "data": "synth",
        "split": "val",
        "num_samples": 40,
        "seed": seed,
        "git": "abc1234",
        "overrides": [f"ckpt_path={train_run}/checkpoints/best.ckpt", "sampler=all"],
        "samplers": {label: sampler_metrics(rng) for label in labels},
        "oracle": {label: sampler_metrics(rng) for label in labels},
        "calibration": {
            "bins": [0.0, 0.25, 0.5, 0.75, 1.0],
            "expected_miss": [0.1, 0.3, 0.6, 0.9],
            "observed_miss": [0.12, 0.25, 0.55, 0.95],
            "count": [10, 12, 8, 10],
        },
        "nll": 3.21,
    }
    (run / "metrics.json").write_text(json.dumps(metrics))
    return metrics


def run_entry_point(main: Callable[[], None], name: str, argv: list[str]) -> None:
    """Call a ``@hydra.main`` entry point in-process as ``python -m <name> <argv>`` would."""
    saved = sys.argv
    sys.argv = [name, *argv]
    try:
        main()
    finally:
        sys.argv = saved


def documented_commands(entry: str, files: tuple[str, ...]) -> list[list[str]]:
    """The arguments of every ``python -m <entry> ...`` line of ``files`` (repository paths):
    code blocks of Markdown, docstring examples, yaml comments; ``\\`` continuations joined,
    ``# comments`` dropped, synopses (``[key=value ...]``) left out, duplicates once."""
    start = re.compile(rf"^\s*(?:#\s*)?(?:\S*/)?python -m {re.escape(entry)}(?=\s|$)(.*)$")
    found: list[list[str]] = []
    for name in files:
        text = re.sub(r"\\\n\s*", " ", (REPO / name).read_text())
        for line in text.splitlines():
            m = start.match(line)
            if m is None or "..." in m.group(1):  # not a command, or a synopsis
                continue
            args = shlex.split(m.group(1), comments=True)
            if args not in found:
                found.append(args)
    return found


def set_run_data(run: Path, data: str, **metrics: Any) -> Path:
    """Move a run written above onto data set ``data`` (its config's ``data.name`` and an
    evaluation's ``"data"``) and set top-level ``metrics.json`` fields (e.g. ``rules``,
    ``model``, ``split``)."""
    cfg_path = run / "config.yaml"
    if cfg_path.is_file():
        cfg = yaml.safe_load(cfg_path.read_text())
        cfg["data"] = {"name": data}
        cfg_path.write_text(yaml.safe_dump(cfg))
    metrics_path = run / "metrics.json"
    if metrics_path.is_file():
        found = json.loads(metrics_path.read_text())
        if found.get("kind") == "evaluation":
            found["data"] = data
        found.update(metrics)
        metrics_path.write_text(json.dumps(found))
    return run

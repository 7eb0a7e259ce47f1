"""The evaluation run behind ``python -m home_lab.evaluate``: config -> metrics.json."""

from __future__ import annotations

from collections.abc import Callable, Iterable
from pathlib import Path
from typing import Any

import numpy as np
import torch
from hydra.utils import instantiate
from omegaconf import DictConfig, OmegaConf
from torch.utils.data import DataLoader

from home_lab.evaluation.calibration import reliability_figure
from home_lab.evaluation.calibration_map import load_calibration_fit
from home_lab.evaluation.completion import Completion
from home_lab.evaluation.kmeans_fit import (
    CANDIDATES,
    FIT,
    KMeansPowerFit,
    load_kmeans_power_fit,
    power_key,
    resolve_kmeans_power,
)
from home_lab.evaluation.oracle import OracleForecaster
from home_lab.evaluation.runner import EvalResult, Evaluator
from home_lab.evaluation.setup import (
    extend_test_split,
    load_completion,
    load_module,
    merge_train_config,
    resolve_checkpoint,
    train_run_of,
)
from home_lab.evaluation.submission import to_city, write_argoverse1, write_argoverse2
from home_lab.geometry import Grid
from home_lab.io import atomic_path, write_json, write_text
from home_lab.metrics.rules import DEFAULT_RULES, rules_name
from home_lab.samplers.samplers import NMSSampler
from home_lab.synth.oracle import load_oracle
from home_lab.types import AV1_FUTURE_STEPS, AV2_FUTURE_STEPS, Batch
from home_lab.version import code_version

SPLITS = ("train", "val", "test")
#: submission format -> the future steps its official loader accepts
FORMATS = {"argoverse1": AV1_FUTURE_STEPS, "argoverse2": AV2_FUTURE_STEPS}


def _train_config(cfg: DictConfig, overrides: list[str]) -> Path | None:
    """Merge the training run's config into ``cfg``; returns the training run dir or None."""
    ckpt = Path(cfg.ckpt_path)
    choice = cfg.get("train_config", "auto")
    if choice is None:
        return train_run_of(ckpt)
    path = Path(choice) if choice != "auto" else None
    if path is None:
        run = train_run_of(ckpt)
        path = None if run is None else run / "config.yaml"
    elif not path.is_file():
        raise FileNotFoundError(f"train_config: file not found: {path}")
    if path is not None:
        train_cfg = OmegaConf.load(path)
        if not isinstance(train_cfg, DictConfig):
            raise ValueError(f"train_config: {path} must hold a mapping")
        merge_train_config(cfg, train_cfg, overrides)
    return train_run_of(ckpt)


def _references(cfg: DictConfig, grid: Grid | None, source: Any) -> dict[str, OracleForecaster]:
    """The references scored beside the model: the oracle of ``cfg.oracle`` (auto = the
    source's own for this split, the synthetic world's ``oracle.h5``; null = none; or a path),
    and the observable reference ``observable.h5`` beside it where there is one."""
    choice = cfg.get("oracle", "auto")
    if choice is None or grid is None:
        return {}
    if choice == "auto":
        find = getattr(source, "oracle_path", None)  # only the synthetic world has an oracle
        path = None if find is None else find(cfg.split)
        if path is None or not path.is_file():
            return {}
    else:
        path = Path(choice)
    refs = {"oracle": OracleForecaster(load_oracle(path), grid)}
    observable = path.with_name("observable.h5")
    if observable.is_file():
        refs["observable"] = OracleForecaster(load_oracle(observable), grid)
    return refs


def _device(choice: str) -> torch.device:
    if choice == "auto":
        return torch.device("cuda" if torch.cuda.is_available() else "cpu")
    return torch.device(choice)


def _batches(loader: DataLoader, limit: int | None, device: torch.device) -> Any:
    for i, batch in enumerate(loader):
        if limit is not None and i >= limit:
            return
        yield batch.to_device(device)


def save_predictions(path: Path, result: EvalResult) -> None:
    """``predictions.npz``: ``<label>__<field>`` arrays (see Evaluator._keep)."""
    arrays = {
        f"{label}__{name}": np.concatenate(parts)
        for label, fields in result.predictions.items()
        for name, parts in fields.items()
    }
    with atomic_path(path, suffix=".npz") as tmp:
        np.savez_compressed(tmp, allow_pickle=False, **arrays)  # type: ignore[arg-type]


def write_submission(
    cfg: DictConfig, fmt: str, result: EvalResult, datamodule: Any, run_dir: Path
) -> Path:
    """Write the ``fmt`` submission file from the kept forecasts of ``submission.sampler``."""
    label = cfg.submission.sampler
    if label not in result.predictions and len(result.predictions) == 1:
        label = next(iter(result.predictions))  # a model with one forecast (regression, CV)
    kept = result.predictions.get(label)
    if kept is None:
        raise ValueError(
            f"submission.sampler: no forecasts labelled {label!r}; labels: "
            f"{sorted(result.predictions) or 'none'}"
        )
    get = {k: np.concatenate(v) for k, v in kept.items()}
    city = to_city(get["traj"], get["origin"], get["heading"])
    ids = [str(s) for s in get["seq_id"]]
    if fmt == "argoverse1":
        return write_argoverse1(run_dir / "submission_av1.h5", ids, city, get["prob"])
    ds = datamodule.dataset(cfg.split)
    samples = (ds.sample(i) for i in range(len(ds)))
    focal = {s.seq_id: s.track_ids[0] for s in samples}  # row 0 is the focal track
    tracks = [focal[s] for s in ids]
    return write_argoverse2(run_dir / "submission_av2.parquet", ids, tracks, city, get["prob"])


def submission_format(cfg: DictConfig) -> str | None:
    """The submission format asked for: null, ``argoverse1`` / ``argoverse2``, or ``auto``
    resolved to the data set's own (its metric rules' name: :mod:`home_lab.metrics.rules`;
    None for a data set without one). Refuses a format whose official loader would reject
    this data set's forecasts (their horizon) before anything runs."""
    fmt = cfg.submission.format
    if fmt == "auto":
        fmt = rules_name(str(OmegaConf.select(cfg, "data.name")))
    if fmt is not None and fmt not in FORMATS:
        raise ValueError(
            f"submission.format: expected null, auto or one of {list(FORMATS)}, got {fmt!r}"
        )
    if fmt is not None and int(cfg.data.num_future) != FORMATS[fmt]:
        if cfg.submission.format == "auto":
            return None  # auto: no submission this data set's official loader would take
        raise ValueError(
            f"submission.format={fmt}: its loader takes {FORMATS[fmt]} future steps, but this "
            f"data set's forecasts have data.num_future = {cfg.data.num_future}"
        )
    return None if fmt is None else str(fmt)


def _kmeans_power(
    cfg: DictConfig, module: Any, source: str | None, batches: Callable[[], Iterable[Batch]]
) -> dict[str, Any] | None:
    """Resolve the sampler's KMeans power in ``cfg`` (in place) to a number; returns the
    ``kmeans_power_fit`` entry of metrics.json: the fit made here (``sampler.kmeans_power=fit``
    on a val split: a first pass over ``batches()``), ``{"power", "from"}`` when the power
    came from ``calibration_from``, or None (a given number, or no heatmap to sample)."""
    key = power_key(cfg.sampler)
    if key is None:
        return None
    value = cfg.sampler[key]
    if not module.has_heatmap:  # the power is never used; "fit" has nothing to fit on
        cfg.sampler[key] = 1.0 if value == FIT else value
        return None
    fitted = None if source is None else load_kmeans_power_fit(source)
    power = resolve_kmeans_power(value, str(cfg.split), fitted, source)
    if power is not None:
        cfg.sampler[key] = power
        return None if value != FIT else {"power": power, "from": str(source)}
    s, grid = cfg.sampler, module.forecaster.heatmap_grid
    assert grid is not None
    fit = KMeansPowerFit(
        int(s.k), grid.resolution_m, int(s.get("kmeans_iterations", s.get("iterations", 10))),
        float(s.radius_m), list(cfg.evaluation.get("kmeans_power_candidates", CANDIDATES)),
    )  # fmt: skip
    module.sampler = NMSSampler(int(s.k), grid.resolution_m, float(s.radius_m))  # cheapest
    with torch.no_grad():
        for batch in batches():
            ok = batch.labelled
            if ok.any():
                heat = module.forecasts(batch, int(s.k)).heatmap
                fit.add(heat[ok], batch.future[ok][:, -1].float())
    result = fit.result()
    cfg.sampler[key] = result["power"]
    return result


def evaluate(cfg: DictConfig, overrides: list[str]) -> dict[str, Any]:
    """Run the evaluation of ``cfg``; writes the run dir's files, returns metrics.json.

    A split whose samples carry futures is scored (Argoverse 2 and the synthetic worlds
    publish their test futures, so their test split is scored like val). With
    ``submission.format=auto`` (the default) the data set's submission file is also written
    when the split holds samples without a future (Argoverse 1's test_obs, an Argoverse 2
    test split without labels), which nothing here can score; an explicit format always
    writes it.
    """
    if cfg.split not in SPLITS:
        raise ValueError(f"split: expected one of {SPLITS}, got {cfg.split!r}")
    fmt = submission_format(cfg)
    source = cfg.get("calibration_from")
    fitted = None if source is None else load_calibration_fit(source)  # fail before the pass
    OmegaConf.set_struct(cfg, False)
    cfg.ckpt_path = str(resolve_checkpoint(cfg.ckpt_path))
    if cfg.completion_ckpt is not None:
        cfg.completion_ckpt = str(resolve_checkpoint(cfg.completion_ckpt, "completion_ckpt"))
    train_run = _train_config(cfg, overrides)
    extend_test_split(cfg)  # test_scenes=N: a larger test split of the same world
    run_dir = Path(cfg.run_dir)
    run_dir.mkdir(parents=True, exist_ok=True)
    module = load_module(cfg, Path(cfg.ckpt_path))
    device = _device(cfg.device)
    module.to(device)
    datamodule = instantiate(cfg.data)
    datamodule.prepare_split(cfg.split)
    loader = datamodule.loader(cfg.split, pin_memory=device.type == "cuda")
    power_fit = _kmeans_power(
        cfg, module, source, lambda: _batches(loader, cfg.limit_batches, device)
    )
    write_text(run_dir / "config.yaml", OmegaConf.to_yaml(cfg, resolve=True))
    sampler = instantiate(cfg.sampler)
    ev_cfg = cfg.evaluation
    mlp = load_completion(cfg.completion_ckpt, cfg.data.num_history, cfg.data.num_future)
    completion = Completion(
        None if mlp is None else mlp.to(device),
        future_steps=cfg.data.num_future,
        step_s=ev_cfg.step_s,
        fallback=cfg.completion_fallback,
        pin_endpoint=bool(cfg.get("completion_pin_endpoint", True)),
    )
    keep = [] if fmt is None else [cfg.submission.sampler if module.has_heatmap else "*"]
    keep = ["*"] if cfg.save_predictions else keep  # (a model without a heatmap: one label)
    evaluator = Evaluator(
        module, completion, sampler, ks=list(ev_cfg.ks), k_max=ev_cfg.k_max,
        probability_radius_m=ev_cfg.probability_radius_m,
        calibration_label=ev_cfg.calibration_label, calibration_bins=ev_cfg.calibration_bins,
        references=_references(cfg, module.forecaster.heatmap_grid, datamodule.source),
        keep=keep,
        exact_curve=bool(ev_cfg.get("exact_curve", False)),
        calibration_binning=str(ev_cfg.get("calibration_binning", "quantile")),
        calibration_fit=fitted, calibration_source=str(source),
        rules=rules_name(str(OmegaConf.select(cfg, "data.name"))) or DEFAULT_RULES,
    )  # fmt: skip
    result = evaluator.run(_batches(loader, cfg.limit_batches, device))
    out = metrics_json(cfg, overrides, module, train_run, completion, result)
    out["kmeans_power_fit"] = power_fit
    write_json(run_dir / "metrics.json", out)
    if result.calibration is not None:
        reliability_figure(
            result.calibration, run_dir / "calibration.png", after=result.calibration_after
        )
    if cfg.save_predictions:
        save_predictions(run_dir / "predictions.npz", result)
    unlabelled = result.num_samples - result.num_labelled
    if fmt is not None and (cfg.submission.format != "auto" or unlabelled > 0):
        path = write_submission(cfg, fmt, result, datamodule, run_dir)
        print(f"evaluate: {unlabelled} of {result.num_samples} samples have no future; "
              f"submission written to {path}")  # fmt: skip
    return out


def _model_seed(train_run: Path | None) -> int | None:
    """The seed the checkpoint was trained with: its training run's ``config.yaml``."""
    if train_run is None:
        return None
    seed = OmegaConf.select(OmegaConf.load(train_run / "config.yaml"), "seed")
    return seed if isinstance(seed, int) else None


def metrics_json(
    cfg: DictConfig,
    overrides: list[str],
    module: Any,
    train_run: Path | None,
    completion: Completion,
    result: EvalResult,
) -> dict[str, Any]:
    """The ``metrics.json`` object (see the contract in home_lab/evaluation/__init__.py).

    ``rules`` names the metric rules of the data set (``argoverse1`` for ``argoverse1`` and
    ``synth``, ``argoverse2`` for ``argoverse2`` and ``synth_av2``; null for a data name
    :data:`home_lab.metrics.rules.DATA_SETS` does not know): the reports refuse a run whose
    rules are not their table's.
    """
    data = str(OmegaConf.select(cfg, "data.name"))
    return {
        "kind": "evaluation",
        "checkpoint": str(cfg.ckpt_path),
        "train_run": None if train_run is None else str(train_run),
        "run_dir": str(cfg.run_dir),  # with train_run: finds the training run of a moved tree
        "model": module.kind,
        "data": data,
        "rules": rules_name(data),
        "split": str(cfg.split),
        "num_samples": result.num_samples,
        "num_labelled": result.num_labelled,
        "seed": int(cfg.seed),  # the evaluator's
        "model_seed": _model_seed(train_run),  # the training run's (null: no config.yaml)
        "git": code_version(),
        "overrides": list(overrides),
        "completion": completion.name,
        "completion_pinned": completion.pin_endpoint,
        "sampler_config": OmegaConf.to_container(cfg.sampler, resolve=True),
        "samplers": result.samplers,
        "oracle": result.references.get("oracle"),
        "observable": result.references.get("observable"),
        "calibration": result.calibration,
        "nll": result.nll,
        "heatmap_mass": result.heatmap_mass,
        "calibration_fit": result.calibration_fit,
        "calibration_from": cfg.get("calibration_from"),
        "calibration_after": result.calibration_after,
    }

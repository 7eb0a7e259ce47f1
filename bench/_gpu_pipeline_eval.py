"""The input-pipeline, evaluation and MR-sampler sections of ``bench.gpu`` (rows as in
:mod:`bench._gpu_train`)."""

from __future__ import annotations

import os
import statistics
import time
from collections.abc import Callable
from functools import partial
from typing import Any

import torch

from bench._gpu_train import Budget, Row, Sizes
from bench._model_pipeline import PipelineBench
from bench.bench_evaluate import build, make_batch, timed, with_model_like_heatmaps
from bench.bench_samplers import RES, _best, model_like_maps
from home_lab.evaluation.completion import Completion
from home_lab.evaluation.runner import Evaluator
from home_lab.samplers import AllSamplers, MRSampler, fde_trace, mr_sample, mr_sample_literal


def pipeline(s: Sizes, dev: str, budget: Budget) -> dict[str, Any]:
    """The real data pipeline feeding the train step, against pre-built batches on the device."""
    cuda = dev.startswith("cuda")
    cores = os.cpu_count() or 1
    workers = [w for w in s.workers if w < max(cores, 2)]
    t0 = time.perf_counter()
    bench = PipelineBench(
        s.pipe_batch,
        s.pipe_steps,
        s.preset,
        dev,
        bf16=cuda,
        channels_last=cuda,
        pin_memory=cuda,
        prep_workers=min(8, cores) if cuda else 1,
    )
    setup_s = time.perf_counter() - t0
    times: dict[str, list[float]] = {"prebuilt": [], **{str(w): [] for w in workers}}
    loading: dict[str, float] = {}
    skipped: dict[str, str] = {}
    try:
        for _ in range(s.pipe_rounds):
            times["prebuilt"].append(bench.prebuilt())
            for w in workers:
                reason = budget.skip(10.0)
                if reason:
                    skipped[str(w)] = reason
                    continue
                times[str(w)].append(bench.loader(w))
        for w in workers:
            if not budget.skip(10.0):
                loading[str(w)] = bench.data_only(w)
    finally:
        bench.close()
    return _pipeline_rows(s, times, loading, skipped, setup_s, cuda)


def _pipeline_rows(
    s: Sizes,
    times: dict[str, list[float]],
    loading: dict[str, float],
    skipped: dict[str, str],
    setup_s: float,
    cuda: bool,
) -> dict[str, Any]:
    B = s.pipe_batch
    base = statistics.median(times["prebuilt"])
    rows: list[Row] = [
        {
            "case": "baseline: pre-built batches on the device",
            "workers": None,
            "samples_per_s": B / base,
            "ms_per_step": 1e3 * base,
            "vs_prebuilt": 1.0,
        }
    ]
    needed = None
    for w, ts in times.items():
        if w == "prebuilt":
            continue
        row: Row = {
            "case": f"full pipeline, {w} worker{'' if w == '1' else 's'}",
            "workers": int(w),
        }
        if not ts:
            rows.append({**row, "skipped": skipped.get(w, "not run")})
            continue
        t = statistics.median(ts)
        row.update(samples_per_s=B / t, ms_per_step=1e3 * t, vs_prebuilt=base / t)
        if w in loading:
            row["loading_samples_per_s"] = B / loading[w]
        if needed is None and base / t >= 0.9:
            needed = int(w)
        rows.append(row)
    config = {
        "preset": s.preset,
        "batch": B,
        "steps": s.pipe_steps,
        "rounds": s.pipe_rounds,
        "bf16": cuda,
        "channels_last": cuda,
        "pin_memory": cuda,
        "world_samples": B * (s.pipe_steps + 1),
    }
    summary = [
        f"workers needed for >= 90% of the pre-built speed: "
        f"{needed if needed is not None else 'none of those tried'}",
        f"world generation + preprocessing + model: {setup_s:.1f} s",
    ]
    return {
        "config": config,
        "cases": rows,
        "threshold": 0.9,
        "workers_needed": needed,
        "setup_s": setup_s,
        "summary": summary,
    }


def evaluation(s: Sizes, dev: str, budget: Budget) -> dict[str, Any]:
    """One Evaluator.step per batch: forward + all 11 samplers against forward + MR alone."""
    cuda = dev.startswith("cuda")
    device = torch.device(dev)
    module, cfg = build(s.eval_preset)
    with_model_like_heatmaps(module, seed=0)
    module.to(device)
    res = float(cfg.raster.resolution_m)
    size, ch = int(cfg.raster.size_px), int(cfg.model.net.in_channels)
    B = s.eval_batch
    batches = [make_batch(B, ch, size, i).to_device(device) for i in range(s.eval_batches)]
    rows: list[Row] = []

    def forward() -> None:
        with torch.no_grad():
            for b in batches:
                module.net(b.raster, b.history, b.agent_mask)

    wall, cpu = _best(forward, s.repeats, cuda)
    n = B * len(batches)
    rows.append(
        {
            "case": "forward pass alone",
            "ms_per_sample": 1e3 * wall / n,
            "cpu_ms_per_sample": 1e3 * cpu / n,
            "samples_per_s": n / wall,
        }
    )
    labels: list[str] = []
    for name, sampler in (
        ("baseline: forward + MR alone", MRSampler(6, res)),
        ("forward + all 11 samplers", AllSamplers(6, res)),
    ):
        reason = budget.skip(5.0)
        if reason:
            rows.append({"case": name, "skipped": reason})
            continue
        ev = Evaluator(module, Completion(None, 30), sampler, k_max=10)
        wall, cpu = timed(ev, batches, s.repeats, cuda)
        labels = sorted(ev.scores.summary())
        rows.append(
            {
                "case": name,
                "ms_per_sample": 1e3 * wall / B,
                "cpu_ms_per_sample": 1e3 * cpu / B,
                "samples_per_s": B / wall,
            }
        )
    if "samples_per_s" in rows[1] and "samples_per_s" in rows[-1]:
        for row in rows[1:]:
            row["time_vs_baseline"] = rows[1]["samples_per_s"] / row["samples_per_s"]
    summary = [
        f"{s.eval_preset} preset, batch {B}, {len(batches)} batches, best of "
        f"{s.repeats}; Evaluator.step = forward + sampling at K=6 and K_max=10 + "
        "completion + probabilities + metrics"
    ]
    return {
        "preset": s.eval_preset,
        "batch": B,
        "labels": labels,
        "cases": rows,
        "summary": summary,
    }


def mr_sampler(s: Sizes, dev: str, budget: Budget) -> dict[str, Any]:
    """MR sampler maps/s on the device against the literal MR, and the FDE trace."""
    cuda = dev.startswith("cuda")
    maps = model_like_maps(s.mr_maps, seed=2, device=dev)
    few = maps[: s.literal_maps]
    literal: list[torch.Tensor] = []  # its picks, kept for the comparison (it is slow)
    cases: list[tuple[str, torch.Tensor, Callable[[torch.Tensor], object]]] = [
        ("baseline: literal MR", few, lambda m: literal.append(mr_sample_literal(m, 6, RES))),
        ("MR (ours)", maps, lambda m: mr_sample(m, 6, RES)),
        ("FDE L=0..7, one pass (incl. MR)", maps, lambda m: fde_trace(m, 6, RES, 7)),
    ]
    rows: list[Row] = []
    for name, m, fn in cases:
        reason = budget.skip(5.0)
        if reason:
            rows.append({"case": name, "skipped": reason})
            continue
        wall, _ = _best(partial(fn, m), s.repeats, cuda, warmup=cuda)  # CUDA: kernels, autotune
        rows.append(
            {
                "case": name,
                "maps": int(m.shape[0]),
                "ms_per_map": 1e3 * wall / len(m),
                "maps_per_s": len(m) / wall,
            }
        )
    if not literal:
        literal.append(mr_sample_literal(few, 6, RES))
    same = bool((mr_sample(few, 6, RES) == literal[-1]).all())
    if "maps_per_s" in rows[0]:
        for row in rows:
            if "maps_per_s" in row:
                row["vs_baseline"] = row["maps_per_s"] / rows[0]["maps_per_s"]
    summary = [
        f"288 x 288 model-like maps at {RES} m, K = 6, best of {s.repeats} (after a warm-up "
        f"call on CUDA); MR picks "
        f"the same points as the literal MR on {len(few)} maps: {same}"
    ]
    return {"cases": rows, "same_picks_as_literal": same, "summary": summary}

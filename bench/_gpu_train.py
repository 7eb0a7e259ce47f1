"""The train-step sections of ``bench.gpu`` (precision x memory format, the largest batch,
torch.compile), the sizes of a run and its time budget.

Every section returns a plain dict (its rows and a ``summary``); a case that fails is a row
with ``error``, one skipped (time budget, or not run on this device) a row with ``skipped``.
"""

from __future__ import annotations

import gc
import time
import traceback
from dataclasses import dataclass, replace
from typing import Any

import torch

from bench.bench_model import PRESETS, Case, run_case

Row = dict[str, Any]


@dataclass(frozen=True)
class Sizes:
    """Every size of one run (:data:`GPU` or :data:`SMOKE`)."""

    preset: str  # bench_model.PRESETS: the train step and the pipeline
    eval_preset: str  # bench_evaluate.PRESETS: the same network in its Hydra config
    batch: int  # the train step's batch (the paper's 32)
    steps: int  # timed train steps per case (after one warm-up step)
    max_batch: int  # cap of the doubling search for the largest batch
    search_steps: int  # timed steps per batch of the search
    pipe_batch: int
    pipe_steps: int
    pipe_rounds: int  # interleaved rounds of the pipeline cases (median)
    workers: tuple[int, ...]  # DataLoader worker counts tried
    eval_batch: int
    eval_batches: int
    mr_maps: int  # 288 px maps of the MR timing
    literal_maps: int  # of them, timed with the literal MR (the baseline)
    agree_maps: int  # maps of the sampler agreement checks
    repeats: int  # best-of repeats of the evaluation and sampler timings


GPU = Sizes(
    "paper", "paper", 32, 20, 1024, 5, 32, 12, 2, (0, 1, 2, 4, 8, 12), 32, 4, 512, 16, 16, 3
)
SMOKE = Sizes("cpu", "demo", 2, 1, 4, 1, 2, 1, 1, (0, 1), 2, 1, 2, 1, 2, 1)


class Budget:
    """Wall-clock budget of the whole run: cases started after it is spent are skipped."""

    def __init__(self, seconds: float) -> None:
        self.seconds, self.t0 = seconds, time.perf_counter()

    def left(self) -> float:
        return self.seconds - (time.perf_counter() - self.t0)

    def skip(self, need_s: float = 0.0) -> str | None:
        """The skip reason when less than ``need_s`` seconds are left, else None."""
        if self.left() > need_s:
            return None
        return f"time budget: {self.left():.0f} of {self.seconds:.0f} s left, {need_s:.0f} s needed"


def _free() -> None:
    gc.collect()
    if torch.cuda.is_available():
        torch.cuda.empty_cache()


def timed_case(name: str, case: Case, budget: Budget, need_s: float = 0.0) -> Row:
    """Run one train-step case; a CUDA OOM gives ``fits: False``, another failure ``error``."""
    row: Row = {
        "case": name,
        "batch": case.batch,
        "steps": case.steps,
        "precision": "bf16-mixed" if case.bf16 else "fp32",
        "channels_last": case.channels_last,
        "compile": case.compile,
    }
    reason = budget.skip(need_s)
    if reason:
        return {**row, "skipped": reason}
    t0 = time.perf_counter()
    try:
        r = run_case(case)
    except torch.cuda.OutOfMemoryError as e:
        row.update(fits=False, note=f"CUDA out of memory: {str(e).splitlines()[0][:160]}")
    except Exception as e:  # recorded, and the run goes on
        traceback.print_exc()
        row.update(error=f"{type(e).__name__}: {e}")
    else:
        ms_step = r["ms"] * case.batch
        row.update(
            fits=True,
            samples_per_s=1e3 / r["ms"],
            best_samples_per_s=1e3 / r["best"],
            ms_per_step=ms_step,
            peak_mib=r["peak"],
            params_m=r["params"],
        )
    _free()
    return {**row, "wall_s": time.perf_counter() - t0}


def train_step(s: Sizes, dev: str, budget: Budget) -> dict[str, Any]:
    """Paper-preset train step: precision x memory format at batch 32, then the largest batch."""
    channels = PRESETS[s.preset][0]
    base = Case("", "home", s.preset, False, s.batch, s.steps, dev, False)
    cases = [
        (f"floor: one 3x3 conv {channels}->64, fp32", replace(base, model="conv")),
        ("baseline: fp32, contiguous", base),
        ("bf16-mixed, contiguous", replace(base, bf16=True)),
        ("fp32, channels-last", replace(base, channels_last=True)),
        ("bf16-mixed, channels-last", replace(base, bf16=True, channels_last=True)),
    ]
    rows = [timed_case(name, replace(c, name=name), budget) for name, c in cases]
    ref = rows[1].get("samples_per_s")
    for row in rows:
        if ref and "samples_per_s" in row:
            row["vs_baseline"] = row["samples_per_s"] / ref
    # bf16 only on a GPU: without bf16 units (this project's CPUs) it is emulated, 7-10x slower
    search = max_batch(replace(base, bf16=dev.startswith("cuda"), channels_last=True), s, budget)
    summary = [
        f"largest batch that fits ({search['config']}, doubling from {s.batch}, cap "
        f"{s.max_batch}): {search['largest']} ({search['stopped']})"
    ]
    largest = next((r for r in search["tried"] if r["batch"] == search["largest"]), None)
    if largest is not None:
        summary.append(
            f"at batch {largest['batch']}: {largest['samples_per_s']:.1f} samples/s, "
            f"peak {largest['peak_mib']:.0f} MiB"
        )
    keys = ("channels", "size_px", "resolution_m", "width_mult", "range_layers")
    net = dict(zip(keys, PRESETS[s.preset], strict=True))
    return {
        "preset": s.preset,
        "network": net,
        "cases": rows,
        "max_batch": search,
        "summary": summary,
    }


def max_batch(case: Case, s: Sizes, budget: Budget) -> dict[str, Any]:
    """Double the batch from ``s.batch`` until CUDA runs out of memory (or the cap)."""
    tried: list[Row] = []
    largest: int | None = None
    stopped = f"cap {s.max_batch} reached"
    b = s.batch
    while b <= s.max_batch:
        last = tried[-1].get("wall_s", 0.0) if tried else 0.0
        row = timed_case(
            f"batch {b}", replace(case, batch=b, steps=s.search_steps), budget, need_s=2.5 * last
        )
        tried.append(row)
        if not row.get("fits"):
            stopped = row.get("skipped") or row.get("error") or f"out of memory at batch {b}"
            break
        largest, b = b, 2 * b
    config = f"{'bf16-mixed' if case.bf16 else 'fp32'}, " + (
        "channels-last" if case.channels_last else "contiguous"
    )
    return {
        "config": config,
        "start": s.batch,
        "cap": s.max_batch,
        "tried": tried,
        "largest": largest,
        "stopped": stopped,
    }


def compile_step(s: Sizes, dev: str, budget: Budget, skip: str | None) -> dict[str, Any]:
    """torch.compile on / off for the bf16-mixed channels-last step at batch ``s.batch``."""
    base = Case("", "home", s.preset, dev.startswith("cuda"), s.batch, s.steps, dev, True)
    eager = timed_case("baseline: eager", base, budget)
    if skip:
        compiled: Row = {"case": "torch.compile", "skipped": skip}
    else:
        compiled = timed_case("torch.compile", replace(base, compile=True), budget, need_s=90)
    rows = [eager, compiled]
    if "samples_per_s" in eager and "samples_per_s" in compiled:
        compiled["vs_baseline"] = compiled["samples_per_s"] / eager["samples_per_s"]
        eager["vs_baseline"] = 1.0
    summary = [
        f"{base.batch} samples a step, {eager.get('precision')}, channels-last; "
        "the compiled case's wall_s includes its compilation"
    ]
    return {"cases": rows, "summary": summary}

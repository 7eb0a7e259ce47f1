"""HomeModel train-step time per sample and peak memory (paper or CPU preset; fp32 / bf16).

One train step = forward, the paper's focal loss, backward and an Adam step on a batch of
random rasters and histories. Each case runs in its own process so that its peak resident
memory (``ru_maxrss``, CPU) or peak CUDA allocation can be read alone. Per case: the best and
median wall time per sample over the timed steps, the process CPU time per sample (less
sensitive to a shared machine) and samples/s at the best step. The baseline, measured
in the same run, is a single 3x3 conv (C -> 64 channels) with the same input and batch.

``--side-by-side N`` asks whether N training jobs at once (each with cores / N torch threads,
what Hydra's joblib launcher gives its workers) get more samples/s out of the machine than one
job with every core (the baseline of that mode, measured in the same run).

``--pipeline`` instead trains the CPU preset on a small generated synthetic world (HOME-Synth,
cached and rasterised by the real data layer) and compares it with the same steps on
pre-built batches (the baseline of that mode).

    python -m bench.bench_model [--preset paper|cpu] [--batch 2] [--steps 2] [--device cpu]
    python -m bench.bench_model --device cuda --batch 32 --steps 20 --channels-last
    python -m bench.bench_model --pipeline [--batch 16] [--workers 0 1]
    python -m bench.bench_model --preset cpu --batch 32 --steps 8 --side-by-side 2
"""

from __future__ import annotations

import argparse
import multiprocessing as mp
import os
import resource
import statistics
import time
from collections.abc import Callable
from dataclasses import dataclass
from functools import partial

import torch
from torch import nn
from torch.utils.flop_counter import FlopCounterMode

from home_lab.geometry import Grid
from home_lab.losses import focal_loss, gaussian_target
from home_lab.models.backbone import PaperCNN
from home_lab.models.heads import HeatmapHead
from home_lab.models.home import HomeModel

PRESETS = {  # name: (raster channels, input px, resolution m, width_mult, range layers)
    "paper": (45, 224, 0.5, 1.0, 2),  # model=home + raster=paper
    "cpu": (25, 112, 1.0, 0.25, 1),  # preset=demo (raster=cpu)
}


@dataclass
class Case:
    name: str
    model: str  # "home" or "conv"
    preset: str
    bf16: bool
    batch: int
    steps: int
    device: str
    channels_last: bool
    compile: bool = False  # torch.compile the network (the step stays eager around it)
    threads: int | None = None  # torch intra-op threads (None: torch's default)


def build_home(preset: str) -> HomeModel:
    """The HomeModel of a :data:`PRESETS` entry (heatmap head, random weights, on the CPU)."""
    channels, size, res, width, range_layers = PRESETS[preset]
    return HomeModel(
        partial(PaperCNN, width_mult=width),
        partial(HeatmapHead, width_mult=width),
        in_channels=channels,
        input_size=size,
        range_layers=range_layers,
        width_mult=width,
        resolution_m=res,
    )


def _build(case: Case) -> tuple[nn.Module, int, int, float]:
    channels, size, res, _, _ = PRESETS[case.preset]
    if case.model == "conv":
        return nn.Conv2d(channels, 64, 3, padding=1), channels, size, res
    return build_home(case.preset), channels, size, res


def run_case(case: Case) -> dict[str, float]:
    """One case in this process: ``ms`` / ``best`` median and best wall ms per sample, ``cpu``
    process CPU ms per sample, ``peak`` MiB (peak CUDA allocation on a GPU, else the process's
    peak RSS), ``before`` RSS MiB before the timed steps, ``params`` millions, ``gflop``
    the GFLOP of one sample's step (forward and backward; NaN when compiled)."""
    if case.threads is not None:
        torch.set_num_threads(case.threads)
    torch.manual_seed(0)
    dev = torch.device(case.device)
    model, channels, size, res = _build(case)
    model = model.to(dev).train()
    fmt = torch.channels_last if case.channels_last else torch.contiguous_format
    model = model.to(memory_format=fmt)  # type: ignore[call-overload]
    opt = torch.optim.Adam(model.parameters(), lr=1e-3)
    B = case.batch
    raster = torch.randint(0, 256, (B, channels, size, size), dtype=torch.uint8, device=dev)
    raster = raster.contiguous(memory_format=fmt)
    history = torch.randn(B, 16, 20, 4, device=dev)
    mask = torch.rand(B, 16, device=dev) < 0.6
    mask[:, 0] = True
    out_size = getattr(model, "output_size", None) or size
    target = gaussian_target(torch.randn(B, 2, device=dev) * 10, Grid(out_size, res))
    net = torch.compile(model) if case.compile else model

    def step() -> None:
        with torch.autocast(dev.type, dtype=torch.bfloat16, enabled=case.bf16):
            if isinstance(model, HomeModel):
                logits = net(raster, history, mask).heatmap_logits
                assert logits is not None
            else:
                logits = net(raster.float() / 255).mean(1, keepdim=True)
        loss = focal_loss(logits, target)
        opt.zero_grad(set_to_none=True)
        loss.backward()
        opt.step()

    step()  # warm-up (and compilation)
    gflop = float("nan")
    if not case.compile:  # the FLOPs of one step, counted by torch per op (matmuls, convs)
        with FlopCounterMode(display=False) as counter:
            step()
        gflop = counter.get_total_flops() / B / 1e9
    if dev.type == "cuda":
        torch.cuda.synchronize()
        torch.cuda.reset_peak_memory_stats()
    rss_before = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    walls = []
    cpu0 = time.process_time()
    for _ in range(case.steps):
        t0 = time.perf_counter()
        step()
        if dev.type == "cuda":
            torch.cuda.synchronize()
        walls.append((time.perf_counter() - t0) / B)
    cpu = (time.process_time() - cpu0) / (case.steps * B)
    peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    if dev.type == "cuda":
        peak = torch.cuda.max_memory_allocated() / 2**20
    params = sum(p.numel() for p in model.parameters()) / 1e6
    return {
        "ms": 1e3 * statistics.median(walls),
        "best": 1e3 * min(walls),
        "cpu": 1e3 * cpu,
        "peak": peak,
        "before": rss_before,
        "params": params,
        "gflop": gflop,
    }


def _child(case: Case, queue: mp.Queue) -> None:
    queue.put(run_case(case))


def run_side_by_side(cases: list[Case]) -> list[dict[str, float]]:
    """Run ``cases`` at once, each in a fresh process; returns their timings (in order)."""
    ctx = mp.get_context("spawn")
    queues = [ctx.Queue() for _ in cases]
    procs = [ctx.Process(target=_child, args=(c, q)) for c, q in zip(cases, queues, strict=True)]
    for proc in procs:
        proc.start()
    results = [q.get() for q in queues]
    for proc in procs:
        proc.join()
    return results


def run_isolated(case: Case) -> dict[str, float]:
    """Run one case in a fresh process; returns its timings and memory."""
    return run_side_by_side([case])[0]


def side_by_side(preset: str, batch: int, steps: int, jobs: int, rounds: int) -> None:
    """Samples/s of the machine: one job with every core's threads against ``jobs`` jobs at once
    with cores // jobs threads each (their samples/s summed), interleaved over ``rounds``."""
    cores = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count()
    cores = cores or 1
    share = max(1, cores // jobs)
    one = Case("one job", "home", preset, False, batch, steps, "cpu", False, threads=cores)
    many = [Case(f"job {i}", "home", preset, False, batch, steps, "cpu", False, threads=share)
            for i in range(jobs)]  # fmt: skip
    rates: dict[str, list[float]] = {"base": [], "many": []}
    for _ in range(rounds):
        rates["base"].append(1e3 / run_isolated(one)["ms"])
        rates["many"].append(sum(1e3 / r["ms"] for r in run_side_by_side(many)))
    base, both = statistics.median(rates["base"]), statistics.median(rates["many"])
    print(f"{preset} preset, batch={batch}, {steps} steps x {rounds} rounds (median), "
          f"{cores} cores")  # fmt: skip
    print(f"{'case':44s} {'samples/s':>10s} {'vs baseline':>12s}")
    print(f"{f'baseline: 1 job, {cores} threads':44s} {base:10.1f} {1.0:11.2f}x")
    print(f"{f'{jobs} jobs at once, {share} thread(s) each':44s} {both:10.1f} {both / base:11.2f}x")


def pipeline(batch: int, steps: int, workers: list[int], rounds: int = 3) -> None:
    """CPU preset: samples/s with the full data pipeline vs pre-built batches, same run.

    The cases are interleaved over ``rounds`` rounds and the median is reported (the machine
    may be shared). Pipeline share of a serial step: ``t_data / (t_data + t_prebuilt)`` with
    t_data the DataLoader alone; the full-pipeline rows time both together (noisier).
    """
    from bench._model_pipeline import PipelineBench  # local: only this mode needs the data layer

    bench = PipelineBench(batch, steps)
    cases: dict[str, Callable[[], float]] = {"baseline: pre-built batches": bench.prebuilt}
    for w in workers:
        cases[f"data loading only, {w} workers"] = partial(bench.data_only, w)
        cases[f"full pipeline, {w} workers"] = partial(bench.loader, w)
    times: dict[str, list[float]] = {name: [] for name in cases}
    try:
        for _ in range(rounds):
            for name, fn in cases.items():
                times[name].append(fn())
    finally:
        bench.close()
    med = {name: statistics.median(t) for name, t in times.items()}
    base = med["baseline: pre-built batches"]
    print(f"CPU preset, batch={batch}, {steps} steps x {rounds} rounds (median), threads="
          f"{torch.get_num_threads()}")  # fmt: skip
    print(f"{'case':34s} {'samples/s':>10s} {'ms/step':>9s} {'pipeline share':>15s}")
    for name, t in med.items():
        share = f"{100 * t / (t + base):14.1f}%" if name.startswith("data") else ""
        print(f"{name:34s} {batch / t:10.1f} {1e3 * t:9.1f} {share}")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--preset", choices=sorted(PRESETS), default="paper")
    ap.add_argument("--batch", type=int, default=2)
    ap.add_argument("--steps", type=int, default=2)
    ap.add_argument("--device", default="cpu")
    ap.add_argument("--channels-last", action="store_true")
    ap.add_argument("--no-bf16", action="store_true", help="skip the bf16 autocast case")
    ap.add_argument("--pipeline", action="store_true", help="data pipeline vs pre-built")
    ap.add_argument("--workers", type=int, nargs="+", default=[0])
    ap.add_argument("--rounds", type=int, default=3)
    ap.add_argument("--side-by-side", type=int, default=0, metavar="N",
                    help="N jobs at once against one job (CPU)")  # fmt: skip
    args = ap.parse_args()
    if args.side_by_side:
        side_by_side(args.preset, args.batch, args.steps, args.side_by_side, args.rounds)
        return
    if args.pipeline:
        pipeline(args.batch, args.steps, args.workers, args.rounds)
        return

    def make(name: str, model: str, bf16: bool) -> Case:
        return Case(
            name, model, args.preset, bf16, args.batch, args.steps, args.device, args.channels_last
        )

    cases = [make(f"baseline: one 3x3 conv {PRESETS[args.preset][0]}->64", "conv", False)]
    cases.append(make(f"HomeModel {args.preset} fp32", "home", False))
    if not args.no_bf16:
        cases.append(make(f"HomeModel {args.preset} bf16", "home", True))
    mem = "peak CUDA MiB" if args.device.startswith("cuda") else "peak RSS MiB"
    print(
        f"device={args.device} threads={torch.get_num_threads()} batch={args.batch} "
        f"steps={args.steps} channels_last={args.channels_last}"
    )
    print(
        f"{'case':34s} {'params M':>9s} {'best ms/smp':>11s} {'median ms':>10s} "
        f"{'CPU ms':>9s} {'samples/s':>10s} {mem:>14s} {'GFLOP/smp':>10s} {'GFLOP/s':>8s}"
    )
    for case in cases:
        r = run_isolated(case)
        print(
            f"{case.name:34s} {r['params']:9.2f} {r['best']:11.1f} {r['ms']:10.1f} "
            f"{r['cpu']:9.1f} {1e3 / r['best']:10.2f} {r['peak']:14.0f} {r['gflop']:10.2f} "
            f"{r['gflop'] / r['best'] * 1e3:8.1f}",
            flush=True,
        )


if __name__ == "__main__":
    main()

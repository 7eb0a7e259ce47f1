"""Evaluation cost: all 11 samplers vs the MR sampler alone, demo and paper presets, CPU.

One :meth:`Evaluator.step` per batch = the network forward + sampling at K = 6 and K_max = 10
+ completion + heatmap-mass probabilities + metrics (+ calibration and NLL). The network is
the real HOME model of each preset (``preset=demo``: 144 px heatmap at 1 m;
``model=home raster=paper``: 288 px at 0.5 m) with random weights; since an untrained network
gives flat heatmaps (the samplers' worst case, not what a trained model gives), its heatmap is
replaced *after* the full forward pass by seeded model-like maps (1-6 elongated Gaussian
modes on a 1e-4 floor). Batches are pre-built (data loading is the same for both and is
left out, which makes the ratio conservative). The baseline, timed in the same run on the
same batches, is evaluation with the MR sampler alone. Best of ``--repeats`` (shared machine).

    python -m bench.bench_evaluate [--batches 2] [--batch-size 4] [--repeats 3] [--threads 1]
"""

from __future__ import annotations

import argparse
import math
import time
from pathlib import Path
from typing import Any

import torch
from hydra import compose, initialize_config_dir
from hydra.utils import instantiate

from home_lab.evaluation.completion import Completion
from home_lab.evaluation.runner import Evaluator
from home_lab.models.heads import HeadOutput
from home_lab.samplers import AllSamplers, MRSampler
from home_lab.types import Batch

CONF = Path(__file__).parents[1] / "conf"
PRESETS = {"demo": ["preset=demo"], "paper": ["preset=paper"]}


def model_like_maps(n: int, size: int, res: float, seed: int) -> torch.Tensor:
    """(n, size, size) heatmaps in (0, 1): a few elongated Gaussian modes on a 1e-4 floor."""
    g = torch.Generator().manual_seed(seed)
    idx = (torch.arange(size, dtype=torch.float64) - size // 2) * res
    x, y = idx[None, :], -idx[:, None]
    maps = torch.full((n, size, size), 1e-4, dtype=torch.float64)
    for b in range(n):
        for _ in range(int(torch.randint(1, 7, (1,), generator=g))):
            cx, cy = ((torch.rand(2, generator=g) - 0.3) * 60).tolist()
            along = 1.5 + 4.5 * float(torch.rand(1, generator=g))
            across = 0.7 + 1.3 * float(torch.rand(1, generator=g))
            a = math.pi * float(torch.rand(1, generator=g))
            u = (x - cx) * math.cos(a) + (y - cy) * math.sin(a)
            v = -(x - cx) * math.sin(a) + (y - cy) * math.cos(a)
            w = 0.2 + 0.8 * float(torch.rand(1, generator=g))
            maps[b] += w * torch.exp(-0.5 * ((u / along) ** 2 + (v / across) ** 2))
    return maps.clamp(1e-6, 1 - 1e-6).float()


def make_batch(b: int, channels: int, size: int, seed: int, t_f: int = 30) -> Batch:
    """A batch of random rasters and straight-driving histories (A = 8 agents)."""
    g = torch.Generator().manual_seed(seed)
    t = torch.arange(-19, 1, dtype=torch.float32) * 0.1
    hist = torch.zeros(b, 8, 20, 4)
    hist[..., 0] = 8.0 * t + torch.randn(b, 8, 1, generator=g) * 5
    hist[..., 3] = t
    hist[:, 0, :, 0] = 8.0 * t
    future = torch.stack([torch.arange(1, t_f + 1) * 0.8, torch.zeros(t_f)], -1).expand(b, -1, -1)
    return Batch(
        raster=torch.randint(0, 256, (b, channels, size, size), dtype=torch.uint8, generator=g),
        history=hist, agent_mask=torch.ones(b, 8, dtype=torch.bool),
        future=future.clone(), future_valid=torch.ones(b, t_f, dtype=torch.bool),
        has_future=torch.ones(b, dtype=torch.bool), origin=torch.zeros(b, 2, dtype=torch.float64),
        heading=torch.zeros(b, dtype=torch.float64), seq_id=[str(i) for i in range(b)],
        city=["X"] * b,
    )  # fmt: skip


def build(preset: str) -> Any:
    with initialize_config_dir(config_dir=str(CONF), version_base="1.3"):
        cfg = compose("config", overrides=[*PRESETS[preset], "work_dir=.", "run_dir=."])
    return instantiate(cfg.model).eval(), cfg


def with_model_like_heatmaps(module: Any, seed: int) -> None:
    """Run the real forward, then hand back model-like maps of the same size (on the forward's
    device; generated once per batch size, so their making is not timed)."""
    net = module.net
    real = net.forward
    made: dict[tuple[int, int, torch.device], torch.Tensor] = {}

    def forward(raster: torch.Tensor, history: torch.Tensor, mask: torch.Tensor) -> HeadOutput:
        out = real(raster, history, mask)
        B, _, H, W = out.heatmap_logits.shape
        key = (B, H, out.heatmap_logits.device)
        if key not in made:
            maps = model_like_maps(B, H, net.resolution_m, seed)
            made[key] = torch.logit(maps)[:, None].to(key[2])
        return HeadOutput(heatmap_logits=made[key])

    net.forward = forward


def timed(
    ev: Evaluator, batches: list[Batch], repeats: int, cuda: bool = False
) -> tuple[float, float]:
    """Best wall and CPU seconds per batch (``cuda``: synchronised before each clock read)."""
    ev.step(batches[0])  # warm-up
    wall = cpu = math.inf
    for _ in range(repeats):
        if cuda:
            torch.cuda.synchronize()
        w0, c0 = time.perf_counter(), time.process_time()
        for batch in batches:
            ev.step(batch)
        if cuda:
            torch.cuda.synchronize()
        wall = min(wall, (time.perf_counter() - w0) / len(batches))
        cpu = min(cpu, (time.process_time() - c0) / len(batches))
    return wall, cpu


def run_preset(preset: str, args: argparse.Namespace) -> list[tuple[str, float, float]]:
    module, cfg = build(preset)
    with_model_like_heatmaps(module, seed=0)
    res = float(cfg.raster.resolution_m)
    size, ch = int(cfg.raster.size_px), int(cfg.model.net.in_channels)
    batches = [make_batch(args.batch_size, ch, size, i) for i in range(args.batches)]
    comp = Completion(None, 30)
    rows = []
    cases = (("MR alone (baseline)", MRSampler(6, res), True),
             ("all 11 samplers, exact_curve=true", AllSamplers(6, res), True),
             ("all 11 samplers, exact_curve=false", AllSamplers(6, res), False))  # fmt: skip
    for name, sampler, exact in cases:
        ev = Evaluator(module, comp, sampler, k_max=10, exact_curve=exact)
        wall, cpu = timed(ev, batches, args.repeats)
        rows.append((f"{preset}: {name}", wall, cpu))
    return rows


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--batches", type=int, default=2)
    parser.add_argument("--batch-size", type=int, default=4)
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--threads", type=int, default=1)
    parser.add_argument("--presets", nargs="+", default=["demo", "paper"])
    args = parser.parse_args()
    torch.set_num_threads(args.threads)
    print(f"torch threads: {args.threads}, batch size {args.batch_size}, {args.batches} batches")
    print("| case | wall ms/sample | CPU ms/sample | ratio (wall) | ratio (CPU) |")
    print("|---|---:|---:|---:|---:|")
    for preset in args.presets:
        rows = run_preset(preset, args)
        base_w, base_c = rows[0][1], rows[0][2]
        for name, wall, cpu in rows:
            per = 1000.0 / args.batch_size
            print(f"| {name} | {wall * per:.1f} | {cpu * per:.1f} | "
                  f"{wall / base_w:.2f}x | {cpu / base_c:.2f}x |", flush=True)  # fmt: skip


if __name__ == "__main__":
    main()

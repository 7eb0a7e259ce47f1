"""Sampler throughput on the paper grid (288 x 288 at 0.5 m), one CPU core (and GPU if any).

Heatmaps: seeded model-like maps (1-6 elongated Gaussian modes, 1.5-6 m along, 0.7-2 m
across, on a 1e-4 floor, like the sigmoid output of a trained HOME) and, as the worst case,
flat noise. The baseline is the literal MR sampler (a full-resolution disk convolution after
every pick, :func:`mr_sample_literal`), timed in the same run on the same maps; the table
also says whether both picked the same points. Best of ``--repeats`` runs (the machine may be
shared).

    python -m bench.bench_samplers [--maps 64] [--literal-maps 4] [--repeats 3]
"""

from __future__ import annotations

import argparse
import math
import time
from collections.abc import Callable

import torch

from home_lab.samplers import (
    AllSamplers,
    fde_trace,
    kmeans_sample,
    mr_sample,
    mr_sample_literal,
    nms_sample,
)

SIZE, RES, K = 288, 0.5, 6


def model_like_maps(n: int, seed: int = 0, device: str = "cpu") -> torch.Tensor:
    """(n, 288, 288) float32 heatmaps with a few elongated modes on a small floor."""
    g = torch.Generator().manual_seed(seed)
    idx = (torch.arange(SIZE, dtype=torch.float64) - SIZE // 2) * RES
    x, y = idx[None, :], -idx[:, None]
    maps = torch.full((n, SIZE, SIZE), 1e-4, dtype=torch.float64)
    for b in range(n):
        for _ in range(int(torch.randint(1, 7, (1,), generator=g))):
            cx, cy = ((torch.rand(2, generator=g) - 0.3) * 60).tolist()
            along, across = (
                1.5 + 4.5 * float(torch.rand(1, generator=g)),
                0.7 + 1.3 * float(torch.rand(1, generator=g)),
            )
            a = math.pi * float(torch.rand(1, generator=g))
            u = (x - cx) * math.cos(a) + (y - cy) * math.sin(a)
            v = -(x - cx) * math.sin(a) + (y - cy) * math.cos(a)
            w = 0.2 + 0.8 * float(torch.rand(1, generator=g))
            maps[b] += w * torch.exp(-0.5 * ((u / along) ** 2 + (v / across) ** 2))
    return maps.clamp(max=1.0).float().to(device)


def _best(
    fn: Callable[[], object], repeats: int, cuda: bool = False, warmup: bool = True
) -> tuple[float, float]:
    """Best wall time and best process CPU time (s) of ``repeats`` calls after a warm-up call
    (none with ``warmup=False``)."""
    if warmup:
        fn()
    wall = cpu = math.inf
    for _ in range(repeats):
        if cuda:
            torch.cuda.synchronize()
        t0, c0 = time.perf_counter(), time.process_time()
        fn()
        if cuda:
            torch.cuda.synchronize()
        wall = min(wall, time.perf_counter() - t0)
        cpu = min(cpu, time.process_time() - c0)
    return wall, cpu


def _row(
    name: str, t: tuple[float, float], n: int, ref: tuple[float, float] | None, note: str = ""
) -> str:
    wall, cpu = t[0] / n, t[1] / n
    ratio = f"{ref[0] / wall:8.1f}x" if ref is not None else "       -"
    return f"{name:<34} {1e3 * wall:9.3f} {1e3 * cpu:9.3f} {1 / wall:9.1f} {ratio}  {note}"


def _cpu_table(maps: torch.Tensor, literal_maps: int, repeats: int) -> list[str]:
    few = maps[:literal_maps]
    wall, cpu = _best(lambda: mr_sample_literal(few, K, RES), 1)
    t_lit = (wall / literal_maps, cpu / literal_maps)
    same = bool((mr_sample(few, K, RES) == mr_sample_literal(few, K, RES)).all())
    n = maps.shape[0]
    t_mr = _best(lambda: mr_sample(maps, K, RES), repeats)
    t_fde = _best(lambda: fde_trace(maps, K, RES, 7), repeats)
    half = maps[: max(n // 4, 1)]
    noise = torch.rand(half.shape[0], SIZE, SIZE, generator=torch.Generator().manual_seed(1))
    rows = [
        _row("MR literal (baseline)", t_lit, 1, None, f"on {literal_maps} maps"),
        _row("MR (ours)", t_mr, n, t_lit, f"same picks as literal: {same}"),
        _row(
            "FDE L=0..7, one pass (incl. MR)",
            t_fde,
            n,
            t_lit,
            f"{t_fde[0] / t_mr[0]:.2f} x MR time",
        ),
        _row("NMS", _best(lambda: nms_sample(half, K, RES), repeats), half.shape[0], t_lit),
        _row(
            "KMeans (10 it.)", _best(lambda: kmeans_sample(half, K, RES), 1), half.shape[0], t_lit
        ),
        _row("all samplers", _best(lambda: AllSamplers(K, RES)(half), 1), half.shape[0], t_lit),
        _row(
            "MR (ours), flat noise maps",
            _best(lambda: mr_sample(noise, K, RES), 1),
            half.shape[0],
            t_lit,
        ),
    ]
    return rows


def _gpu_table(n: int, repeats: int) -> list[str]:
    maps = model_like_maps(n, seed=2, device="cuda")
    few = maps[:16]
    wall, cpu = _best(lambda: mr_sample_literal(few, K, RES), repeats, True)
    t_lit = (wall / few.shape[0], cpu / few.shape[0])
    same = bool((mr_sample(few, K, RES) == mr_sample_literal(few, K, RES)).all())
    t_mr = _best(lambda: mr_sample(maps, K, RES), repeats, cuda=True)
    t_fde = _best(lambda: fde_trace(maps, K, RES, 7), repeats, cuda=True)
    return [
        _row("GPU MR literal (baseline)", t_lit, 1, None, "batch 16"),
        _row("GPU MR (ours)", t_mr, n, t_lit, f"batch {n}, same picks: {same}"),
        _row("GPU FDE L=0..7 (incl. MR)", t_fde, n, t_lit, f"{t_fde[0] / t_mr[0]:.2f} x MR time"),
    ]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--maps", type=int, default=64)
    parser.add_argument("--literal-maps", type=int, default=4)
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--gpu-maps", type=int, default=512)
    args = parser.parse_args()
    torch.set_num_threads(1)
    maps = model_like_maps(args.maps)
    header = (
        f"{'sampler (K=6, 288 px at 0.5 m)':<34} {'ms/map':>9} {'cpu ms':>9} {'maps/s':>9}"
        f" {'vs lit.':>9}"
    )
    print("one CPU core (torch.set_num_threads(1)), model-like maps unless noted")
    print(header)
    print("\n".join(_cpu_table(maps, args.literal_maps, args.repeats)))
    if torch.cuda.is_available():
        print(f"\nGPU: {torch.cuda.get_device_name()}")
        print(header)
        print("\n".join(_gpu_table(args.gpu_maps, args.repeats)))


if __name__ == "__main__":
    main()

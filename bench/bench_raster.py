"""Rasterizer throughput on one core, beside the cost of allocating and zero-filling its output.

Scenes: the real Argoverse 2 scenario of the test fixtures (when its reader is present), the
seeded synthetic scene with 60 lanes of Argoverse-like length (10-40 m) and 30 agents, and a
dense stress variant (60 lanes of 70-90 m). Presets: ``conf/raster/paper.yaml`` (45 x 224 x 224)
and ``conf/raster/cpu.yaml``. OpenCV is pinned to one thread so the figure is per core; the
baseline (``np.empty(shape, uint8).fill(0)``) is measured in the same run, interleaved with the
rasterizer, and the best of several repeats is reported (the machine may be shared), together
with the median and the process CPU time.

    python -m bench.bench_raster [--samples 200] [--repeats 5]
"""

from __future__ import annotations

import argparse
import time
from collections.abc import Callable
from pathlib import Path

import cv2
import numpy as np

from home_lab.config import CONFIG_DIR
from home_lab.raster.channels import CENTERLINE
from home_lab.raster.demo_scene import synthetic_sample
from home_lab.raster.draw import (
    concat_polylines,
    draw_centerlines,
    draw_drivable,
    draw_polylines,
)
from home_lab.raster.rasterizer import Rasterizer
from home_lab.reporting.raster_picture import load_rasterizer
from home_lab.types import AgentSample

AV2_SCENARIO = (
    Path(__file__).resolve().parents[1]
    / "tests/fixtures/av2_sample/0a1e6f0a-1817-4a98-b02e-db8c9327d151"
)


def _scenes() -> dict[str, AgentSample]:
    """Benchmark scenes by name: the real AV2 scenario first (if readable), then synthetic."""
    scenes: dict[str, AgentSample] = {}
    try:
        from home_lab.data.sample import build_sample
        from home_lab.data.sources.argoverse2 import load_scenario
    except ImportError:
        load_scenario = None
    if load_scenario is not None and AV2_SCENARIO.is_dir():
        sample = build_sample(load_scenario(AV2_SCENARIO), max_agents=32, map_radius_m=80.0)
        scenes[f"real AV2, {sample.map.num_lanes} lanes, {sample.num_agents} agents"] = sample
    scenes["synthetic 60 lanes x 10-40 m, 30 agents"] = synthetic_sample(0)
    scenes["dense 60 lanes x 70-90 m, 30 agents"] = synthetic_sample(0, lane_length_m=(70.0, 90.0))
    return scenes


def _time(fn: Callable[[], object], n: int) -> tuple[float, float]:
    """(wall, cpu) seconds per call over ``n`` calls."""
    fn()
    w0, c0 = time.perf_counter(), time.process_time()
    for _ in range(n):
        fn()
    return (time.perf_counter() - w0) / n, (time.process_time() - c0) / n


def _measure(
    fns: dict[str, Callable[[], object]], n: int, repeats: int
) -> dict[str, tuple[float, float, float]]:
    """name -> (best wall, median wall, best cpu) seconds per call, interleaving the repeats."""
    walls: dict[str, list[float]] = {k: [] for k in fns}
    cpus: dict[str, list[float]] = {k: [] for k in fns}
    for _ in range(repeats):
        for name, fn in fns.items():
            w, c = _time(fn, n)
            walls[name].append(w)
            cpus[name].append(c)
    return {k: (min(walls[k]), float(np.median(walls[k])), min(cpus[k])) for k in fns}


def _row(name: str, t: tuple[float, float, float]) -> str:
    best, median, cpu = t
    return f"| {name} | {best * 1e3:.3f} | {median * 1e3:.3f} | {cpu * 1e3:.3f} | {1 / best:,.0f} |"


def _stages(raster: Rasterizer, sample: AgentSample) -> dict[str, Callable[[], object]]:
    """The rasterizer's stages on their own (same drawing calls as ``Rasterizer.__call__``)."""
    out = np.zeros(raster.shape, np.uint8)
    rgb = np.zeros((raster.grid.size_px, raster.grid.size_px, 3), np.uint8)
    m, g, s = sample.map, raster.grid, raster.shift

    def boundaries() -> None:
        draw_polylines(out[1], concat_polylines(m.left_boundaries, m.right_boundaries), g, 1, s)

    def centerlines() -> None:
        draw_centerlines(rgb, m.centerlines, g, 1, raster.hue_bins, s)
        out[CENTERLINE] = rgb.transpose(2, 0, 1)

    return {
        "  stage: drivable warp": lambda: draw_drivable(
            out[0], m.drivable, m.drivable_transform, g
        ),
        "  stage: boundaries": boundaries,
        "  stage: centerlines (HSV)": centerlines,
        "  stage: agent boxes": lambda: raster.draw_agents(sample, out),
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--samples", type=int, default=200, help="calls per timing")
    parser.add_argument("--repeats", type=int, default=5, help="interleaved repeats")
    args = parser.parse_args()
    cv2.setNumThreads(1)
    header = "| case | best ms/sample | median ms | CPU ms | samples/s/core (best) |"
    print(header)
    print("|---|---:|---:|---:|---:|")
    for preset in ("paper", "cpu"):
        raster = load_rasterizer(Path(CONFIG_DIR) / "raster" / f"{preset}.yaml")
        shape = raster.shape
        for scene_name, sample in _scenes().items():
            rng = np.random.default_rng(0)
            fns: dict[str, Callable[[], object]] = {
                f"{preset} {shape}: baseline zero-filled array": lambda shape=shape: np.empty(
                    shape, np.uint8
                ).fill(0),
                f"{preset} {shape}: rasterize, {scene_name}": lambda r=raster, s=sample: r(s),
                f"{preset} {shape}: + channel dropout": lambda r=raster, s=sample, g=rng: r(s, g),
            }
            if preset == "paper" and scene_name.startswith("synthetic"):
                fns.update(_stages(raster, sample))
            for name, t in _measure(fns, args.samples, args.repeats).items():
                print(_row(name, t), flush=True)


if __name__ == "__main__":
    main()

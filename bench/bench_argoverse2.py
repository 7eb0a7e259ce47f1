"""Argoverse 2 reader: scenario load time, lane selection and local-map cut speed.

Data: the real scenario of ``tests/fixtures/av2_sample`` (71 lane segments, 2 drivable areas,
58 tracks x 110 steps). For lane selection the real map is also tiled into a city-sized map
(``--tiles`` x ``--tiles`` copies, 400 m apart: ~10,000 lanes at the default 12). Baselines
measured in the same run: reading the same two files with pandas / json only; selecting lanes
by brute force over every lane (vectorised over precomputed bounding boxes, and a naive loop
over the boundary vertices); the drivable mask by a point-in-polygon test of every pixel
centre (matplotlib).

    python -m bench.bench_argoverse2 [--reps 50] [--tiles 12] [--queries 200]
"""

from __future__ import annotations

import argparse
import json
import time
from collections.abc import Callable
from dataclasses import replace
from pathlib import Path

import numpy as np
import pandas as pd
from matplotlib.path import Path as MplPath

from home_lab.data.sample import build_sample
from home_lab.data.sources.argoverse2 import load_scenario, scenario_files
from home_lab.data.sources.argoverse2_map import Argoverse2Map
from home_lab.types import Scene

SCENARIO = (
    Path(__file__).resolve().parents[1]
    / "tests/fixtures/av2_sample/0a1e6f0a-1817-4a98-b02e-db8c9327d151"
)
RADIUS_M = 80.0
TILE_M = 400.0


def _ms(fn: Callable[[], object], reps: int) -> float:
    """Median wall time of ``fn`` in milliseconds over ``reps`` runs (after one warm-up)."""
    fn()
    times = []
    for _ in range(reps):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return float(np.median(times)) * 1e3


def tiled_map(base: Argoverse2Map, tiles: int) -> Argoverse2Map:
    """``tiles`` x ``tiles`` shifted copies of ``base``'s lanes and drivable areas."""
    lanes, areas = [], []
    for i in range(tiles):
        for j in range(tiles):
            d = np.array([i * TILE_M, j * TILE_M])
            for k, ln in enumerate(base.lanes):
                lanes.append(
                    replace(
                        ln,
                        lane_id=(i * tiles + j) * 10_000 + k,
                        left=ln.left + d,
                        right=ln.right + d,
                        centerline=ln.centerline + d,
                    )
                )
            areas += [a + d for a in base.drivable_areas]
    return Argoverse2Map(lanes, areas)


def brute_force_bbox(bboxes: np.ndarray, center: np.ndarray, radius_m: float) -> np.ndarray:
    """Baseline: distance from ``center`` to every lane's bounding box, vectorised."""
    dx = np.maximum(np.maximum(bboxes[:, 0] - center[0], center[0] - bboxes[:, 2]), 0.0)
    dy = np.maximum(np.maximum(bboxes[:, 1] - center[1], center[1] - bboxes[:, 3]), 0.0)
    return np.flatnonzero(dx * dx + dy * dy <= radius_m * radius_m)


def brute_force_vertices(city: Argoverse2Map, center: np.ndarray, radius_m: float) -> list[int]:
    """Naive baseline: a lane is kept when one of its boundary vertices is within reach."""
    keep = []
    for i, ln in enumerate(city.lanes):
        pts = np.concatenate([ln.left, ln.right])
        if (((pts - center) ** 2).sum(axis=1) <= radius_m * radius_m).any():
            keep.append(i)
    return keep


def mask_by_point_in_polygon(city: Argoverse2Map, origin: np.ndarray, heading: float) -> None:
    """Baseline drivable mask: test every pixel centre against every polygon."""
    half = int(np.ceil(RADIUS_M / city.drivable_resolution_m))
    idx = np.arange(-half, half + 1) * city.drivable_resolution_m
    x, y = np.meshgrid(idx, -idx)
    local = np.stack([x.ravel(), y.ravel()], axis=1)
    c, s = np.cos(heading), np.sin(heading)
    pts = local @ np.array([[c, -s], [s, c]]).T + origin
    inside = np.zeros(len(pts), bool)
    for poly in city.drivable_areas:
        inside |= MplPath(poly).contains_points(pts)


def _read_only(parquet: Path, map_json: Path) -> None:
    pd.read_parquet(parquet)
    json.loads(map_json.read_text())


def scenario_rows(scene: Scene, reps: int) -> list[tuple[str, float]]:
    """Reading one scenario, cutting its sample and its drivable mask (ms)."""
    parquet, map_json = scenario_files(SCENARIO)
    city = scene.map
    assert isinstance(city, Argoverse2Map) and scene.headings is not None
    origin = scene.positions[scene.target_index, scene.num_history - 1]
    heading = float(scene.headings[scene.target_index, scene.num_history - 1])
    eye = np.eye(2)
    return [
        ("baseline: read parquet + json only", _ms(lambda: _read_only(parquet, map_json), reps)),
        ("load_scenario (validate, grid, map)", _ms(lambda: load_scenario(SCENARIO), reps)),
        ("build_sample (80 m cut, 32 agents)", _ms(lambda: build_sample(scene), reps)),
        (
            "baseline: drivable mask, point-in-polygon",
            _ms(lambda: mask_by_point_in_polygon(city, origin, heading), 5),
        ),
        (
            "drivable mask, cv2.fillPoly (321 x 321)",
            _ms(lambda: city.drivable_mask(origin, eye, RADIUS_M), reps),
        ),
    ]


def selection_rows(city: Argoverse2Map, tiles: int, queries: int) -> list[tuple[str, float]]:
    """Lane selection per query (ms) on the tiled city-sized map, index vs brute force."""
    big = tiled_map(city, tiles)
    rng = np.random.default_rng(0)
    lo = city.lane_bboxes[:, :2].min(axis=0)
    centres = lo + rng.uniform(0, tiles * TILE_M, (queries, 2))
    bboxes = big.lane_bboxes
    for c in centres[:5]:  # the index and the baselines agree
        got = big.lanes_near(c, RADIUS_M)
        assert np.array_equal(got, brute_force_bbox(bboxes, c, RADIUS_M))
        assert set(brute_force_vertices(big, c, RADIUS_M)) <= set(got.tolist())

    def per_query(fn: Callable[[np.ndarray], object], n: int) -> float:
        t0 = time.perf_counter()
        for c in centres[:n]:
            fn(c)
        return (time.perf_counter() - t0) / n * 1e3

    lanes = f"{len(big.lanes)} lanes"
    return [
        (
            f"baseline: vertex loop, {lanes}",
            per_query(lambda c: brute_force_vertices(big, c, RADIUS_M), max(1, queries // 20)),
        ),
        (
            f"baseline: all bboxes, {lanes}",
            per_query(lambda c: brute_force_bbox(bboxes, c, RADIUS_M), queries),
        ),
        (
            f"lanes_near (grid index), {lanes}",
            per_query(lambda c: big.lanes_near(c, RADIUS_M), queries),
        ),
        (
            f"local_map cut (80 m), {lanes}",
            per_query(lambda c: big.local_map(c, 0.3, RADIUS_M), max(1, queries // 4)),
        ),
    ]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--reps", type=int, default=50)
    parser.add_argument("--tiles", type=int, default=12)
    parser.add_argument("--queries", type=int, default=200)
    args = parser.parse_args()
    scene = load_scenario(SCENARIO)
    city = scene.map
    assert isinstance(city, Argoverse2Map)
    rows = scenario_rows(scene, args.reps) + selection_rows(city, args.tiles, args.queries)
    print(f"real scenario {scene.seq_id}: {len(city.lanes)} lanes, {len(scene.track_ids)} tracks")
    print(f"{'what':<48} {'ms':>10}")
    for name, ms in rows:
        print(f"{name:<48} {ms:>10.3f}")


if __name__ == "__main__":
    main()

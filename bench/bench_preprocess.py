"""Preprocessing throughput, cache size and item load time on a city-sized Argoverse 1 map.

The map is a generated grid city in the Argoverse 1 format (about 13,000 lane segments,
130,000 nodes, a 4 km x 4 km drivable raster: the order of Argoverse's MIA / PIT maps); the
sequences have 50 steps and about 30 tracks each, like Argoverse 1's. Baseline measured in the
same run: just reading the same CSVs with pandas.

    python -m bench.bench_preprocess [--sequences 400]
"""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

import numpy as np
import pandas as pd

from home_lab.data.cache import ShardReader
from home_lab.data.preprocess import SampleOptions, preprocess_split
from home_lab.data.sources import Argoverse1Source

BLOCK_M, BLOCKS = 100.0, 40  # 40 x 40 blocks of 100 m
LANE_OFFSETS = (1.9, 5.7)  # two lanes per direction, metres right of the road axis


def _lanes() -> list[np.ndarray]:
    lanes = []
    t = np.linspace(0.0, 1.0, 10)
    for i in range(BLOCKS + 1):
        for j in range(BLOCKS):
            for axis in (0, 1):
                a, b = j * BLOCK_M, (j + 1) * BLOCK_M
                road = i * BLOCK_M
                for off in LANE_OFFSETS:
                    for sign in (1, -1):
                        along = a + (b - a) * t if sign > 0 else b - (b - a) * t
                        across = np.full_like(t, road - sign * off)
                        pts = np.c_[along, across] if axis == 0 else np.c_[across, along]
                        lanes.append(pts)
    return lanes


def write_city(map_dir: Path) -> list[np.ndarray]:
    """Write the grid city as Argoverse 1 map files (city MIA, id 10316)."""
    map_dir.mkdir(parents=True)
    lanes = _lanes()
    out = ["<ArgoverseVectorMap>"]
    node = 0
    for k, pts in enumerate(lanes):
        out += [f'<node id="{node + n}" x="{x:.3f}" y="{y:.3f}" />' for n, (x, y) in enumerate(pts)]
        out.append(f'<way lane_id="{k}">')
        out += [
            '<tag k="has_traffic_control" v="False" />',
            '<tag k="turn_direction" v="NONE" />',
            '<tag k="is_intersection" v="False" />',
            '<tag k="l_neighbor_id" v="None" />',
            '<tag k="r_neighbor_id" v="None" />',
        ]
        out += [f'<nd ref="{node + n}" />' for n in range(len(pts))]
        out.append("</way>")
        node += len(pts)
    out.append("</ArgoverseVectorMap>")
    (map_dir / "pruned_argoverse_MIA_10316_vector_map.xml").write_text("\n".join(out))
    size = int(BLOCKS * BLOCK_M) + 40
    c = np.arange(size) - 20 + 0.5
    near_road = np.abs(((c + BLOCK_M / 2) % BLOCK_M) - BLOCK_M / 2) <= 8
    da = near_road[None, :] | near_road[:, None]
    np.save(map_dir / "MIA_10316_driveable_area_mat_2019_05_28.npy", da.astype(np.uint8))
    se2 = np.array([[1.0, 0, 20], [0, 1.0, 20], [0, 0, 1]])
    np.save(map_dir / "MIA_10316_npyimage_to_city_se2_2019_05_28.npy", se2)
    return lanes


def write_sequences(folder: Path, lanes: list[np.ndarray], n: int, seed: int = 0) -> None:
    """``n`` CSVs of 50 steps: an AGENT and ~30 others driving along lanes near it."""
    folder.mkdir(parents=True)
    rng = np.random.default_rng(seed)
    t = 315969904.0 + 0.1 * np.arange(50)
    for s in range(n):
        centre = lanes[rng.integers(len(lanes))][0]
        rows = []
        for k in range(int(rng.integers(20, 40))):
            start = centre + rng.uniform(-60, 60, 2) * (k > 0)
            heading = rng.choice([0, np.pi / 2, np.pi, -np.pi / 2])
            v = rng.uniform(0, 15)
            steps = np.arange(50) if k < 2 else np.arange(rng.integers(0, 30), 50)
            xy = start + np.outer(steps * 0.1 * v, [np.cos(heading), np.sin(heading)])
            xy += rng.normal(0, 0.05, xy.shape)
            kind = "AGENT" if k == 0 else ("AV" if k == 1 else "OTHERS")
            tid = f"00000000-0000-0000-0000-{k:012d}"
            rows += [(t[i], tid, kind, x, y, "MIA") for i, (x, y) in zip(steps, xy, strict=True)]
        df = pd.DataFrame(
            rows, columns=["TIMESTAMP", "TRACK_ID", "OBJECT_TYPE", "X", "Y", "CITY_NAME"]
        )
        df.sort_values("TIMESTAMP", kind="stable").to_csv(folder / f"{s}.csv", index=False)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--sequences", type=int, default=400)
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        root = Path(tmp)
        lanes = write_city(root / "map_files")
        write_sequences(root / "train" / "data", lanes, args.sequences)
        files = sorted((root / "train" / "data").glob("*.csv"))

        t0 = time.perf_counter()
        for f in files:
            pd.read_csv(f)
        read_s = time.perf_counter() - t0

        source = Argoverse1Source(root, root / "map_files")
        t0 = time.perf_counter()
        source.maps  # noqa: B018 - map load, once per worker
        map_s = time.perf_counter() - t0
        t0 = time.perf_counter()
        summary = preprocess_split(source, "train", root / "cache", SampleOptions(), workers=1)
        pre_s = time.perf_counter() - t0

        rerun = {}
        for verify in (False, True):  # an up-to-date cache: what training pays at each start
            t0 = time.perf_counter()
            again = preprocess_split(source, "train", root / "cache", SampleOptions(),
                                     workers=1, verify=verify)  # fmt: skip
            rerun[verify] = time.perf_counter() - t0
            assert again.shards_reused == again.shards

        reader = ShardReader(next(Path(summary.cache_dir).glob("shard_*.bin")))
        t0 = time.perf_counter()
        for i in range(len(reader)):
            reader.get(i)
        load_ms = (time.perf_counter() - t0) / len(reader) * 1e3
        n = summary.written
        print(f"city map: {len(lanes)} lanes, loaded in {map_s:.2f} s (once per worker)")
        print(f"{'what':<42} {'value':>12}")
        print(f"{'baseline: pandas.read_csv only, seq/s/core':<42} {len(files) / read_s:>12.0f}")
        print(f"{'preprocess (read+sample+encode), seq/s/core':<42} {n / pre_s:>12.0f}")
        print(f"{'cache size, KB/sample':<42} {summary.bytes / n / 1024:>12.1f}")
        print(f"{'cache item decode, ms':<42} {load_ms:>12.3f}")
        for verify, label in ((False, "training's check"), (True, "+ every checksum")):
            rate = len(files) / rerun[verify]
            print(f"{'up-to-date rerun, ' + label + ', seq/s':<42} {rate:>12.0f}")


if __name__ == "__main__":
    main()

"""The synthetic world in the Argoverse 2 layout: files, reader, references, determinism; and
the Argoverse 1 world left as it was."""

from __future__ import annotations

import hashlib
import json
from pathlib import Path
from types import SimpleNamespace

import h5py
import numpy as np
import pandas as pd
import pyarrow.parquet as pq
import pytest
import torch
from omegaconf import OmegaConf

from home_lab.data.sources.argoverse2 import discover_scenarios, load_scenario
from home_lab.data.sources.argoverse2_map import Argoverse2Map
from home_lab.evaluation.oracle import OracleForecaster
from home_lab.geometry import Grid
from home_lab.synth import av2_writer
from home_lab.synth.generate import generate
from home_lab.synth.layout import AV1, AV2, SENSOR_RANGE_M, Layout
from home_lab.synth.oracle import load_oracle
from home_lab.synth.roads import LANE_WIDTH_M
from home_lab.synth.world import SynthWorld
from home_lab.types import AgentType

FIXTURE = Path(__file__).resolve().parents[1] / "fixtures" / "av2_sample"
SIZES = {"train": 3, "val": 4, "test": 2}
OPTIONS = dict(seed=0, oracle_rollouts=8, oracle_splits=("val", "test"), progress=False)


@pytest.fixture(scope="module")
def av2_world(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A tiny Argoverse 2 world: 3 train, 4 val, 2 test scenarios (whole), 8-rollout oracle."""
    out = tmp_path_factory.mktemp("synth_av2") / "world"
    generate(out, n_train=3, n_val=4, n_test=2, test_futures=True, layout="argoverse2",
             **OPTIONS)  # type: ignore[arg-type]  # fmt: skip
    return out


def _scenarios(root: Path, split: str) -> list[Path]:
    return discover_scenarios(root, split)


def _table(scenario: Path) -> pd.DataFrame:
    return pd.read_parquet(scenario / f"scenario_{scenario.name}.parquet")


def _map(scenario: Path) -> dict:
    return json.loads((scenario / f"log_map_archive_{scenario.name}.json").read_text())


def _files(root: Path) -> dict[str, bytes]:
    return {
        str(p.relative_to(root)): p.read_bytes() for p in sorted(root.rglob("*")) if p.is_file()
    }


def test_layouts() -> None:
    assert (AV1.history_steps, AV1.future_steps, AV2.history_steps, AV2.future_steps) == (
        20, 30, 50, 60)  # fmt: skip
    assert AV2.num_steps == 110 and AV2.sensor_range_m == AV1.sensor_range_m == SENSOR_RANGE_M
    assert AV1.sequence_dir(Path("r"), "test") == Path("r/test_obs/data")
    assert AV2.sequence_dir(Path("r"), "test") == AV2.split_dir(Path("r"), "test") == Path("r/test")
    sid = av2_writer.scenario_id("val", 0)
    assert sid == "00000002-0000-4000-8000-000000000001" and len(sid.split("-")) == 5


def test_layout_folders(av2_world: Path) -> None:
    for split, n in SIZES.items():
        folder = av2_world / split
        scenarios = _scenarios(av2_world, split)
        assert [s.name for s in scenarios] == [av2_writer.scenario_id(split, i) for i in range(n)]
        for s in scenarios:  # the folder, both file names and the scenario_id column agree
            assert sorted(p.name for p in s.iterdir()) == [
                f"log_map_archive_{s.name}.json", f"scenario_{s.name}.parquet"]  # fmt: skip
            assert set(_table(s).scenario_id) == {s.name}
        assert (folder / "oracle.h5").is_file() == (split != "train")
        assert (folder / "synth_meta.csv").is_file()
    assert not (av2_world / "map_files").exists() and not (av2_world / "test_obs").exists()


def test_parquet_schema_is_the_official_one(av2_world: Path) -> None:
    real = pq.read_schema(next(FIXTURE.glob("*/scenario_*.parquet"))).remove_metadata()
    for s in _scenarios(av2_world, "val"):
        ours = pq.read_schema(s / f"scenario_{s.name}.parquet").remove_metadata()
        assert ours.equals(real), (ours, real)


@pytest.mark.parametrize("split", list(SIZES))
def test_reader_reads_every_scenario(av2_world: Path, split: str) -> None:
    for s in _scenarios(av2_world, split):
        scene = load_scenario(s)
        df = _table(s)
        t = scene.target_index
        assert scene.seq_id == s.name and scene.city in {"SYN", "SYR"}
        assert scene.positions.shape[1] == 110 and scene.num_history == 50
        assert scene.valid[t].all() and scene.agent_types[t] == AgentType.TARGET
        av = scene.track_ids.index("AV")
        assert scene.agent_types[av] == AgentType.AV and scene.valid[av].all()
        np.testing.assert_allclose(np.diff(scene.timestamps), 0.1, atol=1e-6)
        assert (df.observed == (df.timestep < 50)).all()
        assert set(df.object_type) == {"vehicle"} and set(df.num_timestamps) == {110}
        assert (df.end_timestamp - df.start_timestamp == 109 * 1e8).all()
        focal = df[df.track_id == df.focal_track_id]
        assert len(focal) == 110 and set(focal.object_category) == {3}
        assert set(df[df.track_id == "AV"].object_category) == {1}
        # scored tracks: other vehicles seen in all 110 steps; the rest seen fewer
        steps = df.groupby("track_id").timestep.count()
        cat = df.groupby("track_id").object_category.first()
        others = cat.index.difference(["AV", df.focal_track_id.iloc[0]])
        assert ((cat[others] == 2) == (steps[others] == 110)).all()
        # other tracks only within sensor range of the AV, as in the Argoverse 1 world
        dist = np.linalg.norm(scene.positions - scene.positions[av], axis=-1)
        assert (dist[scene.valid] <= SENSOR_RANGE_M + 0.2).all()
        # velocities are the simulator's: they integrate to the motion
        xy = focal[["position_x", "position_y"]].to_numpy()
        vel = focal[["velocity_x", "velocity_y"]].to_numpy()
        step = np.diff(xy, axis=0) - 0.05 * (vel[1:] + vel[:-1])  # 2 cm noise per position
        assert np.abs(step).max() < 0.25 and np.abs(step).mean() < 0.05
        heading = focal.heading.to_numpy()
        moving = np.linalg.norm(vel, axis=1) > 2.0
        cos = (vel[moving] * np.c_[np.cos(heading), np.sin(heading)][moving]).sum(1)
        assert (cos / np.linalg.norm(vel[moving], axis=1) > 0.98).all()
        assert len(scene.map.lanes) > 0  # type: ignore[attr-defined]


@pytest.mark.parametrize("split", ["val", "test"])
def test_oracle_futures_join_the_scenarios(av2_world: Path, split: str) -> None:
    folder = av2_world / split
    with h5py.File(folder / "oracle.h5", "r") as f:
        assert f.attrs["num_future_steps"] == 60 and f.attrs["dt_s"] == pytest.approx(0.1)
    for ref in ("oracle", "observable"):
        futures = load_oracle(folder / f"{ref}.h5")
        assert sorted(futures) == [s.name for s in _scenarios(av2_world, split)]
        for s in _scenarios(av2_world, split):
            fut = futures[s.name]
            assert fut.shape == (8, 60, 2)
            focal = _table(s).query("track_id == focal_track_id").sort_values("timestep")
            xy = focal[["position_x", "position_y"]].to_numpy()
            with h5py.File(folder / f"{ref}.h5", "r") as f:
                origin = f[s.name].attrs["origin"]
            np.testing.assert_allclose(xy[49], origin, atol=0.1)  # observation noise only
            step = np.linalg.norm(fut[:, 0] - origin, axis=-1)  # one 0.1 s step ahead
            assert (step < 4.0).all()
            if ref == "oracle":  # the realised future is one the oracle could draw
                gap = np.linalg.norm(fut[:, :10] - xy[None, 50:60], axis=-1).max(axis=1)
                assert gap.min() < 3.0


def test_oracle_forecaster_takes_60_steps(av2_world: Path) -> None:
    """The evaluator's oracle (a forecaster on the model's grid) with 60-step futures."""
    futures = load_oracle(av2_world / "val/oracle.h5")
    scenes = [load_scenario(s) for s in _scenarios(av2_world, "val")]
    origin = torch.tensor(np.stack([sc.positions[sc.target_index, 49] for sc in scenes]))
    heading = torch.tensor([float(sc.headings[sc.target_index, 49]) for sc in scenes])
    batch = SimpleNamespace(seq_id=[sc.seq_id for sc in scenes], origin=origin, heading=heading)
    oracle = OracleForecaster(futures, Grid(288, 0.5))
    known, local = oracle.local_futures(batch)  # type: ignore[arg-type]
    assert known.all() and all(f.shape == (8, 60, 2) for f in local)
    assert oracle.heatmaps(local).shape == (len(scenes), 288, 288)
    ends = torch.tensor(np.stack([f[:6, -1] for f in local]))
    traj = oracle.trajectories(local, ends)
    assert traj.shape == (len(scenes), 6, 60, 2)
    torch.testing.assert_close(traj[:, :, -1], ends.float())


def test_map_json(av2_world: Path) -> None:
    for s in _scenarios(av2_world, "val"):
        data = _map(s)
        assert set(data) == {"drivable_areas", "lane_segments", "pedestrian_crossings"}
        assert data["pedestrian_crossings"] == {}
        lanes = data["lane_segments"]
        ids = {int(k) for k in lanes}
        origin = _table(s).query("track_id == focal_track_id & timestep == 49")
        o = origin[["position_x", "position_y"]].to_numpy()[0]
        for key, ln in lanes.items():
            assert int(key) == ln["id"] and ln["lane_type"] == "VEHICLE"
            assert isinstance(ln["is_intersection"], bool)
            assert set(ln["successors"]) | set(ln["predecessors"]) <= ids
            assert {ln["left_neighbor_id"], ln["right_neighbor_id"]} - {None} <= ids
            center = np.array([(p["x"], p["y"]) for p in ln["centerline"]])
            assert np.linalg.norm(center - o, axis=1).min() <= av2_writer.MAP_CROP_M + 0.1
            left = np.array([(p["x"], p["y"]) for p in ln["left_lane_boundary"]])
            right = np.array([(p["x"], p["y"]) for p in ln["right_lane_boundary"]])
            width = np.linalg.norm(left[[0, -1]] - right[[0, -1]], axis=1)
            np.testing.assert_allclose(width, LANE_WIDTH_M, atol=0.05)
        assert len(data["drivable_areas"]) == len(lanes)
        for key, area in data["drivable_areas"].items():
            assert int(key) == area["id"] and len(area["area_boundary"]) >= 4


def test_map_crop_covers_the_focal_track_and_its_rollouts(av2_world: Path) -> None:
    futures = load_oracle(av2_world / "val/oracle.h5")
    for s in _scenarios(av2_world, "val"):
        scene = load_scenario(s)
        city_map = scene.map
        assert isinstance(city_map, Argoverse2Map)
        track = scene.positions[scene.target_index]
        for xy in np.concatenate([track, futures[s.name].reshape(-1, 2)]):
            assert len(city_map.lanes_near(xy, 3.0)), (s.name, xy)


def test_reader_centerlines_are_the_simulators(world: SynthWorld, tmp_path: Path) -> None:
    """Every lane of both cities, written whole and read back: the reader's midpoint
    centerline lies within a few cm of the simulator's, and the boundaries are half a lane
    width from it."""
    for city in av2_writer.city_maps(world):
        path = tmp_path / f"log_map_archive_{city.network.city}.json"
        path.write_text(city.json_text(np.zeros(2), 1e6))
        read = Argoverse2Map.from_json(path)
        sim = {ln.lane_id: ln.points for ln in city.network.lanes}
        assert sorted(read.lane_ids.tolist()) == sorted(sim)
        worst, widths = [], []
        for lane in read.lanes:
            worst.append(_distance(lane.centerline, sim[lane.lane_id]).max())
            widths.append(_distance(lane.left, lane.right).mean())
        assert max(worst) < 0.045 and np.percentile(worst, 99) < 0.01, max(worst)
        np.testing.assert_allclose(widths, LANE_WIDTH_M, atol=0.1)


def _distance(points: np.ndarray, line: np.ndarray) -> np.ndarray:
    a, ab = line[:-1], np.diff(line, axis=0)
    t = np.clip(((points[:, None] - a) * ab).sum(-1) / np.maximum((ab * ab).sum(-1), 1e-12), 0, 1)
    return np.linalg.norm(points[:, None] - (a + t[..., None] * ab), axis=-1).min(axis=1)


def test_same_bytes_whatever_the_workers(tmp_path: Path) -> None:
    kw = dict(n_train=2, n_val=2, n_test=1, oracle_rollouts=4, progress=False,
              layout="argoverse2", oracle_splits=("val", "test"), test_futures=True)  # fmt: skip
    generate(tmp_path / "a", seed=3, workers=1, **kw)  # type: ignore[arg-type]
    generate(tmp_path / "b", seed=3, workers=2, **kw)  # type: ignore[arg-type]
    a, b = _files(tmp_path / "a"), _files(tmp_path / "b")
    scenario_files, references, metas = 2 * (2 + 2 + 1), 2 * 2, 3
    assert a.keys() == b.keys() and len(a) == scenario_files + references + metas
    for k in a:  # parquets, map JSONs, synth_meta.csv, oracle.h5 and observable.h5
        assert a[k] == b[k], k


def test_test_split_with_and_without_futures(av2_world: Path, tmp_path: Path) -> None:
    """Without test_futures, the official test layout: the same scenarios, 50 steps."""
    generate(tmp_path / "obs", n_train=0, n_val=0, n_test=2, layout="argoverse2",
             **OPTIONS)  # type: ignore[arg-type]  # fmt: skip
    assert not (tmp_path / "obs/test/oracle.h5").exists()
    obs = _scenarios(tmp_path / "obs", "test")
    assert [s.name for s in obs] == [s.name for s in _scenarios(av2_world, "test")]
    for s in obs:
        short, whole = _table(s), _table(av2_world / "test" / s.name)
        assert set(short.num_timestamps) == {50} and short.timestep.max() == 49
        assert short.observed.all()
        first = whole[whole.timestep < 50].reset_index(drop=True)
        keep = [c for c in first.columns if c not in ("num_timestamps", "end_timestamp")]
        pd.testing.assert_frame_equal(short[keep], first[keep])
        assert _map(s) == _map(av2_world / "test" / s.name)
        scene = load_scenario(s)
        assert scene.num_history == 50 and scene.num_future == 0


def test_av2_package_reads_every_scenario(av2_world: Path) -> None:
    pytest.importorskip("av2")
    from av2.datasets.motion_forecasting.scenario_serialization import (
        load_argoverse_scenario_parquet,
    )
    from av2.map.map_api import ArgoverseStaticMap

    for split in SIZES:
        for s in _scenarios(av2_world, split):
            scene = load_scenario(s)
            ref = load_argoverse_scenario_parquet(s / f"scenario_{s.name}.parquet")
            assert ref.scenario_id == s.name and ref.city_name == scene.city
            assert ref.focal_track_id == scene.track_ids[scene.target_index]
            np.testing.assert_allclose(scene.timestamps, np.asarray(ref.timestamps_ns) * 1e-9)
            for track in ref.tracks:
                i = scene.track_ids.index(track.track_id)
                steps = np.array([st.timestep for st in track.object_states])
                np.testing.assert_array_equal(scene.valid[i].nonzero()[0], np.sort(steps))
                np.testing.assert_allclose(
                    scene.positions[i, steps], [st.position for st in track.object_states]
                )
            focal = next(t for t in ref.tracks if t.track_id == ref.focal_track_id)
            assert focal.category.value == 3 and len(focal.object_states) == 110
            static = ArgoverseStaticMap.from_json(s / f"log_map_archive_{s.name}.json")
            ours = scene.map
            assert isinstance(ours, Argoverse2Map)
            assert sorted(static.vector_lane_segments) == sorted(ours.lane_ids.tolist())
            assert len(static.vector_drivable_areas) == len(ours.drivable_areas)
            for lane, lane_id in zip(ours.lanes, ours.lane_ids, strict=True):
                center = static.get_lane_segment_centerline(int(lane_id))[:, :2]
                assert _distance(lane.centerline, center).max() < 0.25


# --- the Argoverse 1 world as it was ---------------------------------------------------------

#: Digest (:func:`_world_digest`) of the Argoverse 1 world below, as generated before the
#: layouts existed: the Argoverse 1 output must not change without GENERATOR_VERSION. (The
#: origins' rounding came later, for CPUs with AVX-512; the exact digest of then,
#: acd4f6a6..., is still what numpy's AVX2 path gives, NPY_DISABLE_CPU_FEATURES="X86_V4".)
AV1_DIGEST = "d38d67ab37c70df1f761a4dc7023e1c9cc6935fd8a1a49fc2ca72b6c9bd9fe07"


def _world_digest(root: Path) -> str:
    """SHA-256 of every file's path and bytes; of an .h5 file, its groups' names, origins (to
    the micrometre) and futures (not the HDF5 container's bytes, which depend on the library's
    version). An origin is a float64 pose from numpy's trigonometry, whose last bits differ
    between its SIMD paths (AVX-512 against AVX2: 1e-14 m); everything written as text or
    float16 is the same on both."""
    h = hashlib.sha256()
    for p in sorted(root.rglob("*")):
        if not p.is_file():
            continue
        h.update(str(p.relative_to(root)).encode())
        if p.suffix == ".h5":
            with h5py.File(p, "r") as f:
                for key, g in f.items():
                    h.update(key.encode())
                    h.update(np.round(g.attrs["origin"], 6).tobytes())
                    h.update(g["future"][()].tobytes())
        else:
            h.update(p.read_bytes())
    return h.hexdigest()


def test_av1_world_unchanged(tmp_path: Path) -> None:
    generate(tmp_path / "b", n_train=5, n_val=5, n_test=6, seed=3, oracle_rollouts=8,
             oracle_splits=("val", "test"), test_futures=True, workers=1,
             progress=False)  # fmt: skip
    assert _world_digest(tmp_path / "b") == AV1_DIGEST


def test_cli_report_reads_the_av2_layout(av2_world: Path) -> None:
    """The generator's oracle report (``python -m home_lab.synth layout=argoverse2``), its
    heatmaps sampled on the grid of the AV2 data configs (+-104 m: 6 s endpoints inside)."""
    from home_lab.synth.__main__ import reference_report

    for ref in ("oracle", "observable"):
        report = reference_report(AV2, av2_world / "val", ref)
        assert report["count"] == SIZES["val"] and 0.0 <= report["MR_6"] <= 1.0
        assert "sampler_minFDE_6" in report


@pytest.mark.parametrize(("layout", "data"), [(AV1, ("synth", "argoverse1")),
                                              (AV2, ("synth_av2", "argoverse2"))])  # fmt: skip
def test_layout_range_is_its_data_configs(layout: Layout, data: tuple[str, ...]) -> None:
    """One heatmap range per horizon: the layout's (the oracle report's) is the data configs'."""
    conf = Path(__file__).resolve().parents[2] / "conf" / "data"
    for name in data:
        assert OmegaConf.load(conf / f"{name}.yaml").output_range_m == layout.output_range_m

"""Argoverse 1 reader on the hand-written fixture (tests/fixtures/av1, see make_fixture.py)."""

from __future__ import annotations

import shutil
from pathlib import Path

import numpy as np
import pytest

from home_lab.data.errors import DataError
from home_lab.data.sample import build_sample, heading_from_motion
from home_lab.data.sources import Argoverse1Source
from home_lab.data.sources.argoverse1 import discover_split, load_maps, read_sequence
from home_lab.data.sources.argoverse1_map import Argoverse1Map
from home_lab.types import AgentType, TurnDirection

FIXTURE = Path(__file__).parents[1] / "fixtures" / "av1"
AGENT = "00000000-0000-0000-0000-000000000001"


@pytest.fixture(scope="module")
def maps() -> dict[str, Argoverse1Map]:
    return load_maps(FIXTURE / "map_files")


@pytest.fixture
def av1_copy(tmp_path: Path) -> Path:
    root = tmp_path / "av1"
    shutil.copytree(FIXTURE, root)
    return root


def test_vector_map_parsed(maps: dict[str, Argoverse1Map]) -> None:
    m = maps["MIA"]
    assert sorted(m.lane_ids.tolist()) == [1, 2, 3, 4, 5, 6]
    turn = next(ln for ln in m.lanes if ln.lane_id == 5)
    assert turn.turn_direction == TurnDirection.LEFT and turn.is_intersection
    assert turn.has_traffic_control and turn.predecessors == [1] and turn.successors == [6]
    first = next(ln for ln in m.lanes if ln.lane_id == 1)
    assert first.successors == [2, 5] and first.l_neighbor_id is None
    np.testing.assert_allclose(first.centerline[[0, -1]], [[0, 100], [100, 100]])


def test_spatial_index_matches_brute_force(maps: dict[str, Argoverse1Map]) -> None:
    m = maps["MIA"]
    rng = np.random.default_rng(0)
    for _ in range(50):
        c = rng.uniform(-20, 220, size=2)
        r = float(rng.uniform(1, 60))
        # brute force: distance from c to each lane's bounding box
        brute = []
        for i, ln in enumerate(m.lanes):
            lo, hi = ln.centerline.min(0), ln.centerline.max(0)
            d = np.maximum(np.maximum(lo - c, c - hi), 0)
            if np.hypot(*d) <= r:
                brute.append(i)
        assert m.lanes_near(c, r).tolist() == brute


def test_read_sequence(maps: dict[str, Argoverse1Map]) -> None:
    scene = read_sequence(discover_split(FIXTURE, "train")[0], maps)
    assert scene.positions.shape == (4, 50, 2) and scene.city == "MIA"
    assert scene.track_ids[scene.target_index] == AGENT
    assert scene.agent_types[scene.target_index] == AgentType.TARGET
    late = scene.track_ids.index("00000000-0000-0000-0000-000000000003")
    assert scene.valid[late].tolist() == [False] * 12 + [True] * 38
    np.testing.assert_allclose(scene.positions[scene.target_index, 19], [39.0, 100.0])
    np.testing.assert_allclose(np.diff(scene.timestamps), 0.1, atol=1e-6)


def test_test_split_has_no_future(maps: dict[str, Argoverse1Map]) -> None:
    scene = read_sequence(discover_split(FIXTURE, "test")[0], maps)
    assert scene.num_future == 0
    assert build_sample(scene).future is None


def test_sample_frame(maps: dict[str, Argoverse1Map]) -> None:
    """Target at the origin heading +x; the future is the known straight line; map nearby."""
    s = build_sample(read_sequence(discover_split(FIXTURE, "val")[0], maps))
    np.testing.assert_allclose(s.history[0, -1], [0, 0], atol=1e-6)
    assert abs(s.heading) < 1e-9
    np.testing.assert_allclose(s.history[0, :, 0], np.arange(-19, 1), atol=1e-5)
    np.testing.assert_allclose(s.future[:, 0], np.arange(1, 31), atol=1e-5)
    np.testing.assert_allclose(s.future[:, 1], 0, atol=1e-5)
    # the AV (westbound, 4 m to the left) and the leader (15 m ahead at the start)
    np.testing.assert_allclose(s.to_city(s.future[-1]), [69.0, 100.0], atol=1e-5)
    # lane 1 (city y = 100, x 0..100) runs through the target along +x
    lines = s.map.centerlines.to_list()
    lane = next(
        i for i, p in enumerate(lines) if p[0, 0] < 0 < p[-1, 0] and np.abs(p[:, 1]).max() < 1e-4
    )
    # boundaries: lane width 3.8 -> left boundary of the eastbound lane at y = +1.9
    np.testing.assert_allclose(s.map.left_boundaries[lane][:, 1], 1.9, atol=1e-5)
    np.testing.assert_allclose(s.map.right_boundaries[lane][:, 1], -1.9, atol=1e-5)


@pytest.mark.parametrize(
    ("local_xy", "expected"),
    [
        ((0.0, 0.0), True),
        ((0.0, 5.7), True),
        ((0.0, -2.4), True),  # city y = 97.6: nearest pixel centre y = 98 is drivable
        ((0.0, -2.6), False),  # city y = 97.4: nearest pixel centre y = 97 is not
        ((65.0, 40.0), True),
        ((20.0, 40.0), False),
    ],
    ids=["target", "left_lane", "edge_in", "edge_out", "north_road", "off_road_north"],
)
def test_drivable_area_crop(
    maps: dict[str, Argoverse1Map], local_xy: tuple[float, float], expected: bool
) -> None:
    """Drivable |y - 102| <= 4, or |x - 104| <= 4 north of y = 96 (city), target at (39, 100).

    Pixel centres sit at integer city coordinates (the official API rounds before indexing).
    """
    s = build_sample(read_sequence(discover_split(FIXTURE, "val")[0], maps))
    col, row, _ = s.map.drivable_transform @ np.array([*local_xy, 1.0])
    assert bool(s.map.drivable[int(np.rint(row)), int(np.rint(col))]) is expected


def test_sample_rotated_keeps_city_coordinates(maps: dict[str, Argoverse1Map]) -> None:
    s = build_sample(read_sequence(discover_split(FIXTURE, "val")[0], maps))
    r = s.rotated(0.6)
    np.testing.assert_allclose(r.to_city(r.future), s.to_city(s.future), atol=1e-4)
    np.testing.assert_allclose(
        r.to_city(r.map.centerlines.points), s.to_city(s.map.centerlines.points), atol=1e-3
    )
    # the same city point is drivable / not drivable in both frames
    p_city = s.to_city(np.array([0.0, 5.5]))
    for smp in (s, r):
        local = (p_city - smp.origin) @ np.array(
            [
                [np.cos(smp.heading), -np.sin(smp.heading)],
                [np.sin(smp.heading), np.cos(smp.heading)],
            ]
        )
        col, row, _ = smp.map.drivable_transform @ np.r_[local, 1.0]
        assert smp.map.drivable[int(np.rint(row)), int(np.rint(col))]


@pytest.mark.parametrize(
    ("angle", "noise"),
    [(0.0, 0.0), (1.0, 0.0), (-2.5, 0.05), (3.0, 0.05)],
    ids=["east", "ne", "sw_noisy", "w_noisy"],
)
def test_heading_from_motion(angle: float, noise: float) -> None:
    rng = np.random.default_rng(1)
    t = np.arange(20) * 0.8
    track = np.c_[np.cos(angle) * t, np.sin(angle) * t] + rng.normal(0, noise, (20, 2))
    assert abs(np.angle(np.exp(1j * (heading_from_motion(track, np.ones(20, bool)) - angle)))) < 0.1


def test_heading_of_stationary_track_is_zero() -> None:
    assert heading_from_motion(np.ones((20, 2)), np.ones(20, bool)) == 0.0


# --- bad input: each case names the file and the field ---------------------------------------


def _edit_csv(root: Path, fn) -> Path:
    path = root / "train" / "data" / "1.csv"
    lines = path.read_text().splitlines()
    path.write_text("\n".join(fn(lines)) + "\n")
    return path


def _slow_clock(line: str) -> str:
    """A CSV row with its time since the start stretched tenfold."""
    t, rest = line.split(",", 1)
    return f"{315969904 + 10 * (float(t) - 315969904):.6f},{rest}"


CASES = {
    "missing_column": (
        lambda ls: [",".join(l.split(",")[:4] + l.split(",")[5:]) for l in ls],
        "Y",
        "missing_column",
    ),
    "non_numeric": (
        lambda ls: ls[:1] + [ls[1].replace(",20.0000,", ",abc,")] + ls[2:],
        "X",
        "non_numeric",
    ),
    "nan": (lambda ls: ls[:1] + [ls[1].replace(",20.0000,", ",nan,")] + ls[2:], "X", "nan"),
    "no_agent": (
        lambda ls: [l.replace(",AGENT,", ",OTHERS,") for l in ls],
        "OBJECT_TYPE",
        "no_agent",
    ),
    "short_history": (
        lambda ls: (
            ls[:1]
            + [l for l in ls[1:] if ",AGENT," not in l or float(l.split(",")[0]) < 315969905.0]
        ),
        "TIMESTAMP",
        "short_history",
    ),
    "duplicate_timestamp": (
        lambda ls: ls + [ls[1].replace(",20.0000,", ",20.5000,")],
        "TIMESTAMP",
        "duplicate_timestamp",
    ),
    "cut_at_a_row": (  # the file ends after 4.0 s: 21 future steps, not 30
        lambda ls: ls[:1] + [l for l in ls[1:] if float(l.split(",")[0]) < 315969908.05],
        "TIMESTAMP",
        "agent_steps",
    ),
    "first_agent_rows_missing": (  # 35 steps left: 5 observed ones and 15 from the future
        lambda ls: (
            ls[:1]
            + [l for l in ls[1:] if ",AGENT," not in l or float(l.split(",")[0]) > 315969905.45]
        ),
        "TIMESTAMP",
        "agent_steps",
    ),
    "one_second_steps": (  # 50 steps 1 s apart instead of 0.1 s
        lambda ls: ls[:1] + [_slow_clock(line) for line in ls[1:]],
        "TIMESTAMP",
        "time_step",
    ),
    "a_coordinate_at_1e12_m": (
        lambda ls: ls[:1] + [ls[1].replace(",20.0000,", ",1000000000000.0,")] + ls[2:],
        "X,Y",
        "off_map",
    ),
    "the_track_shifted_off_the_map": (
        lambda ls: (
            ls[:1]
            + [
                ",".join([*p[:3], f"{float(p[3]) + 5e4:.4f}", *p[4:]])
                for p in (l.split(",") for l in ls[1:])
            ]
        ),
        "X,Y",
        "off_map",
    ),
    "unknown_city": (
        lambda ls: [l.replace(",MIA", ",XYZ") for l in ls],
        "CITY_NAME",
        "unknown_city",
    ),
}


@pytest.mark.parametrize("case", sorted(CASES), ids=sorted(CASES))
@pytest.mark.faults
def test_bad_csv(av1_copy: Path, maps: dict[str, Argoverse1Map], case: str) -> None:
    edit, field, reason = CASES[case]
    path = _edit_csv(av1_copy, edit)
    with pytest.raises(DataError) as info:
        read_sequence(path, maps)
    assert str(path) in str(info.value) and field in str(info.value)
    assert info.value.reason == reason


@pytest.mark.faults
def test_binary_garbage_is_a_data_error(av1_copy: Path, maps: dict[str, Argoverse1Map]) -> None:
    path = av1_copy / "train" / "data" / "1.csv"
    path.write_bytes(b"TIMESTAMP,TRACK_ID\n" + bytes(range(128, 256)) * 8)
    with pytest.raises(DataError) as info:
        read_sequence(path, maps)
    assert str(path) in str(info.value) and info.value.reason == "unreadable"


@pytest.mark.faults
def test_each_split_gets_the_steps_it_promises(av1_copy: Path) -> None:
    """train / val must carry the whole future; test may have the observed 20 steps only (the
    official test) or all 50 (the synthetic world's test)."""
    source = Argoverse1Source(av1_copy, av1_copy / "map_files")
    assert source.load(discover_split(av1_copy, "test")[0]).timestamps.shape == (20,)
    observed = discover_split(av1_copy, "test")[0].read_text()
    val = discover_split(av1_copy, "val")[0]
    val.write_text(observed)  # a val sequence without its future
    with pytest.raises(DataError) as info:
        source.load(val)
    assert info.value.reason == "agent_steps" and "expected 50" in str(info.value)
    shutil.copy(discover_split(av1_copy, "train")[0], discover_split(av1_copy, "test")[0])
    assert source.load(discover_split(av1_copy, "test")[0]).timestamps.shape == (50,)


@pytest.mark.faults
def test_empty_split_folder(tmp_path: Path) -> None:
    (tmp_path / "val" / "data").mkdir(parents=True)
    with pytest.raises(DataError, match="holds no .csv"):
        discover_split(tmp_path, "val")
    with pytest.raises(DataError, match="does not exist"):
        discover_split(tmp_path, "train")


@pytest.mark.parametrize("victim", ["xml", "driveable", "se2"])
@pytest.mark.faults
def test_missing_or_corrupt_map(av1_copy: Path, victim: str) -> None:
    maps = av1_copy / "map_files"
    target = next(
        p for p in maps.iterdir() if victim in p.name or (victim == "xml" and p.suffix == ".xml")
    )
    target.write_bytes(b"garbage <<<")
    with pytest.raises(DataError) as info:
        Argoverse1Map.load(maps, "MIA")
    assert target.name in str(info.value)
    target.unlink()
    with pytest.raises(DataError):
        Argoverse1Map.load(maps, "MIA")


@pytest.mark.faults
def test_unknown_map_city() -> None:
    with pytest.raises(DataError, match="unknown city 'PIT'"):
        Argoverse1Map.load(FIXTURE / "map_files", "PIT")

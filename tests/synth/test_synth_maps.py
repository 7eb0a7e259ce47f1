"""The generated map_files/ folder: Argoverse 1 format, loadable by the reader, consistent."""

from __future__ import annotations

import json
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
import pytest

from home_lab.data.sources.argoverse1 import load_maps
from home_lab.synth.world import SynthWorld
from home_lab.types import TurnDirection

CITIES = {"SYN": 10000, "SYR": 10001}


def _npy(dataset: Path, city: str, suffix: str) -> np.ndarray:
    return np.load(dataset / "map_files" / f"{city}_{CITIES[city]}_{suffix}")


def test_reader_loads_both_cities(dataset: Path, world: SynthWorld) -> None:
    maps = load_maps(dataset / "map_files")
    assert sorted(maps) == ["SYN", "SYR"]
    for net in world.networks:
        lanes = maps[net.city].lanes
        assert [ln.lane_id for ln in lanes] == [ln.lane_id for ln in net.lanes]
        for ours, theirs in zip(net.lanes, lanes, strict=True):
            np.testing.assert_allclose(theirs.centerline, ours.points, atol=1e-9)
            assert theirs.turn_direction == int(ours.turn)


@pytest.mark.parametrize("city", sorted(CITIES))
def test_side_files(dataset: Path, city: str) -> None:
    raster = _npy(dataset, city, "driveable_area_mat_2019_05_28.npy")
    mat = _npy(dataset, city, "npyimage_to_city_se2_2019_05_28.npy")
    height = _npy(dataset, city, "ground_height_mat_2019_05_28.npy")
    bbox = _npy(dataset, city, "halluc_bbox_table.npy")
    ids = json.loads((dataset / "map_files" / f"{city}_{CITIES[city]}_tableidx_to_laneid_map.json")
                     .read_text())  # fmt: skip
    assert raster.dtype == np.uint8 and set(np.unique(raster)) == {0, 1}
    np.testing.assert_array_equal(mat[:2, :2], np.eye(2))
    np.testing.assert_array_equal(mat[2], [0, 0, 1])
    assert height.shape == raster.shape and not height.any()
    assert bbox.shape == (len(ids), 4) and (bbox[:, 2:] > bbox[:, :2]).all()
    maps = load_maps(dataset / "map_files", [city])
    lanes = {ln.lane_id: ln for ln in maps[city].lanes}
    for i, lane_id in ids.items():  # each row boxes its lane (grown by half a lane width)
        cl = lanes[lane_id].centerline
        np.testing.assert_allclose(bbox[int(i)], np.r_[cl.min(0) - 1.9, cl.max(0) + 1.9])


def test_xml_layout(dataset: Path) -> None:
    """Independent parse: nodes first, then ways with the five single tags and >= 2 nd refs."""
    path = dataset / "map_files" / "pruned_argoverse_SYN_10000_vector_map.xml"
    root = ET.parse(path).getroot()
    assert root.tag == "ArgoverseVectorMap"
    tags = [c.tag for c in root]
    assert set(tags) == {"node", "way"} and tags.index("way") == tags.count("node")
    node_ids = {c.attrib["id"] for c in root if c.tag == "node"}
    single = ["has_traffic_control", "turn_direction", "is_intersection", "l_neighbor_id",
              "r_neighbor_id"]  # fmt: skip
    for way in root.iter("way"):
        keys = [t.attrib["k"] for t in way.iter("tag")]
        assert keys[:5] == single
        assert set(keys[5:]) <= {"predecessor", "successor"}
        refs = [n.attrib["ref"] for n in way.iter("nd")]
        assert len(refs) >= 2 and set(refs) <= node_ids


def test_lane_graph_is_consistent(dataset: Path) -> None:
    maps = load_maps(dataset / "map_files")
    for m in maps.values():
        lanes = {ln.lane_id: ln for ln in m.lanes}
        for ln in m.lanes:
            for s in ln.successors:
                assert ln.lane_id in lanes[s].predecessors
                gap = np.linalg.norm(lanes[s].centerline[0] - ln.centerline[-1])
                assert gap < 1e-6  # successors continue where a lane ends
            if ln.l_neighbor_id is not None:
                assert lanes[ln.l_neighbor_id].r_neighbor_id == ln.lane_id
        turns = {ln.turn_direction for ln in m.lanes}
        assert TurnDirection.RIGHT in turns and TurnDirection.NONE in turns
    syn = maps["SYN"].lanes
    assert {ln.turn_direction for ln in syn} == {0, 1, 2}
    assert {ln.has_traffic_control for ln in syn} == {True, False}
    assert any(ln.is_intersection for ln in syn)


def test_junction_kinds(world: SynthWorld) -> None:
    """The grid city has 3- and 4-way junctions; the second town a roundabout ring (a cycle)."""
    tab = world.table
    grid = np.arange(tab.lane_offset[0], tab.lane_offset[1])
    ways = {}
    for j in np.unique(tab.end_junction[grid][tab.end_junction[grid] >= 0]):
        ways[j] = len(np.unique(tab.approach[grid][tab.end_junction[grid] == j]))
    assert {3, 4} <= set(ways.values())
    off = int(tab.lane_offset[1])
    ring = [off + k for k, ln in enumerate(world.networks[1].lanes)
            if ln.is_intersection and ln.turn == TurnDirection.NONE]  # fmt: skip
    assert len(ring) == 8  # 4 arms: an exit and an entry point each
    start = ring[0]
    cur, seen = start, []
    for _ in range(20):  # follow the arc (first successor) around the ring
        cur = int(tab.succ[cur, 0])
        seen.append(cur)
        if cur == start:
            break
    assert start in seen
    assert tab.merge_into[np.arange(tab.lane_offset[1], tab.lane_offset[2])].any()  # ramps


@pytest.mark.parametrize("city", sorted(CITIES))
def test_centerlines_on_drivable(dataset: Path, city: str) -> None:
    """Every centerline vertex lies on the drivable raster (Argoverse rounding convention)."""
    raster = _npy(dataset, city, "driveable_area_mat_2019_05_28.npy")
    mat = _npy(dataset, city, "npyimage_to_city_se2_2019_05_28.npy")
    pts = np.concatenate(
        [ln.centerline for ln in load_maps(dataset / "map_files", [city])[city].lanes]
    )
    px = np.round(np.c_[pts, np.ones(len(pts))] @ mat.T).astype(int)
    assert raster[px[:, 1], px[:, 0]].all()
    assert 0.02 < raster.mean() < 0.6  # roads, not a filled box

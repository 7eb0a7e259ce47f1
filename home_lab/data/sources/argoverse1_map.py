"""Argoverse 1 HD map: vector-map XML lane graph + drivable-area raster of one city.

Files read from the official ``map_files/`` folder (``{CITY}`` e.g. ``MIA``, ``{ID}`` e.g.
``10316``):

* ``pruned_argoverse_{CITY}_{ID}_vector_map.xml``: ``<node id x y>`` and ``<way lane_id>``
  elements; a way lists its centerline ``<nd ref>`` nodes and ``<tag k v>`` attributes
  (``has_traffic_control``, ``turn_direction``, ``is_intersection``, ``l_neighbor_id``,
  ``r_neighbor_id``, repeated ``predecessor`` / ``successor``).
* ``{CITY}_{ID}_driveable_area_mat_2019_05_28.npy``: (H, W) raster at 1 m/px.
* ``{CITY}_{ID}_npyimage_to_city_se2_2019_05_28.npy``: (3, 3) matrix mapping city
  (x, y, 1) to raster (col, row, 1) despite its name. As in the official API (which rounds the
  city coordinates before applying the matrix), pixel centres are at integer coordinates,
  the convention of ``LocalMap`` too.
"""

from __future__ import annotations

import re
import xml.etree.ElementTree as ET
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from home_lab.data.errors import DataError
from home_lab.data.lanes import LaneIndex, offset_polylines
from home_lab.types import DEFAULT_LANE_WIDTH_M, LocalMap, Polylines, TurnDirection

_XML_RE = re.compile(r"pruned_argoverse_([A-Z]+)_(\d+)_vector_map\.xml$")
_TURN = {"NONE": TurnDirection.NONE, "LEFT": TurnDirection.LEFT, "RIGHT": TurnDirection.RIGHT}


def _bool_tag(value: str, path: Path, lane_id: str, key: str) -> bool:
    if value not in ("True", "False"):
        raise DataError(path, key, f"lane {lane_id}: expected True or False, got {value!r}")
    return value == "True"


@dataclass
class Lane:
    """One lane segment of the vector map (city frame)."""

    lane_id: int
    centerline: np.ndarray  # (N, 2) float64
    turn_direction: int
    is_intersection: bool
    has_traffic_control: bool
    l_neighbor_id: int | None
    r_neighbor_id: int | None
    predecessors: list[int] = field(default_factory=list)
    successors: list[int] = field(default_factory=list)


def parse_vector_map(path: Path) -> list[Lane]:
    """Parse an Argoverse 1 vector-map XML file into lanes.

    Raises:
        DataError: unreadable XML, a way without lane_id, an unknown node reference or a
            malformed tag value.
    """
    try:
        root = ET.parse(path).getroot()
    except (ET.ParseError, OSError) as exc:
        raise DataError(path, "", f"cannot parse vector map XML: {exc}", "corrupt_map") from exc
    nodes: dict[str, tuple[float, float]] = {}
    for node in root.iter("node"):
        try:
            nodes[node.attrib["id"]] = (float(node.attrib["x"]), float(node.attrib["y"]))
        except (KeyError, ValueError) as exc:
            raise DataError(path, "node", f"expected id, x, y numbers: {node.attrib}") from exc
    lanes = [_parse_way(way, nodes, path) for way in root.iter("way")]
    if not lanes:
        raise DataError(path, "way", "vector map has no lanes", "corrupt_map")
    return lanes


def _parse_way(way: ET.Element, nodes: dict[str, tuple[float, float]], path: Path) -> Lane:
    """One ``<way>``: its centerline from ``nodes`` (id -> city x, y metres) and its tags."""
    if "lane_id" not in way.attrib:
        raise DataError(path, "way.lane_id", "every <way> needs a lane_id attribute")
    lane_id = way.attrib["lane_id"]
    try:
        pts = np.array([nodes[nd.attrib["ref"]] for nd in way.iter("nd")], np.float64)
    except KeyError as exc:
        raise DataError(path, "nd.ref", f"lane {lane_id}: unknown node {exc}") from exc
    if len(pts) < 2:
        raise DataError(path, "nd", f"lane {lane_id}: centerline needs >= 2 nodes")
    tags: dict[str, str] = {}
    preds: list[int] = []
    succs: list[int] = []
    for tag in way.iter("tag"):
        k, v = tag.attrib.get("k", ""), tag.attrib.get("v", "")
        if k == "predecessor":
            preds.append(int(v))
        elif k == "successor":
            succs.append(int(v))
        else:
            tags[k] = v
    turn = tags.get("turn_direction", "NONE")
    if turn not in _TURN:
        raise DataError(path, "turn_direction", f"lane {lane_id}: got {turn!r}")
    l_n, r_n = tags.get("l_neighbor_id", "None"), tags.get("r_neighbor_id", "None")
    return Lane(
        lane_id=int(lane_id),
        centerline=pts,
        turn_direction=int(_TURN[turn]),
        is_intersection=_bool_tag(
            tags.get("is_intersection", "False"), path, lane_id, "is_intersection"
        ),
        has_traffic_control=_bool_tag(
            tags.get("has_traffic_control", "False"), path, lane_id, "has_traffic_control"
        ),
        l_neighbor_id=None if l_n == "None" else int(l_n),
        r_neighbor_id=None if r_n == "None" else int(r_n),
        predecessors=preds,
        successors=succs,
    )


def find_city_files(map_dir: Path) -> dict[str, tuple[str, Path]]:
    """City name -> (city id, vector map path) for every city in ``map_dir``."""
    if not map_dir.is_dir():
        raise DataError(map_dir, "map_dir", "map folder does not exist", "missing_map")
    found: dict[str, tuple[str, Path]] = {}
    for p in sorted(map_dir.glob("pruned_argoverse_*_vector_map.xml")):
        m = _XML_RE.search(p.name)
        if m:
            found[m.group(1)] = (m.group(2), p)
    return found


class Argoverse1Map:
    """One city's lane graph with a spatial index, and its drivable-area raster.

    Implements :class:`home_lab.types.MapSource`.
    """

    def __init__(
        self,
        city: str,
        lanes: list[Lane],
        drivable: np.ndarray,
        city_to_raster: np.ndarray,
        lane_width_m: float = DEFAULT_LANE_WIDTH_M,
    ) -> None:
        self.city = city
        self.lanes = lanes
        self.lane_ids = np.array([ln.lane_id for ln in lanes], dtype=np.int64)
        self.drivable = drivable.astype(bool)
        self.city_to_raster = np.asarray(city_to_raster, np.float64)
        self.lane_width_m = lane_width_m
        bboxes = np.array(
            [np.r_[ln.centerline.min(0), ln.centerline.max(0)] for ln in lanes], np.float64
        )
        self.index = LaneIndex.build(bboxes)
        #: (4,) xmin, ymin, xmax, ymax of the city's lanes (city metres)
        self.extent = np.r_[bboxes[:, :2].min(0), bboxes[:, 2:].max(0)]
        self._turn = np.array([ln.turn_direction for ln in lanes], np.int8)
        self._inter = np.array([ln.is_intersection for ln in lanes], bool)
        self._ctrl = np.array([ln.has_traffic_control for ln in lanes], bool)

    @staticmethod
    def load(map_dir: Path, city: str, lane_width_m: float = DEFAULT_LANE_WIDTH_M) -> Argoverse1Map:
        """Load ``city`` from an official-layout ``map_files/`` folder.

        Raises:
            DataError: unknown city, or a missing / corrupt map file.
        """
        map_dir = Path(map_dir)
        cities = find_city_files(map_dir)
        if city not in cities:
            raise DataError(
                map_dir,
                "CITY_NAME",
                f"unknown city {city!r}; maps found for {sorted(cities)}",
                "unknown_city",
            )
        city_id, xml_path = cities[city]
        da_path = map_dir / f"{city}_{city_id}_driveable_area_mat_2019_05_28.npy"
        se2_path = map_dir / f"{city}_{city_id}_npyimage_to_city_se2_2019_05_28.npy"
        arrays = []
        for p, shape in ((da_path, None), (se2_path, (3, 3))):
            try:
                arr = np.load(p)
            except (OSError, ValueError) as exc:
                raise DataError(
                    p, "", f"missing or unreadable map array: {exc}", "missing_map"
                ) from exc
            if (shape is not None and arr.shape != shape) or (shape is None and arr.ndim != 2):
                want = shape or "(H, W)"
                raise DataError(p, "", f"expected shape {want}, got {arr.shape}", "corrupt_map")
            arrays.append(arr)
        return Argoverse1Map(city, parse_vector_map(xml_path), arrays[0], arrays[1], lane_width_m)

    def lanes_near(self, center: np.ndarray, radius_m: float) -> np.ndarray:
        """Indices (into ``self.lanes``) of lanes within ``radius_m`` of a city point."""
        return self.index.query(np.asarray(center, np.float64), radius_m)

    def local_map(self, origin: np.ndarray, heading: float, radius_m: float) -> LocalMap:
        """Lanes and drivable area within ``radius_m`` of ``origin``, in the frame at that pose."""
        origin = np.asarray(origin, np.float64)
        c, s = np.cos(heading), np.sin(heading)
        rot = np.array([[c, -s], [s, c]])  # local -> city
        idx = self.lanes_near(origin, radius_m)
        center = Polylines.from_list([self.lanes[i].centerline for i in idx])
        center = Polylines(((center.points - origin) @ rot).astype(np.float32), center.offsets)
        half = 0.5 * self.lane_width_m
        drivable, transform = self._drivable_crop(origin, rot, radius_m)
        return LocalMap(
            centerlines=center,
            left_boundaries=offset_polylines(center, half),
            right_boundaries=offset_polylines(center, -half),
            turn_direction=self._turn[idx],
            is_intersection=self._inter[idx],
            has_traffic_control=self._ctrl[idx],
            drivable=drivable,
            drivable_transform=transform,
        )

    def _drivable_crop(
        self, origin: np.ndarray, rot: np.ndarray, radius_m: float
    ) -> tuple[np.ndarray, np.ndarray]:
        """Axis-aligned raster crop around ``origin`` and the local-metres -> crop-px matrix."""
        col_c, row_c, _ = self.city_to_raster @ np.r_[origin, 1.0]
        scale = float(np.hypot(*self.city_to_raster[:2, 0]))  # px per metre
        half = int(np.ceil(radius_m * scale)) + 1
        col0, row0 = int(round(col_c)) - half, int(round(row_c)) - half
        size = 2 * half + 1
        crop = np.zeros((size, size), bool)
        h, w = self.drivable.shape
        r_lo, r_hi = max(row0, 0), min(row0 + size, h)
        c_lo, c_hi = max(col0, 0), min(col0 + size, w)
        if r_lo < r_hi and c_lo < c_hi:
            crop[r_lo - row0 : r_hi - row0, c_lo - col0 : c_hi - col0] = self.drivable[
                r_lo:r_hi, c_lo:c_hi
            ]
        pose = np.eye(3)
        pose[:2, :2], pose[:2, 2] = rot, origin
        shift = np.array([[1.0, 0.0, -col0], [0.0, 1.0, -row0], [0.0, 0.0, 1.0]])
        return crop, shift @ self.city_to_raster @ pose

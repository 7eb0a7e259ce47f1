"""Write a :class:`RoadNetwork` as an Argoverse 1 ``map_files/`` city.

Files written for city ``{C}`` with id ``{I}``:

* ``pruned_argoverse_{C}_{I}_vector_map.xml``: root ``ArgoverseVectorMap`` with ``<node id x
  y>`` children followed by ``<way lane_id>`` children holding the tags
  ``has_traffic_control``, ``turn_direction``, ``is_intersection``, ``l_neighbor_id``,
  ``r_neighbor_id``, then ``<nd ref>`` centerline nodes, then repeated ``predecessor`` /
  ``successor`` tags (as in the public map files).
* ``{C}_{I}_driveable_area_mat_2019_05_28.npy``: (H, W) uint8, 1 m/px, 1 = drivable; row = y
  index, col = x index; pixel (col, row) is centred on city (x0 + col, y0 + row).
* ``{C}_{I}_npyimage_to_city_se2_2019_05_28.npy``: (3, 3) float64, city (x, y, 1) -> raster
  (col, row, 1), i.e. ``[[1, 0, -x0], [0, 1, -y0], [0, 0, 1]]``.
* ``{C}_{I}_ground_height_mat_2019_05_28.npy``: (H, W) float32 zeros (a flat world).
* ``{C}_{I}_halluc_bbox_table.npy``: (L, 4) float64 ``xmin, ymin, xmax, ymax`` per lane,
  the centerline's box grown by half a lane width; row ``i`` is lane
  ``{C}_{I}_tableidx_to_laneid_map.json[str(i)]``.
"""

from __future__ import annotations

import json
from pathlib import Path

import cv2
import numpy as np

from home_lab.io import write_bytes
from home_lab.synth.roads import LANE_WIDTH_M, RoadNetwork

RASTER_MARGIN_M = 30
_SUBPIXEL_BITS = 4


def _px(points: np.ndarray, x0: float, y0: float) -> np.ndarray:
    """City metres -> cv2 fixed-point pixel coordinates (col, row) << _SUBPIXEL_BITS."""
    scale = float(1 << _SUBPIXEL_BITS)
    return np.round((points - np.array([x0, y0])) * scale).astype(np.int32)


def raster_origin(net: RoadNetwork) -> tuple[float, float, int, int]:
    """City position (x0, y0) of raster pixel (0, 0) and the raster size (H, W)."""
    pts = np.concatenate([lane.points for lane in net.lanes], axis=0)
    lo = np.floor(pts.min(axis=0)) - RASTER_MARGIN_M
    hi = np.ceil(pts.max(axis=0)) + RASTER_MARGIN_M
    return float(lo[0]), float(lo[1]), int(hi[1] - lo[1]) + 1, int(hi[0] - lo[0]) + 1


def rasterize_drivable(net: RoadNetwork) -> tuple[np.ndarray, np.ndarray]:
    """Drivable area of a city at 1 m/px.

    Returns:
        raster: (H, W) uint8, 1 where drivable.
        city_to_raster: (3, 3) float64 matrix mapping city (x, y, 1) to (col, row, 1).
    """
    x0, y0, h, w = raster_origin(net)
    img = np.zeros((h, w), np.uint8)
    shift = _SUBPIXEL_BITS
    for poly in net.paint.polygons:
        cv2.fillPoly(img, [_px(poly, x0, y0)], 1, lineType=cv2.LINE_8, shift=shift)
    for line, width in net.paint.strokes:
        cv2.polylines(img, [_px(line, x0, y0)], False, 1, int(round(width)), cv2.LINE_8, shift)
    for centre, radius in net.paint.discs:
        c = tuple(int(v) for v in _px(centre[None], x0, y0)[0])
        cv2.circle(img, c, int(round(radius * (1 << shift))), 1, -1, cv2.LINE_8, shift)
    for centre, radius in net.paint.holes:
        c = tuple(int(v) for v in _px(centre[None], x0, y0)[0])
        cv2.circle(img, c, int(round(radius * (1 << shift))), 0, -1, cv2.LINE_8, shift)
    mat = np.array([[1.0, 0.0, -x0], [0.0, 1.0, -y0], [0.0, 0.0, 1.0]])
    return img, mat


def _fmt(v: float) -> str:
    return f"{v:.3f}"


def vector_map_xml(net: RoadNetwork) -> str:
    """The vector map XML text of a network (node ids are global, consecutive)."""
    out = ["<?xml version='1.0' encoding='UTF-8'?>", "<ArgoverseVectorMap>"]
    node_ids: list[range] = []
    nid = 0
    for lane in net.lanes:
        node_ids.append(range(nid, nid + len(lane.points)))
        for x, y in lane.points:
            out.append(f'  <node id="{nid}" x="{_fmt(x)}" y="{_fmt(y)}" />')
            nid += 1
    ids = [lane.lane_id for lane in net.lanes]
    for lane, refs in zip(net.lanes, node_ids, strict=True):
        left = str(ids[lane.left]) if lane.left >= 0 else "None"
        right = str(ids[lane.right]) if lane.right >= 0 else "None"
        out.append(f'  <way lane_id="{lane.lane_id}">')
        out.append(f'    <tag k="has_traffic_control" v="{lane.has_control}" />')
        out.append(f'    <tag k="turn_direction" v="{lane.turn.name}" />')
        out.append(f'    <tag k="is_intersection" v="{lane.is_intersection}" />')
        out.append(f'    <tag k="l_neighbor_id" v="{left}" />')
        out.append(f'    <tag k="r_neighbor_id" v="{right}" />')
        out.extend(f'    <nd ref="{r}" />' for r in refs)
        out.extend(f'    <tag k="predecessor" v="{ids[p]}" />' for p in lane.predecessors)
        out.extend(f'    <tag k="successor" v="{ids[s]}" />' for s in lane.successors)
        out.append("  </way>")
    out.append("</ArgoverseVectorMap>")
    return "\n".join(out) + "\n"


def halluc_bbox_table(net: RoadNetwork) -> np.ndarray:
    """(L, 4) float64 per-lane ``xmin, ymin, xmax, ymax`` grown by half a lane width."""
    half = LANE_WIDTH_M / 2
    rows = [
        np.concatenate([lane.points.min(axis=0) - half, lane.points.max(axis=0) + half])
        for lane in net.lanes
    ]
    return np.array(rows, dtype=np.float64)


def _npy_bytes(arr: np.ndarray) -> bytes:
    import io

    buf = io.BytesIO()
    np.save(buf, arr, allow_pickle=False)
    return buf.getvalue()


def write_map_files(net: RoadNetwork, map_dir: Path) -> list[Path]:
    """Write one city's Argoverse 1 map files into ``map_dir`` (created if needed).

    Args:
        net: the city.
        map_dir: the ``map_files`` folder.

    Returns:
        The written paths.
    """
    map_dir.mkdir(parents=True, exist_ok=True)
    tag = f"{net.city}_{net.city_id}"
    raster, mat = rasterize_drivable(net)
    files: dict[str, bytes] = {
        f"pruned_argoverse_{tag}_vector_map.xml": vector_map_xml(net).encode(),
        f"{tag}_driveable_area_mat_2019_05_28.npy": _npy_bytes(raster),
        f"{tag}_npyimage_to_city_se2_2019_05_28.npy": _npy_bytes(mat),
        f"{tag}_ground_height_mat_2019_05_28.npy": _npy_bytes(np.zeros(raster.shape, np.float32)),
        f"{tag}_halluc_bbox_table.npy": _npy_bytes(halluc_bbox_table(net)),
        f"{tag}_tableidx_to_laneid_map.json": json.dumps(
            {str(i): lane.lane_id for i, lane in enumerate(net.lanes)}, indent=1
        ).encode(),
    }
    paths = []
    for name, data in files.items():
        write_bytes(map_dir / name, data)
        paths.append(map_dir / name)
    return paths

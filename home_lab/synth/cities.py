"""Procedural cities: a jittered street grid (SYN) and a roundabout + highway town (SYR).

Both are deterministic functions of a numpy Generator. The grid city has 3- and 4-way
junctions (some stop controlled, some not), curved streets and 1-3 lanes per direction; the
second town has a single-lane roundabout with four arms and a two-lane highway with an on-ramp
merge and an off-ramp diverge.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from home_lab.synth.roads import (
    LANE_WIDTH_M,
    SHOULDER_M,
    Carriageway,
    Lane,
    RoadNetwork,
    arc,
    hermite,
    offset_polyline,
    quadratic,
    trim_polyline,
    turn_of,
)
from home_lab.types import TurnDirection

SEGMENT_LENGTH_M = 35.0


@dataclass
class _Node:
    xy: np.ndarray
    junction: int = -1  # junction index, -1 for a map-boundary end
    radius_m: float = 0.0
    incoming: list[Carriageway] = field(default_factory=list)
    outgoing: list[tuple[Carriageway, int]] = field(default_factory=list)  # (cw, edge id)
    incoming_edges: list[int] = field(default_factory=list)


def _paint_road(net: RoadNetwork, spine: np.ndarray, n_lanes: int) -> None:
    half = n_lanes * LANE_WIDTH_M + SHOULDER_M
    left, right = offset_polyline(spine, half), offset_polyline(spine, -half)
    net.paint.polygons.append(np.concatenate([left, right[::-1]], axis=0))


def _add_road(
    net: RoadNetwork, nodes: list[_Node], a: int, b: int, n_lanes: int, bulge_m: float, edge: int
) -> None:
    """Two carriageways between nodes ``a`` and ``b``, trimmed to the junction radii."""
    spine = quadratic(nodes[a].xy, nodes[b].xy, bulge_m, 2.0)
    spine = trim_polyline(spine, nodes[a].radius_m, nodes[b].radius_m)
    _paint_road(net, spine, n_lanes)
    for src, dst, line in ((a, b, spine), (b, a, spine[::-1].copy())):
        cw = net.add_carriageway(line, n_lanes, SEGMENT_LENGTH_M)
        nodes[src].outgoing.append((cw, edge))
        nodes[dst].incoming.append(cw)
        nodes[dst].incoming_edges.append(edge)


def _end_heading(cw: Carriageway, start: bool) -> np.ndarray:
    s = cw.spine
    return s[1] - s[0] if start else s[-1] - s[-2]


def _connect_junction(net: RoadNetwork, node: _Node) -> None:
    """Connectors for every (incoming, outgoing) pair of carriageways of one junction."""
    j, control = node.junction, net.junction_control[node.junction]
    for cin, edge_in in zip(node.incoming, node.incoming_edges, strict=True):
        h_in = _end_heading(cin, start=False)
        outs = [(c, turn_of(h_in, _end_heading(c, True))) for c, e in node.outgoing if e != edge_in]
        for k in range(cin.n_lanes):
            last = cin.last(k)
            net.lanes[last].end_junction, net.lanes[last].approach = j, cin.approach
            net.lanes[last].has_control = control
            for cout, turn in outs:
                n_out = cout.n_lanes
                if turn == TurnDirection.RIGHT and k == cin.n_lanes - 1:
                    k_out = n_out - 1
                elif turn == TurnDirection.LEFT and k == 0:
                    k_out = 0
                elif turn == TurnDirection.NONE:
                    k_out = min(k, n_out - 1)
                else:
                    continue
                net.connect(last, cout.first(k_out), turn, j, cin.approach, control)
            if not net.lanes[last].successors:  # e.g. middle lane at a T: go the least bend
                cout, turn = min(outs, key=lambda o: o[1] != TurnDirection.NONE)
                net.connect(
                    last, cout.first(min(k, cout.n_lanes - 1)), turn, j, cin.approach, control
                )
    for lane in net.lanes:
        if lane.inside_junction == j:
            net.paint.strokes.append((lane.points, LANE_WIDTH_M + 1.0))


def build_grid_city(
    rng: np.random.Generator, city: str = "SYN", city_id: int = 10000
) -> RoadNetwork:
    """A 3 x 3 jittered street grid with curved streets and boundary arms.

    Args:
        rng: source of all random choices.
        city: three-letter city name.
        city_id: five-digit city id.

    Returns:
        The city's road network.
    """
    net = RoadNetwork(city, city_id)
    nodes = _grid_junctions(net, rng, spacing_m=170.0, n=3)
    edges = _thin_out(nodes, _grid_edges(nodes, rng, n=3), rng)
    lanes_of = [int(rng.choice([1, 2, 3], p=[0.45, 0.4, 0.15])) for _ in edges]
    for e, (a, b) in enumerate(edges):
        for v in (a, b):
            if nodes[v].junction >= 0:
                width = lanes_of[e] * LANE_WIDTH_M + SHOULDER_M
                nodes[v].radius_m = max(nodes[v].radius_m, width + 4.0)
    for e, (a, b) in enumerate(edges):
        internal = nodes[a].junction >= 0 and nodes[b].junction >= 0
        bulge = float(rng.uniform(-12, 12)) if internal and rng.random() < 0.4 else 0.0
        _add_road(net, nodes, a, b, lanes_of[e], bulge, e)
    for node in nodes:
        if node.junction >= 0:
            net.paint.discs.append((node.xy, node.radius_m + 1.0))
            _connect_junction(net, node)
    return net


def _grid_junctions(
    net: RoadNetwork, rng: np.random.Generator, spacing_m: float, n: int
) -> list[_Node]:
    """The n x n junctions, row after row, jittered by up to 15 m; 30% stop controlled."""
    nodes: list[_Node] = []
    for iy in range(n):
        for ix in range(n):
            xy = np.array([ix * spacing_m, iy * spacing_m]) + rng.uniform(-15, 15, 2)
            net.junction_control.append(bool(rng.random() < 0.3))
            nodes.append(_Node(xy, junction=len(net.junction_control) - 1))
    return nodes


def _grid_edges(nodes: list[_Node], rng: np.random.Generator, n: int) -> list[tuple[int, int]]:
    """Streets between grid neighbours, then one boundary arm per perimeter junction pointing
    away from the grid centre (its far end is appended to ``nodes``)."""
    edges: list[tuple[int, int]] = []
    for iy in range(n):
        for ix in range(n):
            i = iy * n + ix
            if ix + 1 < n:
                edges.append((i, i + 1))
            if iy + 1 < n:
                edges.append((i, i + n))
    for i in range(n * n):
        ix, iy = i % n, i // n
        if ix in (0, n - 1) or iy in (0, n - 1):
            out = np.array([np.sign(ix - 1), np.sign(iy - 1)], dtype=float)
            if abs(out[0]) > 0 and abs(out[1]) > 0:
                out[rng.integers(2)] = 0.0
            nodes.append(_Node(nodes[i].xy + out * rng.uniform(110, 140)))
            edges.append((i, len(nodes) - 1))
    return edges


def _thin_out(
    nodes: list[_Node], edges: list[tuple[int, int]], rng: np.random.Generator
) -> list[tuple[int, int]]:
    """Drop about half of the streets between two junctions that both keep more than three
    (which makes 3-way junctions), visiting the streets in random order."""
    degree = np.bincount(np.array(edges).ravel(), minlength=len(nodes))
    for e in rng.permutation(len(edges)):
        a, b = edges[e]
        both = nodes[a].junction >= 0 and nodes[b].junction >= 0
        if both and min(degree[a], degree[b]) > 3 and rng.random() < 0.5:
            degree[a] -= 1
            degree[b] -= 1
            edges[e] = (-1, -1)
    return [e for e in edges if e[0] >= 0]


def _add_roundabout(net: RoadNetwork, rng: np.random.Generator, centre: np.ndarray) -> None:
    """Single-lane counter-clockwise roundabout with four single-lane-per-direction arms."""
    ring_r, arm_r, delta = 24.0, 40.0, 0.42
    thetas = np.deg2rad(np.arange(4) * 90.0 + rng.uniform(-12, 12, 4))
    entries, exits = [], []
    for th in thetas:
        u = np.array([np.cos(th), np.sin(th)])
        far = centre + u * float(rng.uniform(150, 190))
        near = centre + u * arm_r
        spine = np.linspace(near, far, 40)
        _paint_road(net, spine, 1)
        out_cw = net.add_carriageway(spine, 1, SEGMENT_LENGTH_M)
        in_cw = net.add_carriageway(spine[::-1].copy(), 1, SEGMENT_LENGTH_M)
        entries.append(in_cw.last(0))
        exits.append(out_cw.first(0))
    marks = sorted(
        [(float(th - delta) % (2 * np.pi), "exit", i) for i, th in enumerate(thetas)]
        + [(float(th + delta) % (2 * np.pi), "entry", i) for i, th in enumerate(thetas)]
    )
    arcs = []
    for m, (a0, _, _) in enumerate(marks):
        a1 = marks[(m + 1) % len(marks)][0]
        a1 = a1 + 2 * np.pi if a1 <= a0 else a1
        pts = arc(centre, ring_r, a0, a1, 1.5)
        arcs.append(net.add_lane(Lane(net.next_id(), pts, is_intersection=True)))
    for m in range(len(arcs)):
        net.link(arcs[m - 1], arcs[m])
    for m, (_, kind, i) in enumerate(marks):
        ring_pts = net.lanes[arcs[m]].points
        if kind == "entry":  # arc m starts at the entry point: entry merges into arc m
            pa = net.lanes[entries[i]].points
            pts = hermite(pa[-1], pa[-1] - pa[-2], ring_pts[0], ring_pts[1] - ring_pts[0], 1.0)
            idx = net.add_lane(Lane(net.next_id(), pts, TurnDirection.RIGHT, True))
            net.link(entries[i], idx)
            net.link(idx, arcs[m])
        else:  # arc m starts at the exit point: the arc before it may leave here
            pb = net.lanes[exits[i]].points
            prev = net.lanes[arcs[m - 1]].points
            pts = hermite(prev[-1], prev[-1] - prev[-2], pb[0], pb[1] - pb[0], 1.0)
            idx = net.add_lane(Lane(net.next_id(), pts, TurnDirection.RIGHT, True))
            net.link(arcs[m - 1], idx)
            net.link(idx, exits[i])
        net.paint.strokes.append((net.lanes[idx].points, LANE_WIDTH_M + 2.0))
    net.paint.discs.append((centre, ring_r + LANE_WIDTH_M / 2 + 1.5))
    net.paint.holes.append((centre, ring_r - LANE_WIDTH_M / 2 - 1.5))


def _add_ramp(net: RoadNetwork, a: int, b: int | None, side_pt: np.ndarray, merge: bool) -> None:
    """On-ramp from ``side_pt`` merging before lane ``a``'s successor, or off-ramp after ``a``."""
    lane_a = net.lanes[a].points
    tangent = lane_a[-1] - lane_a[-2]
    if merge:
        assert b is not None
        pb = net.lanes[b].points
        pts = hermite(side_pt, tangent, pb[0], pb[1] - pb[0], 1.5)
        idx = net.add_lane(Lane(net.next_id(), pts))
        net.link(idx, b)
    else:
        pts = hermite(lane_a[-1], tangent, side_pt, tangent, 1.5)
        idx = net.add_lane(Lane(net.next_id(), pts, TurnDirection.RIGHT))
        net.link(a, idx)
    net.paint.strokes.append((net.lanes[idx].points, LANE_WIDTH_M + 3.0))


def _add_highway(
    net: RoadNetwork, rng: np.random.Generator, p0: np.ndarray, p1: np.ndarray
) -> None:
    """Two-lane dual carriageway with an on-ramp and an off-ramp on each side."""
    spine = quadratic(p0, p1, float(rng.uniform(-30, 30)), 2.0)
    _paint_road(net, spine, 2)
    first = len(net.lanes)
    for line in (spine, spine[::-1].copy()):
        cw = net.add_carriageway(line, 2, 50.0)
        right = cw.segments[1]
        n_seg = len(right)
        m_merge, m_div = max(1, n_seg // 3), max(2, (3 * n_seg) // 4)
        pts = net.lanes[right[m_merge]].points
        back = pts[0] - 90.0 * (pts[1] - pts[0]) / np.linalg.norm(pts[1] - pts[0])
        side = offset_polyline(np.stack([back, pts[0]]), -22.0)[0]
        _add_ramp(net, right[m_merge - 1], right[m_merge], side, merge=True)
        end = net.lanes[right[m_div]].points
        fwd = end[-1] + 90.0 * (end[-1] - end[-2]) / np.linalg.norm(end[-1] - end[-2])
        side = offset_polyline(np.stack([end[-1], fwd]), -22.0)[1]
        _add_ramp(net, right[m_div], None, side, merge=False)
        for m, idx in enumerate(right):  # no pulling over across the ramps
            if m_merge - 2 <= m <= m_div + 1:
                net.lanes[idx].road_after_m = 0.0
    for lane in net.lanes[first:]:
        lane.highway = True


def build_ring_city(
    rng: np.random.Generator, city: str = "SYR", city_id: int = 10001
) -> RoadNetwork:
    """A roundabout town plus a highway with on/off ramps.

    Args:
        rng: source of all random choices.
        city: three-letter city name.
        city_id: five-digit city id.

    Returns:
        The city's road network.
    """
    net = RoadNetwork(city, city_id)
    _add_roundabout(net, rng, np.array([0.0, 0.0]))
    _add_highway(net, rng, np.array([-400.0, 320.0]), np.array([400.0, 320.0]))
    return net

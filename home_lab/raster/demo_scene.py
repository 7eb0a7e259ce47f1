"""A seeded synthetic :class:`AgentSample` with curved two-way roads and moving agents.

For the rasterizer's benchmark and picture when no dataset is at hand: about 60 lanes and 30
agents in a +-80 m window, like a busy Argoverse scene. Not a traffic simulator (that is
HOME-Synth): agents just drive along lane centerlines at constant speed.
"""

from __future__ import annotations

import numpy as np

from home_lab.geometry import Grid, to_cv_fixed_point
from home_lab.types import DEFAULT_LANE_WIDTH_M, AgentSample, AgentType, LocalMap, Polylines

_MASK_RESOLUTION_M = 0.5
_STEP_M = 2.0  # centerline vertex spacing
_MIN_GAP_M = 5.5  # closest approach of two agents' centres (a car length and a margin)


def _arc(start: np.ndarray, heading: float, curvature: float, length_m: float) -> np.ndarray:
    """(n, 2) points every ``_STEP_M`` along a circular arc (straight if curvature is 0)."""
    s = np.arange(0.0, length_m + 1e-9, _STEP_M)
    theta = heading + curvature * s
    if abs(curvature) < 1e-9:
        dx, dy = s * np.cos(heading), s * np.sin(heading)
    else:
        dx = (np.sin(theta) - np.sin(heading)) / curvature
        dy = (np.cos(heading) - np.cos(theta)) / curvature
    return np.stack([start[0] + dx, start[1] + dy], axis=1)


def _offset(line: np.ndarray, dist_m: float) -> np.ndarray:
    """(n, 2) the polyline shifted ``dist_m`` to its left (negative: right)."""
    tangent = np.gradient(line, axis=0)
    tangent /= np.linalg.norm(tangent, axis=1, keepdims=True)
    return line + dist_m * np.stack([-tangent[:, 1], tangent[:, 0]], axis=1)


def _roads(
    rng: np.random.Generator, num_lanes: int, window_m: float, length_m: tuple[float, float]
) -> list[np.ndarray]:
    """Centerlines: the target's straight two-way road along x, then random curved roads.

    The target's road runs from x = -40 m to +40 m in 20 m lane segments each way (like a
    map's lane segments); every other road is a pair of opposite lanes of random length in
    ``length_m`` starting inside +-``window_m``.
    """
    half = DEFAULT_LANE_WIDTH_M / 2.0
    lines: list[np.ndarray] = []
    for x0 in (-40.0, -20.0, 0.0, 20.0):
        lane = _arc(np.array([x0, 0.0]), 0.0, 0.0, 20.0)
        lines += [lane, _offset(lane, 2 * half)[::-1]]
    while len(lines) < num_lanes:
        start = rng.uniform(-window_m, window_m, size=2)
        length = rng.uniform(*length_m)
        centre = _arc(start, rng.uniform(-np.pi, np.pi), rng.uniform(-0.03, 0.03), length)
        lines.append(_offset(centre, -half))
        if len(lines) < num_lanes:
            lines.append(_offset(centre, half)[::-1])
    return lines[:num_lanes]


def _along(line: np.ndarray, s: np.ndarray) -> np.ndarray:
    """(len(s), 2) points at arclengths ``s`` (clamped) along the polyline ``line``."""
    cum = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(line, axis=0), axis=1))])
    return np.stack([np.interp(s, cum, line[:, 0]), np.interp(s, cum, line[:, 1])], axis=1)


def _place_agent(
    rng: np.random.Generator, centers: list[np.ndarray], t: np.ndarray, placed: np.ndarray
) -> np.ndarray:
    """(T_h, 2) track of a new agent driving along a random lane at constant speed.

    Like real traffic, it keeps at least ``_MIN_GAP_M`` from the agents already ``placed``
    (A', T_h, 2) at every step (up to 100 draws, then the last one is kept).
    """
    track = np.zeros((len(t), 2))
    for _ in range(100):
        line = centers[rng.integers(len(centers))]
        length = float(np.sum(np.linalg.norm(np.diff(line, axis=0), axis=1)))
        speed = rng.uniform(0.0, 12.0)
        s_now = rng.uniform(min(length, -speed * t[0]), length)  # history stays on the lane
        track = _along(line, s_now + speed * t)
        if np.min(np.linalg.norm(placed - track, axis=-1), initial=np.inf) >= _MIN_GAP_M:
            break
    return track


def _drivable(
    lefts: list[np.ndarray], rights: list[np.ndarray], radius_m: float
) -> tuple[np.ndarray, np.ndarray]:
    """Bool mask of the lanes' surfaces at 0.5 m/px around the origin, and its transform."""
    import cv2

    grid = Grid(int(2 * radius_m / _MASK_RESOLUTION_M) + 1, _MASK_RESOLUTION_M)
    mask = np.zeros((grid.size_px, grid.size_px), np.uint8)
    polys = [
        to_cv_fixed_point(grid, np.concatenate([l, r[::-1]]), 0)
        for l, r in zip(lefts, rights, strict=True)
    ]
    for poly in polys:
        cv2.fillPoly(mask, [poly], 1)
    return mask.astype(bool), grid.metres_to_pixels_affine()


def synthetic_sample(
    seed: int = 0,
    num_lanes: int = 60,
    num_agents: int = 30,
    num_history: int = 20,
    radius_m: float = 80.0,
    lane_length_m: tuple[float, float] = (10.0, 40.0),
    dt_s: float = 0.1,
) -> AgentSample:
    """A busy synthetic sample: target driving along +x to the origin, agents on the lanes.

    Args:
        seed: generator seed (same seed, same sample).
        num_lanes: number of directed lanes L.
        num_agents: number of agents A, target included.
        num_history: observed steps T_h.
        radius_m: half-side of the square window holding the map (lanes start within
            +-0.7 ``radius_m``).
        lane_length_m: range of the random lanes' lengths (Argoverse 2 lane segments are
            about 20 m long; (70, 90) gives a dense stress scene).
        dt_s: time step in seconds.
    """
    rng = np.random.default_rng(seed)
    half = DEFAULT_LANE_WIDTH_M / 2.0
    centers = _roads(rng, num_lanes, 0.7 * radius_m, lane_length_m)
    lefts = [_offset(c, half) for c in centers]
    rights = [_offset(c, -half) for c in centers]
    t = dt_s * (np.arange(num_history) - (num_history - 1))  # (T_h,) <= 0
    history = np.zeros((num_agents, num_history, 2), np.float32)
    valid = np.ones((num_agents, num_history), dtype=bool)
    history[0, :, 0] = 8.0 * t  # the target at 8 m/s along +x, at the origin now
    for a in range(1, num_agents):
        history[a] = _place_agent(rng, centers, t, history[:a])
        valid[a, : rng.integers(0, num_history // 2)] = False  # tracks that appear late
    history[~valid] = 0.0
    mask, transform = _drivable(lefts, rights, radius_m)
    local = LocalMap(
        centerlines=Polylines.from_list(centers),
        left_boundaries=Polylines.from_list(lefts),
        right_boundaries=Polylines.from_list(rights),
        turn_direction=np.zeros(num_lanes, np.int8),
        is_intersection=np.zeros(num_lanes, bool),
        has_traffic_control=np.zeros(num_lanes, bool),
        drivable=mask,
        drivable_transform=transform,
    )
    types = np.full(num_agents, AgentType.VEHICLE, np.int8)
    types[0] = AgentType.TARGET
    return AgentSample(
        seq_id=f"synthetic-{seed}",
        city="SYNTH",
        origin=np.zeros(2),
        heading=0.0,
        history=history,
        history_valid=valid,
        history_time=t.astype(np.float32),
        agent_types=types,
        track_ids=[str(a) for a in range(num_agents)],
        map=local,
    )

"""Scene (city frame, all tracks) -> AgentSample (target frame, target + nearest neighbours)."""

from __future__ import annotations

from typing import Final

import numpy as np

from home_lab.types import AgentSample, Scene, rotation_matrix

#: Minimum travelled distance (m) over which the heading is measured from motion.
_HEADING_BASE_M: Final = 1.0


def heading_from_motion(
    track: np.ndarray, valid: np.ndarray, base_m: float = _HEADING_BASE_M
) -> float:
    """Heading (rad) of the last valid position, from the motion that leads to it.

    Uses the most recent earlier valid position at least ``base_m`` away, which keeps the
    angle stable under observation noise; a track that never moves that far falls back to
    its total displacement, and a track with no displacement to 0.

    Args:
        track: (T, 2) positions, metres.
        valid: (T,) bool.
    """
    pts = track[valid]
    if len(pts) < 2:
        return 0.0
    last = pts[-1]
    dist = np.linalg.norm(pts[:-1] - last, axis=1)
    far = np.flatnonzero(dist >= base_m)
    ref = pts[far[-1]] if len(far) else pts[0]
    d = last - ref
    if not np.any(d):
        return 0.0
    return float(np.arctan2(d[1], d[0]))


def build_sample(
    scene: Scene,
    max_agents: int = 32,
    map_radius_m: float = 80.0,
    neighbour_radius_m: float = 100.0,
) -> AgentSample:
    """Cut the target-centred sample out of a scene.

    The frame: origin at the target's last observed position, +x along its heading (the
    source's heading where it has one, AV2, else from motion). Neighbours: tracks with at
    least one observed step, whose last observed position lies within
    ``neighbour_radius_m`` of the target, nearest first, at most ``max_agents - 1``.

    Args:
        scene: the sequence.
        max_agents: A, target included.
        map_radius_m: radius of the local map (80 m covers the paper's +-56 m raster
            under the largest augmentation rotation, 56 * sqrt(2) = 79.2 m).
        neighbour_radius_m: neighbours farther than this are dropped.
    """
    t_h = scene.num_history
    origin, heading = target_frame(scene)
    rot = rotation_matrix(heading)  # local -> city
    rows = nearest_tracks(scene, origin, max_agents, neighbour_radius_m)
    obs, obs_valid = scene.positions[rows, :t_h], scene.valid[rows, :t_h]
    history = ((obs - origin) @ rot).astype(np.float32)
    history[~obs_valid] = 0.0
    extra: dict[str, np.ndarray] = {}
    if scene.headings is not None:  # measured headings (AV2): the rasterizer draws boxes with them
        rel = scene.headings[rows, :t_h] - heading
        extra["history_heading"] = np.where(obs_valid, np.angle(np.exp(1j * rel)), 0.0).astype(
            np.float32
        )
    future, future_valid = _target_future(scene, origin, rot)
    return AgentSample(
        seq_id=scene.seq_id,
        city=scene.city,
        origin=origin,
        heading=heading,
        history=history,
        history_valid=obs_valid.copy(),
        history_time=(scene.timestamps[:t_h] - scene.timestamps[t_h - 1]).astype(np.float32),
        agent_types=scene.agent_types[rows].copy(),
        track_ids=[scene.track_ids[i] for i in rows],
        map=scene.map.local_map(origin, heading, map_radius_m),
        future=future,
        future_valid=future_valid,
        extra=extra,
    )


def target_frame(scene: Scene) -> tuple[np.ndarray, float]:
    """Origin (2,) city metres and heading (rad) of the sample frame.

    The origin is the target's last observed position; the heading the source's measured one
    at that step (AV2) if valid, else :func:`heading_from_motion` of the observed track.
    """
    t_h, ti = scene.num_history, scene.target_index
    obs, obs_valid = scene.positions[ti, :t_h], scene.valid[ti, :t_h]
    origin = obs[t_h - 1].copy()
    if scene.headings is not None and scene.valid[ti, t_h - 1]:
        return origin, float(scene.headings[ti, t_h - 1])
    return origin, heading_from_motion(obs, obs_valid)


def nearest_tracks(
    scene: Scene, origin: np.ndarray, max_agents: int, neighbour_radius_m: float
) -> np.ndarray:
    """(A',) int rows of the sample's tracks: the target, then its neighbours nearest first.

    Args:
        scene: the sequence.
        origin: (2,) city metres, the target's last observed position.
        max_agents: A, the most rows returned (target included).
        neighbour_radius_m: tracks whose last observed position is farther are dropped
            (tracks never observed are dropped too).
    """
    t_h, ti = scene.num_history, scene.target_index
    obs, obs_valid = scene.positions[:, :t_h], scene.valid[:, :t_h]
    has_obs = obs_valid.any(axis=1)
    last_idx = t_h - 1 - np.argmax(obs_valid[:, ::-1], axis=1)
    last_pos = obs[np.arange(len(obs)), last_idx]
    dist = np.linalg.norm(last_pos - origin, axis=1)
    cand = np.flatnonzero(has_obs & (dist <= neighbour_radius_m) & (np.arange(len(obs)) != ti))
    cand = cand[np.argsort(dist[cand], kind="stable")][: max_agents - 1]
    return np.r_[ti, cand]


def _target_future(
    scene: Scene, origin: np.ndarray, rot: np.ndarray
) -> tuple[np.ndarray | None, np.ndarray | None]:
    """The target's (T_f, 2) float32 future in the frame (zero where not valid) and (T_f,)
    validity, or ``(None, None)`` for a scene without future (a test split)."""
    if scene.num_future <= 0:
        return None, None
    t_h, ti = scene.num_history, scene.target_index
    fut_valid = scene.valid[ti, t_h:]
    future = ((scene.positions[ti, t_h:] - origin) @ rot).astype(np.float32)
    future[~fut_valid] = 0.0
    return future, fut_valid.copy()

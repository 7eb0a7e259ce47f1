"""Agent histories: headings from motion, oriented boxes, and the agent-encoder tensor."""

from __future__ import annotations

import numpy as np

from home_lab.types import AgentSample

#: ``AgentSample.extra`` key of optional measured headings (A, T_h) radians, target frame.
HISTORY_HEADING_KEY = "history_heading"


def _fill_from_nearest_valid(values: np.ndarray, good: np.ndarray, default: float) -> np.ndarray:
    """(A, T): each entry where ``good`` is False takes the last good value before it along T,
    else the first good one after it, else ``default``."""
    A, T = good.shape
    steps = np.broadcast_to(np.arange(T), (A, T))
    before = np.maximum.accumulate(np.where(good, steps, -1), axis=1)
    after = np.minimum.accumulate(np.where(good, steps, T)[:, ::-1], axis=1)[:, ::-1]
    src = np.where(before >= 0, before, after)
    has_any = src < T
    picked = np.take_along_axis(values, np.minimum(src, T - 1), axis=1)
    return np.where(has_any, picked, default)


def motion_headings(positions: np.ndarray, valid: np.ndarray, min_motion_m: float) -> np.ndarray:
    """(A, T) headings (radians, target frame) estimated from the agents' motion.

    The heading at step t is the direction of the step from t - 1 to t when both are valid and
    the agent moved at least ``min_motion_m`` metres; other steps take the heading of the
    nearest earlier such step, else the nearest later one, else 0 (the target frame's +x: for
    the target that is its heading by construction of the frame; a never-moving neighbour has
    no observable heading).

    Args:
        positions: (A, T, 2) metres.
        valid: (A, T) bool.
        min_motion_m: smallest displacement per step that defines a heading.
    """
    A, T = valid.shape
    if T < 2:
        return np.zeros((A, T), np.float64)
    delta = (positions[:, 1:] - positions[:, :-1]).astype(np.float64)  # (A, T-1, 2)
    moved = valid[:, 1:] & valid[:, :-1] & (np.hypot(delta[..., 0], delta[..., 1]) >= min_motion_m)
    theta = np.zeros((A, T), np.float64)
    theta[:, 1:] = np.arctan2(delta[..., 1], delta[..., 0])
    good = np.zeros((A, T), dtype=bool)
    good[:, 1:] = moved
    return _fill_from_nearest_valid(theta, good, 0.0)


def box_corner_planes(
    x: np.ndarray, y: np.ndarray, headings: np.ndarray, length_m: float, width_m: float
) -> tuple[np.ndarray, np.ndarray]:
    """Corners of boxes centred at (``x``, ``y``) (...,) along ``headings`` (...,) radians.

    Returns:
        Corner x and y, each (..., 4) metres, in the order front-left, rear-left, rear-right,
        front-right (a simple polygon).
    """
    lx = 0.5 * np.array([length_m, -length_m, -length_m, length_m])
    ly = 0.5 * np.array([width_m, width_m, -width_m, -width_m])
    c, s = np.cos(headings)[..., None], np.sin(headings)[..., None]  # (..., 1)
    return x[..., None] + c * lx - s * ly, y[..., None] + s * lx + c * ly


def box_corners(
    centres: np.ndarray, headings: np.ndarray, length_m: float, width_m: float
) -> np.ndarray:
    """(..., 4, 2) corners (metres) of boxes centred at ``centres`` (..., 2), along ``headings``.

    The corners of :func:`box_corner_planes`, stacked.
    """
    x, y = box_corner_planes(centres[..., 0], centres[..., 1], headings, length_m, width_m)
    return np.stack([x, y], axis=-1)


def history_tensor(sample: AgentSample, max_agents: int) -> np.ndarray:
    """(max_agents, T_h, 4) float32 agent-encoder input: x, y, padding flag, time.

    Matches ``Batch.history`` (one sample): per agent and observed step, the position (metres,
    target frame), a padding flag (1.0 where the step is missing), and the step's time
    (seconds, <= 0). Missing steps are zero-padded: (0, 0, 1, 0). Row 0 is the target; the
    first ``max_agents`` agents of the sample are kept (the data layer orders them), and rows
    past the sample's agents are padding, all (0, 0, 1, 0) (see :func:`agent_mask`).

    Args:
        sample: the sample, with ``history`` (A, T_h, 2), ``history_valid`` (A, T_h) and
            ``history_time`` (T_h,).
        max_agents: number of rows A of the output, >= 1.
    """
    if max_agents < 1:
        raise ValueError(f"history_tensor: max_agents must be >= 1, got {max_agents}")
    A, T = sample.history_valid.shape
    if sample.history.shape != (A, T, 2) or sample.history_time.shape != (T,):
        raise ValueError(
            f"AgentSample {sample.seq_id}: history {sample.history.shape}, history_valid "
            f"{sample.history_valid.shape} and history_time {sample.history_time.shape} "
            "must be (A, T_h, 2), (A, T_h) and (T_h,)"
        )
    n = min(A, max_agents)
    out = np.zeros((max_agents, T, 4), np.float32)
    out[:, :, 2] = 1.0
    valid = sample.history_valid[:n]
    out[:n, :, 0:2] = np.where(valid[..., None], sample.history[:n], 0.0)
    out[:n, :, 2] = np.where(valid, 0.0, 1.0)
    out[:n, :, 3] = np.where(valid, sample.history_time[None, :], 0.0)
    return out


def agent_mask(sample: AgentSample, max_agents: int) -> np.ndarray:
    """(max_agents,) bool, True for the rows of :func:`history_tensor` holding real agents."""
    mask = np.zeros(max_agents, dtype=bool)
    mask[: min(sample.num_agents, max_agents)] = True
    return mask

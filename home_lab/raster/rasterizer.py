"""The HOME rasterizer: an :class:`AgentSample` -> the (C, H, W) uint8 input image.

Output dtype: uint8 (0..255), kept until the batch is on the model's device (the model divides
by 255 there). Every channel is a coverage in [0, 1] for which 8 bits (1/255 steps) are ample:
anti-aliasing needs a few levels, the hue encoding 1/255 per component; uint8 is 4x smaller
than float32 (2.2 MB, not 9 MB, per 45 x 224 x 224 sample) in DataLoader queues, pinned host
memory and the host-to-device copy, and half of float16, whose extra precision would carry
nothing. Rasters are drawn on the fly from the cached samples (about 1.5 ms a sample on one
core, ``bench/bench_raster.py``), so augmentation can change them every epoch.
"""

from __future__ import annotations

import numpy as np

from home_lab.geometry import Grid, to_cv_fixed_planes
from home_lab.raster.agents import HISTORY_HEADING_KEY, box_corner_planes, motion_headings
from home_lab.raster.channels import (
    BOUNDARIES,
    CENTERLINE,
    DRIVABLE,
    ChannelLayout,
)
from home_lab.raster.draw import (
    AA_FILL_INSET_PX,
    concat_polylines,
    draw_box_stack,
    draw_centerlines,
    draw_drivable,
    draw_polylines,
)
from home_lab.types import AgentSample


class Rasterizer:
    """Draws the drivable area, lanes and agent histories of a sample on a target-centred grid.

    Channel layout: :class:`home_lab.raster.channels.ChannelLayout` (5 map channels, then
    ``num_history`` target-box channels, then ``num_history`` other-agent channels).

    Args:
        size_px: side of the square raster H = W in pixels (paper: 224).
        resolution_m: metres per pixel (paper: 0.5).
        num_history: history steps drawn, one channel each for the target and for the others
            (paper: 20); channel k shows step ``T_h - 1 - history_stride * (num_history - 1 -
            k)`` of the sample, so the last channel is the present. Steps before the sample's
            first one stay empty.
        history_stride: observed steps between two drawn steps (1 = every step; e.g. 2 or 5 to
            cover Argoverse 2's 5 s history with fewer channels).
        channel_dropout_p: probability of zeroing each channel (training augmentation; applied
            only when ``__call__`` gets an ``rng``).
        agent_length_m: box length along the heading (vehicle-sized).
        agent_width_m: box width.
        min_motion_m: smallest step displacement that defines an agent's heading (see
            :func:`home_lab.raster.agents.motion_headings`).
        boundary_thickness_px: lane-boundary line thickness in pixels.
        centerline_thickness_px: centerline thickness in pixels.
        hue_bins: heading quantisation of the centerline colour over the circle.
        subpixel_bits: fractional bits of the vertices handed to OpenCV.
    """

    def __init__(
        self,
        size_px: int = 224,
        resolution_m: float = 0.5,
        num_history: int = 20,
        history_stride: int = 1,
        channel_dropout_p: float = 0.1,
        agent_length_m: float = 4.5,
        agent_width_m: float = 2.0,
        min_motion_m: float = 0.1,
        boundary_thickness_px: int = 1,
        centerline_thickness_px: int = 1,
        hue_bins: int = 64,
        subpixel_bits: int = 4,
    ) -> None:
        checks = {
            "history_stride": history_stride >= 1,
            "channel_dropout_p": 0.0 <= channel_dropout_p <= 1.0,
            "agent_length_m": agent_length_m > 0,
            "agent_width_m": agent_width_m > 0,
            "min_motion_m": min_motion_m >= 0,
            "boundary_thickness_px": boundary_thickness_px >= 1,
            "centerline_thickness_px": centerline_thickness_px >= 1,
            "hue_bins": hue_bins >= 1,
            "subpixel_bits": 0 <= subpixel_bits <= 8,
        }
        for name, ok in checks.items():
            if not ok:
                raise ValueError(f"Rasterizer.{name} out of range: {locals()[name]!r}")
        self.grid = Grid(size_px, resolution_m)
        self.layout = ChannelLayout(num_history)
        self.history_stride = history_stride
        self.channel_dropout_p = channel_dropout_p
        self.agent_length_m = agent_length_m
        self.agent_width_m = agent_width_m
        self.min_motion_m = min_motion_m
        self.boundary_thickness_px = boundary_thickness_px
        self.centerline_thickness_px = centerline_thickness_px
        self.hue_bins = hue_bins
        self.shift = subpixel_bits

    @property
    def num_channels(self) -> int:
        """C, the number of output channels (5 + 2 * num_history)."""
        return self.layout.num_channels

    @property
    def shape(self) -> tuple[int, int, int]:
        """(C, H, W) of the output."""
        return (self.num_channels, self.grid.size_px, self.grid.size_px)

    def __call__(self, sample: AgentSample, rng: np.random.Generator | None = None) -> np.ndarray:
        """Rasterise ``sample`` into a fresh (C, H, W) uint8 image.

        Args:
            sample: the sample, in its target frame (rotate it first for rotation
                augmentation: ``sample.rotated(angle)``).
            rng: if given, drop each channel with probability ``channel_dropout_p``
                (training); None draws every channel (evaluation).

        Returns:
            (C, H, W) uint8, 0 = empty, 255 = covered.
        """
        out = np.zeros(self.shape, np.uint8)
        self.draw_map(sample, out)
        self.draw_agents(sample, out)
        if rng is not None and self.channel_dropout_p > 0.0:
            out[rng.random(self.num_channels) < self.channel_dropout_p] = 0
        return out

    def draw_map(self, sample: AgentSample, out: np.ndarray) -> None:
        """Draw the 5 map channels of ``sample`` into ``out`` (C, H, W) uint8 in place."""
        local = sample.map
        grid = self.grid
        draw_drivable(out[DRIVABLE], local.drivable, local.drivable_transform, grid)
        boundaries = concat_polylines(local.left_boundaries, local.right_boundaries)
        draw_polylines(out[BOUNDARIES], boundaries, grid, self.boundary_thickness_px, self.shift)
        rgb = np.zeros((grid.size_px, grid.size_px, 3), np.uint8)
        draw_centerlines(
            rgb, local.centerlines, grid, self.centerline_thickness_px, self.hue_bins, self.shift
        )
        out[CENTERLINE] = rgb.transpose(2, 0, 1)

    def history_steps(self, num_observed: int) -> np.ndarray:
        """(num_history,) int64 indices of the drawn steps into T_h (negative = before start)."""
        k = np.arange(self.layout.num_history)
        return num_observed - 1 - self.history_stride * (self.layout.num_history - 1 - k)

    def draw_agents(self, sample: AgentSample, out: np.ndarray) -> None:
        """Draw the target and other-agent box channels of ``sample`` into ``out`` in place."""
        A, T = sample.history_valid.shape
        if sample.history.shape != (A, T, 2):
            raise ValueError(
                f"AgentSample {sample.seq_id}: history must be (A, T_h, 2) like history_valid "
                f"{(A, T)}, got {sample.history.shape}"
            )
        if not np.isfinite(sample.history[sample.history_valid]).all():
            raise ValueError(
                f"AgentSample {sample.seq_id}: history has NaN/inf positions at valid steps"
            )
        headings = sample.extra.get(HISTORY_HEADING_KEY)
        if headings is None:
            headings = motion_headings(sample.history, sample.history_valid, self.min_motion_m)
        elif headings.shape != (A, T):
            raise ValueError(
                f"AgentSample {sample.seq_id}: extra[{HISTORY_HEADING_KEY!r}] must be (A, T_h) "
                f"= {(A, T)} radians, got {headings.shape}"
            )
        steps = self.history_steps(T)
        idx = np.clip(steps, 0, None)
        valid = sample.history_valid[:, idx].T & (steps >= 0)[:, None]  # (N, A)
        inset_m = 2.0 * AA_FILL_INSET_PX * self.grid.resolution_m
        length_m = max(self.agent_length_m - inset_m, 0.2 * self.agent_length_m)
        width_m = max(self.agent_width_m - inset_m, 0.2 * self.agent_width_m)
        x, y = box_corner_planes(
            sample.history[:, idx, 0].T, sample.history[:, idx, 1].T, headings[:, idx].T,
            length_m, width_m,
        )  # fmt: skip  # (N, A, 4) metres each
        cols, rows = to_cv_fixed_planes(self.grid, x, y, self.shift)
        # one stack: target boxes (agent 0) on the target channels, the rest on the others'
        N = len(steps)
        both = np.concatenate([valid, valid])
        both[:N, 1:] = False
        both[N:, 0] = False
        stack = out[self.layout.target_history.start : self.layout.others_history.stop]
        draw_box_stack(stack, np.tile(cols, (2, 1, 1)), np.tile(rows, (2, 1, 1)), both, self.shift)

"""Metres <-> pixels: the only place in HOME-lab that knows the pixel convention.

Convention (input raster, output heatmap and sampler grids alike):

* metres are in the target frame, +x forward, +y left, target at (0, 0);
* an image is indexed ``[row, col]``; ``col`` grows with +x, ``row`` grows with -y
  (forward points right, left points up in a picture);
* pixel ``(row, col)`` is the square of side ``resolution_m`` *centred* on
  ``x = (col - center_px) * resolution_m``, ``y = -(row - center_px) * resolution_m``;
* by default ``center_px = size_px // 2``, so the target lies at the centre of pixel
  ``(size_px // 2, size_px // 2)`` (for 224 px: pixel (112, 112)).

Upsampling with ``torch.nn.functional.interpolate(..., align_corners=False)`` by an integer
factor ``s`` maps output pixel ``j`` to input coordinate ``(j + 0.5) / s - 0.5``; the grid of
the upsampled image is :meth:`Grid.upsampled`, which keeps metres exact.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import torch


@dataclass(frozen=True)
class Grid:
    """A square pixel grid centred on the target.

    Attributes:
        size_px: side of the image in pixels (H = W).
        resolution_m: pixel side in metres.
        center_px: pixel coordinate (col = row) of the target; ``size_px // 2`` if None.
    """

    size_px: int
    resolution_m: float
    center_px: float | None = None

    def __post_init__(self) -> None:
        if self.size_px <= 0:
            raise ValueError(f"Grid.size_px must be positive, got {self.size_px}")
        if self.resolution_m <= 0:
            raise ValueError(f"Grid.resolution_m must be positive, got {self.resolution_m}")
        if self.center_px is None:
            object.__setattr__(self, "center_px", float(self.size_px // 2))

    @property
    def center(self) -> float:
        assert self.center_px is not None
        return self.center_px

    @property
    def extent_m(self) -> float:
        """Side of the covered square in metres."""
        return self.size_px * self.resolution_m

    def upsampled(self, factor: int) -> Grid:
        """Grid of the image upsampled by ``factor`` with bilinear, ``align_corners=False``."""
        c = factor * self.center + (factor - 1) / 2.0
        return Grid(self.size_px * factor, self.resolution_m / factor, c)

    # --- numpy ------------------------------------------------------------------------------

    def to_pixels(self, xy_m: np.ndarray) -> np.ndarray:
        """(..., 2) metres (x, y) -> (..., 2) float pixel coordinates (col, row)."""
        xy = np.asarray(xy_m, dtype=np.float64)
        col = xy[..., 0] / self.resolution_m + self.center
        row = -xy[..., 1] / self.resolution_m + self.center
        return np.stack([col, row], axis=-1)

    def to_metres(self, colrow: np.ndarray) -> np.ndarray:
        """(..., 2) pixel coordinates (col, row) -> (..., 2) metres (x, y)."""
        cr = np.asarray(colrow, dtype=np.float64)
        x = (cr[..., 0] - self.center) * self.resolution_m
        y = -(cr[..., 1] - self.center) * self.resolution_m
        return np.stack([x, y], axis=-1)

    def pixel_index(self, xy_m: np.ndarray) -> np.ndarray:
        """(..., 2) metres -> (..., 2) int64 (col, row) of the pixel containing each point."""
        return np.floor(self.to_pixels(xy_m) + 0.5).astype(np.int64)

    def contains(self, xy_m: np.ndarray) -> np.ndarray:
        """(...,) bool: whether each point falls inside the image."""
        idx = self.pixel_index(xy_m)
        return np.all((idx >= 0) & (idx < self.size_px), axis=-1)

    def metres_to_pixels_affine(self) -> np.ndarray:
        """(3, 3) matrix M with (col, row, 1) = M @ (x, y, 1)."""
        s = 1.0 / self.resolution_m
        return np.array(
            [[s, 0.0, self.center], [0.0, -s, self.center], [0.0, 0.0, 1.0]], dtype=np.float64
        )

    # --- torch ------------------------------------------------------------------------------

    def pixel_centres_t(
        self, device: torch.device | None = None, dtype: torch.dtype = torch.float32
    ) -> tuple[torch.Tensor, torch.Tensor]:
        """Metres of pixel centres: x of each column (W,), y of each row (H,)."""
        idx = torch.arange(self.size_px, device=device, dtype=dtype)
        x = (idx - self.center) * self.resolution_m
        y = -(idx - self.center) * self.resolution_m
        return x, y

    def to_metres_t(self, colrow: torch.Tensor) -> torch.Tensor:
        """(..., 2) pixel coordinates (col, row) -> (..., 2) metres, torch."""
        x = (colrow[..., 0] - self.center) * self.resolution_m
        y = -(colrow[..., 1] - self.center) * self.resolution_m
        return torch.stack([x, y], dim=-1)

    def to_pixels_t(self, xy_m: torch.Tensor) -> torch.Tensor:
        """(..., 2) metres -> (..., 2) float pixel coordinates (col, row), torch."""
        col = xy_m[..., 0] / self.resolution_m + self.center
        row = -xy_m[..., 1] / self.resolution_m + self.center
        return torch.stack([col, row], dim=-1)


#: The paper's grids: input raster 224 px at 0.5 m (+-56 m), output heatmap 288 px (+-72 m).
PAPER_INPUT_GRID = Grid(224, 0.5)
PAPER_OUTPUT_GRID = Grid(288, 0.5)


# --- helpers for drawing (functions added by the rasterizer; the convention above is unchanged) --

#: Largest |pixel coordinate| handed to OpenCV: its fixed-point drawing code works in 32 bits
#: with 16 fractional bits, so coordinates must stay well below 2**15 pixels.
CV_MAX_ABS_PX = 16384.0


def to_cv_fixed_point(grid: Grid, xy_m: np.ndarray, shift: int) -> np.ndarray:
    """(..., 2) metres -> (..., 2) int32 OpenCV fixed-point (col, row) with ``shift`` bits.

    OpenCV's drawing functions with ``shift=s`` read a vertex ``v`` as pixel coordinate
    ``v / 2**s`` and put pixel centres at integer coordinates, as :class:`Grid` does, so a point
    drawn at ``to_cv_fixed_point(grid, p, s)`` lands on ``grid.pixel_index(p)`` with no
    half-pixel shift. Coordinates are clipped to +-``CV_MAX_ABS_PX`` pixels (kilometres away).
    """
    colrow = np.clip(grid.to_pixels(xy_m), -CV_MAX_ABS_PX, CV_MAX_ABS_PX)
    return np.rint(colrow * float(1 << shift)).astype(np.int32)


def pixels_to_mask_affine(grid: Grid, metres_to_mask: np.ndarray) -> np.ndarray:
    """(2, 3) affine taking ``grid`` pixels (col, row, 1) to a mask's pixels (col, row).

    Args:
        grid: the destination grid.
        metres_to_mask: (3, 3) map from target-frame metres (x, y, 1) to mask (col, row, 1),
            e.g. ``LocalMap.drivable_transform``.

    Returns:
        The matrix for ``cv2.warpAffine(..., flags=WARP_INVERSE_MAP)`` (both use pixel centres
        at integer coordinates).
    """
    m = np.asarray(metres_to_mask, dtype=np.float64) @ np.linalg.inv(grid.metres_to_pixels_affine())
    return m[:2]


def to_cv_fixed_planes(
    grid: Grid, x_m: np.ndarray, y_m: np.ndarray, shift: int
) -> tuple[np.ndarray, np.ndarray]:
    """Metres as separate x and y arrays (any equal shapes) -> int32 fixed-point (col, row).

    The same numbers as :func:`to_cv_fixed_point`, for arrays kept as planes (faster in numpy
    than a trailing axis of 2).
    """
    scale = float(1 << shift)
    col = np.clip(np.asarray(x_m, np.float64) / grid.resolution_m + grid.center, -CV_MAX_ABS_PX,
                  CV_MAX_ABS_PX)  # fmt: skip
    row = np.clip(-np.asarray(y_m, np.float64) / grid.resolution_m + grid.center, -CV_MAX_ABS_PX,
                  CV_MAX_ABS_PX)  # fmt: skip
    return np.rint(col * scale).astype(np.int32), np.rint(row * scale).astype(np.int32)

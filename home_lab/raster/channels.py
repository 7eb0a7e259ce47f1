"""The raster's channel layout: the one place that names every input channel.

Layout for ``num_history`` raster history steps (the paper: 20, so 5 + 2 * 20 = 45 channels):

====================  =========================================================================
index                 content (uint8, 0 = empty, 255 = full)
====================  =========================================================================
0  ``drivable``       drivable-area mask (bilinear warp of the map's mask, soft at its border)
1  ``boundaries``     left and right lane boundaries, anti-aliased lines
2  ``centerline_r``   directed centerlines, red of the HSV colour (hue = lane heading)
3  ``centerline_g``   directed centerlines, green of the HSV colour
4  ``centerline_b``   directed centerlines, blue of the HSV colour
5 .. 5+N-1            target history: one oriented box per step, oldest first, last = now
5+N .. 5+2N-1         all other agents: their boxes at the same steps, oldest first
====================  =========================================================================

Heading encoding: a centerline segment whose direction makes the angle ``theta`` (radians,
target frame, counter-clockwise from +x) is drawn in the colour HSV(hue = theta / 2 pi,
saturation = 1, value = 1), stored as its RGB components on channels 2-4. The paper says
"headings encoded using HSV on 3 channels"; the RGB form of the HSV colour is continuous in
``theta`` (a hue channel alone would jump from 255 to 0 at theta = 0) and reads as a colour
picture in the viewer. :func:`heading_to_rgb` is the reference map.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Final

import numpy as np

DRIVABLE: Final = 0
BOUNDARIES: Final = 1
CENTERLINE_R: Final = 2
CENTERLINE_G: Final = 3
CENTERLINE_B: Final = 4
#: Channels 2:5 hold the centerline colour.
CENTERLINE: Final = slice(CENTERLINE_R, CENTERLINE_B + 1)
NUM_MAP_CHANNELS: Final = 5
MAP_CHANNEL_NAMES: Final = (
    "drivable",
    "boundaries",
    "centerline_r",
    "centerline_g",
    "centerline_b",
)


@dataclass(frozen=True)
class ChannelLayout:
    """Channel indices of a raster with ``num_history`` history steps.

    Attributes:
        num_history: number of rasterised history steps N (the paper: 20).
    """

    num_history: int

    def __post_init__(self) -> None:
        if self.num_history <= 0:
            raise ValueError(f"ChannelLayout.num_history must be positive, got {self.num_history}")

    @property
    def num_channels(self) -> int:
        """Total channel count C = 5 + 2 N."""
        return NUM_MAP_CHANNELS + 2 * self.num_history

    @property
    def target_history(self) -> slice:
        """Channels of the target's boxes, oldest step first."""
        return slice(NUM_MAP_CHANNELS, NUM_MAP_CHANNELS + self.num_history)

    @property
    def others_history(self) -> slice:
        """Channels of the other agents' boxes, oldest step first."""
        start = NUM_MAP_CHANNELS + self.num_history
        return slice(start, start + self.num_history)

    def target_channel(self, step: int) -> int:
        """Channel of raster history step ``step`` (0 = oldest, N - 1 = now) of the target."""
        return NUM_MAP_CHANNELS + self._check_step(step)

    def others_channel(self, step: int) -> int:
        """Channel of raster history step ``step`` of the other agents."""
        return NUM_MAP_CHANNELS + self.num_history + self._check_step(step)

    def names(self) -> list[str]:
        """C channel names, e.g. ``target_t-19`` ... ``target_t-0``, ``others_t-0``."""
        n = self.num_history
        target = [f"target_t-{n - 1 - k}" for k in range(n)]
        others = [f"others_t-{n - 1 - k}" for k in range(n)]
        return [*MAP_CHANNEL_NAMES, *target, *others]

    def _check_step(self, step: int) -> int:
        if not 0 <= step < self.num_history:
            raise IndexError(f"history step must be in [0, {self.num_history}), got {step}")
        return step


#: The paper's layout: 45 channels.
PAPER_LAYOUT: Final = ChannelLayout(num_history=20)


def heading_to_rgb(theta: np.ndarray) -> np.ndarray:
    """(...,) heading angles (radians) -> (..., 3) uint8 RGB of HSV(theta / 2 pi, 1, 1).

    The piecewise-linear HSV -> RGB map with saturation = value = 1: with
    ``h = 6 * (theta / 2 pi mod 1)``, red = clip(|h - 3| - 1), green = clip(2 - |h - 2|),
    blue = clip(2 - |h - 4|), each clipped to [0, 1] and scaled to 255.
    """
    h = 6.0 * np.mod(np.asarray(theta, dtype=np.float64) / (2.0 * np.pi), 1.0)
    r = np.abs(h - 3.0) - 1.0
    g = 2.0 - np.abs(h - 2.0)
    b = 2.0 - np.abs(h - 4.0)
    rgb = np.clip(np.stack([r, g, b], axis=-1), 0.0, 1.0)
    return np.rint(rgb * 255.0).astype(np.uint8)

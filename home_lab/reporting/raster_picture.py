"""The raster input as a picture: channels composited in colour, and every channel on its own.

Left: drivable area grey, boundaries light grey, centerlines in their heading colour, other
agents blue, the target white, older steps fainter; right: the channels one by one. Used by
``python -m home_lab.viz`` and by the qualitative panels of the report.
"""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from hydra.utils import instantiate  # noqa: E402
from omegaconf import OmegaConf  # noqa: E402

from home_lab.geometry import Grid  # noqa: E402
from home_lab.raster.channels import (  # noqa: E402
    BOUNDARIES,
    CENTERLINE,
    DRIVABLE,
    ChannelLayout,
    heading_to_rgb,
)
from home_lab.raster.rasterizer import Rasterizer  # noqa: E402
from home_lab.reporting.figures import save_figure  # noqa: E402
from home_lab.types import AgentSample  # noqa: E402

SOURCES = ("synthetic", "av2", "av1")
_TARGET_RGB = np.array([1.0, 1.0, 1.0])
_OTHERS_RGB = np.array([0.35, 0.6, 1.0])


def _history_alpha(stack: np.ndarray) -> np.ndarray:
    """(N, H, W) uint8 step channels (oldest first) -> (H, W) alpha, older steps fainter."""
    n = len(stack)
    weights = np.linspace(0.25, 1.0, n)[:, None, None]
    return np.max(stack.astype(np.float64) / 255.0 * weights, axis=0)


def composite(image: np.ndarray, layout: ChannelLayout) -> np.ndarray:
    """(C, H, W) uint8 raster -> (H, W, 3) float RGB picture in [0, 1]."""
    if image.ndim != 3 or image.shape[0] != layout.num_channels:
        raise ValueError(
            f"raster must be (C={layout.num_channels}, H, W) for this layout, got {image.shape}"
        )
    f = image.astype(np.float64) / 255.0
    rgb = np.repeat((0.22 * f[DRIVABLE])[..., None], 3, axis=2)
    rgb = np.maximum(rgb, 0.55 * f[BOUNDARIES][..., None])
    lanes = f[CENTERLINE].transpose(1, 2, 0)  # (H, W, 3) heading colour times coverage
    a = lanes.max(axis=2, keepdims=True)
    rgb = rgb * (1 - a) + 0.85 * lanes
    for stack, colour in [
        (image[layout.others_history], _OTHERS_RGB),
        (image[layout.target_history], _TARGET_RGB),
    ]:
        alpha = _history_alpha(stack)[..., None]
        rgb = rgb * (1 - alpha) + colour * alpha
    return np.clip(rgb, 0.0, 1.0)


def _heading_wheel(ax: plt.Axes) -> None:
    """A small legend: the colour of each lane heading (target frame, +x = right)."""
    n = 65
    ys, xs = np.mgrid[1 : -1 : n * 1j, -1 : 1 : n * 1j]
    r = np.hypot(xs, ys)
    wheel = heading_to_rgb(np.arctan2(ys, xs)).astype(np.float64) / 255.0
    wheel[(r > 1) | (r < 0.45)] = 0.0
    ax.imshow(wheel)
    ax.set_title("lane heading", fontsize=8, color="w")
    ax.axis("off")


def render_raster_png(
    image: np.ndarray, layout: ChannelLayout, grid_px: Grid, out: Path, title: str
) -> None:
    """Write the composite and the per-channel grid of a (C, H, W) uint8 raster to ``out``.

    Args:
        image: (C, H, W) uint8 raster.
        layout: its channel layout.
        grid_px: its pixel grid (for the metre axes).
        out: PNG path (written atomically, parent folders are created).
        title: figure title.
    """
    C, H, W = image.shape
    cols = 9
    rows = int(np.ceil(C / cols))
    fig = plt.figure(figsize=(18.0, 8.2), facecolor="black")
    ax = fig.add_subplot(fig.add_gridspec(1, 1, left=0.04, right=0.40, top=0.93, bottom=0.07)[0])
    (left, top), (right, bottom) = grid_px.to_metres(np.array([[-0.5, -0.5], [W - 0.5, H - 0.5]]))
    ax.imshow(composite(image, layout), extent=(left, right, bottom, top))
    ax.set_title(title, color="w", fontsize=10)
    ax.set_xlabel("x (m, target heading)", color="w")
    ax.set_ylabel("y (m, left)", color="w")
    ax.tick_params(colors="w")
    _heading_wheel(fig.add_axes((0.405, 0.74, 0.06, 0.14)))
    fig.text(0.407, 0.70, "target: white\nothers: blue\nolder: fainter", color="w", fontsize=8,
             va="top")  # fmt: skip
    panels = fig.add_gridspec(
        rows, cols, left=0.47, right=0.995, top=0.95, bottom=0.02, wspace=0.05, hspace=0.3
    )
    for c, name in enumerate(layout.names()):
        sub = fig.add_subplot(panels[c // cols, c % cols])
        sub.imshow(image[c], cmap="gray", vmin=0, vmax=255, interpolation="nearest")
        sub.set_title(f"{c}: {name}", color="w", fontsize=7)
        sub.set_xticks([])
        sub.set_yticks([])
        for spine in sub.spines.values():
            spine.set_color("0.3")
    save_figure(fig, out, dpi=100, tight=False, facecolor="black")


def load_sample(source: str, path: Path | None, map_dir: Path | None, seed: int) -> AgentSample:
    """The sample to draw: the built-in synthetic scene, an AV2 scenario or an AV1 CSV.

    Args:
        source: ``synthetic``, ``av2`` or ``av1``.
        path: the AV2 scenario folder or AV1 sequence CSV (not used for ``synthetic``).
        map_dir: the Argoverse 1 ``map_files/`` folder (``av1`` only).
        seed: the synthetic scene's seed.
    """
    if source not in SOURCES:
        raise ValueError(f"source must be one of {SOURCES}, got {source!r}")
    if source == "synthetic":
        from home_lab.raster.demo_scene import synthetic_sample

        return synthetic_sample(seed)
    if path is None:
        raise ValueError(f"path (the scenario folder or sequence CSV) is required for {source}")
    from home_lab.data.sample import build_sample

    if source == "av2":
        from home_lab.data.sources.argoverse2 import load_scenario

        return build_sample(load_scenario(path), max_agents=32, map_radius_m=80.0)
    if map_dir is None:
        raise ValueError("map_dir (the Argoverse 1 map_files/ folder) is required for av1")
    from home_lab.data.sources.argoverse1 import load_maps, read_sequence

    return build_sample(read_sequence(path, load_maps(map_dir)), max_agents=32)


def load_rasterizer(config: Path) -> Rasterizer:
    """Instantiate the Rasterizer of a raster yaml file (e.g. ``conf/raster/*.yaml``)."""
    if not config.is_file():
        raise FileNotFoundError(f"raster config not found: {config}")
    raster = instantiate(OmegaConf.load(config))
    if not isinstance(raster, Rasterizer):
        raise ValueError(f"{config}: _target_ must be a Rasterizer, got {type(raster).__name__}")
    return raster

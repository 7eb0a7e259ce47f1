"""Qualitative panels: raster input, predicted heatmap, sampled endpoints and ground truth.

The one report item that needs a model: it loads a heatmap training run (its resolved
``config.yaml`` and best checkpoint), runs it on chosen validation scenes of that run's
dataset and, when given, on an Argoverse 2 scenario folder (e.g. the real sample scene of the
test fixtures, cut to the model's history and future lengths), samples K endpoints with the
run's sampler and draws them as the paper's Fig. 6: heatmap in yellow/red, sampled endpoints
in blue, ground truth in green.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import torch  # noqa: E402
from hydra.utils import instantiate  # noqa: E402
from omegaconf import DictConfig, OmegaConf  # noqa: E402

from home_lab.checkpoints import load_checkpoint
from home_lab.data.dataset import CachedSampleDataset, collate  # noqa: E402
from home_lab.evaluation.setup import resolve_checkpoint  # noqa: E402
from home_lab.geometry import Grid  # noqa: E402
from home_lab.lit_module import HomeLitModule  # noqa: E402
from home_lab.raster.channels import ChannelLayout  # noqa: E402
from home_lab.reporting.figures import save_figure  # noqa: E402
from home_lab.reporting.raster_picture import composite, load_sample  # noqa: E402
from home_lab.types import AgentSample, Batch  # noqa: E402


def load_module(run_dir: Path) -> tuple[HomeLitModule, DictConfig]:
    """The trained LightningModule of a run (best checkpoint, else last) and its config."""
    cfg_path = run_dir / "config.yaml"
    if not cfg_path.is_file():
        raise FileNotFoundError(f"{cfg_path}: a training run's resolved config is needed")
    cfg = OmegaConf.load(cfg_path)
    assert isinstance(cfg, DictConfig)
    module = instantiate(cfg.model)
    if not getattr(module, "has_heatmap", False):
        raise ValueError(f"{cfg_path}: model must be a HomeLitModule of a heatmap kind")
    load_checkpoint(module, resolve_checkpoint(run_dir))  # the checkpoint chosen on val
    return module, cfg


def trim(sample: AgentSample, num_history: int) -> AgentSample:
    """The sample cut to its last ``num_history`` observed steps (Argoverse 2 has 50)."""
    extra = {
        k: v[:, -num_history:] if isinstance(v, np.ndarray) and v.ndim >= 2 else v
        for k, v in sample.extra.items()
    }  # per-step extras such as ``history_heading`` (A, T_h)
    return dataclasses.replace(
        sample,
        extra=extra,
        history=sample.history[:, -num_history:],
        history_valid=sample.history_valid[:, -num_history:],
        history_time=sample.history_time[-num_history:],
    )


def predict(module: HomeLitModule, batch: Batch) -> tuple[np.ndarray, np.ndarray, Grid]:
    """(B, H, W) heatmaps normalised to sum 1, (B, K, 2) sampled endpoints in metres (the
    headline sampler's, K = the module's largest validation K) and the heatmap grid."""
    with torch.no_grad():
        fc = module.forecasts(batch, max(module.val_ks))
    if fc.heatmap is None or fc.grid is None:
        raise ValueError(f"{module.kind} forecasts carry no heatmap")
    heatmap = fc.heatmap.float()  # (B, H, W)
    heat = heatmap / heatmap.sum(dim=(-2, -1), keepdim=True).clamp_min(1e-12)
    return heat.numpy(), fc.headline(module.headline_label).endpoints.numpy(), fc.grid


def _extent(grid: Grid) -> tuple[float, float, float, float]:
    (left, top), (right, bottom) = grid.to_metres(
        np.array([[-0.5, -0.5], [grid.size_px - 0.5, grid.size_px - 0.5]])
    )
    return (left, right, bottom, top)


def draw_panel(
    ax: plt.Axes,
    item: dict,
    heat: np.ndarray,
    endpoints: np.ndarray,
    out_grid: Grid,
    raster_grid: Grid,
    layout: ChannelLayout,
    title: str,
) -> None:
    """One panel: raster composite, heatmap overlay, endpoints (blue), ground truth (green)."""
    ax.imshow(composite(item["raster"], layout), extent=_extent(raster_grid))
    rel = heat / max(float(heat.max()), 1e-12)  # (H, W) in [0, 1]
    rgba = plt.get_cmap("autumn_r")(rel)  # yellow (low) to red (high), as the paper
    rgba[..., 3] = np.clip(2.0 * rel, 0.0, 0.9) * (rel > 0.01)
    ax.imshow(rgba, extent=_extent(out_grid))
    future, valid = item["future"], item["future_valid"]
    if valid.any():
        ax.plot(future[valid, 0], future[valid, 1], "-", color="lime", lw=2, label="ground truth")
    ax.plot(endpoints[:, 0], endpoints[:, 1], "o", color="deepskyblue", ms=5, mec="k",
            label="sampled endpoints")  # fmt: skip
    r = raster_grid.extent_m / 2
    ax.set(xlim=(-r / 2, r), ylim=(-r * 0.75, r * 0.75), title=title)
    ax.set_xlabel("x (m)", fontsize=7)
    ax.tick_params(labelsize=6)
    ax.title.set_fontsize(8)


def qualitative_figure(
    run_dir: Path, out: Path, scenes: Sequence[int] = (0, 1, 2), av2: Path | None = None
) -> Path:
    """Write ``out/fig_qualitative.png``: chosen val scenes and, optionally, a real AV2 scene.

    Args:
        run_dir: a heatmap training run (config.yaml, checkpoints/).
        out: report folder.
        scenes: indices into the run's validation split.
        av2: an Argoverse 2 scenario folder drawn after them (None: leave it out).
    """
    module, cfg = load_module(run_dir)
    datamodule = instantiate(cfg.data)
    rasterizer = datamodule.rasterizer
    datamodule.prepare_split("val")
    ds: CachedSampleDataset = datamodule.dataset("val")
    chosen = [i for i in scenes if i < len(ds)]
    items = [ds[i] for i in chosen]
    titles = [f"val scene {ds.sample(i).seq_id}" for i in chosen]
    if av2 is not None:
        if not av2.is_dir():
            raise FileNotFoundError(f"{av2}: not an Argoverse 2 scenario folder")
        sample = trim(load_sample("av2", av2, None, 0), int(datamodule.num_history))
        items.append(ds.item(sample))
        titles.append(f"real Argoverse 2 scene {sample.seq_id[:8]} (2 s history, 3 s future)")
    heat, endpoints, out_grid = predict(module, collate(items))
    fig, axes = plt.subplots(1, len(items), figsize=(3.6 * len(items), 3.6), squeeze=False)
    for ax, item, h, e, t in zip(axes[0], items, heat, endpoints, titles, strict=True):
        draw_panel(ax, item, h, e, out_grid, rasterizer.grid, rasterizer.layout, t)
    axes[0][0].legend(fontsize=6, loc="lower left")
    return save_figure(fig, out / "fig_qualitative.png")

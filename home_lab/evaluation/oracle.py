"""The synthetic world's oracle as a forecaster on the model's output grid.

The oracle knows R re-simulated futures of each val sequence (``<world>/val/oracle.h5``).
Its heatmap is the density of their endpoints on the model's heatmap grid, in the batch's
target frame (:func:`home_lab.evaluation.oracle_scoring.endpoint_heatmap`, 1 px Gaussian
smoothing); the evaluator applies the same samplers to it as to the model's heatmap. The
oracle's trajectory for a sampled endpoint is its rollout whose endpoint is nearest to it
(a real future of the world, not a completion), bent linearly in time to end exactly at the
sampled endpoint (so its FDE is the sampler's); its probabilities are heatmap masses as for
the model.
"""

from __future__ import annotations

import numpy as np
import torch

from home_lab.evaluation.oracle_scoring import endpoint_heatmap, to_target_frame
from home_lab.geometry import Grid
from home_lab.types import Batch


class OracleForecaster:
    """Oracle heatmaps and trajectories for batches.

    Args:
        futures: seq_id -> (R, T_f, 2) city-frame oracle futures (``load_oracle``).
        grid: the model's output grid.
        sigma_px: Gaussian smoothing of the endpoint density, pixels.
    """

    def __init__(self, futures: dict[str, np.ndarray], grid: Grid, sigma_px: float = 1.0) -> None:
        self.futures, self.grid, self.sigma_px = futures, grid, sigma_px

    def local_futures(self, batch: Batch) -> tuple[torch.Tensor, list[np.ndarray]]:
        """(B,) bool: which samples the oracle knows, and their (R, T_f, 2) target-frame futures."""
        known, local = [], []
        for i, seq_id in enumerate(batch.seq_id):
            fut = self.futures.get(seq_id)
            known.append(fut is not None)
            if fut is not None:
                o, h = batch.origin[i].numpy(), float(batch.heading[i])
                local.append(to_target_frame(fut, o, h))
        return torch.tensor(known, dtype=torch.bool), local

    def heatmaps(self, local: list[np.ndarray]) -> torch.Tensor:
        """(B', H, W) float32 endpoint densities of the known samples."""
        g = self.grid
        maps = [endpoint_heatmap(f, np.zeros(2), 0.0, g, self.sigma_px) for f in local]
        if not maps:
            return torch.zeros(0, g.size_px, g.size_px)
        return torch.from_numpy(np.stack(maps)).float()

    @staticmethod
    def trajectories(local: list[np.ndarray], endpoints: torch.Tensor) -> torch.Tensor:
        """(B', K, T_f, 2): per endpoint the nearest-ending rollout, shifted by
        ``(t / T) (endpoint - rollout end)`` to end on the endpoint."""
        out = []
        for fut, ends in zip(local, endpoints.double().numpy(), strict=True):
            d = np.linalg.norm(fut[None, :, -1] - ends[:, None], axis=-1)  # (K, R)
            near = fut[d.argmin(axis=1)]  # (K, T_f, 2)
            frac = np.arange(1, near.shape[1] + 1)[None, :, None] / near.shape[1]
            out.append(near + frac * (ends[:, None] - near[:, -1:]))
        return torch.from_numpy(np.stack(out)).float() if out else endpoints.new_zeros(0)

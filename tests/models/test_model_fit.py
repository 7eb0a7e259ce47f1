"""A tiny fit on a fixed random batch drives each head's loss down."""

from __future__ import annotations

import pytest
import torch

from home_lab.geometry import Grid
from home_lab.losses import focal_loss, gaussian_target, regression_losses


@pytest.mark.parametrize("head", ["heatmap", "scalar_bottleneck", "regression"])
def test_tiny_overfit_drives_loss_down(tiny_model, tiny_inputs, head: str) -> None:
    model = tiny_model("paper_cnn", head)
    raster, history, mask = tiny_inputs(batch=4, seed=3)
    ends = torch.tensor([[5.0, 2.0], [-3.0, 8.0], [10.0, -6.0], [0.0, 0.0]])
    grid = Grid(64, 0.5)
    target = gaussian_target(ends, grid)
    opt = torch.optim.Adam(model.parameters(), lr=3e-3)

    def loss_fn() -> torch.Tensor:
        out = model(raster, history, mask)
        if head == "regression":
            wta, cls = regression_losses(out.endpoints, out.mode_logits, ends)
            return wta + cls
        return focal_loss(out.heatmap_logits, target)

    losses = []
    for _ in range(40):
        loss = loss_fn()
        opt.zero_grad()
        loss.backward()
        opt.step()
        losses.append(loss.item())
    assert all(map(torch.isfinite, map(torch.tensor, losses)))
    assert losses[-1] < 0.5 * losses[0], losses[::8]
    if head == "heatmap":  # the peak moved to the right pixel for most samples
        model.eval()
        with torch.no_grad():
            heat = model(raster, history, mask).heatmap.flatten(1)
        hits = (heat.argmax(1) == target.flatten(1).argmax(1)).sum().item()
        assert hits >= 3

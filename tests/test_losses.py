"""Losses against direct numpy evaluations of the paper's formulas."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from home_lab.geometry import PAPER_OUTPUT_GRID, Grid
from home_lab.losses import completion_loss, focal_loss, gaussian_target, regression_losses


def _numpy_focal(prob: np.ndarray, y: np.ndarray) -> float:
    """The paper's eq. 1 on probabilities, literally, pixel by pixel."""
    total = 0.0
    for b in range(prob.shape[0]):
        s = 0.0
        for p, t in zip(prob[b].ravel(), y[b].ravel(), strict=True):
            f = np.log(p) if t == 1 else (1 - t) ** 4 * np.log(1 - p)
            s += (t - p) ** 2 * f
        total += -s / prob[b].size
    return total / prob.shape[0]


def test_gaussian_target_matches_formula_and_grid() -> None:
    grid = Grid(40, 0.5)
    ends = torch.tensor([[3.2, -1.1], [0.0, 0.0], [-7.6, 4.9]])
    y = gaussian_target(ends, grid, sigma_m=2.0).numpy()  # 4 px at 0.5 m/px
    assert y.shape == (3, 40, 40)
    for b, e in enumerate(ends.numpy()):
        col, row = grid.pixel_index(e)
        assert y[b, row, col] == 1.0 and y[b].max() == 1.0
        rr, cc = np.mgrid[0:40, 0:40]
        ref = np.exp(-((rr - row) ** 2 + (cc - col) ** 2) / (2 * 4.0**2))
        np.testing.assert_allclose(y[b], ref, rtol=1e-6, atol=1e-7)
    # the target itself (0, 0) is at the centre pixel of the paper's output grid
    yc = gaussian_target(torch.zeros(1, 2), PAPER_OUTPUT_GRID)[0]
    assert yc[144, 144] == 1.0 and int(yc.argmax()) == 144 * 288 + 144


@pytest.mark.parametrize("resolution_m", [0.5, 1.0], ids=["paper-0.5m", "cpu-1m"])
def test_gaussian_target_width_is_in_metres(resolution_m: float) -> None:
    """The same sigma_m is the same physical Gaussian at any resolution: the target's value
    at 2 m from its peak is exp(-1/2) on the paper's 0.5 m/px grid and on the CPU 1 m/px grid."""
    grid = Grid(41, resolution_m)
    y = gaussian_target(torch.zeros(1, 2), grid, sigma_m=2.0)[0].numpy()
    c = 20
    steps = round(2.0 / resolution_m)  # pixels in 2 m
    np.testing.assert_allclose(y[c, c + steps], np.exp(-0.5), rtol=1e-6)
    np.testing.assert_allclose(y[c - steps, c], np.exp(-0.5), rtol=1e-6)


def test_focal_loss_matches_numpy_formula() -> None:
    rng = np.random.default_rng(0)
    grid = Grid(12, 1.0)
    y = gaussian_target(torch.tensor([[1.0, 2.0], [-3.0, 0.0]]), grid, sigma_m=2.0)
    logits = torch.tensor(rng.normal(0, 2, (2, 1, 12, 12)), dtype=torch.float32)
    got = focal_loss(logits, y).item()
    ref = _numpy_focal(1 / (1 + np.exp(-logits.double().numpy()[:, 0])), y.double().numpy())
    assert got == pytest.approx(ref, rel=1e-5)


def test_focal_loss_weights_and_saturation() -> None:
    grid = Grid(8, 1.0)
    y = gaussian_target(torch.zeros(2, 2), grid)
    logits = torch.randn(2, 8, 8, requires_grad=True)
    only_first = focal_loss(logits, y, weight=torch.tensor([True, False]))
    assert only_first.item() == pytest.approx(focal_loss(logits[:1], y[:1]).item(), rel=1e-6)
    assert focal_loss(logits, y, weight=torch.tensor([False, False])).item() == 0.0
    # saturated logits: the probability-space formula would give inf * 0, logits stay finite
    big = torch.full((1, 8, 8), 80.0, requires_grad=True)
    loss = focal_loss(big, y[:1])
    loss.backward()
    assert torch.isfinite(loss) and torch.isfinite(big.grad).all()
    # a perfect prediction has (near) zero loss, a wrong one a larger loss
    good = torch.logit(y[:1].clamp(1e-6, 1 - 1e-6))
    assert focal_loss(good, y[:1]) < 1e-6 < focal_loss(-good, y[:1])


def _numpy_regression(ends: np.ndarray, logits: np.ndarray, gt: np.ndarray, temp: float):
    wta, cls = [], []
    for b in range(ends.shape[0]):
        d = np.sqrt(((ends[b] - gt[b]) ** 2).sum(-1))
        k = int(np.argmin(d))
        wta.append(np.abs(ends[b, k] - gt[b]).sum())
        t = np.exp(-d / temp) / np.exp(-d / temp).sum()
        logp = logits[b] - np.log(np.exp(logits[b]).sum())
        cls.append(-(t * logp).sum())
    return np.mean(wta), np.mean(cls)


@pytest.mark.parametrize("temp", [1.0, 3.0])
def test_regression_losses_match_numpy(temp: float) -> None:
    rng = np.random.default_rng(1)
    ends = rng.normal(0, 5, (4, 6, 2))
    logits = rng.normal(0, 1, (4, 6))
    gt = rng.normal(0, 5, (4, 2))
    wta, cls = regression_losses(
        torch.tensor(ends), torch.tensor(logits), torch.tensor(gt), temperature_m=temp
    )
    ref_wta, ref_cls = _numpy_regression(ends, logits, gt, temp)
    assert wta.item() == pytest.approx(ref_wta, rel=1e-5)
    assert cls.item() == pytest.approx(ref_cls, rel=1e-5)


def test_regression_wta_only_trains_the_winner() -> None:
    ends = torch.tensor([[[1.0, 0.0], [10.0, 10.0]]], requires_grad=True)
    logits = torch.zeros(1, 2, requires_grad=True)
    wta, _ = regression_losses(ends, logits, torch.zeros(1, 2))
    wta.backward()
    assert ends.grad is not None
    assert ends.grad[0, 1].abs().sum() == 0 and ends.grad[0, 0, 0] == 1.0


def test_completion_loss_is_masked_ade() -> None:
    pred = torch.zeros(2, 3, 2)
    target = torch.tensor([[[3.0, 4.0]] * 3, [[0.0, 1.0]] * 3])
    valid = torch.tensor([[True, True, False], [True, False, False]])
    assert completion_loss(pred, target, valid).item() == pytest.approx((5 + 5 + 1) / 3)
    assert completion_loss(pred, target).item() == pytest.approx((15 + 3) / 6)

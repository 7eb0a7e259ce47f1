"""MR sampler: literal per-paper reference (numpy/scipy), known bumps, degenerate maps."""

from __future__ import annotations

import numpy as np
import pytest
import scipy.ndimage
import torch
from sampler_maps import gaussian_mixture, pixel_centres, upsample2

from home_lab.samplers import mr as mr_module
from home_lab.samplers import mr_sample, mr_sample_literal


def literal_mr(heatmap: np.ndarray, k: int, res: float, radius_m: float = 1.8) -> np.ndarray:
    """Algorithm 1 word for word on the x2 map, with the documented no-mass fallback."""
    u = upsample2(heatmap / heatmap.sum() if heatmap.sum() > 0 else heatmap)
    n, c = u.shape[0], heatmap.shape[0] // 2
    coord = ((np.arange(n) + 0.5) / 2 - 0.5 - c) * res  # fine pixel centres in metres
    x, y = coord[None, :], -coord[:, None]
    rad = radius_m / (res / 2)
    off = np.arange(-int(np.ceil(rad)), int(np.ceil(rad)) + 1)
    kernel = (off[:, None] ** 2 + off[None, :] ** 2 < rad**2).astype(np.float64)
    rows, cols = np.mgrid[0:n, 0:n]
    blocked = np.zeros((n, n), bool)
    picks = []
    for _ in range(k):
        score = scipy.ndimage.correlate(u, kernel, mode="constant", cval=0.0)
        free = np.where(blocked, -np.inf, -(1 + np.hypot(x, y)))
        i = int(np.argmax(np.where(score > 0, score, free)))
        r, q = divmod(i, n)
        picks.append((x[0, q], y[r, 0]))
        disk = (rows - r) ** 2 + (cols - q) ** 2 < rad**2
        u = np.where(disk, 0.0, u)
        blocked |= disk
    return np.array(picks)


def check_against_literal(maps: np.ndarray, k: int = 6) -> None:
    h = torch.tensor(maps)
    fast = mr_sample(h, k, 0.5).numpy()
    torch_literal = mr_sample_literal(h, k, 0.5, dtype=torch.float64).numpy()
    for b in range(len(maps)):
        want = literal_mr(maps[b], k, 0.5)
        np.testing.assert_array_equal(fast[b], want, err_msg=f"map {b}")
        np.testing.assert_array_equal(torch_literal[b], want, err_msg=f"map {b}")


def test_agrees_with_literal_on_multimodal_maps(multimodal: torch.Tensor) -> None:
    check_against_literal(multimodal.double().numpy())


def test_agrees_with_literal_on_flat_noise_and_odd_sizes() -> None:
    rng = np.random.default_rng(1)
    noise = rng.uniform(0.5, 1.0, (3, 40, 40))  # 80 px fine: pruned bounds cannot prove these
    odd = np.stack([gaussian_mixture(rng, 37, 0.5, 3, (0.5, 2.0)) for _ in range(3)])
    check_against_literal(noise)
    check_against_literal(odd)


def test_pruned_fallback_to_full_map(multimodal: torch.Tensor, monkeypatch) -> None:
    want = mr_sample(multimodal, 6, 0.5)
    monkeypatch.setattr(mr_module, "ACTIVE_TILES", (1, 2))  # most maps redone in full
    torch.testing.assert_close(mr_sample(multimodal, 6, 0.5), want, rtol=0, atol=0)


def test_float32_literal_on_paper_grid() -> None:
    rng = np.random.default_rng(5)
    maps = np.stack([gaussian_mixture(rng, 288, 0.5, 4, (1.0, 3.0), 1e-4) for _ in range(2)])
    h = torch.tensor(maps, dtype=torch.float32)
    torch.testing.assert_close(mr_sample(h, 6, 0.5), mr_sample_literal(h, 6, 0.5), rtol=0, atol=0)


def test_recovers_separated_bumps_within_one_pixel() -> None:
    rng = np.random.default_rng(2)
    x, y = pixel_centres(160, 0.5)
    centres = np.array([[-20.3, 14.1], [17.8, 19.6], [-9.2, -21.7], [21.05, -8.4], [1.3, 0.7]])
    maps = []
    for _ in range(3):
        c = centres + rng.uniform(-1, 1, centres.shape)
        w = rng.uniform(0.5, 1.0, len(c))
        bumps = [
            wi * np.exp(-((x[None] - cx) ** 2 + (y[:, None] - cy) ** 2) / (2 * 1.2**2))
            for wi, (cx, cy) in zip(w, c, strict=True)
        ]
        maps.append((sum(bumps), c))
    h = torch.tensor(np.stack([m for m, _ in maps]))
    picks = mr_sample(h, len(centres), 0.5).numpy()
    for b, (_, c) in enumerate(maps):
        err = np.abs(picks[b][:, None] - c[None]).max(-1).min(0)  # each bump's nearest pick
        assert err.max() <= 0.5, f"map {b}: bump errors {err}"


@pytest.mark.parametrize("case", ["zero", "hot_pixel", "three_pixels"])
def test_degenerate_maps_give_k_distinct_points(case: str) -> None:
    h = torch.zeros(2, 32, 32)
    if case == "hot_pixel":
        h[:, 5, 20] = 3.0
    if case == "three_pixels":
        h[:, [3, 10, 30], [4, 16, 29]] = torch.tensor([1.0, 2.0, 0.5])
    k = 8
    picks = mr_sample(h, k, 0.5)
    assert picks.shape == (2, k, 2) and bool(torch.isfinite(picks).all())
    gaps = torch.cdist(picks, picks) + torch.eye(k) * 1e9
    assert float(gaps.min()) > 0
    torch.testing.assert_close(picks, mr_sample_literal(h, k, 0.5), rtol=0, atol=0)
    if case == "zero":  # nothing to cover: nearest free pixels to the target, 1.8 m apart
        assert float(picks[0, 0].norm()) < 0.25
        assert float(gaps.min()) >= 1.8


def test_invalid_inputs_raise() -> None:
    with pytest.raises(ValueError, match="mr_sample"):
        mr_sample(torch.zeros(1, 8, 9), 2, 0.5)
    with pytest.raises(ValueError, match="non-negative"):
        mr_sample(-torch.ones(1, 8, 8), 2, 0.5)
    with pytest.raises(ValueError, match="k must be"):
        mr_sample(torch.ones(1, 8, 8), 0, 0.5)

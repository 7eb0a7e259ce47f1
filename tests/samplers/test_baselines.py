"""NMS and KMeans against numpy references; MR covers more mass than both."""

from __future__ import annotations

import numpy as np
import pytest
import torch
from sampler_maps import gaussian_mixture, pixel_centres, upsample2

from home_lab.samplers import kmeans_sample, mr_sample, nms_sample


def numpy_nms(p: np.ndarray, k: int, res: float, radius_m: float = 1.8) -> np.ndarray:
    x, y = pixel_centres(p.shape[0], res)
    pts = np.stack(np.meshgrid(x, y), -1).reshape(-1, 2)
    order = np.argsort(-p.reshape(-1), kind="stable")  # equal values: row-major
    kept: list[int] = []
    for i in order:
        if all(np.hypot(*(pts[i] - pts[j])) >= radius_m for j in kept):
            kept.append(i)
            if len(kept) == k:
                break
    return pts[kept]


def numpy_kmeans(p: np.ndarray, init: np.ndarray, iterations: int, res: float) -> np.ndarray:
    x, y = pixel_centres(p.shape[0], res)
    pts = np.stack(np.meshgrid(x, y), -1).reshape(-1, 2)
    w = p.reshape(-1) / p.sum()
    c = init.copy()
    for _ in range(iterations):
        a = ((pts[:, None] - c[None]) ** 2).sum(-1).argmin(1)
        for k in range(len(c)):
            if w[a == k].sum() > 0:
                c[k] = (w[a == k, None] * pts[a == k]).sum(0) / w[a == k].sum()
    return c


def test_nms_matches_numpy(multimodal: torch.Tensor) -> None:
    got = nms_sample(multimodal.double(), 6, 0.5).numpy()
    for b in range(multimodal.shape[0]):
        np.testing.assert_array_equal(got[b], numpy_nms(multimodal[b].double().numpy(), 6, 0.5))


def test_kmeans_matches_numpy(multimodal: torch.Tensor) -> None:
    h = multimodal.double()
    init = nms_sample(h, 6, 0.5).numpy()
    got = kmeans_sample(h, 6, 0.5, iterations=30).numpy()
    for b in range(h.shape[0]):
        want = numpy_kmeans(h[b].numpy(), init[b], 30, 0.5)
        np.testing.assert_allclose(got[b], want, rtol=0, atol=1e-9)


def test_kmeans_power_weights_pixels_by_heatmap_to_the_power() -> None:
    """One sharp mode on a broad background, K = 1: the centroid is the weighted mean of all
    pixels, dragged off the mode with power 1 and back near it with power 3 (numpy formula)."""
    rng = np.random.default_rng(3)
    heat = rng.uniform(0.05, 0.1, (32, 32))
    heat[5, 24] = 3.0  # the mode, far from the grid centre
    h = torch.from_numpy(heat)[None]
    init = nms_sample(h, 1, 0.5).numpy()[0]  # (1, 2): the mode's pixel
    for power in (1.0, 3.0):
        got = kmeans_sample(h, 1, 0.5, iterations=5, power=power).numpy()[0]
        np.testing.assert_allclose(got, numpy_kmeans(heat**power, init, 5, 0.5), atol=1e-9)
    plain = kmeans_sample(h, 1, 0.5, power=1.0).numpy()[0, 0]
    sharp = kmeans_sample(h, 1, 0.5, power=3.0).numpy()[0, 0]
    assert np.linalg.norm(plain - init[0]) > 3.0 and np.linalg.norm(sharp - init[0]) < 0.5
    with pytest.raises(ValueError, match="power must be > 0"):
        kmeans_sample(h, 1, 0.5, power=0.0)


def coverage(maps: torch.Tensor, endpoints: torch.Tensor) -> np.ndarray:
    """Mass of the x2 map inside the union of the 1.8 m disks: the MR objective."""
    out = []
    for b in range(maps.shape[0]):
        u = upsample2(maps[b].double().numpy())
        n, c = u.shape[0], maps.shape[-1] // 2
        coord = ((np.arange(n) + 0.5) / 2 - 0.5 - c) * 0.5
        inside = np.zeros((n, n), bool)
        for ex, ey in endpoints[b].double().numpy():
            inside |= (coord[None, :] - ex) ** 2 + (-coord[:, None] - ey) ** 2 < 1.8**2
        out.append(u[inside].sum() / u.sum())
    return np.array(out)


def test_mr_covers_at_least_nms_and_kmeans() -> None:
    rng = np.random.default_rng(4)
    maps = np.stack(
        [gaussian_mixture(rng, 48, 0.5, int(rng.integers(2, 6)), (1.0, 3.0)) for _ in range(24)]
    )
    h = torch.tensor(maps, dtype=torch.float32)
    mr = coverage(h, mr_sample(h, 6, 0.5))
    nms = coverage(h, nms_sample(h, 6, 0.5))
    km = coverage(h, kmeans_sample(h, 6, 0.5))
    assert bool((mr >= nms - 1e-12).all())
    assert mr.mean() > km.mean()


@pytest.mark.parametrize("sampler", [nms_sample, kmeans_sample], ids=["nms", "kmeans"])
@pytest.mark.parametrize("case", ["zero", "hot_pixel", "three_pixels"])
def test_degenerate_maps_give_k_distinct_points(sampler, case: str) -> None:
    h = torch.zeros(2, 32, 32)
    if case == "hot_pixel":
        h[:, 5, 20] = 3.0
    if case == "three_pixels":
        h[:, [3, 10, 30], [4, 16, 29]] = torch.tensor([1.0, 2.0, 0.5])
    picks = sampler(h, 8, 0.5)
    assert picks.shape == (2, 8, 2) and bool(torch.isfinite(picks).all())
    assert float((torch.cdist(picks, picks) + torch.eye(8) * 1e9).min()) > 0
    if sampler is nms_sample and case != "zero":
        x, y = pixel_centres(32, 0.5)
        assert picks[0, 0].tolist() == [
            x[20 if case == "hot_pixel" else 16],
            y[5 if case == "hot_pixel" else 10],
        ]


def test_nms_raises_when_k_exceeds_room() -> None:
    with pytest.raises(ValueError, match="nms_sample"):
        nms_sample(torch.ones(1, 4, 4), 5, 0.5)

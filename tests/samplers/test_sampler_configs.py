"""Every conf/sampler option instantiates and returns what its functional returns."""

from __future__ import annotations

from pathlib import Path

import pytest
import torch
from hydra.utils import instantiate
from omegaconf import OmegaConf

from home_lab.samplers import (
    AllSamplers,
    FDESampler,
    fde_trace,
    kmeans_sample,
    mr_sample,
    nms_sample,
)

CONF = Path(__file__).resolve().parents[2] / "conf" / "sampler"


@pytest.mark.parametrize("name", ["nms", "kmeans", "mr", "fde", "all"])
def test_config_instantiates_and_samples(name: str, multimodal: torch.Tensor) -> None:
    # the group may interpolate the output resolution from the raster group: give it one
    root = OmegaConf.create({"raster": {"resolution_m": 0.5}})
    root.sampler = OmegaConf.load(CONF / f"{name}.yaml")
    cfg = root.sampler
    assert cfg.k == 6 and cfg.resolution_m == 0.5
    assert cfg._target_.startswith("home_lab.samplers.samplers.")
    sampler = instantiate(cfg)
    assert sampler.k == 6 and sampler.resolution_m == 0.5
    out = sampler(multimodal[:3])
    trace = fde_trace(multimodal[:3], 6, 0.5, 7)
    expected = {
        "nms": {"nms": nms_sample(multimodal[:3], 6, 0.5)},
        "kmeans": {"kmeans": kmeans_sample(multimodal[:3], 6, 0.5)},
        "mr": {"mr": mr_sample(multimodal[:3], 6, 0.5)},
        "fde": {"fde_L6": trace[6]},
    }.get(name)
    if name == "all":
        assert set(out) == {"nms", "kmeans", "mr", *[f"fde_L{i}" for i in range(8)]}
        expected = {"mr": trace[0], **{f"fde_L{i}": trace[i] for i in range(8)}}
    assert expected is not None
    for key, value in expected.items():
        torch.testing.assert_close(out[key], value, rtol=0, atol=0)


@pytest.mark.parametrize(
    "build",
    [lambda: FDESampler(k=0), lambda: FDESampler(iterations=-1), lambda: AllSamplers(radius_m=0)],
    ids=["k", "iterations", "radius"],
)
def test_bad_options_raise(build) -> None:
    with pytest.raises(ValueError):
        build()


def test_empty_batch_and_half_precision(multimodal: torch.Tensor) -> None:
    sampler = AllSamplers(6, 0.5)
    empty = sampler(torch.zeros(0, 48, 48))
    assert all(v.shape == (0, 6, 2) for v in empty.values())
    half = sampler(multimodal[:2].bfloat16())  # endpoints come back in float32 metres
    assert all(v.dtype == torch.float32 for v in half.values())
    torch.testing.assert_close(half["mr"], mr_sample(multimodal[:2].bfloat16().float(), 6, 0.5))

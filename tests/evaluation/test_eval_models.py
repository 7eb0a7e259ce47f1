"""Evaluator on a regression head (one ``regression`` entry, modes ranked by probability)
and the training-config inheritance of ``python -m home_lab.evaluate``."""

from __future__ import annotations

from functools import partial

import numpy as np
import pytest
import torch
from omegaconf import OmegaConf

from home_lab.evaluation.completion import Completion
from home_lab.evaluation.runner import Evaluator
from home_lab.evaluation.setup import chosen_keys, merge_train_config
from home_lab.lit_module import HomeLitModule
from home_lab.models.backbone import PaperCNN
from home_lab.models.heads import RegressionHead
from home_lab.models.home import HomeModel
from home_lab.types import Batch

SIZE, C, T_H, T_F, B = 32, 5, 6, 8, 5


def batch(seed: int) -> Batch:
    g = torch.Generator().manual_seed(seed)
    t = torch.arange(-(T_H - 1), 1) * 0.1
    hist = torch.zeros(B, 2, T_H, 4)
    hist[:, 0, :, 0], hist[..., 3] = 5.0 * t, t
    future = torch.randn(B, T_F, 2, generator=g) * 4
    return Batch(
        raster=torch.randint(0, 256, (B, C, SIZE, SIZE), dtype=torch.uint8, generator=g),
        history=hist, agent_mask=torch.ones(B, 2, dtype=torch.bool), future=future,
        future_valid=torch.ones(B, T_F, dtype=torch.bool),
        has_future=torch.ones(B, dtype=torch.bool),
        origin=torch.zeros(B, 2, dtype=torch.float64), heading=torch.zeros(B, dtype=torch.float64),
        seq_id=[f"{seed}_{i}" for i in range(B)], city=["X"] * B,
    )  # fmt: skip


def test_regression_entry_ranks_modes_by_probability() -> None:
    torch.manual_seed(0)
    cnn = partial(PaperCNN, channels=(8, 16, 16), convs_per_stage=(1, 1, 1))
    head = partial(RegressionHead, num_modes=6, hidden_dims=(16,))
    model = HomeModel(cnn, head, in_channels=C, input_size=SIZE, range_channels=16,
                      history_conv_channels=8, history_dim=8, attention_dim=8,
                      resolution_m=1.0)  # fmt: skip
    module = HomeLitModule(model)
    ev = Evaluator(module, Completion(None, T_F), None, keep=["*"])
    result = ev.run([batch(0), batch(1)])
    assert set(result.samplers) == {"regression"} and result.calibration is None
    assert result.nll is None and result.num_labelled == 2 * B
    kept = {k: np.concatenate(v) for k, v in result.predictions["regression"].items()}
    ends, prob, fut = kept["ends"], kept["prob"], kept["future"]
    entry = result.samplers["regression"]
    for k in (1, 3, 6, 10):
        ref = []
        for b in range(len(ends)):
            top = np.argsort(-prob[b], kind="stable")[:k]
            ref.append(np.linalg.norm(ends[b, top] - fut[b, -1], axis=-1).min())
        assert entry["minFDE_k"][str(k)] == pytest.approx(np.mean(ref), rel=1e-5)  # type: ignore[index]
    with torch.no_grad():
        out = model(batch(0).raster, batch(0).history, batch(0).agent_mask)
    np.testing.assert_allclose(ends[:B], out.endpoints.numpy(), rtol=1e-5, atol=1e-5)


def test_train_config_supplies_the_model_unless_overridden() -> None:
    train = OmegaConf.create({"model": {"net": {"width_mult": 0.125}}, "raster": {"size_px": 64},
                              "data": {"root": "/d"}, "seed": 5})  # fmt: skip
    base = {"model": {"net": {"width_mult": 0.25}}, "raster": {"size_px": 112},
            "data": {"root": "/e"}, "seed": 0}  # fmt: skip
    cfg = OmegaConf.create(base)
    assert merge_train_config(cfg, train, ["ckpt_path=x"]) == ["data", "raster", "model"]
    assert cfg.model.net.width_mult == 0.125 and cfg.raster.size_px == 64 and cfg.seed == 0
    cfg = OmegaConf.create(base)
    copied = merge_train_config(cfg, train, ["head=regression", "data.root=/f"])
    assert copied == ["raster"] and cfg.model.net.width_mult == 0.25 and cfg.data.root == "/e"
    old = OmegaConf.create({"model": {"width_mult": 0.125}})  # before the wiring redesign
    with pytest.raises(ValueError, match="predates the wiring redesign"):
        merge_train_config(OmegaConf.create(base), old, [])
    assert chosen_keys(["+a.b=1", "~c", "d=2", "raster@x=y"]) == {"a", "c", "d", "raster"}

"""torchmetrics classes: equal the functional means over several updates, sync over DDP."""

from __future__ import annotations

import os
import socket

import pytest
import torch
import torch.distributed as dist
import torch.multiprocessing as mp

from home_lab.metrics import (
    BrierMinFDE,
    MinADE,
    MinFDE,
    MissRate,
    ProbMinADE,
    ProbMinFDE,
    forecast_metrics,
)
from home_lab.metrics import functional as mf

PAIRS = [
    (MinADE, mf.min_ade),
    (MinFDE, mf.min_fde),
    (MissRate, mf.miss_rate),
    (ProbMinADE, mf.p_min_ade),
    (ProbMinFDE, mf.p_min_fde),
    (BrierMinFDE, mf.brier_min_fde),
]


def batches(seed: int, n: int = 4) -> list[tuple[torch.Tensor, torch.Tensor, torch.Tensor]]:
    g = torch.Generator().manual_seed(seed)
    out = []
    for i in range(n):
        b = 5 + 3 * i  # unequal batch sizes
        pred = torch.randn(b, 6, 30, 2, generator=g, dtype=torch.float64) * 3
        target = torch.randn(b, 30, 2, generator=g, dtype=torch.float64) * 3
        prob = torch.rand(b, 6, generator=g, dtype=torch.float64)
        out.append((pred, target, prob / prob.sum(1, keepdim=True)))
    return out


@pytest.mark.parametrize(("cls", "fn"), PAIRS, ids=[c.__name__ for c, _ in PAIRS])
@pytest.mark.parametrize("k", [1, 6], ids=["k1", "k6"])
def test_class_equals_functional_mean(cls, fn, k: int) -> None:
    metric = cls(k=k)
    data = batches(k)
    for pred, target, prob in data:
        metric.update(pred, target, prob)
    values = torch.cat([fn(p, t, pr, k) for p, t, pr in data])
    torch.testing.assert_close(metric.compute(), values.mean(), rtol=1e-12, atol=1e-12)
    metric.reset()
    pred, target, prob = data[0]
    metric.update(pred, target, prob)
    torch.testing.assert_close(metric.compute(), fn(pred, target, prob, k).mean())


def test_collection_names_and_values() -> None:
    coll = forecast_metrics((1, 6)).clone(prefix="val/")
    data = batches(3)
    for pred, target, prob in data:
        coll.update(pred, target, prob)
    out = coll.compute()
    assert len(out) == 12
    pred = torch.cat([d[0] for d in data])
    target = torch.cat([d[1] for d in data])
    prob = torch.cat([d[2] for d in data])
    torch.testing.assert_close(out["val/MR_6"], mf.miss_rate(pred, target, prob, 6).mean())
    torch.testing.assert_close(out["val/p_minADE_1"], mf.p_min_ade(pred, target, prob, 1).mean())


@pytest.mark.parametrize(
    "build",
    [lambda: MinADE(k=0), lambda: MissRate(k=6, miss_threshold_m=0.0), lambda: ProbMinFDE(6, 0.0)],
    ids=["k", "threshold", "min_prob"],
)
def test_bad_options_raise(build) -> None:
    with pytest.raises(ValueError):
        build()


def _worker(rank: int, port: int, result: dict) -> None:
    os.environ.update(MASTER_ADDR="127.0.0.1", MASTER_PORT=str(port))
    dist.init_process_group("gloo", rank=rank, world_size=2)
    coll = forecast_metrics((6,))
    for i, (pred, target, prob) in enumerate(batches(11)):
        if i % 2 == rank:
            coll.update(pred, target, prob)
    out = coll.compute()
    result[rank] = {k: float(v) for k, v in out.items()}
    dist.destroy_process_group()


@pytest.mark.slow
def test_ddp_sync_over_two_processes() -> None:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    result = mp.Manager().dict()
    mp.spawn(_worker, args=(port, result), nprocs=2, join=True)
    single = forecast_metrics((6,))
    for pred, target, prob in batches(11):
        single.update(pred, target, prob)
    want = {k: float(v) for k, v in single.compute().items()}
    for rank in (0, 1):
        assert result[rank].keys() == want.keys()
        for key, value in want.items():
            assert result[rank][key] == pytest.approx(value, rel=1e-12)

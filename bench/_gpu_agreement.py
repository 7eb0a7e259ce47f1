"""Device-vs-CPU agreement of the samplers, metrics, losses and network (``bench.gpu``).

Every check runs one function on seeded inputs made on the CPU, once on the CPU and once on
the device, and compares the results: ``max_abs_diff`` against ``tolerance = atol + rtol *
max|CPU result|`` (both stated per check). The tolerances are float32 round-off sized to each
quantity: endpoints in metres 1e-3 m (MR and NMS return pixel centres, so any other pick is
at least 0.25 m off), metric values 1e-5 relative, losses 1e-5 relative, the network's
logits 1e-4 relative with TF32 off for the comparison (TF32 convolutions round to 10 bits,
~1e-3). On the CPU both runs are CPU runs (the code path is exercised, the diff is 0).
"""

from __future__ import annotations

import contextlib
import copy
from collections.abc import Iterator
from typing import Any

import torch

from bench.bench_evaluate import make_batch
from bench.bench_model import PRESETS, build_home
from bench.bench_samplers import RES, SIZE, model_like_maps
from home_lab.geometry import Grid
from home_lab.losses import completion_loss, focal_loss, gaussian_target, regression_losses
from home_lab.metrics import (
    brier_min_fde,
    forecast_metrics,
    min_ade,
    min_fde,
    miss_rate,
    p_min_ade,
    p_min_fde,
)
from home_lab.samplers import AllSamplers, endpoint_probabilities

Check = dict[str, Any]


def compare(
    name: str, device_value: torch.Tensor, cpu_value: torch.Tensor, rtol: float, atol: float
) -> Check:
    """One check: the device result against the CPU result (any shapes, compared whole)."""
    d, c = device_value.detach().cpu().double(), cpu_value.detach().cpu().double()
    out: Check = {"name": name, "rtol": rtol, "atol": atol, "device": str(device_value.device)}
    if d.shape != c.shape:
        return {
            **out,
            "max_abs_diff": None,
            "tolerance": None,
            "passed": False,
            "note": f"shape {tuple(d.shape)} on the device, {tuple(c.shape)} on the CPU",
        }
    if not torch.equal(torch.isnan(d), torch.isnan(c)):
        return {
            **out,
            "max_abs_diff": None,
            "tolerance": None,
            "passed": False,
            "note": "NaN in different places",
        }
    d, c = d.nan_to_num(0.0), c.nan_to_num(0.0)
    diff = float((d - c).abs().max()) if c.numel() else 0.0
    tol = atol + rtol * (float(c.abs().max()) if c.numel() else 0.0)
    return {**out, "max_abs_diff": diff, "tolerance": tol, "passed": diff <= tol}


@contextlib.contextmanager
def full_fp32() -> Iterator[None]:
    """TF32 off for convolutions and matmuls inside the block (restored after)."""
    conv, matmul = torch.backends.cudnn.allow_tf32, torch.get_float32_matmul_precision()
    torch.backends.cudnn.allow_tf32 = False
    torch.set_float32_matmul_precision("highest")
    try:
        yield
    finally:
        torch.backends.cudnn.allow_tf32 = conv
        torch.set_float32_matmul_precision(matmul)


def sampler_checks(dev: torch.device, n_maps: int) -> list[Check]:
    """All 11 samplers (K = 6) and their K_max = 10 curves, endpoint probabilities."""
    maps = model_like_maps(n_maps, seed=3)  # (n, 288, 288) at 0.5 m
    on_dev = maps.to(dev, copy=True)  # the samplers must not write into their input
    allsamplers = AllSamplers(6, RES)
    cpu, got = allsamplers(maps), allsamplers(on_dev)
    checks = [
        compare(f"sampler {label}, K=6, m", got[label], cpu[label], 0.0, 1e-3) for label in cpu
    ]
    sets_cpu = allsamplers.sample_sets(maps, 6, 10)
    sets_dev = allsamplers.sample_sets(on_dev, 6, 10)
    for label in ("mr", "nms"):
        checks.append(
            compare(
                f"sampler {label}, K_max=10 curve, m",
                sets_dev.curve[label],
                sets_cpu.curve[label],
                0.0,
                1e-3,
            )
        )
    ep_cpu = endpoint_probabilities(maps, cpu["mr"], RES)
    ep_dev = endpoint_probabilities(on_dev, cpu["mr"].to(dev), RES)
    checks.append(compare("endpoint_probabilities prob", ep_dev.prob, ep_cpu.prob, 1e-5, 1e-7))
    checks.append(compare("endpoint_probabilities miss", ep_dev.miss, ep_cpu.miss, 1e-5, 1e-7))
    return checks


def _forecasts(b: int, seed: int) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
    """(B, 6, 30, 2) forecasts around a (B, 30, 2) random walk, metres, and (B, 6) probs."""
    g = torch.Generator().manual_seed(seed)
    target = torch.cumsum(torch.randn(b, 30, 2, generator=g) * 0.8, dim=1)
    pred = target[:, None] + torch.cumsum(torch.randn(b, 6, 30, 2, generator=g) * 0.3, dim=2)
    prob = torch.softmax(torch.randn(b, 6, generator=g) * 2, dim=1)
    return pred, target, prob


def metric_checks(dev: torch.device, batch: int) -> list[Check]:
    """The six functional metrics (per sample, k = 1 and 6) and the torchmetrics means."""
    pred, target, prob = _forecasts(batch, seed=4)
    moved = pred.to(dev), target.to(dev), prob.to(dev)
    checks = []
    for fn in (min_ade, min_fde, miss_rate, p_min_ade, p_min_fde, brier_min_fde):
        cpu = torch.stack([fn(pred, target, prob, k=k) for k in (1, 6)])  # type: ignore[operator]
        got = torch.stack([fn(*moved, k=k) for k in (1, 6)])  # type: ignore[operator]
        checks.append(compare(f"metric {fn.__name__}, k=1,6, per sample", got, cpu, 1e-5, 1e-5))
    means = {}
    for where in ("cpu", "device"):
        coll = forecast_metrics((1, 6)).to("cpu" if where == "cpu" else dev)
        for seed in (5, 6):
            p, t, q = _forecasts(batch, seed)
            coll.update(*(x if where == "cpu" else x.to(dev) for x in (p, t, q)))
        values = coll.compute()
        means[where] = torch.stack([values[name].cpu() for name in sorted(values)])
    checks.append(
        compare(
            f"forecast_metrics() means ({len(means['cpu'])} metrics)",
            means["device"],
            means["cpu"],
            1e-6,
            1e-9,
        )
    )
    return checks


def loss_checks(dev: torch.device, batch: int) -> list[Check]:
    """Gaussian targets, the focal loss and its gradient, regression and completion losses."""
    g = torch.Generator().manual_seed(7)
    grid = Grid(SIZE, RES)
    ends = torch.randn(batch, 2, generator=g) * 20
    target = gaussian_target(ends, grid)
    checks = [compare("gaussian_target", gaussian_target(ends.to(dev), grid), target, 0, 1e-6)]
    logits = torch.randn(batch, 1, SIZE, SIZE, generator=g) * 3 - 4
    weight = (torch.arange(batch) % 3 != 2).float()  # some samples unlabelled
    values, grads = {}, {}
    for where, d in (("cpu", torch.device("cpu")), ("device", dev)):
        z = logits.to(d, copy=True).requires_grad_(True)  # a leaf of its own on either device
        loss = focal_loss(z, target.to(d), weight.to(d))
        (grad,) = torch.autograd.grad(loss, z)
        values[where], grads[where] = loss.detach(), grad
    checks.append(compare("focal_loss", values["device"], values["cpu"], 1e-5, 1e-8))
    checks.append(compare("focal_loss gradient", grads["device"], grads["cpu"], 1e-4, 0.0))
    pred, fut, _ = _forecasts(batch, seed=8)
    ends_k, mode_logits = pred[:, :, -1], torch.randn(batch, 6, generator=g)
    reg_cpu = torch.stack(regression_losses(ends_k, mode_logits, fut[:, -1], weight))
    reg_dev = torch.stack(
        regression_losses(ends_k.to(dev), mode_logits.to(dev), fut[:, -1].to(dev), weight.to(dev))
    )
    checks.append(compare("regression_losses (wta, cls)", reg_dev, reg_cpu, 1e-5, 1e-7))
    valid = torch.rand(batch, 30, generator=g) < 0.8
    comp_cpu = completion_loss(pred[:, 0], fut, valid)
    comp_dev = completion_loss(pred[:, 0].to(dev), fut.to(dev), valid.to(dev))
    checks.append(compare("completion_loss", comp_dev, comp_cpu, 1e-5, 1e-7))
    return checks


def network_checks(dev: torch.device, preset: str, batch: int) -> list[Check]:
    """HomeModel of ``preset`` (eval mode, fp32, TF32 off): heatmap logits and its loss."""
    channels, size = PRESETS[preset][0], PRESETS[preset][1]
    torch.manual_seed(0)
    model = build_home(preset).eval()
    b = make_batch(batch, channels, size, seed=9)
    with torch.no_grad():
        logits = model(b.raster, b.history, b.agent_mask).heatmap_logits
        loss = model.loss(b)[0]
    moved, on_dev = copy.deepcopy(model).to(dev), b.to_device(dev)
    with torch.no_grad(), full_fp32():
        got = moved(on_dev.raster, on_dev.history, on_dev.agent_mask).heatmap_logits
        got_loss = moved.loss(on_dev)[0]
    assert logits is not None and got is not None
    return [
        compare(f"HomeModel {preset} heatmap logits (fp32, TF32 off)", got, logits, 1e-4, 1e-4),
        compare(f"HomeModel {preset} loss (fp32, TF32 off)", got_loss, loss, 1e-4, 1e-7),
    ]


def agreement(dev: torch.device, preset: str, n_maps: int, batch: int) -> dict[str, Any]:
    """Every check; ``all_passed`` and the list of ``checks``."""
    checks = [
        *sampler_checks(dev, n_maps),
        *metric_checks(dev, batch),
        *loss_checks(dev, 4),
        *network_checks(dev, preset, 2),
    ]
    failed = [c["name"] for c in checks if not c["passed"]]
    return {
        "device": str(dev),
        "reference": "cpu",
        "checks": checks,
        "all_passed": not failed,
        "summary": [
            f"{len(checks) - len(failed)} of {len(checks)} checks passed"
            + (f"; FAILED: {', '.join(failed)}" if failed else "")
        ],
    }

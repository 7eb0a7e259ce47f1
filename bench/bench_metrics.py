"""Metric throughput: all six Argoverse metrics over 40,000 samples (K = 6, T = 30), CPU.

Baseline in the same run: a plain per-sample numpy loop of the same formulas (on a subset,
scaled to the full count). Also the torchmetrics collection fed in batches of 32, as in
training. Best of ``--repeats`` runs (the machine may be shared).

    python -m bench.bench_metrics [--samples 40000] [--repeats 3]
"""

from __future__ import annotations

import argparse
import functools
import math
import time
from collections.abc import Callable

import numpy as np
import torch

from home_lab.metrics import forecast_metrics
from home_lab.metrics import functional as mf

FUNCS = (mf.min_ade, mf.min_fde, mf.miss_rate, mf.p_min_ade, mf.p_min_fde, mf.brier_min_fde)


def _best(fn: Callable[[], object], repeats: int) -> float:
    fn()
    best = math.inf
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        best = min(best, time.perf_counter() - t0)
    return best


def numpy_loop(pred: np.ndarray, target: np.ndarray, prob: np.ndarray, k: int) -> np.ndarray:
    """(6, B) the six metrics, one sample at a time (the simple baseline)."""
    out = np.zeros((6, len(pred)))
    for b in range(len(pred)):
        idx = np.argsort(-prob[b], kind="stable")[:k]
        p = prob[b, idx] / prob[b, idx].sum()
        err = np.linalg.norm(pred[b, idx] - target[b], axis=-1)  # (k, T)
        j = int(np.argmin(err[:, -1]))
        fde, ade = err[j, -1], err[j].mean()
        pen = min(-math.log(p[j]), -math.log(0.05))
        out[:, b] = (ade, fde, fde > 2.0, ade + pen, fde + pen, fde + (1 - p[j]) ** 2)
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--samples", type=int, default=40_000)
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--threads", type=int, default=1)
    args = parser.parse_args()
    torch.set_num_threads(args.threads)
    g = torch.Generator().manual_seed(0)
    n = args.samples
    target = torch.cumsum(torch.randn(n, 30, 2, generator=g) * 0.5 + torch.tensor([1.0, 0.0]), 1)
    pred = target[:, None] + torch.randn(n, 6, 30, 2, generator=g).cumsum(2) * 0.3
    prob = torch.softmax(torch.randn(n, 6, generator=g), dim=1)
    rows = []
    t_all = _best(lambda: [f(pred, target, prob, 6) for f in FUNCS], args.repeats)
    sub = min(n, 2000)
    arrays = pred[:sub].double().numpy(), target[:sub].double().numpy(), prob[:sub].double().numpy()
    t_np = _best(lambda: numpy_loop(*arrays, 6), 1) * n / sub
    want = numpy_loop(*arrays, 6)
    got = np.stack([f(pred[:sub], target[:sub], prob[:sub], 6).double().numpy() for f in FUNCS])
    agree = float(np.abs(got - want).max())
    for f in FUNCS:
        rows.append((f.__name__, _best(functools.partial(f, pred, target, prob, 6), args.repeats)))

    def collection() -> None:
        coll = forecast_metrics((1, 6))
        for lo in range(0, n, 32):
            coll.update(pred[lo : lo + 32], target[lo : lo + 32], prob[lo : lo + 32])
        coll.compute()

    t_coll = _best(collection, 1)
    print(f"{n} samples, K=6, T=30, float32, {args.threads} CPU thread(s)")
    print(f"{'what':<44} {'s total':>9} {'us/sample':>10} {'vs numpy':>9}")
    line = "{:<44} {:9.3f} {:10.2f} {:>9}"
    print(line.format("numpy per-sample loop, six metrics (baseline)", t_np, 1e6 * t_np / n, "-"))
    print(line.format("all six functional metrics", t_all, 1e6 * t_all / n, f"{t_np / t_all:.0f}x"))
    for name, t in rows:
        print(line.format(f"  {name}", t, 1e6 * t / n, f"{t_np / t:.0f}x"))
    print(line.format("MetricCollection k=1,6, batches of 32", t_coll, 1e6 * t_coll / n, ""))
    print(f"max |functional - numpy| on {sub} samples: {agree:.2e}")


if __name__ == "__main__":
    main()

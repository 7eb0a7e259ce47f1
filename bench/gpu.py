"""GPU benchmark: train step, input pipeline, evaluation, MR sampler, device-vs-CPU agreement.

One run on a GPU machine (well under 8 minutes: a ``--budget-s`` of 420 s by default, cases
past it are skipped and say so) writes ``gpu.json`` and ``gpu.md`` to ``--out``. Each figure
is measured beside its baseline in the same run:

* agreement: samplers, metrics, losses and the network on the device against the CPU on the
  same inputs, with the tolerance of each check (:mod:`bench._gpu_agreement`);
* train step of the paper preset (45 x 224 x 224 at 0.5 m/px, width 1.0, 2 range layers,
  heatmap head, focal loss, Adam) at batch 32: fp32 / bf16-mixed x contiguous / channels-last
  (baseline fp32 contiguous; floor: one 3x3 conv), then the largest batch that fits
  (doubling until CUDA runs out of memory, capped);
* torch.compile on / off (bf16-mixed, channels-last);
* the real input pipeline (a synthetic world generated and preprocessed on the spot, the
  cache, the rasterizer in DataLoader workers, pinned memory) feeding that step, against
  pre-built batches on the device; the fewest workers reaching 90% of the pre-built speed;
* evaluation: the forward pass + all 11 samplers against the forward pass + MR alone;
* the MR sampler in maps/s against the literal MR.

``--smoke`` runs the same code on the CPU at tiny sizes (CPU preset, batch 2, one step, a
world of a few sequences; torch.compile skipped) in well under a minute; its figures only
show that every path runs. A section that fails is recorded as ``{"error": ...}`` and the run
goes on; the exit status is 1 if any section or case failed or a check disagreed.

    python -m bench.gpu --out reports/gpu              # on a GPU machine
    python -m bench.gpu --smoke --out /tmp/gpu_smoke   # anywhere, tiny sizes
"""

from __future__ import annotations

import argparse
import os
import platform
import sys
import time
import traceback
from collections.abc import Callable
from dataclasses import asdict
from datetime import UTC, datetime
from pathlib import Path
from typing import Any

import torch

from bench._gpu_agreement import agreement
from bench._gpu_pipeline_eval import evaluation, mr_sampler, pipeline
from bench._gpu_report import markdown, section_markdown
from bench._gpu_train import GPU, SMOKE, Budget, Sizes, compile_step, train_step
from home_lab.io import write_json, write_text
from home_lab.version import code_version

SECTION_NAMES = ("agreement", "train_step", "pipeline", "evaluation", "mr_sampler", "compile")
SMOKE_COMPILE_SKIP = (
    "torch.compile on the CPU builds C++ kernels (70 s for the CPU preset on 2 cores), "
    "too slow for --smoke; --compile forces it"
)


def _sections(
    s: Sizes, dev: str, budget: Budget, compile_skip: str | None
) -> dict[str, Callable[[], dict[str, Any]]]:
    device = torch.device(dev)
    return {
        "agreement": lambda: agreement(device, s.preset, s.agree_maps, 64),
        "train_step": lambda: train_step(s, dev, budget),
        "pipeline": lambda: pipeline(s, dev, budget),
        "evaluation": lambda: evaluation(s, dev, budget),
        "mr_sampler": lambda: mr_sampler(s, dev, budget),
        "compile": lambda: compile_step(s, dev, budget, compile_skip),  # last: the slowest
    }


def _cpu_name() -> str:
    try:
        lines = Path("/proc/cpuinfo").read_text().splitlines()
    except OSError:
        return platform.processor() or "cpu"
    names = [line.split(":", 1)[1].strip() for line in lines if line.startswith("model name")]
    return names[0] if names else platform.processor() or "cpu"


def _meta(args: argparse.Namespace, dev: str, s: Sizes, budget_s: float) -> dict[str, Any]:
    cuda = dev.startswith("cuda")
    return {
        "device": dev,
        "device_name": torch.cuda.get_device_name(dev) if cuda else _cpu_name(),
        "torch": torch.__version__,
        "cuda": torch.version.cuda,
        "cudnn": torch.backends.cudnn.version() if cuda else None,
        "cpu_count": os.cpu_count(),
        "torch_threads": torch.get_num_threads(),
        "python": platform.python_version(),
        "code_version": code_version(),
        "smoke": args.smoke,
        "sizes": asdict(s),
        "budget_s": budget_s,
        "started": datetime.now(UTC).strftime("%Y-%m-%d %H:%M:%S UTC"),
        "command": " ".join(["python -m bench.gpu", *sys.argv[1:]]),
    }


def failures(result: dict[str, Any]) -> list[str]:
    """Names of the sections and cases that failed, and of the checks that disagreed."""
    out = []
    for name, section in result["sections"].items():
        if "error" in section:
            out.append(name)
        for key in ("cases", "checks"):
            for row in section.get(key, []):
                if "error" in row or row.get("passed") is False:
                    out.append(f"{name}: {row.get('case') or row.get('name')}")
        for row in section.get("max_batch", {}).get("tried", []):
            if "error" in row:
                out.append(f"{name}: max batch, {row['case']}")
    return out


def run(args: argparse.Namespace) -> dict[str, Any]:
    """Run the chosen sections, writing gpu.json and gpu.md after each one."""
    dev = args.device or ("cuda" if torch.cuda.is_available() else "cpu")
    s = SMOKE if args.smoke else GPU
    budget_s = args.budget_s or (120.0 if args.smoke else 420.0)
    budget = Budget(budget_s)
    if dev.startswith("cuda"):
        torch.backends.cudnn.benchmark = True  # as trainer=gpu
    compile_skip = SMOKE_COMPILE_SKIP if args.smoke and not dev.startswith("cuda") else None
    if args.compile is not None:
        compile_skip = None if args.compile else "--no-compile"
    result: dict[str, Any] = {"meta": _meta(args, dev, s, budget_s), "sections": {}}
    args.out.mkdir(parents=True, exist_ok=True)
    t_run = time.perf_counter()
    for name, fn in _sections(s, dev, budget, compile_skip).items():
        if args.sections and name not in args.sections:
            continue
        print(f"\n=== {name} ===", flush=True)
        t0 = time.perf_counter()
        try:
            section = fn()
        except Exception as e:  # recorded, and the next section runs
            traceback.print_exc()
            section = {"error": f"{type(e).__name__}: {e}"}
        section["elapsed_s"] = time.perf_counter() - t0
        result["sections"][name] = section
        result["meta"]["elapsed_s"] = time.perf_counter() - t_run
        print("\n".join(section_markdown(name, section)), flush=True)
        print(
            f"({name}: {section['elapsed_s']:.1f} s, run {result['meta']['elapsed_s']:.1f} s "
            f"of {budget_s:.0f} s)",
            flush=True,
        )
        write_json(args.out / "gpu.json", result, sort_keys=False)
        write_text(args.out / "gpu.md", markdown(result))
    return result


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", type=Path, required=True, help="folder for gpu.json and gpu.md")
    ap.add_argument("--smoke", action="store_true", help="tiny sizes on the CPU, seconds")
    ap.add_argument("--device", default=None, help="default: cuda if available, else cpu")
    ap.add_argument("--budget-s", type=float, default=None, help="420 (GPU), 120 (--smoke)")
    ap.add_argument(
        "--compile",
        action=argparse.BooleanOptionalAction,
        default=None,
        help="force the torch.compile case on / off (default: off in --smoke on the CPU)",
    )
    ap.add_argument("--sections", nargs="+", choices=SECTION_NAMES, help="default: all")
    args = ap.parse_args(argv)
    if not args.smoke and not torch.cuda.is_available() and args.device is None:
        ap.error("no GPU here: use --smoke for the CPU run (or --device cpu for full sizes)")
    result = run(args)
    failed = failures(result)
    print(
        f"\nwrote {args.out / 'gpu.json'} and {args.out / 'gpu.md'} in "
        f"{result['meta']['elapsed_s']:.1f} s" + (f"; FAILED: {failed}" if failed else "")
    )
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())

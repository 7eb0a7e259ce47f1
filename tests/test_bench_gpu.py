"""``python -m bench.gpu --smoke`` as a user runs it: the JSON's structure and values are
checked against what they must satisfy (recomputed ratios, the search's doubling, the
sampler labels of an independent AllSamplers call), and the Markdown names every section."""

from __future__ import annotations

import json
import math
import subprocess
import sys
from pathlib import Path
from typing import Any

import pytest
import torch

from home_lab.samplers import AllSamplers

ROOT = Path(__file__).resolve().parents[1]
SECTIONS = {  # JSON key: Markdown heading
    "agreement": "## Agreement: device vs CPU",
    "train_step": "## Train step",
    "compile": "## Train step: torch.compile",
    "pipeline": "## Input pipeline",
    "evaluation": "## Evaluation",
    "mr_sampler": "## MR sampler",
}
LABELS = sorted(AllSamplers(6, 1.0)(torch.rand(1, 32, 32)))  # the 11 labels of sampler=all


def run_smoke(out: Path, *extra: str) -> tuple[dict[str, Any], str, str]:
    cmd = [sys.executable, "-m", "bench.gpu", "--smoke", "--out", str(out), *extra]
    proc = subprocess.run(cmd, cwd=ROOT, capture_output=True, text=True, timeout=600)
    assert proc.returncode == 0, proc.stdout[-4000:] + proc.stderr[-4000:]
    return json.loads((out / "gpu.json").read_text()), (out / "gpu.md").read_text(), proc.stdout


@pytest.fixture(scope="module")
def cpu_smoke(tmp_path_factory: pytest.TempPathFactory) -> tuple[dict[str, Any], str, str]:
    return run_smoke(tmp_path_factory.mktemp("gpu_smoke"), "--device", "cpu")


def rows_of(section: dict[str, Any]) -> list[dict[str, Any]]:
    tried = section.get("max_batch", {}).get("tried", [])
    return [*section.get("cases", []), *section.get("checks", []), *tried]


def check_structure(result: dict[str, Any], device: str) -> None:
    """Every section ran without error; nothing skipped but the compile case on the CPU."""
    sections = result["sections"]
    assert set(sections) == set(SECTIONS)
    for name, section in sections.items():
        assert "error" not in section and "skipped" not in section, (name, section)
        assert section["elapsed_s"] >= 0
        for row in rows_of(section):
            assert "error" not in row, (name, row)
            if "skipped" in row:
                assert (name, row["case"], device) == ("compile", "torch.compile", "cpu")
                assert "torch.compile" in row["skipped"]
    meta = result["meta"]
    assert meta["smoke"] is True and meta["device"] == device
    assert 0 < meta["elapsed_s"] < meta["budget_s"]


def check_agreement(section: dict[str, Any], device: str) -> None:
    checks = section["checks"]
    assert section["all_passed"] is True
    for c in checks:
        assert c["passed"] is True and c["tolerance"] >= c["atol"], c
        assert 0 <= c["max_abs_diff"] <= c["tolerance"], c
        if c["rtol"] == 0:  # tolerance = atol + rtol * max|CPU result|
            assert c["tolerance"] == c["atol"], c
        if device == "cpu":  # the same computation twice on the CPU is bit-identical
            assert c["max_abs_diff"] == 0.0, c
    names = [c["name"] for c in checks]
    assert sorted(n.split()[1].rstrip(",") for n in names if n.endswith("K=6, m")) == LABELS
    for needed in ("focal_loss", "focal_loss gradient", "gaussian_target", "metric miss_rate"):
        assert any(n.startswith(needed) for n in names), needed
    assert any(n.startswith("HomeModel") and "logits" in n for n in names)


def check_train(section: dict[str, Any]) -> None:
    cases = section["cases"]
    assert len(cases) == 5 and cases[1]["case"].startswith("baseline")
    for row in cases:
        assert row["samples_per_s"] > 0 and row["peak_mib"] > 0
        assert math.isclose(row["ms_per_step"], 1e3 * row["batch"] / row["samples_per_s"])
        assert math.isclose(row["vs_baseline"], row["samples_per_s"] / cases[1]["samples_per_s"])
    assert {(r["precision"], r["channels_last"]) for r in cases[1:]} == {
        ("fp32", False),
        ("bf16-mixed", False),
        ("fp32", True),
        ("bf16-mixed", True),
    }
    search = section["max_batch"]
    tried = [r["batch"] for r in search["tried"]]
    assert tried == [search["start"] * 2**i for i in range(len(tried))]
    assert tried[-1] <= search["cap"]
    fits = [r["batch"] for r in search["tried"] if r.get("fits")]
    assert search["largest"] == max(fits) >= search["start"] == cases[1]["batch"]


def check_pipeline(section: dict[str, Any]) -> None:
    base, *loaders = section["cases"]
    assert base["vs_prebuilt"] == 1.0 and [r["workers"] for r in loaders] == [0, 1]
    for row in loaders:
        assert row["samples_per_s"] > 0 and row["loading_samples_per_s"] > 0
        assert math.isclose(row["vs_prebuilt"], base["ms_per_step"] / row["ms_per_step"])
    enough = [r["workers"] for r in loaders if r["vs_prebuilt"] >= section["threshold"]]
    assert section["workers_needed"] == (min(enough) if enough else None)
    assert section["config"]["world_samples"] >= section["config"]["batch"] * 2


def check_evaluation(section: dict[str, Any], mr: dict[str, Any]) -> None:
    assert section["labels"] == LABELS
    forward, base, every = section["cases"]
    assert base["case"].startswith("baseline") and "11 samplers" in every["case"]
    assert math.isclose(every["time_vs_baseline"], every["ms_per_sample"] / base["ms_per_sample"])
    assert all(r["samples_per_s"] > 0 for r in (forward, base, every))
    assert mr["same_picks_as_literal"] is True
    for row in mr["cases"]:
        assert math.isclose(row["maps_per_s"], 1e3 / row["ms_per_map"]) and row["maps"] >= 1


def check_markdown(md: str, stdout: str, result: dict[str, Any]) -> None:
    assert md.startswith("# GPU benchmark (CPU smoke run")
    for key, heading in SECTIONS.items():
        assert f"\n{heading}\n" in md, heading
        assert f"({key}: " in stdout  # elapsed time printed per section
    n_checks = len(result["sections"]["agreement"]["checks"])
    assert md.count("| yes |  |") >= n_checks  # one passed row per check


def test_bench_gpu_smoke_on_cpu(cpu_smoke: tuple[dict[str, Any], str, str]) -> None:
    result, md, stdout = cpu_smoke
    check_structure(result, "cpu")
    sections = result["sections"]
    check_agreement(sections["agreement"], "cpu")
    check_train(sections["train_step"])
    check_pipeline(sections["pipeline"])
    check_evaluation(sections["evaluation"], sections["mr_sampler"])
    check_markdown(md, stdout, result)


@pytest.mark.skipif(not torch.cuda.is_available(), reason="needs CUDA")
def test_bench_gpu_smoke_on_cuda(tmp_path: Path) -> None:
    result, _, _ = run_smoke(tmp_path, "--device", "cuda", "--no-compile")
    sections = result["sections"]
    assert set(sections) == set(SECTIONS)
    assert all("error" not in s for s in sections.values())
    check_agreement(sections["agreement"], "cuda")
    check_train(sections["train_step"])

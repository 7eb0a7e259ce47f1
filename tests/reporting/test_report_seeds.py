"""The report's sections beyond the tables (model against oracle, calibration, diagnostics)
describe the same runs as the tables: with three seeds, the mean of the three heatmap models'
test evaluations, the seeds' spread in the noise, and each seed's numbers; not one seed's
evaluation, nor another model's.

Hand-written runs (``report_runs``) with chosen numbers; the expected text is computed here
from them (means, and the standard error of a mean over seeds written out with numpy)."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from report_runs import write_eval_run, write_train_run

from home_lab.reporting.build import build_report

MR1 = (0.50, 0.52, 0.57)  # the three seeds' test MR_1, MR_6, minFDE_6 (MR sampler)
MR6 = (0.05, 0.06, 0.10)
FDE6 = (1.00, 1.10, 0.90)
SE6 = (0.004, 0.005, 0.006)  # each evaluation's scene-sampling SE of MR_6
SE1, SE_FDE = (0.011, 0.012, 0.010), (0.015, 0.016, 0.014)  # of MR_1 and minFDE_6
ORACLE_SE = {"MR_1": 0.010, "minFDE_6": 0.012}  # the oracle's, and paired with each seed:
PAIRED = ({"MR_1": 0.008, "minFDE_6": 0.010}, {"MR_1": 0.009}, {"MR_1": 0.007})  # seed 1: none
ORACLE = {"minFDE_1": 2.7, "MR_1": 0.35, "minFDE_6": 0.65, "MR_6": 0.011}
OBSERVABLE = {"minFDE_1": 3.1, "MR_1": 0.45, "minFDE_6": 0.85, "MR_6": 0.03}
NEAR_TRUTH = (0.20, 0.25, 0.30)
POWER = (0.70, 0.80, 0.90)
P_FDE = ((2.0, 1.8), (2.2, 2.0), (2.4, 2.1))  # p_minFDE_6 raw, calibrated
ECE = ((0.30, 0.03), (0.20, 0.05), (0.10, 0.04))  # before, after


def heatmap_test_evaluation(run: Path, train: Path, seed: int) -> None:
    write_eval_run(run, train, "heatmap", seed, np.random.default_rng(seed), ("mr", "kmeans"))
    m = json.loads((run / "metrics.json").read_text())
    m["split"], m["num_samples"] = "test", 2000
    m["seed"] = 0  # the evaluator's own seed (home_lab.evaluate seed=0), not the model's
    m["samplers"]["mr"] = {"minFDE_1": 3.0, "MR_1": MR1[seed], "MR_6": MR6[seed],
                           "minFDE_6": FDE6[seed], "se": {"MR_6": SE6[seed],
                           "MR_1": SE1[seed], "minFDE_6": SE_FDE[seed]}}  # fmt: skip
    m["samplers"]["mr"]["p_minFDE_6"] = P_FDE[seed][0]
    m["samplers"]["mr"]["calibrated"] = {"p_minFDE_6": P_FDE[seed][1], "power": POWER[seed]}
    oracle = {**ORACLE, "se": ORACLE_SE, "se_vs_model": PAIRED[seed]}
    m["oracle"] = {"mr": oracle, "kmeans": oracle}
    m["observable"] = {"mr": OBSERVABLE, "kmeans": OBSERVABLE}
    mass = {"mass_near_truth": NEAR_TRUTH[seed], "mass_near_modes": 0.6, "background_mass": 0.1}
    m["heatmap_mass"] = {"sampler": "mr", **{k: {"mean": v} for k, v in mass.items()}}
    m["calibration"] = {**m["calibration"], "ece": ECE[seed][0], "binning": "quantile"}
    m["calibration_after"] = {**m["calibration"], "ece": ECE[seed][1], "miss_power": 0.5}
    m["calibration_from"] = str(run.parent.parent / "calibrate" / run.name)
    (run / "metrics.json").write_text(json.dumps(m))


@pytest.fixture(scope="module")
def readme(tmp_path_factory: pytest.TempPathFactory) -> str:
    """Three heatmap seeds of Table II, each with its test evaluation; beside them a scalar
    bottleneck model whose calibrated test evaluation sorts after theirs (the one the
    calibration section read first before it read the tables' runs)."""
    root = tmp_path_factory.mktemp("seeds")
    sweep = root / "multirun" / "table2_output" / "s"
    for seed in range(3):
        train = write_train_run(sweep / str(seed), "heatmap", "table2_output", seed, {"MR_6": 0.1})
        heatmap_test_evaluation(root / "runs" / "evaluate" / f"table2_output-{seed}", train, seed)
    other = write_train_run(sweep / "3", "scalar_bottleneck", "table2_output", 0, {"MR_6": 0.2})
    heatmap_test_evaluation(root / "runs" / "evaluate" / "zz-scalar", other, 0)
    path = root / "runs" / "evaluate" / "zz-scalar" / "metrics.json"
    found = json.loads(path.read_text())
    found["model"] = "scalar_bottleneck"
    path.write_text(json.dumps(found))
    build_report([root / "multirun", root / "runs"], root / "reports", with_qualitative=False)
    return (root / "reports" / "README.md").read_text()


def section(readme: str, title: str) -> str:
    return readme.split(f"## {title}\n", 1)[1].split("\n## ", 1)[0]


def test_the_oracle_table_is_the_mean_of_the_seeds(readme: str) -> None:
    text = section(readme, "Synthetic world: model against the oracle")
    assert text.lstrip().startswith("Mean of 3 models (seeds 0, 1, 2), from `")
    assert "zz-scalar" not in text
    mr = next(line for line in text.splitlines() if line.startswith("| mr |"))
    mean = {"MR_1": np.mean(MR1), "minFDE_6": np.mean(FDE6), "MR_6": np.mean(MR6)}
    assert mr == (
        f"| mr | 3.00 / 3.10 / 2.70 | {100 * mean['MR_1']:.1f} / 45.0 / 35.0 | "
        f"{mean['minFDE_6']:.2f} / 0.85 / 0.65 | {100 * mean['MR_6']:.1f} / 3.0 / 1.1 |"
    )


def test_the_diagnostics_give_the_mean_its_noise_over_seeds_and_each_seed(readme: str) -> None:
    text = section(readme, "Diagnostics")
    # the seeds share the scenes: their sampling error does not average out; the spread adds
    se_mean = np.sqrt(np.mean(np.square(SE6)) + np.var(MR6, ddof=1) / 3)
    assert (
        f"- Sampling noise: 2000 scenes and 3 seeds, so their mean MR_6 = "
        f"{100 * np.mean(MR6):.1f}% has a standard error of {100 * se_mean:.1f} points;"
    ) in text
    gap = 100 * (np.mean(MR1) - ORACLE["MR_1"])
    ratio = np.mean(FDE6) / ORACLE["minFDE_6"]

    def goal_se(key: str, se_m: tuple[float, ...], value: np.ndarray, f: float) -> float:
        """Per seed se_m^2 + f^2 se_o^2 - 2 f cov (cov from the paired SE; none: 0), their
        mean plus the variance of the seeds' values / 3."""
        se_o = ORACLE_SE[key]
        cov = [0.0 if key not in p else (a**2 + se_o**2 - p[key] ** 2) / 2
               for a, p in zip(se_m, PAIRED, strict=True)]  # fmt: skip
        per = [a**2 + f**2 * se_o**2 - 2 * f * c for a, c in zip(se_m, cov, strict=True)]
        return float(np.sqrt(np.mean(per) + np.var(value, ddof=1) / 3))

    se1 = goal_se("MR_1", SE1, np.array(MR1), 1.0)
    se6 = goal_se("minFDE_6", SE_FDE, np.array(FDE6), 1.5)
    excess = np.mean(FDE6) - 1.5 * ORACLE["minFDE_6"]  # 1.00 - 0.975 = +0.025 m
    assert abs(gap - 15) < 2 * 100 * se1  # +18.0 points: the seeds' spread leaves it open
    assert abs(excess) < 2 * se6
    k1, k6 = (2 * se1 / (gap / 100 - 0.15)) ** 2, (2 * se6 / excess) ** 2  # scale to decide
    assert (
        f"({gap:+.1f} points, 2 SE {200 * se1:.1f}; goal within 15: within noise of the goal: "
        f"undecided (about {k1:.1f}x the scenes x seeds would decide a margin this size)), "
        f"minFDE_6 {np.mean(FDE6):.2f} m"
    ) in text
    assert (
        f"({ratio:.2f}x; goal within 1.5x: model - 1.5 x oracle = {excess:+.3f} m, 2 SE "
        f"{2 * se6:.3f}, within noise of the goal: undecided (about {k6:.1f}x the scenes x "
        "seeds would decide a margin this size))"
    ) in text
    each = "; ".join(
        f"seed {s}: MR_1 {100 * MR1[s]:.1f}%, MR_6 {100 * MR6[s]:.1f}%, minFDE_6 {FDE6[s]:.2f} m"
        for s in range(3)
    )
    assert f"- Each seed (MR sampler): {each}." in text
    assert f"{100 * np.mean(NEAR_TRUTH):.1f}% of its mass within 2 m of the true endpoint" in text


def test_the_calibration_section_reads_the_tables_heatmap_models(readme: str) -> None:
    text = section(readme, "Calibrated endpoint probabilities")
    assert text.lstrip().startswith("Mean of 3 models (seeds 0, 1, 2), from `")
    assert "zz-scalar" not in text
    raw, cal = np.mean([p[0] for p in P_FDE]), np.mean([p[1] for p in P_FDE])
    row: Any = next(line for line in text.splitlines() if line.startswith("| mr |"))
    assert row.startswith(f"| mr | 0.700 / 0.800 / 0.900 | {raw:.3f} -> {cal:.3f} |")
    before, after = np.mean([e[0] for e in ECE]), np.mean([e[1] for e in ECE])
    assert f"quantile bins): {before:.3f} -> {after:.3f} (covered mass" in text

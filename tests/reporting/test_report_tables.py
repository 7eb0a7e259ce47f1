"""The report from hand-written run directories: LaTeX tables equal to metrics.json."""

from __future__ import annotations

import json
import os
import re
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import yaml
from report_runs import set_run_data, write_eval_run, write_train_run

from home_lab.reporting.build import build_report
from home_lab.reporting.collect import ReportError, collect_runs, read_run

FAIL_MSG = "ValueError: bottleneck_channels must be >= 1, got 0"


def parse_tabulars(tex: str) -> list[list[tuple[list[str], list[bool]]]]:
    """Every tabular of a .tex file as rows of (cell texts, bold flags), headers included."""
    tables = []
    for body in re.findall(r"\\begin\{tabular\}\{[^}]*\}(.*?)\\end\{tabular\}", tex, re.S):
        rows = []
        for raw in body.split("\\\\"):
            line = raw.replace("\\hline", "").strip()
            if not line:
                continue
            cells = [c.strip() for c in line.split("&")]
            bold = [c.startswith("\\textbf{") for c in cells]
            cells = [re.sub(r"^\\textbf\{(.*)\}$", r"\1", c) for c in cells]
            rows.append((cells, bold))
        tables.append(rows)
    return tables


def val(rng: np.random.Generator) -> dict[str, float]:
    return {
        "minFDE_1": float(rng.uniform(2, 6)),
        "MR_1": float(rng.uniform(0.3, 0.8)),
        "minFDE_6": float(rng.uniform(1, 3)),
        "MR_6": float(rng.uniform(0.05, 0.4)),
        "MR_3": float(rng.uniform(0.1, 0.5)),
        "MR_10": float(rng.uniform(0.0, 0.1)),
    }


@pytest.fixture(scope="module")
def runs(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Any]:
    """Table II sweep (one failed job, two heatmap seeds), Table III model + its evaluation,
    and a modalities sweep."""
    rng = np.random.default_rng(0)
    root = tmp_path_factory.mktemp("runs")
    t2 = root / "multirun" / "table2_output" / "2026-01-01_00-00-00"
    out: dict[str, Any] = {"root": root, "t2": {}}
    out["t2"]["regression"] = [val(rng)]
    write_train_run(t2 / "0", "regression", "table2_output", 0, out["t2"]["regression"][0])
    write_train_run(t2 / "1", "scalar_bottleneck", "table2_output", 0, None, error=FAIL_MSG)
    out["t2"]["heatmap"] = [val(rng), val(rng)]
    write_train_run(t2 / "2", "heatmap", "table2_output", 0, out["t2"]["heatmap"][0])
    write_train_run(t2 / "3", "heatmap", "table2_output", 1, out["t2"]["heatmap"][1])
    # an older run of the same sweep: replaced by the newer folder, not averaged with it
    old = root / "multirun" / "table2_output" / "2025-01-01_00-00-00"
    write_train_run(old / "0", "heatmap", "table2_output", 0, val(rng))
    for sweep_dir, mtime in ((old, 1.0e9), (t2, 2.0e9)):
        (sweep_dir / "multirun.yaml").write_text("hydra: {}\n")
        os.utime(sweep_dir / "multirun.yaml", (mtime, mtime))
    t3 = write_train_run(
        root / "multirun" / "table3_sampling" / "x" / "0", "heatmap", "table3_sampling", 0, val(rng)
    )
    out["eval"] = write_eval_run(root / "runs" / "evaluate" / "e0", t3, "heatmap", 0, rng)
    out["modalities"] = {}
    for j, k in enumerate((1, 3, 6, 10)):
        out["modalities"][k] = val(rng)
        write_train_run(
            root / "multirun" / "modalities" / "m" / str(j),
            "regression",
            "modalities",
            0,
            out["modalities"][k],
            num_modes=k,
        )
    build_report([root / "multirun", root / "runs"], root / "reports", with_qualitative=False)
    return out


def printed(key: str, value: float) -> float:
    """The paper's print format: MR in percent with 1 decimal, distances with 2."""
    return round(100 * value, 1) if key.startswith("MR") else round(value, 2)


def check_rows(
    rows: list[tuple[list[str], list[bool]]],
    labels: list[list[str]],
    keys: list[str],
    expected: list[dict[str, float] | None],
) -> None:
    body = rows[-len(labels) :]
    assert [cells[: len(lab)] for (cells, _), lab in zip(body, labels, strict=True)] == labels
    columns = np.array([[printed(k, e[k]) if e else np.inf for k in keys] for e in expected])
    best = columns.min(axis=0)
    for r, ((cells, bold), lab) in enumerate(zip(body, labels, strict=True)):
        values = cells[len(lab) :]
        for c, key in enumerate(keys):
            if expected[r] is None:
                assert values[c] == "--" and not bold[len(lab) + c]
            else:
                assert float(values[c]) == pytest.approx(columns[r, c], abs=1e-9), (lab, key)
                assert bold[len(lab) + c] == (columns[r, c] == best[c]), (lab, key)


def test_table2_rows_numbers_bold_and_missing_cell(runs: dict[str, Any]) -> None:
    tex = (runs["root"] / "reports" / "table2_output.tex").read_text()
    ours, paper = parse_tabulars(tex)
    keys = ["minFDE_1", "MR_1", "minFDE_6", "MR_6"]
    heat = {k: float(np.mean([v[k] for v in runs["t2"]["heatmap"]])) for k in keys}
    labels = [["Scalar", "Regression"], ["Scalar", "Heatmap"], ["Image", "Heatmap"]]
    check_rows(ours, labels, keys, [runs["t2"]["regression"][0], None, heat])
    assert ours[0][0][:2] == ["Bottleneck", "Output"]
    # the failed job (no metrics.json: its kind from the config's head class) is named with
    # its reason under its own row only; the paper's values are in the second table
    failed = f"{runs['root'] / 'multirun/table2_output/2026-01-01_00-00-00/1'}: failed: {FAIL_MSG}"
    assert [line.split(": ", 1)[0] for line in tex.splitlines() if failed in line] == [
        "% Scalar Heatmap"
    ]
    assert "maybe" not in tex
    assert [c[2:] for c, _ in paper[-3:]] == [
        ["3.81", "61.7", "1.26", "13.0"],
        ["3.07", "51.9", "1.30", "8.0"],
        ["3.02", "50.7", "1.28", "6.8"],
    ]
    assert "% Generated by `python -m home_lab.report` (code " in tex
    assert "seed=1" in tex and "sweep=table2_output" in tex
    # every table names its metric rules: the paper's tables the Argoverse 1 ones
    caption = "Ablation study on output representation (validation set); Argoverse 1 metric rules"
    assert rf"\caption{{{caption}}}" in tex
    assert "% Metric rules: Argoverse 1 metric rules (`argoverse1`). 30 future steps" in tex
    assert "data=synth rules=argoverse1" in tex


def test_the_av2_table_reads_no_argoverse1_run(runs: dict[str, Any]) -> None:
    """The synthetic AV1 runs are not on Argoverse 2 data: the AV2 table has no run, its
    published rows stay, constant velocity (none found) has no row."""
    tex = (runs["root"] / "reports" / "table_av2.tex").read_text()
    ours, published = parse_tabulars(tex)
    heads = ["Ours-HOME (MR)", "Ours-HOME (FDE L=4)", "Ours regression"]
    assert [cells for cells, _ in ours[2:]] == [[h, "--", *["--"] * 7] for h in heads]
    assert [cells[0] for cells, _ in published[2:]] == ["QCNet", "DenseTNT"]
    assert "Argoverse 2 metric rules}" in tex and "Our rows: no run found." in tex


def test_table3_and_table1_from_the_evaluation(runs: dict[str, Any]) -> None:
    reports = runs["root"] / "reports"
    samplers = runs["eval"]["samplers"]
    ours, paper = parse_tabulars((reports / "table3_sampling.tex").read_text())
    keys = ["minFDE_1", "MR_1", "minFDE_6", "MR_6"]
    labels = [["Pixel ranking with NMS"], ["KMeans"], ["Ours (MR)"], ["Ours (FDE L=6)"]]
    check_rows(ours, labels, keys, [samplers[s] for s in ("nms", "kmeans", "mr", "fde_L6")])
    assert paper[-1][0][1:] == ["3.01", "50.5", "1.16", "7.4"]
    assert paper[-1][1][1:] == [True, True, True, False]  # the paper's bold: best per column
    ours, _ = parse_tabulars((reports / "table1.tex").read_text())
    keys = [
        "minADE_1",
        "minFDE_1",
        "MR_1",
        "minADE_6",
        "minFDE_6",
        "p_minADE_6",
        "p_minFDE_6",
        "MR_6",
    ]
    labels = [["Ours-HOME (FDE L=4)"], ["Ours-HOME (MR)"]]
    check_rows(ours, labels, keys, [samplers["fde_L4"], samplers["mr"]])
    assert "git abc1234" in (reports / "table1.tex").read_text()


def test_readme_figures_and_expectations(runs: dict[str, Any]) -> None:
    reports = runs["root"] / "reports"
    text = (reports / "README.md").read_text()
    for name in ("fig_tradeoff.png", "fig_modalities.png", "fig_calibration.png"):
        assert (reports / name).stat().st_size > 1000
        assert f"]({name})" in text
    assert "fig_training" not in text or (reports / "fig_training.png").exists()
    assert FAIL_MSG in text  # the failed job, with its reason
    assert text.count("Metric rules: Argoverse 1 metric rules (`argoverse1`).") == 3
    assert "## HOME-lab in the Argoverse 2 leaderboard layout" in text
    assert "Scored on: the val split (the checkpoint chosen on val) of " in text  # best.ckpt
    s = runs["eval"]["samplers"]
    fde = [s[f"fde_L{i}"]["minFDE_6"] for i in range(8)]
    lower = sum(b < a for a, b in zip(fde[:-1], fde[1:], strict=True))
    assert f"step by step {lower}/7 lower minFDE_6" in text
    # decided only beyond two (paired) standard errors, as a numpy reference decides it
    others = ("nms", "kmeans", "fde_L6")
    margins = [s[k]["MR_6"] - s["mr"]["MR_6"] for k in others]
    two_se = [2 * s[k]["se_vs_mr"]["MR_6"] for k in others]
    if all(m > t for m, t in zip(margins, two_se, strict=True)):
        verdict = "holds"
    elif any(m < -t for m, t in zip(margins, two_se, strict=True)):
        verdict = "does not hold"
    else:
        verdict = "undecided at this scale"
    claim = next(line for line in text.splitlines() if "lowest MR_6 of the four" in line)
    assert f"**{verdict}" in claim
    for m, t in zip(margins, two_se, strict=True):
        assert f"margin {100 * m:+.1f} points, 2 SE = {100 * t:.1f}" in claim
    if verdict == "undecided at this scale":  # 40 scenes: the report names the deciding scale
        assert "`make reproduce SCALE=medium` is the scale that decides it" in claim
    oracle_mr6 = runs["eval"]["oracle"]["mr"]["MR_6"]
    assert f"{100 * oracle_mr6:.1f}" in text.split("against the oracle")[1]


def test_collect_links_evaluations_and_reads_failures(runs: dict[str, Any]) -> None:
    records = collect_runs([runs["root"] / "multirun", runs["root"] / "runs"])
    failed = [r for r in records if r.status == "failed"]
    # no metrics.json: the kind is the config's head class's
    assert [(r.model, r.error) for r in failed] == [("scalar_bottleneck", FAIL_MSG)]
    t3 = [r for r in records if r.sweep == "table3_sampling" and r.kind == "train"]
    assert len(t3) == 1 and len(t3[0].evaluations) == 1
    modes = sorted(r.num_modes or 0 for r in records if r.sweep == "modalities")
    assert modes == [1, 3, 6, 10]


def test_model_kind_is_read_from_metrics_json_then_the_config(tmp_path: Path) -> None:
    """metrics.json's ``"model"`` wins; without it, the ``kind`` of the config's network class
    (of its head's for HomeModel); a config with neither importable is unknown."""
    run = write_train_run(tmp_path / "a", "regression", "modalities", 0, {"MR_6": 0.1}, 3)
    rec = read_run(run)
    assert (rec.model, rec.num_modes) == ("regression", 3)  # K from the config
    metrics = json.loads((run / "metrics.json").read_text())
    metrics["model"] = "completion"
    (run / "metrics.json").write_text(json.dumps(metrics))
    assert read_run(run).model == "completion"
    del metrics["model"]
    (run / "metrics.json").write_text(json.dumps(metrics))
    assert (read_run(run).model, read_run(run).num_modes) == ("regression", 3)  # the head's
    cfg = yaml.safe_load((run / "config.yaml").read_text())
    for target, kind in [
        ("home_lab.models.baseline.ConstantVelocityForecaster", "constant_velocity"),
        ("home_lab.models.completion.TrajectoryCompletion", "completion"),
        ("home_lab.models.no_such_module.Net", "unknown"),
    ]:
        cfg["model"]["net"] = {"_target_": target}
        (run / "config.yaml").write_text(yaml.safe_dump(cfg))
        assert read_run(run).model == kind, target


def test_bad_inputs_name_the_file_and_field(tmp_path: Path) -> None:
    run = tmp_path / "bad"
    run.mkdir()
    (run / "metrics.json").write_text("{not json")
    with pytest.raises(ReportError, match=str(run / "metrics.json")):
        collect_runs([tmp_path])
    (run / "metrics.json").write_text("[1, 2]")
    with pytest.raises(ReportError, match="metrics.json: expected a JSON object"):
        collect_runs([tmp_path])


@pytest.mark.parametrize(
    ("margins", "ses", "verdict"),
    [
        ([0.05, 0.04], [0.01, 0.015], "**holds** beyond noise"),
        ([0.05, -0.04], [0.01, 0.015], "**does not hold** beyond noise"),
        ([0.05, 0.01], [0.01, 0.015], "**undecided at this scale**"),
        ([0.05, 0.04], [0.01, None], "**undecided at this scale**"),
    ],
    ids=["all-beyond", "one-against", "one-within", "se-unknown"],
)
def test_claims_are_decided_beyond_two_standard_errors(
    margins: list[float], ses: list[float | None], verdict: str
) -> None:
    from home_lab.reporting.claims import Comparison, decide

    pairs = enumerate(zip(margins, ses, strict=True))
    text = decide([Comparison(f"c{i}", m, s) for i, (m, s) in pairs], 200)
    assert text.startswith(verdict)
    if "undecided" in verdict:
        assert "200 scenes" in text and "SCALE=medium" in text


def test_an_undecided_claim_at_medium_scale_says_what_scale_decides_it() -> None:
    """The comparison that needs the most data names the factor: (2 x 0.005 / 0.009)^2 = 1.23."""
    from home_lab.reporting.claims import Comparison, decide

    comps = [Comparison("vs NMS", 0.030, 0.005), Comparison("vs KMeans", 0.009, 0.005),
             Comparison("vs FDE", 0.011, 0.003)]  # fmt: skip
    text = decide(comps, 2000)
    assert text.startswith("**undecided at this scale** (2000 scenes, within noise")
    assert text.endswith(
        "; vs KMeans: about 1.2x the scenes x seeds would decide a margin this size)"
    )
    assert "SCALE=medium" not in text  # medium is the scale already
    nil = decide([Comparison("vs KMeans", 0.0004, 0.005)], 2000)
    assert "vs KMeans: over 100x the scenes x seeds to decide a margin this small" in nil


@pytest.mark.parametrize(
    ("preset", "expected"),
    [
        ("demo", "preset=demo: raster 112 px at 1.0 m/px, width 0.25, target sigma 2.0 m, "
                 "sampling at 0.25 m/px, world 800/200/200, 3 epochs, "
                 "MultiStepLR per epoch (x0.5 at 2)"),
        ("paper", "preset=paper: raster 224 px at 0.5 m/px, width 1.0, target sigma 2.0 m, "
                  "sampling at 0.25 m/px, world 200000/39472/2000, 16 epochs, "
                  "MultiStepLR per epoch (x0.5 at 3/6/9/13)"),
        ("medium", "preset=medium: raster 112 px at 1.0 m/px, width 0.25, target sigma 2.0 m, "
                   "sampling at 0.25 m/px, world 32000/2000/2000, 8 epochs, OneCycleLR per step"),
    ],
    ids=["demo", "paper", "medium"],
)  # fmt: skip
def test_the_report_says_what_a_preset_changes(
    preset: str, expected: str, compose_config: Any
) -> None:
    """From the real composed config: the same metres (sigma, sampling) on both grids."""
    from home_lab.reporting.collect import describe_scale

    assert describe_scale(compose_config([f"preset={preset}"])) == expected


def test_a_run_with_part_of_a_scale_adds_no_line_of_its_own(compose_config: Any) -> None:
    """The regression run of a preset has no target sigma: the report lists the preset once,
    with the heatmap run's sigma; another preset keeps its own line."""
    from types import SimpleNamespace

    from home_lab.reporting.collect import describe_scale
    from home_lab.reporting.readme import scale_lines

    def run(*overrides: str) -> Any:
        return SimpleNamespace(kind="train", scale=describe_scale(compose_config(list(overrides))))

    heatmap, regression = run("preset=demo"), run("preset=demo", "head=regression")
    assert "target sigma" not in regression.scale and "target sigma" in heatmap.scale
    lines = scale_lines([regression, heatmap, run("preset=paper")])
    assert [x for x in lines if x.startswith("- ")] == [
        f"- {heatmap.scale}",
        f"- {describe_scale(compose_config(['preset=paper']))}",
    ]
    assert not any("different settings" in x for x in lines)


def test_runs_of_one_preset_with_different_schedules_are_flagged(compose_config: Any) -> None:
    """Seeds of the medium preset trained before and after its schedule changed: two lines for
    preset=medium and a warning naming it."""
    from types import SimpleNamespace

    from home_lab.reporting.collect import describe_scale
    from home_lab.reporting.readme import scale_lines

    def run(*overrides: str) -> Any:
        return SimpleNamespace(kind="train", scale=describe_scale(compose_config(list(overrides))))

    lines = scale_lines([run("preset=medium"), run("preset=medium", "schedule=step")])
    medium = [x for x in lines if x.startswith("- preset=medium")]
    assert len(medium) == 2 and any("MultiStepLR per epoch (x0.5 at 4/6)" in x for x in medium)
    assert [x for x in lines if "different settings" in x] == [
        next(x for x in lines if x.startswith("**Runs of preset=medium were trained"))
    ]


def test_another_models_epochs_are_not_flagged(compose_config: Any) -> None:
    """An 8-epoch heatmap run beside a completion model trained at 4 epochs: both lines are
    listed, but no warning (no table cell mixes them); two heatmap seeds at 4 and 8 epochs
    are flagged."""
    from types import SimpleNamespace

    from home_lab.reporting.collect import describe_scale
    from home_lab.reporting.readme import scale_lines

    def run(model: str, *overrides: str) -> Any:
        cfg = compose_config(["preset=medium", *overrides])
        return SimpleNamespace(kind="train", model=model, scale=describe_scale(cfg))

    longer = run("heatmap")
    completion = run("completion", "experiment=completion", "preset.max_epochs=4")
    lines = scale_lines([longer, completion])
    assert "8 epochs" in longer.scale and "4 epochs" in completion.scale
    assert sorted(x for x in lines if x.startswith("- ")) == sorted(
        f"- {r.scale}" for r in (longer, completion))  # fmt: skip
    assert not any("different settings" in x for x in lines)
    flagged = scale_lines([longer, completion, run("heatmap", "preset.max_epochs=4")])
    warning = next(x for x in flagged if x.startswith("**Runs of preset=medium were trained"))
    # the model whose runs differ and what differs: not the completion model's epochs
    assert "(heatmap: 4 epochs (1 run) against 8 epochs (1 run)):" in warning
    assert "completion" not in warning
    cv = [run("constant_velocity", "model=constant_velocity", f"preset.max_epochs={n}")
          for n in (4, 8)]  # fmt: skip
    assert not any("different settings" in x for x in scale_lines([longer, *cv]))
    # nor listed beside a model that learns (a 4-epoch baseline beside 8-epoch models)
    assert [x for x in scale_lines([longer, *cv]) if x.startswith("- ")] == [f"- {longer.scale}"]
    assert f"- {cv[0].scale}" in scale_lines(cv[:1])  # unless it is all there is


def test_our_caption_names_the_split_our_cells_were_scored_on(tmp_path: Path) -> None:
    """The synthetic protocol scores test (after a val evaluation that fitted the
    calibration): our caption says "test split", the paper's table keeps its validation set;
    a table with no run names no split."""
    rng = np.random.default_rng(3)
    t3 = write_train_run(tmp_path / "multirun/sampling/x/0", "heatmap", "sampling", 0, val(rng))
    write_eval_run(tmp_path / "runs/calibrate/e0", t3, "heatmap", 0, rng)  # split val
    write_eval_run(tmp_path / "runs/evaluate/e0", t3, "heatmap", 0, rng)
    set_run_data(tmp_path / "runs/evaluate/e0", "synth", split="test")
    build_report([tmp_path / "multirun", tmp_path / "runs"], tmp_path / "out", False)
    t3_tex = (tmp_path / "out" / "table3_sampling.tex").read_text()
    captions = re.findall(r"\\caption\{([^}]*)\}", t3_tex)
    assert captions == [
        "Ablation study on trajectory sampling (test split); Argoverse 1 metric rules",
        "Ablation study on trajectory sampling: the paper's values (Argoverse 1 validation set, "
        "one image-heatmap model)",
    ]
    av2_tex = (tmp_path / "out" / "table_av2.tex").read_text()  # no run on AV2 data
    assert r"\caption{HOME-lab in the Argoverse 2 leaderboard layout; Argoverse 2" in av2_tex
    readme = (tmp_path / "out" / "README.md").read_text()
    assert "## Ablation study on trajectory sampling\n" in readme

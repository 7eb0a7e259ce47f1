"""The Argoverse 2 table from hand-written runs of the ``av2`` sweep: its rows, data column and
metric rules, a run under other rules refused, the published rows with their sources."""

from __future__ import annotations

from pathlib import Path
from types import SimpleNamespace
from typing import Any

import numpy as np
import pytest
from omegaconf import OmegaConf
from report_runs import set_run_data, write_eval_run, write_train_run
from test_report_tables import check_rows, parse_tabulars

from home_lab.reporting import paper_values as pv
from home_lab.reporting.build import build_report
from home_lab.reporting.collect import collect_runs
from home_lab.reporting.tables import TABLE1, TABLE_AV2, build_table, render_tex

KEYS = ["minADE_1", "minFDE_1", "MR_1", "minADE_6", "minFDE_6", "MR_6", "brier_minFDE_6"]
SYNTH_AV2 = "synthetic world (AV2 layout)"


def av2_val(rng: np.random.Generator) -> dict[str, float]:
    """A training run's val metrics with every Argoverse 2 column."""
    out = {k: float(rng.uniform(0.5, 5.0)) for k in KEYS if not k.startswith("MR")}
    out["MR_1"], out["MR_6"] = float(rng.uniform(0.3, 0.7)), float(rng.uniform(0.02, 0.3))
    return out


def mean(rows: list[dict[str, Any]]) -> dict[str, float]:
    return {k: float(np.mean([r[k] for r in rows])) for k in KEYS}


@pytest.fixture(scope="module")
def av2(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Any]:
    """The av2 sweep on the synthetic AV2 world: three heatmap seeds (the third evaluated under
    the Argoverse 1 rules), a regression run, a constant-velocity run; the report built."""
    rng = np.random.default_rng(7)
    root = tmp_path_factory.mktemp("av2")
    sweep = root / "multirun" / "av2" / "2026-02-01_00-00-00"
    out: dict[str, Any] = {"root": root, "evals": [], "refused": None}
    for seed in range(3):
        train = write_train_run(sweep / str(seed), "heatmap", "av2", seed, av2_val(rng))
        set_run_data(train, "synth_av2")
        ev_dir = root / "runs" / "evaluate" / f"av2_e{seed}"
        ev = write_eval_run(ev_dir, train, "heatmap", seed, rng, labels=("mr", "fde_L4"))
        rules = "argoverse2" if seed < 2 else "argoverse1"
        set_run_data(ev_dir, "synth_av2", rules=rules, split="test")
        if seed < 2:
            out["evals"].append(ev)
        else:
            out["refused"] = ev_dir
    out["regression"] = av2_val(rng)
    run = write_train_run(sweep / "3", "regression", "av2", 0, out["regression"])
    set_run_data(run, "synth_av2")
    out["cv"] = av2_val(rng)
    run = write_train_run(sweep / "4", "regression", "av2", 0, out["cv"])
    set_run_data(run, "synth_av2", model="constant_velocity")
    build_report([root / "multirun", root / "runs"], root / "reports", with_qualitative=False)
    return out


def test_the_av2_table_rows_data_and_values(av2: dict[str, Any]) -> None:
    tex = (av2["root"] / "reports" / "table_av2.tex").read_text()
    ours, published = parse_tabulars(tex)
    assert ours[1][0][:2] == ["", "Data"] and ours[1][0][2:] == [
        "minADE", "minFDE", "MR", "minADE", "minFDE", "MR", "brier-minFDE",
    ]  # fmt: skip
    split = f"{SYNTH_AV2}, test"  # the evaluations' split; training val metrics say val
    labels = [
        ["Ours-HOME (MR)", split],
        ["Ours-HOME (FDE L=4)", split],
        ["Ours regression", f"{SYNTH_AV2}, val"],
        ["Constant velocity", f"{SYNTH_AV2}, val"],
    ]
    # the two evaluations under the Argoverse 2 rules are averaged; the third is refused
    expected = [
        mean([e["samplers"]["mr"] for e in av2["evals"]]),
        mean([e["samplers"]["fde_L4"] for e in av2["evals"]]),
        av2["regression"],
        av2["cv"],
    ]
    check_rows(ours, labels, KEYS, expected)
    caption = "HOME-lab in the Argoverse 2 leaderboard layout (test and val splits)"  # its rows'
    assert rf"\caption{{{caption}; Argoverse 2 metric rules}}" in tex
    assert "% Metric rules: Argoverse 2 metric rules (`argoverse2`). 60 future steps" in tex
    assert "data=synth_av2 rules=argoverse2" in tex
    assert "(git abc1234, rules argoverse2)" in tex


def test_a_run_under_other_rules_is_refused(av2: dict[str, Any]) -> None:
    tex = (av2["root"] / "reports" / "table_av2.tex").read_text()
    refused = str(av2["refused"])
    note = next(line for line in tex.splitlines() if line.startswith("% Ours-HOME (MR): refused"))
    assert note == (
        f"% Ours-HOME (MR): refused {refused}: its metrics.json says rules = argoverse1; "
        "this table uses the Argoverse 2 metric rules"
    )
    assert f"evaluations={refused} (git abc1234, rules argoverse1)" not in tex  # not a row's
    # the Argoverse 1 tables find only the av2 sweep's heatmap runs (no sweep of theirs has
    # any) and refuse them all: their data is scored under the Argoverse 2 rules
    t1 = (av2["root"] / "reports" / "table1.tex").read_text()
    assert r"\caption{HOME in the Argoverse leaderboard layout; Argoverse 1 metric rules}" in t1
    ours, _ = parse_tabulars(t1)
    assert all(cells[1:] == ["--"] * 8 for cells, _ in ours[-2:])
    for ev in ("av2_e0", "av2_e1"):
        assert (
            f"% Ours-HOME (MR): refused {av2['root'] / 'runs' / 'evaluate' / ev}: its "
            "metrics.json says rules = argoverse2; its data synth_av2 is scored under the "
            "Argoverse 2 metric rules; this table uses the Argoverse 1 metric rules"
        ) in t1
    assert (
        f"% Ours-HOME (MR): refused {refused}: its data synth_av2 is scored under the "
        "Argoverse 2 metric rules; this table uses the Argoverse 1 metric rules"
    ) in t1


def test_the_published_rows_and_their_sources(av2: dict[str, Any]) -> None:
    tex = (av2["root"] / "reports" / "table_av2.tex").read_text()
    _, published = parse_tabulars(tex)
    assert [cells for cells, _ in published[-2:]] == [
        ["QCNet", "real Argoverse 2, val", "1.69", "4.32", "58.0", "0.72", "1.25", "16.0", "1.87"],
        ["DenseTNT", "real Argoverse 2, val", "--", "--", "--", "1.00", "1.71", "21.6", "2.38"],
    ]
    assert published[-2][1][2:] == [True] * 7  # bold among the published rows only
    for name in ("QCNet", "DenseTNT"):
        assert f"% published row '{name}' (real Argoverse 2, val): {pv.AV2_SOURCES[name]}" in tex
    assert "https://github.com/ZikangZhou/QCNet" in pv.AV2_SOURCES["QCNet"]
    assert "https://github.com/Tsinghua-MARS-Lab/DenseTNT" in pv.AV2_SOURCES["DenseTNT"]
    assert "published values, real Argoverse 2 validation set (Argoverse 2 metric rules)" in tex
    assert "not comparable with the published ones on real data" in tex
    assert "the paper's values" not in tex  # the HOME paper has no AV2 numbers


def test_the_readme_lists_the_av2_table(av2: dict[str, Any]) -> None:
    text = (av2["root"] / "reports" / "README.md").read_text()
    section = text.split("## HOME-lab in the Argoverse 2 leaderboard layout", 1)[1]
    section = section.split("\n## ", 1)[0]
    assert "LaTeX: [`table_av2.tex`](table_av2.tex)" in section
    assert "| row | data | minADE_1 |" in section
    assert f"| Ours-HOME (MR) | {SYNTH_AV2}, test |" in section
    assert "| QCNet (published) | real Argoverse 2, val | 1.69 | 4.32 | 58.0 |" in section
    assert "Metric rules: Argoverse 2 metric rules (`argoverse2`)." in section
    assert f"- DenseTNT: {pv.AV2_SOURCES['DenseTNT']}" in section
    assert "Metric rules: Argoverse 1 metric rules (`argoverse1`)." in text  # the paper's tables


def test_constant_velocity_only_when_present(av2: dict[str, Any]) -> None:
    records = collect_runs([av2["root"] / "multirun", av2["root"] / "runs"])
    without = [r for r in records if r.model != "constant_velocity"]
    result = build_table(without, TABLE_AV2)
    assert [r.heads for r in result.rows] == [
        ("Ours-HOME (MR)",), ("Ours-HOME (FDE L=4)",), ("Ours regression",),
    ]  # fmt: skip
    ours, _ = parse_tabulars(render_tex(result, "abc"))
    assert len(ours) == 2 + 3


def test_one_data_set_per_row(tmp_path: Path) -> None:
    """Real Argoverse 2 runs are preferred to the synthetic world's; runs on AV1 data are not
    read at all."""
    rng = np.random.default_rng(1)
    real = set_run_data(write_train_run(tmp_path / "a", "heatmap", "av2", 0, av2_val(rng)),
                        "argoverse2")  # fmt: skip
    synth = set_run_data(write_train_run(tmp_path / "b", "heatmap", "av2", 1, av2_val(rng)),
                         "synth_av2")  # fmt: skip
    write_train_run(tmp_path / "c", "heatmap", "av2", 2, av2_val(rng))  # data synth (AV1)
    result = build_table(collect_runs([tmp_path]), TABLE_AV2)
    assert [r.path for r in result.runs[0]] == [real.resolve()]
    assert result.data[0] == "real Argoverse 2, val"
    assert f"Ours-HOME (MR): left out {synth.resolve()} (data synth_av2): one data set per row" \
        in result.notes  # fmt: skip
    assert not any(str(tmp_path / "c") in n for n in result.notes)
    assert "Rows on the synthetic world" not in render_tex(result, "abc")


def test_the_paper_tables_refuse_an_argoverse2_run(tmp_path: Path) -> None:
    rng = np.random.default_rng(2)
    runs = []
    for seed, rules in enumerate(("argoverse1", "argoverse2")):
        train = write_train_run(
            tmp_path / "t1" / str(seed), "heatmap", "table1", seed, av2_val(rng)
        )
        ev = tmp_path / "ev" / str(seed)
        write_eval_run(ev, train, "heatmap", seed, rng, labels=("mr", "fde_L4"))
        set_run_data(ev, "synth", rules=rules)
        runs.append((train, ev))
    result = build_table(collect_runs([tmp_path]), TABLE1)
    assert [[r.path for r in row] for row in result.runs] == [[runs[0][0].resolve()]] * 2
    assert all(r.rules == "argoverse1" for row in result.runs for r in row)
    for heads in ("Ours-HOME (FDE L=4)", "Ours-HOME (MR)"):
        assert any(n.startswith(f"{heads}: refused {runs[1][1].resolve()}") for n in result.notes)


def test_metrics_json_names_the_rules_of_its_data() -> None:
    from home_lab.evaluation.pipeline import metrics_json

    result = SimpleNamespace(
        num_samples=3, num_labelled=3, samplers={}, references={}, calibration=None, nll=None,
        heatmap_mass=None, calibration_fit=None, calibration_after=None,
    )  # fmt: skip
    module = SimpleNamespace(kind="heatmap")
    completion = SimpleNamespace(name="kinematic", pin_endpoint=True)
    for data, rules in (("synth", "argoverse1"), ("argoverse1", "argoverse1"),
                        ("synth_av2", "argoverse2"), ("argoverse2", "argoverse2"),
                        ("other", None)):  # fmt: skip
        cfg = OmegaConf.create(
            {"ckpt_path": "x.ckpt", "data": {"name": data}, "split": "val", "seed": 0,
             "sampler": {"name": "mr"}, "run_dir": "runs/evaluate/x"}
        )  # fmt: skip
        out = metrics_json(cfg, [], module, None, completion, result)  # type: ignore[arg-type]
        assert (out["data"], out["rules"]) == (data, rules)
        assert out["run_dir"] == "runs/evaluate/x"  # where a moved tree's training run is found

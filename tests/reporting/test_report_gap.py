"""The report's split of the model's gap to the oracle into the world's share and the model's."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from home_lab.reporting.readme import gap_lines, goal_se


def test_gap_is_split_at_the_observable_reference() -> None:
    model = {"MR_1": 0.62, "MR_6": 0.12, "minFDE_6": 1.5}
    oracle = {"MR_1": 0.35, "MR_6": 0.01, "minFDE_6": 0.6}
    observable = {"MR_1": 0.50, "MR_6": 0.06, "minFDE_6": 0.9}
    first, second = gap_lines(model, oracle, observable)
    assert "+27.0 points" in first and "2.50x" in first  # 62 - 35; 1.5 / 0.6
    assert "+15.0 are what the present state does not show" in second  # 50 - 35
    assert "+12.0 the model's" in second  # 27 - 15


def test_without_observable_only_the_gap() -> None:
    lines = gap_lines({"MR_1": 0.4, "MR_6": 0.1, "minFDE_6": 1.0},
                      {"MR_1": 0.3, "MR_6": 0.0, "minFDE_6": 0.8}, {})  # fmt: skip
    assert len(lines) == 1 and "+10.0 points" in lines[0] and "1.25x" in lines[0]
    assert gap_lines({"MR_1": 0.4}, {"MR_1": 0.3}, {}) == []  # incomplete: nothing claimed


def test_goal_verdicts_against_two_standard_errors() -> None:
    """A goal is met (or missed) only beyond two SE of ``model - factor * oracle``."""
    model = {"MR_1": 0.52, "MR_6": 0.03, "minFDE_6": 1.00}
    oracle = {"MR_1": 0.35, "MR_6": 0.01, "minFDE_6": 0.60}
    met = gap_lines(model, {**oracle, "minFDE_6": 0.80}, {}, {"MR_1": 0.005, "minFDE_6": 0.01})
    assert "(+17.0 points, 2 SE 1.0; goal within 15: missed beyond noise)" in met[0]
    assert "model - 1.5 x oracle = -0.200 m, 2 SE 0.020, met beyond noise" in met[0]
    close = gap_lines(model, oracle, {}, {"MR_1": 0.02, "minFDE_6": None})
    assert "2 SE 4.0; goal within 15: within noise of the goal: undecided" in close[0]
    assert "(1.67x; goal within 1.5x)," in close[0]  # no SE: no verdict


def test_goal_se_pairs_the_model_with_the_oracle_on_the_same_scenes() -> None:
    """Against per-scene values written out in numpy: the paired SE of m - 1.5 o."""
    rng = np.random.default_rng(0)
    hard = rng.gamma(2.0, 0.4, 500)  # a hard scene is hard for both
    m, o = hard + rng.gamma(2.0, 0.1, 500), 0.6 * hard + rng.gamma(1.0, 0.05, 500)

    def se(v: np.ndarray) -> float:
        return float(v.std(ddof=1) / np.sqrt(len(v)))

    model = {"minFDE_6": float(m.mean()), "se": {"minFDE_6": se(m)}}
    oracle = {"minFDE_6": float(o.mean()), "se": {"minFDE_6": se(o)}}
    paired = {**oracle, "se_vs_model": {"minFDE_6": se(m - o)}}
    got = goal_se([(model, paired)], "minFDE_6", 1.5)
    assert got == pytest.approx(se(m - 1.5 * o), rel=1e-9)
    unpaired = goal_se([(model, oracle)], "minFDE_6", 1.5)
    assert unpaired == pytest.approx(np.hypot(se(m), 1.5 * se(o)))
    assert got < unpaired  # the shared scenes' error cancels
    # two seeds: their mean's SE adds the spread of their values
    model2 = {**model, "minFDE_6": float(m.mean()) + 0.1}
    two = goal_se([(model, paired), (model2, paired)], "minFDE_6", 1.5)
    assert two == pytest.approx(np.sqrt(se(m - 1.5 * o) ** 2 + 0.1**2 / 2 / 2))
    assert goal_se([({"minFDE_6": 1.0}, paired)], "minFDE_6", 1.5) is None


@pytest.mark.parametrize(
    ("margin", "se", "words"),
    [(0.033, 0.021, "about 1.6x the scenes x seeds"), (0.001, 0.02, "over 100x"),
     (0.0, 0.02, "over 100x")],
)  # fmt: skip
def test_an_undecided_goal_says_what_scale_decides_it(margin: float, se: float, words: str) -> None:
    """(2 SE / margin)^2 more scenes x seeds bring 2 SE to the margin: 2 x 0.021 / 0.033 -> 1.62."""
    model = {"MR_1": 0.50, "MR_6": 0.03, "minFDE_6": 1.5 * 0.65 + margin}
    oracle = {"MR_1": 0.35, "MR_6": 0.01, "minFDE_6": 0.65}
    (line,) = gap_lines(model, oracle, {}, {"minFDE_6": se})
    assert f"within noise of the goal: undecided ({words}" in line


def test_constant_velocity_is_one_row_per_distinct_result(tmp_path: Path) -> None:
    """Every piece of a reproduction trains constant velocity on the same world: equal numbers
    make one row naming each run, other numbers (another world) a row of their own."""
    from report_runs import write_eval_run, write_train_run

    from home_lab.reporting.collect import collect_runs
    from home_lab.reporting.readme import oracle_section

    rng = np.random.default_rng(0)
    heat = write_train_run(tmp_path / "h0", "heatmap", "table2_output", 0, {"MR_6": 0.1})
    write_eval_run(tmp_path / "eval", heat, "heatmap", 0, rng)
    same = {"MR_1": 0.859, "minFDE_1": 5.85, "MR_6": 0.859, "minFDE_6": 5.85}
    for name, val in (("a", same), ("b", same), ("c", {**same, "MR_1": 0.5})):
        run = write_train_run(tmp_path / name / "constant_velocity", "heatmap", None, 0, val)
        metrics = json.loads((run / "metrics.json").read_text())
        (run / "metrics.json").write_text(json.dumps({**metrics, "model": "constant_velocity"}))
    rows = [r for r in oracle_section(collect_runs([tmp_path])) if "constant velocity" in r]
    a, b, c = (f"`{tmp_path / n / 'constant_velocity'}`" for n in "abc")
    assert len(rows) == 2
    assert rows[0].startswith(f"| constant velocity ({a}, {b}; val) |")
    assert rows[1].startswith(f"| constant velocity ({c}; val) |")

"""The report's split of the model's gap to the oracle into the world's share and the model's."""

from __future__ import annotations

from home_lab.reporting.readme import gap_lines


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

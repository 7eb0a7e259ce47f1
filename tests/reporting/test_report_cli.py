"""``python -m home_lab.report``: Hydra options, ``--help``, bad values named by their key."""

from __future__ import annotations

from pathlib import Path

import pytest
from report_runs import run_entry_point, write_train_run

from home_lab.report import main


@pytest.fixture
def workdir(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> Path:
    monkeypatch.chdir(tmp_path)
    monkeypatch.delenv("HYDRA_FULL_ERROR", raising=False)
    return tmp_path


def test_help_lists_every_option(workdir: Path, capsys: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(SystemExit) as exit_info:
        run_entry_point(main, "home_lab.report", ["--help"])
    assert exit_info.value.code in (0, None)
    text = capsys.readouterr().out
    for option in ("runs=", "out=", "qualitative=", "scenes=", "qualitative_scene="):
        assert option in text, option
    assert list(workdir.iterdir()) == []


def test_options_reach_the_report(workdir: Path) -> None:
    """One run folder without brackets, one scene index, the command in the README."""
    val = {"minFDE_1": 3.0, "MR_1": 0.5, "minFDE_6": 1.2, "MR_6": 0.1}
    write_train_run(workdir / "mine" / "0", "heatmap", "table2_output", 0, val)
    args = ["runs=mine", "out=rep", "scenes=1", "qualitative=false"]
    run_entry_point(main, "home_lab.report", args)
    readme = (workdir / "rep" / "README.md").read_text()
    assert "python -m home_lab.report runs=mine out=rep scenes=1 qualitative=false" in readme
    assert "qualitative" not in {p.stem.removeprefix("fig_") for p in (workdir / "rep").iterdir()}
    assert sorted(p.name for p in workdir.iterdir()) == ["mine", "rep"]  # no Hydra folders


@pytest.mark.parametrize(
    ("arg", "expected"),
    [
        ("qualitative=maybe", "full_key: qualitative"),
        ("scenes=[a]", "full_key: scenes"),
        ("outdir=x", "Key 'outdir' is not in struct"),
        ("+outdir=x", "Key 'outdir' not in 'ReportOptions'"),
        ("qualitative_scene=nope", "qualitative_scene must be an Argoverse 2 scenario folder"),
    ],
    ids=["qualitative", "scenes", "unknown", "unknown-added", "qualitative_scene"],
)
def test_bad_values_name_the_key(
    arg: str, expected: str, workdir: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    with pytest.raises(SystemExit) as exit_info:
        run_entry_point(main, "home_lab.report", [arg, "out=never"])
    assert exit_info.value.code == 1
    assert expected in capsys.readouterr().err
    assert not (workdir / "never").exists()

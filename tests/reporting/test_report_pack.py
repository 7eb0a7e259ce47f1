"""A packed report (``python -m home_lab.report ... pack=true``) rebuilds the same tables from
its ``runs/`` folder anywhere, a reproduction's pieces add up seed by seed, and a packed run
is never replaced."""

from __future__ import annotations

import json
import os
import shutil
from pathlib import Path

import numpy as np
import pytest
from report_runs import run_entry_point, write_eval_run, write_train_run

from home_lab.report import main as report_main
from home_lab.reporting.build import build_report
from home_lab.reporting.collect import collect_runs
from home_lab.reporting.pack import RUN_FILES

VAL = {"minFDE_1": 3.0, "MR_1": 0.5, "minFDE_6": 1.2, "MR_6": 0.1}


def piece(work: Path, seeds: tuple[int, ...], started: str, mr6: float, rng_seed: int) -> Path:
    """A reproduction's work folder: a table2_output sweep of ``seeds`` (heatmap and
    regression jobs, their start time ``started``), a checkpoint file, one evaluation."""
    rng = np.random.default_rng(rng_seed)
    sweep = work / "table2_output"
    job = 0
    for seed in seeds:
        for head in ("heatmap", "regression"):
            run = write_train_run(sweep / str(job), head, "table2_output", seed,
                                  {**VAL, "MR_6": mr6 + 0.01 * seed})  # fmt: skip
            status = json.loads((run / "job_status.json").read_text())
            (run / "job_status.json").write_text(json.dumps({**status, "started": started}))
            (run / "checkpoints").mkdir()
            (run / "checkpoints" / "best.ckpt").write_bytes(b"weights")
            (run / "logs").mkdir()
            (run / "logs" / "metrics.csv").write_text("epoch,step,val/MR_6\n0,9,0.2\n")
            if head == "heatmap":
                write_eval_run(work / "evaluate" / f"table2_output-{job}", run, head, seed, rng)
            job += 1
    (sweep / "multirun.yaml").write_text("hydra: {}\n")
    return work


def report(runs: list[Path], out: Path, pack: bool) -> None:
    args = [f"runs=[{','.join(map(str, runs))}]", f"out={out}", "qualitative=false"]
    run_entry_point(report_main, "home_lab.report", [*args, f"pack={str(pack).lower()}"])


def report_files(out: Path) -> dict[str, bytes]:
    """The report's files (its README, tables and figures) by name."""
    return {f.name: f.read_bytes() for f in out.iterdir() if f.is_file()}


def test_a_packed_report_rebuilds_the_same_tables_from_a_copy(tmp_path: Path) -> None:
    work = piece(tmp_path / "multirun" / "medium-seed0", (0,), "2026-12-18 05:00:00 UTC", 0.1, 0)
    report([work], tmp_path / "reports", pack=True)
    packed = tmp_path / "reports" / "runs"
    # only what the report reads: no checkpoints
    files = sorted(str(p.relative_to(packed)) for p in packed.rglob("*") if p.is_file())
    assert not [f for f in files if f.endswith(".ckpt")]
    assert "medium-seed0/table2_output/multirun.yaml" in files
    assert {f.split("/", 3)[-1] for f in files if "/table2_output/0/" in f} == {
        n for n in RUN_FILES if (work / "table2_output" / "0" / n).is_file()
    }
    # a clone elsewhere, the original tree gone: the evaluation finds its training run
    clone = tmp_path / "clone" / "runs"
    shutil.copytree(packed, clone)
    shutil.rmtree(tmp_path / "multirun")
    records = collect_runs([clone])
    (ev,) = [r for r in records if r.kind == "evaluation"]
    heat = next(r for r in records if r.kind == "train" and r.model == "heatmap")
    assert ev.train_run == heat.path and heat.evaluations == [ev]
    build_report([clone], tmp_path / "again", with_qualitative=False)
    for table in ("table2_output.tex", "table3_sampling.tex", "table1.tex"):
        assert tabular(tmp_path / "again" / table) == tabular(tmp_path / "reports" / table)


def test_a_packed_copy_read_beside_its_original_keeps_its_own_evaluations(
    tmp_path: Path,
) -> None:
    """A piece's report rerun after it packed reads the work folder and its packed copy: each
    evaluation belongs to the training run beside it, not to the path it recorded."""
    work = piece(tmp_path / "multirun" / "medium-seed1", (1,), "2026-12-18 05:00:00 UTC", 0.1, 0)
    report([work], tmp_path / "reports", pack=True)
    packed = tmp_path / "reports" / "runs"
    records = collect_runs([packed, work])
    heats = [r for r in records if r.kind == "train" and r.model == "heatmap"]
    assert len(heats) == 2
    for heat in heats:
        (ev,) = heat.evaluations
        assert ev.path.parent.parent == heat.path.parent.parent  # the same tree
        assert ev.train_run == heat.path


def tabular(tex: Path) -> list[str]:
    """A table's LaTeX without its provenance comments (which name the run folders)."""
    lines = [line for line in tex.read_text().splitlines() if not line.startswith("%")]
    assert any("&" in line for line in lines), tex
    return lines


def test_pieces_of_other_seeds_add_up_and_a_rerun_replaces_its_seed(tmp_path: Path) -> None:
    # seed 0, seeds 1 and 2, then seed 0 again (a rerun): started times order them, not mtimes
    first = piece(tmp_path / "a" / "seed0", (0,), "2026-12-18 05:00:00 UTC", 0.50, 0)
    second = piece(tmp_path / "b" / "seed12", (1, 2), "2026-12-19 05:00:00 UTC", 0.10, 1)
    rerun = piece(tmp_path / "c" / "seed0-again", (0,), "2026-12-20 05:00:00 UTC", 0.20, 2)
    for work, mtime in ((first, 3.0e9), (second, 2.0e9), (rerun, 1.0e9)):
        os.utime(work / "table2_output" / "multirun.yaml", (mtime, mtime))
    report([first], tmp_path / "reports", pack=True)
    packed = tmp_path / "reports" / "runs"
    report([packed, second, rerun], tmp_path / "reports", pack=True)
    report([packed], tmp_path / "rebuilt", pack=False)
    for out in ("reports", "rebuilt"):
        tex = (tmp_path / out / "table2_output.tex").read_text()
        row = next(line for line in tex.splitlines() if "Scalar & Regression" in line)
        # the regressions' (unevaluated) val MR_6: seed 0 of the rerun (0.20), seeds 1 and 2
        # (0.11, 0.12): 14.3%; with the first seed 0 (0.50) instead it would be 24.3%
        assert row.split("&")[-1].strip(" \\") == "14.3", row


def test_a_packed_run_is_never_replaced(tmp_path: Path) -> None:
    first = piece(tmp_path / "a" / "work", (0,), "2026-12-18 05:00:00 UTC", 0.10, 0)
    report([first], tmp_path / "reports", pack=True)
    packed = tmp_path / "reports" / "runs" / "work" / "table2_output" / "0" / "metrics.json"
    before = packed.read_bytes()
    written = report_files(tmp_path / "reports")
    # another piece in a folder of the same name: its seed-1 job 0 would land on seed 0's
    other = piece(tmp_path / "b" / "work", (1,), "2026-12-19 05:00:00 UTC", 0.30, 1)
    with pytest.raises(SystemExit):
        report([tmp_path / "reports" / "runs", other], tmp_path / "reports", pack=True)
    assert packed.read_bytes() == before
    # nor is the report beside it: the conflict is found before anything is written
    assert report_files(tmp_path / "reports") == written
    # packing the same piece again changes nothing and succeeds
    report([tmp_path / "reports" / "runs", first], tmp_path / "reports", pack=True)
    assert packed.read_bytes() == before


def test_unfinished_runs_are_not_packed(tmp_path: Path) -> None:
    work = piece(tmp_path / "w", (0,), "2026-12-18 05:00:00 UTC", 0.10, 0)
    (work / "table2_output" / "1" / "metrics.json").unlink()  # the regression still training
    report([work], tmp_path / "reports", pack=True)
    packed = tmp_path / "reports" / "runs" / "w" / "table2_output"
    assert (packed / "0" / "metrics.json").is_file() and not (packed / "1").exists()


def test_a_report_without_a_checkpoint_disowns_an_earlier_qualitative_figure(
    tmp_path: Path,
) -> None:
    """No heatmap run with a checkpoint (a piece reading packed runs): the panel is missing,
    and a fig_qualitative.png that an earlier report left in the folder is named as its."""
    from home_lab.reporting.build import qualitative

    assert qualitative([], tmp_path, (0,)).note == "no heatmap training run with a checkpoint"
    (tmp_path / "fig_qualitative.png").write_bytes(b"an earlier report's panel")
    fig = qualitative([], tmp_path, (0,))
    assert fig.path is None and "fig_qualitative.png in this folder is an earlier report's" in (
        fig.note or ""
    )
    assert (tmp_path / "fig_qualitative.png").read_bytes() == b"an earlier report's panel"


def test_a_data_scaling_run_is_no_fallback_for_a_whole_data_row(tmp_path: Path) -> None:
    """pick_runs falls back to any sweep's runs of the model, but not to the data-scaling
    sweep's, which trained on part of the split (a packed 2k regression run once entered the
    modalities figure that way)."""
    from home_lab.reporting.cells import pick_runs
    from home_lab.reporting.collect import RunRecord

    whole = RunRecord(tmp_path / "t", "train", "ok", sweep="table2_output", model="regression")
    part = RunRecord(tmp_path / "d", "train", "ok", sweep="data_scaling", model="regression")
    assert pick_runs([whole, part], "regression", ("modalities",)) == [whole]
    assert pick_runs([part], "regression", ("modalities",)) == []
    assert pick_runs([whole, part], "regression", ("data_scaling",)) == [part]


def test_a_pieces_report_reads_its_runs_where_a_clone_has_them(tmp_path: Path) -> None:
    """After packing, the README names the packed copies, not the work folder a clone lacks,
    and says what the same report rebuilt from the packed runs says."""
    work = piece(tmp_path / "multirun" / "medium-seed0", (0,), "2026-12-18 05:00:00 UTC", 0.1, 0)
    out = tmp_path / "reports"
    report([work], out, pack=True)
    text = (out / "README.md").read_text()
    sources = [line for line in text.splitlines() if line.startswith("From:")]
    assert sources and not [line for line in sources if str(work) in line]
    assert any(str(out / "runs" / "medium-seed0") in line for line in sources)
    report([out / "runs"], tmp_path / "rebuilt", pack=False)
    again = (tmp_path / "rebuilt" / "README.md").read_text()

    def body(readme: str) -> list[str]:  # without the command that wrote it
        return [line for line in readme.splitlines() if not line.startswith("Generated by")]

    assert body(text) == body(again)


def test_a_packed_copy_beside_its_original_draws_from_the_originals_checkpoint(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """A piece's report redone over ``[<out>/runs, <work>]`` once its runs are packed: the
    newest-folder rule picks the packed copy (no checkpoints), and the qualitative panels are
    drawn from the work folder's checkpoint of the same job, not from a job that merely shares
    the sweep and seed."""
    import home_lab.reporting.qualitative as qualitative_module
    from home_lab.reporting.build import qualitative

    work = piece(tmp_path / "multirun" / "medium-seed0", (0,), "2026-12-18 05:00:00 UTC", 0.1, 0)
    out = tmp_path / "reports"
    report([work], out, pack=True)
    # an older run of the same sweep and seed, with a checkpoint: not the same job
    older = piece(tmp_path / "multirun" / "old-seed0", (0,), "2026-12-17 05:00:00 UTC", 0.2, 1)
    drawn: list[Path] = []

    def fake_figure(run: Path, folder: Path, scenes: object, scene: object) -> Path:
        drawn.append(run)
        return folder / "fig_qualitative.png"

    monkeypatch.setattr(qualitative_module, "qualitative_figure", fake_figure)
    records = collect_runs([out / "runs", work, older])
    fig = qualitative(records, out, (0,))
    assert fig.path is not None and drawn == [(work / "table2_output" / "0").resolve()]
    # the packed copy alone has no checkpoint to draw from
    fig = qualitative(collect_runs([out / "runs"]), out, (0,))
    assert fig.path is None and "no heatmap training run with a checkpoint" in str(fig.note)


def test_a_report_over_the_packed_copy_keeps_the_panels_drawn_from_its_job(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """A piece's report (or a rebuild on a clone) reads the packed copies, which keep no
    checkpoints: the panels an earlier report drew from the same job's checkpoint, with the
    same scenes, are kept and said to be; other scenes, or another job of the same sweep and
    seed, leave the figure missing (and the earlier file untouched)."""
    import home_lab.reporting.qualitative as qualitative_module
    from home_lab.reporting.build import QUALITATIVE_RECORD, qualitative

    work = piece(tmp_path / "multirun" / "medium-seed0", (0,), "2026-12-18 05:00:00 UTC", 0.1, 0)
    out = tmp_path / "reports"
    report([work], out, pack=True)

    def fake_figure(run: Path, folder: Path, scenes: object, scene: object) -> Path:
        (folder / "fig_qualitative.png").write_bytes(f"panels of {run.name}".encode())
        return folder / "fig_qualitative.png"

    monkeypatch.setattr(qualitative_module, "qualitative_figure", fake_figure)
    scene = tmp_path / "0a1e6f0a-scenario"
    drawn = qualitative(collect_runs([out / "runs", work]), out, (0, 1), scene)
    assert drawn.path == out / "fig_qualitative.png" and drawn.note is None
    assert json.loads((out / QUALITATIVE_RECORD).read_text())["scene"] == scene.name
    panels = drawn.path.read_bytes()

    packed = collect_runs([out / "runs"])
    kept = qualitative(packed, out, (0, 1), scene)
    assert kept.path == drawn.path and "drawn by an earlier report" in str(kept.note)
    assert kept.runs == (packed[0].label(),) and "runs" in kept.runs[0]
    assert qualitative(packed, out, (0, 2), scene).path is None  # other scenes
    assert qualitative(packed, out, (0, 1), None).path is None  # without the AV2 scene

    other = piece(tmp_path / "multirun" / "again", (0,), "2026-12-19 05:00:00 UTC", 0.1, 0)
    shutil.rmtree(other / "table2_output" / "0" / "checkpoints")  # same sweep and seed, later
    fig = qualitative(collect_runs([other]), out, (0, 1), scene)
    assert fig.path is None and "is an earlier report's" in str(fig.note)
    assert (out / "fig_qualitative.png").read_bytes() == panels


def test_a_larger_test_split_is_read_before_the_worlds_own(tmp_path: Path) -> None:
    """A finished piece re-scored with ``test_scenes`` (``<work>/evaluate-test<N>``, beside
    its ``evaluate/``): the tables read the evaluation with the most scenes, whichever folder
    name sorts first; a val evaluation stays behind both."""
    from home_lab.reporting.cells import cell

    rng = np.random.default_rng(3)
    train = write_train_run(tmp_path / "work" / "table2_output" / "0", "heatmap",
                            "table2_output", 0, VAL)  # fmt: skip
    written = {}
    for folder, split, scenes in (("calibrate", "val", 900), ("evaluate", "test", 40),
                                  ("evaluate-test80", "test", 80)):  # fmt: skip
        run = tmp_path / "work" / folder / "table2_output-0"
        m = write_eval_run(run, train, "heatmap", 0, rng)
        m.update(split=split, num_samples=scenes, num_labelled=scenes)
        (run / "metrics.json").write_text(json.dumps(m))
        written[folder] = m
    runs = [r for r in collect_runs([tmp_path / "work"]) if r.kind == "train"]
    value = cell(runs, "mr", "MR_6").value
    assert value == pytest.approx(written["evaluate-test80"]["samplers"]["mr"]["MR_6"])
    assert value != pytest.approx(written["evaluate"]["samplers"]["mr"]["MR_6"])

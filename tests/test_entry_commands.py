"""Every documented train / evaluate / preprocess command composes, and the core ones run.

The commands are read from the READMEs, the Makefile and the configs' comments (the same
reader as the report / viz command tests). Each one composes with the real configs exactly as
written (a typo in a group, key or option fails here). The everyday ones then run at tiny size
through the real Hydra entry points with ``debug=fast`` appended, as a user's command would.
"""

from __future__ import annotations

import importlib.util
import itertools
import json
import re
import shlex
import shutil
import subprocess
import sys
import types
from pathlib import Path

import pandas as pd
import pytest
from hydra import compose, initialize_config_dir
from omegaconf import OmegaConf
from reporting.report_runs import documented_commands, run_entry_point

from home_lab.config import CONFIG_DIR
from home_lab.evaluate import main as evaluate_main
from home_lab.preprocess import main as preprocess_main
from home_lab.train import main as train_main

DOCS = ("README.md", "sweeps/README.md", "Makefile")
CONFIGS = tuple(
    str(p.relative_to(Path(CONFIG_DIR).parent)) for p in Path(CONFIG_DIR).rglob("*.yaml")
)
ENTRIES = {"home_lab.train": "config", "home_lab.evaluate": "evaluate",
           "home_lab.preprocess": "preprocess"}  # fmt: skip


def _commands() -> list[tuple[str, list[str]]]:
    out = []
    for entry in ENTRIES:
        for args in documented_commands(entry, DOCS + CONFIGS):
            if any("<" in a or "$(" in a for a in args):  # placeholders: RUN dirs, make variables
                continue
            out.append((entry, args))
    return out


COMMANDS = _commands()


def test_the_commands_are_found() -> None:
    entries = {entry for entry, _ in COMMANDS}
    assert entries == set(ENTRIES) and len(COMMANDS) >= 15


def test_the_generator_commands_are_found() -> None:
    """The README documents the generator in both layouts (each command runs below)."""
    layouts = {dict(a.split("=", 1) for a in args).get("layout", "argoverse1") for args in SYNTH}
    assert layouts == {"argoverse1", "argoverse2"}


@pytest.mark.parametrize(
    ("entry", "args"), COMMANDS, ids=[f"{e} {shlex.join(a)}" for e, a in COMMANDS]
)
def test_documented_command_composes(entry: str, args: list[str]) -> None:
    # a synopsis's optional part [key=a|b] composes with its first choice
    args = [a[1:-1].split("|")[0] if a.startswith("[") and a.endswith("]") else a for a in args]
    multirun = "-m" in args or "--multirun" in args
    overrides = [a for a in args if a not in ("-m", "--multirun")]
    if multirun:  # the first job: the sweep's own params, then the command line's; a,b -> a
        sweep = next((o.split("=")[1] for o in overrides if o.startswith("+sweep=")), None)
        params = {}
        if sweep is not None:
            sweep_cfg = OmegaConf.load(Path(CONFIG_DIR) / "sweep" / f"{sweep}.yaml")
            params = {str(k): str(v) for k, v in sweep_cfg.hydra.sweeper.params.items()}
        for o in overrides:
            key, _, value = o.partition("=")
            params[key] = value
        overrides = [
            f"{k}={v.split(',')[0]}" if "[" not in v else f"{k}={v}" for k, v in params.items()
        ]
    if any("submitit" in a for a in overrides):
        pytest.importorskip("hydra_plugins.hydra_submitit_launcher", reason="the slurm extra")
    with initialize_config_dir(config_dir=CONFIG_DIR, version_base="1.3"):
        compose(ENTRIES[entry], overrides=overrides, return_hydra_config=True)


@pytest.fixture(scope="module")
def tiny(tmp_path_factory: pytest.TempPathFactory) -> list[str]:
    """Overrides that shrink a documented command: a tiny world, seconds of training."""
    root = tmp_path_factory.mktemp("documented")
    return ["debug=fast", f"data.root={root / 'world'}", "+trainer.enable_progress_bar=false"]


def _run(main: object, entry: str, args: list[str], run_dir: Path) -> dict:
    run_entry_point(main, entry, [*args, f"hydra.run.dir={run_dir}"])  # type: ignore[arg-type]
    return json.loads((run_dir / "metrics.json").read_text())


@pytest.mark.slow
def test_ddp_cpu_trainer_runs_through_the_entry_point(tmp_path: Path) -> None:
    """``trainer=ddp_cpu`` (2 gloo processes) as a user runs it: a subprocess, since Lightning's
    DDP launcher starts the second rank by re-running the command line."""
    run = tmp_path / "run"
    cmd = [sys.executable, "-m", "home_lab.train", "trainer=ddp_cpu", "debug=fast",
           f"data.root={tmp_path / 'world'}", f"hydra.run.dir={run}"]  # fmt: skip
    out = subprocess.run(cmd, cwd=Path(CONFIG_DIR).parent, capture_output=True, text=True,
                         timeout=600)  # fmt: skip
    log = out.stdout + out.stderr
    assert out.returncode == 0, log[-3000:]
    assert "GLOBAL_RANK: 1, MEMBER: 2/2" in log  # the second process took part
    metrics = json.loads((run / "metrics.json").read_text())
    assert metrics["model"] == "heatmap" and metrics["best_checkpoint"]
    assert 0.0 <= metrics["val"]["val/MR_6"] <= 1.0


@pytest.mark.slow
def test_everyday_commands_run(tiny: list[str], tmp_path: Path) -> None:
    """README's everyday commands, each through its entry point at tiny size."""
    home = _run(train_main, "home_lab.train", ["head=heatmap", *tiny], tmp_path / "home")
    assert home["model"] == "heatmap" and home["best_checkpoint"]
    reg = _run(train_main, "home_lab.train", ["head=regression", *tiny], tmp_path / "reg")
    assert reg["model"] == "regression" and "val/MR_6" in reg["val"]
    # the heatmap's mass per epoch (learning curves): heatmap runs log it, regression not
    mass = pd.read_csv(tmp_path / "home" / "logs" / "metrics.csv")["val/background_mass"]
    assert mass.notna().any() and mass.dropna().between(0.0, 1.0).all()
    assert 0.0 <= home["val"]["val/mass_near_truth"] <= 1.0
    assert "val/background_mass" not in pd.read_csv(tmp_path / "reg" / "logs" / "metrics.csv")
    cv = _run(train_main, "home_lab.train", ["model=constant_velocity", *tiny], tmp_path / "cv")
    assert cv["model"] == "constant_velocity" and cv["val"]["val/MR_6"] >= 0.0
    comp = _run(train_main, "home_lab.train", ["experiment=completion", *tiny], tmp_path / "comp")
    assert comp["model"] == "completion" and "val/minADE_1" in comp["val"]
    args = [f"ckpt_path={tmp_path / 'home'}", f"completion_ckpt={tmp_path / 'comp'}", "sampler=all"]
    ev = _run(evaluate_main, "home_lab.evaluate", [*args, *tiny], tmp_path / "eval")
    assert (
        ev["checkpoint"] == home["best_checkpoint"]
    )  # the run folder -> its checkpoint chosen on val
    assert {"mr", "nms", "kmeans", "fde_L4"} <= set(ev["samplers"]) and ev["completion"] != "linear"
    run_entry_point(
        preprocess_main, "home_lab.preprocess", [*tiny, f"hydra.run.dir={tmp_path / 'pp'}"]
    )  # type: ignore[arg-type]


def _reproduce_commands() -> list[list[str]]:
    """The arguments of every documented ``python sweeps/reproduce.py ...`` line."""
    found: list[list[str]] = []
    for name in ("README.md", "sweeps/README.md", "conf/reproduce.yaml", "sweeps/reproduce.py"):
        text = (Path(CONFIG_DIR).parent / name).read_text().replace("\\\\\n", " ")
        text = re.sub(r"\\\n\s*", " ", text)
        for line in text.splitlines():
            m = re.match(r"^\s*(?:#\s*)?python sweeps/reproduce\.py(?=\s|$)(.*)$", line)
            if m:
                args = shlex.split(m.group(1), comments=True)
                if args not in found:
                    found.append(args)
    return found


REPRODUCE = _reproduce_commands()


def _reproduce_module() -> types.ModuleType:
    spec = importlib.util.spec_from_file_location(
        "reproduce", Path(CONFIG_DIR).parent / "sweeps" / "reproduce.py"
    )
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def _reproduce_main() -> object:
    return _reproduce_module().main


@pytest.mark.parametrize("args", REPRODUCE, ids=[shlex.join(a) or "(defaults)" for a in REPRODUCE])
def test_documented_reproduce_command_plans(
    args: list[str], capsys: pytest.CaptureFixture[str]
) -> None:
    """Each documented reproduce command parses and plans its steps (dry run)."""
    assert len(REPRODUCE) >= 4
    run_entry_point(_reproduce_main(), "reproduce.py", [*args, "dry_run=true"])  # type: ignore[arg-type]
    out = capsys.readouterr().out
    assert "python -m home_lab.report" in out and "home_lab.train -m +sweep=" in out


@pytest.mark.slow
def test_reproduce_runs_end_to_end(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    """A whole reproduction at tiny size: completion, a sweep, its evaluations, the report."""
    world = tmp_path / "world"
    args = [
        f"work={tmp_path / 'work'}", f"out={tmp_path / 'reports'}", "only=[table2_output]",
        f'train_overrides=["debug=fast","data.root={world}"]',
    ]  # fmt: skip
    run_entry_point(_reproduce_main(), "reproduce.py", args)  # type: ignore[arg-type]
    evals = sorted((tmp_path / "work" / "evaluate").glob("table2_output-*/metrics.json"))
    assert len(evals) == 3
    for path in evals:
        m = json.loads(path.read_text())
        assert m["split"] == "test" and m["num_labelled"] > 0  # the synthetic world's protocol
        cal = tmp_path / "work" / "calibrate" / path.parent.name  # fitted on val, applied here
        assert m["calibration_from"] == str(cal)
        val = json.loads((cal / "metrics.json").read_text())
        assert val["split"] == "val"
        if m["model"] == "regression":  # no heatmap: KMeans' power has nothing to act on
            assert m["kmeans_power_fit"] is None and val["kmeans_power_fit"] is None
        else:  # KMeans' power chosen on val, applied here
            power = val["kmeans_power_fit"]["power"]
            assert m["kmeans_power_fit"] == {"power": power, "from": str(cal)}
            assert m["sampler_config"]["kmeans_power"] == power
    text = (tmp_path / "reports" / "README.md").read_text()
    assert "KMeans weighs the pixels by heatmap^" in text and "the power chosen on val" in text
    assert "KMeans' heatmap power, chosen on" in text  # the val scores behind it
    assert "Scored on: the test split (the checkpoint chosen on val)" in text
    assert "No calibrated evaluation" not in text
    cv = json.loads((tmp_path / "work" / "constant_velocity" / "metrics.json").read_text())
    assert cv["model"] == "constant_velocity" and "no constant velocity" not in text
    # constant velocity is scored on the protocol's split too, beside the models
    cv_eval = tmp_path / "work" / "evaluate" / "constant_velocity" / "metrics.json"
    cv_test = json.loads(cv_eval.read_text())
    assert cv_test["split"] == "test" and cv_test["train_run"].endswith("constant_velocity")
    assert f"constant velocity (`{tmp_path / 'work' / 'constant_velocity'}`; test)" in text
    # resume=true: the same command again keeps every run and evaluation, rebuilds the report
    outputs = sorted((tmp_path / "work").rglob("metrics.json"))
    stamps = {p: p.stat().st_mtime_ns for p in outputs}
    (tmp_path / "reports" / "README.md").unlink()
    run_entry_point(_reproduce_main(), "reproduce.py", [*args, "resume=true"])  # type: ignore[arg-type]
    assert {p: p.stat().st_mtime_ns for p in outputs} == stamps
    assert (tmp_path / "reports" / "README.md").read_text() == text
    logs = tmp_path / "work" / "logs"
    assert "finished already" in (logs / "table2_output.log").read_text()
    assert "finished already" in (logs / "completion.log").read_text()
    # an evaluation older than its checkpoint runs again (only that one)
    heatmap = next(p.parent for p in evals if json.loads(p.read_text())["model"] == "heatmap")
    ckpt = Path(json.loads((heatmap / "metrics.json").read_text())["checkpoint"])
    ckpt.touch()
    run_entry_point(_reproduce_main(), "reproduce.py", [*args, "resume=true"])  # type: ignore[arg-type]
    redone = [p for p in outputs if p.stat().st_mtime_ns != stamps[p]]
    assert sorted(p.parent.parent.name for p in redone) == ["calibrate", "evaluate"]
    assert {p.parent.name for p in redone} == {heatmap.name}
    # a piece stopped with jobs 0 and 1 trained, job 2 not: resumed, 0 and 1 are scored before
    # the sweep goes on (finishing 2), and 2 after it
    (tmp_path / "work" / "table2_output" / "2" / "metrics.json").unlink()
    for folder, job in itertools.product(("calibrate", "evaluate"), "012"):
        shutil.rmtree(tmp_path / "work" / folder / f"table2_output-{job}")
    capsys.readouterr()
    run_entry_point(_reproduce_main(), "reproduce.py", [*args, "resume=true"])  # type: ignore[arg-type]
    out = capsys.readouterr().out.splitlines()
    ran = [line[3:].split("]")[0] for line in out if line.startswith("+ [")]
    before, after = ran[: ran.index("table2_output")], ran[ran.index("table2_output") + 1 :]
    scored = [f"{s}-table2_output-{j}" for j in "01" for s in ("calibrate", "evaluate")]
    assert [n for n in before if n.endswith(("-0", "-1", "-2"))] == scored
    assert after == [*scored, "calibrate-table2_output-2", "evaluate-table2_output-2", "report"]
    kept = [line.strip()[1:].split("]")[0] for line in out if "] kept (evaluated after" in line]
    assert [n for n in kept if "table2_output" in n] == scored  # scored before it, not again
    for job in "012":
        assert (tmp_path / "work" / "evaluate" / f"table2_output-{job}" / "metrics.json").is_file()
    # train=false test_scenes=12 (debug=fast's world has 8): the finished piece re-scored on a
    # larger test split of the same world, beside its evaluations; no file of a training run
    # (status, Hydra's record: what a packed copy must match) nor a val calibration changes
    outputs = sorted(p for p in (tmp_path / "work").rglob("*") if p.is_file() and p.parent != logs)
    stamps = {p: p.stat().st_mtime_ns for p in outputs}
    capsys.readouterr()
    run_entry_point(_reproduce_main(), "reproduce.py", [*args, "train=false", "test_scenes=12"])  # type: ignore[arg-type]
    assert {p: p.stat().st_mtime_ns for p in outputs} == stamps
    out = capsys.readouterr().out
    assert "[table2_output] not run (train=false)" in out and "[completion] not run" in out
    assert "[calibrate-table2_output-0] kept (evaluated after its inputs" in out
    larger = tmp_path / "work" / "evaluate-test12"
    found = {p.parent.name: json.loads(p.read_text()) for p in larger.glob("*/metrics.json")}
    assert sorted(found) == ["constant_velocity", *(f"table2_output-{j}" for j in "012")]
    assert {m["num_labelled"] for m in found.values()} == {12}
    assert {m["split"] for m in found.values()} == {"test"}
    heat = next(name for name, m in found.items() if m["model"] == "heatmap")
    assert found[heat]["calibration_from"] == str(tmp_path / "work" / "calibrate" / heat)
    assert json.loads((Path(f"{world}-test12") / "world.json").read_text())["n_test"] == 12
    text = (tmp_path / "reports" / "README.md").read_text()
    assert "evaluate-test12/table2_output-0/metrics.json" in text  # the tables read these
    assert "evaluate/table2_output-0/metrics.json" not in text
    assert "Scored on: the test split (the checkpoint chosen on val) of 12 scenes." in text


SYNTH = documented_commands("home_lab.synth", DOCS + CONFIGS)


@pytest.mark.parametrize("args", SYNTH, ids=[shlex.join(a) for a in SYNTH])
def test_documented_synth_command_runs(args: list[str], tmp_path: Path) -> None:
    """Each documented generator command, through its entry point, with its own options and
    a tiny size (its ``out`` moved under a temporary folder): the world it says it writes."""
    from home_lab.synth.__main__ import main as synth_main
    from home_lab.synth.layout import get_layout

    given = dict(a.split("=", 1) for a in args)
    out = tmp_path / Path(given.get("out", "data/synth")).name
    tiny = {"out": str(out), "n_train": "3", "n_val": "2", "n_test": "1",
            "oracle_rollouts": "4", "workers": "1", "progress": "false"}  # fmt: skip
    run_entry_point(
        synth_main, "home_lab.synth", [f"{k}={v}" for k, v in {**given, **tiny}.items()]
    )  # type: ignore[arg-type]
    layout = get_layout(given.get("layout", "argoverse1"))
    for split, n in (("train", 3), ("val", 2), ("test", 1)):
        folder = layout.sequence_dir(out, split)  # CSVs (AV1) or scenario folders (AV2)
        found = sorted(folder.glob("*.csv")) if layout.data_dir else sorted(folder.glob("*/"))
        assert len(found) == n, (split, found)
    assert (layout.split_dir(out, "val") / "oracle.h5").is_file()


@pytest.mark.parametrize(("scale", "out"), [("demo", "reports"), ("medium", "reports/medium")])
def test_reproduce_writes_each_scale_to_its_own_report(
    scale: str, out: str, capsys: pytest.CaptureFixture[str]
) -> None:
    """A medium reproduction never overwrites the committed demo report (dry run)."""
    run_entry_point(_reproduce_main(), "reproduce.py", [f"scale={scale}", "dry_run=true"])  # type: ignore[arg-type]
    report = [line for line in capsys.readouterr().out.splitlines() if "home_lab.report" in line]
    assert len(report) == 1 and f" out={out} " in report[0] + " "


def test_a_reproduction_piece_reports_with_the_packed_pieces(
    capsys: pytest.CaptureFixture[str],
) -> None:
    """pack=true: the piece's report reads <out>/runs (the earlier pieces) beside its work
    folder and packs it there (dry run; the packing itself: tests/reporting/test_report_pack)."""
    args = ["scale=medium", "seeds=[1]", "work=multirun/reproduce/medium-seed1", "pack=true"]
    run_entry_point(_reproduce_main(), "reproduce.py", [*args, "dry_run=true"])  # type: ignore[arg-type]
    (report,) = [ln for ln in capsys.readouterr().out.splitlines() if "home_lab.report" in ln]
    assert " runs=[reports/medium/runs,multirun/reproduce/medium-seed1] " in report
    assert report.split()[-1] == "pack=true" or " pack=true " in report


def test_training_only_sweeps_are_not_evaluated(tmp_path: Path) -> None:
    """The data-scaling figure reads its runs' own val metrics: its finished jobs get no
    evaluation (and a reproduction of it alone no completion model), where Table II's do."""
    module, ran = _reproduce_module(), []

    def step(name: str, args: list[str], *rest: object) -> bool:
        ran.append(name)
        return True

    module.step = step  # records the plan of a real (not dry) run; trains nothing
    for sweep in ("table2_output", "data_scaling"):  # a finished job of each
        job = tmp_path / "work" / sweep / "0"
        job.mkdir(parents=True)
        (job / "metrics.json").write_text(json.dumps({"best_checkpoint": str(job / "b.ckpt")}))
    work = [f"work={tmp_path / 'work'}", f"out={tmp_path / 'reports'}", "scale=medium"]
    run_entry_point(module.main, "reproduce.py", [*work, "only=[table2_output,data_scaling]"])
    assert "evaluate-table2_output-0" in ran and "completion" in ran
    assert not [n for n in ran if n.endswith("data_scaling-0")]
    ran.clear()
    run_entry_point(module.main, "reproduce.py", [*work, "only=[data_scaling]"])
    assert ran == ["constant_velocity", "evaluate-constant_velocity", "data_scaling", "report"]


def test_train_false_without_the_trained_runs_keeps_the_report(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """``train=false`` on a work folder that lacks the runs it would score (a clone without
    the piece's work folder): the steps fail, and the report already in ``out`` is not
    replaced by a report of nothing."""
    out = tmp_path / "reports"
    out.mkdir()
    (out / "README.md").write_text("the committed report\n")
    args = [f"work={tmp_path / 'work'}", f"out={out}", "scale=medium", "only=[table2_output]",
            "train=false", "test_scenes=8000"]  # fmt: skip
    with pytest.raises(SystemExit) as stop:
        run_entry_point(_reproduce_main(), "reproduce.py", args)  # type: ignore[arg-type]
    assert stop.value.code == 1
    printed = capsys.readouterr().out
    assert "[completion] not run (train=false): FAILED" in printed
    assert "[report] not rebuilt" in printed and "+ [report]" not in printed
    assert (out / "README.md").read_text() == "the committed report\n"


def test_sweep_overrides_reach_the_sweeps_only(capsys: pytest.CaptureFixture[str]) -> None:
    """sweep_overrides end each sweep's command (where Hydra's command line beats the sweep
    config's params: tests/reporting/test_launchers runs head=heatmap,regression as two jobs)
    and no single training run's (a sweep value there would be an error)."""
    args = ["scale=medium", "only=[table2_output]", 'sweep_overrides=["head=heatmap,regression"]']
    run_entry_point(_reproduce_main(), "reproduce.py", [*args, "dry_run=true"])  # type: ignore[arg-type]
    lines = [ln for ln in capsys.readouterr().out.splitlines() if "home_lab.train" in ln]
    (sweep,) = [ln for ln in lines if "+sweep=table2_output" in ln]
    assert sweep.endswith(" head=heatmap,regression")
    assert all("head=" not in ln for ln in lines if ln != sweep)

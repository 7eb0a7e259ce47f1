"""Run every sweep, evaluation and the report in order: ``python sweeps/reproduce.py``.

A Hydra app like every entry point (options in ``conf/reproduce.yaml``)::

    python sweeps/reproduce.py                                   # scale=demo, the synthetic world
    python sweeps/reproduce.py scale=medium                      # hours on 2 CPU cores
    python sweeps/reproduce.py scale=paper dataset=argoverse1 root=/data/av1 \\
        'train_overrides=["trainer=gpu"]'
    python sweeps/reproduce.py only=[table2_output] seeds=[0,1,2] launcher=joblib
    python sweeps/reproduce.py scale=medium resume=true          # go on where it stopped
    python sweeps/reproduce.py scale=medium train=false test_scenes=8000   # re-score, larger test

Steps (each an ordinary HOME-lab command, run as a subprocess; a failing step is logged and
the others go on, the report then marks its cells missing and says why):

1. the trajectory-completion model (``python -m home_lab.train experiment=completion``) and
   the constant-velocity baseline (``model=constant_velocity``, the figures' baseline line,
   also evaluated on the protocol's split), once for each data set the sweeps run on;
2. the training sweeps (``python -m home_lab.train -m +sweep=<name>``): by default
   ``table2_output`` (three heads), ``modalities`` (regression with k modes) and ``av2`` (the
   Argoverse 2 benchmark, on the Argoverse 2-layout synthetic world ``synth_av2`` beside
   ``synth``; on ``argoverse2`` itself; skipped on ``argoverse1``). Table III,
   the trade-off figure and Table I use ONE image-heatmap model, as in the paper (its
   Table III "Ours (MR)" row is Table II's image-heatmap row): the ``heatmap`` job of
   ``table2_output``; ``only=[sampling]`` trains it separately;
3. ``python -m home_lab.evaluate ckpt_path=<ckpt> split=<split> sampler=all completion_ckpt=...``
   on every trained job (one network pass, every sampler, the oracle on the synthetic world)
   but those of :data:`TRAINING_ONLY` (the data-scaling runs: their figure reads the runs'
   own val metrics; a reproduction of only those trains no completion model), with the
   protocol of :data:`PROTOCOL`: on the synthetic world the checkpoint chosen on val
   scored on test, after an evaluation on val that fits the probability calibration and
   chooses KMeans' heatmap power (``sampler.kmeans_power=fit``), both applied on test
   (``calibration_from``); on Argoverse the paper's last checkpoint scored on val, KMeans at
   the paper's power 1. ``test_scenes=N`` scores the first N test scenes of the synthetic
   world instead of its ``n_test`` (``home_lab.evaluate test_scenes=N``), into
   ``<work>/evaluate-test<N>``: with ``train=false``, a finished piece's models re-scored on
   a larger test split (the report reads the evaluation with the most scenes);
4. ``python -m home_lab.report runs=<sweep dir> out=<out>`` (``reports/`` at demo scale,
   ``reports/<scale>`` otherwise: :func:`report_dir`); with ``pack=true``,
   ``runs=[<out>/runs,<work>] ... pack=true``: the report of this piece and of the earlier
   ones packed in ``<out>/runs``, to which this one is added (:mod:`home_lab.reporting.pack`).

Everything goes under ``work`` (default ``multirun/reproduce/<scale>-<data>``), the log of
each step in ``<work>/logs/``.

``resume=true`` continues a reproduction that stopped (hours at ``scale=medium``): the same
command again, with the same options, keeps every training run that finished, continues
every stopped one from its last checkpoint (``python -m home_lab.train resume=true``) and
keeps every evaluation that ran with the same arguments after its checkpoint and
calibration were written (:func:`evaluated`); the report is always rebuilt. The jobs of a
sweep that an earlier piece finished are evaluated before the sweep trains the rest, so a
reproduction run in pieces has test-split numbers of its finished models long before its
last job ends.

``train=false`` runs no training step: each sweep's jobs that finished before are scored (an
evaluation already made with the same arguments after its inputs is kept, as with
``resume=true``) and the report is rebuilt, leaving every training run's files as they were
(a resumed sweep would rewrite its jobs' status files, which a packed copy must match); where
a run to score is missing (a clone without the piece's work folder), the steps fail and the
report in ``out`` is left as it was. A finished piece re-scored on 8,000 test scenes: its own
command with ``train=false test_scenes=8000``.

``pack=true`` is for a reproduction run in pieces on machines that keep nothing between them
(a seed at a time, each piece in its own ``work`` folder): what the report reads of each
finished run, kilobytes without checkpoints or data, is packed into ``<out>/runs``, which can
be committed, and each piece's report reads the pieces packed before it::

    python sweeps/reproduce.py scale=medium seeds=[1] work=multirun/reproduce/medium-seed1 pack=true

``sweep_overrides`` go to the sweeps only, after their own options, so that a piece can train
some of a sweep's jobs: ``'sweep_overrides=["head=heatmap,regression"]'`` (Hydra's command
line wins over a sweep config's ``hydra.sweeper.params``).
"""

from __future__ import annotations

import json
import subprocess
import sys
import time
from pathlib import Path

import hydra
from omegaconf import DictConfig, OmegaConf

from home_lab.reporting.cells import SCALING_SWEEP

REPO = Path(__file__).resolve().parents[1]
SWEEPS = ("table2_output", "modalities", "sampling", "data_scaling", "av2")
#: Sweeps whose figure reads only the training runs' own val metrics (``metrics.json``): their
#: jobs are not evaluated (the data-scaling figure: 15 minutes a heatmap job saved).
TRAINING_ONLY = (SCALING_SWEEP,)
#: The built-in synthetic worlds (generated on first use: no data.root needed).
SYNTHETIC = ("synth", "synth_av2")
SCALES = ("demo", "medium", "paper")  # the `preset` group
LAUNCHERS = {
    "basic": [],
    "joblib": ["hydra/launcher=joblib"],
    "submitit": ["hydra/launcher=submitit_slurm"],  # needs hydra-submitit-launcher
}


def report_dir(scale: str) -> Path:
    """Where the report goes unless ``out`` says: ``reports/`` at demo scale (the committed
    one), ``reports/<scale>`` otherwise, so a medium run never overwrites the demo's."""
    return Path("reports") if scale == "demo" else Path("reports") / scale


def base_overrides(scale: str, data: str, root: str | None) -> list[str]:
    """The overrides every training step shares: the preset, the data and its root."""
    out = [f"preset={scale}", f"data={data}"]
    if data not in SYNTHETIC and root is None:
        raise SystemExit(f"dataset={data} needs root=<the data set's folder>")
    return out + ([] if root is None else [f"data.root={root}"])


def sweep_data(sweep: str, dataset: str) -> str | None:
    """The data set a sweep runs on: ``dataset``, except the Argoverse 2 benchmark (``av2``),
    which needs the Argoverse 2 layout: the synthetic world's (``synth_av2``) beside the
    Argoverse 1-layout synthetic world, none (None: skipped) beside Argoverse 1."""
    if sweep != "av2" or dataset in ("synth_av2", "argoverse2"):
        return dataset
    return "synth_av2" if dataset == "synth" else None


# The evaluation protocol per data set: (split scored, checkpoint). The synthetic world
# publishes its test futures: checkpoints are chosen on val and the test split is scored.
# Argoverse 1 can only be scored on val (its test server is gone): the paper's protocol, a
# fixed number of epochs and the last checkpoint. Argoverse 2: the same until its test split
# is scored locally.
PROTOCOL = {
    "synth": ("test", "best"),
    "synth_av2": ("test", "best"),
    "argoverse1": ("val", "last"),
    "argoverse2": ("val", "last"),
}


def checkpoint_of(job: Path, which: str) -> str:
    """The job's checkpoint chosen on val (``best``) or its last one."""
    if which == "best":
        return str(json.loads((job / "metrics.json").read_text())["best_checkpoint"])
    return str(job / "checkpoints" / "last.ckpt")


#: Evaluation arguments naming what the evaluation reads (a newer one makes it stale).
INPUTS = ("ckpt_path", "calibration_from", "completion_ckpt")


def evaluated(args: list[str]) -> bool:
    """An evaluation step (``["home_lab.evaluate", *overrides]``) whose ``hydra.run.dir``
    holds a metrics.json written with the same overrides, after every input it names (a
    checkpoint, the calibration run's metrics.json, a run folder's metrics.json)."""
    given = dict(a.split("=", 1) for a in args[1:])
    metrics = Path(given["hydra.run.dir"]) / "metrics.json"
    if not metrics.is_file():
        return False
    recorded = json.loads(metrics.read_text()).get("overrides")
    if recorded != [a for a in args[1:] if not a.startswith("hydra.")]:
        return False
    inputs = [Path(given[k]) for k in INPUTS if k in given]
    inputs = [p / "metrics.json" if p.is_dir() else p for p in inputs]
    written = metrics.stat().st_mtime
    return all(p.is_file() and p.stat().st_mtime <= written for p in inputs)


def step(name: str, args: list[str], logs: Path, dry_run: bool, resume: bool = False) -> bool:
    """Run ``python -m <args>``; log to ``logs/<name>.log``; True on success. With ``resume``,
    a training step resumes (``resume=true``) and an :func:`evaluated` evaluation is kept."""
    if resume and args[0] == "home_lab.train":
        args = [*args, "resume=true"]
    cmd = [sys.executable, "-m", *args]
    print(f"+ [{name}] python -m {' '.join(args)}", flush=True)
    if dry_run:
        return True
    if resume and args[0] == "home_lab.evaluate" and evaluated(args):
        print(f"  [{name}] kept (evaluated after its inputs, same arguments)")
        return True
    logs.mkdir(parents=True, exist_ok=True)
    start = time.monotonic()
    with open(logs / f"{name}.log", "a" if resume else "w") as log:  # resumed: appended
        rc = subprocess.run(cmd, cwd=REPO, stdout=log, stderr=subprocess.STDOUT).returncode
    status = "ok" if rc == 0 else f"FAILED (exit {rc}, see {logs / (name + '.log')})"
    print(f"  [{name}] {status} in {time.monotonic() - start:.0f} s", flush=True)
    return rc == 0


def _has_calibration_fit(run_dir: Path) -> bool:
    """The val evaluation in ``run_dir`` fitted a calibration (a model with K >= 2 forecasts)."""
    metrics = run_dir / "metrics.json"
    return metrics.is_file() and bool(json.loads(metrics.read_text()).get("calibration_fit"))


def trained_jobs(sweep_dir: Path) -> list[Path]:
    """Job folders of a sweep that finished training (their metrics.json names a checkpoint)."""
    jobs = []
    for metrics in sorted(sweep_dir.glob("*/metrics.json"), key=lambda p: int(p.parent.name)):
        if json.loads(metrics.read_text()).get("best_checkpoint"):
            jobs.append(metrics.parent)
    return jobs


def scored_dir(a: DictConfig) -> str:
    """The folder of the scored evaluations under ``work``: ``evaluate``, or
    ``evaluate-test<N>`` with ``test_scenes=N`` (beside the evaluations of the world's own
    test split: a packed run is never replaced, and the report reads the larger split)."""
    return "evaluate" if a.test_scenes is None else f"evaluate-test{a.test_scenes}"


def keeps(a: DictConfig) -> bool:
    """Whether an :func:`evaluated` evaluation is kept: ``resume=true`` or ``train=false``."""
    return bool(a.resume or not a.train)


def scenes_override(a: DictConfig) -> list[str]:
    """The scored evaluations' ``test_scenes`` override (a synthetic world: scored on test)."""
    return [] if a.test_scenes is None else [f"test_scenes={a.test_scenes}"]


def evaluate_jobs(
    jobs: list[Path],
    sweep: str,
    protocol: tuple[str, str],
    work: Path,
    completion: list[str],
    a: DictConfig,
) -> bool:
    """Score finished sweep ``jobs`` by the data set's ``protocol`` (:data:`PROTOCOL`: split,
    checkpoint); on test, after a val evaluation that fits the calibration and KMeans' power.
    True if every evaluation went well."""
    split, which = protocol
    logs, good = work / "logs", True
    for job in jobs:
        name, ckpt = f"{sweep}-{job.name}", f"ckpt_path={checkpoint_of(job, which)}"
        calibrated = []
        if split == "test":  # the calibration and KMeans' power are chosen on val
            cal_dir, fit = work / "calibrate" / name, "sampler.kmeans_power=fit"
            if step(f"calibrate-{name}", ["home_lab.evaluate", ckpt, "split=val", "sampler=all",
                    fit, f"hydra.run.dir={cal_dir}", *completion],
                    logs, a.dry_run, keeps(a)) and _has_calibration_fit(cal_dir):  # fmt: skip
                calibrated = [fit, f"calibration_from={cal_dir}"]  # (K = 1: nothing to fit)
        good &= step(f"{scored_dir(a)}-{name}", ["home_lab.evaluate", ckpt, f"split={split}",
                     "sampler=all", f"hydra.run.dir={work / scored_dir(a) / name}",
                     *calibrated, *completion, *scenes_override(a)],
                     logs, a.dry_run, keeps(a))  # fmt: skip
    return good


@hydra.main(version_base="1.3", config_path=str(REPO / "conf"), config_name="reproduce")
def main(a: DictConfig) -> None:
    """Run the steps; exits with status 1 if any failed (the others still ran)."""
    if a.scale not in SCALES:
        raise SystemExit(f"scale: expected one of {SCALES}, got {a.scale!r}")
    if a.dataset not in PROTOCOL:
        raise SystemExit(f"dataset: expected one of {sorted(PROTOCOL)}, got {a.dataset!r}")
    if a.launcher not in LAUNCHERS:
        raise SystemExit(f"launcher: expected one of {sorted(LAUNCHERS)}, got {a.launcher!r}")
    if a.test_scenes is not None and a.dataset not in SYNTHETIC:
        raise SystemExit(f"test_scenes: a synthetic world's option ({SYNTHETIC}), not {a.dataset}")
    sweeps = [str(s) for s in a.only]
    unknown = sorted(set(sweeps) - set(SWEEPS))
    if unknown:
        raise SystemExit(f"only: unknown sweeps {unknown}; choices: {SWEEPS}")
    work = Path(a.work) if a.work else Path("multirun") / "reproduce" / f"{a.scale}-{a.dataset}"
    work = work.resolve()
    out = Path(a.out) if a.out else report_dir(a.scale)
    extra = [str(o) for o in a.train_overrides]
    seeds = ",".join(str(s) for s in (a.seeds if OmegaConf.is_list(a.seeds) else [a.seeds]))
    logs = work / "logs"
    ok = True
    baselines: dict[str, list[str]] = {}  # data set -> its completion_ckpt override

    def train_step(name: str, args: list[str], run_dir: Path) -> bool:
        """A training step (:func:`step`); with ``train=false`` not run: True where
        ``run_dir`` finished training before (its metrics.json)."""
        if a.train:
            return step(name, args, logs, a.dry_run, a.resume)
        done = a.dry_run or (run_dir / "metrics.json").is_file()
        print(f"  [{name}] not run (train=false): " + ("trained before" if done else
              f"FAILED: {run_dir} has no metrics.json (train it first)"), flush=True)  # fmt: skip
        return done

    scored_data = {sweep_data(s, a.dataset) for s in sweeps if s not in TRAINING_ONLY}

    def trained_baselines(data: str, base: list[str]) -> list[str]:
        """Train the completion model and the constant-velocity baseline of ``data`` once."""
        nonlocal ok
        if data in baselines:
            return baselines[data]
        tag = "" if data == a.dataset else f"-{data}"
        completion: list[str] = []
        if a.completion and data in scored_data:  # (the evaluations' completion model)
            run_dir = work / f"completion{tag}"
            args = ["home_lab.train", "experiment=completion", f"hydra.run.dir={run_dir}",
                    "callbacks.checkpoint.filename=best", *base]  # fmt: skip
            if train_step(f"completion{tag}", args, run_dir):
                ckpt = (run_dir / "checkpoints" / "best.ckpt") if not a.dry_run else run_dir
                completion = [f"completion_ckpt={ckpt}"]
            ok = False if not completion else ok
        cv_dir = work / f"constant_velocity{tag}"
        cv = ["home_lab.train", "model=constant_velocity", f"hydra.run.dir={cv_dir}", *base]
        if train_step(f"constant_velocity{tag}", cv, cv_dir):  # the figures' baseline
            # scored on the protocol's split too, like the models beside it in the tables
            ok &= step(f"{scored_dir(a)}-constant_velocity{tag}", ["home_lab.evaluate",
                       f"ckpt_path={cv_dir}", f"split={PROTOCOL[data][0]}", "sampler=mr",
                       f"hydra.run.dir={work / scored_dir(a) / f'constant_velocity{tag}'}",
                       *scenes_override(a)], logs, a.dry_run, keeps(a))  # fmt: skip
        else:
            ok = False
        baselines[data] = completion
        return completion

    for sweep in sweeps:
        data = sweep_data(sweep, a.dataset)
        if data is None:
            print(f"  [{sweep}] skipped: it needs Argoverse 2 data (dataset=argoverse2 root=...)")
            continue
        root = a.root if data == a.dataset else None  # a derived world keeps its own folder
        base = base_overrides(a.scale, data, root) + extra
        completion = trained_baselines(data, base)
        sweep_dir = work / sweep
        protocol = (sweep, PROTOCOL[data], work, completion)
        scored = sweep not in TRAINING_ONLY
        if scored and a.resume and a.train and not a.dry_run:  # jobs an earlier piece finished:
            ok &= evaluate_jobs(trained_jobs(sweep_dir), *protocol, a)  # scored before the rest
        args = ["home_lab.train", "-m", f"+sweep={sweep}", f"seed={seeds}",
                f"hydra.sweep.dir={sweep_dir}", *LAUNCHERS[a.launcher], *base,
                *map(str, a.sweep_overrides)]  # fmt: skip
        if a.train:
            ok &= step(sweep, args, logs, a.dry_run, a.resume)
        else:
            print(f"  [{sweep}] not run (train=false): python -m {' '.join(args)}", flush=True)
        jobs = trained_jobs(sweep_dir) if scored and not a.dry_run else []
        ok &= evaluate_jobs(jobs, *protocol, a)  # (resume=true: those scored above are kept)
    runs = work.relative_to(REPO) if work.is_relative_to(REPO) else work  # as the report says
    scene = (
        a.qualitative_scene if a.qualitative_scene and Path(a.qualitative_scene).is_dir() else None
    )
    if a.pack:  # one piece of a reproduction: the earlier pieces packed in <out>/runs, and this
        report = ["home_lab.report", f"runs=[{out / 'runs'},{runs}]", f"out={out}", "pack=true"]
    else:
        report = ["home_lab.report", f"runs={runs}", f"out={out}"]
    report += [f"qualitative_scene={scene}"] if scene else []
    if not a.train and not ok:  # runs to score are missing: a report of less would replace
        print(f"  [report] not rebuilt (train=false, steps failed above): {out} kept as it was")
        raise SystemExit(1)  # (a committed report, on a clone without the work folder)
    ok &= step("report", report, logs, a.dry_run)
    print(f"report: {out / 'README.md'}" + ("" if ok else " (some steps failed: see above)"))
    if not ok:
        raise SystemExit(1)


if __name__ == "__main__":
    main()

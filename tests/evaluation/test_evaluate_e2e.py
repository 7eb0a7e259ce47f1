"""End to end: a tiny world, a few training steps, ``evaluate`` with every sampler, the
metrics.json contract, numpy recomputation from the saved predictions, submissions."""

from __future__ import annotations

import json
import math
import sys
from pathlib import Path
from typing import Any

import h5py
import numpy as np
import pandas as pd
import pytest
from hydra import compose, initialize_config_dir
from omegaconf import DictConfig, OmegaConf

from home_lab.evaluation.pipeline import evaluate
from home_lab.reporting.collect import read_run
from home_lab.train import train

CONF = Path(__file__).parents[2] / "conf"
LABELS = {"nms", "kmeans", "mr", *(f"fde_L{i}" for i in range(8))}
HEADLINE = {"minADE_1", "minFDE_1", "MR_1", "minADE_6", "minFDE_6", "MR_6", "p_minADE_6",
            "p_minFDE_6", "brier_minFDE_6"}  # fmt: skip
CONTRACT = {"kind", "checkpoint", "train_run", "model", "data", "split", "num_samples",
            "seed", "git", "overrides", "samplers", "oracle", "observable", "calibration", "nll",
            "completion", "completion_pinned"}  # fmt: skip


def compose_cfg(name: str, overrides: list[str]) -> DictConfig:
    with initialize_config_dir(config_dir=str(CONF), version_base="1.3"):
        return compose(name, overrides=overrides)


def common(root: Path, run: Path) -> list[str]:
    return [
        "debug=fast", f"work_dir={root}", f"run_dir={run}", f"data.root={root}/synth",
        "preset.world.n_train=8", "preset.world.n_val=8", "preset.world.n_test=3",
    ]  # fmt: skip


@pytest.fixture(scope="module")
def trained(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, Path]:
    """(world root, checkpoint) of a heatmap model trained for 2 steps, width 1/8."""
    root = tmp_path_factory.mktemp("e2e")
    run = root / "train"
    extra = ["preset.width_mult=0.125", "+trainer.enable_progress_bar=false",
             "+trainer.enable_model_summary=false"]  # fmt: skip
    train(compose_cfg("config", common(root, run) + extra))
    return root, run / "checkpoints" / "last.ckpt"


def run_eval(root: Path, name: str, overrides: list[str]) -> dict[str, Any]:
    run = root / name
    over = common(root, run) + overrides
    out = evaluate(compose_cfg("evaluate", over), over)
    on_disk = json.loads((run / "metrics.json").read_text())
    assert on_disk == json.loads(json.dumps(out))
    return on_disk


def check_sampler_entry(entry: dict[str, Any]) -> None:
    assert set(entry) >= HEADLINE
    for key in HEADLINE:
        assert isinstance(entry[key], float) and math.isfinite(entry[key])
    for curve in ("MR_k", "minFDE_k"):
        assert set(entry[curve]) == {str(k) for k in range(1, 11)}
    mr = [entry["MR_k"][str(k)] for k in range(1, 11)]
    fde = [entry["minFDE_k"][str(k)] for k in range(1, 11)]
    assert all(0.0 <= m <= 1.0 for m in mr)
    assert all(a >= b for a, b in zip(mr, mr[1:], strict=False))  # non-increasing in k
    assert all(a >= b - 1e-9 for a, b in zip(fde, fde[1:], strict=False))


def numpy_metrics(pred: dict[str, np.ndarray], label: str) -> dict[str, float]:
    """Argoverse metrics written out again in numpy from predictions.npz."""
    ok = pred[f"{label}__labelled"]
    traj, prob = pred[f"{label}__traj"][ok], pred[f"{label}__prob"][ok].astype(np.float64)
    fut, curve = pred[f"{label}__future"][ok], pred[f"{label}__curve"][ok]
    rows: dict[str, list[float]] = {}
    for b in range(len(traj)):
        for k in (1, 6):
            keep = np.argsort(-prob[b], kind="stable")[:k]
            fde = np.linalg.norm(traj[b, keep, -1] - fut[b, -1], axis=-1)
            j = int(np.argmin(fde))
            ade = np.linalg.norm(traj[b, keep[j]] - fut[b], axis=-1).mean()
            rows.setdefault(f"minFDE_{k}", []).append(fde[j])
            rows.setdefault(f"minADE_{k}", []).append(ade)
            rows.setdefault(f"MR_{k}", []).append(float(fde[j] > 2.0))
        p = prob[b, keep[j]] / prob[b, keep].sum()
        rows.setdefault("brier_minFDE_6", []).append(fde[j] + (1 - p) ** 2)
        rows.setdefault("p_minFDE_6", []).append(fde[j] + min(-np.log(p), -np.log(0.05)))
        d = np.linalg.norm(curve[b] - fut[b, -1], axis=-1)
        for k in range(1, 11):
            rows.setdefault(f"MR_k@{k}", []).append(float(d[:k].min() > 2.0))
    return {k: float(np.mean(v)) for k, v in rows.items()}


def test_evaluate_all_samplers(trained: tuple[Path, Path]) -> None:
    root, ckpt = trained
    m = run_eval(
        root,
        "eval",
        [
            f"ckpt_path={ckpt}",
            "sampler=all",
            "save_predictions=true",
            "evaluation.exact_curve=true",
        ],
    )
    assert set(m) >= CONTRACT
    assert (m["kind"], m["model"], m["data"], m["split"]) == (
        "evaluation",
        "heatmap",
        "synth",
        "val",
    )
    assert m["train_run"] == str(ckpt.parent.parent) and m["completion"] == "constant_acceleration"
    assert m["num_samples"] == 8 and m["seed"] == 0
    assert set(m["samplers"]) == LABELS and set(m["oracle"]) == set(m["observable"]) == LABELS
    for entry in [*m["samplers"].values(), *m["oracle"].values(), *m["observable"].values()]:
        check_sampler_entry(entry)
    mass = m["heatmap_mass"]  # the heatmap as a distribution (home_lab.metrics.heatmap_mass)
    assert mass["sampler"] == "mr"
    for name in ("mass_near_truth", "mass_near_modes", "background_mass"):
        assert 0.0 <= mass[name]["mean"] <= 1.0 and mass[name]["se"] >= 0.0
    fde0 = dict(m["samplers"]["fde_L0"])
    assert set(fde0.pop("se_vs_mr").values()) == {0.0}  # L = 0 is the MR sampler, scene by scene
    assert fde0 == m["samplers"]["mr"]
    assert m["oracle"]["mr"]["MR_6"] <= m["samplers"]["mr"]["MR_6"]
    for ref in ("oracle", "observable"):  # paired with the model on the same 8 scenes
        for label, entry in m[ref].items():
            model, paired = m["samplers"][label], entry["se_vs_model"]
            assert set(paired) == set(entry["se"])
            for k, se in paired.items():  # |correlation| <= 1 bounds the difference's error
                a, b = model["se"][k], entry["se"][k]
                assert abs(a - b) - 1e-9 <= se <= a + b + 1e-9, (ref, label, k)
    cal = m["calibration"]
    assert len(cal["bins"]) == 11 and sum(cal["count"]) == m["num_labelled"] == 8
    assert math.isfinite(m["nll"]) and m["nll"] > 0
    pred = dict(np.load(root / "eval" / "predictions.npz"))
    for label in ("mr", "fde_L6", "kmeans"):
        ref = numpy_metrics(pred, label)
        got = m["samplers"][label]
        for key, value in ref.items():
            if key.startswith("MR_k@"):
                assert got["MR_k"][key.split("@")[1]] == pytest.approx(value, abs=1e-9)
            else:
                assert got[key] == pytest.approx(value, rel=1e-5, abs=1e-6), key


def last_observed(root: Path, folder: str) -> dict[str, np.ndarray]:
    """City position of the AGENT at its 20th step, from the CSVs."""
    out = {}
    for path in sorted((root / "synth" / folder / "data").glob("*.csv")):
        df = pd.read_csv(path)
        agent = df[df.OBJECT_TYPE == "AGENT"].sort_values("TIMESTAMP")
        out[path.stem] = agent[["X", "Y"]].to_numpy()[19]
    return out


def test_test_split_submissions(trained: tuple[Path, Path]) -> None:
    root, ckpt = trained
    base = [f"ckpt_path={ckpt}", "split=test", "submission.sampler=fde_L4"]
    m = run_eval(root, "sub1", [*base, "submission.format=argoverse1"])
    # the synthetic world publishes its test futures: the test split is scored, with its
    # oracle, and the submission is written all the same
    assert m["num_labelled"] == 3 and m["num_samples"] == 3 and "fde_L4" in m["samplers"]
    assert m["oracle"] is not None and "mr" in m["oracle"]
    with h5py.File(root / "sub1" / "submission_av1.h5", "r") as f:
        rows = f["argoverse_forecasting"][()]
    start = last_observed(root, "test_obs")  # the test split's CSVs (their step 19)
    assert len(start) == 3
    assert rows.shape == (3 * 6 * 30, 4)
    for sid, pos in start.items():
        mine = rows[rows[:, 0] == int(sid)]
        assert len(mine) == 6 * 30 and mine[::30, 3].sum() == pytest.approx(1.0)
        first = mine[::30, 1:3]  # first future point of every trajectory, city frame
        assert np.linalg.norm(first - pos, axis=-1).max() < 5.0
    # an Argoverse 2 submission needs 60-step forecasts (av2-api ChallengeSubmission): refused
    # before the evaluation pass, and nothing is written
    with pytest.raises(ValueError, match=r"argoverse2: its loader takes 60 future steps"):
        run_eval(root, "sub2", [*base, "submission.format=argoverse2"])
    assert not (root / "sub2" / "submission_av2.parquet").exists()


def test_auto_submission_only_where_nothing_is_scoreable(trained: tuple[Path, Path]) -> None:
    """submission.format=auto (the default): a split with futures is scored and no file is
    written; a split without (the Argoverse 1 test layout) gets the data set's submission."""
    root, ckpt = trained
    scored = run_eval(root, "auto1", [f"ckpt_path={ckpt}", "split=test"])
    assert scored["num_labelled"] == 3 and not list((root / "auto1").glob("submission*"))
    blind = [f"ckpt_path={ckpt}", "split=test", f"data.root={root}/blind/synth",
             "data.source.test_futures=false"]  # fmt: skip
    m = run_eval(root, "auto2", blind)
    assert m["num_samples"] == 3 and m["num_labelled"] == 0 and m["rules"] == "argoverse1"
    with h5py.File(root / "auto2" / "submission_av1.h5", "r") as f:
        rows = f["argoverse_forecasting"][()]
    start = last_observed(root / "blind", "test_obs")
    assert rows.shape == (3 * 6 * 30, 4) and set(rows[:, 0].astype(int)) == set(map(int, start))
    # null: never a file
    run_eval(root, "auto3", [*blind, "submission.format=null"])
    assert not list((root / "auto3").glob("submission*"))


def test_constant_velocity_and_bad_options(trained: tuple[Path, Path]) -> None:
    root, _ = trained
    m = run_eval(root, "cv", ["ckpt_path=none", "model=constant_velocity", "train_config=null"])
    assert set(m["samplers"]) == {"constant_velocity"} and m["model"] == "constant_velocity"
    assert m["calibration"] is None and m["nll"] is None
    check_sampler_entry(m["samplers"]["constant_velocity"])
    over = common(root, root / "bad") + ["ckpt_path=none", "model=constant_velocity", "split=dev"]
    with pytest.raises(ValueError, match="split"):
        evaluate(compose_cfg("evaluate", over), over)


def test_test_scenes_scores_a_larger_test_split_of_the_same_world(
    trained: tuple[Path, Path], monkeypatch: pytest.MonkeyPatch
) -> None:
    """``test_scenes=N`` (conf/evaluate.yaml's command, through the entry point): a test-only
    world of N scenes beside the training world, whose first n_test scenes are the training
    world's test split: the same files, and the model's forecasts on them are the same."""
    from home_lab.evaluate import main as evaluate_main

    root, ckpt = trained
    base = [f"ckpt_path={ckpt}", "split=test", "sampler=mr", "save_predictions=true"]
    for name, extra in (("t3", []), ("t5", ["test_scenes=5", "seed=7"])):
        argv = ["home_lab.evaluate", *base, *extra, f"hydra.run.dir={root / name}"]
        monkeypatch.setattr(sys, "argv", argv)  # as `python -m home_lab.evaluate ...` runs
        evaluate_main()
    small = json.loads((root / "t3" / "metrics.json").read_text())
    large = json.loads((root / "t5" / "metrics.json").read_text())
    assert (small["num_labelled"], large["num_labelled"]) == (3, 5)
    assert large["oracle"] is not None and large["overrides"][-2:] == ["test_scenes=5", "seed=7"]
    # the evaluator's seed and the model's (what the report says of a run it reads alone)
    trained_seed = OmegaConf.load(ckpt.parents[1] / "config.yaml").seed
    assert (large["seed"], large["model_seed"]) == (7, trained_seed) and trained_seed != 7
    assert read_run(root / "t5").seed == trained_seed
    world = json.loads((root / "synth-test5" / "world.json").read_text())
    trained_world = json.loads((root / "synth" / "world.json").read_text())
    assert (world["n_train"], world["n_val"], world["n_test"]) == (0, 0, 5)
    assert world["oracle_rollouts"] == trained_world["oracle_rollouts"]  # the training world's
    assert world["oracle_splits"] == ["test"] and (root / "synth-test5" / "cache").is_dir()
    own = sorted((root / "synth" / "test_obs" / "data").glob("*.csv"))
    more = sorted((root / "synth-test5" / "test_obs" / "data").glob("*.csv"))
    assert len(own) == 3 and len(more) == 5
    assert [p.read_bytes() for p in own] == [p.read_bytes() for p in more if p.name in
                                             {q.name for q in own}]  # fmt: skip
    p3, p5 = (np.load(root / n / "predictions.npz") for n in ("t3", "t5"))
    ids3, ids5 = list(p3["mr__seq_id"]), list(p5["mr__seq_id"])
    assert set(ids3) < set(ids5)
    pick = [ids5.index(s) for s in ids3]
    np.testing.assert_allclose(p5["mr__traj"][pick], p3["mr__traj"], atol=1e-5)
    np.testing.assert_allclose(p5["mr__future"][pick], p3["mr__future"])
    # it sizes the test split of a generated world only
    with pytest.raises(ValueError, match=r"test_scenes=5: it sizes the test split; got split=val"):
        run_eval(root, "bad_split", [f"ckpt_path={ckpt}", "split=val", "test_scenes=5"])
    blind = [f"ckpt_path={ckpt}", "split=test", f"data.root={root}/blind/synth",
             "data.source.test_futures=false", "test_scenes=5"]  # fmt: skip
    with pytest.raises(ValueError, match=r"test_scenes=5: data.source must be a generated"):
        run_eval(root, "bad_world", blind)

"""The generated ``reports/README.md``: tables (the paper's three and the Argoverse 2 table),
figures, expectations, oracle, commands."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

from home_lab.reporting.calibration_section import calibration_lines
from home_lab.reporting.cells import (
    cell_se,
    evaluations,
    mean_block,
    metrics_evaluation,
    paper_records,
    pick_runs,
    run_metrics,
    sampler_order,
    scored_evaluations,
    scored_scenes,
    seeds_se,
    sources,
)
from home_lab.reporting.claims import expectations, pct, scale_to_decide
from home_lab.reporting.collect import RunRecord
from home_lab.reporting.curves import learning_lines, scaling_lines
from home_lab.reporting.figures import Figure
from home_lab.reporting.kmeans_section import kmeans_fit_lines, kmeans_power_line
from home_lab.reporting.latex import format_value
from home_lab.reporting.tables import (
    HEATMAP_SWEEPS,
    TableResult,
    finished_runs,
    heatmap_evaluations,
)

ORACLE_KEYS = ("minFDE_1", "MR_1", "minFDE_6", "MR_6")


def _block(ev: RunRecord, group: str, label: str) -> dict:
    found = (ev.metrics.get(group) or {}).get(label)
    return found if isinstance(found, dict) else {}


def oracle_section(records: Sequence[RunRecord]) -> list[str]:
    """Model vs oracle (synthetic world: the best any forecaster can do), per sampler; over
    several seeds, the means (the references are the same world's: equal for every seed)."""
    evs = [e for e in heatmap_evaluations(records) if e.metrics.get("oracle")]
    if not evs:
        return ["No evaluation with oracle numbers (synthetic world, `python -m home_lab.evaluate"
                " ... sampler=all`) was found."]  # fmt: skip
    refs = [r for r in ("observable", "oracle") if all(e.metrics.get(r) for e in evs)]
    head = " / ".join(["model", *refs])
    lines = [
        f"{sources(evs)} (model = HOME-lab heatmap model; the same sampler on "
        "the heatmap of re-simulated futures: oracle = from the full simulator state, "
        "observable = with what the present state does not show (driver parameters, intended "
        "speeds, routes, grants) redrawn per rollout).",
        "",
        "| sampler | " + " | ".join(f"{k} {head}" for k in ORACLE_KEYS) + " |",
        "|---" + "|---:" * len(ORACLE_KEYS) + "|",
    ]
    labels = [x for x in evs[0].metrics.get("samplers") or {}
              if all(x in (e.metrics.get("samplers") or {}) for e in evs)]  # fmt: skip
    for label in sorted(labels, key=sampler_order):
        rows = [mean_block([_block(e, g, label) for e in evs], ORACLE_KEYS)
                for g in ("samplers", *refs)]  # fmt: skip
        cells = [" / ".join(format_value(k, row.get(k)) for row in rows) for k in ORACLE_KEYS]
        lines.append(f"| {label} | " + " | ".join(cells) + " |")
    baselines: dict[tuple[str, ...], list[str]] = {}  # one row for equal numbers (one world)
    for cv in pick_runs(records, "constant_velocity", ()):
        base, _ = run_metrics(cv, "constant_velocity")  # its evaluation, else its val metrics
        if base:
            src = next((e for e in evaluations([cv]) if "constant_velocity" in
                        (e.metrics.get("samplers") or {})), None)  # fmt: skip
            split = src.metrics.get("split", "?") if src is not None else "val"
            values = tuple(format_value(k, base.get(k)) for k in ORACLE_KEYS)
            baselines.setdefault((split, *values), []).append(f"`{cv.label()}`")
    for key, names in baselines.items():
        lines.append(
            f"| constant velocity ({', '.join(names)}; {key[0]}) | " + " | ".join(key[1:]) + " |"
        )
    nll = mean_block([e.metrics for e in evs], ("nll",)).get("nll")
    if nll is not None:
        lines += ["", f"Endpoint NLL under the model's heatmap: {nll:.3f} nats."]
    return lines


#: The issue's goals for the model against the oracle: MR_1 within 15 points, minFDE_6 within
#: 1.5x; each a linear statistic ``model - factor * oracle - offset`` that is met below zero.
GOALS = {"MR_1": (1.0, 0.15), "minFDE_6": (1.5, 0.0)}


def goal_se(pairs: Sequence[tuple[dict, dict]], key: str, factor: float) -> float | None:
    """Standard error of the mean over seeds of ``model - factor * oracle`` on ``key``.

    ``pairs`` holds each evaluation's (model, oracle) blocks of one sampler. Per evaluation the
    scenes' error is ``se_m^2 + f^2 se_o^2 - 2 f cov``, where ``cov`` comes from the paired
    error the evaluator records (``se_vs_model``: ``se_d^2 = se_m^2 + se_o^2 - 2 cov``; missing,
    0: the unpaired bound, larger since a hard scene is hard for both); over seeds
    :func:`~home_lab.reporting.cells.seeds_se`.
    None if an evaluation lacks the model's or the oracle's SE.
    """
    variances, values = [], []
    for model, oracle in pairs:
        se_m = (model.get("se") or {}).get(key)
        se_o = (oracle.get("se") or {}).get(key)
        if se_m is None or se_o is None or key not in model or key not in oracle:
            return None
        se_d = (oracle.get("se_vs_model") or {}).get(key)
        cov = 0.0 if se_d is None else (se_m**2 + se_o**2 - se_d**2) / 2
        variances.append(se_m**2 + factor**2 * se_o**2 - 2 * factor * cov)
        values.append(float(model[key]) - factor * float(oracle[key]))
    return seeds_se(variances, values)


def _goal_verdict(excess: float, se: float) -> str:
    """``excess`` above the goal (< 0: met) against two standard errors."""
    if excess + 2 * se < 0:
        return "met beyond noise"
    if excess - 2 * se > 0:
        return "missed beyond noise"
    return f"within noise of the goal: undecided ({scale_to_decide(excess, se)})"


def gap_lines(
    model: dict, oracle: dict, observable: dict, noise: dict[str, float | None] | None = None
) -> list[str]:
    """The model's distance to the oracle (MR_1 in points, minFDE_6 as a ratio) against the
    goals (:data:`GOALS`), with a verdict where ``noise`` gives a goal statistic's SE
    (:func:`goal_se`), split into the world's share (observable reference - oracle) and the
    model's (model - observable)."""
    keys = ("MR_1", "MR_6", "minFDE_6")
    if not all(k in model and k in oracle for k in keys):
        return []
    se = {k: v for k, v in (noise or {}).items() if v is not None}
    (f1, off1), (f6, _) = GOALS["MR_1"], GOALS["minFDE_6"]
    m1, o1 = float(model["MR_1"]), float(oracle["MR_1"])
    m6, o6 = float(model["minFDE_6"]), float(oracle["minFDE_6"])
    mr1 = f"{100 * (m1 - o1):+.1f} points"
    mr1_goal = f"goal within {100 * off1:g}"
    if "MR_1" in se:
        mr1 += f", 2 SE {200 * se['MR_1']:.1f}"
        mr1_goal += f": {_goal_verdict(m1 - f1 * o1 - off1, se['MR_1'])}"
    fde_goal = f"goal within {f6:g}x"
    if "minFDE_6" in se:
        excess = m6 - f6 * o6
        fde_goal += (
            f": model - {f6:g} x oracle = {excess:+.3f} m, 2 SE {2 * se['minFDE_6']:.3f}, "
            f"{_goal_verdict(excess, se['minFDE_6'])}"
        )
    d_mr1 = 100 * (m1 - o1)
    out = [
        f"- Model against oracle: MR_1 {pct(m1)} vs {pct(o1)} ({mr1}; {mr1_goal}), minFDE_6 "
        f"{m6:.2f} m vs {o6:.2f} m ({m6 / max(o6, 1e-9):.2f}x; {fde_goal}), MR_6 "
        f"{pct(model['MR_6'])} vs {pct(oracle['MR_6'])}."
    ]
    if all(k in observable for k in keys):
        world = 100 * (float(observable["MR_1"]) - float(oracle["MR_1"]))
        out.append(
            f"- Whose gap: the observable reference (the world's rules, the present state, the "
            f"hidden state redrawn) has MR_1 {pct(observable['MR_1'])}, minFDE_6 "
            f"{float(observable['minFDE_6']):.2f} m, MR_6 {pct(observable['MR_6'])}. Of the "
            f"{d_mr1:+.1f} MR_1 points, {world:+.1f} are what the present state does not show "
            f"(the world's) and {d_mr1 - world:+.1f} the model's (a model that reads the drivers "
            "from their history can go below the observable reference)."
        )
    return out


def diagnostics(records: Sequence[RunRecord]) -> list[str]:
    """Numbers that tell noise, model and data apart when a claim does not show; over several
    seeds, their means, the seeds' spread in the noise and each seed's headline numbers."""
    runs = pick_runs(records, "heatmap", HEATMAP_SWEEPS)
    evs = scored_evaluations(runs)  # heatmap_evaluations(records), with the runs kept
    if not evs:
        return ["No heatmap evaluation: nothing to diagnose."]
    n = scored_scenes(evs[0])
    keys = ("MR_1", "MR_6", "minFDE_6")
    per_seed = [_block(e, "samplers", "mr") for e in evs]
    mr = mean_block(per_seed, keys)
    lines = [f"{sources(evs)}:", ""]
    if n and "MR_6" in mr:
        p = mr["MR_6"]
        if len(evs) == 1:  # the evaluation's own SE; older runs: binomial
            recorded = (per_seed[0].get("se") or {}).get("MR_6")
            se = float(recorded) if recorded is not None else (p * (1 - p) / n) ** 0.5
            what = f"{n} scenes, so MR_6 = {pct(p)} has"
        else:  # the mean over seeds: the scenes' noise and the spread between training runs
            se = cell_se(runs, "mr", "MR_6") or (p * (1 - p) / n) ** 0.5  # shared scenes
            what = f"{n} scenes and {len(evs)} seeds, so their mean MR_6 = {pct(p)} has"
        lines.append(
            f"- Sampling noise: {what} a standard error of {100 * se:.1f} points; differences "
            f"between samplers under about {200 * se:.1f} points are within noise (they share "
            "the scenes, so this is conservative)."
        )
    oracle = mean_block([_block(e, "oracle", "mr") for e in evs], keys)
    observable = mean_block([_block(e, "observable", "mr") for e in evs], keys)
    if "MR_1" in oracle and "MR_6" in oracle and "MR_6" in mr:
        easy = oracle["MR_1"] < 0.3
        lines.append(
            f"- Multimodality of the world: the oracle (MR sampler on the re-simulated "
            f"futures) has MR_1 = {pct(oracle['MR_1'])} and MR_6 = {pct(oracle['MR_6'])}; on "
            "Argoverse 1 even the best models have MR_1 near 50-60% (the paper's tables). "
            + (
                "An oracle MR_1 this small means one endpoint covers most futures: the world "
                "is not very multimodal, which leaves the K = 6 samplers little to win over "
                "each other."
                if easy
                else "One endpoint misses a good share of the futures that six cover: the "
                "K = 6 samplers have modes to find."
            )
        )
        pairs = [(m, _block(e, "oracle", "mr")) for m, e in zip(per_seed, evs, strict=True)]
        noise = {k: goal_se(pairs, k, f) for k, (f, _) in GOALS.items()}
        lines += gap_lines(mr, oracle, observable, noise)
    if len(evs) > 1 and all(all(k in b for k in keys) for b in per_seed):
        each = "; ".join(
            f"seed {e.seed}: MR_1 {pct(b['MR_1'])}, MR_6 {pct(b['MR_6'])}, minFDE_6 "
            f"{float(b['minFDE_6']):.2f} m"
            for e, b in zip(evs, per_seed, strict=True)
        )
        lines.append(f"- Each seed (MR sampler): {each}.")
    masses = [e.metrics["heatmap_mass"] for e in evs if e.metrics.get("heatmap_mass")]
    if masses:
        parts = ("mass_near_truth", "mass_near_modes", "background_mass")
        share = mean_block([{k: m[k]["mean"] for k in parts if k in m} for m in masses], parts)
        lines.append(
            "- The heatmap as a distribution (mean over scenes): "
            f"{pct(share.get('mass_near_truth'))} of its mass within 2 m of the true endpoint, "
            f"{pct(share.get('mass_near_modes'))} "
            f"within 2 m of its {masses[0].get('sampler', 'mr')} endpoints, "
            f"{pct(share.get('background_mass'))} farther than 5 m from both (background: what "
            "pulls KMeans centroids off the modes)."
        )
    lines += learning_lines(records) + scaling_lines(records)
    return lines + [line for e in evs for line in kmeans_fit_lines(e)]


def _portable(override: str) -> str:
    """``key=/abs/path`` under the working directory -> ``key=relative/path``."""
    key, sep, value = override.partition("=")
    path = Path(value)
    if sep and path.is_absolute():
        try:
            return f"{key}={path.relative_to(Path.cwd())}"
        except ValueError:
            return override
    return override


def run_command(run: RunRecord) -> str:
    """The command that made a run (its entry point and recorded overrides)."""
    entry = "home_lab.evaluate" if run.kind == "evaluation" else "home_lab.train"
    return f"python -m {entry} " + " ".join(_portable(o) for o in run.overrides)


def _commands(runs: Sequence[Sequence[RunRecord]]) -> list[str]:
    seen: list[str] = []
    for row in runs:
        for run in row:
            for r in (run, *run.evaluations):
                cmd = f"`{run_command(r)}`"
                if cmd not in seen:
                    seen.append(cmd)
    return [f"  - {c}" for c in seen] or ["  - (no runs found)"]


def failures(records: Sequence[RunRecord]) -> list[str]:
    """One line per failed or incomplete run, with the reason."""
    bad = [r for r in records if not r.ok]
    if not bad:
        return ["None: every run found has its metrics.json."]
    return [f"- `{r.label()}` ({r.sweep or 'no sweep'}, {r.model}): {r.status}: {r.error}"
            for r in bad]  # fmt: skip


def protocol_line(result: TableResult) -> str:
    """Which split the table's cells were scored on, which checkpoint they took and on how
    many scenes: the evaluation each row's cells read (:func:`metrics_evaluation`; a val
    evaluation that only fitted the calibration is not one of them)."""
    seen = set()
    for spec, unit in finished_runs(result):
        rec = unit if unit.kind == "evaluation" else metrics_evaluation(unit, spec.sampler)
        if rec is None or not rec.metrics:
            seen.add("the val split (the training run's own validation metrics)")
            continue
        ckpt = Path(str(rec.metrics.get("checkpoint", ""))).name
        last = ckpt == "last.ckpt"
        which = "the last checkpoint" if last else "the checkpoint chosen on val"
        if unit.model == "constant_velocity":
            which = "no checkpoint: constant velocity"
        scenes = scored_scenes(rec)
        of = f" of {scenes:,} scenes" if scenes else ""  # (test_scenes: more than n_test)
        seen.add(f"the {rec.metrics.get('split', '?')} split ({which}){of}")
    if not seen:
        return "Scored on: nothing yet (no finished run)."
    return "Scored on: " + "; ".join(sorted(seen)) + "."


def scale_lines(records: Sequence[RunRecord]) -> list[str]:
    """What the runs' presets set (sizes in metres and pixels), one line per distinct scale. A
    run that sets only part of another's line (a regression or completion run has no target
    sigma) adds no line of its own. A warning names a preset whose runs of one model (the
    seeds a table cell averages) differ in their settings, and what differs (constant velocity,
    which learns nothing, is not compared); another model's (the completion model) may train
    its own epochs. Constant velocity's settings are listed only where it is all there is."""
    train = [r for r in records if r.kind == "train" and r.scale]
    learned = [r for r in train if getattr(r, "model", None) != "constant_velocity"]

    def parts(scale: str) -> tuple[str, set[str]]:
        preset, _, rest = scale.partition(": ")
        return preset, set(rest.split(", "))

    def distinct(found: set[str]) -> list[str]:
        """``found`` less the scales that another of them covers."""
        return sorted(s for s in found if not any(
            o != s and parts(o)[0] == parts(s)[0] and parts(s)[1] <= parts(o)[1] for o in found
        ))  # fmt: skip

    scales = distinct({str(r.scale) for r in learned or train})
    if not scales:
        return []
    lines = ["Scale of the runs (what the preset sets; physical sizes keep their meaning in "
             "metres across presets):", "", *(f"- {s}" for s in scales), ""]  # fmt: skip
    by_model: dict[str, list[RunRecord]] = {}
    for r in learned:  # constant velocity learns nothing: its epochs are moot
        by_model.setdefault(str(getattr(r, "model", None)), []).append(r)
    mixed: dict[str, list[str]] = {}  # preset -> what differs, model by model
    for model, runs in sorted(by_model.items()):
        found = distinct({str(r.scale) for r in runs})
        for preset in sorted({parts(s)[0] for s in found}):
            own = [s for s in found if parts(s)[0] == preset]
            if len(own) < 2:
                continue
            common = set.intersection(*(parts(s)[1] for s in own))
            each = []
            for scale in own:
                who = [r for r in runs if str(r.scale) == scale]
                names = ", ".join(f"`{r.label()}`" for r in who if hasattr(r, "label"))
                diff = ", ".join(sorted(parts(scale)[1] - common))
                count = f"{len(who)} run" + ("s" if len(who) > 1 else "")
                each.append(f"{diff} ({names or count})")
            mixed.setdefault(preset, []).append(f"{model}: " + " against ".join(each))
    for preset, what in mixed.items():
        lines += [f"**Runs of {preset} were trained with different settings** ("
                  f"{'; '.join(what)}): a table cell averages the seeds it has whatever their "
                  "settings, so rerun the odd ones before reading a mean.", ""]  # fmt: skip
    return lines


def render_readme(
    tables: dict[str, TableResult],
    markdown: dict[str, str],
    figures: Sequence[Figure],
    records: Sequence[RunRecord],
    report_cmd: str,
    code_version: str,
    out: Path,
) -> str:
    """The whole README text."""
    lines = [
        "# HOME-lab report",
        "",
        f"Generated by `{report_cmd}` (code {code_version}) from the runs' `metrics.json`,",
        "configs and CSV logs only; do not edit. Miss rates in percent in tables, distances in m.",
        "Each cell of the paper's tables is ours / the paper's value (Argoverse 1; the paper's",
        "Table I is on its test set, Tables II and III on val; the split and checkpoint of ours",
        "are named under each table). The Argoverse 2 table (`table_av2`, the AV2 leaderboard",
        "layout) has no paper values: it names the data of each row (the synthetic world or",
        "real AV2) and lists published AV2 validation numbers (real data) in their own rows.",
        "Each table names its metric rules (Argoverse 1 or 2); runs under other rules are",
        "refused. Missing cells (--) say why below their table.",
        "",
        *scale_lines(records),
        "## What the paper leads us to expect, measured",
        "",
        *expectations(tables, paper_records(records)),
        "",
    ]
    for name, result in tables.items():
        lines += [
            f"## {result.spec.layout.caption}",
            "",
            f"LaTeX: [`{name}.tex`]({name}.tex). Runs behind it:",
            *_commands(result.runs),
            "",
            protocol_line(result),
            "",
            *([line, ""] if (line := kmeans_power_line(result)) else []),
            markdown[name],
            "",
        ]
    paper = paper_records(records)  # the sections below read Argoverse 1-rules runs only
    lines += ["## Synthetic world: model against the oracle", "", *oracle_section(paper), ""]
    lines += ["## Calibrated endpoint probabilities", "", *calibration_lines(paper), ""]
    lines += ["## Diagnostics", "", *diagnostics(paper), ""]
    lines += ["## Figures", ""]
    for fig in figures:
        if fig.path is not None:
            rel = fig.path.relative_to(out) if fig.path.is_relative_to(out) else fig.path
            lines += [f"### {fig.name}", "", f"![{fig.name}]({rel})", ""]
            if fig.runs:
                lines.append("From: " + ", ".join(f"`{r}`" for r in fig.runs))
        else:
            lines += [f"### {fig.name}", "", f"Missing: {fig.note}"]
        if fig.path is not None and fig.note:
            lines += ["", f"Note: {fig.note}"]
        lines.append("")
    lines += ["## Failed or incomplete runs", "", *failures(records), ""]
    return "\n".join(lines)

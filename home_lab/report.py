r"""Write the report: ``python -m home_lab.report [key=value ...]`` (``conf/report.yaml``).

Examples (``--help`` lists the options)::

    python -m home_lab.report                    # = runs=[multirun,runs] out=reports
    python -m home_lab.report runs=[multirun,runs] out=reports qualitative=false
    python -m home_lab.report runs=multirun out=reports scenes=[0,1] \
        qualitative_scene=tests/fixtures/av2_sample/0a1e6f0a-1817-4a98-b02e-db8c9327d151

Builds ``out/table2_output.tex``, ``out/table3_sampling.tex``, ``out/table1.tex`` (the paper's
layout, then the paper's values; Argoverse 1 metric rules), ``out/table_av2.tex`` (the
Argoverse 2 leaderboard layout and its rules, published AV2 validation numbers beside ours),
``out/fig_*.png`` and ``out/README.md`` from the runs'
``metrics.json`` files (:func:`home_lab.reporting.build.build_report`). ``pack=true`` also
copies what it read of each finished run to ``out/runs/`` (no checkpoints or data), from
which ``runs=<out>/runs`` rebuilds it on any clone (:mod:`home_lab.reporting.pack`).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

import hydra
from hydra.core.hydra_config import HydraConfig
from omegaconf import MISSING, DictConfig, OmegaConf
from omegaconf.errors import OmegaConfBaseException

from home_lab.config import CONFIG_DIR
from home_lab.reporting.build import Report, build_report
from home_lab.reporting.collect import RunRecord, collect_runs
from home_lab.reporting.pack import pack_runs

#: The configs (absolute: Hydra reads a relative config_path as a package when ``main`` is
#: called in-process instead of as ``python -m``).
CONFIGS = Path(CONFIG_DIR)


@dataclass
class ReportOptions:
    """The types of ``conf/report.yaml`` (its values are the defaults)."""

    runs: list[str] = MISSING
    out: str = MISSING
    qualitative: bool = MISSING
    scenes: list[int] = MISSING
    qualitative_scene: str | None = MISSING
    pack: bool = MISSING


def options(cfg: DictConfig) -> ReportOptions:
    """``cfg`` checked against :class:`ReportOptions` (one run folder or scene index may be
    given without brackets); a wrong type or unknown key raises a ValueError naming the key."""
    raw: Any = OmegaConf.to_container(cfg, resolve=True)
    for key in ("runs", "scenes"):
        if key in raw and not isinstance(raw[key], list):
            raw[key] = [raw[key]]
    try:
        opts = OmegaConf.to_object(OmegaConf.merge(OmegaConf.structured(ReportOptions), raw))
    except OmegaConfBaseException as exc:
        raise ValueError(f"home_lab.report: bad option: {exc}") from exc
    assert isinstance(opts, ReportOptions)
    if opts.qualitative_scene is not None and not Path(opts.qualitative_scene).is_dir():
        raise ValueError(
            f"home_lab.report: qualitative_scene must be an Argoverse 2 scenario folder, "
            f"got {opts.qualitative_scene!r} (not a folder)"
        )
    return opts


def report(opts: ReportOptions, command: str = "python -m home_lab.report") -> Report:
    """Build the report ``opts`` asks for and print what was written.

    Args:
        opts: the options.
        command: the command recorded in the README.
    """
    roots, packed_dir = [Path(p) for p in opts.runs], Path(opts.out) / "runs"
    if opts.pack:  # a conflict stops the report before it replaces the one in ``out``
        planned = pack_runs(collect_runs(roots), roots, packed_dir, dry_run=True)
        if planned.conflicts:
            print(f"{planned.summary()}\nnothing written to {opts.out}")
            raise SystemExit(1)
    result = build_report(
        roots,
        Path(opts.out),
        with_qualitative=opts.qualitative,
        scenes=opts.scenes,
        report_cmd=command,
        qualitative_scene=None if opts.qualitative_scene is None else Path(opts.qualitative_scene),
    )
    n_runs, n_tables = len(result.records), len(result.tables)
    print(f"wrote {result.readme} and {n_tables} tables from {n_runs} runs")
    for fig in result.figures:
        print(f"  {fig.name}: {fig.path or 'missing: ' + str(fig.note)}")
    if opts.pack:
        packed = pack_runs(result.records, roots, packed_dir)
        print(packed.summary())
        if packed.conflicts:
            raise SystemExit(1)
        if packed.copied or packed.kept:  # again, each run read where a clone has it
            result = build_report(
                [], Path(opts.out), opts.qualitative, report_cmd=command,
                records=_as_packed(result, packed_dir),
                drawn=next((f for f in result.figures if f.name == "qualitative"), None),
            )  # fmt: skip
            print(f"rewrote {result.readme} from the runs packed in {packed_dir}")
    return result


def _as_packed(first: Report, packed_dir: Path) -> list[RunRecord]:
    """The runs of ``packed_dir``, and those of ``first`` that were not packed (unfinished,
    failed: the report says so)."""
    inside = packed_dir.resolve()
    left = [r for r in first.records if not r.ok and inside not in r.path.resolve().parents]
    return collect_runs([packed_dir]) + left


@hydra.main(version_base="1.3", config_path=CONFIG_DIR, config_name="report")
def main(cfg: DictConfig) -> None:
    """Entry point: the report of ``conf/report.yaml`` with the command-line overrides."""
    overrides = list(HydraConfig.get().overrides.task)
    report(options(cfg), " ".join(["python -m home_lab.report", *overrides]))


if __name__ == "__main__":
    main()

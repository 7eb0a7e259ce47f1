"""Write the report: ``python -m home_lab.report [runs=multirun,runs] [out=reports]``.

Options (``key=value``):

* ``runs``: comma-separated folders holding run directories (default ``multirun,runs``);
* ``out``: report folder (default ``reports``);
* ``qualitative``: ``true`` (default) or ``false``, draw the qualitative panels;
* ``scenes``: comma-separated validation scene indices of those panels (default ``0,1,2``).

Builds ``out/table2_output.tex``, ``out/table3_sampling.tex``, ``out/table1.tex`` (the paper's
layout, then the paper's values), ``out/fig_*.png`` and ``out/README.md`` from the runs'
``metrics.json`` files (see :mod:`home_lab.reporting`).
"""

from __future__ import annotations

import sys
from collections.abc import Sequence
from pathlib import Path

from home_lab.reporting.build import Report, build_report

OPTIONS = ("runs", "out", "qualitative", "scenes")


def parse_args(argv: Sequence[str]) -> dict[str, str]:
    """``key=value`` arguments -> dict; unknown keys raise a ValueError naming the choices."""
    args = {"runs": "multirun,runs", "out": "reports", "qualitative": "true", "scenes": "0,1,2"}
    for arg in argv:
        key, sep, value = arg.partition("=")
        if not sep or key not in OPTIONS:
            raise ValueError(
                f"home_lab.report: expected key=value with key in {OPTIONS}, got {arg!r}"
            )
        args[key] = value
    if args["qualitative"].lower() not in ("true", "false"):
        raise ValueError(
            f"home_lab.report: qualitative must be true or false, got {args['qualitative']!r}"
        )
    return args


def main(argv: Sequence[str] | None = None) -> Report:
    argv = list(sys.argv[1:] if argv is None else argv)
    args = parse_args(argv)
    roots = [Path(p) for p in args["runs"].strip("[]").split(",") if p]
    try:
        scenes = [int(s) for s in args["scenes"].strip("[]").split(",") if s]
    except ValueError as exc:
        raise ValueError(
            f"home_lab.report: scenes must be integers, got {args['scenes']!r}"
        ) from exc
    report = build_report(
        roots,
        Path(args["out"]),
        with_qualitative=args["qualitative"].lower() == "true",
        scenes=scenes,
        report_cmd=" ".join(["python -m home_lab.report", *argv]),
    )
    print(f"wrote {report.readme} and {len(report.tables)} tables from {len(report.records)} runs")
    for fig in report.figures:
        print(f"  {fig.name}: {fig.path or 'missing: ' + str(fig.note)}")
    return report


if __name__ == "__main__":
    main()

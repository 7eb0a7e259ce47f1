"""LaTeX rendering of report tables: number formats, bold best values, missing cells.

Every metric of the paper's tables is lower-is-better; the best value of each column (after
rounding to the printed precision, so printed ties are all bold) is set in ``\\textbf``.
Missing cells print as ``--``. Miss rates are printed in percent, as in the paper.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

MISSING = "--"


@dataclass(frozen=True)
class Layout:
    """The fixed parts of one table in the paper's layout.

    Attributes:
        caption: the table caption.
        label: the LaTeX label.
        col_spec: the tabular column spec, e.g. ``"l|c|c c|c c"``.
        header: header rows, each a full LaTeX row without the trailing ``\\\\``.
        keys: metric keys of the value columns (``MR_*`` keys print in percent).
    """

    caption: str
    label: str
    col_spec: str
    header: tuple[str, ...]
    keys: tuple[str, ...]


def is_rate(key: str) -> bool:
    """Miss-rate keys (fractions in metrics.json, percent in tables)."""
    return key.startswith("MR")


def format_value(key: str, value: float | None) -> str:
    """The printed text of one value: distances with 2 decimals, miss rates in % with 1."""
    if value is None:
        return MISSING
    return f"{100.0 * value:.1f}" if is_rate(key) else f"{value:.2f}"


def escape(text: str) -> str:
    """Escape LaTeX special characters of plain text (used in row labels and notes)."""
    out = text.replace("\\", r"\textbackslash{}")
    for ch in "&%$#_{}":
        out = out.replace(ch, "\\" + ch)
    return out.replace("~", r"\textasciitilde{}").replace("^", r"\textasciicircum{}")


def bold_best(texts: list[list[str]]) -> list[list[str]]:
    """Bold the smallest printed value of each column (all of them on printed ties)."""
    if not texts:
        return texts
    out = [list(r) for r in texts]
    for c in range(len(texts[0])):
        numbers = [float(r[c]) for r in texts if r[c] != MISSING]
        if not numbers:
            continue
        best = min(numbers)
        for r, row in enumerate(texts):
            if row[c] != MISSING and float(row[c]) == best:
                out[r][c] = rf"\textbf{{{row[c]}}}"
    return out


def tabular(
    layout: Layout,
    heads: Sequence[Sequence[str]],
    values: Sequence[Sequence[float | None]],
    bold: bool = True,
) -> str:
    """One ``table`` environment: ``heads`` (escaped label cells) + formatted ``values``."""
    texts = [[format_value(k, v) for k, v in zip(layout.keys, row, strict=True)] for row in values]
    if bold:
        texts = bold_best(texts)
    lines = [
        r"\begin{table}[t]",
        r"\centering",
        rf"\caption{{{layout.caption}}}",
        rf"\label{{{layout.label}}}",
        rf"\begin{{tabular}}{{{layout.col_spec}}}",
        r"  \hline",
        *(f"  {h} \\\\" for h in layout.header),
        r"  \hline",
    ]
    for head, row in zip(heads, texts, strict=True):
        lines.append("  " + " & ".join([*head, *row]) + r" \\")
    lines += [r"  \hline", r"\end{tabular}", r"\end{table}"]
    return "\n".join(lines)


def comment_block(lines: Sequence[str]) -> str:
    """Lines as a LaTeX comment block (each line prefixed with ``% ``)."""
    return "\n".join("% " + line.replace("\n", " ") for line in lines)

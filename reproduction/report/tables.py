"""The one Markdown-table writer every report uses (issue 25).

Every table in every report (the figures' diffs, the extensions, the ablations, the verdict map,
fall probability, transfer, engine gap, the cross-check, the pendulum check) is written by
:func:`markdown_table`, so that their format cannot drift apart: one header line, one separator
of ``---`` per column, one line per row, each cell padded by one space on either side::

    | a | b |
    |---|---|
    | 1 | 2 |

The writer does not format numbers: each cell is written as ``str(cell)``, so the caller decides
the digits. A row with a different number of cells than the header is an error, not a table
that renders with a column missing.
"""
from __future__ import annotations

from typing import Iterable, Sequence


def _line(cells: Sequence[object]) -> str:
    return "| " + " | ".join(str(c) for c in cells) + " |"


def markdown_table(header: Sequence[str], rows: Iterable[Sequence[object]]) -> list[str]:
    """The lines of a Markdown table: ``header``, the separator, then one line per row.

    An empty cell (``""``) is written as two spaces between its bars. Raises ValueError when a
    row does not have exactly one cell per header column (the message names the row).
    """
    n = len(header)
    if n == 0:
        raise ValueError("a Markdown table needs at least one column")
    lines = [_line(header), "|" + "---|" * n]
    for i, row in enumerate(rows):
        cells = list(row)
        if len(cells) != n:
            raise ValueError(f"table row {i} has {len(cells)} cells, the header has {n}: {cells!r}")
        lines.append(_line(cells))
    return lines


def demote_headings(lines: Iterable[str]) -> list[str]:
    """A report's ``##`` sections as ``####``, to sit inside a section of the docs."""
    return [line.replace("## ", "#### ", 1) if line.startswith("## ") else line for line in lines]

"""Markdown tables and the results.md file of a study."""

from __future__ import annotations

import os
from collections.abc import Iterable, Sequence
from pathlib import Path
from typing import Any

from robomodel.files import atomic_write

__all__ = ["markdown_row", "markdown_table", "write_markdown"]


def markdown_row(cells: Iterable[Any]) -> str:
    """One row of a Markdown table: ``| a | b |``."""
    return "| " + " | ".join(str(c) for c in cells) + " |"


def markdown_table(header: Sequence[str], rows: Iterable[Iterable[Any]]) -> list[str]:
    """The lines of a Markdown table: the header, its rule, one line per row."""
    return [markdown_row(header), "|---" * len(header) + "|", *map(markdown_row, rows)]


def write_markdown(
    path: str | os.PathLike[str], text: str | Sequence[str], figures: Sequence[str] = ()
) -> Path:
    """Write a study's Markdown report to ``path`` atomically; return the path.

    Parameters
    ----------
    path : path
        The file (its folder is created if need be).
    text : str or sequence of str
        The report, or its lines (joined by newlines, with a final one).
    figures : sequence of str
        Figure files beside ``path`` to show after the text, one image link each.

    Notes
    -----
    Readers (the HTML report, a rerun) see the old file or the new one,
    never half of one.
    """
    if not isinstance(text, str):
        lines = list(text)
        if figures:
            lines += ["", *[f"![{f}]({f})" for f in figures], ""]
        text = "\n".join(lines) + "\n"
    elif figures:
        raise TypeError("figures are appended to the lines of a report, not to a finished text")
    path = Path(path)
    with atomic_write(path, binary=False) as fh:
        fh.write(text)
    return path

"""What the studies' reports share, and the HTML page of results folders.

* :func:`fmt`: numbers for tables, with one rule for None, NaN and infinity;
* :func:`select`, :func:`values`, :func:`first`: records by their fields;
* :func:`markdown_table`, :func:`markdown_row`, :func:`write_markdown`: tables
  and the results.md file;
* :func:`pyplot`, :func:`save_figure`, :func:`file_stem`: figures drawn
  without a display and saved atomically;
* :func:`build_report`: one self-contained HTML page from results folders
  (:mod:`robomodel.bench.report.html`).

matplotlib is imported only when a figure is drawn.
"""

from __future__ import annotations

from robomodel.bench.report.figures import file_stem, pyplot, save_figure
from robomodel.bench.report.formatting import fmt
from robomodel.bench.report.html import (
    MAX_FIGURE_BYTES,
    MAX_MARKDOWN_BYTES,
    MAX_SPEC_BYTES,
    build_report,
)
from robomodel.bench.report.markdown import markdown_row, markdown_table, write_markdown
from robomodel.bench.report.records import first, select, values

__all__ = [
    "MAX_FIGURE_BYTES",
    "MAX_MARKDOWN_BYTES",
    "MAX_SPEC_BYTES",
    "build_report",
    "file_stem",
    "first",
    "fmt",
    "markdown_row",
    "markdown_table",
    "pyplot",
    "save_figure",
    "select",
    "values",
    "write_markdown",
]

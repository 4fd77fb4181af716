"""What the studies' figures share: matplotlib without a display, PNGs saved atomically."""

from __future__ import annotations

import os
import re
from pathlib import Path
from types import ModuleType
from typing import Any

from robomodel.files import atomic_write

__all__ = ["file_stem", "pyplot", "save_figure"]


def pyplot() -> ModuleType:
    """``matplotlib.pyplot`` on the Agg backend, which draws PNGs without a display.

    Import matplotlib through here (``plt = pyplot()``) so that a study's
    figures can be drawn on a headless machine or in a worker.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def save_figure(fig: Any, path: str | os.PathLike[str], *, dpi: int) -> Path:
    """Save ``fig`` as a PNG at ``path`` atomically, close it, and return the path.

    A reader (the HTML report, an image viewer) never sees half a PNG; the
    bytes are those ``fig.savefig(path, dpi=dpi)`` writes.
    """
    path = Path(path)
    try:
        with atomic_write(path) as fh:
            fig.savefig(fh, format="png", dpi=dpi)
    finally:
        pyplot().close(fig)
    return path


def file_stem(dataset: str) -> str:
    """A file-name part for a data set: its name, or the stem of a ``--data`` file's path.

    A path used as is would put the figure beside the data (an absolute path
    replaces the folder it is joined to).
    """
    stem = Path(dataset).stem if ("/" in dataset or "." in dataset) else dataset
    return re.sub(r"[^A-Za-z0-9_.-]+", "-", stem) or "data"

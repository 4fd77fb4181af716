"""Named exceptions of robomodel.

Every error that bad input can cause is one of these, and its message says
what is wrong and where (file, field, row), so a user can fix the input
without reading a traceback.
"""

from __future__ import annotations

from pathlib import Path

__all__ = [
    "ChecksumError",
    "ConfigError",
    "DataError",
    "ModelError",
    "RobomodelError",
]


class RobomodelError(Exception):
    """Base class of every error robomodel raises on purpose."""


class DataError(RobomodelError, ValueError):
    """Input data is malformed: wrong shape, non-finite, out of order, truncated.

    Parameters
    ----------
    message
        What is wrong.
    file, field, row
        Where it is wrong, when known: the file path, the field (column or
        array name) and the first bad row (0-based).
    """

    def __init__(
        self,
        message: str,
        *,
        file: str | Path | None = None,
        field: str | None = None,
        row: int | None = None,
    ) -> None:
        self.file = None if file is None else str(file)
        self.field = field
        self.row = row
        where = []
        if self.file is not None:
            where.append(f"file {self.file!r}")
        if field is not None:
            where.append(f"field {field!r}")
        if row is not None:
            where.append(f"row {row}")
        self.reason = message
        super().__init__(f"{message} ({', '.join(where)})" if where else message)


class ChecksumError(DataError):
    """A bundled or downloaded file does not match its recorded SHA-256."""


class ConfigError(RobomodelError, ValueError):
    """A hyperparameter, option or benchmark spec is invalid."""


class ModelError(RobomodelError, RuntimeError):
    """A model is used wrongly: not fitted, wrong input width, broken state."""

"""Selecting a study's records by their fields."""

from __future__ import annotations

from collections.abc import Iterable, Mapping
from typing import Any

__all__ = ["first", "select", "values"]

Record = Mapping[str, Any]


def select(records: Iterable[Record], /, **match: Any) -> list[Record]:
    """The records whose fields equal every value in ``match``, in their order.

    A field that a record lacks reads as ``None``, so ``joint=None`` selects
    the records without a joint (the joint-averaged ones).

    Examples
    --------
    >>> rows = [{"learner": "ls", "metric": "nmse", "value": 0.5},
    ...         {"learner": "gp", "metric": "nmse", "joint": "q1", "value": 0.2}]
    >>> [r["learner"] for r in select(rows, metric="nmse", joint=None)]
    ['ls']
    """
    return [r for r in records if all(r.get(k) == v for k, v in match.items())]


def values(records: Iterable[Record], /, **match: Any) -> list[Any]:
    """The ``value`` field of every record that :func:`select` selects."""
    return [r["value"] for r in select(records, **match)]


def first(records: Iterable[Record], /, **match: Any) -> Record | None:
    """The first record that :func:`select` would select, or ``None``."""
    return next((r for r in records if all(r.get(k) == v for k, v in match.items())), None)

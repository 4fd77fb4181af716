"""Numbers as the studies' tables print them."""

from __future__ import annotations

import math
from numbers import Real

__all__ = ["fmt"]

#: Magnitudes printed in ``g`` notation by default; smaller and larger ones in ``e`` notation.
FIXED_RANGE = (1e-2, 1e4)


def fmt(
    value: float | None,
    digits: int = 3,
    *,
    fixed_range: tuple[float, float] | None = FIXED_RANGE,
) -> str:
    """A number for a Markdown table, with ``digits`` significant digits.

    The rule for what is not a plain number, the same in every study:
    ``None`` and NaN print ``-`` (no value), infinity prints ``inf`` or
    ``-inf`` (a value that overflowed, e.g. a diverged rollout). An integer is
    a number like any other (1788 prints ``1.79e+03``): a count that must
    print whole is formatted by the table itself.

    Parameters
    ----------
    value : float, int or None
        The number (numpy scalars too).
    digits : int
        Significant digits.
    fixed_range : (float, float) or None
        Magnitudes in ``[low, high)`` and zero print in ``g`` notation, the
        others in ``e`` notation (``0.0123``, ``1.23e-03``); ``None`` prints
        every value in ``g`` notation (which switches to ``e`` on its own
        below 1e-4 and from ``10**digits`` up).

    Returns
    -------
    str
        The text of the table cell.
    """
    if value is None:
        return "-"
    if not isinstance(value, Real):
        raise TypeError(f"fmt formats numbers, not {type(value).__name__}")
    v = float(value)
    if math.isnan(v):
        return "-"
    if math.isinf(v):
        return "inf" if v > 0 else "-inf"
    if v == 0:
        return "0"
    if fixed_range is not None and not fixed_range[0] <= abs(v) < fixed_range[1]:
        return f"{v:.{digits - 1}e}"
    return f"{v:.{digits}g}"

"""Numeric input checked at a boundary: real, finite float64 arrays or a named DataError.

Robots, plants, controllers and environments all take joint values and
torques from their callers; a NaN, an inf or a complex number in them would
come out as NaN poses and torques (and a cast to float64 would drop an
imaginary part without a word). :func:`finite_array` is the one check they
share, kept at the bottom of the package so that every layer may use it.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from robomodel.errors import DataError

__all__ = ["finite_array"]

_sum = np.add.reduce  # the ufunc itself: ndarray.sum adds a Python-level wrapper
_F64 = np.dtype(np.float64)
_isfinite = math.isfinite


def _all_finite(a: np.ndarray) -> bool:
    """Whether float64 ``a`` holds no NaN and no inf.

    One reduction decides: NaN and inf survive a sum and a sum of squares;
    only huge finite values (above 1e154 squared, 1e308 summed) overflow to
    inf too, and the exact test then clears them (with numpy's overflow
    warning). A BLAS dot product is the cheapest reduction of one
    configuration, a third of ``np.isfinite(a).all()`` on 7 joints.
    """
    fast = a.dot(a) if a.ndim == 1 else _sum(a, axis=None)
    return _isfinite(fast) or bool(np.isfinite(a).all())


def finite_array(value: Any, field: str, who: str = "") -> np.ndarray:
    """``value`` as a float64 array; a DataError naming ``field`` unless it is real and finite.

    Refused: complex values (a cast would drop the imaginary part), strings,
    booleans and other non-numbers, NaN and inf. The error names the first bad
    row of a 2-D batch and the first bad column; ``who`` prefixes the message
    (the robot's or the controller's name). A float64 array is returned as it
    is, not copied.

    Parameters
    ----------
    value : array-like
        The numbers, of any shape.
    field : str
        What they are (``"q"``, ``"tau"``, ``"reference.q"``), for the error.
    who : str, default=""
        Who checks them (a robot's or a controller's name), for the error.

    Returns
    -------
    ndarray of float64, the shape of ``value``

    Raises
    ------
    DataError
        With ``field`` and, in a 2-D batch, the first bad ``row``.

    Examples
    --------
    >>> finite_array([1, 2], "q").tolist()
    [1.0, 2.0]
    >>> finite_array([0.0, float("nan")], "q", "planar-2r")
    Traceback (most recent call last):
    ...
    robomodel.errors.DataError: planar-2r: q must be finite, got nan in column 1 (field 'q')
    """
    # The control-loop case first, in as few operations as possible: one float64 configuration.
    if type(value) is np.ndarray and value.dtype is _F64 and value.ndim == 1:
        if _isfinite(value.dot(value)):
            return value
    arr = value if type(value) is np.ndarray else np.asarray(value)
    if arr.dtype is not _F64:
        kind = arr.dtype.kind
        try:
            if kind not in "iufO":
                raise TypeError(f"dtype {arr.dtype}")
            arr = arr.astype(np.float64)
        except (TypeError, ValueError) as err:
            raise DataError(
                f"{who + ': ' if who else ''}{field} must be real numbers, got {err}", field=field
            ) from None
    if _all_finite(arr):
        return arr
    bad = ~np.isfinite(arr)
    where = np.argwhere(bad)[0]
    row = int(where[0]) if arr.ndim == 2 else None
    column = int(where[-1]) if arr.ndim >= 1 else 0
    value_bad = arr[tuple(where)]
    raise DataError(
        f"{who + ': ' if who else ''}{field} must be finite, got {value_bad} in column {column}",
        field=field,
        row=row,
    )

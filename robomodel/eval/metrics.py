"""Error measures of learned models."""

from __future__ import annotations

import numpy as np

from robomodel.errors import DataError

__all__ = ["nmse", "nmse_where_defined", "position_error"]

# Relative spread below which a column counts as constant: a few units of float64 rounding.
_ROUNDING = 8 * np.finfo(np.float64).eps


def nmse_where_defined(y_true: np.ndarray, y_pred: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """nMSE per column, and which columns it is defined for: ``(values, defined)``.

    As :func:`nmse`, but a column of constant truth (a locked joint, or a single
    row; constant up to float rounding: ``ptp <= 8 eps max|y|``) does not raise:
    ``defined`` is False there and its value is NaN, so that a caller reports that
    column as undefined and averages the others, rather than aborting on one
    joint. Both arrays have shape (k,).
    """
    y_true = np.asarray(y_true, dtype=np.float64)
    y_pred = np.asarray(y_pred, dtype=np.float64)
    if y_true.shape != y_pred.shape or y_true.ndim != 2:
        raise DataError(
            f"nmse needs two (T, k) arrays of one shape, got {y_true.shape} and {y_pred.shape}"
        )
    if len(y_true) == 0:
        raise DataError("nmse needs at least one row, got none")
    var = y_true.var(axis=0)
    # Constant: no spread beyond float rounding. A column of one repeated value (0.3) has a
    # variance of ~1e-33, not 0, which would make any error look 1e23 times too large.
    defined = np.ptp(y_true, axis=0) > _ROUNDING * np.max(np.abs(y_true), axis=0)
    with np.errstate(over="ignore", invalid="ignore", divide="ignore"):
        err = np.mean((y_true - y_pred) ** 2, axis=0) / np.where(defined, var, 1.0)
    # A diverged prediction (inf) is an infinite error, never a NaN.
    err = np.where(np.isnan(err), np.inf, err)
    return np.where(defined, err, np.nan), defined


def nmse(y_true: np.ndarray, y_pred: np.ndarray) -> np.ndarray:
    """Normalised mean squared error per column: mean((y - y_hat)^2) / var(y).

    The variance is that of the true values given (the test target), as in the
    PC-ESN++ study; 1 is the error of predicting the test mean, 0 is perfect.
    Columns are (T, k) -> (k,). A column of constant truth has no defined
    nMSE and raises DataError rather than returning inf or NaN
    (:func:`nmse_where_defined` reports it instead).
    """
    err, defined = nmse_where_defined(y_true, y_pred)
    if not defined.all():
        column = int(np.flatnonzero(~defined)[0])
        raise DataError(f"nmse undefined: the true values of column {column} are constant")
    return err


def position_error(p_true: np.ndarray, p_pred: np.ndarray) -> np.ndarray:
    """Euclidean distance per row between two (T, 3) position arrays, in metres."""
    return np.linalg.norm(np.asarray(p_true) - np.asarray(p_pred), axis=-1)

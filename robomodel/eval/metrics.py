"""Error measures of learned models."""

from __future__ import annotations

import numpy as np

from robomodel.errors import DataError

__all__ = ["nmse", "position_error"]


def nmse(y_true: np.ndarray, y_pred: np.ndarray) -> np.ndarray:
    """Normalised mean squared error per column: mean((y - y_hat)^2) / var(y).

    The variance is that of the true values given (the test target), as in the
    PC-ESN++ study; 1 is the error of predicting the test mean, 0 is perfect.
    Columns are (T, k) -> (k,). A column of constant truth has no defined
    nMSE and raises DataError rather than returning inf or NaN.
    """
    y_true = np.asarray(y_true, dtype=np.float64)
    y_pred = np.asarray(y_pred, dtype=np.float64)
    if y_true.shape != y_pred.shape or y_true.ndim != 2:
        raise DataError(
            f"nmse needs two (T, k) arrays of one shape, got {y_true.shape} and {y_pred.shape}"
        )
    var = y_true.var(axis=0)
    flat = np.flatnonzero(var <= 0)
    if flat.size:
        raise DataError(f"nmse undefined: the true values of column {int(flat[0])} are constant")
    with np.errstate(over="ignore", invalid="ignore"):
        err = np.mean((y_true - y_pred) ** 2, axis=0) / var
    # A diverged prediction (inf) is an infinite error, never a NaN.
    return np.where(np.isnan(err), np.inf, err)


def position_error(p_true: np.ndarray, p_pred: np.ndarray) -> np.ndarray:
    """Euclidean distance per row between two (T, 3) position arrays, in metres."""
    return np.linalg.norm(np.asarray(p_true) - np.asarray(p_pred), axis=-1)

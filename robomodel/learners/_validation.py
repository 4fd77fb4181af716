r"""The data check every learner makes at ``fit``, ``partial_fit`` and ``predict``.

A learner's arithmetic squares its data and sums the squares over rows and columns: the
variances that standardise it, Gram matrices C^T C, squared distances to centres, squared
errors. float64 holds about 1.8e308, so one value of 1e155 overflows a square, and a column of
1e200 silently turns into NaN predictions, or into a standard deviation of inf that divides
every input to zero and leaves the mean. Data is therefore refused, with a DataError naming
the argument, the column and the first bad row, unless every value is finite and

.. math::

    |a| \le L = 10^{100}, \quad\text{so that}\quad
    \sum_{n \le N,\, j \le d} (a_{nj} - m_j)^2 \le N d\, (2L)^2 < 1.8 \cdot 10^{308}
    \quad\text{for any } N d < 4 \cdot 10^{107}:

no square, variance or sum of products of such values overflows for any data set that fits
in memory, with a factor of 10^100 to spare for the learners' own constants (RLS's prior
P0 = delta I multiplies c^T c; a width of 1e-12 standard deviations divides it). Robot data
are within 1e6 in SI units; anything near L is a corrupt file or a unit gone wrong. The
bound is the same for inputs and targets and at ``predict``: a query beyond it lies where the
learner's distances overflow too.

Values that are finite but tiny (a column in units of 1e-200) pass: their variance underflows
to 0 and :func:`~robomodel.learners._columns.standardisation` treats such a column as
constant, as it treats any column whose spread is below 1e-12 of its size. Learners that do not
standardise check what they fit instead (:func:`check_fitted`), and every ``predict`` checks
what it returns (:func:`checked_predictions`).

The check is one BLAS dot product on the common path (:func:`in_range`): sum a^2 <= L^2
implies |a| <= L for every value, and NaN fails the comparison. That costs less than NumPy's
``isfinite(a).all()``, which it replaces; only data that fail it take the exact, slower path.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from sklearn.utils.validation import check_array, check_consistent_length, validate_data

from robomodel.errors import DataError

__all__ = [
    "VALUE_LIMIT",
    "check_fitted",
    "check_values",
    "checked_predictions",
    "checked_xy",
    "in_range",
    "is_ready_query",
    "validated_x",
    "validated_xy",
]

VALUE_LIMIT = 1e100
_SQUARE_LIMIT = VALUE_LIMIT**2
_FLOAT_MAX = float(np.finfo(np.float64).max)


def in_range(A: np.ndarray) -> bool:
    """True when every value of the float64 array A is finite and within +-VALUE_LIMIT.

    A sufficient test (sum a^2 <= L^2, one dot product); False can also mean that many
    values lie close to L, which :func:`check_values` then sorts out exactly.
    """
    return bool(np.vdot(A, A) <= _SQUARE_LIMIT)


def check_values(A: np.ndarray, name: str, field: str | None = None) -> np.ndarray:
    """A itself (float64, 1-D or 2-D), or a DataError at the first value out of range.

    The error's field is ``field`` (default ``name``) and its row the first row holding a bad
    value; the message names ``name``, that row's first bad column and what is wrong (NaN,
    inf, or beyond the bound).
    """
    if A.size == 0 or in_range(A):
        return A
    rows = A.reshape(len(A), -1)
    bad = ~(np.abs(rows) <= VALUE_LIMIT)  # NaN compares False, so it is bad too
    if not bad.any():
        return A
    row = int(np.flatnonzero(bad.any(axis=1))[0])
    col = int(np.flatnonzero(bad[row])[0])
    value = float(rows[row, col])
    if np.isfinite(value):
        what = (
            f"{value:.3g}, beyond +-{VALUE_LIMIT:.0e}, where squares and sums of squares "
            "overflow float64"
        )
    else:
        what = f"{'NaN' if np.isnan(value) else f'{value:+}'}, a non-finite value"
    raise DataError(
        f"{name} column {col} holds {what}", field=name if field is None else field, row=row
    )


def checked_xy(X: Any, y: Any) -> tuple[np.ndarray, np.ndarray]:
    """(X, y) as float64 arrays, X (N, d) and y (N,) or (N, k), with :func:`check_values`.

    scikit-learn's ``check_array`` reads them (shape, dtype, complex values) with its own
    finiteness check off, so that NaN, inf and values beyond the bound all get the same
    named error; ``check_X_y`` cannot serve, as it always checks y itself. Records nothing
    on any estimator, so a learner can check its hyperparameters (which may need the input
    width) before its state changes.
    """
    if y is None:  # in scikit-learn's words, which its estimator checks look for
        raise DataError("fit requires y to be passed, but the target y is None", field="y")
    X = check_array(X, dtype=np.float64, ensure_all_finite=False, input_name="X")
    y = check_array(y, dtype=np.float64, ensure_2d=False, ensure_all_finite=False, input_name="y")
    check_consistent_length(X, y)
    return check_values(X, "X"), check_values(y, "y")


def validated_xy(est: Any, X: Any, y: Any, *, reset: bool) -> tuple[np.ndarray, np.ndarray]:
    """``validate_data(est, X, y, reset=reset)`` with :func:`check_values` on both.

    With ``reset`` the width and feature names are recorded only once the data have passed;
    without, they are checked against the fitted ones.
    """
    Xc, yc = checked_xy(X, y)
    validate_data(est, X, y, reset=reset, skip_check_array=True)  # width and names only
    return Xc, yc


def is_ready_query(est: Any, X: Any) -> bool:
    """True when X is already what validation would return for the fitted ``est``.

    A float64 (N, n_features_in_) array in range, fitted without feature names: a one-row
    query in a control loop, for which sklearn's validation (about 100 us) would cost more
    than the update it guards.
    """
    return (
        type(X) is np.ndarray
        and X.dtype == np.float64
        and X.ndim == 2
        and X.shape[0] > 0
        and X.shape[1] == getattr(est, "n_features_in_", -1)
        and not hasattr(est, "feature_names_in_")
        and in_range(X)
    )


def validated_x(est: Any, X: Any) -> np.ndarray:
    """X for ``predict`` of the fitted ``est``: float64 (N, n_features_in_), values checked.

    An X that already is such an array (a one-row query in a control loop) skips sklearn's
    validation, which costs about 100 us; anything else takes it, with sklearn's errors for
    a wrong shape or width.
    """
    if is_ready_query(est, X):
        return X
    X = validate_data(est, X, reset=False, dtype=np.float64, ensure_all_finite=False)
    return check_values(X, "X")


def checked_predictions(P: np.ndarray, learner: str, field: str = "X") -> np.ndarray:
    """P itself, or a DataError at the first query row (of ``field``) whose prediction is not
    finite.

    Data within the bound can still lie where a learner's arithmetic overflows: a query
    1e99 away from training inputs spread over 1e-150 is 1e249 widths from every field, and
    a network that computes in float32 overflows beyond 3.4e38. ``predict`` then says so
    instead of returning NaN or inf. One dot product on the common path (finite iff the sum
    of squares is; only values beyond 1e154 take the exact path).
    """
    if float(np.vdot(P, P)) <= _FLOAT_MAX:
        return P
    bad = ~np.isfinite(P.reshape(len(P), -1))
    if not bad.any():
        return P
    row = int(np.flatnonzero(bad.any(axis=1))[0])
    raise DataError(
        f"{learner}: the prediction at this query is not finite in its arithmetic; the query "
        "lies too far from the training inputs (in the learner's units) to extrapolate to",
        field=field,
        row=row,
    )


def check_fitted(learner: str, **params: np.ndarray) -> None:
    """DataError unless every fitted parameter in ``params`` (name=array) is finite.

    Data within the bound can still ask for a model float64 cannot hold: least squares on
    inputs spread over 1e-300 with targets of 1 needs slopes of 1e300 and more. Learners that
    do not standardise their data check their solution with this, so that ``fit`` fails
    with the reason rather than ``predict`` with NaN.
    """
    for name, value in params.items():
        value = np.asarray(value, dtype=np.float64)
        if float(np.vdot(value, value)) <= _FLOAT_MAX or np.isfinite(value).all():
            continue
        raise DataError(
            f"{learner}: the fitted {name} is not finite in float64; the data's scales (the "
            "targets' over the inputs', or the inputs' offsets over their spread) are beyond "
            "what it can represent. Standardise X and y (robomodel.learners.Standardised)."
        )

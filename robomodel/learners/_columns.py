"""Column statistics, input checks and the standardising wrapper that several learners share."""

from __future__ import annotations

from typing import Any, ClassVar

import numpy as np
from sklearn.base import BaseEstimator, MultiOutputMixin, RegressorMixin, clone
from sklearn.utils.metaestimators import available_if
from sklearn.utils.validation import check_is_fitted

from robomodel.errors import ConfigError
from robomodel.learners._params import Check, Constraints, check_params
from robomodel.learners._validation import checked_predictions, checked_xy, validated_x
from robomodel.saving import Saveable

__all__ = ["Standardised", "column_indices", "standardisation"]


def standardisation(A: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Per-column mean and standard deviation of (N, d) rows, for (A - mean) / scale.

    A column whose spread is below 1e-12 of its size max(1, |mean|) is constant up to rounding
    and carries no information; its scale is that size, which avoids dividing by zero and
    keeps its standardised values within 1e-12 however large it is (a scale of 1 would leave
    the mean's rounding error in them: 1e74 for a column of 7e89).
    """
    mean, scale = A.mean(axis=0), A.std(axis=0)
    size = np.maximum(1.0, np.abs(mean))
    flat = scale <= 1e-12 * size
    scale[flat] = size[flat]
    return mean, scale


def column_indices(name: str, value: Any, n_features: int, allow_empty: bool = False) -> np.ndarray:
    """The distinct column indices in [0, n_features) that ``value`` names; None: every column.

    Raises ConfigError naming the parameter ``name`` for anything else.
    """
    if value is None:
        return np.arange(n_features)
    try:
        arr = np.asarray(value)
    except (TypeError, ValueError):
        arr = np.array([None])
    if arr.ndim == 1 and arr.size == 0:
        arr = arr.astype(np.int64)
    ok = arr.ndim == 1 and arr.dtype.kind in "iu"
    ok = ok and (arr.size > 0 or allow_empty)
    ok = ok and bool(np.all((arr >= 0) & (arr < n_features)))
    ok = ok and len(np.unique(arr)) == arr.size
    if not ok:
        need = "" if allow_empty else "a non-empty "
        raise ConfigError(
            f"{name} must be None or {need}sequence of distinct column indices in "
            f"[0, {n_features}); got {value!r}"
        )
    return arr.astype(np.int64)


class Standardised(Saveable, MultiOutputMixin, RegressorMixin, BaseEstimator):
    r"""``estimator`` on standardised inputs and targets, cheap enough for a 1 kHz loop.

    .. math::

        \hat y(x) = s_y \odot f\big((x - m_x) \oslash s_x\big) + m_y

    with the per-column means m and scales s of :func:`standardisation`, taken from the rows of
    ``fit`` or of the first ``partial_fit`` and then frozen, so that online updates keep one
    input space. It does what the regression bench's ``StandardScaler`` pipeline does, but a
    one-row ``predict`` skips scikit-learn's validation
    (:func:`~robomodel.learners._validation.validated_x`): about 1.8 ms a
    call through the pipeline against the core learner's own cost here. Learners that
    standardise themselves (MLP, GP, LWR, GMR) or normalise their inputs (LWPR) do not need it;
    the linear and random-feature learners (RLS, IRFRLS, I-SSGPR) do.

    Parameters
    ----------
    estimator : a scikit-learn regressor; its ``partial_fit``, if any, is exposed.

    Attributes
    ----------
    estimator_ : the fitted clone of ``estimator``.
    x_mean_, x_scale_ : (n_features,) the input statistics.
    y_mean_, y_scale_ : (n_outputs,) the target statistics.
    n_features_in_ : int.
    """

    _parameter_constraints: ClassVar[Constraints] = {
        "estimator": [
            Check(
                lambda e: hasattr(e, "fit") and hasattr(e, "predict"),
                "a regressor (with fit and predict)",
            )
        ],
    }

    def __init__(self, estimator: Any) -> None:
        self.estimator = estimator

    def _rows(self, X: Any, y: Any, reset: bool) -> tuple[np.ndarray, np.ndarray]:
        X, Y = checked_xy(X, y)
        Y = Y.reshape(len(Y), -1)
        if reset:
            self.n_features_in_ = X.shape[1]
            self.y_ndim_ = np.ndim(y)
            self.x_mean_, self.x_scale_ = standardisation(X)
            self.y_mean_, self.y_scale_ = standardisation(Y)
        elif X.shape[1] != self.n_features_in_:
            raise ConfigError(
                f"Standardised was fitted on {self.n_features_in_} features, got {X.shape[1]}"
            )
        return (X - self.x_mean_) / self.x_scale_, (Y - self.y_mean_) / self.y_scale_

    def _target(self, Z: np.ndarray) -> np.ndarray:
        return Z[:, 0] if self.y_ndim_ == 1 else Z

    def fit(self, X: Any, y: Any) -> Standardised:
        """Take the statistics of these rows and fit a fresh clone of ``estimator`` on them."""
        check_params(self)
        Xs, Ys = self._rows(X, y, reset=True)
        self.estimator_ = clone(self.estimator).fit(Xs, self._target(Ys))
        return self

    @available_if(lambda self: hasattr(self.estimator, "partial_fit"))
    def partial_fit(self, X: Any, y: Any) -> Standardised:
        """One online update of the core learner (the first call also takes the statistics).

        Present only where ``estimator`` has ``partial_fit``.
        """
        first = not hasattr(self, "estimator_")
        if first:
            check_params(self)
        Xs, Ys = self._rows(X, y, reset=first)
        if first:
            self.estimator_ = clone(self.estimator)
        self.estimator_.partial_fit(Xs, self._target(Ys))
        return self

    def predict(self, X: Any) -> np.ndarray:
        """Predictions in the targets' units, shaped like the fitted targets."""
        check_is_fitted(self, "estimator_")
        X = validated_x(self, X)
        Z = np.asarray(self.estimator_.predict((X - self.x_mean_) / self.x_scale_))
        out = checked_predictions(
            Z.reshape(len(X), -1) * self.y_scale_ + self.y_mean_, "Standardised"
        )
        return self._target(out)

"""Linear regression: least squares, ridge, recursive least squares, and Bayesian (NIG).

``LeastSquares`` and ``Ridge`` give sklearn's solvers the project's names and unified view;
``RecursiveLeastSquares`` is the incremental ridge with exponential forgetting; below is the
Bayesian linear regression with unknown noise, the Normal-Inverse-Gamma model.

Each output j has weights w_j and noise variance s2_j with the conjugate prior

    w_j | s2_j ~ N(m0, s2_j V0),    s2_j ~ IG(a0, b0),

and, after N samples (rows c_i of the design matrix C, targets y_i),

    Lambda = V0^-1 + C^T C,   m_j = Lambda^-1 (V0^-1 m0 + C^T y_j),
    a = a0 + N / 2,           b_j = b0 + (m0^T V0^-1 m0 + y_j^T y_j - m_j^T Lambda m_j) / 2.

The predictive distribution of a new row c is a Student-t with location
m_j^T c, squared scale (b_j / a)(1 + c^T Lambda^-1 c) and 2a degrees of
freedom (eq. 12 of the PC-ESN++ study). Outputs share Lambda, so a
multi-output model costs one p x p matrix however many outputs it has.

The recursive form (eqs. 7-11 of the study) adds one sample in O(p^2) with the
Sherman-Morrison identity; its result equals the batch posterior on the same
data, which is what makes a reservoir readout memory-less.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, ClassVar

import numpy as np
from scipy.linalg import LinAlgError, blas, cho_factor, cho_solve, lapack
from sklearn import linear_model as _sk_linear
from sklearn.base import BaseEstimator, MultiOutputMixin, RegressorMixin
from sklearn.utils.validation import check_is_fitted
from threadpoolctl import ThreadpoolController

from robomodel.errors import ModelError
from robomodel.learners._compiled import nig_absorb
from robomodel.learners._params import Boolean, Constraints, Real, check_params
from robomodel.learners._validation import (
    check_fitted,
    checked_predictions,
    validated_x,
    validated_xy,
)
from robomodel.learners.unified import UnifiedModel
from robomodel.saving import Saveable, register

__all__ = [
    "BayesianLinearRegression",
    "LeastSquares",
    "NIGPosterior",
    "RLSState",
    "RecursiveLeastSquares",
    "Ridge",
    "single_threaded_blas",
    "student_t_std",
]


def student_t_std(scale2: np.ndarray, dof: float) -> np.ndarray:
    """Standard deviation of a Student-t with squared scale ``scale2`` and ``dof`` > 2.

    For dof <= 2 the variance is infinite; we return +inf there rather than a
    number that looks meaningful.
    """
    if dof <= 2.0:
        return np.full_like(scale2, np.inf)
    return np.sqrt(scale2 * dof / (dof - 2.0))


@register
@dataclass
class NIGPosterior:
    """State of a multi-output Normal-Inverse-Gamma posterior.

    Attributes
    ----------
    mean : (p, k) posterior mean of the weights, one column per output.
    cov : (p, p) Lambda^-1, the weights' covariance divided by the noise variance.
        In the recursive form only its upper triangle is kept up to date
        (the symmetric BLAS routines read only that triangle).
    a : shape parameter, shared by all outputs.
    b : (k,) scale parameters, one per output.
    n_seen : number of samples absorbed.
    """

    mean: np.ndarray
    cov: np.ndarray
    a: float
    b: np.ndarray
    n_seen: int = 0

    @classmethod
    def prior(cls, p: int, k: int, *, prior_scale: float, a0: float, b0: float) -> NIGPosterior:
        """The prior: zero mean, V0 = prior_scale^2 I, IG(a0, b0) on each noise variance."""
        cov = np.eye(p) * prior_scale**2
        mean = np.zeros((p, k), order="F")
        return cls(mean, np.asfortranarray(cov), float(a0), np.full(k, float(b0)), 0)

    @classmethod
    def from_batch(
        cls, C: np.ndarray, Y: np.ndarray, *, prior_scale: float, a0: float, b0: float
    ) -> NIGPosterior:
        """The posterior on the rows of C (N, p) and Y (N, k), from the zero-mean prior."""
        n, p = C.shape
        precision = C.T @ C
        precision[np.diag_indices(p)] += 1.0 / prior_scale**2
        try:
            factor = cho_factor(precision, lower=False, check_finite=False)
        except LinAlgError:
            # Positive definite in exact arithmetic; not in float64 when the prior is lost in
            # rounding beside C^T C (inputs whose offsets dwarf their spread).
            raise ModelError(
                "Bayesian linear regression: C^T C + V0^-1 is not positive definite in float64; "
                "the inputs' offsets dwarf their spread or the prior is too weak (standardise X "
                "or lower prior_scale)"
            ) from None
        mean = cho_solve(factor, C.T @ Y, check_finite=False)
        cov = cho_solve(factor, np.eye(p), check_finite=False)
        # y^T y - m^T Lambda m, written with m^T (C^T y) to avoid forming Lambda m.
        b = b0 + 0.5 * (np.einsum("ij,ij->j", Y, Y) - np.einsum("ij,ij->j", mean, C.T @ Y))
        return cls(np.asfortranarray(mean), np.asfortranarray(cov), a0 + 0.5 * n, b, n)

    def update(self, c: np.ndarray, y: np.ndarray) -> None:
        """Absorb one sample in place: c (p,) features, y (k,) targets; O(p^2)."""
        self.absorb(np.reshape(c, (1, -1)), np.reshape(y, (1, -1)))

    def absorb(self, C: np.ndarray, Y: np.ndarray) -> None:
        """Absorb the rows of C (T, p) and Y (T, k) one by one, in place; O(p^2) each.

        Sherman-Morrison on Lambda^-1 with the symmetric rank-1 BLAS update, which
        keeps the covariance exactly symmetric however many updates run; one compiled
        call (:func:`robomodel.learners._compiled.nig_absorb`) works in place on the
        Fortran-ordered arrays.
        """
        # BLAS writes in place: the arrays must be column-major and writable.
        if not all(a.flags.f_contiguous and a.flags.writeable for a in (self.cov, self.mean)):
            self.cov, self.mean = np.array(self.cov, order="F"), np.array(self.mean, order="F")
        if not (self.b.flags.writeable and self.b.dtype == np.float64):
            self.b = np.array(self.b, dtype=np.float64)
        C = np.ascontiguousarray(C, dtype=np.float64)  # BLAS reads each row with unit stride
        Y = np.asarray(Y, dtype=np.float64)
        if C.ndim != 2 or Y.shape != (len(C), self.mean.shape[1]) or C.shape[1] != len(self.cov):
            raise ModelError(
                f"NIGPosterior.absorb: C {C.shape} and Y {Y.shape} do not fit a posterior of "
                f"{len(self.cov)} features and {self.mean.shape[1]} outputs"
            )
        done = nig_absorb(self.cov, self.mean, self.b, C, Y)
        self.a += 0.5 * done
        self.n_seen += done
        if done < len(C):
            raise ModelError(
                f"NIGPosterior: at row {done}, c^T Lambda^-1 c or the residual is not finite "
                f"(features or targets too large to square); rows from {done} on were not absorbed"
            )

    def full_cov(self) -> np.ndarray:
        """Lambda^-1 as a full symmetric matrix (only its upper triangle is maintained)."""
        upper = np.triu(self.cov)
        return upper + np.triu(upper, 1).T

    def predict(self, C: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Predictive location (N, k) and squared Student-t scale (N, k) at the rows of C."""
        loc = C @ self.mean
        leverage = np.einsum("ij,ij->i", C @ self.full_cov(), C)
        scale2 = np.outer(1.0 + leverage, self.b / self.a)
        return loc, scale2

    @property
    def dof(self) -> float:
        return 2.0 * self.a


class BayesianLinearRegression(Saveable, MultiOutputMixin, RegressorMixin, BaseEstimator):
    """Multi-output Bayesian linear regression with unknown noise (NIG prior).

    The weights of output j have the prior N(0, s2_j prior_scale^2 I) and the
    noise variance s2_j the prior IG(a0, b0); both are inferred from the data.
    ``fit`` computes the posterior in one batch, ``partial_fit`` absorbs rows
    one at a time in O(p^2) each and gives the same posterior.

    Parameters
    ----------
    prior_scale : float, default=1.0
        Prior standard deviation of the weights relative to the noise
        (V0 = prior_scale^2 I). With the study's V0 = I this is 1.
    a0, b0 : float, default=1e-6
        Inverse-Gamma prior on each output's noise variance; small values are
        a vague prior, so the noise is learned from the data.
    fit_intercept : bool, default=True
        Append a constant 1 to the inputs (its weight has the same prior).

    Attributes
    ----------
    posterior_ : NIGPosterior
        The posterior state.
    coef_ : (k, d) or (d,) posterior mean of the slopes.
    intercept_ : (k,) or float posterior mean of the intercept (0 without one).
    noise_std_ : (k,) or float posterior mean of the noise standard deviation,
        sqrt(b / (a - 1)).

    Examples
    --------
    >>> import numpy as np
    >>> from robomodel.learners.linear import BayesianLinearRegression
    >>> X = np.random.default_rng(0).normal(size=(200, 3))
    >>> y = X @ [1.0, -2.0, 0.5] + 0.1
    >>> m = BayesianLinearRegression().fit(X, y)
    >>> bool(np.allclose(m.coef_, [1.0, -2.0, 0.5], atol=0.02))
    True
    """

    _parameter_constraints: ClassVar[Constraints] = {
        "prior_scale": [Real(0, None, closed="neither")],
        "a0": [Real(0, None, closed="neither")],
        "b0": [Real(0, None, closed="neither")],
        "fit_intercept": [Boolean()],
    }

    def __init__(
        self,
        prior_scale: float = 1.0,
        *,
        a0: float = 1e-6,
        b0: float = 1e-6,
        fit_intercept: bool = True,
    ) -> None:
        self.prior_scale = prior_scale
        self.a0 = a0
        self.b0 = b0
        self.fit_intercept = fit_intercept

    def _design(self, X: np.ndarray) -> np.ndarray:
        if self.fit_intercept:
            return np.hstack([X, np.ones((X.shape[0], 1))])
        return X

    def fit(self, X: np.ndarray, y: np.ndarray) -> BayesianLinearRegression:
        """Batch posterior on (X, y). X (N, d), y (N,) or (N, k)."""
        check_params(self)
        X, y = validated_xy(self, X, y, reset=True)
        self._single_output = y.ndim == 1
        Y = y.reshape(len(y), -1)
        self.posterior_ = NIGPosterior.from_batch(
            self._design(X), Y, prior_scale=self.prior_scale, a0=self.a0, b0=self.b0
        )
        return self

    def partial_fit(self, X: np.ndarray, y: np.ndarray) -> BayesianLinearRegression:
        """Absorb the rows of (X, y) one by one into the posterior (from the prior if new)."""
        first = not hasattr(self, "posterior_")
        if first:
            check_params(self)
        X, y = validated_xy(self, X, y, reset=first)
        Y = y.reshape(len(y), -1)
        if first:
            self._single_output = y.ndim == 1
            p = X.shape[1] + int(self.fit_intercept)
            self.posterior_ = NIGPosterior.prior(
                p, Y.shape[1], prior_scale=self.prior_scale, a0=self.a0, b0=self.b0
            )
        elif Y.shape[1] != self.posterior_.mean.shape[1]:
            raise ModelError(
                f"partial_fit got {Y.shape[1]} outputs, the model has "
                f"{self.posterior_.mean.shape[1]}"
            )
        self.posterior_.absorb(self._design(X), Y)
        return self

    def predict(
        self, X: np.ndarray, return_std: bool = False
    ) -> np.ndarray | tuple[np.ndarray, np.ndarray]:
        """Predictive mean, and with ``return_std`` the Student-t standard deviation."""
        check_is_fitted(self, "posterior_")
        X = validated_x(self, X)
        loc, scale2 = self.posterior_.predict(self._design(X))
        checked_predictions(loc, type(self).__name__)
        if self._single_output:
            loc, scale2 = loc[:, 0], scale2[:, 0]
        if not return_std:
            return loc
        return loc, student_t_std(scale2, self.posterior_.dof)

    def _split(self, values: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        if self.fit_intercept:
            return values[:-1], values[-1]
        return values, np.zeros(values.shape[1:])

    @property
    def coef_(self) -> np.ndarray:
        check_is_fitted(self, "posterior_")
        slopes, _ = self._split(self.posterior_.mean)
        return slopes[:, 0] if self._single_output else slopes.T

    @property
    def intercept_(self) -> np.ndarray | float:
        check_is_fitted(self, "posterior_")
        _, offset = self._split(self.posterior_.mean)
        return float(offset[0]) if self._single_output else offset

    @property
    def noise_std_(self) -> np.ndarray | float:
        check_is_fitted(self, "posterior_")
        post = self.posterior_
        std = np.sqrt(post.b / max(post.a - 1.0, 1e-12))
        return float(std[0]) if self._single_output else std


# ---------------------------------------------------------------------------------------------
# Least squares, ridge and recursive least squares.


_THREADPOOLS: ThreadpoolController | None = None


def single_threaded_blas() -> Any:
    """A context in which BLAS runs on one thread, for loops of small rank-1 updates.

    A sample-by-sample recursion calls level-2 BLAS on vectors of a few hundred entries
    thousands of times; a threaded BLAS gains nothing there and, on a machine whose cores are
    busy, loses orders of magnitude to thread hand-offs (measured: 400 RLS updates of
    dimension 300 took 6.4 s with OpenBLAS' threads on 2 loaded cores, 0.024 s on one).
    Entering the context costs about 3 us.
    """
    global _THREADPOOLS
    if _THREADPOOLS is None:
        _THREADPOOLS = ThreadpoolController()
    return _THREADPOOLS.limit(limits=1, user_api="blas")


class _LinearView:
    """Prediction and unified view shared by the linear learners (``coef_``, ``intercept_``).

    A global linear model is one local-linear model whose receptive field covers everything:
    E = 1, centre 0, metric 0 (so phi = 1 everywhere), slopes ``coef_``, offset ``intercept_``.
    """

    def _linear_predict(self, X: np.ndarray) -> np.ndarray:
        return checked_predictions(
            X @ np.asarray(self.coef_).T + self.intercept_, type(self).__name__
        )

    def unified_model(self) -> UnifiedModel:
        """The model as one local-linear unit with an infinitely wide receptive field.

        ``predict`` of the returned model equals this learner's predictions (as (N, m)).
        """
        check_is_fitted(self)
        coef = np.atleast_2d(np.asarray(self.coef_, dtype=np.float64))  # (m, d)
        m, d = coef.shape
        return UnifiedModel(
            kind="local-linear",
            centres=np.zeros((1, d)),
            metrics=np.zeros((1, d, d)),
            weights=np.reshape(np.asarray(self.intercept_, dtype=np.float64), (1, m)),
            slopes=coef.T[None].copy(),
            feature="gaussian",
        )


class LeastSquares(Saveable, _LinearView, MultiOutputMixin, RegressorMixin, BaseEstimator):
    r"""Ordinary least squares, with an intercept: sklearn's ``LinearRegression`` by our name.

    .. math::

        [w; b] = \arg\min \lVert Y - X w - 1 b^\top \rVert_F^2
        \quad (w = (X_c^\top X_c)^{+} X_c^\top Y_c \text{ on centred data})

    The minimum-norm solution when X is rank-deficient (LAPACK ``gelsd`` inside sklearn).

    Parameters
    ----------
    fit_intercept : bool, default=True
        Fit an (unpenalised) intercept.

    Attributes
    ----------
    coef_ : ndarray of shape (n_features,) or (n_outputs, n_features)
        Slopes.
    intercept_ : float or ndarray of shape (n_outputs,)
        Intercept (0 without one).
    rank_ : int
        Rank of the (centred) design matrix.
    n_features_in_ : int
        Number of input columns.

    Examples
    --------
    >>> import numpy as np
    >>> from robomodel.learners.linear import LeastSquares
    >>> X = np.random.default_rng(0).normal(size=(50, 2))
    >>> m = LeastSquares().fit(X, X @ [2.0, -1.0] + 3.0)
    >>> np.round(m.coef_, 6).tolist(), round(float(m.intercept_), 6)
    ([2.0, -1.0], 3.0)
    """

    _parameter_constraints: ClassVar[Constraints] = {"fit_intercept": [Boolean()]}

    def __init__(self, *, fit_intercept: bool = True) -> None:
        self.fit_intercept = fit_intercept

    def fit(self, X: Any, y: Any) -> LeastSquares:
        """Least-squares fit on X (N, d), y (N,) or (N, k)."""
        check_params(self)
        X, y = validated_xy(self, X, y, reset=True)
        fitted = _sk_linear.LinearRegression(fit_intercept=bool(self.fit_intercept)).fit(X, y)
        check_fitted("LeastSquares", coef_=fitted.coef_, intercept_=fitted.intercept_)
        self.coef_ = fitted.coef_
        self.intercept_ = fitted.intercept_
        self.rank_ = int(fitted.rank_)
        return self

    def predict(self, X: Any) -> np.ndarray:
        """X w + b, shape (N,) or (N, k) like the fitted targets."""
        check_is_fitted(self)
        return self._linear_predict(validated_x(self, X))


class Ridge(Saveable, _LinearView, MultiOutputMixin, RegressorMixin, BaseEstimator):
    r"""Regularised least squares (ridge regression): sklearn's ``Ridge`` by our name.

    .. math::

        w = (\alpha I + X_c^\top X_c)^{-1} X_c^\top Y_c, \qquad
        b = \bar y - w^\top \bar x,

    with :math:`X_c, Y_c` the centred data: the intercept is not penalised. (Without an
    intercept, :math:`w = (\alpha I + X^\top X)^{-1} X^\top Y`, eq. 2 of the slides.)

    Parameters
    ----------
    alpha : float, default=1.0
        Penalty :math:`\alpha > 0` on the squared norm of the slopes.
    fit_intercept : bool, default=True
        Fit an unpenalised intercept.

    Attributes
    ----------
    coef_ : ndarray of shape (n_features,) or (n_outputs, n_features)
        Slopes.
    intercept_ : float or ndarray of shape (n_outputs,)
        Intercept (0 without one).
    n_features_in_ : int
        Number of input columns.

    Examples
    --------
    >>> import numpy as np
    >>> from robomodel.learners.linear import Ridge
    >>> X = np.random.default_rng(0).normal(size=(500, 2))
    >>> m = Ridge(alpha=1e-3).fit(X, X @ [2.0, -1.0] + 3.0)
    >>> np.round(m.coef_, 4).tolist()
    [2.0, -1.0]
    """

    _parameter_constraints: ClassVar[Constraints] = {
        "alpha": [Real(0, None, closed="neither")],
        "fit_intercept": [Boolean()],
    }

    def __init__(self, alpha: float = 1.0, *, fit_intercept: bool = True) -> None:
        self.alpha = alpha
        self.fit_intercept = fit_intercept

    def fit(self, X: Any, y: Any) -> Ridge:
        """Ridge fit on X (N, d), y (N,) or (N, k)."""
        check_params(self)
        alpha = float(self.alpha)
        X, y = validated_xy(self, X, y, reset=True)
        # The Cholesky solver is exact (no iterative tolerance) and works for every shape.
        fitted = _sk_linear.Ridge(
            alpha=alpha, fit_intercept=bool(self.fit_intercept), solver="cholesky"
        ).fit(X, y)
        check_fitted("Ridge", coef_=fitted.coef_, intercept_=fitted.intercept_)
        self.coef_ = fitted.coef_
        self.intercept_ = fitted.intercept_
        return self

    def predict(self, X: Any) -> np.ndarray:
        """X w + b, shape (N,) or (N, k) like the fitted targets."""
        check_is_fitted(self)
        return self._linear_predict(validated_x(self, X))


@register
@dataclass
class RLSState:
    """State of a multi-output recursive least-squares estimator with exponential forgetting.

    After n rows c_i (p,) with targets y_i (k,), forgetting factor lambda and initial
    covariance delta I,

        P_n^-1 = lambda^n / delta I + sum_i lambda^(n-i) c_i c_i^T,
        W_n = P_n sum_i lambda^(n-i) c_i y_i^T,

    so with lambda = 1 the weights are ridge regression's with penalty 1 / delta. The outputs
    share P and the gain, so k outputs cost one p x p matrix.

    Attributes
    ----------
    coef : (p, k) weights W, Fortran-ordered (updated in place by BLAS).
    cov : (p, p) P; only its upper triangle is maintained (see ``full_cov``).
    n_seen : number of rows absorbed.
    """

    coef: np.ndarray
    cov: np.ndarray
    n_seen: int = 0

    @classmethod
    def prior(cls, p: int, k: int, *, delta: float) -> RLSState:
        """Before any data: W = 0, P = delta I."""
        return cls(np.zeros((p, k), order="F"), np.asfortranarray(np.eye(p) * delta), 0)

    @classmethod
    def from_batch(
        cls, C: np.ndarray, Y: np.ndarray, *, delta: float, forgetting: float = 1.0
    ) -> RLSState:
        """The state after the rows of C (N, p), Y (N, k), computed in one weighted solve."""
        n, p = C.shape
        # Row i (0-based) has been discounted n - 1 - i times; the prior n times. Old rows'
        # weights may underflow to 0: they are forgotten, as in the recursion.
        decay = forgetting ** np.arange(n - 1, -1, -1, dtype=np.float64)
        weighted = C * decay[:, None]
        precision = weighted.T @ C
        precision[np.diag_indices(p)] += forgetting**n / delta
        try:
            factor = cho_factor(precision, lower=False, check_finite=False)
        except LinAlgError:
            raise ModelError(
                "recursive least squares: the normal equations are singular in float64: the "
                "forgotten regularisation leaves a direction the inputs do not excite (use a "
                "forgetting factor closer to 1 or a larger delta), or the inputs' offsets dwarf "
                "their spread (standardise X)"
            ) from None
        coef = cho_solve(factor, weighted.T @ Y, check_finite=False)
        # The inverse from the factor, in place; LAPACK writes only the upper triangle, the
        # one the recursion maintains.
        cov, info = lapack.dpotri(factor[0], lower=0, overwrite_c=1)
        if info != 0:
            raise ModelError(f"recursive least squares: inverting P^-1 failed (info={info})")
        return cls(np.asfortranarray(coef), np.asfortranarray(cov), n)

    def update(self, c: np.ndarray, y: np.ndarray, forgetting: float = 1.0) -> None:
        """Absorb one row in place: c (p,), y (k,); O(p^2 + p k).

        Gain g = P c / (lambda + c^T P c), W += g (y - W^T c)^T, P = (P - g c^T P) / lambda.
        The covariance update is the symmetric rank-1 BLAS ``dsyr`` on the upper triangle,
        so P stays exactly symmetric (the usual cure for RLS drifting asymmetric).
        """
        gain = blas.dsymv(1.0, self.cov, c, lower=0)  # P c, unnormalised
        s = forgetting + c @ gain
        if not s > 0.0:  # P lost positive definiteness: round-off has won
            raise ModelError(
                f"recursive least squares: c^T P c + lambda = {s!r} is not positive; the "
                "covariance is no longer positive definite (reset the learner)"
            )
        err = y - c @ self.coef
        blas.dger(1.0 / s, gain, err, a=self.coef, overwrite_a=1)
        blas.dsyr(-1.0 / s, gain, a=self.cov, lower=0, overwrite_a=1)
        if forgetting != 1.0:
            self.cov *= 1.0 / forgetting
        self.n_seen += 1

    def full_cov(self) -> np.ndarray:
        """P as a full symmetric matrix (only its upper triangle is maintained)."""
        upper = np.triu(self.cov)
        return upper + np.triu(upper, 1).T


class RecursiveLeastSquares(Saveable, _LinearView, MultiOutputMixin, RegressorMixin, BaseEstimator):
    r"""Recursive least squares with exponential forgetting; multi-output with a shared gain.

    With inputs c = [x, 1] (or x without an intercept), forgetting factor
    :math:`\lambda \in (0, 1]` and :math:`P_0 = \delta I`, each row updates

    .. math::

        g = \frac{P c}{\lambda + c^\top P c},\quad
        W \leftarrow W + g\,(y - W^\top c)^\top,\quad
        P \leftarrow (P - g\,c^\top P) / \lambda,

    which after n rows is the weighted ridge solution
    :math:`W = (\lambda^n \delta^{-1} I + \sum_i \lambda^{n-i} c_i c_i^\top)^{-1}
    \sum_i \lambda^{n-i} c_i y_i^\top`. With :math:`\lambda = 1` it is exactly ridge
    regression with :math:`\alpha = 1/\delta` on c: note that the intercept, a constant
    input, is penalised like the slopes (sklearn's ``Ridge`` leaves it free), so the exact
    equality is with ``Ridge(alpha=1/delta, fit_intercept=False)`` on [X, 1].

    Numerics: P is updated by the symmetric rank-1 BLAS routine on its upper triangle (P is
    symmetric by construction, not by re-symmetrising); a non-positive innovation variance
    raises ``ModelError``. With :math:`\lambda < 1` and inputs that stop exciting some
    direction, P grows as :math:`\lambda^{-n}` along it (estimator wind-up), the classical
    price of forgetting.

    ``fit`` computes the same state in one weighted batch solve (Cholesky), ``partial_fit``
    absorbs the rows one at a time in their order (all outputs at once).

    Parameters
    ----------
    forgetting : float, default=1.0
        Forgetting factor :math:`\lambda \in (0, 1]`; a row seen n rows ago weighs
        :math:`\lambda^n` (memory about :math:`1/(1-\lambda)` rows).
    delta : float, default=1e3
        Initial covariance :math:`P_0 = \delta I`, i.e. a ridge penalty :math:`1/\delta`.
    fit_intercept : bool, default=True
        Append a constant 1 to the inputs (its weight is penalised like the others).

    Attributes
    ----------
    state_ : RLSState
        Weights W (p, k), covariance P (p, p), rows seen.
    coef_ : ndarray of shape (n_features,) or (n_outputs, n_features)
        Slopes.
    intercept_ : float or ndarray of shape (n_outputs,)
        Intercept (0 without one).
    covariance_ : ndarray of shape (p, p)
        P as a full symmetric matrix.
    n_features_in_ : int
        Number of input columns.

    Examples
    --------
    >>> import numpy as np
    >>> from robomodel.learners.linear import RecursiveLeastSquares
    >>> X = np.random.default_rng(0).normal(size=(200, 2))
    >>> m = RecursiveLeastSquares().partial_fit(X, X @ [2.0, -1.0] + 3.0)
    >>> np.round(m.coef_, 3).tolist(), round(float(m.intercept_), 3)
    ([2.0, -1.0], 3.0)
    """

    _parameter_constraints: ClassVar[Constraints] = {
        "forgetting": [Real(0, 1, closed="right")],
        "delta": [Real(0, None, closed="neither")],
        "fit_intercept": [Boolean()],
    }

    def __init__(
        self, forgetting: float = 1.0, *, delta: float = 1e3, fit_intercept: bool = True
    ) -> None:
        self.forgetting = forgetting
        self.delta = delta
        self.fit_intercept = fit_intercept

    def _design(self, X: np.ndarray) -> np.ndarray:
        if self.fit_intercept:
            return np.hstack([X, np.ones((X.shape[0], 1))])
        return X

    def fit(self, X: Any, y: Any) -> RecursiveLeastSquares:
        """The state after the rows of (X, y) in order, from the prior (a batch solve)."""
        check_params(self)
        X, y = validated_xy(self, X, y, reset=True)
        state = RLSState.from_batch(
            self._design(X),
            y.reshape(len(y), -1),
            delta=float(self.delta),
            forgetting=float(self.forgetting),
        )
        check_fitted("RecursiveLeastSquares", coef_=state.coef)
        self._single_output = y.ndim == 1
        self.state_ = state
        return self

    def partial_fit(self, X: Any, y: Any) -> RecursiveLeastSquares:
        """Absorb the rows of (X, y) one at a time (from the prior if not fitted yet)."""
        first = not hasattr(self, "state_")
        if first:
            check_params(self)
        X, y = validated_xy(self, X, y, reset=first)
        Y = y.reshape(len(y), -1)
        if first:
            self._single_output = y.ndim == 1
            self.state_ = RLSState.prior(
                X.shape[1] + int(self.fit_intercept), Y.shape[1], delta=float(self.delta)
            )
        elif Y.shape[1] != self.state_.coef.shape[1]:
            raise ModelError(
                f"partial_fit got {Y.shape[1]} outputs, the model has {self.state_.coef.shape[1]}"
            )
        lam = float(self.forgetting)
        with single_threaded_blas():
            for c, target in zip(self._design(X), Y, strict=True):
                self.state_.update(c, target, lam)
        return self

    def predict(self, X: Any) -> np.ndarray:
        """X w + b, shape (N,) or (N, k) like the fitted targets."""
        check_is_fitted(self, "state_")
        out = self._design(validated_x(self, X)) @ self.state_.coef
        checked_predictions(out, type(self).__name__)
        return out[:, 0] if self._single_output else out

    @property
    def coef_(self) -> np.ndarray:
        check_is_fitted(self, "state_")
        W = self.state_.coef[:-1] if self.fit_intercept else self.state_.coef
        return W[:, 0].copy() if self._single_output else W.T.copy()

    @property
    def intercept_(self) -> np.ndarray | float:
        check_is_fitted(self, "state_")
        k = self.state_.coef.shape[1]
        b = self.state_.coef[-1] if self.fit_intercept else np.zeros(k)
        return float(b[0]) if self._single_output else b.copy()

    @property
    def covariance_(self) -> np.ndarray:
        check_is_fitted(self, "state_")
        return self.state_.full_cov()

"""Bayesian linear regression with unknown noise: the Normal-Inverse-Gamma model.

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

import numpy as np
from scipy.linalg import blas, cho_factor, cho_solve
from sklearn.base import BaseEstimator, MultiOutputMixin, RegressorMixin
from sklearn.utils.validation import check_is_fitted, validate_data

from robomodel.errors import ConfigError, ModelError

__all__ = ["BayesianLinearRegression", "NIGPosterior", "student_t_std"]


def student_t_std(scale2: np.ndarray, dof: float) -> np.ndarray:
    """Standard deviation of a Student-t with squared scale ``scale2`` and ``dof`` > 2.

    For dof <= 2 the variance is infinite; we return +inf there rather than a
    number that looks meaningful.
    """
    if dof <= 2.0:
        return np.full_like(scale2, np.inf)
    return np.sqrt(scale2 * dof / (dof - 2.0))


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
        factor = cho_factor(precision, lower=False, check_finite=False)
        mean = cho_solve(factor, C.T @ Y, check_finite=False)
        cov = cho_solve(factor, np.eye(p), check_finite=False)
        # y^T y - m^T Lambda m, written with m^T (C^T y) to avoid forming Lambda m.
        b = b0 + 0.5 * (np.einsum("ij,ij->j", Y, Y) - np.einsum("ij,ij->j", mean, C.T @ Y))
        return cls(np.asfortranarray(mean), np.asfortranarray(cov), a0 + 0.5 * n, b, n)

    def update(self, c: np.ndarray, y: np.ndarray) -> None:
        """Absorb one sample in place: c (p,) features, y (k,) targets; O(p^2).

        Sherman-Morrison on Lambda^-1 with the symmetric rank-1 BLAS update,
        which keeps the covariance exactly symmetric however many updates run;
        both BLAS calls work in place on the Fortran-ordered arrays.
        """
        k = blas.dsymv(1.0, self.cov, c, lower=0)
        s = 1.0 + c @ k
        err = y - c @ self.mean
        blas.dger(1.0 / s, k, err, a=self.mean, overwrite_a=1)
        blas.dsyr(-1.0 / s, k, a=self.cov, lower=0, overwrite_a=1)
        self.a += 0.5
        self.b += 0.5 * err * err / s
        self.n_seen += 1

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


def _check_prior(prior_scale: float, a0: float, b0: float) -> None:
    if not np.isfinite(prior_scale) or prior_scale <= 0:
        raise ConfigError(f"prior_scale must be a positive number, got {prior_scale!r}")
    if not np.isfinite(a0) or a0 <= 0:
        raise ConfigError(f"a0 must be a positive number, got {a0!r}")
    if not np.isfinite(b0) or b0 <= 0:
        raise ConfigError(f"b0 must be a positive number, got {b0!r}")


class BayesianLinearRegression(MultiOutputMixin, RegressorMixin, BaseEstimator):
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

    def __init__(
        self,
        prior_scale: float = 1.0,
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
        _check_prior(self.prior_scale, self.a0, self.b0)
        X, y = validate_data(self, X, y, multi_output=True, y_numeric=True, dtype=np.float64)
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
            _check_prior(self.prior_scale, self.a0, self.b0)
        X, y = validate_data(
            self, X, y, multi_output=True, y_numeric=True, dtype=np.float64, reset=first
        )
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
        for c, target in zip(self._design(X), Y, strict=True):
            self.posterior_.update(c, target)
        return self

    def predict(
        self, X: np.ndarray, return_std: bool = False
    ) -> np.ndarray | tuple[np.ndarray, np.ndarray]:
        """Predictive mean, and with ``return_std`` the Student-t standard deviation."""
        check_is_fitted(self, "posterior_")
        X = validate_data(self, X, reset=False, dtype=np.float64)
        loc, scale2 = self.posterior_.predict(self._design(X))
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

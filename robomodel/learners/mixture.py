"""Gaussian mixture regression (GMR): a mixture over the joint (x, y), conditioned on x.

EM (scikit-learn's ``GaussianMixture``, full covariances) fits
:math:`p(x, y) = \\sum_k \\pi_k N([x; y]; \\mu_k, \\Sigma_k)`; the regression is the conditional
:math:`p(y \\mid x)`, itself a mixture of Gaussians (Ghahramani & Jordan 1994; Calinon's and
Hersch et al.'s GMR for robot learning; Stulp & Sigaud's unified view of the family).
"""

from __future__ import annotations

import math
import warnings
from typing import Any, ClassVar

import numpy as np
from scipy.linalg import solve_triangular
from scipy.special import logsumexp
from sklearn.base import BaseEstimator, MultiOutputMixin, RegressorMixin
from sklearn.exceptions import ConvergenceWarning
from sklearn.mixture import GaussianMixture
from sklearn.utils.validation import check_is_fitted, validate_data

from robomodel.errors import ConfigError, ModelError
from robomodel.learners._columns import standardisation
from robomodel.learners._params import RANDOM_STATE, Constraints, Integer, Real, check_params
from robomodel.learners._validation import checked_predictions, checked_xy, validated_x
from robomodel.learners.unified import UnifiedModel
from robomodel.saving import Saveable

__all__ = ["GMR"]

# Elements of one (components, queries, features) block in predict (about 16 MB of float64).
_CHUNK_ELEMENTS = 2**21


class GMR(Saveable, MultiOutputMixin, RegressorMixin, BaseEstimator):
    r"""Gaussian mixture regression with full covariances, fitted by EM.

    With :math:`\mu_k = [\mu_{x,k}; \mu_{y,k}]` and
    :math:`\Sigma_k = [[\Sigma_{xx}, \Sigma_{xy}], [\Sigma_{yx}, \Sigma_{yy}]]_k`, the conditional
    :math:`p(y \mid x) = \sum_k h_k(x) N(y; \mu_{y|x,k}(x), \Sigma_{y|x,k})` has

    .. math::

        h_k(x) = \frac{\pi_k N(x; \mu_{x,k}, \Sigma_{xx,k})}{\sum_l \pi_l N(x; \mu_{x,l},
        \Sigma_{xx,l})},\quad
        \mu_{y|x,k} = \mu_{y,k} + \Sigma_{yx,k}\Sigma_{xx,k}^{-1}(x - \mu_{x,k}),\quad
        \Sigma_{y|x,k} = \Sigma_{yy,k} - \Sigma_{yx,k}\Sigma_{xx,k}^{-1}\Sigma_{xy,k},

    the prediction :math:`m(x) = \sum_k h_k \mu_{y|x,k}` and the predictive covariance
    :math:`\sum_k h_k (\Sigma_{y|x,k} + \mu_{y|x,k}\mu_{y|x,k}^\top) - m m^\top`, computed as
    :math:`\sum_k h_k (\Sigma_{y|x,k} + (\mu_{y|x,k} - m)(\mu_{y|x,k} - m)^\top)` (the same in
    exact maths, without the cancellation of two large near-equal terms). The responsibilities
    are computed in log space (log-sum-exp), so far from every component the nearest one in
    Mahalanobis distance takes the whole weight instead of 0/0.

    EM runs on the standardised joint data (statistics stored), so ``reg_covar`` is in
    standardised units; ``means_`` and ``covariances_`` are mapped back to the data's units
    (the conditioning is invariant to that affine map).

    Parameters
    ----------
    n_components : int, default=5
        Number of mixture components K.
    reg_covar : float, default=1e-6
        Added to the diagonal of every covariance in EM (standardised units); keeps
        :math:`\Sigma_{xx,k}` invertible when a component sees nearly collinear points.
    n_init : int, default=1
        EM restarts; the one of highest likelihood is kept.
    max_iter : int, default=200
        EM iterations per restart.
    tol : float, default=1e-3
        EM convergence threshold on the mean log-likelihood gain.
    random_state : int, numpy.random.Generator or None, default=0
        Seeds the k-means initialisation of EM (the only randomness).

    Attributes
    ----------
    weights_ : ndarray of shape (K,)
        Priors :math:`\pi_k`.
    means_ : ndarray of shape (K, n_features + n_outputs)
        Joint means, data units, inputs first.
    covariances_ : ndarray of shape (K, n_features + n_outputs, n_features + n_outputs)
        Joint covariances, data units.
    converged_ : bool
        Whether EM met ``tol`` (a ``ConvergenceWarning`` is issued otherwise).
    lower_bound_ : float
        Mean log-likelihood of the best EM run (standardised data).
    n_iter_ : int
        EM iterations of the best run.
    activation_log_gains_ : ndarray of shape (K,)
        :math:`g_k = \log \pi_k - \tfrac12 \log|\Sigma_{xx,k}|` (data units, shifted so that
        the largest is 0): :math:`h_k \propto e^{g_k}\phi_k(x)` with the unit-height Gaussian
        :math:`\phi_k` of :meth:`unified_model` (see there).
    x_mean_, x_scale_ : ndarray of shape (n_features,)
        Input standardisation.
    y_mean_, y_scale_ : ndarray of shape (n_outputs,)
        Target standardisation.
    n_features_in_ : int
        Number of input columns.
    y_ndim_ : int
        1 or 2: dimensionality of the fitted targets, which ``predict`` returns.

    Examples
    --------
    >>> import numpy as np
    >>> from robomodel.learners.mixture import GMR
    >>> rng = np.random.default_rng(0)
    >>> X = rng.uniform(-3, 3, size=(600, 1))
    >>> y = np.abs(X[:, 0]) + 0.05 * rng.standard_normal(600)
    >>> model = GMR(n_components=2).fit(X, y)
    >>> mean, std = model.predict(np.array([[-2.0], [2.0]]), return_std=True)
    >>> bool(np.allclose(mean, [2.0, 2.0], atol=0.05) and np.all(std < 0.1))
    True
    """

    _parameter_constraints: ClassVar[Constraints] = {
        "n_components": [Integer(1, None)],
        "reg_covar": [Real(0, None, closed="neither")],
        "n_init": [Integer(1, None)],
        "max_iter": [Integer(1, None)],
        "tol": [Real(0, None, closed="neither")],
        "random_state": RANDOM_STATE,
    }

    def __init__(
        self,
        n_components: int = 5,
        *,
        reg_covar: float = 1e-6,
        n_init: int = 1,
        max_iter: int = 200,
        tol: float = 1e-3,
        random_state: int | np.random.Generator | None = 0,
    ) -> None:
        self.n_components = n_components
        self.reg_covar = reg_covar
        self.n_init = n_init
        self.max_iter = max_iter
        self.tol = tol
        self.random_state = random_state

    # ------------------------------------------------------------------ fitting
    def fit(self, X: Any, y: Any) -> GMR:
        """Fit the joint mixture by EM and cache each component's conditional.

        Parameters
        ----------
        X : array-like of shape (n_samples, n_features)
            Inputs.
        y : array-like of shape (n_samples,) or (n_samples, n_outputs)
            Targets.

        Returns
        -------
        self : GMR
            The fitted estimator.
        """
        check_params(self)
        # Validate without recording anything, so that a fit that fails leaves a fitted model
        # as it was; validate_data records the input width and names once EM has succeeded.
        X_in, y_in = X, y
        X, y = checked_xy(X, y)
        Y = y.reshape(len(y), -1)
        n, d = X.shape
        K = int(self.n_components)
        if n < max(K, 2):
            raise ConfigError(
                f"n_components={K} needs at least {max(K, 2)} samples; got n_samples = {n}"
            )
        x_mean, x_scale = standardisation(X)
        y_mean, y_scale = standardisation(Y)
        Z = np.hstack([(X - x_mean) / x_scale, (Y - y_mean) / y_scale])
        seed = int(np.random.default_rng(self.random_state).integers(2**31 - 1))
        gm = GaussianMixture(
            n_components=K,
            covariance_type="full",
            reg_covar=self.reg_covar,
            n_init=self.n_init,
            max_iter=self.max_iter,
            tol=self.tol,
            random_state=seed,
        )
        with warnings.catch_warnings():
            # Our own warning below says which estimator did not converge.
            warnings.simplefilter("ignore", ConvergenceWarning)
            try:
                gm.fit(Z)
            except ValueError as exc:  # a component's covariance collapsed during EM
                raise ModelError(
                    f"GMR: EM failed ({exc}); use fewer components or a larger reg_covar"
                ) from exc
        if not gm.converged_:
            warnings.warn(
                f"GMR: EM did not converge in max_iter={self.max_iter} iterations "
                f"(tol={self.tol}); raise max_iter or tol.",
                ConvergenceWarning,
                stacklevel=2,
            )
        cache = self._conditionals(gm.weights_, gm.means_, gm.covariances_, d)
        validate_data(self, X_in, y_in, multi_output=True, y_numeric=True, dtype=np.float64)
        self.__dict__.update(cache)
        self.x_mean_, self.x_scale_ = x_mean, x_scale
        self.y_mean_, self.y_scale_ = y_mean, y_scale
        self.y_ndim_ = y.ndim
        self.converged_ = bool(gm.converged_)
        self.lower_bound_ = float(gm.lower_bound_)
        self.n_iter_ = int(gm.n_iter_)
        scale = np.concatenate([x_scale, y_scale])
        offset = np.concatenate([x_mean, y_mean])
        self.weights_ = np.asarray(gm.weights_, dtype=np.float64)
        self.means_ = gm.means_ * scale + offset
        self.covariances_ = gm.covariances_ * scale[:, None] * scale[None, :]
        logdet = 2.0 * np.log(np.abs(np.einsum("kii->ki", self._chol))).sum(axis=1)
        logdet += 2.0 * np.log(x_scale).sum()
        gains = np.log(self.weights_) - 0.5 * logdet
        self.activation_log_gains_ = gains - gains.max()
        return self

    @staticmethod
    def _conditionals(
        weights: np.ndarray, means: np.ndarray, covs: np.ndarray, d: int
    ) -> dict[str, np.ndarray]:
        """Each component's conditional in standardised units: what predict needs."""
        K = len(weights)
        Sxx, Sxy, Syy = covs[:, :d, :d], covs[:, :d, d:], covs[:, d:, d:]
        try:
            chol = np.linalg.cholesky(Sxx)  # (K, d, d) lower
        except np.linalg.LinAlgError as exc:
            raise ModelError(
                "GMR: a component's input covariance is not positive definite; raise reg_covar"
            ) from exc
        # A_k = S_yx S_xx^-1, from two triangular solves on S_xy.
        slopes = np.empty((K, Syy.shape[1], d))
        for k in range(K):
            half = solve_triangular(chol[k], Sxy[k], lower=True)
            slopes[k] = solve_triangular(chol[k], half, lower=True, trans="T").T
        cond = Syy - slopes @ Sxy
        cond = 0.5 * (cond + np.swapaxes(cond, 1, 2))
        # log pi_k - log|L_k| - d/2 log(2 pi): the constant of each log-density.
        log_norm = (
            np.log(weights)
            - np.log(np.abs(np.einsum("kii->ki", chol))).sum(axis=1)
            - 0.5 * d * math.log(2.0 * math.pi)
        )
        eye = np.eye(d)
        whiten = np.stack([solve_triangular(c, eye, lower=True) for c in chol])
        return {
            "_chol": chol,
            "_whiten": whiten,  # (K, d, d) L_k^-1
            "_mu_x": means[:, :d].copy(),
            "_mu_y": means[:, d:].copy(),
            "_slopes": slopes,  # (K, m, d)
            "_cond_cov": cond,  # (K, m, m)
            "_log_norm": log_norm,
        }

    # ------------------------------------------------------------------ prediction
    def _components(self, X: Any) -> tuple[np.ndarray, np.ndarray]:
        """Responsibilities (N, K) and standardised component means (N, K, m) at X."""
        check_is_fitted(self)
        X = validated_x(self, X)
        Xs = (X - self.x_mean_) / self.x_scale_
        K, m, d = self._slopes.shape
        log_p = np.empty((len(Xs), K))
        means = np.empty((len(Xs), K, m))
        step = max(1, _CHUNK_ELEMENTS // (K * max(d, m)))
        for s in range(0, len(Xs), step):
            diff = Xs[None, s : s + step, :] - self._mu_x[:, None, :]  # (K, q, d)
            # z_k = L_k^-1 (x - mu_k): |z_k|^2 is the Mahalanobis distance under S_xx,k.
            z = diff @ np.swapaxes(self._whiten, 1, 2)
            log_p[s : s + step] = (self._log_norm[:, None] - 0.5 * (z**2).sum(axis=2)).T
            local = self._mu_y[:, None, :] + diff @ np.swapaxes(self._slopes, 1, 2)  # (K, q, m)
            means[s : s + step] = np.swapaxes(local, 0, 1)
        resp = np.exp(log_p - logsumexp(log_p, axis=1, keepdims=True))
        return resp, means

    def predict(
        self, X: Any, return_std: bool = False
    ) -> np.ndarray | tuple[np.ndarray, np.ndarray]:
        """Conditional mean, and with ``return_std`` the marginal predictive std.

        Parameters
        ----------
        X : array-like of shape (n_samples, n_features)
            Query inputs.
        return_std : bool, default=False
            Also return the square root of the diagonal of :meth:`predict_covariance`.

        Returns
        -------
        mean : ndarray of shape (n_samples,) or (n_samples, n_outputs)
            Same dimensionality as the fitted targets.
        std : ndarray, same shape as mean
            Only when ``return_std`` is true.
        """
        resp, means = self._components(X)
        mean = np.einsum("nk,nkm->nm", resp, means)
        out = checked_predictions(mean * self.y_scale_ + self.y_mean_, "GMR")
        if self.y_ndim_ == 1:
            out = out[:, 0]
        if not return_std:
            return out
        spread = (means - mean[:, None, :]) ** 2
        var = resp @ np.einsum("kmm->km", self._cond_cov) + np.einsum("nk,nkm->nm", resp, spread)
        std = np.sqrt(np.maximum(var, 0.0)) * self.y_scale_
        if self.y_ndim_ == 1:
            std = std[:, 0]
        return out, std

    def predict_covariance(self, X: Any) -> np.ndarray:
        """Full predictive covariance of the mixture :math:`p(y \\mid x)` at each query.

        Parameters
        ----------
        X : array-like of shape (n_samples, n_features)
            Query inputs.

        Returns
        -------
        cov : ndarray of shape (n_samples, n_outputs, n_outputs)
            Data units (also for 1-D targets, where n_outputs is 1).
        """
        resp, means = self._components(X)
        mean = np.einsum("nk,nkm->nm", resp, means)
        dev = means - mean[:, None, :]
        cov = np.einsum("nk,kij->nij", resp, self._cond_cov)
        cov += np.einsum("nk,nki,nkj->nij", resp, dev, dev)
        return cov * self.y_scale_[:, None] * self.y_scale_[None, :]

    # ------------------------------------------------------------------ unified view
    def unified_model(self) -> UnifiedModel:
        r"""The mixture as local linear models: :math:`f(x) = \sum_k \bar\phi_k(x)
        (a_k^\top (x - c_k) + b_k)`.

        Centres :math:`c_k = \mu_{x,k}`, metrics :math:`D_k = \Sigma_{xx,k}^{-1}`, slopes
        :math:`a_k = (\Sigma_{yx,k}\Sigma_{xx,k}^{-1})^\top` of shape (d, m), offsets
        :math:`b_k = \mu_{y,k}`; everything in data units.

        Limits of the equivalence. GMR weights component k by
        :math:`h_k \propto \pi_k |2\pi\Sigma_{xx,k}|^{-1/2}\phi_k(x) = e^{g_k + c}\phi_k(x)`,
        the unified form by the unit-height :math:`\phi_k` alone (Stulp & Sigaud's
        :math:`\pi_e = 1`); a constant gain per Gaussian cannot be folded into its centre or
        metric. So ``UnifiedModel.predict`` equals :meth:`predict` exactly (to rounding) when
        all gains :math:`g_k` (``activation_log_gains_``) are equal, e.g. with one component
        or components of equal prior and equal :math:`|\Sigma_{xx}|`; otherwise it is this
        model with the gains dropped, and :meth:`predict` is reproduced exactly by the
        unified fields with activations :math:`e^{g_k}\phi_k(x)`. Also, ``UnifiedModel``
        normalises in linear space, so where every :math:`\phi_k` underflows (about 38
        Mahalanobis units from every centre) it returns 0 while :meth:`predict`, in log
        space, follows the nearest component.
        """
        check_is_fitted(self)
        d = self.n_features_in_
        Sxx = self.covariances_[:, :d, :d]
        Sxy = self.covariances_[:, :d, d:]
        metrics = np.linalg.inv(Sxx)
        metrics = 0.5 * (metrics + np.swapaxes(metrics, 1, 2))
        slopes = np.linalg.solve(Sxx, Sxy)  # (K, d, m) = (S_yx S_xx^-1)^T
        return UnifiedModel(
            kind="local-linear",
            centres=self.means_[:, :d].copy(),
            metrics=metrics,
            weights=self.means_[:, d:].copy(),
            slopes=slopes,
        )

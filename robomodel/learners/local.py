"""Locally weighted Bayesian regression (LWBR): a local linear model per query, conjugate prior.

Memory-based, as in Atkeson, Moore & Schaal's locally weighted learning and its Bayesian form
(Moore, Schneider & Deng; used by Schneider 1997 and Bagnell & Schneider 2001 to learn dynamics):
every query fits a linear model to the training points weighted by their distance to it, with a
Normal-Inverse-Gamma prior, and predicts a Student-t.
"""

from __future__ import annotations

import math
import warnings
from numbers import Integral, Real
from typing import Any

import numpy as np
from sklearn.base import BaseEstimator, MultiOutputMixin, RegressorMixin
from sklearn.neighbors import KDTree
from sklearn.utils.validation import check_is_fitted, check_X_y, validate_data

from robomodel.errors import ConfigError

__all__ = ["LWBR"]

# Elements of one (queries, neighbours, features) block in predict (about 16 MB of float64).
_CHUNK_ELEMENTS = 2**21


def _fast_valid(est: BaseEstimator, X: Any) -> bool:
    """True when X is already what ``validate_data(est, X, reset=False)`` would return.

    validate_data costs about 100 us per call; a rollout calls predict thousands of times with
    one float64 row. Anything else takes the full sklearn path, with sklearn's own errors.
    """
    return (
        type(X) is np.ndarray
        and X.dtype == np.float64
        and X.ndim == 2
        and X.shape[0] > 0
        and X.shape[1] == est.n_features_in_
        and not hasattr(est, "feature_names_in_")
        and bool(np.isfinite(X).all())
    )


class LWBR(MultiOutputMixin, RegressorMixin, BaseEstimator):
    r"""Locally weighted Bayesian linear regression with a Normal-Inverse-Gamma prior.

    For a query :math:`x_*`, training point :math:`i` gets the weight
    :math:`w_i = \exp(-\tfrac12 \lVert (x_i - x_*) / h \rVert^2)` (inputs standardised,
    per-dimension bandwidths :math:`h`), and the local model
    :math:`y = \beta^\top \phi(x) + \varepsilon`, :math:`\phi(x) = [1, x - x_*]`, has the
    prior :math:`\beta \mid s^2 \sim N(0, s^2 V_0)`, :math:`V_0 = \text{prior\_scale}^2 I`,
    :math:`s^2 \sim \text{Inv-Gamma}(a_0, b_0)` (a Gamma prior on the noise precision) and the
    weighted likelihood
    :math:`\prod_i N(y_i; \beta^\top\phi_i, s^2 / w_i)`. The posterior is closed-form:

    .. math::

        \Lambda = V_0^{-1} + \Phi^\top W \Phi,\quad m = \Lambda^{-1}\Phi^\top W y,\quad
        a = a_0 + \tfrac12 \textstyle\sum_i w_i,\quad
        b = b_0 + \tfrac12 (y^\top W y - m^\top \Lambda m),

    and the prediction at :math:`x_*` (where :math:`\phi(x_*) = e_0`) is a Student-t with
    location :math:`m_0`, squared scale :math:`(b/a)(1 + e_0^\top \Lambda^{-1} e_0)` and
    :math:`\nu = 2a` degrees of freedom. ``return_std=True`` gives the Student-t's standard
    deviation :math:`\sqrt{\text{scale}^2\,\nu / (\nu - 2)}`; it is infinite when
    :math:`\nu \le 2` (possible only when ``a0 <= 1``), and then ``inf`` is returned with a
    ``RuntimeWarning``. The default ``a0 = 1.5`` keeps :math:`\nu \ge 3`.

    Inputs and targets are standardised internally (statistics stored): bandwidths, the prior
    and :math:`b_0` are in standardised units. All outputs share the weights and
    :math:`\Lambda`, so each query costs one :math:`(d+1) \times (d+1)` solve for all outputs;
    queries are solved together as batched stacks.

    For speed each query uses only its ``n_neighbors`` nearest training points in the
    bandwidth-scaled metric (the points of largest weight; a KD-tree is built once in ``fit``):
    the far points it drops carry weights below :math:`\exp(-r^2/2)` at the neighbour radius
    :math:`r`. ``n_neighbors=None`` uses every training point.

    ``bandwidth="auto"`` picks an isotropic bandwidth (in standardised units) from
    ``bandwidth_grid`` by leave-one-out mean squared error (standardised, averaged over
    outputs) on a seeded subsample of ``n_loo`` TRAINING points, each predicted from all the
    other training points; no other data is used. Note that with time-series rows the nearest
    rows of a held-out row are its own neighbours in time, which favours small bandwidths.

    Parameters
    ----------
    bandwidth : float, array-like of shape (n_features,) or "auto", default=1.0
        Kernel bandwidths on standardised inputs (one for all dimensions, or one each).
    n_neighbors : int or None, default=200
        Training points used per query (capped at the training-set size); ``None``: all.
    prior_scale : float, default=10.0
        Prior standard deviation of the local coefficients in units of the noise standard
        deviation (:math:`V_0 = \text{prior\_scale}^2 I`); it acts as a ridge penalty
        :math:`1/\text{prior\_scale}^2` on the weighted least squares, which keeps directions
        the neighbours do not span (trajectory data) at zero slope, and shrinks the local value
        (the intercept) toward the targets' mean where the weights are small.
    a0 : float, default=1.5
        Shape of the Inverse-Gamma prior on the noise variance (pseudo-count :math:`2 a_0`).
    b0 : float, default=1e-3
        Scale of the Inverse-Gamma prior on the noise variance, in standardised target units
        (prior mean noise variance :math:`b_0 / (a_0 - 1)`).
    bandwidth_grid : tuple of float, default=(0.25, 0.5, 1.0, 2.0, 4.0)
        Candidate isotropic bandwidths for ``bandwidth="auto"``.
    n_loo : int, default=500
        Training points held out, one at a time, for ``bandwidth="auto"``.
    random_state : int, numpy.random.Generator or None, default=0
        Seed of the leave-one-out subsample (the only randomness).

    Attributes
    ----------
    bandwidth_ : ndarray of shape (n_features,)
        Bandwidths used, standardised units.
    bandwidth_scores_ : ndarray of shape (len(bandwidth_grid),) or None
        Leave-one-out MSE of each grid bandwidth (``bandwidth="auto"`` only).
    n_neighbors_ : int
        Neighbours used per query.
    X_train_ : ndarray of shape (n_samples, n_features)
        Standardised training inputs.
    Y_train_ : ndarray of shape (n_samples, n_outputs)
        Standardised training targets.
    tree_ : sklearn.neighbors.KDTree or None
        KD-tree on ``X_train_ / bandwidth_`` (``None`` when every point is used).
    x_mean_, x_scale_ : ndarray of shape (n_features,)
        Input standardisation (columns with zero spread get scale 1).
    y_mean_, y_scale_ : ndarray of shape (n_outputs,)
        Target standardisation.
    n_features_in_ : int
        Number of input columns.
    y_ndim_ : int
        1 or 2: dimensionality of the fitted targets, which ``predict`` returns.

    Examples
    --------
    >>> import numpy as np
    >>> from robomodel.learners.local import LWBR
    >>> rng = np.random.default_rng(0)
    >>> X = rng.uniform(-3, 3, size=(500, 1))
    >>> y = np.sin(X[:, 0])
    >>> model = LWBR(bandwidth=0.2, n_neighbors=50).fit(X, y)
    >>> mean, std = model.predict(np.array([[0.5]]), return_std=True)
    >>> bool(abs(mean[0] - np.sin(0.5)) < 0.01)
    True
    """

    def __init__(
        self,
        bandwidth: float | Any = 1.0,
        n_neighbors: int | None = 200,
        prior_scale: float = 10.0,
        a0: float = 1.5,
        b0: float = 1e-3,
        bandwidth_grid: tuple[float, ...] = (0.25, 0.5, 1.0, 2.0, 4.0),
        n_loo: int = 500,
        random_state: int | np.random.Generator | None = 0,
    ) -> None:
        self.bandwidth = bandwidth
        self.n_neighbors = n_neighbors
        self.prior_scale = prior_scale
        self.a0 = a0
        self.b0 = b0
        self.bandwidth_grid = bandwidth_grid
        self.n_loo = n_loo
        self.random_state = random_state

    # ------------------------------------------------------------------ validation
    def _check_params(self, n_features: int) -> np.ndarray | None:
        """Validate hyperparameters; return the bandwidth array, or None for "auto"."""

        def positive(name: str, value: Any) -> None:
            ok = isinstance(value, Real) and not isinstance(value, bool)
            if not ok or not math.isfinite(value) or value <= 0:
                raise ConfigError(f"{name} must be a finite number > 0; got {value!r}")

        for name in ("prior_scale", "a0", "b0"):
            positive(name, getattr(self, name))
        nn = self.n_neighbors
        if nn is not None and (isinstance(nn, bool) or not isinstance(nn, Integral) or nn < 1):
            raise ConfigError(f"n_neighbors must be None or an integer >= 1; got {nn!r}")
        if isinstance(self.n_loo, bool) or not isinstance(self.n_loo, Integral) or self.n_loo < 1:
            raise ConfigError(f"n_loo must be an integer >= 1; got {self.n_loo!r}")
        rs = self.random_state
        if not (rs is None or isinstance(rs, np.random.Generator)):
            if isinstance(rs, bool) or not isinstance(rs, Integral) or rs < 0:
                raise ConfigError(
                    f"random_state must be None, a non-negative int or a numpy Generator; "
                    f"got {rs!r}"
                )
        if isinstance(self.bandwidth, str):
            if self.bandwidth != "auto":
                raise ConfigError(
                    f"bandwidth must be a positive number, an array of n_features positive "
                    f"numbers or 'auto'; got {self.bandwidth!r}"
                )
            grid = self.bandwidth_grid
            try:
                grid_arr = np.asarray(grid, dtype=np.float64)
            except (TypeError, ValueError):
                grid_arr = np.array([np.nan])
            if grid_arr.ndim != 1 or grid_arr.size == 0 or not np.all(np.isfinite(grid_arr)):
                raise ConfigError(f"bandwidth_grid must be a non-empty sequence; got {grid!r}")
            if np.any(grid_arr <= 0):
                raise ConfigError(f"bandwidth_grid values must be > 0; got {grid!r}")
            return None
        try:
            h = np.asarray(self.bandwidth, dtype=np.float64)
        except (TypeError, ValueError):
            raise ConfigError(
                f"bandwidth must be a positive number, an array of n_features positive numbers "
                f"or 'auto'; got {self.bandwidth!r}"
            ) from None
        if h.ndim == 0:
            h = np.full(n_features, float(h))
        if h.shape != (n_features,) or not np.all(np.isfinite(h)) or np.any(h <= 0):
            raise ConfigError(
                f"bandwidth must be a positive number or an array of {n_features} positive "
                f"finite numbers (one per input column); got {self.bandwidth!r}"
            )
        return h

    # ------------------------------------------------------------------ fitting
    def fit(self, X: Any, y: Any) -> LWBR:
        """Store the (standardised) training data and build the neighbour tree.

        Parameters
        ----------
        X : array-like of shape (n_samples, n_features)
            Inputs.
        y : array-like of shape (n_samples,) or (n_samples, n_outputs)
            Targets.

        Returns
        -------
        self : LWBR
            The fitted estimator.
        """
        # Hyperparameters first (the bandwidth's length needs the input width), so that a bad
        # one raises before validate_data records anything on the estimator.
        X_checked, _ = check_X_y(X, y, multi_output=True, y_numeric=True, dtype=np.float64)
        h = self._check_params(X_checked.shape[1])
        X, y = validate_data(self, X, y, multi_output=True, y_numeric=True, dtype=np.float64)
        Y = y.reshape(len(y), -1)
        n = len(X)
        x_mean, x_scale = X.mean(axis=0), X.std(axis=0)
        y_mean, y_scale = Y.mean(axis=0), Y.std(axis=0)
        # A constant column carries no information; scale 1 avoids dividing by zero.
        x_scale[x_scale <= 1e-12 * np.maximum(1.0, np.abs(x_mean))] = 1.0
        y_scale[y_scale <= 1e-12 * np.maximum(1.0, np.abs(y_mean))] = 1.0
        self.x_mean_, self.x_scale_ = x_mean, x_scale
        self.y_mean_, self.y_scale_ = y_mean, y_scale
        self.X_train_ = (X - x_mean) / x_scale
        self.Y_train_ = (Y - y_mean) / y_scale
        self.y_ndim_ = y.ndim
        self.n_neighbors_ = n if self.n_neighbors is None else min(int(self.n_neighbors), n)
        self.bandwidth_scores_ = None
        if h is None:
            h = self._select_bandwidth(np.random.default_rng(self.random_state))
        self.bandwidth_ = h
        use_tree = self.n_neighbors_ < n
        self.tree_ = KDTree(self.X_train_ / h) if use_tree else None
        return self

    def _select_bandwidth(self, rng: np.random.Generator) -> np.ndarray:
        """Isotropic bandwidth from the grid by leave-one-out MSE on training points."""
        n, d = self.X_train_.shape
        grid = np.asarray(self.bandwidth_grid, dtype=np.float64)
        held = np.sort(rng.choice(n, size=min(self.n_loo, n), replace=False))
        if n == 1:  # nothing to leave one out against; any bandwidth is as good
            self.bandwidth_scores_ = np.zeros(len(grid))
            return np.full(d, grid[0])
        # An isotropic scale does not change the neighbour order: one search serves every
        # bandwidth. Ask for one more neighbour and drop the held-out point itself.
        kk = min(self.n_neighbors_ + 1, n)
        if kk < n:
            _, idx = KDTree(self.X_train_).query(self.X_train_[held], k=kk)
        else:
            idx = np.broadcast_to(np.arange(n), (len(held), n))
        keep = idx != held[:, None]
        # Rows where the point itself was not among the neighbours (exact ties): drop the last.
        short = keep.sum(axis=1) == kk
        keep[short, -1] = False
        idx = idx[keep].reshape(len(held), kk - 1)
        scores = np.empty(len(grid))
        for g, c in enumerate(grid):
            mean, _ = self._solve(self.X_train_[held], idx, np.full(d, c), need_std=False)
            scores[g] = np.mean((mean - self.Y_train_[held]) ** 2)
        self.bandwidth_scores_ = scores
        return np.full(d, grid[int(np.argmin(scores))])

    # ------------------------------------------------------------------ prediction
    def _solve(
        self, Xq: np.ndarray, idx: np.ndarray, h: np.ndarray, need_std: bool
    ) -> tuple[np.ndarray, np.ndarray | None]:
        """Local posterior at standardised queries Xq (Q, d) over neighbours idx (Q, K).

        Returns the standardised mean (Q, k) and, if asked, the Student-t std (Q, k).
        """
        d = Xq.shape[1]
        p = d + 1
        q_n, K = idx.shape
        k = self.Y_train_.shape[1]
        mean = np.empty((q_n, k))
        std = np.empty((q_n, k)) if need_std else None
        inv_v0 = 1.0 / self.prior_scale**2
        step = max(1, _CHUNK_ELEMENTS // (K * p))
        for s in range(0, q_n, step):
            ii = idx[s : s + step]
            q = len(ii)
            diff = self.X_train_[ii] - Xq[s : s + step, None, :]  # (q, K, d)
            w = np.exp(-0.5 * ((diff / h) ** 2).sum(axis=2))  # (q, K)
            Yn = self.Y_train_[ii]  # (q, K, k)
            phi = np.empty((q, K, p))
            phi[:, :, 0] = 1.0
            phi[:, :, 1:] = diff
            wphi = phi * w[:, :, None]
            lam = np.swapaxes(wphi, 1, 2) @ phi  # (q, p, p)
            lam[:, np.arange(p), np.arange(p)] += inv_v0
            rhs = np.swapaxes(wphi, 1, 2) @ Yn  # (q, p, k)
            # One solve per query for all outputs, with e0 appended for Lambda^-1 e0.
            rhs_e0 = np.concatenate([rhs, np.zeros((q, p, 1))], axis=2)
            rhs_e0[:, 0, k] = 1.0
            sol = np.linalg.solve(lam, rhs_e0)
            m = sol[:, :, :k]  # (q, p, k)
            mean[s : s + step] = m[:, 0, :]
            if std is None:
                continue
            # y'Wy - m'Lambda m, computed as the weighted residual plus the prior term: the same
            # in exact maths, without the cancellation of two large near-equal numbers.
            resid = Yn - phi @ m  # (q, K, k)
            quad = np.einsum("qk,qkj->qj", w, resid**2) + inv_v0 * (m**2).sum(axis=1)
            a = self.a0 + 0.5 * w.sum(axis=1)  # (q,)
            b = self.b0 + 0.5 * quad  # (q, k)
            c00 = sol[:, 0, k]  # e0' Lambda^-1 e0
            scale2 = (b / a[:, None]) * (1.0 + c00[:, None])
            nu = 2.0 * a
            with np.errstate(divide="ignore", invalid="ignore"):
                factor = np.where(nu > 2.0, nu / (nu - 2.0), np.inf)
            std[s : s + step] = np.sqrt(scale2 * factor[:, None])
        return mean, std

    def predict(
        self, X: Any, return_std: bool = False
    ) -> np.ndarray | tuple[np.ndarray, np.ndarray]:
        """Predictive mean (and Student-t standard deviation) at each query row.

        Parameters
        ----------
        X : array-like of shape (n_samples, n_features)
            Query inputs.
        return_std : bool, default=False
            Also return the predictive standard deviation (of the Student-t predictive of a
            noisy target).

        Returns
        -------
        mean : ndarray of shape (n_samples,) or (n_samples, n_outputs)
            Predictive mean, same dimensionality as the fitted targets.
        std : ndarray, same shape as mean
            Only when ``return_std`` is true; ``inf`` where the degrees of freedom are <= 2.
        """
        check_is_fitted(self)
        if not _fast_valid(self, X):
            X = validate_data(self, X, reset=False, dtype=np.float64)
        Xq = (X - self.x_mean_) / self.x_scale_
        if self.tree_ is None:
            idx = np.broadcast_to(np.arange(len(self.X_train_)), (len(Xq), len(self.X_train_)))
        else:
            idx = self.tree_.query(Xq / self.bandwidth_, k=self.n_neighbors_, return_distance=False)
        mean, std = self._solve(Xq, idx, self.bandwidth_, need_std=return_std)
        mean = mean * self.y_scale_ + self.y_mean_
        if self.y_ndim_ == 1:
            mean = mean[:, 0]
        if not return_std:
            return mean
        if not np.all(np.isfinite(std)):
            warnings.warn(
                "LWBR: the Student-t predictive has nu = 2a <= 2 degrees of freedom at some "
                "queries (weights near zero and a0 <= 1); its variance is infinite and std is "
                "inf there. Use a0 > 1 for a finite std everywhere.",
                RuntimeWarning,
                stacklevel=2,
            )
        std = std * self.y_scale_
        if self.y_ndim_ == 1:
            std = std[:, 0]
        return mean, std

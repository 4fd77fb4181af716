r"""Weighted sums of basis functions: RBFN, kernel ridge, and two random-feature learners.

Every learner here predicts :math:`f(x) = \sum_e \phi_e(x)\,w_e` (Stulp and Sigaud 2015,
eq. 11) and differs only in its features and in how the weights are computed:

========== =============================================== ==================================
learner    features :math:`\phi_e`                          weights
========== =============================================== ==================================
RBFN       E Gaussians on a grid or at k-means centres     regularised least squares
KRR        one Gaussian kernel per training point          :math:`(\lambda I + K)^{-1} y`
I-RFRLS    D random cosines (random Fourier features)      recursive regularised LS
I-SSGPR    D random frequencies, cosine and sine           recursive Bayesian posterior (GP)
========== =============================================== ==================================

``unified_model()`` returns the weighted-sum view. For the two random-feature learners the
``centres`` are the random frequencies :math:`\omega_e`: they index the features (a frequency,
in radians per input unit) and are not locations in the input space.
"""

from __future__ import annotations

import math
from typing import Any, ClassVar, Literal

import numpy as np
from scipy.linalg import LinAlgError, blas, cho_factor, cho_solve, cholesky, solve_triangular
from scipy.optimize import minimize
from scipy.special import logsumexp
from sklearn.base import BaseEstimator, MultiOutputMixin, RegressorMixin
from sklearn.cluster import KMeans
from sklearn.kernel_ridge import KernelRidge as _SkKernelRidge
from sklearn.utils.validation import check_is_fitted, validate_data

from robomodel.errors import ConfigError, DataError, ModelError
from robomodel.learners._params import (
    RANDOM_STATE,
    ArrayLike,
    Boolean,
    Constraints,
    Integer,
    Options,
    Real,
    check_params,
)
from robomodel.learners._validation import (
    check_fitted,
    checked_predictions,
    checked_xy,
    validated_x,
    validated_xy,
)
from robomodel.learners.linear import RLSState, single_threaded_blas
from robomodel.learners.unified import UnifiedModel
from robomodel.saving import Saveable

__all__ = ["IRFRLS", "ISSGPR", "RBFN", "KernelRidge"]

# Largest number of units a grid RBFN may create (E ** d grows fast with the input width).
_MAX_GRID_UNITS = 20_000


# How the standard-normal frequencies of IRFRLS and ISSGPR are drawn.
FREQUENCY_SAMPLINGS = ("gaussian", "orthogonal")


def standard_frequencies(rng: np.random.Generator, D: int, d: int, sampling: str) -> np.ndarray:
    r"""D frequencies in d dimensions, each row with the standard-normal distribution.

    ``"gaussian"`` draws them independently (Rahimi and Recht 2007). ``"orthogonal"`` draws
    blocks of d mutually orthogonal directions (the Q of a Gaussian matrix's QR), each given
    an independent chi(d) norm (Yu et al. 2016, orthogonal random features): every row is
    still N(0, I), so the kernel estimate stays unbiased, but the rows of a block cannot
    cluster and the estimate's variance falls.
    """
    if sampling == "gaussian":
        return rng.standard_normal((D, d))
    blocks = []
    for _ in range(-(-D // d)):
        Q, R = np.linalg.qr(rng.standard_normal((d, d)))
        Q *= np.sign(np.diag(R))  # the Haar measure, not QR's sign convention
        blocks.append(np.sqrt(rng.chisquare(d, size=d))[:, None] * Q.T)
    return np.vstack(blocks)[:D]


# ------------------------------------------------------------------------- validation helpers
# A width or length scale: one positive number, or one per input column (checked at fit).
_SCALES = ArrayLike(ndims=(0, 1), low=0, closed="neither")


def _scales(name: str, value: Any, d: int) -> np.ndarray:
    """A positive scalar or (d,) array of positive numbers, as a (d,) float64 array."""
    try:
        arr = np.asarray(value, dtype=np.float64)
    except (TypeError, ValueError):
        arr = np.array(np.nan)
    if arr.ndim == 0:
        arr = np.full(d, float(arr))
    if arr.shape != (d,) or not np.all(np.isfinite(arr)) or np.any(arr <= 0):
        raise ConfigError(
            f"{name} must be a positive number or {d} positive finite numbers (one per input "
            f"column); got {value!r}"
        )
    return arr


def _check_data(X: Any, y: Any) -> tuple[np.ndarray, np.ndarray]:
    """Validate (X, y) without recording anything on the estimator: the hyperparameter checks
    need the input width, and a bad hyperparameter must leave the estimator unchanged."""
    return checked_xy(X, y)


def _diag_metrics(inv_sq: np.ndarray, E: int) -> np.ndarray:
    """(E, d, d) diagonal metrics from (d,) or (E, d) inverse squared widths."""
    inv_sq = np.broadcast_to(inv_sq, (E, inv_sq.shape[-1]))
    metrics = np.zeros((E, inv_sq.shape[1], inv_sq.shape[1]))
    idx = np.arange(inv_sq.shape[1])
    metrics[:, idx, idx] = inv_sq
    return metrics


# ------------------------------------------------------------------------------------- RBFN
class RBFN(Saveable, MultiOutputMixin, RegressorMixin, BaseEstimator):
    r"""Radial basis function network: E Gaussian features, weights by regularised LS.

    .. math::

        \phi_e(x) = \exp\!\big(-\tfrac12 \textstyle\sum_l (x_l - c_{el})^2 / \sigma_{el}^2\big),
        \qquad w = (G^\top G + \alpha I)^{-1} G^\top Y,\qquad f(x) = \phi(x)^\top w,

    with :math:`G_{ne} = \phi_e(x_n)` the Gram matrix (eq. 13-14 of the slides, regularised).
    The normalised RBFN uses :math:`\phi_e / \sum_{e'} \phi_{e'}` instead (computed with a
    log-sum-exp, so it stays defined far from every centre).

    Centres: ``"grid"`` puts ``n_centres`` equally spaced centres per input dimension between
    the training minimum and maximum (``n_centres ** d`` units); ``"kmeans"`` puts
    ``n_centres`` units in all at the k-means centres of the training inputs (sklearn
    ``KMeans``, seeded; at most one unit per distinct input row).

    Widths, when ``width`` is None (the rule):

    - grid: :math:`\sigma_l = \text{overlap} \cdot \Delta_l` along each dimension, with
      :math:`\Delta_l` the grid spacing (the range of dimension l when it has one centre,
      1 when the range is 0);
    - kmeans: isotropic :math:`\sigma_e = \text{overlap} \cdot` the distance from
      :math:`c_e` to its nearest other centre (with one centre: the mean standard deviation
      of the inputs, or 1).

    With ``overlap = 1`` two grid neighbours' Gaussians cross at :math:`e^{-1/8} \approx 0.88`;
    ``overlap`` :math:`= 1/\sqrt{8 \ln 2} \approx 0.42` makes them cross at 0.5.

    Parameters
    ----------
    n_centres : int, default=10
        Units per input dimension (grid) or in all (kmeans).
    centres : {"kmeans", "grid"}, default="kmeans"
        Where the units go.
    width : float, array-like of shape (n_features,) or None, default=None
        Standard deviation of every unit (one value, or one per input dimension); None:
        the rule above.
    overlap : float, default=1.0
        Factor of the width rule.
    alpha : float, default=1e-3
        Ridge penalty on the weights (0: plain least squares, minimum norm).
    normalize : bool, default=False
        Normalised RBFN.
    random_state : int, numpy.random.Generator or None, default=0
        Seed of k-means (the only randomness).

    Attributes
    ----------
    centres_ : ndarray of shape (n_units, n_features)
        Unit centres.
    widths_ : ndarray of shape (n_units, n_features)
        Unit standard deviations along each input dimension.
    weights_ : ndarray of shape (n_units, n_outputs)
        Output weights.
    n_units_ : int
        Number of units E.
    n_features_in_ : int
        Number of input columns.
    y_ndim_ : int
        1 or 2, the dimensionality of the fitted targets.

    Examples
    --------
    >>> import numpy as np
    >>> from robomodel.learners.basis import RBFN
    >>> X = np.linspace(0, 2 * np.pi, 200)[:, None]
    >>> m = RBFN(n_centres=15, centres="grid", alpha=1e-8).fit(X, np.sin(X[:, 0]))
    >>> bool(np.mean((m.predict(X) - np.sin(X[:, 0])) ** 2) < 1e-4)
    True
    """

    _parameter_constraints: ClassVar[Constraints] = {
        "n_centres": [Integer(1, None)],
        "centres": [Options("kmeans", "grid")],
        "width": [None, _SCALES],
        "overlap": [Real(0, None, closed="neither")],
        "alpha": [Real(0, None, closed="left")],
        "normalize": [Boolean()],
        "random_state": RANDOM_STATE,
    }

    def __init__(
        self,
        n_centres: int = 10,
        *,
        centres: Literal["kmeans", "grid"] = "kmeans",
        width: float | Any | None = None,
        overlap: float = 1.0,
        alpha: float = 1e-3,
        normalize: bool = False,
        random_state: int | np.random.Generator | None = 0,
    ) -> None:
        self.n_centres = n_centres
        self.centres = centres
        self.width = width
        self.overlap = overlap
        self.alpha = alpha
        self.normalize = normalize
        self.random_state = random_state

    def __sklearn_tags__(self) -> Any:
        tags = super().__sklearn_tags__()
        # sklearn's check_regressors_train wants R^2 > 0.5 on 10 inputs: a coarse grid (few
        # centres per dimension, as a 10-D grid must have) cannot promise it.
        tags.regressor_tags.poor_score = self.centres == "grid"
        return tags

    def _check_params(self, d: int) -> np.ndarray | None:
        check_params(self)
        E = int(self.n_centres)
        if self.centres == "grid" and E**d > _MAX_GRID_UNITS:
            raise ConfigError(
                f"a grid of {E} centres per dimension over {d} inputs has {E**d} units (more "
                f"than {_MAX_GRID_UNITS}); use fewer centres or centres='kmeans'"
            )
        return None if self.width is None else _scales("width", self.width, d)

    def _place(self, X: np.ndarray, width: np.ndarray | None) -> tuple[np.ndarray, np.ndarray]:
        """Centres (E, d) and widths (E, d) from the training inputs."""
        d = X.shape[1]
        E = int(self.n_centres)
        overlap = float(self.overlap)
        if self.centres == "grid":
            lo, hi = X.min(axis=0), X.max(axis=0)
            axes = [np.linspace(a, b, E) for a, b in zip(lo, hi, strict=True)]
            centres = np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1).reshape(-1, d)
            spacing = (hi - lo) / max(E - 1, 1)
            spacing[spacing <= 0] = 1.0
            widths = np.broadcast_to(overlap * spacing, centres.shape)
        else:
            n_distinct = len(np.unique(X, axis=0))
            k = min(E, n_distinct)
            seed = int(np.random.default_rng(self.random_state).integers(2**31 - 1))
            centres = KMeans(n_clusters=k, n_init=4, random_state=seed).fit(X).cluster_centers_
            if k > 1:
                dist = np.sqrt(((centres[:, None] - centres[None]) ** 2).sum(axis=2))
                np.fill_diagonal(dist, np.inf)
                nearest = dist.min(axis=1)  # > 0: k-means centres of distinct rows are distinct
            else:
                spread = float(X.std(axis=0).mean())
                nearest = np.array([spread if spread > 0 else 1.0])
            widths = np.repeat(overlap * nearest[:, None], d, axis=1)
        if width is not None:
            widths = np.broadcast_to(width, centres.shape)
        return np.ascontiguousarray(centres), np.ascontiguousarray(widths, dtype=np.float64)

    def _features(self, X: np.ndarray) -> np.ndarray:
        # sum_l (x_l - c_el)^2 / s_el^2 expanded into three products, so that no (N, E, d)
        # array is formed; round-off can make it slightly negative, hence the clip.
        inv = 1.0 / self.widths_**2  # (E, d)
        sq = (X**2) @ inv.T - 2.0 * X @ (self.centres_ * inv).T
        sq += np.einsum("el,el->e", self.centres_**2, inv)
        log_phi = -0.5 * np.maximum(sq, 0.0)
        if self.normalize:
            return np.exp(log_phi - logsumexp(log_phi, axis=1, keepdims=True))
        return np.exp(log_phi)

    def fit(self, X: Any, y: Any) -> RBFN:
        """Place the units on X (N, d) and solve for the weights on y (N,) or (N, k)."""
        X, y = _check_data(X, y)
        width = self._check_params(X.shape[1])
        X, y = validate_data(self, X, y, multi_output=True, y_numeric=True, dtype=np.float64)
        Y = y.reshape(len(y), -1)
        centres, widths = self._place(X, width)
        if not np.all(widths**2 > 0) or not np.all(np.isfinite(1.0 / widths**2)):
            # Distances are measured in widths, and squared: a width whose square underflows
            # (inputs spread over less than about 1e-154) would make every feature NaN.
            raise DataError(
                f"RBFN: the inputs are too close together to square their distances in float64 "
                f"(smallest receptive-field width {float(widths.min()):.3g}); standardise X "
                "(robomodel.learners.Standardised) or set width",
                field="X",
            )
        self.centres_, self.widths_ = centres, widths
        G = self._features(X)
        alpha = float(self.alpha)
        weights = None
        if alpha > 0:
            gram = G.T @ G
            gram[np.diag_indices_from(gram)] += alpha
            try:
                weights = cho_solve(cho_factor(gram, check_finite=False), G.T @ Y)
            except LinAlgError:  # alpha too small for the conditioning: fall back to lstsq
                weights = None
        if weights is None:
            weights = np.linalg.lstsq(G, Y, rcond=None)[0]
        check_fitted("RBFN", weights_=weights)
        self.weights_ = weights
        self.n_units_ = len(self.centres_)
        self.y_ndim_ = y.ndim
        return self

    def activations(self, X: Any) -> np.ndarray:
        """(N, E) feature values phi_e(x) (normalised for a normalised RBFN)."""
        check_is_fitted(self)
        X = validated_x(self, X)
        return self._features(X)

    def predict(self, X: Any) -> np.ndarray:
        """phi(x)^T w at the rows of X, shape (N,) or (N, k) like the fitted targets."""
        out = checked_predictions(self.activations(X) @ self.weights_, "RBFN")
        return out[:, 0] if self.y_ndim_ == 1 else out

    def unified_model(self) -> UnifiedModel:
        """Gaussian basis functions; a normalised RBFN is local-constant (zero slopes).

        The unified form of the normalised RBFN divides by the sum of activations directly,
        so it differs from ``predict`` only where every activation underflows (beyond about
        38 widths from every centre).
        """
        check_is_fitted(self)
        metrics = _diag_metrics(1.0 / self.widths_**2, self.n_units_)
        if not self.normalize:
            return UnifiedModel("basis", self.centres_.copy(), metrics, self.weights_.copy())
        E, d = self.centres_.shape
        slopes = np.zeros((E, d, self.weights_.shape[1]))
        return UnifiedModel(
            "local-linear", self.centres_.copy(), metrics, self.weights_.copy(), slopes
        )


# ------------------------------------------------------------------------------ KernelRidge
class KernelRidge(Saveable, MultiOutputMixin, RegressorMixin, BaseEstimator):
    r"""Kernel ridge regression with a Gaussian (RBF) kernel: sklearn's ``KernelRidge``.

    .. math::

        k(x, x') = \exp\!\big(-\tfrac12 \textstyle\sum_l (x_l - x'_l)^2 / \ell_l^2\big),\qquad
        w = (\alpha I + K)^{-1} Y,\qquad f(x) = \textstyle\sum_n k(x, x_n)\, w_n

    (eq. 4 of the slides). sklearn's ``gamma`` is :math:`1 / (2 \ell^2)`; per-dimension
    (ARD) length scales are applied by scaling the inputs, with ``gamma = 1/2``.

    Parameters
    ----------
    alpha : float, default=1.0
        Ridge penalty :math:`\alpha > 0` (the noise-to-signal variance ratio of the GP with
        the same kernel, whose posterior mean this is).
    length_scale : float or array-like of shape (n_features,), default=1.0
        Kernel length scales :math:`\ell`, in input units.

    Attributes
    ----------
    X_fit_ : ndarray of shape (n_samples, n_features)
        Training inputs: the centres of the basis functions.
    dual_coef_ : ndarray of shape (n_samples, n_outputs)
        The weights :math:`w` (one row per training point).
    length_scale_ : ndarray of shape (n_features,)
        Length scales used.
    n_features_in_ : int
        Number of input columns.
    y_ndim_ : int
        1 or 2, the dimensionality of the fitted targets.

    Examples
    --------
    >>> import numpy as np
    >>> from robomodel.learners.basis import KernelRidge
    >>> X = np.linspace(0, 6, 50)[:, None]
    >>> m = KernelRidge(alpha=1e-6, length_scale=1.0).fit(X, np.sin(X[:, 0]))
    >>> bool(abs(m.predict(np.array([[1.234]]))[0] - np.sin(1.234)) < 1e-3)
    True
    """

    _parameter_constraints: ClassVar[Constraints] = {
        "alpha": [Real(0, None, closed="neither")],
        "length_scale": [_SCALES],
    }

    def __init__(self, alpha: float = 1.0, *, length_scale: float | Any = 1.0) -> None:
        self.alpha = alpha
        self.length_scale = length_scale

    def fit(self, X: Any, y: Any) -> KernelRidge:
        """Solve for the dual weights on X (N, d), y (N,) or (N, k); O(N^3)."""
        X, y = _check_data(X, y)
        check_params(self)
        alpha = float(self.alpha)
        ls = _scales("length_scale", self.length_scale, X.shape[1])
        X, y = validate_data(self, X, y, multi_output=True, y_numeric=True, dtype=np.float64)
        self._krr = _SkKernelRidge(alpha=alpha, kernel="rbf", gamma=0.5).fit(X / ls, y)
        self.X_fit_ = X.copy()
        self.dual_coef_ = np.reshape(self._krr.dual_coef_, (len(X), -1))
        self.length_scale_ = ls
        self.y_ndim_ = y.ndim
        return self

    def predict(self, X: Any) -> np.ndarray:
        """sum_n k(x, x_n) w_n at the rows of X, shape (N,) or (N, k)."""
        check_is_fitted(self)
        X = validated_x(self, X)
        return checked_predictions(self._krr.predict(X / self.length_scale_), "KernelRidge")

    def unified_model(self) -> UnifiedModel:
        """One Gaussian per training point (k is Gaussian), weights the dual coefficients."""
        check_is_fitted(self)
        metrics = _diag_metrics(1.0 / self.length_scale_**2, len(self.X_fit_))
        return UnifiedModel("basis", self.X_fit_.copy(), metrics, self.dual_coef_.copy())


# ---------------------------------------------------------------------- random features
def _chol_update(R: np.ndarray, x: np.ndarray) -> None:
    """In place: the upper Cholesky factor of R^T R + x x^T, by Givens rotations; O(p^2).

    R must be C-ordered so that each row's tail is contiguous; ``x`` is overwritten.
    """
    p = len(x)
    drot = blas.drot
    for k in range(p):
        rkk, xk = R[k, k], x[k]
        r = math.hypot(rkk, xk)
        if r == 0.0:
            continue
        c, s = rkk / r, xk / r
        R[k, k] = r
        if k + 1 < p:
            # [R_k,k+1: ; x_k+1:] <- [c s; -s c] [R_k,k+1: ; x_k+1:]
            drot(R[k, k + 1 :], x[k + 1 :], c, s, overwrite_x=1, overwrite_y=1)


class IRFRLS(Saveable, MultiOutputMixin, RegressorMixin, BaseEstimator):
    r"""Incremental random-features regularised least squares (Gijsberts and Metta 2011).

    Random Fourier features (Rahimi and Recht) approximate the Gaussian kernel of length
    scales :math:`\ell`, and regularised least squares on them is updated one sample at a
    time:

    .. math::

        z(x) = \sqrt{2/D}\,\cos(W x + b),\quad W_{el} \sim N(0, \ell_l^{-2}),\quad
        b_e \sim U[0, 2\pi),\qquad
        w = (\lambda I + Z^\top Z)^{-1} Z^\top Y,

    so that :math:`z(x)^\top z(x') \approx \exp(-\tfrac12 \sum_l (x_l - x'_l)^2/\ell_l^2)`.

    ``partial_fit`` updates the inverse :math:`P = (\lambda I + Z^\top Z)^{-1}` with the
    Sherman-Morrison formula (``RecursiveLeastSquares``' state with :math:`\delta = 1/\lambda`
    and no forgetting: symmetric rank-1 BLAS updates of one triangle), O(D^2) per sample for
    all outputs; ``fit`` computes the same state in one Cholesky solve. (The paper updates the
    Cholesky factor instead; ``ISSGPR`` here does that.)

    Parameters
    ----------
    n_features : int, default=300
        Number of random features D.
    length_scale : float or array-like of shape (n_features_in,), default=1.0
        Length scales of the approximated Gaussian kernel, in input units.
    alpha : float, default=1.0
        Regularisation :math:`\lambda > 0`.
    sampling : {"gaussian", "orthogonal"}, default="gaussian"
        How the standard-normal frequencies are drawn: independently, or in orthogonal
        blocks (``standard_frequencies``), which approximate the kernel with less variance.
    random_state : int, numpy.random.Generator or None, default=0
        Seed of the random features; the same seed gives the same features.

    Attributes
    ----------
    frequencies_ : ndarray of shape (n_features, n_features_in)
        W, one random frequency per row (radians per input unit).
    phases_ : ndarray of shape (n_features,)
        b.
    length_scale_ : ndarray of shape (n_features_in,)
        Length scales used.
    state_ : robomodel.learners.linear.RLSState
        Weights (D, k), P (D, D) (upper triangle), samples seen.
    n_features_in_ : int
        Number of input columns.
    y_ndim_ : int
        1 or 2, the dimensionality of the fitted targets.

    Examples
    --------
    >>> import numpy as np
    >>> from robomodel.learners.basis import IRFRLS
    >>> rng = np.random.default_rng(0)
    >>> X = rng.uniform(-3, 3, size=(400, 1))
    >>> m = IRFRLS(n_features=100, length_scale=1.0, alpha=1e-3).partial_fit(X, np.sin(X[:, 0]))
    >>> bool(np.max(np.abs(m.predict(X) - np.sin(X[:, 0]))) < 0.02)
    True
    """

    _parameter_constraints: ClassVar[Constraints] = {
        "n_features": [Integer(1, None)],
        "length_scale": [_SCALES],
        "alpha": [Real(0, None, closed="neither")],
        "sampling": [Options(*FREQUENCY_SAMPLINGS)],
        "random_state": RANDOM_STATE,
    }

    def __init__(
        self,
        n_features: int = 300,
        *,
        length_scale: float | Any = 1.0,
        alpha: float = 1.0,
        sampling: str = "gaussian",
        random_state: int | np.random.Generator | None = 0,
    ) -> None:
        self.n_features = n_features
        self.length_scale = length_scale
        self.alpha = alpha
        self.sampling = sampling
        self.random_state = random_state

    def _start(self, X: Any, y: Any) -> tuple[np.ndarray, np.ndarray]:
        """Check the hyperparameters, validate, draw the features; return X, Y (N, k)."""
        X, y = _check_data(X, y)
        check_params(self)
        D, sampling = int(self.n_features), str(self.sampling)
        ls = _scales("length_scale", self.length_scale, X.shape[1])
        X, y = validate_data(self, X, y, multi_output=True, y_numeric=True, dtype=np.float64)
        rng = np.random.default_rng(self.random_state)
        self.frequencies_ = standard_frequencies(rng, D, X.shape[1], sampling) / ls
        self.phases_ = rng.uniform(0.0, 2.0 * np.pi, D)
        self.length_scale_ = ls
        self.y_ndim_ = y.ndim
        return X, y.reshape(len(y), -1)

    def _features(self, X: np.ndarray) -> np.ndarray:
        D = len(self.phases_)
        return math.sqrt(2.0 / D) * np.cos(X @ self.frequencies_.T + self.phases_)

    def fit(self, X: Any, y: Any) -> IRFRLS:
        """Draw the features and solve the regularised LS on X (N, d), y (N,) or (N, k)."""
        X, Y = self._start(X, y)
        self.state_ = RLSState.from_batch(self._features(X), Y, delta=1.0 / float(self.alpha))
        return self

    def partial_fit(self, X: Any, y: Any) -> IRFRLS:
        """Absorb the rows of (X, y) one at a time; the first call draws the features."""
        if not hasattr(self, "state_"):
            X, Y = self._start(X, y)
            self.state_ = RLSState.prior(
                len(self.phases_), Y.shape[1], delta=1.0 / float(self.alpha)
            )
        else:
            X, y = validated_xy(self, X, y, reset=False)
            Y = y.reshape(len(y), -1)
            if Y.shape[1] != self.state_.coef.shape[1]:
                raise ModelError(
                    f"partial_fit got {Y.shape[1]} outputs, the model has "
                    f"{self.state_.coef.shape[1]}"
                )
        with single_threaded_blas():
            for z, target in zip(self._features(X), Y, strict=True):
                self.state_.update(z, target)
        return self

    def predict(self, X: Any) -> np.ndarray:
        """z(x)^T w at the rows of X, shape (N,) or (N, k) like the fitted targets."""
        check_is_fitted(self, "state_")
        X = validated_x(self, X)
        out = checked_predictions(self._features(X) @ self.state_.coef, "IRFRLS")
        return out[:, 0] if self.y_ndim_ == 1 else out

    def unified_model(self) -> UnifiedModel:
        """Fourier features cos(w_e . x + b_e) with weights that include sqrt(2 / D).

        ``centres`` are the frequencies W (they index the features, they are not locations);
        ``metrics`` hold the approximated kernel's diag(1 / l^2); the phases b are in
        ``phases_``.
        """
        check_is_fitted(self, "state_")
        D = len(self.phases_)
        metrics = _diag_metrics(1.0 / self.length_scale_**2, D)
        weights = math.sqrt(2.0 / D) * np.array(self.state_.coef)
        return UnifiedModel("basis", self.frequencies_.copy(), metrics, weights, feature="fourier")


def _ssgp_nlml(
    theta: np.ndarray, omega: np.ndarray, X: np.ndarray, Y: np.ndarray
) -> tuple[float, np.ndarray]:
    """SSGP negative log marginal likelihood per target value, and its gradient.

    theta = [log l (d), log sigma_f, log sigma_n]; omega (D, d) standard-normal frequencies.
    With alpha = A^-1 Phi^T Y, the gradient with respect to Phi is
    k Phi A^-1 - (Y - Phi alpha) alpha^T / sigma_n^2, chained to the parameters by hand.
    """
    n, d = X.shape
    D = len(omega)
    k = Y.shape[1]
    ls, sf, sn2 = np.exp(theta[:d]), math.exp(theta[d]), math.exp(2.0 * theta[d + 1])
    Xs = X / ls
    Z = Xs @ omega.T
    c = sf / math.sqrt(D)
    Phi = np.hstack([c * np.cos(Z), c * np.sin(Z)])
    A = Phi.T @ Phi
    A[np.diag_indices_from(A)] += sn2
    factor = cho_factor(A, lower=False, check_finite=False)
    B = Phi.T @ Y
    alpha = cho_solve(factor, B, check_finite=False)
    A_inv = cho_solve(factor, np.eye(2 * D), check_finite=False)
    yy = float(np.einsum("ij,ij->", Y, Y))
    data_fit = yy - float(np.einsum("ij,ij->", B, alpha))
    logdet = 2.0 * float(np.log(np.diag(factor[0])).sum()) + (n - 2 * D) * math.log(sn2)
    scale = 1.0 / (n * k)
    value = 0.5 * (data_fit / sn2 + k * logdet) * scale + 0.5 * math.log(2.0 * math.pi)
    resid = Y - Phi @ alpha
    G = k * (Phi @ A_inv) - (resid @ alpha.T) / sn2  # d nlml / d Phi (unnormalised)
    grad = np.empty(d + 2)
    grad[d] = float(np.einsum("ij,ij->", G, Phi))  # Phi is proportional to sigma_f
    Gc, Gs = G[:, :D], G[:, D:]
    GZ = Gs * Phi[:, :D] - Gc * Phi[:, D:]  # d/dZ of cos and sin blocks
    grad[:d] = -np.einsum("jr,rj->j", Xs.T @ GZ, omega)  # Z = (X / l) omega^T
    # sigma_n^2 enters the data fit directly and through A, and the log-determinant.
    d_sn2 = (
        -0.5 * data_fit / sn2**2
        + 0.5 * float(np.einsum("ij,ij->", alpha, alpha)) / sn2
        + 0.5 * k * float(np.trace(A_inv))
        + 0.5 * k * (n - 2 * D) / sn2
    )
    grad[d + 1] = 2.0 * sn2 * d_sn2
    return value, grad * scale


def _ssgp_fit_hyperparameters(
    omega: np.ndarray,
    X: np.ndarray,
    Y: np.ndarray,
    init: tuple[np.ndarray, float, float],
    max_opt_iter: int,
) -> tuple[np.ndarray, float, float, float, int]:
    """Maximise the SSGP log marginal likelihood over (length scales, sigma_f, sigma_n).

    The standard-normal frequencies ``omega`` (D, d) stay fixed (W = omega / l): these are the
    features the model will use. Returns (l, sigma_f, sigma_n, log-likelihood per target
    value, iterations run).
    """
    d = X.shape[1]
    rms = math.sqrt(float(np.mean(Y**2)))
    # The noise may not fall below 1e-3 of the targets' RMS: an interpolating model is singular.
    lower = math.log(1e-3 * (rms if rms > 0 else 1.0))
    ls0, sf0, sn0 = init
    theta0 = np.concatenate([np.log(ls0), [math.log(sf0), max(math.log(sn0), lower)]])
    bounds = [(None, None)] * (d + 1) + [(lower, None)]
    res = minimize(
        _ssgp_nlml,
        theta0,
        args=(omega, X, Y),
        jac=True,
        method="L-BFGS-B",
        bounds=bounds,
        options={"maxiter": max_opt_iter},
    )
    theta = res.x
    sf, sn = float(np.exp(theta[d])), float(np.exp(theta[d + 1]))
    return np.exp(theta[:d]), sf, sn, -float(res.fun), int(res.nit)


class ISSGPR(Saveable, MultiOutputMixin, RegressorMixin, BaseEstimator):
    r"""Incremental sparse-spectrum Gaussian process regression (Gijsberts and Metta 2013).

    Bayesian linear regression on 2D trigonometric features of D random frequencies, a
    finite approximation of the GP with the ARD squared-exponential kernel
    :math:`\sigma_f^2 \exp(-\tfrac12 \sum_l (x_l - x'_l)^2 / \ell_l^2)` (Lázaro-Gredilla et
    al. 2010); with prior :math:`w \sim N(0, I)` and noise :math:`\sigma_n^2`,

    .. math::

        \phi(x) = \tfrac{\sigma_f}{\sqrt D}\,[\cos(W x), \sin(W x)],\ W_{el} \sim
        N(0, \ell_l^{-2}),\quad A = \sigma_n^2 I + \Phi^\top\Phi = R^\top R,\quad
        \mu(x) = \phi(x)^\top A^{-1}\Phi^\top Y,\quad
        \operatorname{var}(x) = \sigma_n^2 (1 + \phi(x)^\top A^{-1} \phi(x)).

    ``partial_fit`` adds one sample by a rank-1 update of the upper Cholesky factor R
    (Givens rotations, O(D^2), numerically stable) and of :math:`b = \Phi^\top Y`, and solves
    :math:`w = R^{-1} R^{-\top} b` once per call (the paper solves after every sample; the
    weights are the same when they are next used). ``fit`` computes the same R and w in one
    batch Cholesky factorisation.

    Hyperparameters are either the given ``length_scale``, ``signal_std``, ``noise_std``, or,
    with ``optimize=True``, ``fit`` maximises the SSGP log marginal likelihood of the model's
    own frequencies (the standard-normal draws stay fixed, :math:`W = \Omega / \ell`),

    .. math::

        \log p(Y) = -\tfrac{1}{2\sigma_n^2}\textstyle\sum_j (y_j^\top y_j - y_j^\top
        \Phi A^{-1}\Phi^\top y_j) - \tfrac k2 \log|A| - \tfrac{k(N - 2D)}{2}\log\sigma_n^2
        - \tfrac{Nk}{2}\log 2\pi,

    over ARD length scales, :math:`\sigma_f` and :math:`\sigma_n` (L-BFGS-B from the given
    values, analytic gradients that the tests check against finite differences) on a seeded
    subset of ``max_opt_samples`` rows of the batch; the posterior is then computed on every
    row. All outputs share the hyperparameters and hence one R (a multi-output model costs
    one 2D x 2D factor): put outputs on comparable scales, e.g. standardise them. The model
    has zero prior mean and no bias feature.

    Parameters
    ----------
    n_frequencies : int, default=200
        Number D of random frequencies; the model has 2D features (a cosine and a sine each).
    length_scale : float or array-like of shape (n_features_in,), default=1.0
        Kernel length scales :math:`\ell` (initial values when ``optimize``).
    signal_std : float, default=1.0
        :math:`\sigma_f` (initial value when ``optimize``).
    noise_std : float, default=0.1
        :math:`\sigma_n` (initial value when ``optimize``).
    optimize : bool, default=False
        Fit the hyperparameters in ``fit`` by maximising the marginal likelihood.
    max_opt_samples : int, default=1000
        Rows of the batch used for the marginal likelihood.
    max_opt_iter : int, default=100
        L-BFGS-B iterations.
    sampling : {"gaussian", "orthogonal"}, default="gaussian"
        How the standard-normal frequencies are drawn: independently, or in orthogonal
        blocks (``standard_frequencies``), which approximate the kernel with less variance.
    random_state : int, numpy.random.Generator or None, default=0
        Seed of the frequencies and of the optimisation subset.

    Attributes
    ----------
    frequencies_ : ndarray of shape (n_frequencies, n_features_in)
        W, one frequency per row (radians per input unit).
    length_scale_ : ndarray of shape (n_features_in,)
        Length scales used.
    signal_std_, noise_std_ : float
        :math:`\sigma_f`, :math:`\sigma_n` used.
    log_marginal_likelihood_ : float or None
        Per target value of the optimised log marginal likelihood (None without ``optimize``).
    n_opt_iter_ : int
        L-BFGS-B iterations run (0 without ``optimize``).
    chol_ : ndarray of shape (2 n_frequencies, 2 n_frequencies)
        Upper Cholesky factor R of A.
    phi_y_ : ndarray of shape (2 n_frequencies, n_outputs)
        :math:`b = \Phi^\top Y`.
    weights_ : ndarray of shape (2 n_frequencies, n_outputs)
        Posterior mean weights :math:`A^{-1} b` (cosine block, then sine block).
    n_seen_ : int
        Samples absorbed.
    n_features_in_ : int
        Number of input columns.
    y_ndim_ : int
        1 or 2, the dimensionality of the fitted targets.

    Examples
    --------
    >>> import numpy as np
    >>> from robomodel.learners.basis import ISSGPR
    >>> rng = np.random.default_rng(0)
    >>> X = rng.uniform(-3, 3, size=(300, 1))
    >>> y = np.sin(X[:, 0]) + 0.05 * rng.standard_normal(300)
    >>> m = ISSGPR(n_frequencies=50, noise_std=0.05).partial_fit(X, y)
    >>> mean, std = m.predict(np.array([[0.5], [30.0]]), return_std=True)
    >>> bool(abs(mean[0] - np.sin(0.5)) < 0.05), bool(std[1] > 5 * std[0])
    (True, True)
    """

    _parameter_constraints: ClassVar[Constraints] = {
        "n_frequencies": [Integer(1, None)],
        "length_scale": [_SCALES],
        "signal_std": [Real(0, None, closed="neither")],
        "noise_std": [Real(0, None, closed="neither")],
        "optimize": [Boolean()],
        "max_opt_samples": [Integer(1, None)],
        "max_opt_iter": [Integer(0, None)],
        "sampling": [Options(*FREQUENCY_SAMPLINGS)],
        "random_state": RANDOM_STATE,
    }

    def __init__(
        self,
        n_frequencies: int = 200,
        *,
        length_scale: float | Any = 1.0,
        signal_std: float = 1.0,
        noise_std: float = 0.1,
        optimize: bool = False,
        max_opt_samples: int = 1000,
        max_opt_iter: int = 100,
        sampling: str = "gaussian",
        random_state: int | np.random.Generator | None = 0,
    ) -> None:
        self.n_frequencies = n_frequencies
        self.length_scale = length_scale
        self.signal_std = signal_std
        self.noise_std = noise_std
        self.optimize = optimize
        self.max_opt_samples = max_opt_samples
        self.max_opt_iter = max_opt_iter
        self.sampling = sampling
        self.random_state = random_state

    def _start(self, X: Any, y: Any) -> tuple[np.ndarray, np.ndarray, np.random.Generator]:
        X, y = _check_data(X, y)
        check_params(self)
        D, sampling = int(self.n_frequencies), str(self.sampling)
        ls = _scales("length_scale", self.length_scale, X.shape[1])
        X, y = validate_data(self, X, y, multi_output=True, y_numeric=True, dtype=np.float64)
        rng = np.random.default_rng(self.random_state)
        self._omega = standard_frequencies(rng, D, X.shape[1], sampling)
        self.length_scale_ = ls
        self.signal_std_ = float(self.signal_std)
        self.noise_std_ = float(self.noise_std)
        self.log_marginal_likelihood_ = None
        self.n_opt_iter_ = 0
        self.y_ndim_ = y.ndim
        return X, y.reshape(len(y), -1), rng

    def _set_frequencies(self) -> None:
        self.frequencies_ = self._omega / self.length_scale_

    def _features(self, X: np.ndarray) -> np.ndarray:
        z = X @ self.frequencies_.T
        scale = self.signal_std_ / math.sqrt(len(self.frequencies_))
        return scale * np.hstack([np.cos(z), np.sin(z)])

    def _solve(self) -> None:
        self.weights_ = cho_solve((self.chol_, False), self.phi_y_, check_finite=False)

    def fit(self, X: Any, y: Any) -> ISSGPR:
        """(Optionally fit the hyperparameters, then) the posterior on X (N, d), y (N,)/(N, k)."""
        X, Y, rng = self._start(X, y)
        if self.optimize:
            rows = np.arange(len(X))
            if len(X) > self.max_opt_samples:
                rows = np.sort(rng.choice(len(X), size=int(self.max_opt_samples), replace=False))
            ls, sf, sn, lml, nit = _ssgp_fit_hyperparameters(
                self._omega,
                X[rows],
                Y[rows],
                (self.length_scale_, self.signal_std_, self.noise_std_),
                int(self.max_opt_iter),
            )
            self.length_scale_, self.signal_std_, self.noise_std_ = ls, sf, sn
            self.log_marginal_likelihood_ = lml
            self.n_opt_iter_ = nit
        self._set_frequencies()
        Phi = self._features(X)
        A = Phi.T @ Phi
        A[np.diag_indices_from(A)] += self.noise_std_**2
        try:
            self.chol_ = np.ascontiguousarray(cholesky(A, lower=False, check_finite=False))
        except LinAlgError:
            raise ModelError("ISSGPR: sigma_n^2 I + Phi^T Phi is not positive definite") from None
        self.phi_y_ = Phi.T @ Y
        self.n_seen_ = len(X)
        self._solve()
        return self

    def partial_fit(self, X: Any, y: Any) -> ISSGPR:
        """Absorb the rows of (X, y) one at a time (rank-1 Cholesky updates).

        The first call (on an unfitted model) starts from the prior with the given
        hyperparameters; ``optimize`` applies to ``fit`` only.
        """
        if not hasattr(self, "chol_"):
            X, Y, _ = self._start(X, y)
            self._set_frequencies()
            p = 2 * len(self.frequencies_)
            self.chol_ = np.eye(p) * self.noise_std_
            self.phi_y_ = np.zeros((p, Y.shape[1]))
            self.n_seen_ = 0
        else:
            X, y = validated_xy(self, X, y, reset=False)
            Y = y.reshape(len(y), -1)
            if Y.shape[1] != self.phi_y_.shape[1]:
                raise ModelError(
                    f"partial_fit got {Y.shape[1]} outputs, the model has {self.phi_y_.shape[1]}"
                )
        Phi = self._features(X)
        with single_threaded_blas():
            for phi in Phi:
                _chol_update(self.chol_, phi.copy())
        self.phi_y_ += Phi.T @ Y  # the sum of the rows' phi y^T
        self.n_seen_ += len(X)
        self._solve()
        return self

    def predict(
        self, X: Any, return_std: bool = False
    ) -> np.ndarray | tuple[np.ndarray, np.ndarray]:
        """Predictive mean and, with ``return_std``, the std of a noisy target.

        Returns arrays of shape (N,) or (N, k) like the fitted targets (the std is the same
        for every output: they share the hyperparameters).
        """
        check_is_fitted(self, "chol_")
        X = validated_x(self, X)
        Phi = self._features(X)
        mean = checked_predictions(Phi @ self.weights_, "ISSGPR")
        if self.y_ndim_ == 1:
            mean = mean[:, 0]
        if not return_std:
            return mean
        V = solve_triangular(self.chol_, Phi.T, trans="T", lower=False, check_finite=False)
        std = self.noise_std_ * np.sqrt(1.0 + np.einsum("ij,ij->j", V, V))
        if self.y_ndim_ != 1:
            std = np.repeat(std[:, None], mean.shape[1], axis=1)
        return mean, std

    def unified_model(self) -> UnifiedModel:
        """Fourier features cos(w_e . x), then sin(w_e . x), with weights that include
        sigma_f / sqrt(D).

        ``centres`` are the frequencies, each twice (the cosine block, then the sine block);
        they index the features, they are not locations. ``metrics`` hold the kernel's
        diag(1 / l^2).
        """
        check_is_fitted(self, "chol_")
        W = self.frequencies_
        centres = np.vstack([W, W])
        metrics = _diag_metrics(1.0 / self.length_scale_**2, len(centres))
        scale = self.signal_std_ / math.sqrt(len(W))
        return UnifiedModel("basis", centres, metrics, self.weights_ * scale, feature="fourier")

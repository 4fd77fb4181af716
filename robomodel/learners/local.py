"""Locally weighted Bayesian regression (LWBR): a local linear model per query, conjugate prior.

Memory-based, as in Atkeson, Moore & Schaal's locally weighted learning and its Bayesian form
(Moore, Schneider & Deng; used by Schneider 1997 and Bagnell & Schneider 2001 to learn dynamics):
every query fits a linear model to the training points weighted by their distance to it, with a
Normal-Inverse-Gamma prior, and predicts a Student-t.

``LWR`` is the model-based sibling (the LWR of Stulp & Sigaud's unified view): a fixed set of
receptive fields, one linear model each, fitted once by weighted least squares, and blended by
normalised Gaussian weights at prediction.
"""

from __future__ import annotations

import math
import warnings
from typing import Any, ClassVar

import numpy as np
from sklearn.base import BaseEstimator, MultiOutputMixin, RegressorMixin
from sklearn.exceptions import ConvergenceWarning
from sklearn.neighbors import KDTree
from sklearn.utils.validation import check_is_fitted, validate_data

from robomodel.errors import ConfigError
from robomodel.learners._columns import column_indices, standardisation
from robomodel.learners._params import (
    RANDOM_STATE,
    ArrayLike,
    Columns,
    Constraints,
    Integer,
    Options,
    Real,
    Sequence,
    check_params,
)
from robomodel.learners._validation import checked_predictions, checked_xy, validated_x
from robomodel.learners.unified import UnifiedModel
from robomodel.saving import Saveable

__all__ = ["LWBR", "LWR"]

# Elements of one (queries, neighbours, features) block in predict (about 16 MB of float64).
_CHUNK_ELEMENTS = 2**21


class LWBR(Saveable, MultiOutputMixin, RegressorMixin, BaseEstimator):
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
        Input standardisation (a column without spread gets scale max(1, |mean|)).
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

    _parameter_constraints: ClassVar[Constraints] = {
        "bandwidth": [Options("auto"), ArrayLike(ndims=(0, 1), low=0, closed="neither")],
        "n_neighbors": [None, Integer(1, None)],
        "prior_scale": [Real(0, None, closed="neither")],
        "a0": [Real(0, None, closed="neither")],
        "b0": [Real(0, None, closed="neither")],
        "bandwidth_grid": [ArrayLike(ndims=(1,), low=0, closed="neither", min_size=1)],
        "n_loo": [Integer(1, None)],
        "random_state": RANDOM_STATE,
    }

    def __init__(
        self,
        bandwidth: float | Any = 1.0,
        *,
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
        check_params(self)
        if isinstance(self.bandwidth, str):  # "auto"
            return None
        h = np.asarray(self.bandwidth, dtype=np.float64)
        if h.ndim == 0:
            h = np.full(n_features, float(h))
        if h.shape != (n_features,):
            raise ConfigError(
                f"bandwidth must be a positive number or an array of {n_features} positive "
                f"finite numbers (one per input column); got {self.bandwidth!r}"
            )
        return h

    # A KD-tree is rebuilt from the training data rather than saved.
    _unsaved = ("tree_",)

    def _after_load(self) -> None:
        if hasattr(self, "X_train_"):
            use_tree = self.n_neighbors_ < len(self.X_train_)
            self.tree_ = KDTree(self.X_train_ / self.bandwidth_) if use_tree else None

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
        X_checked, _ = checked_xy(X, y)
        h = self._check_params(X_checked.shape[1])
        X, y = validate_data(self, X, y, multi_output=True, y_numeric=True, dtype=np.float64)
        Y = y.reshape(len(y), -1)
        n = len(X)
        x_mean, x_scale = standardisation(X)
        y_mean, y_scale = standardisation(Y)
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
        X = validated_x(self, X)
        Xq = (X - self.x_mean_) / self.x_scale_
        if self.tree_ is None:
            idx = np.broadcast_to(np.arange(len(self.X_train_)), (len(Xq), len(self.X_train_)))
        else:
            idx = self.tree_.query(Xq / self.bandwidth_, k=self.n_neighbors_, return_distance=False)
        mean, std = self._solve(Xq, idx, self.bandwidth_, need_std=return_std)
        mean = checked_predictions(mean * self.y_scale_ + self.y_mean_, "LWBR")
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


# Most receptive fields a grid may have (E rows of (d+1)^2 normal equations, and (N, E) blocks).
_MAX_GRID_FIELDS = 20_000


class LWR(Saveable, MultiOutputMixin, RegressorMixin, BaseEstimator):
    r"""Locally weighted regression with fixed receptive fields and normalised Gaussian weights.

    E receptive fields :math:`\phi_e(x) = \exp(-\tfrac12 \sum_i (x_i - c_{e,i})^2 /
    \sigma_{e,i}^2)` with fixed centres and widths each carry a linear model, fitted once by
    weighted least squares with the field's activations as the weights, and the prediction
    blends them (Atkeson, Moore & Schaal 1997; the LWR of Stulp & Sigaud's unified view):

    .. math::

        (a_e, b_e) = \arg\min \textstyle\sum_i \phi_e(x_i)\,\lVert y_i - a_e^\top (x_i - c_e)
        - b_e \rVert^2 + \lambda (\lVert a_e\rVert^2 + \lVert b_e\rVert^2),\qquad
        f(x) = \frac{\sum_e \phi_e(x)\,(a_e^\top (x - c_e) + b_e)}{\sum_e \phi_e(x)}.

    Centres: ``centres="grid"`` puts ``n_fields`` centres per input dimension evenly from the
    data's minimum to its maximum (E = the product); ``centres="kmeans"`` puts E =
    ``n_fields`` centres at the k-means centroids of the standardised inputs. Widths follow
    the rule of Stulp's dmpbbo: two neighbouring fields at distance :math:`\Delta` intersect at
    height ``overlap``, :math:`\sigma = \Delta / \sqrt{-8 \ln(\text{overlap})}`, with
    :math:`\Delta` the grid spacing per dimension (axis-aligned fields), or for k-means the
    distance from each centroid to its nearest other centroid in standardised units
    (isotropic there). A dimension with one centre (or a single k-means field) takes the
    data's range as :math:`\Delta`.

    ``field_columns`` lets the fields see fewer inputs than the linear models, as XCSF's
    conditions may: for inverse dynamics :math:`\tau = M(q)\ddot q + h(q, \dot q)`, fields
    on :math:`q` alone with models on :math:`(q, \dot q, \ddot q)` need not tile the
    acceleration space in which the torque is exactly linear. The other columns get an
    infinite width (the fields do not depend on them) and the data's mean as the centre
    coordinate, the point about which the local models are expanded.

    Inputs and targets are standardised internally, so ``ridge`` (:math:`\lambda`) is in
    standardised units; it penalises offset and slopes alike, so that a field which sees
    (almost) no data predicts the targets' mean with zero slope instead of an undetermined
    model. The fitted fields are stored in data units. The normalised weights are computed in
    log space: far from every field the nearest one (in its own metric) takes the whole weight
    and its linear model extrapolates, instead of 0/0.

    Parameters
    ----------
    n_fields : int or tuple of int, default=10
        Grid: centres per input dimension (one int for all, or one each). k-means: E.
    centres : {"grid", "kmeans"}, default="grid"
        Where the receptive fields sit. A grid has ``n_fields ** n_features`` fields; use
        k-means beyond a few input dimensions.
    overlap : float, default=0.5
        Height, in (0, 1), at which neighbouring fields intersect; larger is smoother.
    ridge : float, default=1e-6
        Ridge penalty of every local weighted least squares (standardised units); 0 uses the
        minimum-norm least-squares solution.
    field_columns : sequence of int or None, default=None
        Input columns the receptive fields see (grid axes, k-means features); None: all.
        ``n_fields`` as a tuple then has one count per field column.
    random_state : int, numpy.random.Generator or None, default=0
        Seeds k-means (the only randomness; unused for the grid).

    Attributes
    ----------
    centres_ : ndarray of shape (E, n_features)
        Field centres :math:`c_e`, data units.
    widths_ : ndarray of shape (E, n_features)
        Field standard deviations :math:`\sigma_e`, data units (``inf`` on the columns
        outside ``field_columns``).
    slopes_ : ndarray of shape (E, n_features, n_outputs)
        Local slopes :math:`a_e`, data units.
    offsets_ : ndarray of shape (E, n_outputs)
        Local values at the centres :math:`b_e`, data units.
    n_fields_ : int
        E (k-means centroids that coincide are merged).
    field_columns_ : ndarray of int
        Columns the fields see.
    x_mean_, x_scale_ : ndarray of shape (n_features,)
        Input standardisation (a column without spread gets scale max(1, |mean|)).
    y_mean_, y_scale_ : ndarray of shape (n_outputs,)
        Target standardisation.
    n_features_in_ : int
        Number of input columns.
    y_ndim_ : int
        1 or 2: dimensionality of the fitted targets, which ``predict`` returns.

    Examples
    --------
    >>> import numpy as np
    >>> from robomodel.learners.local import LWR
    >>> X = np.linspace(-3, 3, 400)[:, None]
    >>> model = LWR(n_fields=15).fit(X, np.sin(X[:, 0]))
    >>> bool(abs(model.predict(np.array([[0.5]]))[0] - np.sin(0.5)) < 0.01)
    True
    """

    _parameter_constraints: ClassVar[Constraints] = {
        "n_fields": [Integer(1, None), Sequence(Integer(1, None), min_length=1)],
        "centres": [Options("grid", "kmeans")],
        "overlap": [Real(0, 1, closed="neither")],
        "ridge": [Real(0, None, closed="left")],
        "field_columns": [None, Columns()],
        "random_state": RANDOM_STATE,
    }

    def __init__(
        self,
        n_fields: int | tuple[int, ...] = 10,
        *,
        centres: str = "grid",
        overlap: float = 0.5,
        ridge: float = 1e-6,
        field_columns: Any = None,
        random_state: int | np.random.Generator | None = 0,
    ) -> None:
        self.n_fields = n_fields
        self.centres = centres
        self.overlap = overlap
        self.ridge = ridge
        self.field_columns = field_columns
        self.random_state = random_state

    # ------------------------------------------------------------------ validation
    def _check_params(self, n_features: int) -> tuple[np.ndarray, np.ndarray]:
        """Validate hyperparameters; return the field columns and the count per field
        column (grid) or [E] (k-means)."""
        check_params(self)
        cols = column_indices("field_columns", self.field_columns, n_features)
        nf = self.n_fields
        values = list(nf) if isinstance(nf, tuple | list) else [nf]
        if self.centres == "kmeans":
            if len(values) != 1 or isinstance(nf, tuple | list):
                raise ConfigError(f"n_fields must be one integer for k-means; got {nf!r}")
            return cols, np.array(values)
        if len(values) == 1:
            values = values * len(cols)
        if len(values) != len(cols):
            raise ConfigError(
                f"n_fields must be an int or a tuple of {len(cols)} ints (one per field "
                f"column); got {nf!r}"
            )
        counts = np.array(values, dtype=np.int64)
        total = math.prod(int(v) for v in values)
        if total > _MAX_GRID_FIELDS:
            raise ConfigError(
                f"n_fields={nf!r} on {len(cols)} inputs makes a grid of {total} receptive "
                f"fields (more than {_MAX_GRID_FIELDS}); use centres='kmeans'"
            )
        return cols, counts

    def _after_load(self) -> None:
        # Saved before field_columns existed: the fields saw every column.
        self.__dict__.setdefault("field_columns", None)
        if hasattr(self, "centres_") and not hasattr(self, "field_columns_"):
            self.field_columns_ = np.arange(self.centres_.shape[1])

    # ------------------------------------------------------------------ fitting
    def _grid(self, Xs: np.ndarray, counts: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Centres (E, d) and widths (E, d) of the grid, standardised units."""
        lo, hi = Xs.min(axis=0), Xs.max(axis=0)
        span = hi - lo
        counts = np.where(span > 0, counts, 1)  # a constant column needs one centre
        axes, sigmas = [], []
        factor = math.sqrt(-8.0 * math.log(self.overlap))
        for i, c in enumerate(counts):
            if c == 1:
                axes.append(np.array([0.5 * (lo[i] + hi[i])]))
                sigmas.append((span[i] if span[i] > 0 else 1.0) / factor)
            else:
                axes.append(np.linspace(lo[i], hi[i], int(c)))
                sigmas.append(span[i] / (c - 1) / factor)
        mesh = np.meshgrid(*axes, indexing="ij")
        centres = np.stack([m.ravel() for m in mesh], axis=1)
        widths = np.broadcast_to(np.array(sigmas), centres.shape).copy()
        return centres, widths

    def _kmeans(self, Xs: np.ndarray, n_fields: int) -> tuple[np.ndarray, np.ndarray]:
        """Centres (E, d) at k-means centroids and isotropic widths (E, d), standardised."""
        from sklearn.cluster import KMeans  # here: it costs LWBR's users ~0.1 s at import

        seed = int(np.random.default_rng(self.random_state).integers(2**31 - 1))
        with warnings.catch_warnings():
            # Fewer distinct points than fields: the coinciding centroids are merged below.
            warnings.simplefilter("ignore", ConvergenceWarning)
            km = KMeans(n_clusters=n_fields, n_init=3, random_state=seed).fit(Xs)
        centres = np.unique(km.cluster_centers_, axis=0)
        factor = math.sqrt(-8.0 * math.log(self.overlap))
        if len(centres) == 1:
            span = float((Xs.max(axis=0) - Xs.min(axis=0)).max())
            spacing = np.array([span if span > 0 else 1.0])
        else:
            dist2 = ((centres[:, None, :] - centres[None, :, :]) ** 2).sum(axis=2)
            np.fill_diagonal(dist2, np.inf)
            spacing = np.sqrt(dist2.min(axis=1))
        widths = np.repeat((spacing / factor)[:, None], Xs.shape[1], axis=1)
        return centres, widths

    def fit(self, X: Any, y: Any) -> LWR:
        """Place the receptive fields and fit each local linear model by weighted LS.

        Parameters
        ----------
        X : array-like of shape (n_samples, n_features)
            Inputs.
        y : array-like of shape (n_samples,) or (n_samples, n_outputs)
            Targets.

        Returns
        -------
        self : LWR
            The fitted estimator.
        """
        # Hyperparameters first (a grid's shape needs the input width), so that a bad one
        # raises before validate_data records anything on the estimator.
        X_checked, _ = checked_xy(X, y)
        n, d = X_checked.shape
        cols, counts = self._check_params(d)
        if self.centres == "kmeans" and n < counts[0]:
            raise ConfigError(
                f"n_fields={int(counts[0])} k-means fields need at least as many samples; "
                f"got n_samples = {n}"
            )
        X, y = validate_data(self, X, y, multi_output=True, y_numeric=True, dtype=np.float64)
        Y = y.reshape(len(y), -1)
        x_mean, x_scale = standardisation(X)
        y_mean, y_scale = standardisation(Y)
        Xs = (X - x_mean) / x_scale
        Ys = (Y - y_mean) / y_scale
        if self.centres == "grid":
            sub_centres, sub_widths = self._grid(Xs[:, cols], counts)
        else:
            sub_centres, sub_widths = self._kmeans(Xs[:, cols], int(counts[0]))
        # Columns outside the fields: centre at the mean (0 here), infinite width.
        centres = np.zeros((len(sub_centres), d))
        widths = np.full((len(sub_centres), d), np.inf)
        centres[:, cols], widths[:, cols] = sub_centres, sub_widths
        coef = self._local_fits(Xs, Ys, centres, widths)  # (E, d + 1, m), standardised
        self.x_mean_, self.x_scale_ = x_mean, x_scale
        self.y_mean_, self.y_scale_ = y_mean, y_scale
        self.y_ndim_ = y.ndim
        self.n_fields_ = len(centres)
        self.field_columns_ = cols
        # Back to data units: y = s_y (a_s . (x - c) / s_x + b_s) + m_y.
        self.centres_ = centres * x_scale + x_mean
        self.widths_ = widths * x_scale
        self.offsets_ = coef[:, 0, :] * y_scale + y_mean
        self.slopes_ = coef[:, 1:, :] * y_scale[None, None, :] / x_scale[None, :, None]
        return self

    def _local_fits(
        self, Xs: np.ndarray, Ys: np.ndarray, centres: np.ndarray, widths: np.ndarray
    ) -> np.ndarray:
        """Weighted (ridge) least squares of every field on [1, x - c_e]: (E, d + 1, m)."""
        n, d = Xs.shape
        p = d + 1
        coef = np.empty((len(centres), p, Ys.shape[1]))
        ridge = float(self.ridge)
        design = np.empty((n, p))
        design[:, 0] = 1.0
        for e, (c, s) in enumerate(zip(centres, widths, strict=True)):
            diff = Xs - c
            w = np.exp(-0.5 * ((diff / s) ** 2).sum(axis=1))
            design[:, 1:] = diff
            if ridge > 0:
                wd = design * w[:, None]
                gram = design.T @ wd
                gram[np.diag_indices(p)] += ridge
                coef[e] = np.linalg.solve(gram, wd.T @ Ys)
            else:
                sw = np.sqrt(w)
                coef[e] = np.linalg.lstsq(design * sw[:, None], Ys * sw[:, None], rcond=None)[0]
        return coef

    # ------------------------------------------------------------------ prediction
    def predict(self, X: Any) -> np.ndarray:
        """Blend of the local linear models by normalised receptive-field activations.

        Parameters
        ----------
        X : array-like of shape (n_samples, n_features)
            Query inputs.

        Returns
        -------
        mean : ndarray of shape (n_samples,) or (n_samples, n_outputs)
            Same dimensionality as the fitted targets.
        """
        check_is_fitted(self)
        X = validated_x(self, X)
        E, d = self.centres_.shape
        m = self.offsets_.shape[1]
        out = np.empty((len(X), m))
        step = max(1, _CHUNK_ELEMENTS // (E * max(d, m)))
        for s in range(0, len(X), step):
            diff = X[s : s + step, None, :] - self.centres_[None]  # (q, E, d)
            log_phi = -0.5 * ((diff / self.widths_) ** 2).sum(axis=2)
            # Normalised in log space: the largest activation is 1, so the sum is >= 1.
            phi = np.exp(log_phi - log_phi.max(axis=1, keepdims=True))
            local = np.einsum("qed,edm->qem", diff, self.slopes_) + self.offsets_
            out[s : s + step] = np.einsum("qe,qem->qm", phi, local) / phi.sum(axis=1)[:, None]
        checked_predictions(out, "LWR")
        return out[:, 0] if self.y_ndim_ == 1 else out

    # ------------------------------------------------------------------ unified view
    def unified_model(self) -> UnifiedModel:
        r"""The fields as the unified local-linear form; its ``predict`` equals :meth:`predict`.

        Centres ``centres_``, diagonal metrics :math:`D_e = \mathrm{diag}(\sigma_e^{-2})`,
        slopes ``slopes_`` and offsets ``offsets_``. The two agree to rounding wherever some
        activation is above the smallest float (within about 38 widths of a centre); beyond,
        ``UnifiedModel`` (linear-space normalisation) returns 0 and :meth:`predict` the
        nearest field's extrapolation.
        """
        check_is_fitted(self)
        E, d = self.centres_.shape
        metrics = np.zeros((E, d, d))
        metrics[:, np.arange(d), np.arange(d)] = 1.0 / self.widths_**2
        return UnifiedModel(
            kind="local-linear",
            centres=self.centres_.copy(),
            metrics=metrics,
            weights=self.offsets_.copy(),
            slopes=self.slopes_.copy(),
        )

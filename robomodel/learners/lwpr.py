r"""Locally weighted projection regression (LWPR; Vijayakumar, D'Souza & Schaal 2005).

LWPR is the incremental local learner of robot model learning: Gaussian receptive fields (RFs)
are created where the data go, each carries a linear model fitted online by partial least
squares (PLS), and each RF's metric adapts by stochastic gradient descent on its own penalised
leave-one-out cost. The prediction blends the local models by their activations:

.. math::

    \hat y(x) = \frac{\sum_k w_k\,\hat y_k(x)}{\sum_k w_k},\qquad
    w_k = e^{-\frac12 (x - c_k)^\top M_k^\top M_k (x - c_k)},\qquad
    \hat y_k(x) = \beta_{0,k} + \sum_{r=1}^{R_k} \beta_{r,k}\, s_{r,k},

with the PLS projections :math:`s_r = u_r^\top z_r`, :math:`z_{r+1} = z_r - p_r s_r`,
:math:`z_1 = x - \bar x_k`, and each :math:`M_k` (upper triangular, :math:`D_k = M_k^\top M_k`)
descending :math:`J = \frac{1}{W}\sum_i w_i (y_i - \hat y_{i,-i})^2
+ \frac{\gamma}{d}\sum_{ij} D_{ij}^2`.

The update of one sample follows the paper and the reference library of Klanke, Vijayakumar
and Schaal (C and MATLAB); this module is our own implementation of it: the RF state in
stacked arrays (projections padded), updated by a compiled loop over the samples
(robomodel.learners._compiled, Numba), with the NumPy form of the same update, vectorised over
the activated RFs of all outputs at once, kept as its reference (the two give the same model).
"""

from __future__ import annotations

import math
import operator
from dataclasses import dataclass
from numbers import Integral
from typing import Any, ClassVar

import numpy as np
from sklearn.base import BaseEstimator, MultiOutputMixin, RegressorMixin
from sklearn.utils.validation import check_is_fitted, validate_data

from robomodel.errors import ConfigError, DataError, ModelError
from robomodel.learners._compiled import LWPR_FIELDS, LWPR_GROW, LWPR_RELAYOUT, lwpr_learn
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
    checked_predictions,
    checked_xy,
    in_range,
    is_ready_query,
    validated_x,
)
from robomodel.learners.unified import UnifiedModel
from robomodel.saving import Saveable, register

__all__ = ["LWPR", "ReceptiveField"]

# An RF is updated by a sample only above this activation (as in the reference library).
_W_UPDATE = 1e-3
# Query x RF x input elements per block in predict (2 MB of float64: the blocks stay in cache).
_CHUNK_ELEMENTS = 2**18
# Queries after an update predicted RF by RF before the RFs' linear maps are composed.
_DIRECT_QUERIES = 16
_PROJ_VEC = ("beta", "SSs2", "SSYres", "H", "r", "sum_w", "sum_e_cv2", "n_data", "lam", "s")
_PROJ_MAT = ("SXY", "SSX", "U", "P")
# Updates run in one compiled call (robomodel.learners._compiled.lwpr_learn); False: the
# NumPy form below, one sample at a time (the reference the compiled update is tested against).
_COMPILED = True


@dataclass(frozen=True)
class ReceptiveField:
    """One receptive field of one output (original units unless stated).

    Attributes
    ----------
    output : index of the output dimension the RF belongs to.
    centre : (d,) centre c.
    metric : (d, d) distance metric D in the original input space.
    cholesky : (d, d) upper-triangular factor M of the metric on normalised inputs.
    alpha : (d, d) learning rates of the entries of M (diagonal only when ``diag_only``).
    n_projections : number R of PLS projections.
    projections : (R, d) projection directions u_r (normalised inputs, unit norm).
    loadings : (R, d) input-reduction vectors p_r (normalised inputs).
    coefficients : (R,) PLS regression coefficients beta_r (normalised units).
    offset : local mean output beta_0.
    input_mean : (d,) weighted mean of the inputs seen by the RF.
    slope : (d,) the PLS model composed into one linear map, dy/dx.
    n_data : (R,) forgotten sample counts per projection.
    trustworthy : whether the RF has seen more than 2 d samples (only those predict).
    mse : weighted leave-one-out mean squared error (normalised output units).
    """

    output: int
    centre: np.ndarray
    metric: np.ndarray
    cholesky: np.ndarray
    alpha: np.ndarray
    n_projections: int
    projections: np.ndarray
    loadings: np.ndarray
    coefficients: np.ndarray
    offset: float
    input_mean: np.ndarray
    slope: np.ndarray
    n_data: np.ndarray
    trustworthy: bool
    mse: float


@register
class _Layout:
    """Where each field of an RF's state lives in one packed float64 row.

    The state of all RFs is one array (n_outputs, capacity, size): an update gathers the rows
    of the activated RFs once, works on views of that copy and scatters it back, two indexing
    operations instead of two per field. ``n_reg`` projection slots are stored; unused slots
    are padded so that they project to 0 and keep their statistics (see ``empty``).
    """

    def __init__(self, d: int, n_reg: int, meta: bool, diag: bool) -> None:
        self.d, self.n_reg, self.meta, self.diag = d, n_reg, meta, diag
        entry = (d,) if diag else (d, d)  # the free entries of M
        # Fields of one shape are stored side by side, so that views of a block of rows cost
        # one reshape per group.
        groups: list[tuple[tuple[str, ...], tuple[int, ...]]] = [
            (("beta0", "sum_e2", "SSp", "trust", "nreg"), ()),
            (("mean_x", "var_x"), (d,)),
            (("alpha", "b", "hM") if meta else ("alpha",), entry),
            (_PROJ_VEC, (n_reg,)),
            (_PROJ_MAT, (n_reg, d)),
        ]
        self.groups: list[tuple[tuple[str, ...], int, int, tuple[int, ...]]] = []
        self.fields: dict[str, tuple[int, int, tuple[int, ...]]] = {}
        off = 0
        for names, shape in groups:
            size = math.prod(shape)
            self.groups.append((names, off, off + size * len(names), shape))
            for name in names:
                self.fields[name] = (off, off + size, shape)
                off += size
        self.size = off

    def view(self, S: np.ndarray, name: str) -> np.ndarray:
        """The field ``name`` of every row of S (a view: writes go into S)."""
        a, b, shape = self.fields[name]
        return S[..., a:b].reshape(S.shape[:-1] + shape)

    def views(self, S: np.ndarray) -> dict[str, np.ndarray]:
        """Every field of the rows S, as views."""
        out = {}
        lead = S.shape[:-1]
        for names, a, b, shape in self.groups:
            block = S[..., a:b].reshape((*lead, len(names), *shape))
            for i, name in enumerate(names):
                out[name] = block[(Ellipsis, i) + (slice(None),) * len(shape)]
        return out

    def empty(self, lead: tuple[int, ...]) -> np.ndarray:
        """Rows of unused RFs: every projection slot padded (u = p = 0, SSs2 = 1, lambda = 1).

        A padded slot projects to s = 0 and, with lambda = 1 and SSs2 != 0, its statistics stay
        fixed, so the update needs no mask on most of its lines.
        """
        S = np.zeros((*lead, self.size))
        self.view(S, "SSs2")[...] = 1.0
        self.view(S, "lam")[...] = 1.0
        return S


@dataclass(frozen=True)
class _Config:
    """Validated hyperparameters, as arrays for normalised inputs."""

    init_M: np.ndarray  # (d,) diagonal or (d, d) upper triangular
    init_alpha: np.ndarray  # same shape
    max_reg: int
    diag: bool
    # w_gen, w_prune, the update threshold, init_lambda, final_lambda, tau_lambda,
    # add_threshold, penalty, meta_rate, init_S2: lwpr_learn's floats, in its order
    rates: tuple[float, ...]


def _project(
    x: np.ndarray, U: np.ndarray, P: np.ndarray, z: np.ndarray | None = None
) -> np.ndarray:
    """PLS projections s_r = u_r . z_r, z_{r+1} = z_r - p_r s_r, for rows x (A, d).

    Returns s (A, R); fills the residual inputs z (A, R, d) when given.
    """
    A, R, _ = U.shape
    s = np.empty((A, R))
    zr = x
    for r in range(R):
        if z is not None:
            z[:, r] = zr
        s[:, r] = np.einsum("ad,ad->a", U[:, r], zr)
        if r + 1 < R:
            zr = zr - P[:, r] * s[:, r, None]
    return s


def _fast_valid(est: BaseEstimator, X: Any, y: Any = None) -> bool:
    """True when X (and y) are already what sklearn's validation would return.

    Validation costs about 100 us per call, more than an update; an online loop calls
    ``partial_fit`` and ``predict`` with one float64 row at control rate. Anything else takes
    the full path (sklearn's, then robomodel.learners._validation's value check).
    """
    ok = is_ready_query(est, X)
    if ok and y is not None:
        m = est.n_outputs_
        ok = (
            type(y) is np.ndarray
            and y.dtype == np.float64
            and (y.shape == (len(X), m) or (m == 1 and y.shape == (len(X),)))
            and in_range(y)
        )
    return ok


def _is_array(value: Any) -> bool:
    return isinstance(value, (np.ndarray, list, tuple))


def _same(value: Any, seen: Any) -> bool:
    """Whether a hyperparameter still equals the copy taken when it was validated."""
    if isinstance(seen, np.ndarray):
        return _is_array(value) and np.array_equal(np.asarray(value, dtype=object), seen)
    return type(value) is type(seen) and value == seen


_OFFSETS: dict[tuple[int, int, bool, bool], np.ndarray] = {}


def _offsets(L: _Layout) -> np.ndarray:
    """Where the fields LWPR_FIELDS start in a state row of layout L (-1: not stored)."""
    key = (L.d, L.n_reg, L.meta, L.diag)
    if key not in _OFFSETS:
        starts = [L.fields[name][0] if name in L.fields else -1 for name in LWPR_FIELDS]
        _OFFSETS[key] = np.array(starts, dtype=np.int64)
    return _OFFSETS[key]


def _projection_maps(U: np.ndarray, P: np.ndarray) -> np.ndarray:
    """Linear maps T_r with s_r = T_r . x, for stacked PLS models U, P of shape (E, R, d).

    z_r = G_r x with G_1 = I and G_{r+1} = G_r - p_r T_r, so T_r = u_r^T G_r.
    """
    E, R, d = U.shape
    T = np.empty((E, R, d))
    G = np.broadcast_to(np.eye(d), (E, d, d)).copy()
    for r in range(R):
        T[:, r] = np.einsum("ei,eij->ej", U[:, r], G)
        G -= P[:, r, :, None] * T[:, r, None, :]
    return T


class LWPR(Saveable, MultiOutputMixin, RegressorMixin, BaseEstimator):
    r"""Locally weighted projection regression, incremental, one LWPR model per output.

    Each output dimension has its own receptive fields, as in the paper and the reference
    library (so that each output's metrics adapt to its own curvature). A sample ``(x, y)``
    updates, for every output, each RF whose activation
    :math:`w = \exp(-\frac12 \lVert M (x_n - c)\rVert^2)` exceeds 0.001, with normalised
    inputs :math:`x_n = x / \text{norm\_in}` and outputs :math:`y / \text{norm\_out}`:

    1. the weighted means :math:`\bar x`, :math:`\beta_0`, all statistics forgotten by
       :math:`\lambda`;
    2. the incremental PLS: per projection r the statistics :math:`\sum w z_r y_{res,r}`
       (giving :math:`u_r`), :math:`\sum w s_r^2`, :math:`\sum w s_r y_{res,r}` (giving
       :math:`\beta_r`) and :math:`\sum w s_r z_r` (giving :math:`p_r`), and the
       leave-one-out errors of every projection stage;
    3. the metric: one step :math:`M \leftarrow M - \alpha \odot \partial J/\partial M` on the
       penalised leave-one-out cost (the paper's derivation, with the statistics
       :math:`H_r, r_r`); with ``meta=True`` the rates :math:`\alpha` adapt by incremental
       delta-bar-delta at rate ``meta_rate``; a step larger than a tenth of M's largest entry
       is skipped and its rate halved (the reference library's safeguard, see Notes);
    4. a projection is added when the leave-one-out MSE of the last projection is below
       ``add_threshold`` times that of the one before (once both have enough data, as the
       reference library checks), up to ``max_projections``;
    5. :math:`\lambda \leftarrow \tau\lambda + (1 - \tau)\lambda_\text{final}`.

    A new RF is placed at :math:`x_n` when no RF of that output is activated above ``w_gen``;
    its metric is ``init_D`` (or, as in the reference library, the metric of the most
    activated RF when that one is trustworthy and activated above ``0.1 * w_gen``). When two
    RFs are both activated above ``w_prune``, the one with the larger leave-one-out error is
    removed (an RF whose error statistics have not started counts as worse; of two such RFs
    the one with fewer samples goes).

    ``predict`` blends the trustworthy RFs (more than 2 d samples) activated above
    ``w_cutoff``. ``return_std=True`` returns the paper's confidence bound, as the reference
    library computes it: with the local variance
    :math:`\sigma_k^2 = \frac{\text{MSE}_{\text{LOO},k}}{W_k - p'_k}
    (1 + w_k \sum_r s_r^2 / \textstyle\sum w s_r^2)` (:math:`W_k` the RF's weight sum and
    :math:`p'_k` its effective number of parameters),

    .. math::

        \sigma(x) = \frac{\sqrt{\sum_k w_k \sigma_k^2 + \sum_k w_k (\hat y_k - \hat y)^2}}
        {\sum_k w_k},

    which grows away from the data and where the local models disagree. Where no RF is
    activated, the prediction is the running mean of the outputs seen and the bound is inf.

    Parameters
    ----------
    init_D : float, array-like of shape (n_features,) or (n_features, n_features), default=25.0
        Metric of a new RF on normalised inputs: a scalar times the identity, a diagonal, or a
        symmetric positive-definite matrix (M is its Cholesky factor).
    init_alpha : float or array-like of shape (n_features, n_features), default=50.0
        Initial learning rates of the entries of M.
    w_gen : float, default=0.1
        A sample that activates no RF above w_gen creates one.
    w_prune : float, default=1.0
        Of two RFs both activated above w_prune one is pruned; 1.0 never prunes (the
        reference library's default).
    w_cutoff : float, default=0.001
        RFs activated at or below this do not take part in a prediction.
    init_lambda, final_lambda, tau_lambda : float, default=0.999, 0.99999, 0.9999
        Forgetting factor of a new projection, its limit, and the annealing rate.
    add_threshold : float, default=0.5
        A projection is added when MSE_R / MSE_{R-1} < add_threshold.
    max_projections : int or None, default=None
        Most PLS projections per RF; None: n_features.
    penalty : float, default=1e-6
        Smoothness penalty gamma on the metric (divided by n_features, as in the paper).
    meta : bool, default=False
        Meta-learn the learning rates alpha.
    meta_rate : float, default=250.0
        Meta learning rate.
    diag_only : bool, default=True
        Adapt a diagonal M (the reference library's default: O(d) per RF and update);
        False adapts the full upper-triangular M of the paper (O(d^3) per RF and update).
        Fixed once the model is initialised.
    update_D : bool, default=True
        Adapt the metrics at all.
    norm_in : "auto", float or array-like of shape (n_features,), default="auto"
        Input normalisation, x_n = x / norm_in (as in the reference library). "auto": the
        per-column standard deviation of the first data seen (``fit``'s X, or the first
        ``partial_fit`` batch; max(1, |mean|) where it is zero, 1 where the batch has one
        row). Fixed once the model is initialised.
    norm_out : "auto", float or array-like of shape (n_outputs,), default="auto"
        Output normalisation, y_n = y / norm_out; "auto" as for norm_in.
    init_S2 : float, default=1e-10
        Initial sum of squared projections of a new projection.
    n_passes : int, default=1
        Passes over the data in ``fit``, each in a fresh random order.
    random_state : int, numpy.random.Generator or None, default=0
        Seed of the sample order in ``fit`` (the only randomness).

    Attributes
    ----------
    n_receptive_fields_ : ndarray of shape (n_outputs,)
        Number of RFs of each output.
    receptive_fields_ : list of list of ReceptiveField
        The RFs of each output (built on each access).
    n_samples_seen_ : int
        Samples processed by the updates (a sample seen in two passes counts twice).
    n_pruned_ : ndarray of shape (n_outputs,)
        RFs pruned so far, per output.
    norm_in_ : ndarray of shape (n_features,)
        Input normalisation in use.
    norm_out_ : ndarray of shape (n_outputs,)
        Output normalisation in use.
    y_mean_ : ndarray of shape (n_outputs,)
        Running mean of the outputs given (the prediction where no RF is active).
    n_features_in_ : int
        Number of input columns.
    n_outputs_ : int
        Number of output columns.

    Notes
    -----
    Where this differs from the reference library (Klanke, Vijayakumar & Schaal's C/MATLAB
    LWPR), and why:

    - the step safeguard tests :math:`|\Delta M_{ij}|` (the library only tests positive steps,
      so a large step that shrinks an RF went through);
    - pruning keeps the RF with the smaller leave-one-out error (the library's C and MATLAB
      versions compare the traces of D instead, and in opposite directions);
    - an RF with a single projection (d = 1 or ``max_projections=1``) uses it from its first
      update (the library's update then indexes the error before the first projection);
    - ``norm_in="auto"`` / ``norm_out="auto"`` (the defaults) take the data's standard
      deviations; the library's default is no normalisation (pass 1.0 for that).

    A few queries right after an update are predicted RF by RF; larger batches use the RFs'
    PLS models composed into linear maps (built once and kept until the next update).
    The update costs O(d) per activated RF with ``diag_only=True`` and O(d^3) without, and
    runs compiled (Numba): the first update in a fresh environment compiles it (seconds; the
    result is cached on disk).

    Examples
    --------
    >>> import numpy as np
    >>> from robomodel.learners.lwpr import LWPR
    >>> rng = np.random.default_rng(0)
    >>> X = rng.uniform(-3, 3, size=(1000, 1))
    >>> y = np.sin(X[:, 0]) + 0.05 * rng.standard_normal(1000)
    >>> model = LWPR(init_D=10.0, norm_in=1.0, n_passes=2).fit(X, y)
    >>> mean, std = model.predict(np.array([[0.5]]), return_std=True)
    >>> bool(abs(mean[0] - np.sin(0.5)) < 0.05), bool(0.01 < std[0] < 0.2)
    (True, True)
    >>> model.partial_fit(np.array([[0.5]]), np.array([np.sin(0.5)])).n_samples_seen_
    2001
    """

    _parameter_constraints: ClassVar[Constraints] = {
        # init_D: positive definite, and one value per input (or a (d, d) matrix), at fit
        "init_D": [ArrayLike(ndims=(0, 1, 2))],
        "init_alpha": [ArrayLike(ndims=(0, 2), low=0, closed="neither")],
        "w_gen": [Real(_W_UPDATE, 1, closed="neither")],
        "w_prune": [Real(0, 1, closed="right")],
        "w_cutoff": [Real(0, 1, closed="left")],
        "init_lambda": [Real(0, 1, closed="right")],
        "final_lambda": [Real(0, 1, closed="right")],
        "tau_lambda": [Real(0, 1)],
        "add_threshold": [Real(0, None, closed="neither")],
        "max_projections": [None, Integer(1, None)],  # and <= n_features, at fit
        "penalty": [Real(0, None, closed="left")],
        "meta": [Boolean()],
        "meta_rate": [Real(0, None, closed="neither")],
        "diag_only": [Boolean()],
        "update_D": [Boolean()],
        "norm_in": [Options("auto"), ArrayLike(ndims=(0, 1), low=0, closed="neither")],
        "norm_out": [Options("auto"), ArrayLike(ndims=(0, 1), low=0, closed="neither")],
        "init_S2": [Real(0, None, closed="neither")],
        "n_passes": [Integer(1, None)],
        "random_state": RANDOM_STATE,
    }

    # The checked hyperparameters of the last update, kept to skip the check when they are
    # unchanged: derived, not part of the model.
    _unsaved = ("_cfg_cache",)

    def __init__(
        self,
        init_D: float | Any = 25.0,
        *,
        init_alpha: float | Any = 50.0,
        w_gen: float = 0.1,
        w_prune: float = 1.0,
        w_cutoff: float = 0.001,
        init_lambda: float = 0.999,
        final_lambda: float = 0.99999,
        tau_lambda: float = 0.9999,
        add_threshold: float = 0.5,
        max_projections: int | None = None,
        penalty: float = 1e-6,
        meta: bool = False,
        meta_rate: float = 250.0,
        diag_only: bool = True,
        update_D: bool = True,
        norm_in: str | float | Any = "auto",
        norm_out: str | float | Any = "auto",
        init_S2: float = 1e-10,
        n_passes: int = 1,
        random_state: int | np.random.Generator | None = 0,
    ) -> None:
        self.init_D = init_D
        self.init_alpha = init_alpha
        self.w_gen = w_gen
        self.w_prune = w_prune
        self.w_cutoff = w_cutoff
        self.init_lambda = init_lambda
        self.final_lambda = final_lambda
        self.tau_lambda = tau_lambda
        self.add_threshold = add_threshold
        self.max_projections = max_projections
        self.penalty = penalty
        self.meta = meta
        self.meta_rate = meta_rate
        self.diag_only = diag_only
        self.update_D = update_D
        self.norm_in = norm_in
        self.norm_out = norm_out
        self.init_S2 = init_S2
        self.n_passes = n_passes
        self.random_state = random_state

    # ------------------------------------------------------------------ validation
    def _config(self, d: int, reset: bool) -> _Config:
        """The validated hyperparameters; re-validated only when one has changed.

        An online loop calls ``partial_fit`` once a sample, and validation with its Cholesky
        factorisation would cost a tenth of the update.
        """
        params = [getattr(self, name) for name in _PARAM_NAMES]
        cached = getattr(self, "_cfg_cache", None)
        # The same objects are the same values (arrays are cached as copies, so never pass).
        if cached is not None and (
            all(map(operator.is_, params, cached[0])) or all(map(_same, params, cached[0]))
        ):
            return cached[1]
        cfg = self._check_params(d, reset)
        self._cfg_cache = ([np.array(v, dtype=object) if _is_array(v) else v for v in params], cfg)
        return cfg

    def _check_params(self, d: int, reset: bool) -> _Config:
        """Validate every hyperparameter; nothing on the estimator changes."""
        check_params(self)
        mp = self.max_projections
        if mp is not None and mp > d:
            raise ConfigError(
                f"max_projections must be None or an integer in [1, n_features = {d}]; got {mp!r}"
            )
        diag = bool(self.diag_only)
        if not reset and self._diag != diag:
            raise ConfigError(
                "diag_only cannot change once the model is initialised; call fit to restart"
            )
        init_M, init_alpha = self._init_cholesky(d, diag), self._init_alpha(d, diag)
        rates = (
            self.w_gen, self.w_prune, _W_UPDATE, self.init_lambda, self.final_lambda,
            self.tau_lambda, self.add_threshold, self.penalty, self.meta_rate, self.init_S2,
        )  # fmt: skip
        return _Config(
            init_M, init_alpha, d if mp is None else int(mp), diag, tuple(map(float, rates))
        )

    def _init_cholesky(self, d: int, diag: bool) -> np.ndarray:
        """M with M^T M = init_D: the (d,) diagonal, or the (d, d) upper Cholesky factor."""
        msg = (
            f"init_D must be a positive number, {d} positive numbers (a diagonal) or a "
            f"symmetric positive-definite ({d}, {d}) matrix; got {self.init_D!r}"
        )
        try:
            D = np.asarray(self.init_D, dtype=np.float64)
        except (TypeError, ValueError):
            raise ConfigError(msg) from None
        if not np.all(np.isfinite(D)):
            raise ConfigError(msg)
        if D.ndim == 0:
            D = np.full(d, float(D))
        if D.ndim == 1:
            if D.shape != (d,) or np.any(D <= 0):
                raise ConfigError(msg)
            return np.sqrt(D) if diag else np.diag(np.sqrt(D))
        if D.shape != (d, d) or not np.allclose(D, D.T, rtol=1e-10, atol=1e-12):
            raise ConfigError(msg)
        try:
            M = np.ascontiguousarray(np.linalg.cholesky(D).T)
        except np.linalg.LinAlgError:
            raise ConfigError(msg) from None
        if diag:
            if np.any(D[~np.eye(d, dtype=bool)] != 0):
                raise ConfigError("init_D must be diagonal when diag_only=True")
            return np.diag(M).copy()
        return M

    def _init_alpha(self, d: int, diag: bool) -> np.ndarray:
        msg = (
            f"init_alpha must be a positive number or a ({d}, {d}) array of positive numbers; "
            f"got {self.init_alpha!r}"
        )
        try:
            a = np.asarray(self.init_alpha, dtype=np.float64)
        except (TypeError, ValueError):
            raise ConfigError(msg) from None
        if a.ndim == 0:
            a = np.full((d, d), float(a))
        if a.shape != (d, d) or not np.all(np.isfinite(a)) or np.any(a <= 0):
            raise ConfigError(msg)
        return np.diag(a).copy() if diag else np.triu(a)

    @staticmethod
    def _norm(value: Any, name: str, data: np.ndarray) -> np.ndarray:
        k = data.shape[1]
        msg = f"{name} must be 'auto', a positive number or {k} positive numbers; got {value!r}"
        if isinstance(value, str):
            if value != "auto":
                raise ConfigError(msg)
            if len(data) < 2:
                return np.ones(k)
            mean, std = data.mean(axis=0), data.std(axis=0)
            # A constant column carries no scale; its size max(1, |mean|) brings it to about
            # 1 (a scale of 1 would leave a column of 7e89 as it is, and its squares and
            # products in the RFs' statistics overflow).
            size = np.maximum(1.0, np.abs(mean))
            flat = std <= 1e-12 * size
            std[flat] = size[flat]
            return std
        try:
            v = np.asarray(value, dtype=np.float64)
        except (TypeError, ValueError):
            raise ConfigError(msg) from None
        if v.ndim == 0:
            v = np.full(k, float(v))
        if v.shape != (k,) or not np.all(np.isfinite(v)) or np.any(v <= 0):
            raise ConfigError(msg)
        return v

    def _validate(self, X: Any, y: Any, reset: bool) -> tuple[np.ndarray, np.ndarray, _Config]:
        """Check data and hyperparameters before anything on the estimator changes."""
        if not reset and _fast_valid(self, X, y):
            return X, y, self._config(X.shape[1], reset)
        Xc, yc = checked_xy(X, y)
        cfg = self._check_params(Xc.shape[1], reset)
        Y = yc.reshape(len(yc), -1)
        if reset:
            self._norm(self.norm_in, "norm_in", Xc)
            self._norm(self.norm_out, "norm_out", Y)
        elif Y.shape[1] != self.n_outputs_:
            raise DataError(
                f"LWPR was fitted with {self.n_outputs_} outputs; got {Y.shape[1]}", field="y"
            )
        X, y = validate_data(
            self, X, y, reset=reset, multi_output=True, y_numeric=True, dtype=np.float64
        )
        return X, y, cfg

    # ------------------------------------------------------------------ fitting
    def fit(self, X: Any, y: Any) -> LWPR:
        """Reset the model and learn (X, y) in ``n_passes`` passes, each in a seeded order.

        Parameters
        ----------
        X : array-like of shape (n_samples, n_features)
            Inputs.
        y : array-like of shape (n_samples,) or (n_samples, n_outputs)
            Targets.

        Returns
        -------
        self : LWPR
            The fitted estimator.
        """
        X, y, cfg = self._validate(X, y, reset=True)
        Y = y.reshape(len(y), -1)
        self._initialise(X, Y, y.ndim, cfg)
        rng = np.random.default_rng(self.random_state)
        Xn, Yn = X / self.norm_in_, Y / self.norm_out_
        for _ in range(int(self.n_passes)):
            order = rng.permutation(len(X))
            self._learn(Xn[order], Yn[order], cfg)
        return self

    def partial_fit(self, X: Any, y: Any) -> LWPR:
        """Update the model with the rows of (X, y), one sample after the other, in order.

        The first call initialises the model (and the normalisation, when "auto").

        Parameters
        ----------
        X : array-like of shape (n_samples, n_features)
            Inputs.
        y : array-like of shape (n_samples,) or (n_samples, n_outputs)
            Targets.

        Returns
        -------
        self : LWPR
            The updated estimator.
        """
        first = not hasattr(self, "n_samples_seen_")
        X, y, cfg = self._validate(X, y, reset=first)
        Y = y.reshape(len(y), -1)
        if first:
            self._initialise(X, Y, y.ndim, cfg)
        else:
            n0 = self.n_samples_seen_
            self.y_mean_ = (self.y_mean_ * n0 + Y.sum(axis=0)) / (n0 + len(Y))
        self._learn(X / self.norm_in_, Y / self.norm_out_, cfg)
        return self

    def _initialise(self, X: np.ndarray, Y: np.ndarray, y_ndim: int, cfg: _Config) -> None:
        d, m = X.shape[1], Y.shape[1]
        self.norm_in_ = self._norm(self.norm_in, "norm_in", X)
        self.norm_out_ = self._norm(self.norm_out, "norm_out", Y)
        self.n_outputs_ = m
        self.y_ndim_ = y_ndim
        self.y_mean_ = Y.mean(axis=0)
        self.n_samples_seen_ = 0
        self.n_pruned_ = np.zeros(m, dtype=np.int64)
        self._diag = cfg.diag
        n_reg = min(2, cfg.max_reg)
        # One spare projection slot is kept at all times (see _update_active).
        self._layout = _Layout(d, min(cfg.max_reg, n_reg + 1), bool(self.meta), cfg.diag)
        cap = 8
        self._S = self._layout.empty((m, cap))
        self._C = np.zeros((m, cap, d))
        self._M = np.zeros((m, cap, *cfg.init_M.shape))
        self._n_rf = np.zeros(m, dtype=np.int64)
        # The local models that predict uses, rebuilt when the state has changed (a cache;
        # the dict itself is never replaced, so predict leaves the attributes as they were).
        self._cache: dict[str, Any] = {}

    def _learn(self, Xn: np.ndarray, Yn: np.ndarray, cfg: _Config) -> None:
        if bool(self.meta) and not self._layout.meta:
            self._relayout(self._layout.n_reg, True)
        self._cache.clear()
        if _COMPILED:
            self._learn_compiled(Xn, Yn, cfg)
        else:
            for i in range(len(Xn)):
                self._update_one(Xn[i], Yn[i], cfg)
        self.n_samples_seen_ += len(Xn)

    def _learn_compiled(self, Xn: np.ndarray, Yn: np.ndarray, cfg: _Config) -> None:
        """The rows of (Xn, Yn) in order, in compiled calls that stop to grow or re-pack."""
        # The kernel writes in place: the state must be contiguous, writable and of its dtype.
        for name, dtype in (("_S", np.float64), ("_C", np.float64), ("_M", np.float64),
                            ("_n_rf", np.int64), ("n_pruned_", np.int64)):  # fmt: skip
            a = getattr(self, name)
            if not (a.flags.c_contiguous and a.flags.writeable and a.dtype == dtype):
                setattr(self, name, np.array(a, dtype=dtype, order="C"))
        Xn = np.ascontiguousarray(Xn, dtype=np.float64)
        Yn = np.ascontiguousarray(Yn, dtype=np.float64)
        meta, update_D = bool(self.meta), bool(self.update_D)
        init_M, init_alpha = cfg.init_M.reshape(-1), cfg.init_alpha.reshape(-1)
        i = 0
        while i < len(Xn):
            L, (m, cap) = self._layout, self._S.shape[:2]
            i, code = lwpr_learn(
                Xn, Yn, i, self._S, self._C, self._M.reshape(m, cap, -1), self._n_rf,
                self.n_pruned_, _offsets(L), L.n_reg, L.diag, L.meta and meta, update_D,
                cfg.max_reg, init_M, init_alpha, *cfg.rates,
            )  # fmt: skip
            if code == LWPR_GROW:
                self._grow()
            elif code == LWPR_RELAYOUT:
                self._relayout(L.n_reg + 1, L.meta)

    # ------------------------------------------------------------------ state storage
    def _relayout(self, n_reg: int, meta: bool) -> None:
        """Re-pack the state with n_reg projection slots (and the meta-learning fields)."""
        old = self._layout
        new = _Layout(old.d, n_reg, meta, old.diag)
        S = new.empty(self._S.shape[:-1])
        for name in old.fields:
            dst = new.view(S, name)
            if name in _PROJ_VEC or name in _PROJ_MAT:
                dst = dst[:, :, : old.n_reg]
            dst[...] = old.view(self._S, name)
        if meta and not old.meta:
            # As for a new RF in the reference library: b = log(alpha), h = 0.
            new.view(S, "b")[...] = np.log(old.view(self._S, "alpha") + 1e-10)
        self._layout, self._S = new, S

    def _grow(self) -> None:
        m, cap = self._S.shape[:2]
        new = cap + max(8, cap // 2)
        S = self._layout.empty((m, new))
        S[:, :cap] = self._S
        C = np.zeros((m, new, self._C.shape[2]))
        C[:, :cap] = self._C
        M = np.zeros((m, new, *self._M.shape[2:]))
        M[:, :cap] = self._M
        self._S, self._C, self._M = S, C, M

    def _add_rf(
        self, o: int, xn: np.ndarray, yn: float, template: int | None, cfg: _Config
    ) -> None:
        """Create an RF of output o centred at xn (with a template RF's metric if given)."""
        k = int(self._n_rf[o])
        if k == self._S.shape[1]:
            self._grow()
        L = self._layout
        row = L.empty(())
        V = L.views(row)
        if template is None:
            M, alpha, nreg, beta0 = cfg.init_M, cfg.init_alpha, min(2, cfg.max_reg), yn
        else:
            t = L.views(self._S[o, template])
            M, alpha = self._M[o, template].copy(), t["alpha"].copy()
            nreg, beta0 = int(t["nreg"]), float(t["beta0"])
        V["alpha"][...] = alpha
        V["nreg"][...] = nreg
        V["beta0"][...] = beta0
        j = np.arange(nreg)
        V["SSs2"][:nreg] = self.init_S2
        V["U"][j, j] = 1.0
        V["P"][j, j] = 1.0
        V["sum_w"][:nreg] = 1e-10
        V["n_data"][:nreg] = 1e-10
        V["lam"][:nreg] = self.init_lambda
        if L.meta:
            V["b"][...] = np.log(alpha + 1e-10)
        self._S[o, k] = row
        self._C[o, k] = xn
        self._M[o, k] = M
        self._n_rf[o] = k + 1

    def _rf_error(self, o: int, k: int) -> tuple[int, float]:
        """Sort key of an RF for pruning: larger is worse."""
        V = self._layout.views(self._S[o, k])
        nd, lam = V["n_data"], V["lam"]
        if nd[0] * (1.0 - lam[0]) <= 0.1:  # its error statistics have not started
            return (1, -float(nd[0]))
        nreg = int(V["nreg"])
        used = nreg if (nd[nreg - 1] > 2 * self._layout.d or nreg == 1) else nreg - 1
        j = max(used - 1, 0)
        return (0, float(V["sum_e_cv2"][j] / V["sum_w"][j]))

    def _prune(self, o: int, k1: int, k2: int) -> None:
        """Remove the worse of the RFs k1, k2 of output o."""
        k = k1 if self._rf_error(o, k1) > self._rf_error(o, k2) else k2
        last = int(self._n_rf[o]) - 1
        if k != last:
            self._S[o, k] = self._S[o, last]
            self._C[o, k] = self._C[o, last]
            self._M[o, k] = self._M[o, last]
        self._S[o, last] = self._layout.empty(())
        self._n_rf[o] = last
        self.n_pruned_[o] += 1

    # ------------------------------------------------------------------ one update
    # The NumPy form of the update (the reference of the compiled one, used when _COMPILED is
    # False; robomodel.learners._compiled.lwpr_learn follows it line by line).
    def _update_one(self, xn: np.ndarray, yn: np.ndarray, cfg: _Config) -> None:
        m = len(self._n_rf)
        nmax = int(self._n_rf.max())
        if nmax == 0:
            for o in range(m):
                self._add_rf(o, xn, float(yn[o]), None, cfg)
            return
        dx = xn - self._C[:, :nmax]  # (m, K, d)
        if cfg.diag:
            Mdx = self._M[:, :nmax] * dx
        else:
            Mdx = np.matmul(self._M[:, :nmax], dx[..., None])[..., 0]
        w = np.exp(-0.5 * np.einsum("okd,okd->ok", Mdx, Mdx))
        w[np.arange(nmax) >= self._n_rf[:, None]] = 0.0
        # The two most activated RFs of each output decide creation and pruning, with the
        # activations before this sample's updates (as in the reference library).
        ar = np.arange(m)
        imax = w.argmax(axis=1)
        wmax = w[ar, imax]
        w2 = w.copy()
        w2[ar, imax] = -1.0
        isec = w2.argmax(axis=1)
        wsec = w2[ar, isec]
        active = w > _W_UPDATE
        o_idx, k_idx = np.nonzero(active)
        if len(o_idx):
            self._update_active(
                o_idx, k_idx, w[active], xn, yn[o_idx], dx[active], Mdx[active], cfg
            )
        for o in np.flatnonzero(wmax <= self.w_gen):
            t = int(imax[o])
            trusted = wmax[o] > 0.1 * self.w_gen and self._layout.view(self._S[o, t], "trust") > 0
            self._add_rf(o, xn, float(yn[o]), t if trusted else None, cfg)
        for o in np.flatnonzero((wmax > self.w_gen) & (wsec > self.w_prune)):
            self._prune(o, int(imax[o]), int(isec[o]))

    def _update_active(
        self,
        o_idx: np.ndarray,
        k_idx: np.ndarray,
        w: np.ndarray,
        xn: np.ndarray,
        y: np.ndarray,
        dx: np.ndarray,
        Mdx: np.ndarray,
        cfg: _Config,
    ) -> None:
        """Means, PLS, metric and projection updates of the activated RFs, all at once."""
        L = self._layout
        d, R = L.d, L.n_reg
        rows = o_idx * self._S.shape[1] + k_idx
        S_flat = self._S.reshape(-1, L.size)
        M_flat = self._M.reshape(-1, *self._M.shape[2:])
        G = S_flat[rows]
        Ma = M_flat[rows]
        V = L.views(G)
        A = len(rows)
        ar = np.arange(A)
        nreg = V["nreg"].astype(np.int64)
        # The math runs over the projection slots in use by some activated RF (Rc <= R);
        # the slots above are padding.
        Rc = int(nreg.max())
        Vc = {name: V[name][:, :Rc] for name in (*_PROJ_VEC, *_PROJ_MAT)}
        live = np.arange(Rc) < nreg[:, None]
        last = nreg - 1
        lam, sum_w, n_data = Vc["lam"], Vc["sum_w"], Vc["n_data"]
        lam_last = lam[ar, last]

        # 1. weighted means (the local origin and offset)
        swl = sum_w[:, 0] * lam[:, 0]
        inv = 1.0 / (swl + w)
        mean_x = V["mean_x"]
        mean_x *= swl[:, None]
        mean_x += w[:, None] * xn
        mean_x *= inv[:, None]
        xmz = xn - mean_x
        V["var_x"][...] = (swl[:, None] * V["var_x"] + w[:, None] * xmz**2) * inv[:, None]
        beta0 = V["beta0"]
        beta0[...] = (swl * beta0 + w * y) * inv
        ymz = y - beta0

        # 2. incremental PLS
        U, P, beta = Vc["U"], Vc["P"], Vc["beta"]
        z = np.empty((A, Rc, d))
        s = _project(xmz, U, P, z)
        e_cv = ymz[:, None] - np.cumsum(beta * s, axis=1)  # LOO error after each stage
        wl = w[:, None] * live
        sum_w *= lam
        sum_w += wl
        ytarget = np.empty_like(e_cv)
        ytarget[:, 0] = ymz
        ytarget[:, 1:] = e_cv[:, :-1]
        SXY = Vc["SXY"]
        SXY *= (0.9 + 0.1 * lam)[..., None]  # the directions forget more slowly
        SXY += (wl * ytarget)[..., None] * z
        norm = np.sqrt(np.einsum("ard,ard->ar", SXY, SXY))
        ok = norm > 1e-12
        np.divide(SXY, norm[..., None], out=U, where=ok[..., None])
        ws = w[:, None] * s
        SSs2, SSY, SSX = Vc["SSs2"], Vc["SSYres"], Vc["SSX"]
        SSs2 *= lam
        SSs2 += s * ws
        SSY *= lam
        SSY += ytarget * ws
        SSX *= lam[..., None]
        SSX += ws[..., None] * z
        inv_SSs2 = 1.0 / SSs2
        np.multiply(SSY, inv_SSs2, out=beta)
        np.multiply(SSX, inv_SSs2[..., None], out=P)
        SSp = V["SSp"]
        SSp[...] = lam_last * SSp + np.einsum("ar,ar->a", ws * ws, inv_SSs2)
        s = _project(xmz, U, P)
        Vc["s"][...] = s
        # The newest projection predicts only once it has seen more than 2 d samples.
        n_used = np.where((n_data[ar, last] > 2 * d) | (nreg == 1), nreg, nreg - 1)
        used = np.arange(Rc) < n_used[:, None]
        e = ymz - np.einsum("ar,ar->a", beta * used, s)
        j_used = np.maximum(n_used - 1, 0)
        e_cv_R = e_cv[ar, j_used]
        err_ok = n_data[:, 0] * (1.0 - lam[:, 0]) > 0.1
        sum_e2, sum_e_cv2 = V["sum_e2"], Vc["sum_e_cv2"]
        if err_ok.any():
            sum_e2[err_ok] = sum_e2[err_ok] * lam_last[err_ok] + (w * e * e)[err_ok]
            sum_e_cv2[err_ok] = sum_e_cv2[err_ok] * lam[err_ok] + (wl * e_cv**2)[err_ok]
        V["trust"][n_data[:, 0] > 2 * d] = 1.0

        # 3. distance metric: one step on the penalised leave-one-out cost
        if self.update_D and err_ok.any():
            self._update_metric(V, Vc, Ma, w, dx, Mdx, s, e, e_cv_R, j_used, err_ok, live, cfg)

        # 4. add a projection where the last one still improves enough on the one before
        if R > 1:
            jp = np.maximum(last - 1, 0)
            add = (
                (nreg >= 2)
                & (nreg < cfg.max_reg)
                & (
                    sum_e_cv2[ar, last] / sum_w[ar, last] + 1e-10
                    < self.add_threshold * (sum_e_cv2[ar, jp] / sum_w[ar, jp] + 1e-10)
                )
                & (n_data[ar, last] > 0.99 * n_data[:, 0])
                & (n_data[ar, last] * (1.0 - lam_last) > 0.5)
            )
            if add.any():
                a = np.flatnonzero(add)
                j = nreg[a]  # < R (maybe = Rc): a spare slot is always kept
                V["SSs2"][a, j] = self.init_S2
                V["U"][a, j, j] = 1.0
                V["P"][a, j, j] = 1.0
                V["sum_w"][a, j] = 1e-10
                V["n_data"][a, j] = 0.0
                V["lam"][a, j] = self.init_lambda
                SSp[a] = 0.0
                nreg[a] += 1
                V["nreg"][...] = nreg

        # 5. forgetting: counts, and lambda annealed towards final_lambda
        live = np.arange(R) < nreg[:, None]
        n_data, lam = V["n_data"], V["lam"]
        n_data[live] = n_data[live] * lam[live] + 1.0
        tau = self.tau_lambda
        lam[live] = tau * lam[live] + self.final_lambda * (1.0 - tau)

        S_flat[rows] = G
        M_flat[rows] = Ma
        if R < cfg.max_reg and nreg.max() >= R:
            self._relayout(R + 1, L.meta)

    def _update_metric(
        self,
        V: dict[str, np.ndarray],
        Vc: dict[str, np.ndarray],
        Ma: np.ndarray,
        w: np.ndarray,
        dx: np.ndarray,
        Mdx: np.ndarray,
        s: np.ndarray,
        e: np.ndarray,
        e_cv: np.ndarray,
        j_used: np.ndarray,
        rows_ok: np.ndarray,
        live: np.ndarray,
        cfg: _Config,
    ) -> None:
        r"""Gradient step on M where enough data support the derivatives (in place).

        dJ/dM = dJ1/dw dw/dM + (w / W) dJ2/dM; the leave-one-out term's derivative uses the
        sufficient statistics H_r, r_r of the PLS form. With q = |M dx|^2 and w = exp(-q/2):
        dq/dM_nm = 2 (M dx)_n dx_m and dJ2/dM = 4 (gamma/d) M D.
        """
        ar = np.arange(len(w))
        lam, n_data, SSs2 = Vc["lam"], Vc["n_data"], Vc["SSs2"]
        H, r = Vc["H"], Vc["r"]
        deriv_ok = (n_data * (1.0 - lam[:, :1]) > 0.1) & live
        Ps = np.where(deriv_ok, s / SSs2, 0.0)
        h = w * np.einsum("ar,ar->a", Ps, s)  # leverage of the sample in the local regression
        W = Vc["sum_w"][:, 0]
        E = Vc["sum_e_cv2"][ar, j_used]
        trans = np.minimum(1.0, (V["sum_e2"] / (E + 1e-10)) ** 4)  # damps the first steps
        Pse = e[:, None] * Ps
        e_cv2 = e_cv**2
        dJ1dw = (-E / W + e_cv2 - 2.0 * np.einsum("ar,ar->a", Pse, H)) / W
        dJ1dw -= 2.0 * np.einsum("ar,ar->a", Ps * Ps, r) / W
        wW = w / W
        p4 = 4.0 * self.penalty / len(dx[0])
        dwdq = -0.5 * w
        if cfg.diag:

            def col(a: np.ndarray) -> np.ndarray:
                return a[:, None]

            dqdM = 2.0 * Mdx * dx
            Dd = Ma * Ma  # the entries of D that the entries of M touch (here D_nn)
            dJ2dM = p4 * Ma * Dd
        else:

            def col(a: np.ndarray) -> np.ndarray:
                return a[:, None, None]

            mask = np.triu(np.ones(Ma.shape[1:]))
            dqdM = 2.0 * Mdx[:, :, None] * dx[:, None, :] * mask
            D = np.matmul(np.swapaxes(Ma, 1, 2), Ma)
            dJ2dM = p4 * np.matmul(Ma, D) * mask
        dwdM = col(dwdq) * dqdM
        dJdM = col(wW) * dJ2dM + col(dJ1dw) * dwdM
        t3 = col(trans)
        upd = col(rows_ok)
        alpha = V["alpha"]
        if self._layout.meta and self.meta:
            sPse = np.einsum("ar,ar->a", s, Pse)
            ddJ1 = (
                2.0 * (e * e * h / w - e_cv2 / W)
                + E / W**2
                + 4.0 * np.einsum("ar,ar->a", Pse / W[:, None] + Ps * sPse[:, None], H)
            ) / W
            if cfg.diag:
                ddwdMdM = col(0.25 * w) * dqdM**2 + col(2.0 * dwdq) * dx**2
                ddJ2 = 3.0 * p4 * Dd
            else:
                ddwdMdM = col(0.25 * w) * dqdM**2 + col(2.0 * dwdq) * (dx**2)[:, None, :]
                Dmm = np.einsum("aii->ai", D)
                rowsq = np.einsum("ani,ani->an", Ma, Ma)
                ddJ2 = p4 * (Dmm[:, None, :] + rowsq[:, :, None] + Ma**2) * mask
            ddJdMdM = col(wW) * ddJ2 + col(dJ1dw) * ddwdMdM + col(ddJ1) * dwdM**2
            b, hM = V["b"], V["hM"]
            # Incremental delta-bar-delta (Sutton 1992) with the reference library's limits.
            step = np.clip(self.meta_rate * t3 * dJdM * hM, -0.1, 0.1)
            b_new = np.clip(b - step, -10.0, 10.0)
            a_new = np.exp(b_new)
            decay = np.maximum(0.0, 1.0 - a_new * ddJdMdM * t3)
            h_new = hM * decay - a_new * t3 * dJdM
            np.copyto(b, b_new, where=upd)
            np.copyto(alpha, a_new, where=upd)
            np.copyto(hM, h_new, where=upd)
        delta = alpha * t3 * dJdM
        # A step larger than a tenth of M's largest entry is skipped and its rate halved.
        big = np.abs(delta) > col(0.1 * np.abs(Ma).reshape(len(Ma), -1).max(axis=1))
        np.multiply(alpha, 0.5, out=alpha, where=upd & big)
        np.subtract(Ma, delta, out=Ma, where=upd & ~big)
        ok = deriv_ok & (rows_ok & (h < 1.0))[:, None]
        g = w * trans / np.where(h < 1.0, 1.0 - h, 1.0)
        H[ok] = (lam * H + (g * e_cv)[:, None] * s)[ok]
        r[ok] = (lam * r + (g * w * e_cv2)[:, None] * s**2)[ok]

    # ------------------------------------------------------------------ prediction
    def _local_models(self, rows: np.ndarray) -> dict[str, np.ndarray]:
        """The RFs at the flat state rows ``rows`` as linear models (normalised units)."""
        L = self._layout
        V = L.views(self._S.reshape(-1, L.size)[rows])
        nreg = V["nreg"].astype(np.int64)
        n_data = V["n_data"]
        ar = np.arange(len(rows))
        n_used = np.where((n_data[ar, nreg - 1] > 2 * L.d) | (nreg == 1), nreg, nreg - 1)
        used = np.arange(L.n_reg) < n_used[:, None]
        T = _projection_maps(V["U"], V["P"]) * used[..., None]
        slope = np.einsum("er,erd->ed", V["beta"], T)
        j = np.maximum(n_used - 1, 0)
        dof = np.maximum(V["sum_w"][ar, j] - V["SSp"], 1e-10)
        M = self._M.reshape(-1, *self._M.shape[2:])[rows]
        c = self._C.reshape(-1, L.d)[rows]
        Mc = M * c if L.diag else np.einsum("eij,ej->ei", M, c)
        return {
            "out": rows // self._S.shape[1],
            "c": c,
            "M": M[:, :, None] * np.eye(L.d) if L.diag else M,
            "Md": M if L.diag else None,
            "Mc": Mc,
            "mean_x": V["mean_x"],
            "beta0": V["beta0"],
            "slope": slope,
            "offset": V["beta0"] - np.einsum("ed,ed->e", slope, V["mean_x"]),
            "T": T,
            "Tm": np.einsum("erd,ed->er", T, V["mean_x"]),
            "inv_SSs2": 1.0 / V["SSs2"],
            "gamma": V["sum_e_cv2"][ar, j] / dof,
            "mse": V["sum_e_cv2"][ar, j] / V["sum_w"][ar, j],
        }

    def _rows(self, output: int | None = None, trusted: bool = True) -> np.ndarray:
        """Flat state rows of the RFs (of one output, or of all), trustworthy ones only."""
        cap = self._S.shape[1]
        if output is None:
            rows = np.flatnonzero(np.arange(cap) < self._n_rf[:, None])
        else:
            rows = output * cap + np.arange(self._n_rf[output])
        if trusted:
            trust = self._layout.view(self._S.reshape(-1, self._layout.size)[rows], "trust")
            rows = rows[trust > 0]
        return rows

    def predict(
        self, X: Any, return_std: bool = False
    ) -> np.ndarray | tuple[np.ndarray, np.ndarray]:
        """Blend of the local linear models (and the paper's confidence bound).

        Parameters
        ----------
        X : array-like of shape (n_samples, n_features)
            Query inputs.
        return_std : bool, default=False
            Also return the confidence bound sigma(x) of the class docstring.

        Returns
        -------
        mean : ndarray of shape (n_samples,) or (n_samples, n_outputs)
            Prediction, with the dimensionality of the fitted targets.
        std : ndarray, same shape as mean
            Only when ``return_std`` is true; inf where no RF is activated.
        """
        if not hasattr(self, "_layout"):  # check_is_fitted costs more than a small predict
            check_is_fitted(self)
        if not _fast_valid(self, X):
            X = validated_x(self, X)
        Xn = X / self.norm_in_
        N, m, d = len(Xn), self.n_outputs_, self._layout.d
        mean = np.tile(self.y_mean_, (N, 1))
        std = np.full((N, m), np.inf)
        if "lm" not in self._cache:
            # Few queries right after an update: project them through the activated RFs
            # directly; once that has cost about as much as composing every RF's PLS model
            # into one linear map, compose them (kept until the next update).
            n_direct = self._cache.get("n_direct", 0) + N
            if n_direct <= _DIRECT_QUERIES:
                self._cache["n_direct"] = n_direct
                self._predict_direct(Xn, mean, std, return_std)
                checked_predictions(mean, "LWPR")
                if self.y_ndim_ == 1:
                    mean, std = mean[:, 0], std[:, 0]
                return (mean, std) if return_std else mean
            self._cache["lm"] = self._local_models(self._rows())
        lm = self._cache["lm"]
        E = len(lm["out"])
        if E:
            # All outputs' RFs at once; each output sums over its own (one-hot columns).
            onehot = np.zeros((E, m))
            onehot[np.arange(E), lm["out"]] = 1.0
            Mflat = lm["M"].reshape(E * d, d)
            Tflat = lm["T"].reshape(-1, d)
            step = max(1, _CHUNK_ELEMENTS // (E * max(d, self._layout.n_reg)))
            for a in range(0, N, step):
                xb = Xn[a : a + step]
                if self._layout.diag:
                    q = xb[:, None, :] * lm["Md"] - lm["Mc"]
                else:
                    q = (xb @ Mflat.T).reshape(len(xb), E, d) - lm["Mc"]
                w = np.exp(-0.5 * np.einsum("ned,ned->ne", q, q))
                w[w <= self.w_cutoff] = 0.0
                yk = xb @ lm["slope"].T + lm["offset"]  # (n, E) local predictions
                sw, swy = w @ onehot, (w * yk) @ onehot
                hit = sw > 0
                sw1 = np.where(hit, sw, 1.0)
                yp = swy / sw1
                mean[a : a + step] = np.where(hit, yp * self.norm_out_, self.y_mean_)
                if return_std:
                    proj = (xb @ Tflat.T).reshape(len(xb), E, -1) - lm["Tm"]
                    lev = np.einsum("ner,er->ne", proj**2, lm["inv_SSs2"])
                    var_k = lm["gamma"] * (1.0 + w * lev)
                    spread = (w * (var_k + yk**2)) @ onehot - swy * yp
                    conf = np.sqrt(np.abs(spread)) / sw1
                    std[a : a + step] = np.where(hit, conf * self.norm_out_, np.inf)
        checked_predictions(mean, "LWPR")
        if self.y_ndim_ == 1:
            mean, std = mean[:, 0], std[:, 0]
        return (mean, std) if return_std else mean

    def _predict_direct(
        self, Xn: np.ndarray, mean: np.ndarray, std: np.ndarray, return_std: bool
    ) -> None:
        """Predict by projecting each query through each activated RF (fills mean, std)."""
        L = self._layout
        rows = self._rows()
        if len(rows) == 0:
            return
        N, m, d = len(Xn), self.n_outputs_, L.d
        C = self._C.reshape(-1, d)[rows]
        M = self._M.reshape(-1, *self._M.shape[2:])[rows]
        dx = Xn[:, None, :] - C  # (N, E, d), N is small here
        Mdx = M * dx if L.diag else np.einsum("eij,nej->nei", M, dx)
        w = np.exp(-0.5 * np.einsum("ned,ned->ne", Mdx, Mdx))
        qi, ei = np.nonzero(w > self.w_cutoff)
        if len(qi) == 0:
            return
        w = w[qi, ei]
        V = L.views(self._S.reshape(-1, L.size)[rows[ei]])
        s = _project(Xn[qi] - V["mean_x"], V["U"], V["P"])
        nreg = V["nreg"].astype(np.int64)
        ar = np.arange(len(qi))
        n_used = np.where((V["n_data"][ar, nreg - 1] > 2 * d) | (nreg == 1), nreg, nreg - 1)
        used = np.arange(L.n_reg) < n_used[:, None]
        yk = V["beta0"] + np.einsum("pr,pr->p", V["beta"] * used, s)
        key = qi * m + rows[ei] // self._S.shape[1]

        def total(values: np.ndarray) -> np.ndarray:
            return np.bincount(key, weights=values, minlength=N * m).reshape(N, m)

        sw, swy = total(w), total(w * yk)
        hit = sw > 0
        sw1 = np.where(hit, sw, 1.0)
        yp = swy / sw1
        mean[...] = np.where(hit, yp * self.norm_out_, mean)
        if return_std:
            j = np.maximum(n_used - 1, 0)
            dof = np.maximum(V["sum_w"][ar, j] - V["SSp"], 1e-10)
            lev = np.einsum("pr,pr->p", s**2 * used, 1.0 / V["SSs2"])
            var_k = V["sum_e_cv2"][ar, j] / dof * (1.0 + w * lev)
            spread = total(w * (var_k + yk**2)) - swy * yp
            conf = np.sqrt(np.abs(spread)) / sw1
            std[...] = np.where(hit, conf * self.norm_out_, std)

    # ------------------------------------------------------------------ inspection
    @property
    def n_receptive_fields_(self) -> np.ndarray:
        """Number of receptive fields of each output, shape (n_outputs,)."""
        check_is_fitted(self)
        return self._n_rf.copy()

    @property
    def receptive_fields_(self) -> list[list[ReceptiveField]]:
        """The receptive fields of each output (built on each access)."""
        check_is_fitted(self)
        L = self._layout
        s_in = self.norm_in_
        out: list[list[ReceptiveField]] = []
        for o in range(self.n_outputs_):
            n_rf = int(self._n_rf[o])
            lm = self._local_models(self._rows(o, trusted=False)) if n_rf else {}
            fields = []
            for k in range(n_rf):
                V = L.views(self._S[o, k])
                nreg = int(V["nreg"])
                M = lm["M"][k]
                alpha = np.diag(V["alpha"]) if L.diag else V["alpha"].copy()
                fields.append(
                    ReceptiveField(
                        output=o,
                        centre=self._C[o, k] * s_in,
                        metric=(M.T @ M) / np.outer(s_in, s_in),
                        cholesky=M.copy(),
                        alpha=alpha,
                        n_projections=nreg,
                        projections=V["U"][:nreg].copy(),
                        loadings=V["P"][:nreg].copy(),
                        coefficients=V["beta"][:nreg].copy(),
                        offset=float(V["beta0"]) * self.norm_out_[o],
                        input_mean=V["mean_x"] * s_in,
                        slope=lm["slope"][k] * self.norm_out_[o] / s_in,
                        n_data=V["n_data"][:nreg].copy(),
                        trustworthy=bool(V["trust"] > 0),
                        mse=float(lm["mse"][k]),
                    )
                )
            out.append(fields)
        return out

    def unified_model(self, output: int | None = None) -> UnifiedModel:
        """The trustworthy RFs of one output as a sum of local linear models.

        The units are the RFs that ``predict`` uses, in the original input space: centres
        c_e, metrics D_e, offsets b_e = f_e(c_e) and slopes a_e (the PLS projections composed
        into one linear map; a projection still untrusted is left out, as in ``predict``).
        Its ``predict`` equals this model's but for the RFs activated at or below
        ``w_cutoff``, which this model's ``predict`` leaves out (so, with ``w_cutoff=0``, it
        is equal wherever an RF is active).

        Parameters
        ----------
        output : int or None, default=None
            Which output's RFs; None only for a single-output model, since each output has
            its own RFs and blends them on its own.

        Returns
        -------
        UnifiedModel
            ``kind="local-linear"``, slopes of shape (E, n_features, 1).
        """
        check_is_fitted(self)
        if output is None:
            if self.n_outputs_ != 1:
                raise ModelError(
                    f"LWPR has one set of receptive fields per output ({self.n_outputs_} "
                    f"outputs): call unified_model(output=k)"
                )
            output = 0
        if isinstance(output, bool) or not isinstance(output, Integral):
            raise ConfigError(f"output must be an integer; got {output!r}")
        if not 0 <= output < self.n_outputs_:
            raise ConfigError(f"output must be in [0, {self.n_outputs_}); got {output}")
        o, d = int(output), self._layout.d
        rows = self._rows(o)
        if len(rows) == 0:
            empty = np.zeros((0, d))
            return UnifiedModel(
                kind="local-linear",
                centres=empty,
                metrics=np.zeros((0, d, d)),
                weights=np.zeros((0, 1)),
                slopes=np.zeros((0, d, 1)),
            )
        lm = self._local_models(rows)
        s_in, s_out = self.norm_in_, self.norm_out_[o]
        M = lm["M"]
        offsets = lm["beta0"] + np.einsum("ed,ed->e", lm["slope"], lm["c"] - lm["mean_x"])
        return UnifiedModel(
            kind="local-linear",
            centres=lm["c"] * s_in,
            metrics=np.matmul(np.swapaxes(M, 1, 2), M) / np.outer(s_in, s_in),
            weights=(offsets * s_out)[:, None],
            slopes=(lm["slope"] * s_out / s_in)[:, :, None],
        )


_PARAM_NAMES = tuple(LWPR._get_param_names())

"""XCSF: a learning classifier system of local linear models on evolved ellipsoidal fields.

Wilson (2001, 2002) turned XCS into a function approximator: each classifier holds a condition
(the region where it applies) and a local linear prediction; a steady-state genetic algorithm
moves and reshapes the conditions, an accuracy-based fitness decides who reproduces. Butz, Lanzi
and Wilson (2008) gave the conditions rotating hyperellipsoids, the predictions recursive least
squares and the final population a compaction; Stalph and Butz's XCSF (used for robot
kinematics by Butz, Pedersen and Stalph 2009) let the condition see other inputs than the
prediction: conditions on the joint angles q, linear models on the joint velocities dq, so that a
classifier's slopes are the Jacobian J(q) in its field.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from numbers import Integral
from typing import Any, ClassVar

import numpy as np
from sklearn.base import BaseEstimator, MultiOutputMixin, RegressorMixin
from sklearn.utils.validation import check_is_fitted, validate_data

from robomodel.errors import ConfigError, DataError, ModelError
from robomodel.learners._columns import column_indices
from robomodel.learners._params import (
    RANDOM_STATE,
    ArrayLike,
    Boolean,
    Check,
    Columns,
    Constraints,
    Integer,
    Options,
    Real,
    check_params,
)
from robomodel.learners._validation import (
    checked_predictions,
    checked_xy,
    validated_x,
    validated_xy,
)
from robomodel.learners.unified import UnifiedModel
from robomodel.saving import Saveable, register

__all__ = ["XCSF"]

# Elements of one (queries, classifiers, width) block in predict (about 16 MB of float64).
_CHUNK_ELEMENTS = 2**21
# Initial fitness of a covering classifier and the factor on an offspring's (micro) fitness
# (Stalph and Butz's defaults: fitnessIni, fitnessReduction).
_FITNESS_INIT = 0.01
_FITNESS_REDUCTION = 0.1


def _rotation(angles: np.ndarray, d: int) -> np.ndarray:
    """(d, d) rotation: the product of the Givens rotations of the planes (i, j), i < j."""
    R = np.eye(d)
    if len(angles) == 0:  # axis-parallel ellipsoids
        return R
    k = 0
    for i in range(d - 1):
        for j in range(i + 1, d):
            c, s = math.cos(angles[k]), math.sin(angles[k])
            ri = R[:, i].copy()
            R[:, i] = c * ri + s * R[:, j]
            R[:, j] = c * R[:, j] - s * ri
            k += 1
    return R


@register
class _Population:
    """Classifier arrays of fixed capacity; rows [0, n) are the macro-classifiers.

    Condition of row e: centre c, stretches s (semi-axes) and rotation R (from the angles), so
    the field is {x : |A^-1 (x - c)| < 1} with A = R diag(s). Prediction: W (1 + p, m), the
    offset b in row 0 and the slopes a below, of the model b + a^T (x_p - shift), shift = the
    centre's coordinates on the prediction columns that are also condition columns, else 0.
    """

    def __init__(self, cap: int, d: int, n_angles: int, p: int, m: int) -> None:
        self.n = 0
        self.n_micro = 0
        self.d, self.p, self.m = d, p, m
        self.c = np.zeros((cap, d))
        self.st = np.ones((cap, d))
        self.ang = np.zeros((cap, n_angles))
        self.R = np.zeros((cap, d, d))
        self.ainv = np.zeros((cap, d, d))
        self.ainv_c = np.zeros((cap, d))  # A^-1 c, so that A^-1 (x - c) is one matrix product
        self.shift = np.zeros((cap, p))
        self.W = np.zeros((cap, p + 1, m))
        self.P = np.zeros((cap, p + 1, p + 1))
        self.err = np.zeros(cap)
        self.fit = np.zeros(cap)
        self.num = np.zeros(cap, dtype=np.int64)
        self.exp = np.zeros(cap, dtype=np.int64)
        self.aset = np.zeros(cap)
        self.ts = np.zeros(cap, dtype=np.int64)
        self._rows = (
            self.c,
            self.st,
            self.ang,
            self.R,
            self.ainv,
            self.ainv_c,
            self.shift,
            self.W,
            self.P,
            self.err,
            self.fit,
            self.num,
            self.exp,
            self.aset,
            self.ts,
        )

    def remove(self, i: int) -> None:
        """Drop macro-classifier i (the last row takes its place)."""
        last = self.n - 1
        self.n_micro -= int(self.num[i])
        if i != last:
            for a in self._rows:
                a[i] = a[last]
        self.n = last

    def sq_distances(self, xc: np.ndarray) -> np.ndarray:
        """(n,) squared ellipsoidal distances |A_e^-1 (x - c_e)|^2 of one condition input."""
        n, d = self.n, self.d
        u = self.ainv[:n].reshape(n * d, d) @ xc
        u -= self.ainv_c[:n].ravel()
        u *= u
        return u.reshape(n, d).sum(axis=1)


class _Child:
    """An offspring under construction: its condition and its local model in absolute form."""

    __slots__ = ("R", "ang", "angles_changed", "aset", "b_abs", "c", "err", "fit", "slopes", "st")

    def __init__(self, pop: _Population, i: int) -> None:
        self.c = pop.c[i].copy()
        self.st = pop.st[i].copy()
        self.ang = pop.ang[i].copy()
        self.R = pop.R[i].copy()
        self.angles_changed = False
        self.slopes = pop.W[i, 1:].copy()  # (p, m)
        # b + a^T (x_p - shift) = (b - a^T shift) + a^T x_p
        self.b_abs = pop.W[i, 0] - pop.shift[i] @ self.slopes
        self.err = float(pop.err[i])
        self.fit = float(pop.fit[i]) / int(pop.num[i]) * _FITNESS_REDUCTION
        self.aset = float(pop.aset[i])


def _is_width_range(value: Any) -> bool:
    """Whether ``value`` is two finite numbers 0 < low <= high (a cover width range)."""
    lo, hi = (float(v) for v in value)
    return math.isfinite(lo) and math.isfinite(hi) and 0 < lo <= hi


class XCSF(Saveable, MultiOutputMixin, RegressorMixin, BaseEstimator):
    r"""XCSF with rotating hyperellipsoidal conditions and recursive-least-squares predictions.

    Each classifier :math:`e` has a condition on the condition inputs :math:`x_c` (a
    hyperellipsoid of centre :math:`c_e`, stretches :math:`s_e` and rotation :math:`R_e`, metric
    :math:`M_e = R_e \operatorname{diag}(s_e)^{-2} R_e^\top`), a linear model on the prediction
    inputs :math:`x_p`, a prediction error :math:`\varepsilon_e`, a fitness :math:`F_e` and a
    numerosity. A classifier matches when :math:`(x_c - c_e)^\top M_e (x_c - c_e) < 1` (inside
    its ellipsoid), and the system predicts the fitness-weighted mean of the matching
    classifiers' models:

    .. math::

        \hat y(x) = \frac{\sum_{e \in [M]} F_e\, \big(b_e + a_e^\top (x_p - \sigma_e)\big)}
                         {\sum_{e \in [M]} F_e},

    :math:`\sigma_e` being the centre's coordinates on prediction columns that are also
    condition columns (0 on the others). With ``activation_weighting=True`` each weight is
    :math:`F_e \phi_e(x)`, :math:`\phi_e = \exp(-\tfrac12 (x_c - c_e)^\top M_e (x_c - c_e))`. If
    no classifier matches a query, ``predict`` uses the single nearest classifier (smallest
    ellipsoidal distance, i.e. largest :math:`\phi_e`).

    One learning iteration on a sample :math:`(x, y)`:

    1. match set :math:`[M]`; if empty, **cover**: a classifier centred at :math:`x_c` with
       stretches uniform in ``cover_width_range``, random angles, offset :math:`b = y`, zero
       slopes;
    2. for each :math:`e \in [M]`: experience + 1; error
       :math:`\varepsilon \leftarrow \varepsilon + \max(1/\text{exp}, \beta)(|y - \hat y_e|
       - \varepsilon)` with the a-priori error (before this sample's update; mean absolute
       error over outputs); RLS update of :math:`(b_e, a_e)` (gain
       :math:`k = P z / (\lambda + z^\top P z)`, :math:`z = [1, x_p - \sigma_e]`, shared by
       all outputs); match-set-size estimate (same rate); accuracy
       :math:`\kappa = 1` if :math:`\varepsilon < \varepsilon_0` else
       :math:`(\varepsilon_0/\varepsilon)^\nu`, fitness
       :math:`F \leftarrow F + \beta(\kappa n / \sum_{[M]} \kappa n - F)`;
    3. optional set subsumption in :math:`[M]`;
    4. a steady-state GA in :math:`[M]` when the numerosity-weighted mean time since the last
       GA exceeds ``theta_ga``: two parents by tournament (each micro-classifier enters with
       probability ``tournament_fraction``, the best micro-fitness wins, as in Stalph and
       Butz's XCSF) or roulette on fitness; uniform crossover of centres, stretches and angles
       with probability ``chi`` (the children's models, errors and fitnesses averaged);
       mutation of each allele with probability ``mu``: a centre moves by up to one semi-axis
       of the ellipsoid (in its own frame), a stretch is scaled by U[1, 2] or U[0.5, 1], an
       angle turns by up to 45 degrees; a child inherits its parent's linear model (re-expressed
       at its new centre, so it predicts the same function) with a fresh RLS matrix
       :math:`\delta_\text{rls} I`; GA subsumption by an experienced
       (:math:`\text{exp} > \theta_\text{sub}`), accurate parent or match-set member whose
       ellipsoid contains the child's; then Kovacs' deletion until the population holds at
       most ``population_size`` micro-classifiers (roulette on
       :math:`\text{as} \cdot n`, times :math:`\bar F / f` for experienced classifiers whose
       micro-fitness :math:`f` is below :math:`\delta \bar F`).

    **Condensation** (Wilson 1998; Butz et al. 2008) runs the GA without crossover and mutation:
    selection copies fit classifiers and deletion removes the others, which shrinks the number
    of macro-classifiers. ``fit`` spends the last ``condensation_fraction`` of its
    ``n_iterations`` in condensation; ``condense`` runs more.

    Inputs are normalised internally to [-1, 1] per column: by ``fit`` from the training data's
    range; by the first ``partial_fit`` from ``input_range`` if given, else from that first
    batch's range (a column with no spread gets half-width 1); later batches reuse it (data
    outside it is learned, but centres are kept inside [-1, 1]). ``cover_width_range`` is in
    these normalised units. Targets are not normalised: ``epsilon0`` is in the units of Y.

    Where this differs from Stalph and Butz's Java XCSF, and why: the error is the a-priori
    one (RLS from :math:`\delta_\text{rls} I` nearly interpolates its first d + 1 samples, so
    the error after the update reads about 0 there); an offspring's model is re-expressed at its
    mutated centre (so that it inherits the function, not coefficients about another point) and
    crossover averages the two functions; containment for subsumption is a sufficient test
    (never a wrong subsumption) rather than a check of the axis end points; the error of a
    multi-output sample is the mean, not the sum, of the absolute errors (``epsilon0`` does not
    depend on the number of outputs); offspring are inserted before deletion, as in Butz and
    Wilson's algorithmic description; condensation keeps threshold matching (no closest
    classifier matching) and does not reset the RLS matrices.

    Parameters
    ----------
    population_size : int, default=400
        Maximum number of micro-classifiers (sum of numerosities).
    n_iterations : int, default=20000
        Iterations of ``fit``, each on a training row drawn uniformly at random.
    epsilon0 : float, default=0.01
        Target error (mean absolute error over outputs, units of Y): below it a classifier is
        accurate.
    beta : float, default=0.1
        Learning rate of error, match-set-size estimate and fitness.
    nu : float, default=5.0
        Exponent of the accuracy :math:`(\varepsilon_0/\varepsilon)^\nu`.
    theta_ga : float, default=50
        GA threshold on the mean time since the match set's last GA.
    selection : {"tournament", "roulette"}, default="tournament"
        Parent selection in the match set.
    tournament_fraction : float, default=0.4
        Probability that a micro-classifier takes part in a tournament.
    chi : float, default=1.0
        Crossover probability.
    mu : float or None, default=None
        Per-allele mutation probability; None: 1 / (number of alleles), one mutated allele on
        average (alleles: d centre coordinates, d stretches, d(d-1)/2 angles).
    theta_del : int, default=20
        Experience above which a low fitness raises a classifier's deletion vote.
    delta : float, default=0.1
        Fraction of the mean fitness below which a micro-fitness counts as low in deletion.
    ga_subsumption : bool, default=True
        Offspring may be subsumed by a parent or a match-set member.
    set_subsumption : bool, default=False
        The most general accurate, experienced classifier of the match set absorbs the members
        whose ellipsoids it contains.
    theta_sub : int, default=20
        Experience a subsumer must exceed.
    cover_width_range : tuple of two floats, default=(0.1, 1.0)
        Range of the covering stretches (semi-axes), normalised input units.
    rotation : bool, default=True
        Rotating hyperellipsoids; False: axis-parallel ones (no angles).
    delta_rls : float, default=1000.0
        Initial RLS matrix :math:`P = \delta_\text{rls} I` (a weak prior on the coefficients).
    lambda_rls : float, default=1.0
        RLS forgetting factor in (0, 1]; below 1 old samples fade (and P may grow in directions
        the data does not excite).
    condensation_fraction : float, default=0.1
        Fraction of ``fit``'s iterations spent in condensation at its end.
    condition_columns, prediction_columns : sequence of int or None, default=None
        Input columns seen by the conditions and by the linear models; None: all columns.
        ``prediction_columns`` may be empty (piecewise constant predictions).
    activation_weighting : bool, default=False
        Weight each matching classifier's prediction by :math:`F_e \phi_e(x)` instead of
        :math:`F_e`.
    input_range : array-like of shape (n_features, 2) or None, default=None
        Lower and upper bound of each input column for the normalisation of ``partial_fit``'s
        first call (``fit`` uses the data's range).
    random_state : int, numpy.random.Generator or None, default=0
        Seed of covering, the GA, deletion and ``fit``'s sampling.

    Attributes
    ----------
    population_ : numpy structured array of shape (n_macro_classifiers,)
        One record per macro-classifier, in input units: ``centre`` (d_c,), ``metric``
        (d_c, d_c) (the field is :math:`(x_c - c)^\top D (x_c - c) < 1`), ``offset`` (m,),
        ``slopes`` (p, m), ``anchor`` (p,) (the model is ``offset + slopes.T @ (x_p -
        anchor)``), ``error``, ``fitness``, ``numerosity``, ``experience``, ``set_size``,
        ``timestamp``.
    n_macro_classifiers_ : int
        Number of distinct classifiers.
    n_samples_seen_ : int
        Iterations (samples presented, condensation included) since the last reset.
    n_features_in_ : int
        Number of input columns.
    n_outputs_ : int
        Number of outputs.
    condition_columns_, prediction_columns_ : ndarray of int
        Columns used by the conditions and the linear models.
    input_low_, input_high_ : ndarray of shape (n_features,)
        The range mapped to [-1, 1].

    Examples
    --------
    >>> import numpy as np
    >>> from robomodel.learners.xcsf import XCSF
    >>> rng = np.random.default_rng(0)
    >>> X = rng.uniform(-3, 3, size=(1000, 1))
    >>> model = XCSF(n_iterations=5000, population_size=100).fit(X, np.sin(X[:, 0]))
    >>> bool(np.mean((model.predict(X) - np.sin(X[:, 0])) ** 2) < 1e-3)
    True
    """

    _parameter_constraints: ClassVar[Constraints] = {
        "population_size": [Integer(1, None)],
        "n_iterations": [Integer(1, None)],
        "epsilon0": [Real(0, None, closed="neither")],
        "beta": [Real(0, 1, closed="right")],
        "nu": [Real(0, None, closed="neither")],
        "theta_ga": [Real(0, None, closed="left")],
        "selection": [Options("tournament", "roulette")],
        "tournament_fraction": [Real(0, 1, closed="right")],
        "chi": [Real(0, 1)],
        "mu": [None, Real(0, 1)],
        "theta_del": [Integer(0, None)],
        "delta": [Real(0, 1)],
        "ga_subsumption": [Boolean()],
        "set_subsumption": [Boolean()],
        "theta_sub": [Integer(0, None)],
        "cover_width_range": [
            Check(_is_width_range, "two finite numbers low, high with 0 < low <= high")
        ],
        "rotation": [Boolean()],
        "delta_rls": [Real(0, None, closed="neither")],
        "lambda_rls": [Real(0, 1, closed="right")],
        "condensation_fraction": [Real(0, 1, closed="left")],
        "condition_columns": [None, Columns()],  # and < n_features, at fit
        "prediction_columns": [None, Columns(allow_empty=True)],
        "activation_weighting": [Boolean()],
        "input_range": [None, ArrayLike(ndims=(2,))],  # (n_features, 2), low <= high
        "random_state": RANDOM_STATE,
    }

    def __init__(
        self,
        population_size: int = 400,
        *,
        n_iterations: int = 20000,
        epsilon0: float = 0.01,
        beta: float = 0.1,
        nu: float = 5.0,
        theta_ga: float = 50,
        selection: str = "tournament",
        tournament_fraction: float = 0.4,
        chi: float = 1.0,
        mu: float | None = None,
        theta_del: int = 20,
        delta: float = 0.1,
        ga_subsumption: bool = True,
        set_subsumption: bool = False,
        theta_sub: int = 20,
        cover_width_range: tuple[float, float] = (0.1, 1.0),
        rotation: bool = True,
        delta_rls: float = 1000.0,
        lambda_rls: float = 1.0,
        condensation_fraction: float = 0.1,
        condition_columns: Any = None,
        prediction_columns: Any = None,
        activation_weighting: bool = False,
        input_range: Any = None,
        random_state: int | np.random.Generator | None = 0,
    ) -> None:
        self.population_size = population_size
        self.n_iterations = n_iterations
        self.epsilon0 = epsilon0
        self.beta = beta
        self.nu = nu
        self.theta_ga = theta_ga
        self.selection = selection
        self.tournament_fraction = tournament_fraction
        self.chi = chi
        self.mu = mu
        self.theta_del = theta_del
        self.delta = delta
        self.ga_subsumption = ga_subsumption
        self.set_subsumption = set_subsumption
        self.theta_sub = theta_sub
        self.cover_width_range = cover_width_range
        self.rotation = rotation
        self.delta_rls = delta_rls
        self.lambda_rls = lambda_rls
        self.condensation_fraction = condensation_fraction
        self.condition_columns = condition_columns
        self.prediction_columns = prediction_columns
        self.activation_weighting = activation_weighting
        self.input_range = input_range
        self.random_state = random_state

    # ------------------------------------------------------------------ validation
    def _check_params(self, n_features: int) -> tuple[np.ndarray, np.ndarray]:
        """Validate hyperparameters; return the condition and prediction column indices."""
        check_params(self)
        return (
            column_indices("condition_columns", self.condition_columns, n_features),
            column_indices("prediction_columns", self.prediction_columns, n_features, True),
        )

    def _check_input_range(self, n_features: int) -> tuple[np.ndarray, np.ndarray] | None:
        if self.input_range is None:
            return None
        try:
            r = np.asarray(self.input_range, dtype=np.float64)
        except (TypeError, ValueError):
            r = np.full((0,), np.nan)
        if r.shape != (n_features, 2) or not np.all(np.isfinite(r)) or np.any(r[:, 1] < r[:, 0]):
            raise ConfigError(
                f"input_range must be None or an array of shape ({n_features}, 2) of finite "
                f"[low, high] with low <= high; got {self.input_range!r}"
            )
        return r[:, 0], r[:, 1]

    # ------------------------------------------------------------------ state
    def _reset(
        self, cond: np.ndarray, pred: np.ndarray, m: int, low: np.ndarray, high: np.ndarray
    ) -> None:
        """Empty population, normalisation and random generator."""
        mid = 0.5 * (low + high)
        half = 0.5 * (high - low)
        # A column with no spread carries no information; half-width 1 avoids dividing by zero.
        half[half <= 1e-12 * np.maximum(1.0, np.abs(mid))] = 1.0
        self.input_low_, self.input_high_ = mid - half, mid + half
        self._mid, self._half = mid, half
        self.condition_columns_, self.prediction_columns_ = cond, pred
        self.n_outputs_ = m
        d = len(cond)
        n_angles = d * (d - 1) // 2 if self.rotation else 0
        self._pop = _Population(int(self.population_size) + 3, d, n_angles, len(pred), m)
        # Prediction column j is centred on condition coordinate shift_src[j] (-1: not centred).
        where = {int(c): k for k, c in enumerate(cond)}
        self._shift_src = np.array([where.get(int(j), -1) for j in pred], dtype=np.int64)
        self._rng = np.random.default_rng(self.random_state)
        self._iteration = 0
        self.n_samples_seen_ = 0
        self._train = None

    def _normalise(self, X: np.ndarray) -> np.ndarray:
        return (X - self._mid) / self._half

    def _settings(self) -> dict[str, Any]:
        """Hyperparameters read once per run (the inner loop uses plain local values)."""
        pop = self._pop
        n_alleles = 2 * pop.d + pop.ang.shape[1]
        return {
            "N": int(self.population_size),
            "eps0": float(self.epsilon0),
            "beta": float(self.beta),
            "nu": float(self.nu),
            "theta_ga": float(self.theta_ga),
            "tournament": self.selection == "tournament",
            "tau": float(self.tournament_fraction),
            "chi": float(self.chi),
            "mu": 1.0 / n_alleles if self.mu is None else float(self.mu),
            "theta_del": int(self.theta_del),
            "delta": float(self.delta),
            "ga_sub": bool(self.ga_subsumption),
            "set_sub": bool(self.set_subsumption),
            "theta_sub": int(self.theta_sub),
            "cover": tuple(float(v) for v in self.cover_width_range),
            "delta_rls": float(self.delta_rls),
            "lam": float(self.lambda_rls),
        }

    # ------------------------------------------------------------------ fitting
    def fit(self, X: Any, y: Any) -> XCSF:
        """Reset, learn for ``n_iterations`` random training rows, the last ones condensing.

        Parameters
        ----------
        X : array-like of shape (n_samples, n_features)
            Inputs.
        y : array-like of shape (n_samples,) or (n_samples, n_outputs)
            Targets.

        Returns
        -------
        self : XCSF
            The fitted estimator.
        """
        X_checked, _ = checked_xy(X, y)
        cond, pred = self._check_params(X_checked.shape[1])
        X, y = validate_data(self, X, y, multi_output=True, y_numeric=True, dtype=np.float64)
        Y = y.reshape(len(y), -1)
        self.y_ndim_ = y.ndim
        self._reset(cond, pred, Y.shape[1], X.min(axis=0), X.max(axis=0))
        Xn = self._normalise(X)
        self._train = (Xn, Y)
        n_iter = int(self.n_iterations)
        n_condense = round(self.condensation_fraction * n_iter)
        self._run(Xn, Y, self._rng.integers(0, len(Xn), size=n_iter - n_condense), False)
        if n_condense:
            self._run(Xn, Y, self._rng.integers(0, len(Xn), size=n_condense), True)
        return self

    def partial_fit(self, X: Any, y: Any) -> XCSF:
        """One XCSF iteration per row, in order (no condensation).

        The first call (on an unfitted estimator) fixes the input normalisation (from
        ``input_range`` or from this batch), the columns and the number of outputs.

        Parameters
        ----------
        X : array-like of shape (n_samples, n_features)
            Inputs.
        y : array-like of shape (n_samples,) or (n_samples, n_outputs)
            Targets.

        Returns
        -------
        self : XCSF
            The updated estimator.
        """
        first = not hasattr(self, "_pop")
        if first:
            X_checked, _ = checked_xy(X, y)
            cond, pred = self._check_params(X_checked.shape[1])
            rng_given = self._check_input_range(X_checked.shape[1])
            X, y = validate_data(self, X, y, multi_output=True, y_numeric=True, dtype=np.float64)
            Y = y.reshape(len(y), -1)
            self.y_ndim_ = y.ndim
            low, high = rng_given if rng_given is not None else (X.min(axis=0), X.max(axis=0))
            self._reset(cond, pred, Y.shape[1], low, high)
        else:
            self._check_params(self.n_features_in_)
            X, y = validated_xy(self, X, y, reset=False)
            Y = y.reshape(len(y), -1)
            if Y.shape[1] != self.n_outputs_:
                raise DataError(
                    f"y has {Y.shape[1]} outputs, but XCSF was fitted with {self.n_outputs_}",
                    field="y",
                )
        self._run(self._normalise(X), Y, np.arange(len(X)), False)
        return self

    def condense(self, n_iterations: int, X: Any = None, y: Any = None) -> XCSF:
        """Run ``n_iterations`` of condensation (GA without crossover and mutation).

        Parameters
        ----------
        n_iterations : int
            Condensation iterations, each on a row drawn uniformly at random.
        X, y : array-like or None
            Samples to condense on; None: the training data of the last ``fit``.

        Returns
        -------
        self : XCSF
            The condensed estimator.
        """
        check_is_fitted(self)
        if isinstance(n_iterations, bool) or not isinstance(n_iterations, Integral):
            raise ConfigError(f"n_iterations must be an integer >= 0; got {n_iterations!r}")
        if n_iterations < 0:
            raise ConfigError(f"n_iterations must be an integer >= 0; got {n_iterations!r}")
        self._check_params(self.n_features_in_)
        if X is None:
            if self._train is None:
                raise ModelError(
                    "condense: no stored training data (the model was trained by partial_fit); "
                    "pass X and y"
                )
            Xn, Y = self._train
        else:
            X, y = validated_xy(self, X, y, reset=False)
            Y = y.reshape(len(y), -1)
            if Y.shape[1] != self.n_outputs_:
                raise DataError(
                    f"y has {Y.shape[1]} outputs, but XCSF was fitted with {self.n_outputs_}",
                    field="y",
                )
            Xn = self._normalise(X)
        if n_iterations:
            self._run(Xn, Y, self._rng.integers(0, len(Xn), size=n_iterations), True)
        return self

    # ------------------------------------------------------------------ the learning loop
    def _run(self, Xn: np.ndarray, Y: np.ndarray, order: np.ndarray, condense: bool) -> None:
        """Iterate over the rows ``order`` of normalised inputs Xn and targets Y."""
        s = self._settings()
        pop, rng = self._pop, self._rng
        Xc = np.ascontiguousarray(Xn[:, self.condition_columns_])
        Xp = np.ascontiguousarray(Xn[:, self.prediction_columns_])
        eps0, beta, nu, lam = s["eps0"], s["beta"], s["nu"], s["lam"]
        theta_ga, set_sub = s["theta_ga"], s["set_sub"]
        p = pop.p
        for i in order:
            it = self._iteration
            xc, xp, y = Xc[i], Xp[i], Y[i]
            d2 = pop.sq_distances(xc)
            M = np.flatnonzero(d2 < 1.0)
            if M.size == 0:
                while pop.n_micro + 1 > s["N"]:
                    self._delete_one(s)
                M = np.array([self._cover(xc, y, s)])

            # ---- update [M]: a-priori error, RLS, set-size estimate, fitness
            z = np.empty((M.size, p + 1))
            z[:, 0] = 1.0
            np.subtract(xp, pop.shift[M], out=z[:, 1:])
            W = pop.W[M]
            P = pop.P[M]
            yhat = np.einsum("ki,kim->km", z, W)
            resid = y - yhat
            g = np.einsum("kij,kj->ki", P, z)
            den = lam + np.einsum("ki,ki->k", z, g)
            W += (g / den[:, None])[:, :, None] * resid[:, None, :]
            P -= (g[:, :, None] * g[:, None, :]) / den[:, None, None]
            if lam != 1.0:
                P /= lam
            pop.W[M] = W
            pop.P[M] = P
            exp = pop.exp[M] + 1
            pop.exp[M] = exp
            rate = np.maximum(1.0 / exp, beta)
            err = pop.err[M]
            err += rate * (np.abs(resid).sum(axis=1) * (1.0 / pop.m) - err)
            pop.err[M] = err
            num = pop.num[M]
            pop.aset[M] += rate * (num.sum() - pop.aset[M])
            kappa = np.where(err < eps0, 1.0, (eps0 / np.maximum(err, eps0)) ** nu) * num
            total = kappa.sum()
            rel = kappa / total if total > 0 else num / num.sum()
            pop.fit[M] += beta * (rel - pop.fit[M])

            if set_sub and self._set_subsume(M, s):
                M = np.flatnonzero(pop.sq_distances(xc) < 1.0)

            # ---- GA when the match set's mean time since its last GA exceeds theta_ga
            num = pop.num[M]
            if it - (pop.ts[M] @ num) / num.sum() >= theta_ga:
                pop.ts[M] = it
                self._ga(M, xc, s, condense, rng)

            self._iteration = it + 1
        self.n_samples_seen_ += len(order)

    def _add(
        self,
        c: np.ndarray,
        st: np.ndarray,
        ang: np.ndarray,
        R: np.ndarray,
        b_abs: np.ndarray,
        slopes: np.ndarray,
        err: float,
        fit: float,
        aset: float,
        delta_rls: float,
    ) -> int:
        """Append a classifier of numerosity 1 (model given in absolute form); its row index."""
        pop = self._pop
        e = pop.n
        pop.c[e], pop.st[e], pop.ang[e], pop.R[e] = c, st, ang, R
        ainv = R.T / st[:, None]  # A^-1 = diag(1/s) R^T
        pop.ainv[e] = ainv
        pop.ainv_c[e] = ainv @ c
        src = self._shift_src
        shift = np.where(src >= 0, c[np.maximum(src, 0)], 0.0) if src.size else np.zeros(0)
        pop.shift[e] = shift
        pop.W[e, 0] = b_abs + shift @ slopes
        pop.W[e, 1:] = slopes
        pop.P[e] = np.eye(pop.p + 1) * delta_rls
        pop.err[e], pop.fit[e], pop.aset[e] = err, fit, aset
        pop.num[e], pop.exp[e], pop.ts[e] = 1, 0, self._iteration
        pop.n += 1
        pop.n_micro += 1
        return e

    def _cover(self, xc: np.ndarray, y: np.ndarray, s: dict[str, Any]) -> int:
        pop, rng = self._pop, self._rng
        lo, hi = s["cover"]
        st = lo + (hi - lo) * rng.random(pop.d)
        ang = rng.random(pop.ang.shape[1]) * (2 * math.pi)
        R = _rotation(ang, pop.d)
        slopes = np.zeros((pop.p, pop.m))
        return self._add(
            xc.copy(), st, ang, R, y.copy(), slopes, 0.0, _FITNESS_INIT, 1.0, s["delta_rls"]
        )

    def _delete_one(self, s: dict[str, Any]) -> None:
        """Remove one micro-classifier, roulette on Kovacs' deletion vote."""
        pop = self._pop
        n = pop.n
        num = pop.num[:n]
        vote = pop.aset[:n] * num
        micro = pop.fit[:n] / num
        mean_fit = pop.fit[:n].sum() / pop.n_micro
        low = (pop.exp[:n] > s["theta_del"]) & (micro < s["delta"] * mean_fit)
        if low.any():
            vote = vote.copy()
            vote[low] *= mean_fit / np.maximum(micro[low], 1e-300)
        cum = np.cumsum(vote)
        i = int(np.searchsorted(cum, self._rng.random() * cum[-1], side="right"))
        i = min(i, n - 1)
        if pop.num[i] > 1:
            pop.num[i] -= 1
            pop.n_micro -= 1
        else:
            pop.remove(i)

    def _can_subsume(self, idx: np.ndarray, s: dict[str, Any]) -> np.ndarray:
        pop = self._pop
        return (pop.exp[idx] > s["theta_sub"]) & (pop.err[idx] < s["eps0"])

    def _contains(
        self, idx: np.ndarray, c: np.ndarray, st: np.ndarray, R: np.ndarray
    ) -> np.ndarray:
        """Whether the ellipsoids of rows idx contain the ellipsoid (c, st, R).

        In the frame of a candidate (unit ball) the other ellipsoid is v + B u, |u| <= 1, with
        v = A^-1 (c' - c), B = A^-1 A'; |v| + ||B||_2 <= 1 guarantees containment (exact for
        concentric ellipsoids, conservative otherwise: it never subsumes wrongly).
        """
        pop = self._pop
        if idx.size == 0:
            return np.zeros(0, dtype=bool)
        ainv = pop.ainv[idx]
        v = ainv @ c - pop.ainv_c[idx]
        B = ainv @ (R * st[None, :])
        return np.linalg.norm(v, axis=1) + np.linalg.norm(B, ord=2, axis=(1, 2)) <= 1.0 + 1e-12

    def _identical(self, idx: np.ndarray, ch: _Child) -> int:
        """Row among idx with exactly the child's condition, or -1."""
        pop = self._pop
        idx = idx[pop.c[idx, 0] == ch.c[0]]  # cheap first filter: real-valued alleles rarely tie
        for e in idx:
            if (
                np.array_equal(pop.c[e], ch.c)
                and np.array_equal(pop.st[e], ch.st)
                and np.array_equal(pop.ang[e], ch.ang)
            ):
                return int(e)
        return -1

    def _set_subsume(self, M: np.ndarray, s: dict[str, Any]) -> bool:
        """Set subsumption in [M]; True if classifiers were removed."""
        pop = self._pop
        cand = M[self._can_subsume(M, s)]
        if cand.size == 0:
            return False
        vol = np.prod(pop.st[cand], axis=1)
        sub = int(cand[np.argmax(vol)])
        others = M[M != sub]
        inside = np.array(
            [
                bool(self._contains(np.array([sub]), pop.c[j], pop.st[j], pop.R[j])[0])
                for j in others
            ],
            dtype=bool,
        )
        gone = others[inside] if others.size else others
        if gone.size == 0:
            return False
        pop.num[sub] += int(pop.num[gone].sum())
        pop.n_micro += int(pop.num[gone].sum())
        for j in np.sort(gone)[::-1]:
            pop.remove(int(j))
        return True

    def _select(self, M: np.ndarray, s: dict[str, Any], rng: np.random.Generator) -> int:
        pop = self._pop
        if not s["tournament"]:
            cum = np.cumsum(pop.fit[M])
            k = int(np.searchsorted(cum, rng.random() * cum[-1], side="right"))
            return int(M[min(k, M.size - 1)])
        # Each micro-classifier enters with probability tau: a macro-classifier with n copies
        # enters with 1 - (1 - tau)^n; the best micro-fitness among entrants wins.
        num = pop.num[M]
        enter_p = 1.0 - (1.0 - s["tau"]) ** num
        micro = pop.fit[M] / num
        while True:
            entered = rng.random(M.size) < enter_p
            if entered.any():
                k = np.flatnonzero(entered)
                return int(M[k[np.argmax(micro[k])]])

    def _mutate(self, ch: _Child, s: dict[str, Any], rng: np.random.Generator) -> None:
        d, mu = self._pop.d, s["mu"]
        mc = rng.random(d) < mu
        if mc.any():
            r = np.where(mc, 2.0 * rng.random(d) - 1.0, 0.0)
            # A move of up to one semi-axis along each mutated axis of the ellipsoid's own frame.
            np.clip(ch.c + ch.R @ (ch.st * r), -1.0, 1.0, out=ch.c)
        ms = rng.random(d) < mu
        if ms.any():
            grow = rng.random(d) < 0.5
            u = rng.random(d)
            factor = np.where(grow, 1.0 + u, 1.0 - 0.5 * u)
            ch.st = np.where(ms, ch.st * factor, ch.st)
        na = ch.ang.size
        if na:
            ma = rng.random(na) < mu
            if ma.any():
                turn = rng.random(na) * (0.25 * math.pi)
                sign = np.where(rng.random(na) < 0.5, 1.0, -1.0)
                ch.ang = np.where(ma, np.mod(ch.ang + sign * turn, 2 * math.pi), ch.ang)
                ch.angles_changed = True

    def _ga(
        self,
        M: np.ndarray,
        xc: np.ndarray,
        s: dict[str, Any],
        condense: bool,
        rng: np.random.Generator,
    ) -> None:
        pop = self._pop
        parents = [self._select(M, s, rng), self._select(M, s, rng)]
        kids = [_Child(pop, i) for i in parents]
        if not condense:
            a, b = kids
            if rng.random() < s["chi"]:
                a.err = b.err = 0.5 * (a.err + b.err)
                a.fit = b.fit = 0.5 * (a.fit + b.fit)
                a.b_abs = b.b_abs = 0.5 * (a.b_abs + b.b_abs)
                a.slopes = b.slopes = 0.5 * (a.slopes + b.slopes)
                for name in ("c", "st", "ang"):
                    va, vb = getattr(a, name), getattr(b, name)
                    swap = rng.random(va.size) < 0.5
                    if swap.any():
                        na, nb = np.where(swap, vb, va), np.where(swap, va, vb)
                        setattr(a, name, na)
                        setattr(b, name, nb)
                        if name == "ang":
                            a.angles_changed = b.angles_changed = True
            for ch in kids:
                self._mutate(ch, s, rng)
                if ch.angles_changed:
                    ch.R = _rotation(ch.ang, pop.d)
        for ch in kids:
            self._insert(ch, parents, M, xc, s, rng)
        while pop.n_micro > s["N"]:
            self._delete_one(s)

    def _insert(
        self,
        ch: _Child,
        parents: list[int],
        M: np.ndarray,
        xc: np.ndarray,
        s: dict[str, Any],
        rng: np.random.Generator,
    ) -> None:
        pop = self._pop
        u = (xc - ch.c) @ ch.R / ch.st  # A^-1 (x - c) = diag(1/s) R^T (x - c)
        matches = float(u @ u) < 1.0
        if matches and s["ga_sub"]:
            par = np.array(parents)
            ok = self._can_subsume(par, s)
            ok[ok] = self._contains(par[ok], ch.c, ch.st, ch.R)
            if ok.any():
                e = int(par[np.flatnonzero(ok)[0]])
                pop.num[e] += 1
                pop.n_micro += 1
                return
            cand = M[self._can_subsume(M, s)]
            cand = cand[self._contains(cand, ch.c, ch.st, ch.R)]
            if cand.size:
                e = int(cand[rng.integers(cand.size)])
                pop.num[e] += 1
                pop.n_micro += 1
                return
        e = self._identical(M if matches else np.arange(pop.n), ch)
        if e >= 0:
            pop.num[e] += 1
            pop.n_micro += 1
            return
        self._add(
            ch.c, ch.st, ch.ang, ch.R, ch.b_abs, ch.slopes, ch.err, ch.fit, ch.aset, s["delta_rls"]
        )

    # ------------------------------------------------------------------ prediction
    def predict(self, X: Any) -> np.ndarray:
        """Fitness-weighted prediction of the matching classifiers (nearest one if none match).

        Parameters
        ----------
        X : array-like of shape (n_samples, n_features)
            Query inputs.

        Returns
        -------
        y : ndarray of shape (n_samples,) or (n_samples, n_outputs)
            Predictions, same dimensionality as the fitted targets.
        """
        check_is_fitted(self)
        X = validated_x(self, X)
        Xn = self._normalise(X)
        pop = self._pop
        n, d, p, m = pop.n, pop.d, pop.p, pop.m
        Xc = Xn[:, self.condition_columns_]
        Xp = Xn[:, self.prediction_columns_]
        ainv = pop.ainv[:n].reshape(n * d, d)
        ainv_c = pop.ainv_c[:n].ravel()
        slopes = pop.W[:n, 1:]  # (n, p, m)
        intercept = pop.W[:n, 0] - np.einsum("ep,epm->em", pop.shift[:n], slopes)
        flat_slopes = slopes.transpose(1, 0, 2).reshape(p, n * m)
        fit = pop.fit[:n]
        out = np.empty((len(X), m))
        step = max(1, _CHUNK_ELEMENTS // (n * max(d, m, 1)))
        for a in range(0, len(X), step):
            u = Xc[a : a + step] @ ainv.T - ainv_c
            q = len(u)
            d2 = np.einsum("qed,qed->qe", u.reshape(q, n, d), u.reshape(q, n, d))
            match = d2 < 1.0
            w = np.where(match, fit, 0.0)
            if self.activation_weighting:
                w *= np.exp(-0.5 * d2)
            tot = w.sum(axis=1)
            bad = ~(tot > 0)
            if bad.any():
                # No match (or weights underflowed): the nearest classifier alone, or the
                # matching ones equally.
                wb = match[bad].astype(np.float64)
                none = ~wb.any(axis=1)
                wb[none, np.argmin(d2[bad][none], axis=1)] = 1.0
                w[bad] = wb
                tot = w.sum(axis=1)
            local = (Xp[a : a + step] @ flat_slopes).reshape(q, n, m) + intercept
            out[a : a + step] = np.einsum("qe,qem->qm", w, local) / tot[:, None]
        checked_predictions(out, "XCSF")
        return out[:, 0] if self.y_ndim_ == 1 else out

    # ------------------------------------------------------------------ views
    @property
    def n_macro_classifiers_(self) -> int:
        """Number of distinct (macro-) classifiers."""
        check_is_fitted(self)
        return int(self._pop.n)

    @property
    def population_(self) -> np.ndarray:
        """The population as a structured array in input units (see the class docstring)."""
        check_is_fitted(self)
        pop = self._pop
        n, d, p, m = pop.n, pop.d, pop.p, pop.m
        cond, pred = self.condition_columns_, self.prediction_columns_
        hc, hp = self._half[cond], self._half[pred]
        dtype = np.dtype(
            [
                ("centre", np.float64, (d,)),
                ("metric", np.float64, (d, d)),
                ("offset", np.float64, (m,)),
                ("slopes", np.float64, (p, m)),
                ("anchor", np.float64, (p,)),
                ("error", np.float64),
                ("fitness", np.float64),
                ("numerosity", np.int64),
                ("experience", np.int64),
                ("set_size", np.float64),
                ("timestamp", np.int64),
            ]
        )
        out = np.zeros(n, dtype=dtype)
        out["centre"] = self._mid[cond] + hc * pop.c[:n]
        # |A^-1 (x_n - c_n)|^2 with x_n = (x - mid) / half: the metric on input units is
        # H^-1 A^-T A^-1 H^-1, H = diag(half).
        ainv_h = pop.ainv[:n] / hc[None, None, :]
        out["metric"] = np.einsum("eki,ekj->eij", ainv_h, ainv_h)
        out["offset"] = pop.W[:n, 0]
        out["slopes"] = pop.W[:n, 1:] / hp[None, :, None]
        out["anchor"] = self._mid[pred] + hp * pop.shift[:n]
        out["error"] = pop.err[:n]
        out["fitness"] = pop.fit[:n]
        out["numerosity"] = pop.num[:n]
        out["experience"] = pop.exp[:n]
        out["set_size"] = pop.aset[:n]
        out["timestamp"] = pop.ts[:n]
        return out

    def jacobian_function(self, columns: Any) -> Callable[[np.ndarray], np.ndarray]:
        r"""The derivative of the prediction with respect to input ``columns``, as a function.

        The classifiers' slopes on those columns, weighted as :meth:`predict` weighs the
        classifiers:

        .. math::

            J(x) = \frac{\partial \hat y}{\partial x_J}
                 = \frac{\sum_{e \in [M]} w_e\, A_e^\top}{\sum_{e \in [M]} w_e},
            \qquad w_e = F_e \quad (F_e\, \phi_e(x) \text{ with activation weighting}),

        with :math:`A_e` (k, m) the slopes of classifier e on the k ``columns`` (rows of
        ``population_["slopes"]``) and :math:`[M]` the classifiers that match x (the nearest
        one where none does, as in ``predict``). It is exact because the weights depend on
        the condition columns only, and no condition sees ``columns``: with conditions on q
        and linear models on dq (velocity kinematics, dx = J(q) dq), J is the learned
        Jacobian J(q), in one pass over the classifiers instead of finite differences of
        ``predict``.

        Parameters
        ----------
        columns : sequence of int
            Input columns, each a prediction column that is not a condition column.

        Returns
        -------
        jacobian : callable
            ``jacobian(x)`` takes one input row x (n_features,) and returns J (n_outputs, k).
            The values of x on ``columns`` do not matter (J does not depend on them). It
            reads the population as it is now: a later ``partial_fit``, ``condense`` or
            ``fit`` does not change it (call this again for the new one). A DataError if x
            is not n_features finite numbers.

        Raises
        ------
        ConfigError
            If a column is not a prediction column, or a condition sees it.
        """
        from robomodel.arrays import finite_array
        from robomodel.errors import DataError

        check_is_fitted(self)
        cols = column_indices("columns", columns, self.n_features_in_)
        cond = self.condition_columns_
        pred = [int(j) for j in self.prediction_columns_]
        bad = [int(j) for j in cols if j in cond or j not in pred]
        if bad:
            raise ConfigError(
                f"XCSF.jacobian_function: columns {bad} must be prediction columns that no "
                f"condition sees (conditions {cond.tolist()}, predictions {pred}): the slopes "
                "are the derivative of the prediction only there"
            )
        pop = self.population_
        centre, metric = pop["centre"], pop["metric"]
        rows = [pred.index(int(j)) for j in cols]
        slopes = pop["slopes"] if rows == list(range(len(pred))) else pop["slopes"][:, rows]
        slopes = np.swapaxes(slopes, 1, 2)  # (E, m, k): each classifier's dy/dx_J
        fitness = pop["fitness"].astype(np.float64)
        weighted = self.activation_weighting
        n = self.n_features_in_

        def jacobian(x: np.ndarray) -> np.ndarray:
            x = finite_array(x, "x", "XCSF.jacobian_function")
            if x.shape != (n,):
                raise DataError(
                    f"XCSF.jacobian_function: x must be one input row ({n},), got shape {x.shape}",
                    field="x",
                )
            diff = x[cond] - centre
            dist = np.einsum("ei,eij,ej->e", diff, metric, diff)
            match = dist < 1.0
            if not match.any():
                return slopes[int(np.argmin(dist))]
            w = fitness * match
            if weighted:
                w = w * np.exp(-0.5 * dist)
            total = w.sum()
            if not total > 0:  # the weights underflowed: the matching ones equally, as predict
                w, total = match.astype(np.float64), float(match.sum())
            return np.tensordot(w / total, slopes, axes=1)

        return jacobian

    def unified_model(self) -> UnifiedModel:
        r"""The population as local linear models over all input columns (Stulp and Sigaud).

        Each classifier gives one unit: centre, metric, offset and slopes in input units, over
        all ``n_features_in_`` columns, so that condition and prediction columns can differ:
        the metric is zero on the rows and columns of non-condition inputs (the field does not
        depend on them; their ``widths`` are infinite), the slopes are zero on non-prediction
        inputs, and on a prediction column that is not a condition column the centre is the
        middle of the input range (the model's anchor there). Each unit's local model
        :math:`b_e + a_e^\top (x - c_e)` equals the classifier's prediction exactly, and
        :math:`\phi_e` is its activation. ``UnifiedModel.predict`` weighs the units by
        :math:`\phi_e` over the whole population, whereas ``XCSF.predict`` weighs the matching
        classifiers by fitness, so the two predictions differ; the unified view is the
        structure (where the models are, how wide, what slopes).
        """
        check_is_fitted(self)
        pop = self.population_
        n_in, E, m = self.n_features_in_, len(pop), self.n_outputs_
        cond, pred = self.condition_columns_, self.prediction_columns_
        centres = np.broadcast_to(self._mid, (E, n_in)).copy()
        centres[:, pred] = pop["anchor"]
        centres[:, cond] = pop["centre"]
        metrics = np.zeros((E, n_in, n_in))
        metrics[:, cond[:, None], cond[None, :]] = pop["metric"]
        slopes = np.zeros((E, n_in, m))
        slopes[:, pred, :] = pop["slopes"]
        return UnifiedModel(
            kind="local-linear",
            centres=centres,
            metrics=metrics,
            weights=pop["offset"].copy(),
            slopes=slopes,
        )

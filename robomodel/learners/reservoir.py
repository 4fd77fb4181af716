"""PC-ESN++: a self-organised layer, a leaky echo-state reservoir, a Bayesian readout.

The network of Polydoros & Nalpantidis (IROS 2016) for forward dynamics. For
an input u_t (standardised with statistics frozen at the first fit):

    h_t = W_in u_t                                                (eq. 1)
    W_in += eta_t (h_t u_t^T - LT[h_t h_t^T] W_in)                (eq. 2, Sanger)
    r_t = (1 - a) r_{t-1} + a tanh(W_res r_{t-1} + W_self h_t + b)  (eq. 3, leaky)
    o_t = W_out c_t,   c_t = [1, u_t, r_t]                        (eq. 4)

(``readout_lags`` L, ours, extends c_t with u_{t-1} .. u_{t-L}.)

W_in, trained by the generalised Hebbian rule with a learning rate that decays
as eta_t = eta_0 / (1 + t / t_eta), converges to the principal directions of
the input, decorrelating what drives the reservoir. The rule is a stochastic
approximation that needs roughly independent samples, so :meth:`PCESN.fit` gives it
the training inputs in a seeded random order: in time order at 100 Hz it
tracks the covariance of the last few seconds, and the minor rows never
converge. The components are not whitened: scaling each to unit variance
would blow up the directions in which the robot barely moves, which are
mostly sensor noise (on KUKA's validation folds, with the rule converged,
eight times the one-step velocity error). The readout sees the
standardised input itself beside the reservoir (the usual ESN readout): a
readout on h would chase W_in while it learns, and at 100 Hz the next state
differs from the current one by less than that drift. W_res and W_self are
random and fixed; W_res is sparse and scaled to a spectral radius below one
(the echo-state property). There is no output feedback, so prediction errors
never enter the reservoir. W_out has the Normal-Inverse-Gamma posterior of
:class:`~robomodel.learners.linear.BayesianLinearRegression`: the noise is
inferred, the predictive is a Student-t (eq. 12), and each update costs the
same however many samples came before (memory-less).

The study writes eq. 3 as r_{t+1} = -zeta r_t + g(...); we use the standard
leaky-integrator form of Jaeger et al. (2007), whose leak rate a in (0, 1]
keeps the state a convex combination of its past and the new activation.

Inputs are clipped to the range the model has learned from (``clip_inputs``):
a state outside every training trajectory then saturates the features
instead of extrapolating through them. On the KUKA trajectory that leaves
the training range most (7, outside it on seven inputs for a quarter to
almost half of its samples), this halves the one-step velocity error.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import ClassVar

import numpy as np
from scipy import sparse
from sklearn.base import BaseEstimator, RegressorMixin
from sklearn.utils.validation import check_is_fitted

from robomodel.errors import ConfigError, DataError, ModelError
from robomodel.learners._compiled import INPUT_LIMIT, pcesn_run, sanger_pass
from robomodel.learners._params import (
    RANDOM_STATE,
    Boolean,
    Columns,
    Constraints,
    Integer,
    Options,
    Real,
    check_params,
)
from robomodel.learners._validation import check_values, checked_predictions
from robomodel.learners.linear import NIGPosterior, student_t_std
from robomodel.saving import Saveable

__all__ = ["PCESN"]

ArrayOrSequences = np.ndarray | Sequence[np.ndarray]


def _as_sequences(X: ArrayOrSequences, name: str, width: int | None = None) -> list[np.ndarray]:
    """One (T, d) array or a list of them -> list of float64 2-D arrays, checked.

    Values must be finite and within the learners' bound (robomodel.learners._validation);
    otherwise a DataError names the array (``X``, or ``X[i]`` in a list), column and row.
    """
    single = isinstance(X, np.ndarray) and X.ndim <= 2
    seqs = [X] if single else list(X)
    if not seqs:
        raise ModelError(f"{name} is an empty list of sequences")
    out = []
    for i, seq in enumerate(seqs):
        arr = np.asarray(seq, dtype=np.float64)
        if arr.ndim == 1:
            arr = arr[:, None]
        if arr.ndim != 2 or arr.shape[0] == 0:
            raise ModelError(f"{name}[{i}] must be a non-empty 2-D array, got shape {arr.shape}")
        check_values(arr, name if single else f"{name}[{i}]")
        if width is not None and arr.shape[1] != width:
            raise ModelError(f"{name}[{i}] has {arr.shape[1]} columns, the model expects {width}")
        out.append(arr)
    return out


def _spectral_radius(W: np.ndarray) -> float:
    """Largest absolute eigenvalue; ARPACK for large matrices, LAPACK for small ones."""
    if W.shape[0] <= 64 or not np.any(W):
        return float(np.max(np.abs(np.linalg.eigvals(W)))) if W.size else 0.0
    from scipy.sparse.linalg import eigs

    v0 = np.ones(W.shape[0])  # a fixed start vector keeps ARPACK deterministic
    return float(np.abs(eigs(W, k=1, which="LM", v0=v0, return_eigenvectors=False)[0]))


class PCESN(Saveable, RegressorMixin, BaseEstimator):
    """PC-ESN++ sequence regressor (self-organised layer + leaky ESN + NIG readout).

    ``X`` is one sequence (T, d) or a list of sequences; the reservoir state is
    reset at the start of each. ``fit`` learns on sequences from scratch,
    ``partial_fit`` continues learning online from the current state,
    ``predict`` runs sequences with learning off, and ``reset`` / ``step``
    drive the network one sample at a time (a control loop).

    The defaults are those behind our tables, chosen on validation folds of
    the Baxter and KUKA data (benchmarks/validate_forward_dynamics.py) with
    ~10,000 updates/s on one core as a constraint on the size.

    Parameters
    ----------
    n_reservoir : int, default=300
        Number of reservoir units.
    density : float, default=0.1
        Fraction of non-zero recurrent weights.
    spectral_radius : float, default=0.5
        Largest absolute eigenvalue of W_res (< 1 for the echo-state property).
    leak_rate : float, default=0.3
        a in eq. 3; 1 is a plain ESN, smaller values keep a longer memory.
    input_scaling : float, default=0.05
        W_self entries are uniform in [-input_scaling, input_scaling].
    input_density : float, default=1.0
        Fraction of non-zero entries of W_self; below 1 each reservoir unit
        listens to a few self-organised units only.
    bias_scaling : float, default=0.2
        Reservoir biases are uniform in [-bias_scaling, bias_scaling].
    n_components : int or None, default=None
        Width of the self-organised layer (None: as many as inputs).
    hebbian_rate : float, default=1e-2
        eta_0 of the generalised Hebbian rule (0 freezes W_in at its start).
    hebbian_decay : float, default=1e4
        t_eta: the learning rate halves after this many samples.
    hebbian_epochs : int, default=1
        Passes of the Hebbian rule over the training inputs in :meth:`fit`, in a
        seeded random order, before the readout learns, with W_in then frozen for the readout's
        pass. The rule is unsupervised, so it can settle first; learning both
        at once (0) gives the readout features made with a W_in that moves
        under it, which cost a third more one-step error on Baxter's
        validation folds. :meth:`partial_fit` always learns both at once.
    hebbian_init : {"identity", "random"}, default="identity"
        Start of W_in: the identity (the rule then rotates it to the principal
        axes) or small random weights.
    prior_scale, a0, b0 : float
        Normal-Inverse-Gamma prior of the readout (see BayesianLinearRegression):
        weights ~ N(0, s2 prior_scale^2 I) (the study's V0 = I is prior_scale=1),
        noise variance ~ IG(a0, b0).
    clip_inputs : bool, default=True
        Clip each input to the range of the inputs learned from (widened by
        every ``fit`` and ``partial_fit``) before it enters the network.
    washout : int, default=0
        Samples at the start of each training sequence left out of the readout
        while the reservoir forgets its zero initial state.
    reservoir_inputs : sequence of int or None, default=None
        Input columns that drive the Hebbian layer and the reservoir (None:
        all); the readout always sees every input. Driving the reservoir with
        the exogenous inputs only (the torques) keeps its state exact when a
        model is rolled out on its own state predictions.
    readout_lags : int, default=0
        L: the readout also sees the last L standardised inputs, c_t = [1, u_t,
        u_{t-1} .. u_{t-L}, r_t] (ours, not the study's; 0 is the study's readout).
        Differences of successive states are velocities and accelerations the
        linear readout can then use directly (a sequence's first input stands in
        for the ones before it).
    random_state : int, default=0
        Seed of the fixed random weights.

    Attributes
    ----------
    W_in_ : (m, d_r) self-organised weights, d_r = len(reservoir_inputs_).
    W_res_ : (N, N) recurrent weights (dense).
    W_self_ : (N, m).  bias_ : (N,).
    input_mean_, input_scale_ : (d,) the frozen input standardisation.
    input_low_, input_high_ : (d,) the range of the inputs learned from.
    posterior_ : NIGPosterior of the readout.
    n_updates_ : int, samples the Hebbian layer has learned from (its clock).

    Examples
    --------
    >>> import numpy as np
    >>> from robomodel.learners import PCESN
    >>> u = np.sin(np.linspace(0, 20, 500))[:, None]
    >>> m = PCESN(n_reservoir=50).fit(u[:-1], u[1:])
    >>> m.predict(u[:-1]).shape
    (499, 1)
    """

    _parameter_constraints: ClassVar[Constraints] = {
        "n_reservoir": [Integer(1, None)],
        "density": [Real(0, 1, closed="right")],
        "spectral_radius": [Real(0, None)],
        "leak_rate": [Real(0, 1, closed="right")],
        "input_scaling": [Real(0, None)],
        "input_density": [Real(0, 1, closed="right")],
        "bias_scaling": [Real(0, None)],
        "n_components": [None, Integer(1, None)],
        "hebbian_rate": [Real(0, None)],
        "hebbian_decay": [Real(0, None, closed="neither")],
        "hebbian_epochs": [Integer(0, None)],
        "hebbian_init": [Options("identity", "random")],
        "prior_scale": [Real(0, None, closed="neither")],
        "a0": [Real(0, None, closed="neither")],
        "b0": [Real(0, None, closed="neither")],
        "clip_inputs": [Boolean()],
        "washout": [Integer(0, None)],
        "reservoir_inputs": [None, Columns(distinct=False)],  # and < n_features, at fit
        "readout_lags": [Integer(0, None)],
        "random_state": RANDOM_STATE,
    }

    def __init__(
        self,
        n_reservoir: int = 300,
        *,
        density: float = 0.1,
        spectral_radius: float = 0.5,
        leak_rate: float = 0.3,
        input_scaling: float = 0.05,
        input_density: float = 1.0,
        bias_scaling: float = 0.2,
        n_components: int | None = None,
        hebbian_rate: float = 1e-2,
        hebbian_decay: float = 1e4,
        hebbian_epochs: int = 1,
        hebbian_init: str = "identity",
        prior_scale: float = 1.0,
        a0: float = 1e-6,
        b0: float = 1e-6,
        clip_inputs: bool = True,
        washout: int = 0,
        reservoir_inputs: Sequence[int] | None = None,
        readout_lags: int = 0,
        random_state: int = 0,
    ) -> None:
        self.n_reservoir = n_reservoir
        self.density = density
        self.spectral_radius = spectral_radius
        self.leak_rate = leak_rate
        self.input_scaling = input_scaling
        self.input_density = input_density
        self.bias_scaling = bias_scaling
        self.n_components = n_components
        self.hebbian_rate = hebbian_rate
        self.hebbian_decay = hebbian_decay
        self.hebbian_epochs = hebbian_epochs
        self.hebbian_init = hebbian_init
        self.prior_scale = prior_scale
        self.a0 = a0
        self.b0 = b0
        self.clip_inputs = clip_inputs
        self.washout = washout
        self.reservoir_inputs = reservoir_inputs
        self.readout_lags = readout_lags
        self.random_state = random_state

    # ------------------------------------------------------------------ set-up
    def _initialise(self, seqs: list[np.ndarray], targets: list[np.ndarray]) -> None:
        """Draw the fixed weights and freeze the input statistics on the first data."""
        check_params(self)
        d = seqs[0].shape[1]
        cols = range(d) if self.reservoir_inputs is None else self.reservoir_inputs
        self.reservoir_inputs_ = np.asarray(cols, dtype=int)
        if self.reservoir_inputs_.size == 0 or not np.all(
            (0 <= self.reservoir_inputs_) & (self.reservoir_inputs_ < d)
        ):
            raise ConfigError(f"PCESN: reservoir_inputs must be column indices in 0..{d - 1}")
        d_in = self.reservoir_inputs_.size
        m = d_in if self.n_components is None else min(self.n_components, d_in)
        n = self.n_reservoir
        rng = np.random.default_rng(self.random_state)
        stacked = np.vstack(seqs)
        self.input_mean_ = stacked.mean(axis=0)
        scale = stacked.std(axis=0)
        self.input_scale_ = np.where(scale > 1e-12, scale, 1.0)
        if self.hebbian_init == "identity":
            self.W_in_ = np.eye(m, d_in)
        else:
            self.W_in_ = rng.normal(scale=1.0 / np.sqrt(d_in), size=(m, d_in))
        W = sparse.random(
            n, n, density=self.density, random_state=rng, data_rvs=lambda k: rng.uniform(-1, 1, k)
        ).toarray()
        radius = _spectral_radius(W)
        if radius > 0:
            W *= self.spectral_radius / radius
        # Dense: BLAS's product beats a sparse one at these sizes, and the readout's
        # covariance is (1 + d + N)^2 dense anyway, so this at most doubles the memory.
        self.W_res_ = W
        self.W_self_ = rng.uniform(-self.input_scaling, self.input_scaling, size=(n, m))
        if self.input_density < 1:
            self.W_self_ *= rng.random((n, m)) < self.input_density
        self.bias_ = rng.uniform(-self.bias_scaling, self.bias_scaling, size=n)
        self.n_features_in_ = d
        self.n_outputs_ = targets[0].shape[1]
        self.posterior_ = NIGPosterior.prior(
            1 + d * (1 + self.readout_lags) + n,
            self.n_outputs_,
            prior_scale=self.prior_scale,
            a0=self.a0,
            b0=self.b0,
        )
        self.n_updates_ = 0
        self.input_low_, self.input_high_ = stacked.min(axis=0), stacked.max(axis=0)
        self._state = np.zeros(n)
        self._history, self._fresh = np.zeros((self.readout_lags, d)), True

    def _after_load(self) -> None:
        # Files written before W_res was dense and before readout lags existed.
        if sparse.issparse(getattr(self, "W_res_", None)):
            self.W_res_ = self.W_res_.toarray()
        self.__dict__.setdefault("readout_lags", 0)
        if hasattr(self, "posterior_") and not hasattr(self, "_history"):
            self._history, self._fresh = np.zeros((0, self.n_features_in_)), True

    # --------------------------------------------------------------- the network
    def _run(self, U: np.ndarray, learn: bool, running: bool, where: str = "X") -> np.ndarray:
        """Readout features C (T, p) of raw inputs U (T, d).

        ``running``: continue the running state (reservoir state and lagged inputs),
        which the rows advance; otherwise start a sequence from a zero state. With
        ``learn`` the Hebbian layer learns from each row and the learned input range
        widens to it; otherwise inputs are clipped to that range (``clip_inputs``).
        One compiled call runs every row (robomodel.learners._compiled).
        """
        if running:
            r, history, fresh = self._state, self._history, self._fresh
        else:
            r, history, fresh = np.zeros(self.n_reservoir), np.zeros_like(self._history), True
        C = np.empty((U.shape[0], self.posterior_.mean.shape[0]))
        bad = pcesn_run(
            U, learn, self.hebbian_rate, self.hebbian_decay, self.n_updates_, self.clip_inputs,
            self.input_low_, self.input_high_, self.input_mean_, self.input_scale_,
            self.reservoir_inputs_, self.W_in_, self.W_res_, self.W_self_, self.bias_,
            self.leak_rate, r, history, fresh, C,
        )  # fmt: skip
        if bad >= 0:
            raise DataError(
                f"PCESN: this input lies more than {INPUT_LIMIT:.0e} standard deviations from "
                "the inputs' mean; its square overflows, so it cannot be learned from",
                field=where,
                row=bad,
            )
        if learn:
            self.n_updates_ += U.shape[0]
        if running:
            self._fresh = False
        return C

    def _features(self, U: np.ndarray, learn: bool, where: str = "X") -> np.ndarray:
        """Readout features c_t = [1, u_t, (lags), r_t] (T, p) of one sequence from its start."""
        return self._run(U, learn, running=False, where=where)

    # ------------------------------------------------------------------ learning
    def fit(self, X: ArrayOrSequences, y: ArrayOrSequences) -> PCESN:
        """Learn from scratch on one or more sequences; X (T, d), y (T, k) each.

        Trains the Hebbian layer for ``hebbian_epochs`` passes, runs the
        reservoir over the data, then computes the readout posterior in one
        batch, which equals absorbing the same samples one by one (with
        ``hebbian_epochs=0`` the whole fit equals :meth:`partial_fit`).
        """
        seqs, targets = self._check_xy(X, y, reset=True)
        self._initialise(seqs, targets)
        if self.hebbian_epochs > 0:
            V = np.vstack([(U - self.input_mean_) / self.input_scale_ for U in seqs])
            V = V[:, self.reservoir_inputs_]
            rng = np.random.default_rng([self.random_state, 1])
            rate = (self.hebbian_rate, self.hebbian_decay)
            for _ in range(self.hebbian_epochs):
                sanger_pass(self.W_in_, V[rng.permutation(len(V))], *rate, self.n_updates_)
                self.n_updates_ += len(V)
        learn = self.hebbian_epochs == 0
        design = np.vstack(
            [self._features(U, learn, f"X[{i}]")[self.washout :] for i, U in enumerate(seqs)]
        )
        Y_all = np.vstack([Y[self.washout :] for Y in targets])
        if design.shape[0] == 0:
            raise ModelError("PCESN.fit: every sequence is shorter than the washout")
        self.posterior_ = NIGPosterior.from_batch(
            design, Y_all, prior_scale=self.prior_scale, a0=self.a0, b0=self.b0
        )
        return self

    def partial_fit(self, X: ArrayOrSequences, y: ArrayOrSequences) -> PCESN:
        """Learn online, one sample at a time, continuing from the current state.

        A single array continues the running sequence (call :meth:`reset`
        first to start a new one); a list of sequences resets at each start.
        Each sample costs O(p^2) for p = 1 + d (1 + readout_lags) + n_reservoir
        readout features, whatever the number of samples seen.
        """
        first = not hasattr(self, "posterior_")
        seqs, targets = self._check_xy(X, y, reset=first)
        if first:
            self._initialise(seqs, targets)
        is_list = not (isinstance(X, np.ndarray) and X.ndim <= 2)
        post = self.posterior_
        for i, (U, Y) in enumerate(zip(seqs, targets, strict=True)):
            if is_list:
                self.reset()
            # The features do not depend on the readout: run the network over the
            # sequence, then the readout absorbs its rows one by one.
            post.absorb(self._run(U, learn=True, running=True, where=f"X[{i}]"), Y)
        return self

    # ---------------------------------------------------------------- prediction
    def predict(
        self, X: ArrayOrSequences, return_std: bool = False
    ) -> ArrayOrSequences | tuple[ArrayOrSequences, ArrayOrSequences]:
        """Predictions for each sequence (state reset at each start; no learning).

        Returns arrays shaped like the input: one (T, k) array, or a list.
        With ``return_std`` also the Student-t predictive standard deviation.
        """
        check_is_fitted(self, "posterior_")
        seqs = _as_sequences(X, "X", self.n_features_in_)
        means, stds = [], []
        for U in seqs:
            loc, scale2 = self.posterior_.predict(self._features(U, learn=False))
            means.append(checked_predictions(loc, "PCESN"))
            stds.append(student_t_std(scale2, self.posterior_.dof))
        single = isinstance(X, np.ndarray) and X.ndim <= 2
        if single:
            means, stds = means[0], stds[0]
        return (means, stds) if return_std else means

    def reset(self) -> None:
        """Zero the reservoir state and forget the lagged inputs (a new sequence starts)."""
        check_is_fitted(self, "posterior_")
        self._state = np.zeros(self.n_reservoir)
        self._fresh = True

    def step(self, x: np.ndarray) -> np.ndarray:
        """Advance the running state by one input x (d,) and predict (k,); no learning."""
        check_is_fitted(self, "posterior_")
        x = np.asarray(x, dtype=np.float64)
        if x.shape != (self.n_features_in_,):
            raise ModelError(f"step expects an input of shape ({self.n_features_in_},)")
        check_values(x[None], "x")  # a NaN would stay in the reservoir state for good
        out = self._run(x[None], learn=False, running=True)[0] @ self.posterior_.mean
        return checked_predictions(out[None], "PCESN")[0]

    @property
    def state(self) -> np.ndarray:
        """A copy of the running reservoir state (N,)."""
        check_is_fitted(self, "posterior_")
        return self._state.copy()

    # ---------------------------------------------------------------- validation
    def _check_xy(
        self, X: ArrayOrSequences, y: ArrayOrSequences, reset: bool
    ) -> tuple[list[np.ndarray], list[np.ndarray]]:
        width = None if reset else self.n_features_in_
        seqs = _as_sequences(X, "X", width)
        targets = _as_sequences(y, "y", None if reset else self.n_outputs_)
        if len(seqs) != len(targets):
            raise ModelError(f"{len(seqs)} input sequences but {len(targets)} target sequences")
        for i, (U, Y) in enumerate(zip(seqs, targets, strict=True)):
            if len(U) != len(Y):
                raise ModelError(f"sequence {i}: {len(U)} input rows but {len(Y)} target rows")
        return seqs, targets

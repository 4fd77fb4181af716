"""Peers from other libraries behind our learner API, so a study can run them beside ours.

``ReservoirPyESN`` is ReservoirPy's (0.4) leaky echo-state network: its
``Reservoir`` node, with its ``Ridge`` readout for a batch ``fit`` and its
``RLS`` readout for online ``partial_fit``. Inputs are standardised as for
PC-ESN++ and the readout sees [u_t, r_t], so the two differ only in what each
library contributes: no Hebbian layer, and ReservoirPy's readouts in place of
the Normal-Inverse-Gamma posterior.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import ClassVar

import numpy as np
from sklearn.base import BaseEstimator, RegressorMixin
from sklearn.utils.validation import check_is_fitted

from robomodel.errors import ModelError
from robomodel.learners._params import (
    RANDOM_STATE,
    ArrayLike,
    Constraints,
    Integer,
    Real,
    check_params,
)
from robomodel.learners._validation import check_values, checked_predictions
from robomodel.learners.reservoir import _as_sequences

__all__ = ["ReservoirPyESN"]


class ReservoirPyESN(RegressorMixin, BaseEstimator):
    """ReservoirPy's ESN as a sequence learner (``fit``, ``partial_fit``, ``reset``, ``step``).

    Parameters
    ----------
    n_reservoir, spectral_radius, leak_rate, input_scaling : reservoir settings,
        as for :class:`~robomodel.learners.PCESN` (ReservoirPy's ``units``,
        ``sr``, ``lr``, ``input_scaling``).
    ridge : float, default=1.0
        Ridge penalty of the readout; RLS starts from P = I / ridge, the same prior.
    random_state : int, default=0
    """

    _parameter_constraints: ClassVar[Constraints] = {
        "n_reservoir": [Integer(1, None)],
        "spectral_radius": [None, Real(0, None)],  # None: ReservoirPy does not rescale
        "leak_rate": [Real(0, 1, closed="right")],
        "input_scaling": [Real(0, None), ArrayLike(ndims=(1,), low=0)],  # or one per input
        "ridge": [Real(0, None)],
        "random_state": RANDOM_STATE,
    }

    def __init__(
        self,
        n_reservoir: int = 300,
        *,
        spectral_radius: float = 0.5,
        leak_rate: float = 0.3,
        input_scaling: float = 0.05,
        ridge: float = 1.0,
        random_state: int = 0,
    ) -> None:
        self.n_reservoir = n_reservoir
        self.spectral_radius = spectral_radius
        self.leak_rate = leak_rate
        self.input_scaling = input_scaling
        self.ridge = ridge
        self.random_state = random_state

    def _reservoir(self, d: int):
        from reservoirpy.nodes import Reservoir

        res = Reservoir(
            units=self.n_reservoir,
            sr=self.spectral_radius,
            lr=self.leak_rate,
            input_scaling=self.input_scaling,
            seed=self.random_state,
        )
        res.initialize(np.zeros((1, d)))
        return res

    def _states(self, U: np.ndarray) -> np.ndarray:
        """[u_t, r_t] along one sequence from a zero state."""
        Z = (U - self.input_mean_) / self.input_scale_
        self.reservoir_.reset()
        return np.hstack([Z, self.reservoir_.run(Z)])

    def _start(self, seqs: list[np.ndarray], k: int) -> None:
        stacked = np.vstack(seqs)
        self.input_mean_ = stacked.mean(axis=0)
        scale = stacked.std(axis=0)
        self.input_scale_ = np.where(scale > 1e-12, scale, 1.0)
        self.n_features_in_ = stacked.shape[1]
        self.n_outputs_ = k
        self.reservoir_ = self._reservoir(self.n_features_in_)

    def fit(self, X: np.ndarray | Sequence[np.ndarray], y) -> ReservoirPyESN:
        from reservoirpy.nodes import Ridge

        check_params(self)
        seqs, targets = _as_sequences(X, "X"), _as_sequences(y, "y")
        self._start(seqs, targets[0].shape[1])
        states = np.vstack([self._states(U) for U in seqs])
        self.readout_ = Ridge(ridge=self.ridge)
        self.readout_.fit(states, np.vstack(targets))
        self.reservoir_.reset()
        return self

    def partial_fit(self, X: np.ndarray, y: np.ndarray) -> ReservoirPyESN:
        """Online: one ``Reservoir.step`` and one ``RLS.partial_fit`` per sample."""
        from reservoirpy.nodes import RLS

        first = not hasattr(self, "reservoir_")
        if first:
            check_params(self)
        U, Y = _as_sequences(X, "X")[0], _as_sequences(y, "y")[0]
        if first:
            self._start([U], Y.shape[1])
            self.readout_ = RLS(alpha=1.0 / self.ridge)
        elif not hasattr(self.readout_, "partial_fit"):
            raise ModelError("ReservoirPyESN: partial_fit after a batch fit is not supported")
        for u, target in zip(U, Y, strict=True):
            z = (u - self.input_mean_) / self.input_scale_
            state = np.concatenate([z, self.reservoir_.step(z)])
            self.readout_.partial_fit(state[None, :], target[None, :])
        return self

    def predict(self, X):
        check_is_fitted(self, "readout_")
        single = isinstance(X, np.ndarray) and X.ndim <= 2
        out = [
            checked_predictions(np.asarray(self.readout_.run(self._states(U))), "ReservoirPyESN")
            for U in _as_sequences(X, "X")
        ]
        self.reservoir_.reset()
        return out[0] if single else out

    def reset(self) -> None:
        check_is_fitted(self, "readout_")
        self.reservoir_.reset()

    def step(self, x: np.ndarray) -> np.ndarray:
        check_is_fitted(self, "readout_")
        x = check_values(np.asarray(x, dtype=np.float64).reshape(1, -1), "x")[0]
        z = (x - self.input_mean_) / self.input_scale_
        state = np.concatenate([z, self.reservoir_.step(z)])
        return np.asarray(self.readout_.step(state)).ravel()

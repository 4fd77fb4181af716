"""Feedback-error learning (Kawato 1987): a feed-forward inverse model trained by the PD torque.

The torque is a PD feedback on the tracking error plus a feed-forward model of the
inverse dynamics evaluated on the *desired* motion,

    tau = tau_fb + tau_ff,   tau_fb = Kp e_p + Kd e_v,   tau_ff = f_w(q_d, dq_d, ddq_d),

and the feedback torque is the model's error signal: when f_w equals the inverse
dynamics along the reference, the plant follows it and tau_fb vanishes. No target
torque is ever measured.

- :class:`FeedbackErrorLearning`: f_w linear in a :class:`DynamicsBasis`,
  tau_ff,j = w_j^T phi_j, updated every control step by the normalised gradient step
  w_j <- w_j + eta tau_fb,j phi_j / (epsilon + ||phi_j||^2) (normalised LMS: the step
  does not depend on the scale of the basis functions);
- :class:`FeedbackErrorRegression`: any robomodel learner with ``partial_fit`` in the
  place of the network, trained on the pairs (x_d, f(x_d) + tau_fb), i.e. told to move
  its prediction by the feedback torque, in batches every ``update_every`` steps.

Both raise a DataError naming a NaN, inf or complex state or reference before they
compute or learn anything (a NaN would otherwise enter the weights for good; see
:mod:`robomodel.control.base`).
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from sklearn.base import clone

from robomodel.control.base import Reference, finite_inputs
from robomodel.control.dynamics_basis import DynamicsBasis
from robomodel.control.pd import PD
from robomodel.errors import ConfigError
from robomodel.types import OnlineLearner

__all__ = ["FeedbackErrorLearning", "FeedbackErrorRegression"]


def _pd(kp: float | Sequence[float], kd: float | Sequence[float], n: int) -> PD:
    return PD(kp, kd, n_joints=n)


class FeedbackErrorLearning:
    """PD plus a feed-forward network on the arm's trigonometric basis, learned online.

    Parameters
    ----------
    basis : the arm's :class:`DynamicsBasis` (or its name).
    kp, kd : the PD feedback gains (scalar or per joint).
    learning_rate : eta of the normalised gradient step, per control step (0 < eta < 2);
        the adaptation must stay slower than the PD loop (at 1 kHz, 0.002 is a time
        constant of about 0.5 s along an excited direction).
    epsilon : regulariser of the normalisation (units of ||phi||^2).

    Attributes
    ----------
    weights : per joint, w_j (``basis.sizes[j]``,).
    learning : ``observe`` updates the weights only while True.
    feedback, feedforward : the last step's tau_fb and tau_ff (n,).
    """

    def __init__(
        self,
        basis: DynamicsBasis | str,
        kp: float | Sequence[float],
        kd: float | Sequence[float],
        *,
        learning_rate: float = 0.002,
        epsilon: float = 1e-3,
    ) -> None:
        self.basis = DynamicsBasis(basis) if isinstance(basis, str) else basis
        if not 0 < learning_rate < 2:  # also refuses NaN
            raise ConfigError(f"learning_rate must be in (0, 2) (NLMS), got {learning_rate}")
        if not (np.isfinite(epsilon) and epsilon > 0):
            raise ConfigError(f"epsilon must be finite and positive, got {epsilon}")
        n = self.basis.n_joints
        self.pd = _pd(kp, kd, n)
        self.learning_rate, self.epsilon = float(learning_rate), float(epsilon)
        self.weights = [np.zeros(size) for size in self.basis.sizes]
        self.learning = True
        self.feedback = np.zeros(n)
        self.feedforward = np.zeros(n)
        self._phi: list[np.ndarray] | None = None

    def reset(self) -> None:
        """Start an episode; the weights are kept (they are what is learned)."""
        self._phi = None

    def __call__(self, t: float, state: np.ndarray, reference: Reference) -> np.ndarray:
        self._phi = None  # a refused step leaves observe nothing to learn from
        finite_inputs("FeedbackErrorLearning", state, reference, ("q", "dq", "ddq"))
        self._phi = self.basis(reference.q, reference.dq, reference.ddq)
        self.feedforward = np.array(
            [w @ phi for w, phi in zip(self.weights, self._phi, strict=True)]
        )
        self.feedback = self.pd(t, state, reference)
        return self.feedback + self.feedforward

    def observe(self, t: float, state: np.ndarray, reference: Reference) -> None:
        """The gradient step with the feedback torque of the step just taken."""
        if not self.learning or self._phi is None:
            return
        eta, eps = self.learning_rate, self.epsilon
        for j, phi in enumerate(self._phi):
            self.weights[j] += eta * self.feedback[j] * phi / (eps + phi @ phi)


class FeedbackErrorRegression:
    """PD plus a feed-forward robomodel learner, trained by feedback-error learning.

    Parameters
    ----------
    learner : a regressor with ``partial_fit(X, Y)`` and ``predict(X)`` on
        X = [q_d, dq_d, ddq_d] (3n columns), Y = tau (n columns); cloned, unfitted.
    kp, kd : the PD feedback gains.
    n_joints : n.
    update_every : control steps between two ``partial_fit`` calls (each gets that many
        samples): at 1 kHz, 20 means the model changes at 50 Hz.
    gain : the feedback torque's weight in the targets, x_d -> f(x_d) + gain * tau_fb.

    Attributes
    ----------
    model : the learner being trained (None until the first update).
    learning, feedback, feedforward : as in :class:`FeedbackErrorLearning`.
    """

    def __init__(
        self,
        learner: OnlineLearner,
        kp: float | Sequence[float],
        kd: float | Sequence[float],
        n_joints: int,
        *,
        update_every: int = 20,
        gain: float = 1.0,
    ) -> None:
        if not hasattr(learner, "partial_fit"):
            raise ConfigError(f"{type(learner).__name__} has no partial_fit (needed online)")
        if int(update_every) < 1:
            raise ConfigError(f"update_every must be >= 1, got {update_every}")
        if not (np.isfinite(gain) and gain > 0):
            raise ConfigError(f"gain must be finite and positive, got {gain}")
        self.learner = learner
        self.pd = _pd(kp, kd, n_joints)
        self.n_joints = int(n_joints)
        self.update_every, self.gain = int(update_every), float(gain)
        self.model: OnlineLearner | None = None
        self.learning = True
        self.feedback = np.zeros(n_joints)
        self.feedforward = np.zeros(n_joints)
        self._x: list[np.ndarray] = []
        self._y: list[np.ndarray] = []
        self._last_x: np.ndarray | None = None

    def reset(self) -> None:
        """Start an episode; the model is kept, unsent samples are dropped."""
        self._x, self._y, self._last_x = [], [], None

    def __call__(self, t: float, state: np.ndarray, reference: Reference) -> np.ndarray:
        self._last_x = None  # a refused step leaves observe nothing to learn from
        _, q_d, dq_d, ddq_d = finite_inputs(
            "FeedbackErrorRegression", state, reference, ("q", "dq", "ddq")
        )
        x = np.concatenate([q_d, dq_d, ddq_d])
        self._last_x = x
        if self.model is None:
            self.feedforward = np.zeros(self.n_joints)
        else:
            self.feedforward = np.asarray(self.model.predict(x[None]), dtype=np.float64)[0]
        self.feedback = self.pd(t, state, reference)
        return self.feedback + self.feedforward

    def observe(self, t: float, state: np.ndarray, reference: Reference) -> None:
        """Queue (x_d, tau_ff + gain tau_fb); every ``update_every`` samples, ``partial_fit``."""
        if not self.learning or self._last_x is None:
            return
        self._x.append(self._last_x)
        self._y.append(self.feedforward + self.gain * self.feedback)
        if len(self._x) >= self.update_every:
            if self.model is None:
                self.model = clone(self.learner)
            self.model.partial_fit(np.array(self._x), np.array(self._y))
            self._x, self._y = [], []

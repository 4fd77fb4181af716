"""Computed-torque control through a learned inverse-dynamics model.

    tau = f(q, dq, ddq_d + Kp e_p + Kd e_v),   Kp = w^2, Kd = 2 zeta w,

with f any fitted :class:`~robomodel.models.InverseDynamics` (or an object with
``predict_arrays(q, dq, ddq)``). With f the true inverse dynamics the error obeys
e'' + Kd e' + Kp e = 0; a learned f leaves what it misses to the feedback part.

A NaN, inf or complex state or reference raises a DataError naming it, and so does a
non-finite torque from the model (a learned model outside its data can return one):
this controller runs simulated episodes (see :mod:`robomodel.control.base`).
"""

from __future__ import annotations

import numpy as np

from robomodel.control.base import Reference, finite_inputs, positive
from robomodel.errors import ConfigError, DataError
from robomodel.types import InverseDynamicsLike

__all__ = ["LearnedComputedTorque"]


class LearnedComputedTorque:
    """Feedback linearisation through a learned model (``model.predict_arrays``).

    Parameters
    ----------
    model : a fitted inverse-dynamics model of the arm.
    n_joints : n.
    bandwidth_hz, damping : the error dynamics, Kp = (2 pi bandwidth)^2, Kd = 2 zeta w.
    """

    def __init__(
        self,
        model: InverseDynamicsLike,
        n_joints: int,
        bandwidth_hz: float = 5.0,
        damping: float = 1.0,
    ) -> None:
        bandwidth_hz, damping = positive("bandwidth_hz", bandwidth_hz), positive("damping", damping)
        if not hasattr(model, "predict_arrays"):
            raise ConfigError(f"{type(model).__name__} has no predict_arrays(q, dq, ddq)")
        w = 2 * np.pi * bandwidth_hz
        self.model, self.n_joints = model, int(n_joints)
        self.kp, self.kd = w**2, 2 * damping * w

    def reset(self) -> None:
        """No state."""

    def __call__(self, t: float, state: np.ndarray, reference: Reference) -> np.ndarray:
        state, q_d, dq_d, ddq_d = finite_inputs(
            "LearnedComputedTorque", state, reference, ("q", "dq", "ddq")
        )
        n = self.n_joints
        q, dq = state[:n], state[n:]
        command = ddq_d + self.kp * (q_d - q) + self.kd * (dq_d - dq)
        tau = np.asarray(self.model.predict_arrays(q, dq, command), dtype=np.float64)[0]
        if not np.isfinite(tau).all():
            raise DataError(
                f"LearnedComputedTorque: the model predicts a non-finite torque {tau} at t = {t}",
                field="tau",
            )
        return tau

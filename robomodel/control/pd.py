"""PD control, with optional gravity compensation, and computed-torque control.

PD:              tau = Kp (q_d - q) + Kd (dq_d - dq) [+ g(q)]
Computed torque: tau = M(q) (ddq_d + Kp e + Kd de) + C(q, dq) dq + g(q)

Computed torque with the true model makes the error obey e'' + Kd e' + Kp e = 0;
with a nominal model (a plant with friction or payload it does not know) the
PD part absorbs the mismatch.

Both run simulated episodes: a NaN, inf or complex state or reference raises
a :class:`~robomodel.errors.DataError` naming it (``state``, ``reference.q``,
...) rather than return a NaN torque (see :mod:`robomodel.control.base`).
Gains that are NaN, inf or negative are a ConfigError naming the parameter.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from robomodel.arrays import finite_array
from robomodel.control.base import Reference, finite_inputs, positive
from robomodel.errors import ConfigError, DataError
from robomodel.robots import Robot

__all__ = ["PD", "ComputedTorque"]


def _gains(value: float | Sequence[float], name: str, n: int) -> np.ndarray:
    try:
        arr = np.broadcast_to(_real(value, name), (n,)).copy()
    except ValueError as err:
        raise ConfigError(f"{name} must be a number or {n} numbers, got {value}") from err
    if not np.all(np.isfinite(arr)) or np.any(arr < 0):
        raise ConfigError(f"{name} must be finite and >= 0 per joint, got {value}")
    return arr


def _real(value: float | Sequence[float], name: str) -> np.ndarray:
    try:
        return finite_array(value, name)
    except DataError as err:
        raise ConfigError(f"{name} must be finite and >= 0 per joint, got {value}") from err


class PD:
    """Joint-space PD control; ``gravity`` adds g(q) of the given (nominal) robot.

    Parameters
    ----------
    kp, kd : gains (N m/rad, N m s/rad), a scalar or one per joint; finite and >= 0.
    gravity : a Robot whose gravity torques are added, or None for plain PD.

    Notes
    -----
    A NaN, inf or complex ``state``, ``reference.q`` or ``reference.dq`` raises a
    DataError naming it (PD runs simulated episodes: stopping with a named error is
    the safe outcome, a NaN torque is not).
    """

    def __init__(
        self,
        kp: float | Sequence[float],
        kd: float | Sequence[float],
        *,
        gravity: Robot | None = None,
        n_joints: int | None = None,
    ) -> None:
        n = n_joints or (gravity.n_joints if gravity is not None else np.size(kp))
        self.kp, self.kd = _gains(kp, "kp", n), _gains(kd, "kd", n)
        self.gravity = gravity

    @classmethod
    def tuned(cls, robot: Robot, bandwidth_hz: float = 2.0, damping: float = 1.0) -> PD:
        """Gains giving each joint the bandwidth at the neutral posture: Kp = w^2 M_jj."""
        bandwidth_hz, damping = positive("bandwidth_hz", bandwidth_hz), positive("damping", damping)
        inertia = np.diag(robot.mass_matrix(robot.neutral()))
        w = 2 * np.pi * bandwidth_hz
        return cls(w**2 * inertia, 2 * damping * w * inertia, gravity=robot)

    def reset(self) -> None:
        """PD has no state."""

    def __call__(self, t: float, state: np.ndarray, reference: Reference) -> np.ndarray:
        state, q_d, dq_d = finite_inputs("PD", state, reference)
        n = self.kp.size
        q, dq = state[:n], state[n:]
        tau = self.kp * (q_d - q) + self.kd * (dq_d - dq)
        if self.gravity is not None:
            tau = tau + self.gravity.gravity(q)
        return tau


class ComputedTorque:
    """Feedback linearisation through ``robot``'s rigid-body model, plus PD on the error.

    ``bandwidth_hz`` sets Kp = w^2 and Kd = 2 zeta w (w = 2 pi bandwidth) on
    every joint: the error decays like a critically damped oscillator. Both
    must be finite and > 0 (a ConfigError naming the parameter otherwise).

    A NaN, inf or complex ``state`` or reference raises a DataError naming it,
    as in :class:`PD`.
    """

    def __init__(self, robot: Robot, bandwidth_hz: float = 5.0, damping: float = 1.0) -> None:
        w = 2 * np.pi * positive("bandwidth_hz", bandwidth_hz)
        self.robot = robot
        self.kp, self.kd = w**2, 2 * positive("damping", damping) * w

    def reset(self) -> None:
        """Computed torque has no state."""

    def __call__(self, t: float, state: np.ndarray, reference: Reference) -> np.ndarray:
        state, q_d, dq_d, ddq_d = finite_inputs(
            "ComputedTorque", state, reference, ("q", "dq", "ddq")
        )
        n = self.robot.n_joints
        q, dq = state[:n], state[n:]
        command = ddq_d + self.kp * (q_d - q) + self.kd * (dq_d - dq)
        return self.robot.inverse_dynamics(q, dq, command)

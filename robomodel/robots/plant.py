"""A Plant: a Robot plus what a learner must discover and a controller cannot see.

The plant integrates

    M(q) ddq + C(q, dq) dq + g(q) = sat(tau) - tau_f(dq) + J(q)^T F(t, x, dx)

with sat the torque limits, tau_f = b dq + c tanh(dq / v_c) viscous and
(smoothed) Coulomb friction, F an external force at the end effector (a force
field, as in motor-adaptation experiments), and the rigid body possibly
carrying a payload from a given time. The torque is held constant over a step
(zero-order hold). What it returns are measurements: q and dq with Gaussian
sensor noise. There are no joint stops: the plant does not clip q.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Literal, Protocol

import numpy as np

from robomodel.arrays import finite_array
from robomodel.errors import ConfigError, DataError, ModelError
from robomodel.robots.robot import Robot

__all__ = ["ConstantForce", "ForceField", "Payload", "Plant", "ViscousForceField"]

Integrator = Literal["rk4", "semi-implicit-euler"]


class ForceField(Protocol):
    """A force (3,) in N on the end effector, from time, its position and its velocity."""

    def __call__(self, t: float, position: np.ndarray, velocity: np.ndarray) -> np.ndarray: ...


@dataclass(frozen=True)
class ConstantForce:
    """A constant force (N, base frame) on the end effector from time ``start`` (s)."""

    force: Sequence[float]
    start: float = 0.0

    def __call__(self, t: float, position: np.ndarray, velocity: np.ndarray) -> np.ndarray:
        return np.asarray(self.force, dtype=np.float64) if t >= self.start else np.zeros(3)


@dataclass(frozen=True)
class ViscousForceField:
    """F = B dx from time ``start``: a velocity-dependent field (N s/m).

    An antisymmetric B is the curl field of the motor-adaptation experiments
    (Shadmehr and Mussa-Ivaldi 1994 used [[-10.1, -11.2], [-11.2, 11.1]] and
    a curl of 13 N s/m in the horizontal plane). ``curl(b)`` builds one.
    """

    matrix: Sequence[Sequence[float]]
    start: float = 0.0

    @classmethod
    def curl(cls, strength: float = 13.0, start: float = 0.0) -> ViscousForceField:
        """A curl field of ``strength`` N s/m turning the hand's velocity about +z."""
        b = strength
        return cls(((0.0, b, 0.0), (-b, 0.0, 0.0), (0.0, 0.0, 0.0)), start)

    def __call__(self, t: float, position: np.ndarray, velocity: np.ndarray) -> np.ndarray:
        if t < self.start:
            return np.zeros(3)
        return np.asarray(self.matrix, dtype=np.float64) @ velocity


@dataclass(frozen=True)
class Payload:
    """A point mass (kg) at ``offset`` (m) in the end-effector frame, from time ``start`` (s)."""

    mass: float
    offset: Sequence[float] = (0.0, 0.0, 0.0)
    start: float = 0.0


class Plant:
    """A simulated robot with unmodelled effects; ``step(tau)`` advances it by ``dt``.

    Parameters
    ----------
    robot : the nominal rigid-body model (what a controller may know).
    dt : the integration step (s).
    integrator : ``"rk4"`` (classic fourth-order Runge-Kutta on (q, dq)) or
        ``"semi-implicit-euler"`` (dq += dt ddq, then q += dt dq).
    viscous, coulomb : friction coefficients b (N m s/rad) and c (N m), a
        scalar or one per joint.
    coulomb_velocity : v_c (rad/s), the smoothing of the Coulomb term.
    payload : a mass the robot picks up (hidden from the controller).
    force_field : an external force on the end effector.
    torque_limit : saturation of the commanded torque per joint (N m):
        ``"effort"`` takes the robot's effort limits, ``None`` none.
    q_noise, dq_noise : standard deviations of the measurement noise (rad, rad/s).
    seed : seeds the measurement noise.

    Examples
    --------
    >>> from robomodel.robots import Plant, load
    >>> plant = Plant(load("planar-2r"), dt=1e-3, viscous=0.1, seed=0)
    >>> q, dq = plant.reset([0.0, 0.0])
    >>> q, dq = plant.step([0.0, 0.0])
    >>> bool(dq[0] < 0)  # the arm starts to fall under gravity
    True
    """

    def __init__(
        self,
        robot: Robot,
        dt: float = 1e-3,
        *,
        integrator: Integrator = "rk4",
        viscous: float | Sequence[float] = 0.0,
        coulomb: float | Sequence[float] = 0.0,
        coulomb_velocity: float = 1e-2,
        payload: Payload | None = None,
        force_field: ForceField | None = None,
        torque_limit: Literal["effort"] | Sequence[float] | None = "effort",
        q_noise: float = 0.0,
        dq_noise: float = 0.0,
        seed: int | np.random.Generator | None = None,
    ) -> None:
        if not np.isfinite(dt) or dt <= 0:
            raise ConfigError(f"dt must be positive, got {dt}")
        if integrator not in ("rk4", "semi-implicit-euler"):
            raise ConfigError(
                f"integrator must be 'rk4' or 'semi-implicit-euler', not {integrator!r}"
            )
        n = robot.n_joints
        self.robot = robot
        self.dt = float(dt)
        self.integrator = integrator
        self.viscous = self._per_joint(viscous, "viscous", n)
        self.coulomb = self._per_joint(coulomb, "coulomb", n)
        if not (np.isfinite(coulomb_velocity) and coulomb_velocity > 0):
            raise ConfigError(f"coulomb_velocity must be positive, got {coulomb_velocity}")
        self.coulomb_velocity = float(coulomb_velocity)
        self.payload = payload
        self._loaded = (
            robot if payload is None else robot.with_payload(payload.mass, payload.offset)
        )
        self.force_field = force_field
        if isinstance(torque_limit, str):
            if torque_limit != "effort":
                raise ConfigError(
                    f"torque_limit must be 'effort', a sequence or None, not {torque_limit!r}"
                )
            torque_limit = robot.limits.effort
        self.torque_limit = (
            None
            if torque_limit is None
            else self._per_joint(torque_limit, "torque_limit", n, allow_inf=True)
        )
        self.q_noise = self._per_joint(q_noise, "q_noise", n)
        self.dq_noise = self._per_joint(dq_noise, "dq_noise", n)
        self._rng = np.random.default_rng(seed)
        self.t = 0.0
        self.q = robot.neutral()
        self.dq = np.zeros(n)
        self.applied_tau = np.zeros(n)

    @staticmethod
    def _per_joint(
        value: float | Sequence[float], name: str, n: int, allow_inf: bool = False
    ) -> np.ndarray:
        try:
            arr = np.broadcast_to(np.asarray(value, dtype=np.float64), (n,)).copy()
        except ValueError as err:
            raise ConfigError(f"{name} must be a number or {n} numbers, got {value}") from err
        if np.any(np.isnan(arr)) or np.any(arr < 0) or (not allow_inf and np.any(np.isinf(arr))):
            raise ConfigError(f"{name} must be >= 0 per joint, got {value}")
        return arr

    # -- the hidden model -------------------------------------------------------------------

    def body(self, t: float) -> Robot:
        """The rigid body at time t: the nominal robot, or the robot with its payload."""
        if self.payload is not None and t >= self.payload.start:
            return self._loaded
        return self.robot

    def friction(self, dq: np.ndarray) -> np.ndarray:
        """tau_f = b dq + c tanh(dq / v_c)."""
        return self.viscous * dq + self.coulomb * np.tanh(dq / self.coulomb_velocity)

    def external_torque(self, t: float, q: np.ndarray, dq: np.ndarray) -> np.ndarray:
        """J(q)^T F of the force field on the end effector (zero without one)."""
        if self.force_field is None:
            return np.zeros(self.robot.n_joints)
        J = self.robot.jacobian(q)[:3]
        force = self.force_field(t, self.robot.position(q), J @ dq)
        return J.T @ np.asarray(force, dtype=np.float64)

    def acceleration(self, t: float, q: np.ndarray, dq: np.ndarray, tau: np.ndarray) -> np.ndarray:
        """ddq of the true plant under the applied torque ``tau`` (already saturated)."""
        total = tau - self.friction(dq) + self.external_torque(t, q, dq)
        return self.body(t)._aba(q, dq, total)

    def saturate(self, tau: np.ndarray) -> np.ndarray:
        """The torque the motors deliver for a command ``tau``."""
        if self.torque_limit is None:
            return tau
        return np.clip(tau, -self.torque_limit, self.torque_limit)

    # -- simulation -------------------------------------------------------------------------

    def reset(
        self, q: Sequence[float] | None = None, dq: Sequence[float] | None = None, t: float = 0.0
    ) -> tuple[np.ndarray, np.ndarray]:
        """Put the plant at (q, dq) (default: neutral, at rest); returns the measurement."""
        n = self.robot.n_joints
        self.q = self._state(self.robot.neutral() if q is None else q, "q", n)
        self.dq = self._state(np.zeros(n) if dq is None else dq, "dq", n)
        if not np.isfinite(t):
            raise DataError(f"plant: the start time must be finite, got {t}", field="t")
        self.t = float(t)
        self.applied_tau = np.zeros(n)
        return self.measure()

    @staticmethod
    def _state(value: Sequence[float], name: str, n: int) -> np.ndarray:
        """``value`` as a new float64 array of n finite numbers: a DataError naming ``name``
        for NaN, inf or complex values, a ConfigError for the wrong length."""
        arr = np.array(finite_array(value, name, "plant"), dtype=np.float64)
        if arr.shape != (n,):
            raise ConfigError(f"{name} must be {n} finite numbers, got {value}")
        return arr

    def measure(self) -> tuple[np.ndarray, np.ndarray]:
        """(q, dq) as the sensors read them: the true state plus Gaussian noise."""
        n = self.robot.n_joints
        return (
            self.q + self.q_noise * self._rng.standard_normal(n),
            self.dq + self.dq_noise * self._rng.standard_normal(n),
        )

    def step(self, tau: Sequence[float]) -> tuple[np.ndarray, np.ndarray]:
        """Apply ``tau`` (N m) for ``dt`` seconds; returns the measured (q, dq).

        A simulator raises on a command it cannot apply (NaN, inf or complex
        ``tau``: a DataError naming ``tau``) and leaves its state unchanged; a
        diverged step is a ModelError.
        """
        command = self._state(tau, "tau", self.robot.n_joints)
        applied = self.saturate(command)
        t, q, dq, h = self.t, self.q, self.dq, self.dt
        if self.integrator == "rk4":
            a1 = self.acceleration(t, q, dq, applied)
            q2, dq2 = q + h / 2 * dq, dq + h / 2 * a1
            a2 = self.acceleration(t + h / 2, q2, dq2, applied)
            q3, dq3 = q + h / 2 * dq2, dq + h / 2 * a2
            a3 = self.acceleration(t + h / 2, q3, dq3, applied)
            q4, dq4 = q + h * dq3, dq + h * a3
            a4 = self.acceleration(t + h, q4, dq4, applied)
            q_next = q + h / 6 * (dq + 2 * dq2 + 2 * dq3 + dq4)
            dq_next = dq + h / 6 * (a1 + 2 * a2 + 2 * a3 + a4)
        else:
            dq_next = dq + h * self.acceleration(t, q, dq, applied)
            q_next = q + h * dq_next
        if not (np.all(np.isfinite(q_next)) and np.all(np.isfinite(dq_next))):
            raise ModelError(f"the simulation diverged at t = {t:.4f} s; reduce dt or the torque")
        self.q, self.dq, self.t, self.applied_tau = q_next, dq_next, t + h, applied
        return self.measure()

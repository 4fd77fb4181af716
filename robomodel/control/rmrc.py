r"""Resolved-motion-rate control (Whitney 1969) with learned or true models, and redundancy.

A goal attractor in the operational space is resolved into joint velocities through the
(pseudo-)inverse of the task Jacobian, a second task acts in the null space of the first
(Nakamura, Hanafusa and Yoshikawa 1987; Siciliano and Slotine 1991), and an inverse-dynamics
model turns the joint-velocity command into torques::

    nu_1 = dx_ref + Kp (x_ref - x),                        |nu_1| <= v_max
    qdot* = J_1^# nu_1 + (J_2 P_1)^# (nu_2 - J_2 J_1^# nu_1),  P_1 = I - J_1^+ J_1
    ddq*  = Kv (qdot* - dq) + Ki \int (qdot* - dq) dt
    tau   = ID(q, dq, ddq*)                                (+ a learned residual)

``#`` is the damped pseudo-inverse of :func:`damped_pinv`: exact (undamped) while the smallest
singular value of the Jacobian is above ``threshold``, damped below it with
``lambda^2 = (1 - (s_min / threshold)^2) lambda_max^2`` (Maciejewski and Klein 1988; Chiaverini
1997), so that the command stays bounded at a singularity. ``P_1`` is built from the exact
pseudo-inverse (the primary rows found by the SVD), so the secondary term never moves the
primary task, damped or not: ``J_1 (J_2 P_1)^# = 0``.

The Jacobian may come from the true Robot or from a learned
:class:`~robomodel.models.VelocityKinematics` (XCSF's or LWPR's local linear models give it);
the task position from the true forward kinematics (a measured hand position, as a camera or
a motion-capture system gives it) or from a learned
:class:`~robomodel.models.ForwardKinematics`; the torques from the true Robot or a learned
:class:`~robomodel.models.InverseDynamics`. The integral term of the velocity loop makes the
arm come to rest only where ``qdot* = 0``, i.e. at the goal, even with a biased dynamics
model.

The reference of these controllers is an :class:`OperationalReference` (a desired task
position and velocity), the operational counterpart of :class:`~robomodel.control.Reference`.

They run simulated reaching episodes: a NaN, inf or complex time, state or reference given to
``__call__``, or state or torque given to ``observe``, raises a DataError naming it before the
integral or an online model takes it in (see :mod:`robomodel.control.base`).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, NamedTuple, Protocol

import numpy as np
from scipy.signal import savgol_coeffs

from robomodel.arrays import finite_array
from robomodel.control.base import finite_inputs
from robomodel.control.references import PEAK_SPEED, minimum_jerk
from robomodel.errors import ConfigError, DataError, ModelError
from robomodel.robots import Robot
from robomodel.types import InverseDynamicsLike, Learner, OnlineLearner

if TYPE_CHECKING:
    from robomodel.models import ForwardKinematics, InverseDynamics, VelocityKinematics

# What RMRC turns a joint acceleration into torques with: the true robot, a fitted
# inverse-dynamics model, or a function (q, dq, ddq) -> tau.
Dynamics = Robot | InverseDynamicsLike | Callable[[np.ndarray, np.ndarray, np.ndarray], np.ndarray]

__all__ = [
    "RMRC",
    "AdaptiveRMRC",
    "BroydenKinematics",
    "JointTask",
    "LearnedKinematics",
    "MinimumJerkReference",
    "OnlineInverseDynamics",
    "OperationalReference",
    "RobotKinematics",
    "TaskKinematics",
    "damped_pinv",
    "null_space_projector",
    "prioritised_velocity",
]


class OperationalReference(NamedTuple):
    """Desired task position ``x`` (d,) in m and task velocity ``dx`` (d,) in m/s.

    A constant ``x`` with ``dx = 0`` is a goal (point-to-point reaching); a moving ``x`` with
    its ``dx`` is a path to follow (``dx`` is fed forward).
    """

    x: np.ndarray
    dx: np.ndarray

    @classmethod
    def goal(cls, x: Sequence[float]) -> OperationalReference:
        x = np.asarray(x, dtype=np.float64)
        return cls(x, np.zeros_like(x))


class MinimumJerkReference:
    r"""A straight minimum-jerk path of the task position from ``start`` to ``goal``, then the
    goal held (Flash and Hogan 1985)::

        x_d(t) = x_0 + (x_1 - x_0)(10 s^3 - 15 s^4 + 6 s^5),  s = min(t / T, 1),

    with its velocity ``dx_d`` fed forward, so that RMRC's attractor is
    ``nu = dx_d + Kp (x_d - x)``. Against a step goal (``nu = Kp (x_1 - x)`` at once, clipped
    at the attractor's speed limit) the commanded speeds rise from rest and the commanded
    accelerations stay small: the peak task speed is 1.875 d / T and the peak task
    acceleration 5.77 d / T^2 for a distance d, which keeps a learned inverse-dynamics model
    where its training data (motor babbling) went.

    Parameters
    ----------
    start, goal : task positions (d,) in m.
    duration : T, the movement time (s); the goal is held after it.
    """

    def __init__(self, start: Sequence[float], goal: Sequence[float], duration: float) -> None:
        self.start = np.asarray(start, dtype=np.float64)
        self.goal = np.asarray(goal, dtype=np.float64)
        if self.start.shape != self.goal.shape or self.start.ndim != 1:
            raise ConfigError(f"start {self.start.shape} and goal {self.goal.shape} disagree")
        self.duration = _positive("duration", duration)

    @property
    def peak_speed(self) -> float:
        """The largest task speed of the path (m/s)."""
        return PEAK_SPEED * float(np.linalg.norm(self.goal - self.start)) / self.duration

    def __call__(self, t: float, state: np.ndarray | None = None) -> OperationalReference:
        ref = minimum_jerk(self.start, self.goal, self.duration, t)
        return OperationalReference(ref.q, ref.dq)


# -- linear algebra ----------------------------------------------------------------------------


def damped_pinv(
    J: np.ndarray, threshold: float = 0.02, damping: float = 0.05
) -> tuple[np.ndarray, np.ndarray]:
    """The damped pseudo-inverse of J (m, n) and the row-space basis V_r (n, r) of J.

    ``J^# = V diag(s / (s^2 + lambda^2)) U^T`` with ``lambda^2 = 0`` when the smallest
    singular value ``s_min >= threshold``, else ``(1 - (s_min / threshold)^2) damping^2``.
    The rank r counts the singular values above ``1e-10 max(1, s_max)``.
    """
    U, s, Vt = np.linalg.svd(J, full_matrices=False)
    if s.size == 0:
        return np.zeros(J.shape[::-1]), np.zeros((J.shape[1], 0))
    s_min = s[-1]
    lam2 = 0.0 if s_min >= threshold else (1.0 - (s_min / threshold) ** 2) * damping**2
    keep = s > 1e-10 * max(1.0, s[0])
    inv = np.where(keep | (lam2 > 0), s / np.maximum(s**2 + lam2, 1e-300), 0.0)
    return (Vt.T * inv) @ U.T, Vt[keep].T


def null_space_projector(J: np.ndarray) -> np.ndarray:
    """P = I - J^+ J (n, n), with the exact pseudo-inverse: J P = 0 to rounding."""
    _, V = damped_pinv(J, threshold=0.0)
    return np.eye(J.shape[1]) - V @ V.T


def prioritised_velocity(
    J1: np.ndarray,
    nu1: np.ndarray,
    J2: np.ndarray | None = None,
    nu2: np.ndarray | None = None,
    threshold: float = 0.02,
    damping: float = 0.05,
) -> np.ndarray:
    """qdot = J1^# nu1 + (J2 P1)^# (nu2 - J2 J1^# nu1), P1 = I - J1^+ J1 (see the module)."""
    J1_pinv, V1 = damped_pinv(J1, threshold, damping)
    qdot = J1_pinv @ nu1
    if J2 is None or nu2 is None:
        return qdot
    P1 = np.eye(J1.shape[1]) - V1 @ V1.T
    J2P1 = J2 @ P1
    J2P1_pinv, _ = damped_pinv(J2P1, threshold, damping)
    # The secondary correction, projected once more: rounding in the SVD of J2 P1 leaves
    # components of size 1e-16 along the primary rows, which P1 removes.
    return qdot + P1 @ (J2P1_pinv @ (nu2 - J2 @ qdot))


# -- task models -------------------------------------------------------------------------------


class TaskKinematics(Protocol):
    """What RMRC needs of the primary task: its position x(q) (d,) and Jacobian J(q) (d, n)."""

    axes: tuple[int, ...]

    def position(self, q: np.ndarray) -> np.ndarray: ...

    def jacobian(self, q: np.ndarray) -> np.ndarray: ...


def _axes(axes: Sequence[int]) -> tuple[int, ...]:
    out = tuple(int(a) for a in axes)
    if not out or len(set(out)) != len(out) or any(a not in (0, 1, 2) for a in out):
        raise ConfigError(f"task axes must be distinct indices among 0, 1, 2 (x, y, z), got {axes}")
    return out


class RobotKinematics:
    """The true kinematics of ``robot``: end-effector position and linear Jacobian on ``axes``."""

    def __init__(self, robot: Robot, axes: Sequence[int] = (0, 1, 2)) -> None:
        self.robot = robot
        self.axes = _axes(axes)
        self._rows = list(self.axes)

    def position(self, q: np.ndarray) -> np.ndarray:
        return self.robot.position(q)[self._rows]

    def jacobian(self, q: np.ndarray) -> np.ndarray:
        return self.robot.jacobian(q)[self._rows]


class LearnedKinematics:
    """A learned Jacobian (``velocity``, a fitted VelocityKinematics) and task position.

    The position is the learned ``forward`` model (a fitted ForwardKinematics) where given,
    else the measured hand position, the forward kinematics of ``robot`` (a hand tracker).
    For an XCSF whose conditions see q (not dq) and whose linear models see dq, the Jacobian
    is read off the classifiers directly (:meth:`~robomodel.learners.xcsf.XCSF.jacobian_function`:
    the fitness-weighted mean of the matching classifiers' slopes, what
    ``VelocityKinematics.jacobian`` computes, about ten times faster); for any other learner
    it is ``VelocityKinematics.jacobian``.
    """

    def __init__(
        self,
        velocity: VelocityKinematics,
        *,
        forward: ForwardKinematics | None = None,
        robot: Robot | None = None,
        axes: Sequence[int] = (0, 1, 2),
    ) -> None:
        if forward is None and robot is None:
            raise ConfigError("LearnedKinematics needs a learned forward model or a robot")
        if not hasattr(velocity, "learner_"):
            raise ModelError("the velocity-kinematics model is not fitted")
        self.velocity, self.forward, self.robot = velocity, forward, robot
        self.axes = _axes(axes)
        self._rows = list(self.axes)
        self._slopes = _slope_jacobian(velocity.learner_, velocity.n_joints_)

    def position(self, q: np.ndarray) -> np.ndarray:
        if self.forward is not None:
            return self.forward.predict(q[None])[0][self._rows]
        return self.robot.position(q)[self._rows]

    def jacobian(self, q: np.ndarray) -> np.ndarray:
        J = self._slopes(q) if self._slopes is not None else self.velocity.jacobian(q)
        return J[self._rows]


class BroydenKinematics:
    r"""A task model whose Jacobian is corrected online from the measured hand motion.

    ``J(q) = J_0(q) + dJ``, with ``J_0`` the wrapped model (a learned Jacobian) and ``dJ`` a
    correction updated by Broyden's rank-one secant rule (Broyden 1965), as in uncalibrated
    visual servoing (Hosoda and Asada 1994; Jagersand, Fuentes and Nelson 1997): every
    ``every`` calls of :meth:`position`, with the joint step ``Dq`` and the measured task
    step ``Dx`` since the last update,

        dJ <- dJ + alpha (Dx - J(q_mid) Dq) Dq^T / (Dq^T Dq)     if |Dq| > min_step,

    so that the corrected Jacobian maps the step it has just seen onto the motion measured.
    ``min_step`` keeps the sensor noise of q out of the secant. :meth:`reset` (called by
    :meth:`RMRC.reset`) clears the correction: it is local to one movement.

    Why: a learned Jacobian 20-40 % off is enough for the primary task alone (the loop gain
    ``J J_0^+`` stays positive definite), but with a compatible secondary task the resolved
    velocity is that of the extended Jacobian ``[J_0; J_2]^{-1}``, and ``J [J_0; J_2]^{-1}``
    can have eigenvalues of negative real part: the hand is then driven away from the goal.
    The secant update makes ``J_0 + dJ`` agree with the true Jacobian along the directions
    the arm moves, null-space motion included.
    """

    def __init__(
        self, base: TaskKinematics, *, alpha: float = 0.5, every: int = 10, min_step: float = 2e-3
    ) -> None:
        if not 0 < float(alpha) <= 1:
            raise ConfigError(f"alpha must be in (0, 1], got {alpha}")
        if int(every) < 1:
            raise ConfigError(f"every must be >= 1, got {every}")
        self.base, self.alpha, self.every = base, float(alpha), int(every)
        self.min_step = _positive("min_step", min_step)
        self.axes = base.axes
        self.reset()

    def reset(self) -> None:
        """Forget the correction (a new movement)."""
        self.correction: np.ndarray | None = None
        self._last: tuple[np.ndarray, np.ndarray] | None = None
        self._calls = 0
        self.n_updates = 0

    def position(self, q: np.ndarray) -> np.ndarray:
        """The task position of the wrapped model; records the step for the secant update."""
        x = self.base.position(q)
        if self.correction is None:
            self.correction = np.zeros((x.size, q.size))
        self._calls += 1
        if self._last is None:
            self._last = (q.copy(), x.copy())
        elif self._calls % self.every == 0:
            q0, x0 = self._last
            dq, dx = q - q0, x - x0
            if np.linalg.norm(dq) > self.min_step:
                J = self.base.jacobian(0.5 * (q + q0)) + self.correction
                self.correction += self.alpha * np.outer(dx - J @ dq, dq) / (dq @ dq)
                self.n_updates += 1
            self._last = (q.copy(), x.copy())
        return x

    def jacobian(self, q: np.ndarray) -> np.ndarray:
        J = self.base.jacobian(q)
        return J if self.correction is None else J + self.correction


def _slope_jacobian(learner: Learner, n: int) -> Callable[[np.ndarray], np.ndarray] | None:
    """J(q) from a learner's local linear models on dq (XCSF's ``jacobian_function``), else None.

    None where the learner has no such read-out or cannot give it exactly (its conditions see
    dq, or its linear models do not): ``VelocityKinematics.jacobian`` is then used.
    """
    make = getattr(learner, "jacobian_function", None)
    if make is None:
        return None
    try:
        jacobian = make(range(n, 2 * n))  # inputs [q, dq]: the slopes on dq
    except ConfigError:
        return None
    dq = np.zeros(n)  # J does not depend on dq's values

    def jacobian_at(q: np.ndarray) -> np.ndarray:
        return jacobian(np.concatenate([q, dq]))

    return jacobian_at


@dataclass(frozen=True)
class JointTask:
    """A secondary task linear in the joints: value A q (k,), Jacobian A (k, n), goal (k,).

    :meth:`joints` holds some joints at values; :meth:`planar_orientation` holds the hand
    angle of a planar arm (the sum of its joint angles).
    """

    matrix: np.ndarray
    goal: np.ndarray
    name: str = "joint"

    def __post_init__(self) -> None:
        A, g = np.atleast_2d(np.asarray(self.matrix, float)), np.atleast_1d(np.asarray(self.goal))
        if A.shape[0] != g.shape[0] or not (np.all(np.isfinite(A)) and np.all(np.isfinite(g))):
            raise ConfigError(f"task {self.name!r}: matrix {A.shape} and goal {g.shape} disagree")
        object.__setattr__(self, "matrix", A)
        object.__setattr__(self, "goal", g.astype(np.float64))

    @classmethod
    def joints(cls, n: int, indices: Sequence[int], values: Sequence[float]) -> JointTask:
        if any(not 0 <= i < n for i in indices):
            raise ConfigError(f"joint indices {list(indices)} out of range for {n} joints")
        return cls(np.eye(n)[list(indices)], np.asarray(values, float), f"joints{list(indices)}")

    @classmethod
    def planar_orientation(cls, n: int, angle: float) -> JointTask:
        return cls(np.ones((1, n)), np.array([angle]), "hand-orientation")

    def value(self, q: np.ndarray) -> np.ndarray:
        return self.matrix @ q

    def error(self, q: np.ndarray) -> np.ndarray:
        return self.goal - self.matrix @ q


# -- dynamics ----------------------------------------------------------------------------------


def _dynamics(model: Dynamics) -> Callable[[np.ndarray, np.ndarray, np.ndarray], np.ndarray]:
    if isinstance(model, Robot):
        return model.inverse_dynamics
    if hasattr(model, "predict_arrays"):
        return lambda q, dq, ddq: model.predict_arrays(q[None], dq[None], ddq[None])[0]
    if callable(model):
        return model
    raise ConfigError(
        "dynamics must be a Robot, an inverse-dynamics model (predict_arrays) or a callable "
        f"(q, dq, ddq) -> tau, got {type(model).__name__}"
    )


def _positive(name: str, value: float, allow_zero: bool = False) -> float:
    value = float(value)
    if not np.isfinite(value) or value < 0 or (value == 0 and not allow_zero):
        raise ConfigError(f"{name} must be {'>= 0' if allow_zero else 'positive'}, got {value}")
    return value


class RMRC:
    """Resolved-motion-rate control with an optional secondary task (see the module).

    Parameters
    ----------
    kinematics : the primary task (:class:`RobotKinematics` or :class:`LearnedKinematics`).
    dynamics : a Robot, a fitted inverse-dynamics model or a callable (q, dq, ddq) -> tau.
    secondary : a :class:`JointTask` in the null space of the primary, or None.
    kp : gain of the operational attractor (1/s).
    k_secondary : gain of the secondary attractor (1/s).
    kv, ki : gains of the joint-velocity loop (1/s, 1/s^2); the defaults put its poles at
        -10 and -30 1/s.
    max_speed : the attractor's task speed is clipped to this norm (m/s).
    max_joint_speed : qdot* is scaled down to at most this per joint (rad/s).
    threshold, damping : of :func:`damped_pinv` (singular value below which damping starts,
        and the largest damping lambda_max).
    torque_limit : per-joint saturation of the output torque (N m; a number, a sequence or
        None: unlimited). Where a joint saturates in the direction its velocity error pushes,
        that joint's integral is not advanced on that step (conditional integration, the
        clamping anti-wind-up of Astrom and Hagglund): the integral cannot wind up while the
        motor cannot deliver, and the arm does not overshoot when the torque comes back
        within the limit. Set it to the plant's limits (``Plant.torque_limit``).
    anti_windup : False integrates regardless of saturation (for comparison).

    Attributes
    ----------
    last : dict of the last step's x, nu, qdot (for logging).
    """

    def __init__(
        self,
        kinematics: TaskKinematics,
        dynamics: Dynamics,
        *,
        secondary: JointTask | None = None,
        kp: float = 5.0,
        k_secondary: float = 5.0,
        kv: float = 40.0,
        ki: float = 300.0,
        max_speed: float = 0.5,
        max_joint_speed: float = 3.0,
        threshold: float = 0.02,
        damping: float = 0.05,
        torque_limit: Sequence[float] | float | None = None,
        anti_windup: bool = True,
    ) -> None:
        self.kinematics = kinematics
        self.dynamics = dynamics
        self._id = _dynamics(dynamics)
        self.secondary = secondary
        self.kp = _positive("kp", kp)
        self.k_secondary = _positive("k_secondary", k_secondary, allow_zero=True)
        self.kv = _positive("kv", kv)
        self.ki = _positive("ki", ki, allow_zero=True)
        self.max_speed = _positive("max_speed", max_speed)
        self.max_joint_speed = _positive("max_joint_speed", max_joint_speed)
        self.threshold = _positive("threshold", threshold, allow_zero=True)
        self.damping = _positive("damping", damping, allow_zero=True)
        if torque_limit is not None:
            limit = np.atleast_1d(np.asarray(torque_limit, dtype=np.float64))
            if limit.ndim != 1 or np.any(~(limit > 0)):
                raise ConfigError(f"torque_limit must be positive per joint, got {torque_limit}")
            torque_limit = limit
        self.torque_limit = torque_limit
        self.anti_windup = bool(anti_windup)
        self.reset()

    def reset(self) -> None:
        """Clear the integral of the velocity loop (and the buffer of an online model)."""
        if hasattr(self.dynamics, "observe") and hasattr(self.dynamics, "reset"):
            self.dynamics.reset()
        if hasattr(self.kinematics, "reset"):
            self.kinematics.reset()
        self._integral: np.ndarray | None = None
        self._t_last: float | None = None
        self._error = np.zeros(0)
        self.last: dict[str, np.ndarray] = {}

    def joint_velocity(self, q: np.ndarray, reference: OperationalReference) -> np.ndarray:
        """qdot* of the prioritised attractors at q."""
        x = self.kinematics.position(q)
        nu1 = np.asarray(reference.dx, float) + self.kp * (np.asarray(reference.x, float) - x)
        speed = np.linalg.norm(nu1)
        if speed > self.max_speed:
            nu1 *= self.max_speed / speed
        J1 = self.kinematics.jacobian(q)
        if self.secondary is not None:
            J2 = self.secondary.matrix
            nu2 = self.k_secondary * self.secondary.error(q)
            qdot = prioritised_velocity(J1, nu1, J2, nu2, self.threshold, self.damping)
        else:
            qdot = prioritised_velocity(J1, nu1, threshold=self.threshold, damping=self.damping)
        peak = np.max(np.abs(qdot))
        if peak > self.max_joint_speed:
            qdot *= self.max_joint_speed / peak
        self.last = {"x": x, "nu": nu1, "qdot": qdot}
        return qdot

    def command(self, t: float, q: np.ndarray, dq: np.ndarray, reference) -> np.ndarray:
        """ddq* of the velocity loop (advances its integral)."""
        error = self.joint_velocity(q, reference) - dq
        self._step = np.zeros_like(q)
        if self._integral is None:
            self._integral = np.zeros_like(q)
        elif self._t_last is not None and t > self._t_last:
            self._step = error * (t - self._t_last)
            self._integral += self._step
        self._t_last = t
        self._error = error
        return self.kv * error + self.ki * self._integral

    def torque(self, q: np.ndarray, dq: np.ndarray, ddq: np.ndarray) -> np.ndarray:
        """The torque that realises ddq at (q, dq), before saturation."""
        return np.asarray(self._id(q, dq, ddq), dtype=np.float64)

    def _saturate(self, tau: np.ndarray) -> np.ndarray:
        """Clip tau to the limit; undo this step's integral where it winds up a saturation."""
        if self.torque_limit is None:
            return tau
        limit = np.broadcast_to(self.torque_limit, tau.shape)
        saturated = np.abs(tau) >= limit
        if self.anti_windup and saturated.any():
            winding = saturated & (np.sign(self._error) == np.sign(tau))
            self._integral[winding] -= self._step[winding]
        return np.clip(tau, -limit, limit)

    def __call__(self, t: float, state: np.ndarray, reference: OperationalReference) -> np.ndarray:
        if not np.isfinite(t):
            raise DataError(f"RMRC: the time must be finite, got {t}", field="t")
        state, _, _ = finite_inputs("RMRC", state, reference, ("x", "dx"))
        n = state.size // 2
        q, dq = state[:n], state[n:]
        return self._saturate(self.torque(q, dq, self.command(t, q, dq, reference)))

    def observe(self, t: float, state: np.ndarray, tau: np.ndarray) -> None:
        """Pass a control step (measured state, applied torque) to a dynamics model that learns
        online (one with ``observe``); a no-op for a fixed model."""
        if hasattr(self.dynamics, "observe"):
            self.dynamics.observe(t, state, tau)


class _AccelerationSamples:
    """Every ``every``-th control step, the step at the centre of the last ``window`` with its
    acceleration: a Savitzky-Golay derivative (order 2, period ``dt``) of the measured dq over
    the window, so that the learning targets do not differentiate raw sensor noise."""

    def __init__(self, dt: float, every: int, window: int) -> None:
        if int(every) < 1:
            raise ConfigError(f"learn_every must be >= 1, got {every}")
        if int(window) < 5 or int(window) % 2 == 0:
            raise ConfigError(f"window must be odd and >= 5, got {window}")
        self.dt, self.every, self.window = _positive("dt", dt), int(every), int(window)
        self._coeffs = savgol_coeffs(self.window, 2, deriv=1, delta=self.dt, use="dot")
        self.clear()

    def clear(self) -> None:
        self._buffer: list[tuple[np.ndarray, np.ndarray]] = []
        self._steps = 0

    def push(self, state: np.ndarray, tau: np.ndarray):
        """Record one step; returns (q, dq, ddq, tau) of the window's centre when one is due.

        A NaN, inf or complex state or torque is a DataError (it would be learned)."""
        state = np.array(finite_array(state, "state", "observe"), dtype=np.float64)
        tau = np.array(finite_array(tau, "tau", "observe"), dtype=np.float64)
        self._buffer.append((state, tau))
        if len(self._buffer) > self.window:
            del self._buffer[0]
        self._steps += 1
        if len(self._buffer) < self.window or self._steps % self.every:
            return None
        n = state.size // 2
        states = np.array([s for s, _ in self._buffer])
        centre, tau_c = self._buffer[self.window // 2]
        return centre[:n], centre[n:], self._coeffs @ states[:, n:], tau_c


class OnlineInverseDynamics:
    """A fitted inverse-dynamics model that keeps learning on the controller's own motions.

    Learning where one acts: a model fitted on motor babbling is asked, in closed loop, for the
    velocities and accelerations the controller commands, which babbling may never have
    visited. ``observe(t, state, tau)`` (called by :meth:`RMRC.observe` after every step) feeds
    every ``learn_every``-th step, with its Savitzky-Golay acceleration over ``window`` steps of
    period ``dt``, to the learner's ``partial_fit``:

        x = [q, dq, ddq],   y = tau  (or tau - RNEA_nominal for a ResidualInverseDynamics)

    where tau is the torque the motors applied (after saturation). ``learning = False``
    freezes the model (a test phase).

    Parameters
    ----------
    model : a fitted :class:`~robomodel.models.InverseDynamics` (or residual) whose learner has
        ``partial_fit`` (LWPR, I-SSGPR, RLS, MLP, or any of them behind
        :class:`~robomodel.learners.Standardised`).
    dt, learn_every, window : as above (s, steps, steps; window odd).
    """

    def __init__(
        self,
        model: InverseDynamics,
        *,
        dt: float = 1e-3,
        learn_every: int = 10,
        window: int = 21,
    ) -> None:
        learner = getattr(model, "learner_", None)
        if learner is None:
            raise ModelError("the inverse-dynamics model is not fitted")
        if not hasattr(learner, "partial_fit"):
            raise ConfigError(
                f"{type(learner).__name__} has no partial_fit: it cannot learn online"
            )
        self.model = model
        self.samples = _AccelerationSamples(dt, learn_every, window)
        self.learning = True
        self.n_updates = 0

    def __call__(self, q: np.ndarray, dq: np.ndarray, ddq: np.ndarray) -> np.ndarray:
        return self.model.predict_arrays(q[None], dq[None], ddq[None])[0]

    def reset(self) -> None:
        """Start a new trial: the buffer is cleared (the model stays)."""
        self.samples.clear()

    def observe(self, t: float, state: np.ndarray, tau: np.ndarray) -> None:
        """Record one control step; learn from the centre of the window when one is due."""
        if not self.learning:
            return
        sample = self.samples.push(state, tau)
        if sample is None:
            return
        q, dq, ddq, tau_c = (v[None] for v in sample)
        target = self.model._targets(q, dq, ddq, tau_c)
        self.model.learner_.partial_fit(np.hstack([q, dq, ddq]), target)
        self.n_updates += 1


class AdaptiveRMRC(RMRC):
    """RMRC whose torques add a residual r(q, dq) learned online from what ``dynamics`` misses.

    ``observe(t, state, tau)`` records the measured state and the torque the motors applied;
    every ``learn_every`` steps the sample at the centre of the last ``window`` records gets
    its acceleration from a Savitzky-Golay derivative (order 2) of dq over the window
    (sampling period ``dt``), and ``learner.partial_fit`` learns

        r(q, dq) = tau - ID(q, dq, ddq)

    (friction, a payload, a force field at the hand: whatever the nominal model ``dynamics``
    does not know). Inputs are [q, dq] divided by ``input_scale`` (rad, rad/s). The torque is
    ``ID(q, dq, ddq*) + r(q, dq)``: the residual learns the field over trials and, when the
    field is switched off, keeps compensating for a while (the after-effect).
    """

    def __init__(
        self,
        kinematics: TaskKinematics,
        dynamics: Dynamics,
        learner: OnlineLearner,
        *,
        dt: float = 1e-3,
        learn_every: int = 10,
        window: int = 21,
        input_scale: Sequence[float] | float = 1.0,
        **rmrc: Any,
    ) -> None:
        if not hasattr(learner, "partial_fit"):
            raise ConfigError(
                f"{type(learner).__name__} has no partial_fit: it cannot learn online"
            )
        self.learner = learner
        self.samples = _AccelerationSamples(dt, learn_every, window)
        self.dt, self.learn_every, self.window = self.samples.dt, int(learn_every), int(window)
        self.input_scale = input_scale
        self._trained = False
        self.n_updates = 0
        super().__init__(kinematics, dynamics, **rmrc)

    def reset(self) -> None:
        """Clear the integral and the observation buffer (the learned residual stays)."""
        super().reset()
        self.samples.clear()

    def _features(self, q: np.ndarray, dq: np.ndarray) -> np.ndarray:
        return (np.concatenate([q, dq]) / self.input_scale)[None]

    def residual(self, q: np.ndarray, dq: np.ndarray) -> np.ndarray:
        """The learned torque r(q, dq) (zero before the first update)."""
        if not self._trained:
            return np.zeros(q.size)
        return np.asarray(self.learner.predict(self._features(q, dq)), float).reshape(-1)

    def torque(self, q: np.ndarray, dq: np.ndarray, ddq: np.ndarray) -> np.ndarray:
        return super().torque(q, dq, ddq) + self.residual(q, dq)

    def observe(self, t: float, state: np.ndarray, tau: np.ndarray) -> None:
        """Record one control step: the measured state and the applied torque."""
        sample = self.samples.push(state, tau)
        if sample is None:
            return
        q, dq, ddq, tau_c = sample
        target = tau_c - self._id(q, dq, ddq)
        self.learner.partial_fit(self._features(q, dq), target[None])
        self._trained = True
        self.n_updates += 1

"""Joint-space trajectory tracking on an arm whose dynamics the controller does not know.

The task of the intelligent-control study (2R and 3R arms, unknown parameters):
a :class:`~robomodel.robots.Plant` (the study's ``planar-2r``, ``planar-3r`` and
``anthropomorphic-3r``, or any robot: a registry name or a URDF) with viscous and
Coulomb friction the controller cannot see, torque limits, and a desired joint
trajectory q_d(t) with its velocity and acceleration. Control runs at ``1 / dt``
= 1 kHz by default: one call of the controller per step, torque held over the
step (zero-order hold), the plant integrated by fourth-order Runge-Kutta.

Trajectories come from two families, so that what is learned on one can be
tested on shapes never seen:

- ``train``: sums of two sinusoids per joint,
  q_d,j(t) = c_j + sum_k A_jk sin(2 pi f_jk t + phi_jk), f in [0.2, 0.6] Hz;
- ``unseen``: cubic splines through random via points every 0.5 s, at rest at
  both ends.

Every episode starts off the reference, q(0) = q_d(0) + dq0 and
dq(0) = dq_d(0) + dv0 (|dq0| in [0.05, 0.15] rad, |dv0| <= 0.5 rad/s per joint),
drawn with the trajectory. The study's measure is the integrated error

    E = int_0^T sum_j (|e_p,j(t)| + |e_v,j(t)|) dt,   e_p = q_d - q, e_v = dq_d - dq,

reported with the RMS position error, the RMS and peak applied torque and the
mechanical energy int sum_j |tau_j dq_j| dt (:meth:`TrackingEnv.metrics`).
"""

from __future__ import annotations

import zlib
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any, ClassVar

import gymnasium as gym
import numpy as np
from scipy.interpolate import CubicSpline

from robomodel.errors import ConfigError
from robomodel.robots import Plant, Robot, require_dynamics, resolve
from robomodel.types import Reference

__all__ = [
    "ARMS",
    "CENTRES",
    "FAMILIES",
    "FRICTION",
    "DesiredTrajectory",
    "Episode",
    "TrackingEnv",
    "centre",
    "desired_trajectory",
    "friction",
]

FAMILIES = ("train", "unseen")

# The study's own constants for the arms it was tuned on; any other robot (a registry name
# or a URDF) gets the defaults that centre() and friction() derive from its model.
# Postures the trajectories move about: away from singular, stretched-out poses, and with
# gravity loading every joint (planar arms hang along -y at q_1 = -pi/2).
CENTRES = {
    "planar-2r": (-0.8, 0.9),
    "planar-3r": (-0.8, 0.8, 0.6),
    "anthropomorphic-3r": (0.0, 0.5, -0.8),
}
# Hidden friction, per joint: viscous b (N m s/rad) and Coulomb c (N m).
FRICTION = {
    "planar-2r": ((0.3, 0.2), (0.3, 0.2)),
    "planar-3r": ((0.3, 0.2, 0.1), (0.3, 0.2, 0.1)),
    "anthropomorphic-3r": ((0.4, 0.4, 0.2), (0.4, 0.4, 0.2)),
}
# The arms with the study's own constants (every robot can be tracked).
ARMS = tuple(CENTRES)
# Friction of a robot without its own: this fraction of each joint's effort limit (the
# tuned arms have 1-4 %; an industrial arm's big joints, 330 N m on a UR10, would have
# several N m at 2 %), or FRICTION_UNLIMITED where the URDF gives no limit.
FRICTION_FRACTION = 0.01
FRICTION_UNLIMITED = 0.1


def centre(robot: Robot) -> tuple[float, ...]:
    """The posture the trajectories of ``robot`` move about (rad).

    :data:`CENTRES` for the study's arms; for any other robot the middle of each joint's
    limits, c_j = (lower_j + upper_j) / 2 (0 for a joint without limits).
    """
    if robot.name in CENTRES:
        return CENTRES[robot.name]
    limits = robot.limits
    finite = np.isfinite(limits.lower) & np.isfinite(limits.upper)
    return tuple(float(c) for c in np.where(finite, (limits.lower + limits.upper) / 2, 0.0))


def friction(robot: Robot) -> tuple[tuple[float, ...], tuple[float, ...]]:
    """Hidden viscous b (N m s/rad) and Coulomb c (N m) friction per joint of ``robot``.

    :data:`FRICTION` for the study's arms; for any other robot
    b_j = c_j = FRICTION_FRACTION * tau_max,j (FRICTION_UNLIMITED without an effort limit).
    """
    if robot.name in FRICTION:
        return FRICTION[robot.name]
    effort = robot.limits.effort
    value = tuple(
        float(v)
        for v in np.where(np.isfinite(effort), FRICTION_FRACTION * effort, FRICTION_UNLIMITED)
    )
    return value, value


@dataclass(frozen=True)
class DesiredTrajectory:
    """A desired joint trajectory sampled on the control grid, with the episode's start error.

    Attributes
    ----------
    family, index : where it comes from (``train`` or ``unseen``, and its number).
    t : (T + 1,) the control instants (s), 0 to the duration.
    q, dq, ddq : (T + 1, n) desired position (rad), velocity (rad/s), acceleration (rad/s^2).
    q0_error, dq0_error : (n,) the plant starts at q[0] + q0_error, dq[0] + dq0_error.
    """

    family: str
    index: int
    t: np.ndarray
    q: np.ndarray
    dq: np.ndarray
    ddq: np.ndarray
    q0_error: np.ndarray
    dq0_error: np.ndarray

    def reference(self, k: int) -> Reference:
        """The reference at control step k."""
        return Reference(self.q[k], self.dq[k], self.ddq[k])


def _rng(seed: int, family: str, index: int) -> np.random.Generator:
    # A stable integer per family name (Python's hash() is salted per process).
    return np.random.default_rng([seed, zlib.crc32(family.encode()), index])


def desired_trajectory(
    arm: str | Robot,
    family: str,
    index: int,
    *,
    duration: float = 3.0,
    dt: float = 1e-3,
    seed: int = 0,
) -> DesiredTrajectory:
    """Member ``index`` of ``family`` for ``arm``: the same arguments give the same trajectory.

    ``arm``: a Robot, a registry name or a URDF path; the trajectories move about
    :func:`centre`.
    """
    if isinstance(arm, str) and arm in CENTRES:
        centre_ = CENTRES[arm]  # the study's arms need no model
    else:
        centre_ = centre(resolve(arm))
    if family not in FAMILIES:
        raise ConfigError(f"family must be 'train' or 'unseen', not {family!r}")
    if not (np.isfinite(duration) and duration > 0 and np.isfinite(dt) and 0 < dt < duration):
        raise ConfigError(f"need 0 < dt < duration, got dt = {dt}, duration = {duration}")
    if int(index) < 0:
        raise ConfigError(f"trajectory index must be >= 0, got {index}")
    rng = _rng(int(seed), family, int(index))
    n = len(centre_)
    steps = round(duration / dt)
    t = np.arange(steps + 1) * dt
    middle = np.asarray(centre_) + rng.uniform(-0.2, 0.2, n)
    if family == "train":
        amp = rng.uniform(0.15, 0.3, (n, 2))
        freq = rng.uniform(0.25, 0.75, (n, 2))
        phase = rng.uniform(0, 2 * np.pi, (n, 2))
        w = 2 * np.pi * freq
        arg = w[None] * t[:, None, None] + phase[None]  # (T, n, 2)
        q = middle + np.sum(amp * np.sin(arg), axis=2)
        dq = np.sum(amp * w * np.cos(arg), axis=2)
        ddq = -np.sum(amp * w**2 * np.sin(arg), axis=2)
    else:
        knots = np.linspace(0.0, t[-1], max(2, round(duration / 0.5)) + 1)
        values = middle + rng.uniform(-0.35, 0.35, (len(knots), n))
        spline = CubicSpline(knots, values, bc_type="clamped")
        q, dq, ddq = spline(t), spline(t, 1), spline(t, 2)
    sign = rng.choice([-1.0, 1.0], n)
    q0_error = sign * rng.uniform(0.03, 0.1, n)
    dq0_error = rng.uniform(-0.3, 0.3, n)
    return DesiredTrajectory(family, int(index), t, q, dq, ddq, q0_error, dq0_error)


@dataclass(frozen=True)
class Episode:
    """What one episode recorded; every array has one row per control step.

    Attributes
    ----------
    trajectory : the desired trajectory tracked.
    t : (T,) instants (s) at which the controller was called.
    q, dq : (T, n) measured state at those instants.
    tau : (T, n) commanded torque; ``applied`` (T, n) after the torque limits.
    metrics : the episode's measures (:meth:`TrackingEnv.metrics`).
    """

    trajectory: DesiredTrajectory
    t: np.ndarray
    q: np.ndarray
    dq: np.ndarray
    tau: np.ndarray
    applied: np.ndarray
    metrics: dict[str, float]


class TrackingEnv(gym.Env):
    """Track a desired joint trajectory on a plant with hidden friction (Gymnasium API).

    Observation (5n,): measured q, dq and the reference q_d, dq_d, ddq_d at the
    current instant (what a tracking controller is given). Action (n,): the
    joint torque (N m), saturated at the plant's limits. Reward:
    -sum_j (|e_p,j| + |e_v,j|) dt after the step, so the return is minus the
    integrated error. An episode ends (truncated) after ``duration`` seconds.

    Parameters
    ----------
    arm : the robot: a Robot, a registry name or the path of a URDF (the study's arms,
        :data:`ARMS`, have tuned constants; others get :func:`centre` and
        :func:`friction` from their model).
    joints, end_effector : the moving joints and the tool frame of a URDF
        (:func:`robomodel.robots.resolve`).
    family : the trajectory family episodes draw from (``train`` or ``unseen``);
        ``reset(options={"family": ..., "index": ...})`` picks one member.
    duration : episode length (s).
    dt : control period (s); 1e-3 is 1 kHz.
    viscous, coulomb : hidden friction per joint (default :func:`friction`).
    torque_limit : per-joint saturation (N m); default the robot's effort limits.
    q_noise, dq_noise : measurement noise (rad, rad/s), seeded by ``reset(seed=...)``.
    trajectory_seed : seeds the families: member i of a family is the same
        trajectory for every env with this seed.

    Examples
    --------
    >>> import numpy as np
    >>> from robomodel.envs import TrackingEnv
    >>> env = TrackingEnv("planar-2r", duration=0.05)
    >>> obs, info = env.reset(seed=0, options={"index": 0})
    >>> obs.shape
    (10,)
    >>> obs, reward, terminated, truncated, info = env.step(np.zeros(2))
    >>> bool(reward < 0), truncated
    (True, False)
    """

    metadata: ClassVar[dict[str, Any]] = {"render_modes": []}

    def __init__(
        self,
        arm: str | Robot = "planar-2r",
        family: str = "train",
        *,
        joints: Sequence[str] | None = None,
        end_effector: str | None = None,
        duration: float = 3.0,
        dt: float = 1e-3,
        viscous: float | Sequence[float] | None = None,
        coulomb: float | Sequence[float] | None = None,
        torque_limit: Sequence[float] | None = None,
        q_noise: float = 0.0,
        dq_noise: float = 0.0,
        trajectory_seed: int = 0,
    ) -> None:
        if family not in FAMILIES:
            raise ConfigError(f"family must be 'train' or 'unseen', not {family!r}")
        self.robot: Robot = require_dynamics(resolve(arm, joints, end_effector), "TrackingEnv")
        # Checks duration and dt once, here, with the family's own message.
        desired_trajectory(self.robot, family, 0, duration=duration, dt=dt, seed=trajectory_seed)
        self.arm, self.family = self.robot.name, family
        self.duration, self.dt = float(duration), float(dt)
        self.trajectory_seed = int(trajectory_seed)
        b, c = friction(self.robot)
        self.plant = Plant(
            self.robot,
            dt,
            integrator="rk4",
            viscous=b if viscous is None else viscous,
            coulomb=c if coulomb is None else coulomb,
            torque_limit="effort" if torque_limit is None else torque_limit,
            q_noise=q_noise,
            dq_noise=dq_noise,
        )
        n = self.robot.n_joints
        self.n_joints = n
        limit = self.plant.torque_limit
        limit = np.full(n, np.inf) if limit is None else limit
        self.action_space = gym.spaces.Box(-limit, limit, dtype=np.float64)
        self.observation_space = gym.spaces.Box(-np.inf, np.inf, (5 * n,), dtype=np.float64)
        self._trajectory: DesiredTrajectory | None = None
        self._k = 0

    # -- what a controller may use ------------------------------------------------------

    @property
    def trajectory(self) -> DesiredTrajectory:
        """The desired trajectory of the current episode."""
        if self._trajectory is None:
            raise ConfigError("call reset() before using the environment")
        return self._trajectory

    @property
    def time(self) -> float:
        """The current instant (s)."""
        return self._k * self.dt

    def reference(self) -> Reference:
        """The reference at the current instant."""
        return self.trajectory.reference(self._k)

    def state(self) -> np.ndarray:
        """The measured [q, dq] (2n,) at the current instant."""
        return np.concatenate([self._q, self._dq])

    def true_model(self) -> tuple[Robot, Plant]:
        """The hidden plant, for the computed-torque upper bound only (an oracle)."""
        return self.robot, self.plant

    # -- Gymnasium API --------------------------------------------------------------------

    def trajectory_for(self, family: str, index: int) -> DesiredTrajectory:
        """Member ``index`` of ``family`` with this env's arm, duration, rate and seed."""
        return desired_trajectory(
            self.robot,
            family,
            index,
            duration=self.duration,
            dt=self.dt,
            seed=self.trajectory_seed,
        )

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[np.ndarray, dict[str, Any]]:
        """Start an episode; ``options``: ``family`` and ``index`` of the trajectory.

        Without an index, one is drawn from the env's generator (seeded by ``seed``).
        """
        super().reset(seed=seed)
        options = dict(options or {})
        unknown = set(options) - {"family", "index"}
        if unknown:
            raise ConfigError(f"unknown reset options {sorted(unknown)}; use family, index")
        family = options.get("family", self.family)
        index = options.get("index")
        if index is None:
            index = int(self.np_random.integers(0, 2**31 - 1))
        self._trajectory = self.trajectory_for(family, int(index))
        # The measurement noise follows the episode's seed.
        self.plant._rng = np.random.default_rng(self.np_random.integers(0, 2**63 - 1))
        traj = self._trajectory
        self._q, self._dq = self.plant.reset(traj.q[0] + traj.q0_error, traj.dq[0] + traj.dq0_error)
        self._k = 0
        steps = len(traj.t) - 1
        n = self.n_joints
        self._log_q, self._log_dq = np.empty((steps, n)), np.empty((steps, n))
        self._log_tau, self._log_applied = np.empty((steps, n)), np.empty((steps, n))
        self._true_q, self._true_dq = np.empty((steps + 1, n)), np.empty((steps + 1, n))
        self._true_q[0], self._true_dq[0] = self.plant.q, self.plant.dq
        return self._observation(), {"t": 0.0, "trajectory": (family, int(index))}

    def _observation(self) -> np.ndarray:
        ref = self.reference()
        return np.concatenate([self._q, self._dq, ref.q, ref.dq, ref.ddq])

    def step(self, action: np.ndarray) -> tuple[np.ndarray, float, bool, bool, dict[str, Any]]:
        """Apply the torque ``action`` for one control period."""
        traj = self.trajectory
        steps = len(traj.t) - 1
        if self._k >= steps:
            raise ConfigError("the episode is over: call reset()")
        k = self._k
        tau = np.asarray(action, dtype=np.float64)
        self._log_q[k], self._log_dq[k] = self._q, self._dq
        self._q, self._dq = self.plant.step(tau)
        self._log_tau[k], self._log_applied[k] = tau, self.plant.applied_tau
        self._k = k + 1
        self._true_q[k + 1], self._true_dq[k + 1] = self.plant.q, self.plant.dq
        e_p = traj.q[k + 1] - self.plant.q
        e_v = traj.dq[k + 1] - self.plant.dq
        reward = -float(np.sum(np.abs(e_p)) + np.sum(np.abs(e_v))) * self.dt
        truncated = self._k >= steps
        return self._observation(), reward, False, truncated, {"t": self.time}

    # -- measures -------------------------------------------------------------------------

    def metrics(self) -> dict[str, float]:
        """Measures of the steps taken so far (the true state, not the noisy measurement).

        integrated_error: int sum_j |e_p,j| + |e_v,j| dt (trapezoid; rad s + rad);
        rms_position_error: sqrt(mean over time and joints of e_p^2) (rad);
        rms_torque, peak_torque: of the applied torque (N m);
        energy: int sum_j |tau_j dq_j| dt (J).
        """
        traj, k = self.trajectory, self._k
        if k == 0:
            raise ConfigError("no step taken yet")
        e_p = traj.q[: k + 1] - self._true_q[: k + 1]
        e_v = traj.dq[: k + 1] - self._true_dq[: k + 1]
        per_step = np.sum(np.abs(e_p), axis=1) + np.sum(np.abs(e_v), axis=1)
        integrated = float(np.sum(per_step[1:] + per_step[:-1]) * self.dt / 2)
        applied = self._log_applied[:k]
        # Power over each step with the torque held and the mean of the step's end velocities.
        velocity = (self._true_dq[:k] + self._true_dq[1 : k + 1]) / 2
        return {
            "integrated_error": integrated,
            "rms_position_error": float(np.sqrt(np.mean(e_p**2))),
            "rms_torque": float(np.sqrt(np.mean(applied**2))),
            "peak_torque": float(np.max(np.abs(applied))),
            "energy": float(np.sum(np.abs(applied * velocity)) * self.dt),
        }

    def episode(self) -> Episode:
        """The record of the steps taken so far."""
        k = self._k
        return Episode(
            self.trajectory,
            self.trajectory.t[:k].copy(),
            self._log_q[:k].copy(),
            self._log_dq[:k].copy(),
            self._log_tau[:k].copy(),
            self._log_applied[:k].copy(),
            self.metrics(),
        )

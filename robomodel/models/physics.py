"""Physics-informed forward dynamics: the URDF's rigid-body model, identified or corrected.

Both integrate joint accelerations over one sample period dt by a
semi-implicit Euler step, the increment a rigid-body model predicts::

    ddq = M(q)^-1 (tau - h(q, dq)),   dq' = dq + dt ddq,   q' = q + dt dq'

- :class:`ResidualForwardDynamics` takes M and h from the URDF (Pinocchio's
  ABA) and lets a learner fit what that misses: s_{t+1} - s_t - d_URDF.
- :class:`RigidBodyForwardDynamics` identifies the rigid-body parameters and
  friction from the data first (:class:`RigidBodyDynamics`, least squares on
  the joint-torque regressor) and uses them in place of the URDF's:
  M(q) e_j = Y(q, 0, e_j) pi - Y(q, 0, 0) pi, h(q, dq) = Y(q, dq, 0) pi.
"""

from __future__ import annotations

from collections.abc import Iterable
from typing import Any, Self

import numpy as np

from robomodel.data import Trajectory
from robomodel.errors import ConfigError
from robomodel.models.base import as_trajectories, keep_robot_record, rebuild_robot
from robomodel.models.forward_dynamics import ForwardDynamics, _window
from robomodel.models.inverse_dynamics import RigidBodyDynamics, nominal_robot
from robomodel.robots import Robot, require_dynamics
from robomodel.types import Learner

__all__ = ["ResidualForwardDynamics", "RigidBodyForwardDynamics"]


def _period(trajs: list[Trajectory]) -> float:
    rates = {t.rate_hz for t in trajs}
    if None in rates or len(rates) != 1:
        raise ConfigError("physics-informed models need trajectories with one sampling rate")
    return 1.0 / rates.pop()


def _euler(q: np.ndarray, dq: np.ndarray, ddq: np.ndarray, dt: float) -> np.ndarray:
    """The increment [q' - q, dq' - dq] of a semi-implicit Euler step, rows (N, 2n)."""
    d_dq = dt * ddq
    return np.hstack([dt * (dq + d_dq), d_dq])


class ResidualForwardDynamics(ForwardDynamics):
    """s_{t+1} = s_t + d_URDF(s_t, tau_t) + f(s_t, tau_t): a learner on the URDF's error.

    ``robot`` is a registry name or the path of a URDF (:func:`robomodel.robots.resolve`;
    the trajectories' joint order is used); the other arguments are
    :class:`ForwardDynamics`'. A model fitted on a URDF file saves its text and loads
    without the file.
    """

    _unsaved = ("robot_",)

    def __init__(self, robot: str, learner: Learner, **kwargs: Any) -> None:
        super().__init__(learner, **kwargs)
        self.robot = robot

    def fit(self, trajectories: Trajectory | Iterable[Trajectory]) -> Self:
        trajs = as_trajectories(trajectories, type(self).__name__)
        self.dt_ = _period(trajs)
        self.robot_joints_ = tuple(trajs[0].joint_names)
        self.robot_: Robot = require_dynamics(
            nominal_robot(self.robot, self.robot_joints_), type(self).__name__
        )
        keep_robot_record(self, self.robot_)
        return super().fit(trajs)

    def _after_load(self) -> None:
        if hasattr(self, "robot_joints_"):
            self.robot_ = rebuild_robot(self, self.robot, self.robot_joints_)

    def _nominal(self, x: np.ndarray) -> np.ndarray:
        n = self.robot_.n_joints
        q, dq, tau = x[:, :n], x[:, n : 2 * n], x[:, 2 * n :]
        return _euler(q, dq, self.robot_.forward_dynamics(q, dq, tau), self.dt_)


class RigidBodyForwardDynamics(ForwardDynamics):
    """The identified rigid body ("RBD"), integrated: no learner beyond the identification.

    ``robot`` (a registry name or a URDF path) is the model whose parameters seed the
    identification; the keyword arguments go to :class:`RigidBodyDynamics` (friction,
    alpha, ...).
    """

    _fitted_by = "identified_"

    def __init__(self, robot: str, **identification: Any) -> None:
        super().__init__(learner=None)
        self.robot = robot
        self.identification = identification

    def fit(self, trajectories: Trajectory | Iterable[Trajectory]) -> Self:
        trajs = as_trajectories(trajectories, type(self).__name__)
        self.dt_ = _period(trajs)
        self.n_joints_ = trajs[0].n_joints
        self._record_data(trajs)
        self.identified_ = RigidBodyDynamics(self.robot, **self.identification).fit(trajs)
        self.learner_ = None
        return self

    def _accelerations(self, q: np.ndarray, dq: np.ndarray, tau: np.ndarray) -> np.ndarray:
        model = self.identified_
        n = self.n_joints_
        zeros = np.zeros_like(q)
        h = model.predict_arrays(q, dq, zeros)
        g = model.predict_arrays(q, zeros, zeros)
        ddq = np.empty_like(q)
        eye = np.eye(n)
        for i in range(len(q)):
            rows = np.repeat(q[i : i + 1], n, axis=0)
            M = (model.predict_arrays(rows, np.zeros((n, n)), eye) - g[i]).T
            try:
                ddq[i] = np.linalg.solve(M, tau[i] - h[i])
            except np.linalg.LinAlgError:  # identified inertia singular here: no prediction
                ddq[i] = np.nan
        return ddq

    def _nominal(self, x: np.ndarray) -> np.ndarray:
        n = self.n_joints_
        q, dq, tau = x[:, :n], x[:, n : 2 * n], x[:, 2 * n :]
        return _euler(q, dq, self._accelerations(q, dq, tau), self.dt_)

    def _predict(self, traj: Trajectory) -> np.ndarray:
        """One-step predictions s_t + d_identified(s_t, tau_t): (T-1, 2n)."""
        x = np.hstack([traj.state, traj.tau])[:-1]
        return traj.state[:-1] + self._nominal(x)

    def _one_step(self, x: np.ndarray, state: np.ndarray) -> np.ndarray:
        return state + self._nominal(x)

    def rollout(
        self, traj: Trajectory, start: int = 0, steps: int | None = None, warmup: int = 0
    ) -> np.ndarray:
        self._check_fitted(traj)
        steps = _window(traj, start, steps)
        state = traj.state[start].copy()
        out = np.empty((steps, 2 * self.n_joints_))
        for i in range(steps):
            x = np.concatenate([state, traj.tau[start + i]])[None, :]
            state = state + self._nominal(x)[0]
            if not np.all(np.isfinite(state)):
                out[i:] = np.inf
                break
            out[i] = state
        return out

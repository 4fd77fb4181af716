"""Learned kinematics: forward (q -> end-effector position) and velocity ((q, dq) -> dx).

Velocity kinematics is linear in dq, dx = J(q) dq, so a learner whose local
models are linear in dq (XCSF with receptive fields on q and linear models on
dq; or LWPR on [q, dq]) learns the Jacobian itself: :meth:`VelocityKinematics.jacobian`
reads it off the learned map as the response to each unit joint velocity,

    J_hat(q)[:, j] = (f(q, e_j) - f(q, -e_j)) / 2,

exact when the learned map is linear in dq, as resolved-motion-rate control
needs it.

Targets come from the trajectories' recorded pose where there is one, else
from a Robot's forward kinematics (``robot=``: a registry name, a URDF path or a
Robot, saved with the model as its name, joints and URDF text): learned kinematics of a robot
whose URDF is known is the textbook exercise; of a robot whose URDF is wrong
(a bent link, an unknown tool), the useful one.
"""

from __future__ import annotations

from collections.abc import Iterable
from typing import Self

import numpy as np
from sklearn.base import clone

from robomodel.data import Trajectory
from robomodel.data.filters import savgol_derivative
from robomodel.errors import ConfigError, ModelError
from robomodel.learners.pipeline import predict
from robomodel.models.base import Model, as_trajectories, keep_robot_record, rebuild_robot
from robomodel.robots import Robot, resolve
from robomodel.saving import Saveable
from robomodel.types import Learner

__all__ = ["ForwardKinematics", "VelocityKinematics"]


def _robot(robot: Robot | str | None, traj: Trajectory) -> Robot | None:
    """The robot whose kinematics give the targets, in ``traj``'s joint order.

    A registry name or a URDF path (:func:`robomodel.robots.resolve`), or a Robot (its end
    effector kept).
    """
    if robot is None:
        return None
    return resolve(robot, tuple(traj.joint_names))


class _TargetRobot:
    """A kinematics model whose targets come from a robot's kinematics (``robot=``).

    The robot is saved as the physics-informed models save theirs (its name and joints,
    and the URDF text of a robot that is not in the registry), so that a loaded model
    computes targets without the file and never opens a path named in a model file.
    """

    # A Robot holds a Pinocchio model, which is not saved: its record is.
    _unsaved = ("robot_", "robot")
    robot: Robot | str | None

    def _set_robot(self, traj: Trajectory) -> None:
        for key in ("robot_name_", "robot_joints_"):
            self.__dict__.pop(key, None)
        self.robot_ = _robot(self.robot, traj)
        if self.robot_ is not None:
            self.robot_name_ = self.robot_.name
            self.robot_joints_ = self.robot_.joint_names
            keep_robot_record(self, self.robot_)

    def _after_load(self) -> None:
        if hasattr(self, "robot_name_"):
            self.robot = self.robot_name_
            self.robot_ = rebuild_robot(self, self.robot_name_, self.robot_joints_)
        elif not hasattr(self, "robot"):
            self.robot = None

    def _target_robot(self, traj: Trajectory) -> Robot | None:
        """The robot of the targets, in ``traj``'s joint order: the fitted one, if any."""
        fitted = getattr(self, "robot_", None)
        if fitted is not None:
            return resolve(fitted, tuple(traj.joint_names))
        return _robot(getattr(self, "robot", None), traj)


def _positions(traj: Trajectory, robot: Robot | None) -> np.ndarray:
    if traj.pose is not None:
        return np.asarray(traj.pose)[:, :3]
    if robot is None:
        raise ConfigError(
            f"trajectory {traj.name!r} has no pose: give robot= to compute it by forward kinematics"
        )
    return robot.position(traj.q)


class ForwardKinematics(_TargetRobot, Saveable, Model):
    """x = f(q): the end-effector position (3,) learned by ``learner``.

    The task ``forward-kinematics`` of :class:`~robomodel.models.base.Model`: inputs
    ``q`` (n columns), outputs ``pose_x, pose_y, pose_z`` (m). ``predict(q)`` with an
    array, as in earlier versions, is :meth:`predict_arrays`.
    """

    task = "forward-kinematics"
    input_fields = ("q",)
    output_fields = ("position",)

    def __init__(self, learner: Learner, robot: str | Robot | None = None) -> None:
        self.learner = learner
        self.robot = robot

    def fit(self, trajs: Trajectory | Iterable[Trajectory]) -> Self:
        trajs = as_trajectories(trajs, type(self).__name__)
        self._set_robot(trajs[0])
        X = np.vstack([t.q for t in trajs])
        Y = np.vstack([self.targets(t) for t in trajs])
        self.n_joints_ = X.shape[1]
        self._record_data(trajs)
        self.learner_ = clone(self.learner).fit(X, Y)
        return self

    def targets(self, traj: Trajectory) -> np.ndarray:
        """The true positions of ``traj`` (recorded, or by the robot's kinematics): (T, 3)."""
        return _positions(traj, self._target_robot(traj))

    def input_arrays(self, traj: Trajectory) -> dict[str, np.ndarray]:
        """q (T, n)."""
        return {"q": traj.q}

    def predict(self, traj: Trajectory | np.ndarray, *, allow_mismatch: bool = False) -> np.ndarray:
        """(T, 3) positions for the samples of a trajectory (checked against the record).

        An array q (N, n) is the form of earlier versions: :meth:`predict_arrays`.
        """
        if not isinstance(traj, Trajectory):
            return self.predict_arrays(traj)
        return super().predict(traj, allow_mismatch=allow_mismatch)

    def predict_arrays(self, q: np.ndarray) -> np.ndarray:
        """(N, 3) positions for (N, n) joint values, no labels checked."""
        self._require_fitted()
        (q,) = self._rows(q)
        return predict(self.learner_, q)


class VelocityKinematics(_TargetRobot, Saveable, Model):
    """dx = f(q, dq): the end-effector linear velocity (3,) learned by ``learner``.

    The learner sees x = [q, dq] (2n columns). Targets: J(q) dq of ``robot``
    where given, else the Savitzky-Golay derivative of the recorded position
    (``window``, ``order``).

    The task ``velocity-kinematics`` of :class:`~robomodel.models.base.Model`: inputs
    ``q, dq`` (n columns each), outputs ``velocity_x, velocity_y, velocity_z`` (m/s).
    ``predict(q, dq)`` with arrays, as in earlier versions, is :meth:`predict_arrays`.
    """

    task = "velocity-kinematics"
    input_fields = ("q", "dq")
    output_fields = ("velocity",)

    def __init__(
        self, learner: Learner, robot: str | Robot | None = None, window: int = 11, order: int = 3
    ) -> None:
        self.learner = learner
        self.robot = robot
        self.window = window
        self.order = order

    def targets(self, traj: Trajectory) -> np.ndarray:
        """(T, 3) end-effector velocities of ``traj``."""
        robot = self._target_robot(traj)
        if robot is not None:
            J = robot.jacobian(traj.q)[:, :3]
            return np.einsum("tij,tj->ti", J, traj.dq)
        if traj.pose is None:
            raise ConfigError(f"trajectory {traj.name!r} has neither a pose nor a robot")
        dt = 1.0 / traj.rate_hz if traj.rate_hz else float(np.median(np.diff(traj.t)))
        return savgol_derivative(np.asarray(traj.pose)[:, :3], dt, self.window, self.order)

    def fit(self, trajs: Trajectory | Iterable[Trajectory]) -> Self:
        trajs = as_trajectories(trajs, type(self).__name__)
        self._set_robot(trajs[0])
        X = np.vstack([np.hstack([t.q, t.dq]) for t in trajs])
        Y = np.vstack([self.targets(t) for t in trajs])
        self.n_joints_ = trajs[0].n_joints
        self._record_data(trajs)
        self.learner_ = clone(self.learner).fit(X, Y)
        return self

    def input_arrays(self, traj: Trajectory) -> dict[str, np.ndarray]:
        """q, dq (T, n) each."""
        return {"q": traj.q, "dq": traj.dq}

    def predict(
        self,
        traj: Trajectory | np.ndarray,
        dq: np.ndarray | None = None,
        *,
        allow_mismatch: bool = False,
    ) -> np.ndarray:
        """(T, 3) end-effector velocities for the samples of a trajectory (checked against
        the record).

        Arrays q, dq (N, n) are the form of earlier versions: :meth:`predict_arrays`.
        """
        if not isinstance(traj, Trajectory):
            if dq is None:
                raise ModelError("predict(q, dq) needs dq, or give a trajectory")
            return self.predict_arrays(traj, dq)
        if dq is not None:
            raise ModelError("predict(traj) takes no dq: the trajectory has it")
        return super().predict(traj, allow_mismatch=allow_mismatch)

    def predict_arrays(self, q: np.ndarray, dq: np.ndarray) -> np.ndarray:
        """(N, 3) end-effector velocities for (N, n) q and dq, no labels checked."""
        self._require_fitted()
        q, dq = self._rows(q, dq)
        return predict(self.learner_, np.hstack([q, dq]))

    def jacobian(self, q: np.ndarray) -> np.ndarray:
        """(3, n) learned Jacobian at q (a batch (N, n) gives (N, 3, n))."""
        q = np.asarray(q, dtype=np.float64)
        rows = np.atleast_2d(q)
        n = self.n_joints_
        eye = np.eye(n)
        # Rows: for each configuration, +e_j then -e_j for every joint j.
        Q = np.repeat(rows, 2 * n, axis=0)
        DQ = np.tile(np.vstack([eye, -eye]), (len(rows), 1))
        dx = self.predict_arrays(Q, DQ).reshape(len(rows), 2, n, 3)
        J = ((dx[:, 0] - dx[:, 1]) / 2).transpose(0, 2, 1)
        return J[0] if q.ndim == 1 else J

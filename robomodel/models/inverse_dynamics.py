"""Inverse dynamics, tau = f(q, dq, ddq): learned, identified, or both.

- :class:`InverseDynamics` wraps any regressor on x = [q, dq, ddq].
- :class:`RigidBodyDynamics` is the classic "RBD" baseline: rigid-body
  dynamics are linear in the inertial parameters, tau = Y(q, dq, ddq) pi
  (10 per body: mass, first moments, inertia), plus viscous and Coulomb
  friction per joint; pi is identified by least squares on Pinocchio's
  joint-torque regressor, regularised toward the URDF's values so that
  combinations the data do not excite stay at their nominal value::

      pi = argmin ||Y pi - tau||^2 + alpha ||pi - pi_URDF||^2

- :class:`ResidualInverseDynamics` learns what a nominal rigid-body model
  (the URDF) misses: the learner fits tau - RNEA_URDF(q, dq, ddq).

Where a trajectory has no recorded ddq it is estimated from dq by a
Savitzky-Golay filter (:func:`robomodel.data.filters.acceleration`), never by
raw differences.
"""

from __future__ import annotations

from collections.abc import Iterable
from typing import Self

import numpy as np
import pinocchio as pin
from sklearn.base import clone

from robomodel.data import Trajectory
from robomodel.data.filters import acceleration
from robomodel.errors import ConfigError
from robomodel.learners.pipeline import predict
from robomodel.models.base import Model, as_trajectories

# The record of a model's nominal robot lives in models.base; these names, once defined
# here, are re-exported for the code that imports them from this module.
from robomodel.models.base import keep_robot_record as keep_robot_record
from robomodel.models.base import rebuild_robot as rebuild_robot
from robomodel.models.base import robot_record as robot_record
from robomodel.robots import Robot, resolve
from robomodel.saving import Saveable
from robomodel.types import Learner

__all__ = ["InverseDynamics", "ResidualInverseDynamics", "RigidBodyDynamics"]


class _TorqueModel(Saveable, Model):
    """What every inverse-dynamics model shares: features, targets, the record.

    The task ``inverse-dynamics`` of :class:`~robomodel.models.base.Model`: inputs
    ``q, dq, ddq`` (n columns each), outputs ``tau``; the record holds the robot and
    joints (and the rate the data state), and only those are checked: tau = f(q, dq, ddq)
    does not depend on how often it was sampled.
    """

    task = "inverse-dynamics"
    input_fields = ("q", "dq", "ddq")
    output_fields = ("tau",)

    window: int = 11
    order: int = 3

    def features(self, traj: Trajectory) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """q, dq, ddq (T, n) each; ddq recorded or Savitzky-Golay on dq."""
        return np.asarray(traj.q), np.asarray(traj.dq), acceleration(traj, self.window, self.order)

    def input_arrays(self, traj: Trajectory) -> dict[str, np.ndarray]:
        """q, dq, ddq (T, n) each (:meth:`features`)."""
        return dict(zip(self.input_fields, self.features(traj), strict=True))

    def targets(self, traj: Trajectory) -> np.ndarray:
        """The recorded torques tau (T, n)."""
        return np.asarray(traj.tau)

    def predict(self, traj: Trajectory, *, allow_mismatch: bool = False) -> np.ndarray:
        """tau (T, n) for every sample of ``traj``; ModelError if ``traj`` is of another
        robot or other joints than the training data (unless ``allow_mismatch``)."""
        return super().predict(traj, allow_mismatch=allow_mismatch)


class InverseDynamics(_TorqueModel):
    """tau = f(q, dq, ddq) learned by ``learner`` (any scikit-learn regressor).

    ``window`` and ``order`` set the Savitzky-Golay filter used where ddq was
    not recorded.
    """

    def __init__(self, learner: Learner, window: int = 11, order: int = 3) -> None:
        self.learner = learner
        self.window = window
        self.order = order

    def _targets(
        self, q: np.ndarray, dq: np.ndarray, ddq: np.ndarray, tau: np.ndarray
    ) -> np.ndarray:
        return tau

    def fit(self, trajs: Trajectory | Iterable[Trajectory]) -> Self:
        trajs = as_trajectories(trajs, type(self).__name__)
        X, Y = [], []
        for traj in trajs:
            q, dq, ddq = self.features(traj)
            X.append(np.hstack([q, dq, ddq]))
            Y.append(self._targets(q, dq, ddq, np.asarray(traj.tau)))
        self.n_joints_ = trajs[0].n_joints
        self._record_data(trajs)
        self.learner_ = clone(self.learner).fit(np.vstack(X), np.vstack(Y))
        return self

    def predict_arrays(self, q: np.ndarray, dq: np.ndarray, ddq: np.ndarray) -> np.ndarray:
        """tau (N, n) from (N, n) arrays, no labels checked."""
        self._require_fitted()
        q, dq, ddq = self._rows(q, dq, ddq)
        return predict(self.learner_, np.hstack([q, dq, ddq]))


def nominal_robot(robot: Robot | str, joint_names: tuple[str, ...]) -> Robot:
    """The nominal Robot of a physics-informed model, its joints in the data's order.

    ``robot`` is a registry name, a URDF path (:func:`robomodel.robots.resolve`) or a Robot.
    """
    if isinstance(robot, str):
        # Dynamics use no end effector: a URDF chain ending in several frames is no error.
        return resolve(robot, joint_names, any_tip=True)
    return Robot(robot.model, joint_names, robot.end_effector, robot.name, robot.source, robot.urdf)


class _NominalRobot:
    """A model that holds a Robot: saved by name and joint order (and the URDF text of a
    robot that is not in the registry), rebuilt on load."""

    # A Robot holds a Pinocchio model, which is not saved: its name and joint order are.
    _unsaved = ("robot_", "robot")

    def _set_robot(self, robot: Robot | str, joint_names: tuple[str, ...]) -> None:
        name = robot if isinstance(robot, str) else robot.name
        self.robot_name_ = name
        self.robot_joints_ = tuple(joint_names)
        self.robot_ = nominal_robot(robot, self.robot_joints_)
        keep_robot_record(self, self.robot_)

    def _after_load(self) -> None:
        if hasattr(self, "robot_name_"):
            self.robot = self.robot_name_
            self.robot_ = rebuild_robot(self, self.robot_name_, self.robot_joints_)


class ResidualInverseDynamics(_NominalRobot, InverseDynamics):
    """tau = RNEA_nominal(q, dq, ddq) + f(q, dq, ddq): a learner on the nominal model's error.

    ``robot`` is the nominal model: a Robot, a registry name or the path of a URDF
    (:func:`robomodel.robots.resolve`; the trajectories' joint order is used). A model
    fitted on a URDF file saves its text and loads without the file.
    """

    def __init__(
        self, robot: Robot | str, learner: Learner, window: int = 11, order: int = 3
    ) -> None:
        self.robot = robot
        super().__init__(learner, window, order)

    def fit(self, trajs: Trajectory | Iterable[Trajectory]) -> Self:
        trajs = as_trajectories(trajs, type(self).__name__)
        self._set_robot(self.robot, tuple(trajs[0].joint_names))
        return super().fit(trajs)

    def _targets(
        self, q: np.ndarray, dq: np.ndarray, ddq: np.ndarray, tau: np.ndarray
    ) -> np.ndarray:
        return tau - self.robot_.inverse_dynamics(q, dq, ddq)

    def predict_arrays(self, q: np.ndarray, dq: np.ndarray, ddq: np.ndarray) -> np.ndarray:
        """tau (N, n): the nominal model's RNEA plus the learned residual, no labels checked."""
        self._require_fitted()
        q, dq, ddq = self._rows(q, dq, ddq)
        return self.robot_.inverse_dynamics(q, dq, ddq) + super().predict_arrays(q, dq, ddq)


class RigidBodyDynamics(_NominalRobot, _TorqueModel):
    """Rigid-body parameters and friction identified by least squares ("RBD").

    Parameters
    ----------
    robot : the nominal robot (a Robot, a registry name or a URDF path); its URDF
        inertias are the prior of the identification. A model fitted on a URDF file
        saves its text and loads without the file.
    friction : also identify viscous b_j and Coulomb c_j per joint
        (tau_f = b dq + c tanh(dq / v_c)).
    coulomb_velocity : v_c (rad/s).
    alpha : weight of the pull of the inertial parameters toward the URDF's
        (relative to the mean diagonal of the normal equations, so it does not
        depend on units); friction is not pulled.
    """

    _fitted_by = "parameters_"

    def __init__(
        self,
        robot: Robot | str,
        friction: bool = True,
        coulomb_velocity: float = 0.01,
        alpha: float = 1e-4,
        window: int = 11,
        order: int = 3,
    ) -> None:
        self.robot = robot
        self.friction = friction
        self.coulomb_velocity = coulomb_velocity
        self.alpha = alpha
        self.window = window
        self.order = order

    def _regressor(self, q: np.ndarray, dq: np.ndarray, ddq: np.ndarray) -> np.ndarray:
        """(N n, p) rows of Y(q, dq, ddq) [| friction], sample-major."""
        robot = self.robot_
        model, data = robot.model, robot.model.createData()
        rows = []
        for qi, vi, ai in zip(q, dq, ddq, strict=True):
            Y = pin.computeJointTorqueRegressor(
                model, data, robot._q(qi), robot._v(vi), robot._v(ai)
            )
            Y = Y[robot._v_index]
            if self.friction:
                Y = np.hstack([Y, np.diag(vi), np.diag(np.tanh(vi / self.coulomb_velocity))])
            rows.append(Y)
        return np.vstack(rows)

    def _nominal(self) -> np.ndarray:
        model = self.robot_.model
        pi = np.concatenate(
            [model.inertias[j].toDynamicParameters() for j in range(1, model.njoints)]
        )
        n = self.robot_.n_joints
        return np.concatenate([pi, np.zeros(2 * n)]) if self.friction else pi

    def fit(self, trajs: Trajectory | Iterable[Trajectory]) -> Self:
        trajs = as_trajectories(trajs, type(self).__name__)
        if self.alpha < 0 or self.coulomb_velocity <= 0:
            raise ConfigError("alpha must be >= 0 and coulomb_velocity > 0")
        self._set_robot(self.robot, tuple(trajs[0].joint_names))
        prior = self._nominal()
        # Normal equations, accumulated trajectory by trajectory (the regressor is tall).
        AtA, Atr = 0.0, 0.0
        for traj in trajs:
            A = self._regressor(*self.features(traj))
            AtA = AtA + A.T @ A
            Atr = Atr + A.T @ (np.asarray(traj.tau).reshape(-1) - A @ prior)
        p = len(prior)
        # The pull toward the URDF acts on the inertial parameters only: the URDF knows no
        # friction, and a prior of zero friction would only shrink what the data show.
        n_inertial = 10 * (self.robot_.model.njoints - 1)
        penalty = np.zeros(p)
        penalty[:n_inertial] = self.alpha * np.trace(AtA) / p
        self.parameters_ = prior + np.linalg.solve(AtA + np.diag(penalty), Atr)
        self.nominal_parameters_ = prior
        self.n_joints_ = self.robot_.n_joints
        self._record_data(trajs)
        return self

    def predict_arrays(self, q: np.ndarray, dq: np.ndarray, ddq: np.ndarray) -> np.ndarray:
        """tau (N, n) of the identified parameters, no labels checked."""
        self._require_fitted()
        q, dq, ddq = self._rows(q, dq, ddq)
        return (self._regressor(q, dq, ddq) @ self.parameters_).reshape(len(q), -1)

"""Differentiable forward kinematics of a serial arm in PyTorch, for pose-space training.

The same product of joint transforms as :class:`~robomodel.robots.batch.BatchKinematics`,

    T_ee(q) = prod_i ( P_i Rot(a_i, q_i) ) P_ee,   Rot(a, q) = I + sin q K_a + (1 - cos q) K_a^2,

written with rotations (3, 3) and translations (3,) kept apart (cheaper than 4 x 4
products), so that autograd gives d pose / d q through any network that outputs q.
Checked against Pinocchio to 1e-10 in float64 (tests/robots/test_torch_kinematics.py).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from robomodel.errors import ConfigError
from robomodel.robots.batch import BatchKinematics
from robomodel.robots.robot import Robot

__all__ = ["TorchKinematics"]


def _skew(axis: np.ndarray) -> np.ndarray:
    x, y, z = axis
    return np.array([[0, -z, y], [z, 0, -x], [-y, x, 0]], dtype=np.float64)


class TorchKinematics:
    """FK of ``robot``'s end effector (or ``frame``) as a differentiable torch function.

    Parameters
    ----------
    robot : a serial arm of revolute joints (what :class:`BatchKinematics` accepts).
    frame : the frame (default: the robot's end effector).
    dtype : ``torch.float32`` (training) or ``torch.float64`` (checks).
    """

    def __init__(self, robot: Robot, frame: str | None = None, dtype: Any = None) -> None:
        import torch

        batch = BatchKinematics(robot, frame)
        self.n_joints = robot.n_joints
        self.dtype = dtype or torch.float32
        t = lambda a: torch.as_tensor(np.asarray(a), dtype=self.dtype)  # noqa: E731
        self._columns = [int(c) for c in batch._columns]
        self._R = [t(P[:3, :3]) for P in batch._placements]
        self._p = [t(P[:3, 3]) for P in batch._placements]
        self._K = [t(_skew(a)) for a in batch._axes]
        self._K2 = [t(_skew(a) @ _skew(a)) for a in batch._axes]
        self._tip_R, self._tip_p = t(batch._tip[:3, :3]), t(batch._tip[:3, 3])
        self._eye = t(np.eye(3))

    def fk(self, q: Any) -> tuple[Any, Any]:
        """Positions (N, 3) and rotation matrices (N, 3, 3) for joints ``q`` (N, n), a tensor."""
        if q.ndim != 2 or q.shape[1] != self.n_joints:
            raise ConfigError(f"torch kinematics expects (N, {self.n_joints}) joint values")
        R = self._eye.expand(q.shape[0], 3, 3)
        p = q.new_zeros(q.shape[0], 3)
        for k, column in enumerate(self._columns):
            p = p + R @ self._p[k]
            angle = q[:, column, None, None]
            local = self._eye + angle.sin() * self._K[k] + (1 - angle.cos()) * self._K2[k]
            R = R @ (self._R[k] @ local)
        return p + R @ self._tip_p, R @ self._tip_R

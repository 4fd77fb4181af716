"""Forward kinematics and Jacobians of a serial arm for thousands of configurations at once.

A Python loop over Pinocchio calls costs a few microseconds a pose in the
interpreter alone; batched IK over many poses wants the kinematics as array
operations. For a serial chain of revolute joints,

    T_ee(q) = prod_i ( P_i Rot(a_i, q_i) ) P_ee,

with P_i the fixed placement of joint i in its parent, a_i its axis and P_ee
the end-effector frame in the last joint. The geometric Jacobian column of
joint i (base-frame axes, at the end-effector origin) is
[a_i^0 x (p_ee - p_i); a_i^0]. Checked against Pinocchio to 1e-12.
"""

from __future__ import annotations

import numpy as np

from robomodel.arrays import finite_array
from robomodel.errors import ConfigError
from robomodel.robots.robot import Robot

__all__ = ["BatchKinematics"]

# Revolute joints about a principal axis, bounded (R*) or continuous (RUB*: cos/sin inside).
_AXES = {
    f"JointModel{kind}{axis}": unit
    for axis, unit in (("X", (1, 0, 0)), ("Y", (0, 1, 0)), ("Z", (0, 0, 1)))
    for kind in ("R", "RUB")
}


def _rodrigues(axis: np.ndarray, angle: np.ndarray) -> np.ndarray:
    """(N, 3, 3) rotations by ``angle`` (N,) about the unit ``axis`` (3,)."""
    x, y, z = axis
    K = np.array([[0, -z, y], [z, 0, -x], [-y, x, 0]], dtype=np.float64)
    s, c = np.sin(angle)[:, None, None], np.cos(angle)[:, None, None]
    return np.eye(3) + s * K + (1 - c) * (K @ K)


class BatchKinematics:
    """Vectorised forward kinematics and Jacobians of ``robot``'s end effector.

    Works for a serial chain of revolute joints (every joint's parent is the
    previous one), which all the arms of :mod:`robomodel.robots` are.
    Inputs are (N, n) in the robot's joint order; NaN, inf or complex values are
    refused with a DataError naming ``q`` and the first bad row.
    """

    def __init__(self, robot: Robot, frame: str | None = None) -> None:
        model = robot.model
        self.robot = robot
        order = [model.getJointId(name) for name in robot.joint_names]
        chain = sorted(order)
        for k, jid in enumerate(chain):
            if model.parents[jid] != (chain[k - 1] if k else 0):
                raise ConfigError(f"{robot.name}: batch kinematics needs a serial chain")
        self._columns = np.array([order.index(j) for j in chain])  # chain position -> column
        self._placements, self._axes = [], []
        for jid in chain:
            joint = model.joints[jid]
            kind = joint.shortname()
            if kind in _AXES:
                axis = np.array(_AXES[kind], dtype=np.float64)
            elif kind == "JointModelRevoluteUnaligned":
                axis = np.asarray(joint.extract().axis, dtype=np.float64)
            else:
                raise ConfigError(f"{robot.name}: joint type {kind} is not a revolute joint")
            self._axes.append(axis / np.linalg.norm(axis))
            self._placements.append(model.jointPlacements[jid].homogeneous)
        frame_id = robot._frame(frame)
        if model.frames[frame_id].parentJoint != chain[-1]:
            raise ConfigError(f"{robot.name}: the frame must hang from the last joint")
        self._tip = model.frames[frame_id].placement.homogeneous
        # (i, sign) for a rotation about +-e_{(i + 2) % 3}: the columns it mixes start at i.
        self._principal: list[tuple[int, float] | None] = []
        for axis in self._axes:
            hit = np.flatnonzero(np.isclose(np.abs(axis), 1.0))
            if hit.size == 1:
                self._principal.append(((int(hit[0]) + 1) % 3, float(np.sign(axis[hit[0]]))))
            else:
                self._principal.append(None)

    def _chain(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """Tip positions (N, 3) and rotations (N, 3, 3); joint origins and axes (N, n, 3).

        Rotations and translations are kept apart, and a rotation about a
        principal axis e_i only mixes columns i and j = i + 1 (mod 3) of the
        running rotation (col_i <- c col_i + s col_j, col_j <- c col_j - s col_i),
        which is several times cheaper than building and multiplying 3 x 3 matrices.
        """
        q = finite_array(q, "q", self.robot.name)  # NaN, inf or complex: a DataError
        if q.ndim != 2 or q.shape[1] != self.robot.n_joints:
            raise ConfigError(f"batch kinematics expects (N, {self.robot.n_joints}) joint values")
        N = len(q)
        R = np.broadcast_to(np.eye(3), (N, 3, 3))
        p = np.zeros((N, 3))
        # (N, 3, 3) @ (3, 3) as one (3N, 3) @ (3, 3) product: numpy's stacked matmul is slow
        # for small matrices, BLAS is not.
        times = lambda R, M: (R.reshape(-1, 3) @ M).reshape(N, 3, -1)  # noqa: E731
        origins = np.empty((N, len(self._axes), 3))
        axes = np.empty((N, len(self._axes), 3))
        angles = q[:, self._columns]
        c, s = np.cos(angles), np.sin(angles)
        for k, (P, axis) in enumerate(zip(self._placements, self._axes, strict=True)):
            p = p + times(R, P[:3, 3])[..., 0]
            R = times(R, P[:3, :3])
            origins[:, k] = p
            principal = self._principal[k]
            if principal is None:
                axes[:, k] = R @ axis
                R = R @ _rodrigues(axis, angles[:, k])
                continue
            i, sign = principal
            j = (i + 1) % 3
            axes[:, k] = sign * R[:, :, (i + 2) % 3]
            ck, sk = c[:, k, None], sign * s[:, k, None]
            col_i, col_j = R[:, :, i].copy(), R[:, :, j].copy()
            R[:, :, i] = ck * col_i + sk * col_j
            R[:, :, j] = ck * col_j - sk * col_i
        return p + times(R, self._tip[:3, 3])[..., 0], times(R, self._tip[:3, :3]), origins, axes

    def fk(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Positions (N, 3) and rotation matrices (N, 3, 3) of the frame."""
        p, R, _, _ = self._chain(q)
        return p, R

    def jacobian(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(N, 6, n) Jacobians (linear; angular, base axes), with the positions and rotations."""
        p, R, origins, axes = self._chain(q)
        r = p[:, None, :] - origins
        J = np.empty((len(p), 6, self.robot.n_joints))
        cols = self._columns
        a0, a1, a2 = axes[..., 0], axes[..., 1], axes[..., 2]
        r0, r1, r2 = r[..., 0], r[..., 1], r[..., 2]
        J[:, 0, cols] = a1 * r2 - a2 * r1
        J[:, 1, cols] = a2 * r0 - a0 * r2
        J[:, 2, cols] = a0 * r1 - a1 * r0
        J[:, 3:, cols] = axes.transpose(0, 2, 1)
        return J, p, R

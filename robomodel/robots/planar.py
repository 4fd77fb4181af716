"""Serial arms of slender links built as Pinocchio models: planar 2R/3R, anthropomorphic 3R.

Each link i is a uniform rod of length l_i and mass m_i along its joint's x
axis, centre of mass at l_i / 2, inertia m_i l_i^2 / 12 about the two axes
across it (and m_i r^2 / 2 along it, r the rod radius). The end-effector frame
``end_effector`` sits at the tip of the last link.

Planar arms turn about z in the x-y plane; gravity acts along -y (a vertical
plane, as in the textbook 2R arm), so the forward kinematics is the closed form

    x = sum_i l_i cos(q_1 + ... + q_i),   y = sum_i l_i sin(q_1 + ... + q_i).

The anthropomorphic 3R arm (the 3R arm of the intelligent-control study) has a
vertical base joint of height l_1 and two pitch joints; gravity along -z::

    r = l_2 cos q_2 + l_3 cos(q_2 + q_3),  (x, y, z) = (r cos q_1, r sin q_1,
    l_1 + l_2 sin q_2 + l_3 sin(q_2 + q_3)).
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import pinocchio as pin

from robomodel.errors import ConfigError
from robomodel.robots.robot import Robot

__all__ = ["anthropomorphic_3r", "planar_arm"]

GRAVITY = 9.81
ROD_RADIUS = 0.02  # m: only sets the small inertia about a link's own axis


def _link_inertia(mass: float, length: float) -> pin.Inertia:
    across = mass * length**2 / 12.0
    along = mass * ROD_RADIUS**2 / 2.0
    return pin.Inertia(mass, np.array([length / 2, 0.0, 0.0]), np.diag([along, across, across]))


def _check(lengths: Sequence[float], masses: Sequence[float], n: int | None = None) -> None:
    if len(lengths) != len(masses) or (n is not None and len(lengths) != n):
        raise ConfigError(
            f"need {n or len(lengths)} link lengths and masses, got {lengths}, {masses}"
        )
    if any(not np.isfinite(v) or v <= 0 for v in (*lengths, *masses)):
        raise ConfigError(f"link lengths and masses must be positive, got {lengths}, {masses}")


def _add_limits(model: pin.Model, velocity: float, effort: Sequence[float]) -> None:
    effort_arr = np.asarray(effort, dtype=np.float64)
    if not (np.isfinite(velocity) and velocity > 0):
        raise ConfigError(f"velocity_limit must be finite and positive, got {velocity}")
    if effort_arr.shape not in ((), (model.nv,)) or not np.all(effort_arr > 0):
        raise ConfigError(f"effort_limit must be {model.nv} positive numbers, got {effort}")
    model.lowerPositionLimit[:] = -np.pi
    model.upperPositionLimit[:] = np.pi
    model.velocityLimit[:] = velocity
    model.effortLimit[:] = effort_arr


def _chain(
    model: pin.Model,
    axes: Sequence[np.ndarray],
    offsets: Sequence[np.ndarray],
    lengths: Sequence[float],
    masses: Sequence[float],
    inertial: Sequence[bool],
) -> None:
    parent, frame = 0, 0
    for i, (axis, offset, length, mass, has_body) in enumerate(
        zip(axes, offsets, lengths, masses, inertial, strict=True), start=1
    ):
        placement = pin.SE3(np.eye(3), offset)
        joint = pin.JointModelRevoluteUnaligned(axis)
        parent = model.addJoint(parent, joint, placement, f"joint{i}")
        inertia = _link_inertia(mass, length) if has_body else _vertical_rod(mass, length)
        model.appendBodyToJoint(parent, inertia, pin.SE3.Identity())
        frame = model.addJointFrame(parent, frame)
        frame = model.addBodyFrame(f"link{i}", parent, pin.SE3.Identity(), frame)
    tip = pin.SE3(np.eye(3), np.array([lengths[-1], 0.0, 0.0]))
    model.addFrame(pin.Frame("end_effector", parent, frame, tip, pin.FrameType.OP_FRAME))


def _vertical_rod(mass: float, length: float) -> pin.Inertia:
    across = mass * length**2 / 12.0
    along = mass * ROD_RADIUS**2 / 2.0
    return pin.Inertia(mass, np.array([0.0, 0.0, length / 2]), np.diag([across, across, along]))


def planar_arm(
    lengths: Sequence[float] = (0.5, 0.5),
    masses: Sequence[float] = (1.0, 1.0),
    *,
    vertical: bool = True,
    velocity_limit: float = 10.0,
    effort_limit: Sequence[float] | None = None,
    name: str = "",
) -> Robot:
    """A planar nR arm of uniform rods (defaults: 2R, 0.5 m and 1 kg per link).

    ``vertical`` puts gravity along -y (the arm moves in a vertical plane);
    otherwise there is no gravity. Joints are limited to [-pi, pi], velocity
    to ``velocity_limit`` (rad/s); effort limits default to twice the largest
    static gravity torque of each joint (at least 5 N m).
    """
    _check(lengths, masses)
    n = len(lengths)
    model = pin.Model()
    model.name = name or f"planar-{n}r"
    offsets = [np.zeros(3)] + [np.array([length, 0.0, 0.0]) for length in lengths[:-1]]
    _chain(model, [np.array([0.0, 0.0, 1.0])] * n, offsets, lengths, masses, [True] * n)
    model.gravity = pin.Motion(np.array([0.0, -GRAVITY if vertical else 0.0, 0.0]), np.zeros(3))
    if effort_limit is None:
        # Static gravity torque of each joint with the arm stretched out horizontally.
        length, mass = np.asarray(lengths, dtype=np.float64), np.asarray(masses, dtype=np.float64)
        joint_at = np.concatenate([[0.0], np.cumsum(length)[:-1]])
        com_at = joint_at + length / 2
        static = [GRAVITY * np.sum(mass[i:] * (com_at[i:] - joint_at[i])) for i in range(n)]
        effort_limit = np.maximum(5.0, 2 * np.asarray(static))
    _add_limits(model, velocity_limit, effort_limit)
    return Robot(model, [f"joint{i}" for i in range(1, n + 1)], "end_effector", model.name)


def anthropomorphic_3r(
    lengths: Sequence[float] = (0.4, 0.5, 0.5),
    masses: Sequence[float] = (2.0, 1.5, 1.0),
    *,
    velocity_limit: float = 10.0,
    effort_limit: Sequence[float] = (20.0, 40.0, 20.0),
    name: str = "anthropomorphic-3r",
) -> Robot:
    """A vertical base joint (link 1 of height l_1 along z) and two pitch joints.

    Positive q_2 and q_3 raise the arm; q = 0 stretches it horizontally along x.
    """
    _check(lengths, masses, 3)
    model = pin.Model()
    model.name = name
    z, pitch = np.array([0.0, 0.0, 1.0]), np.array([0.0, -1.0, 0.0])
    offsets = [np.zeros(3), np.array([0.0, 0.0, lengths[0]]), np.array([lengths[1], 0.0, 0.0])]
    _chain(model, [z, pitch, pitch], offsets, lengths, masses, [False, True, True])
    model.gravity = pin.Motion(np.array([0.0, 0.0, -GRAVITY]), np.zeros(3))
    _add_limits(model, velocity_limit, effort_limit)
    return Robot(model, ["joint1", "joint2", "joint3"], "end_effector", name)

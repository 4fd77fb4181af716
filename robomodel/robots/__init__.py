"""Robot models on Pinocchio: arms from example-robot-data's URDFs, planar arms, plants.

>>> from robomodel import robots
>>> robot = robots.load("baxter-left-arm")
>>> robot.n_joints, robot.end_effector
(7, 'left_gripper')
"""

from __future__ import annotations

import importlib.metadata
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from functools import cache
from pathlib import Path

from robomodel.errors import ConfigError
from robomodel.robots.planar import anthropomorphic_3r, planar_arm
from robomodel.robots.plant import ConstantForce, ForceField, Payload, Plant, ViscousForceField
from robomodel.robots.robot import Limits, Pose, Robot

__all__ = [
    "ConstantForce",
    "ForceField",
    "Limits",
    "Payload",
    "Plant",
    "Pose",
    "Robot",
    "RobotSpec",
    "ViscousForceField",
    "available",
    "load",
    "spec",
    "urdf_path",
]

_OWN_URDFS = Path(__file__).parent / "urdf"


@dataclass(frozen=True)
class RobotSpec:
    """Where a named robot comes from: a URDF and the joints in play, or a builder."""

    name: str
    description: str
    joints: tuple[str, ...] = ()
    end_effector: str = ""
    urdf: str = ""  # relative to example-robot-data's robots/ folder, or ours (own=True)
    own: bool = False
    build: Callable[[], Robot] | None = None


def _arm(name: str, description: str, urdf: str, joints: Sequence[str], ee: str, **kw) -> RobotSpec:
    return RobotSpec(name, description, tuple(joints), ee, urdf, **kw)


def _baxter(side: str) -> RobotSpec:
    joints = [f"{side}_{j}" for j in ("s0", "s1", "e0", "e1", "w0", "w1", "w2")]
    return _arm(
        f"baxter-{side}-arm",
        f"Rethink Baxter, {side} arm (7 DoF); the rest of the robot locked",
        "baxter_description/urdf/baxter.urdf",
        joints,
        f"{side}_gripper",
    )


_SPECS = {
    s.name: s
    for s in (
        _arm(
            "tiago-arm",
            "PAL TIAGo arm (7 DoF); torso, head, hand and wheels locked at zero",
            "tiago_description/robots/tiago.urdf",
            [f"arm_{i}_joint" for i in range(1, 8)],
            "arm_tool_link",
        ),
        _baxter("left"),
        _baxter("right"),
        _arm(
            "pr2-right-arm",
            "Willow Garage PR2, right arm (7 DoF); torso, head, left arm, gripper locked",
            "pr2_description/urdf/pr2.urdf",
            [
                f"r_{j}_joint"
                for j in (
                    "shoulder_pan",
                    "shoulder_lift",
                    "upper_arm_roll",
                    "elbow_flex",
                    "forearm_roll",
                    "wrist_flex",
                    "wrist_roll",
                )
            ],
            "r_gripper_tool_frame",
        ),
        _arm(
            "panda",
            "Franka Emika Panda (7 DoF); fingers locked",
            "panda_description/urdf/panda.urdf",
            [f"panda_joint{i}" for i in range(1, 8)],
            "panda_hand_tcp",
        ),
        _arm(
            "ur5",
            "Universal Robots UR5 (6 DoF)",
            "ur_description/urdf/ur5_robot.urdf",
            [
                "shoulder_pan_joint",
                "shoulder_lift_joint",
                "elbow_joint",
                "wrist_1_joint",
                "wrist_2_joint",
                "wrist_3_joint",
            ],
            "tool0",
        ),
        _arm(
            "icub-left-arm",
            "iCub left arm: 3 shoulder joints and the elbow, as in the iCub reaching studies",
            "icub_description/robots/icub.urdf",
            ["l_shoulder_pitch", "l_shoulder_roll", "l_shoulder_yaw", "l_elbow"],
            "l_hand",
        ),
        _arm(
            "kinova",
            "Kinova Jaco2 j2s6s200 (6 DoF, continuous joints); fingers locked",
            "kinova_description/robots/kinova.urdf",
            [f"j2s6s200_joint_{i}" for i in range(1, 7)],
            "j2s6s200_end_effector",
        ),
        _arm(
            "xarm7",
            "UFACTORY xArm7 (7 DoF)",
            "xarm_description/urdf/xarm7.urdf",
            [f"joint{i}" for i in range(1, 8)],
            "link_eef",
        ),
        _arm(
            "kuka-iiwa",
            "KUKA LBR iiwa 7 R800 (7 DoF), the arm of the bundled KUKA data; robomodel's "
            "URDF from published CAD inertias, see robots/urdf/README.md",
            "kuka_iiwa7.urdf",
            [f"iiwa_joint_{i}" for i in range(1, 8)],
            "iiwa_link_ee",
            own=True,
        ),
        _arm(
            "kuka-iiwa14",
            "KUKA LBR iiwa 14 R820 (7 DoF); robomodel's URDF, see robots/urdf/README.md",
            "kuka_iiwa14.urdf",
            [f"iiwa_joint_{i}" for i in range(1, 8)],
            "iiwa_link_ee",
            own=True,
        ),
        RobotSpec(
            "planar-2r",
            "planar 2R arm in a vertical plane: links 0.5 m, 1 kg",
            ("joint1", "joint2"),
            build=lambda: planar_arm(name="planar-2r"),
        ),
        RobotSpec(
            "planar-3r",
            "planar 3R arm in a vertical plane: links 0.4 m, 1 kg",
            ("joint1", "joint2", "joint3"),
            build=lambda: planar_arm((0.4, 0.4, 0.4), (1.0, 1.0, 1.0), name="planar-3r"),
        ),
        RobotSpec(
            "anthropomorphic-3r",
            "vertical base joint and two pitch joints: links 0.4, 0.5, 0.5 m; 2, 1.5, 1 kg",
            ("joint1", "joint2", "joint3"),
            build=anthropomorphic_3r,
        ),
    )
}


def urdf_path(relative: str) -> Path:
    """Absolute path of a URDF that example-robot-data installs (under its robots/ folder)."""
    suffix = "share/example-robot-data/robots/" + relative
    for file in importlib.metadata.files("example-robot-data") or ():
        if str(file).endswith(suffix):
            return Path(file.locate())
    raise ConfigError(f"example-robot-data does not ship {relative}")


def available() -> list[str]:
    """Names that :func:`load` accepts."""
    return sorted(_SPECS)


def spec(name: str) -> RobotSpec:
    """What the robot ``name`` is and where it comes from."""
    if name not in _SPECS:
        raise ConfigError(f"unknown robot {name!r}; available: {', '.join(available())}")
    return _SPECS[name]


@cache
def _load(name: str, joint_names: tuple[str, ...] | None) -> Robot:
    s = _SPECS[name]
    if s.build is not None:
        robot = s.build()
        if joint_names is None or joint_names == robot.joint_names:
            return robot
        return Robot(robot.model, joint_names, robot.end_effector, name=name)
    path = _OWN_URDFS / s.urdf if s.own else urdf_path(s.urdf)
    return Robot.from_urdf(path, joint_names or s.joints, s.end_effector, name=name)


def load(name: str, joint_names: Sequence[str] | None = None) -> Robot:
    """The robot ``name``, its joints ordered as ``joint_names`` (default: the chain's order).

    A robot is built once per joint order and shared by every caller, so it is
    immutable: its attributes cannot be set and :attr:`Robot.model` returns a
    copy, so that no caller can change what another one gets. Variants are new
    robots (:meth:`Robot.with_payload`, :meth:`Robot.with_gravity`).
    """
    s = spec(name)
    if joint_names is not None and set(joint_names) != set(s.joints):
        raise ConfigError(f"{name} has joints {list(s.joints)}, not {list(joint_names)}")
    # Parsing a URDF takes tens of milliseconds; a robot in one joint order is built once.
    return _load(name, None if joint_names is None else tuple(joint_names))

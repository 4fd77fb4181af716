"""Robot models on Pinocchio: arms from example-robot-data's URDFs, planar arms, plants.

A robot is named by a registry name (:func:`available`, ``robomodel robots list``) or by
the path of a URDF file (:func:`resolve`):

>>> from robomodel import robots
>>> robot = robots.load("baxter-left-arm")
>>> robot.n_joints, robot.end_effector
(7, 'left_gripper')
>>> ur10 = robots.resolve(robots.urdf_path("ur_description/urdf/ur10_robot.urdf"))
>>> ur10.n_joints, ur10.end_effector
(6, 'tool0')
"""

from __future__ import annotations

import hashlib
import importlib.metadata
import itertools
import os
from collections.abc import Callable, Iterator, Sequence
from contextlib import contextmanager
from dataclasses import dataclass
from functools import cache
from pathlib import Path

import numpy as np
import pinocchio as pin

from robomodel.errors import ConfigError, DataError
from robomodel.robots.planar import anthropomorphic_3r, planar_arm
from robomodel.robots.plant import ConstantForce, ForceField, Payload, Plant, ViscousForceField
from robomodel.robots.robot import Limits, Pose, Robot

__all__ = [
    "MAX_URDF_BYTES",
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
    "from_urdf_text",
    "is_registered",
    "load",
    "register",
    "registered",
    "require_dynamics",
    "resolve",
    "spec",
    "unregister",
    "urdf_digest",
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
    # relative to example-robot-data's robots/ folder, or ours (own=True), or an absolute path
    urdf: str = ""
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
    if Path(s.urdf).is_absolute():  # a robot a user registered (register)
        return from_urdf_text(
            _read_urdf(s.urdf), joint_names or s.joints, s.end_effector, name=name, source=s.urdf
        )
    path = _OWN_URDFS / s.urdf if s.own else urdf_path(s.urdf)
    return Robot.from_urdf(path, joint_names or s.joints, s.end_effector, name=name)


def register(robot: RobotSpec) -> RobotSpec:
    """Add ``robot`` to the registry, so that every command and study knows it by name.

    >>> from robomodel import robots
    >>> arm = robots.RobotSpec("my-ur5", "our UR5", urdf=str(robots.urdf_path(
    ...     "ur_description/urdf/ur5_robot.urdf")), end_effector="tool0",
    ...     joints=robots.spec("ur5").joints)
    >>> with robots.registered(arm):
    ...     robots.load("my-ur5").n_joints
    6
    """
    if not isinstance(robot, RobotSpec):
        raise ConfigError(f"register takes a RobotSpec, not {type(robot).__name__}")
    if robot.name in _SPECS:
        raise ConfigError(f"a robot named {robot.name!r} is already registered")
    if robot.build is None and not (robot.urdf and robot.joints and robot.end_effector):
        raise ConfigError(f"{robot.name}: give a urdf, its joints and an end_effector")
    _SPECS[robot.name] = robot
    return robot


def unregister(name: str) -> None:
    """Remove the robot ``name`` from the registry (ConfigError if there is none)."""
    spec(name)
    del _SPECS[name]
    _load.cache_clear()  # a later robot of the same name must not get this one's model


@contextmanager
def registered(robot: RobotSpec) -> Iterator[RobotSpec]:
    """``robot`` registered for the duration of a ``with`` block (tests, notebooks)."""
    register(robot)
    try:
        yield robot
    finally:
        if robot.name in _SPECS:
            unregister(robot.name)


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


# -- any robot: a registry name or a URDF file ---------------------------------------------

MAX_URDF_BYTES = 16 * 2**20
"""The largest URDF :func:`resolve` reads (the largest of example-robot-data's is 0.5 MB)."""

# ROS-Industrial's name for the tool flange (REP-I0005): the tip frame where a chain ends in
# several frames (UR's URDFs end in ee_link and tool0).
_TOOL_FRAME = "tool0"


def urdf_digest(robot: str | None) -> str | None:
    """SHA-256 of the URDF file ``robot`` names (at most :data:`MAX_URDF_BYTES` read); None
    for a registry name or anything that is not a file. A study's cells on a URDF are those
    of its content, not of its path: an edited file reruns them, a moved one does not."""
    if not robot or is_registered(robot) or not Path(robot).is_file():
        return None
    with open(robot, "rb") as f:
        return hashlib.sha256(f.read(MAX_URDF_BYTES + 1)).hexdigest()


def is_registered(robot: object) -> bool:
    """Whether ``robot`` is a name of the registry (:func:`available`)."""
    return isinstance(robot, str) and robot in _SPECS


def resolve(
    robot: str | os.PathLike[str] | Robot,
    joints: Sequence[str] | None = None,
    end_effector: str | None = None,
    *,
    any_tip: bool = False,
) -> Robot:
    """The robot ``robot``: a registry name (:func:`load`) or the path of a URDF file.

    A registry name comes first: a file of the same name is not read. For a URDF:

    - the joints default to every 1-DoF joint (revolute, continuous, prismatic) of the
      model, from the root to the tip; they must form one chain (a tree, such as a two-armed
      robot, needs ``joints``); other joints are locked at their neutral value;
    - the end effector defaults to the tip of the chain: the leaf link rigidly attached to
      the last joint (the last link below it, or the link at the end of its fixed joints).
      Where several leaves end the chain, the one named ``tool0`` (ROS-Industrial's tool
      flange) is chosen; otherwise a ConfigError names the candidates;
    - the robot's name is the path as given, so data and models record it.

    The file is read once (at most :data:`MAX_URDF_BYTES`) and parsed by Pinocchio alone:
    no mesh or ``package://`` path is followed, since kinematics and dynamics need no
    geometry. The robot keeps the text (:attr:`Robot.urdf`) so that a model fitted on it
    saves it and loads without the file.

    Parameters
    ----------
    robot : a registry name, a URDF path, or a Robot (returned as it is when neither
        ``joints`` nor ``end_effector`` asks for another one).
    joints : the moving joints, in the order the data lists them.
    end_effector : the frame of :meth:`Robot.fk` and :meth:`Robot.jacobian`.
    any_tip : where the chain ends in several frames, take the first (in the URDF's
        order) instead of failing: for dynamics models, which do not use the end effector.

    Raises
    ------
    ConfigError : a missing file, an unknown joint or frame, a joint that is not 1-DoF, a
        chain whose tip is ambiguous.
    DataError : a file that is not a URDF Pinocchio can read, or too large.
    """
    if isinstance(robot, Robot):
        if joints is None and end_effector is None:
            return robot
        return Robot(
            robot.model,
            robot.joint_names if joints is None else tuple(joints),
            end_effector or robot.end_effector,
            robot.name,
            robot.source,
            robot.urdf,
        )
    if isinstance(robot, str) and robot in _SPECS:
        named = load(robot, None if joints is None else tuple(joints))
        if end_effector is None or end_effector == named.end_effector:
            return named
        return Robot(named.model, named.joint_names, end_effector, named.name, named.source)
    if not isinstance(robot, str | os.PathLike):
        raise ConfigError(f"a robot is a registry name or a URDF path, got {robot!r}")
    name = os.fspath(robot)
    if not name:
        raise ConfigError(_UNKNOWN.format(name="", names=", ".join(available())))
    return from_urdf_text(
        _read_urdf(name), joints, end_effector, name=name, source=name, any_tip=any_tip
    )


_UNKNOWN = (
    "unknown robot {name!r}: neither a robot of the registry ({names}) nor a URDF file; "
    "give a registry name (robomodel robots list) or a path to a URDF"
)


def _read_urdf(name: str) -> str:
    """The text of the URDF file ``name``, bounded; ConfigError or DataError naming it."""
    path = Path(name)
    if not path.exists():
        raise ConfigError(_UNKNOWN.format(name=name, names=", ".join(available())))
    if not path.is_file():
        raise ConfigError(f"{name}: not a file (a robot is a registry name or a URDF file)")
    with path.open("rb") as f:
        raw = f.read(MAX_URDF_BYTES + 1)
    if len(raw) > MAX_URDF_BYTES:
        raise DataError(f"{name}: larger than {MAX_URDF_BYTES} bytes, refused as a URDF")
    try:
        return raw.decode("utf-8")
    except UnicodeDecodeError as err:
        raise DataError(f"{name}: not a URDF (not UTF-8 text: {err.reason})") from None


def from_urdf_text(
    text: str,
    joints: Sequence[str] | None = None,
    end_effector: str | None = None,
    *,
    name: str,
    source: str = "",
    any_tip: bool = False,
) -> Robot:
    """The robot of the URDF ``text`` (see :func:`resolve` for the defaults).

    This is how a saved model rebuilds its robot: from the text it embeds, without
    opening any file. ``name`` names the robot in errors and records; ``any_tip`` as in
    :func:`resolve`.
    """
    if not isinstance(text, str) or len(text.encode("utf-8", "replace")) > MAX_URDF_BYTES:
        raise DataError(f"{name}: a URDF must be text of at most {MAX_URDF_BYTES} bytes")
    try:
        model = pin.buildModelFromXML(text)
    except (ValueError, RuntimeError) as err:
        raise DataError(f"{name}: not a URDF that Pinocchio can read ({err})") from None
    if joints is None:
        chosen = _chain(model, name)
    else:
        chosen = tuple(joints)
        _check_joints(model, chosen, name)
    if not chosen:
        raise ConfigError(f"{name}: the URDF has no 1-DoF joint to move")
    if end_effector is None:
        end_effector = _tip(model, chosen, name, any_tip)
    elif not model.existFrame(end_effector):
        raise ConfigError(
            f"{name}: no frame {end_effector!r}; its links are "
            f"{', '.join(f.name for f in model.frames if f.type == pin.FrameType.BODY)}"
        )
    return Robot(model, chosen, end_effector, name=name, source=source, urdf=text)


def _one_dof(model: pin.Model, joint_id: int) -> bool:
    return model.joints[joint_id].nv == 1


def _chain(model: pin.Model, name: str) -> tuple[str, ...]:
    """The 1-DoF joints of ``model`` root to tip; ConfigError where they branch."""
    moving = [j for j in range(1, model.njoints) if _one_dof(model, j)]
    for previous, child in itertools.pairwise(moving):
        above = _moving_ancestor(model, child)
        if above != previous:
            siblings = [model.names[j] for j in moving if _moving_ancestor(model, j) == above]
            where = f"below {model.names[above]}" if above else "at the root"
            raise ConfigError(
                f"{name}: the moving joints form a tree, not one chain ({', '.join(siblings)} "
                f"branch off {where}); name the joints of one chain (joints=, --joints)"
            )
    return tuple(model.names[j] for j in moving)


def _moving_ancestor(model: pin.Model, joint_id: int) -> int:
    """The nearest 1-DoF joint above ``joint_id`` (0: none)."""
    j = model.parents[joint_id]
    while j > 0 and not _one_dof(model, j):
        j = model.parents[j]
    return j


def _check_joints(model: pin.Model, joints: tuple[str, ...], name: str) -> None:
    if len(set(joints)) != len(joints):
        raise ConfigError(f"{name}: joints {list(joints)} name a joint twice")
    for joint in joints:
        if not model.existJointName(joint):
            known = [model.names[j] for j in range(1, model.njoints)]
            raise ConfigError(f"{name}: no joint {joint!r}; its joints are {', '.join(known)}")
        j = model.getJointId(joint)
        if not _one_dof(model, j):
            raise ConfigError(
                f"{name}: joint {joint!r} is a {model.joints[j].shortname()} joint with "
                f"{model.joints[j].nv} degrees of freedom; only 1-DoF joints can be moved"
            )


def _tip(model: pin.Model, joints: tuple[str, ...], name: str, any_tip: bool = False) -> str:
    """The leaf link rigidly attached to the last of ``joints`` (see :func:`resolve`)."""
    ids = [model.getJointId(j) for j in joints]

    def ancestors(j: int) -> set[int]:
        out = set()
        while j > 0:
            out.add(j)
            j = model.parents[j]
        return out

    last = [j for j in ids if set(ids) <= ancestors(j)] or ([max(ids)] if any_tip else [])
    if not last:
        raise ConfigError(
            f"{name}: joints {list(joints)} do not lie on one chain, so there is no tip; "
            "name the end effector (end_effector=, --end-effector)"
        )
    bodies = [
        i
        for i, f in enumerate(model.frames)
        if f.type == pin.FrameType.BODY and f.parentJoint == last[0]
    ]
    # A body is a leaf when no other body of the same rigid link hangs below it.
    parents = {model.frames[model.frames[i].parentFrame].parentFrame for i in bodies}
    leaves = [model.frames[i].name for i in bodies if i not in parents] or [
        model.frames[i].name for i in bodies
    ]
    if len(leaves) == 1 or (any_tip and _TOOL_FRAME not in leaves):
        return leaves[0]
    if _TOOL_FRAME in leaves:
        return _TOOL_FRAME
    raise ConfigError(
        f"{name}: the chain ends in several frames ({', '.join(leaves)}); name the end "
        "effector (end_effector=, --end-effector)"
    )


def require_dynamics(robot: Robot, who: str = "") -> Robot:
    """``robot`` if its model has masses for dynamics; DataError naming it otherwise.

    The joint-space inertia M at the neutral posture must be positive definite: a URDF
    whose links have no ``<inertial>`` (a kinematic model) moves no mass, and dynamics,
    simulation and identification need it. Returns ``robot``.
    """
    M = robot.mass_matrix(robot.neutral())
    try:
        np.linalg.cholesky(M)
    except np.linalg.LinAlgError:
        light = [j for j, m in zip(robot.joint_names, np.diag(M), strict=True) if not m > 0]
        what = f"joints {', '.join(light)} move no mass" if light else "M(q) is singular"
        raise DataError(
            f"{who + ': ' if who else ''}{robot.name} has no usable masses ({what}); "
            "dynamics need a URDF with <inertial> on its links"
        ) from None
    return robot

"""robots.resolve: a registry name or a URDF path, with named errors for bad files."""

import shutil

import numpy as np
import pinocchio as pin
import pytest

from robomodel import collect, robots
from robomodel.errors import ConfigError, DataError

UR10 = "ur_description/urdf/ur10_robot.urdf"
UR10_JOINTS = (
    "shoulder_pan_joint",
    "shoulder_lift_joint",
    "elbow_joint",
    "wrist_1_joint",
    "wrist_2_joint",
    "wrist_3_joint",
)


@pytest.fixture
def ur10(tmp_path):
    """A copy of example-robot-data's UR10 URDF (not in the registry) in a folder of its own."""
    path = tmp_path / "ur10_robot.urdf"
    shutil.copy(robots.urdf_path(UR10), path)
    return path


def _link(name, mass=1.0, inertial=True):
    body = (
        f'<inertial><origin xyz="0 0 0.1"/><mass value="{mass}"/>'
        '<inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/></inertial>'
        if inertial
        else ""
    )
    return f'<link name="{name}">{body}</link>'


def _joint(name, parent, child, kind="revolute"):
    limit = '<limit lower="-2" upper="2" effort="10" velocity="2"/>' if kind == "revolute" else ""
    return (
        f'<joint name="{name}" type="{kind}"><parent link="{parent}"/><child link="{child}"/>'
        f'<origin xyz="0 0 0.3"/><axis xyz="0 1 0"/>{limit}</joint>'
    )


def _urdf(tmp_path, *parts, name="arm.urdf"):
    path = tmp_path / name
    path.write_text('<?xml version="1.0"?><robot name="arm">' + "".join(parts) + "</robot>")
    return path


def _two_link(tmp_path, inertial=True, extra=()):
    return _urdf(
        tmp_path,
        _link("base"),
        _link("l1", inertial=inertial),
        _link("l2", inertial=inertial),
        _joint("j1", "base", "l1"),
        _joint("j2", "l1", "l2"),
        *extra,
    )


def test_a_urdf_not_in_the_registry_gives_its_chain_and_the_tool_frame(ur10):
    robot = robots.resolve(str(ur10))
    assert robot.joint_names == UR10_JOINTS
    # The chain ends in ee_link and tool0, both on wrist_3_link: tool0 breaks the tie.
    assert robot.end_effector == "tool0"
    assert robot.name == str(ur10)  # the path as given
    assert robot.source == str(ur10)
    assert robot.urdf == ur10.read_text()


def test_fk_jacobian_and_rnea_agree_with_pinocchio_on_the_same_file(ur10):
    robot = robots.resolve(ur10)
    model = pin.buildModelFromUrdf(str(ur10))
    data = model.createData()
    frame = model.getFrameId("tool0")
    rng = np.random.default_rng(0)
    for _ in range(3):
        q, dq, ddq = rng.uniform(-2, 2, (3, 6))
        pin.framesForwardKinematics(model, data, q)
        np.testing.assert_allclose(robot.position(q), data.oMf[frame].translation, atol=1e-12)
        J = pin.computeFrameJacobian(model, data, q, frame, pin.LOCAL_WORLD_ALIGNED)
        np.testing.assert_allclose(robot.jacobian(q), J, atol=1e-12)
        tau = pin.rnea(model, data, q, dq, ddq)
        np.testing.assert_allclose(robot.inverse_dynamics(q, dq, ddq), tau, atol=1e-9)


def test_joints_set_the_column_order_and_the_tip_follows_the_chain(ur10):
    reordered = robots.resolve(ur10, joints=UR10_JOINTS[::-1])
    natural = robots.resolve(ur10)
    q = np.linspace(-1, 1, 6)
    np.testing.assert_allclose(reordered.position(q[::-1]), natural.position(q), atol=1e-12)
    # Only the first three joints: the rest are locked at zero and the tip is the forearm.
    arm = robots.resolve(ur10, joints=UR10_JOINTS[:3])
    assert arm.n_joints == 3 and arm.end_effector == "forearm_link"
    np.testing.assert_allclose(
        arm.position(q[:3], frame="tool0"), natural.position(np.r_[q[:3], 0, 0, 0]), atol=1e-12
    )


def test_an_end_effector_can_be_named(ur10):
    robot = robots.resolve(ur10, end_effector="ee_link")
    assert robot.end_effector == "ee_link"
    with pytest.raises(ConfigError, match=r"ur10_robot.urdf: no frame 'hand'.*tool0"):
        robots.resolve(ur10, end_effector="hand")


def test_a_registry_name_comes_first_and_is_the_shared_robot(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    (tmp_path / "ur5").write_text("not a URDF")  # a file of the same name is not read
    assert robots.resolve("ur5") is robots.load("ur5")
    assert robots.resolve("ur5").urdf == ""
    moved = robots.resolve("planar-2r", joints=("joint2", "joint1"))
    assert moved is robots.load("planar-2r", ("joint2", "joint1"))
    assert robots.resolve("planar-2r", end_effector="link1").end_effector == "link1"
    robot = robots.load("panda")
    assert robots.resolve(robot) is robot


def test_the_tip_of_a_tree_or_an_ambiguous_chain_is_a_named_error():
    with pytest.raises(ConfigError, match=r"tree.*panda_finger_joint1, panda_finger_joint2.*"):
        robots.resolve(robots.urdf_path("panda_description/urdf/panda.urdf"))
    panda = robots.resolve(
        robots.urdf_path("panda_description/urdf/panda.urdf"),
        joints=[f"panda_joint{i}" for i in range(1, 8)],
    )
    assert panda.end_effector == "panda_hand_tcp"  # the registry's, found as the chain's tip
    kinova = robots.urdf_path("kinova_description/robots/kinova.urdf")
    with pytest.raises(ConfigError, match=r"several frames \(j2s6s200_end_effector, .*tip_1"):
        robots.resolve(kinova, joints=[f"j2s6s200_joint_{i}" for i in range(1, 7)])


@pytest.mark.parametrize(
    ("content", "error", "match"),
    [
        ("hello", DataError, r"bad.urdf: not a URDF that Pinocchio can read"),
        ("<robot name='x'></robot>", DataError, r"bad.urdf: not a URDF"),
        (b"\xff\xfe<robot", DataError, r"bad.urdf: not a URDF \(not UTF-8"),
        ("<robot name='x'><link name='a'/></robot>", ConfigError, r"bad.urdf: .*no 1-DoF joint"),
    ],
)
def test_a_file_that_is_not_a_urdf_is_a_named_error(tmp_path, content, error, match):
    path = tmp_path / "bad.urdf"
    if isinstance(content, bytes):
        path.write_bytes(content)
    else:
        path.write_text(content)
    with pytest.raises(error, match=match):
        robots.resolve(path)


def test_missing_files_folders_and_huge_files_are_refused(tmp_path, monkeypatch):
    with pytest.raises(
        ConfigError, match=r"unknown robot 'no-such.urdf': neither a robot of the registry"
    ):
        robots.resolve("no-such.urdf")
    with pytest.raises(ConfigError, match="not a file"):
        robots.resolve(tmp_path)
    path = _two_link(tmp_path)
    monkeypatch.setattr(robots, "MAX_URDF_BYTES", 100)
    with pytest.raises(DataError, match=r"arm.urdf: larger than 100 bytes"):
        robots.resolve(path)
    with pytest.raises(ConfigError, match="registry name or a URDF path"):
        robots.resolve(3)


def test_unknown_and_multi_dof_joints_are_named(tmp_path):
    path = _two_link(
        tmp_path, extra=(_link("float"), _joint("free", "l2", "float", kind="floating"))
    )
    assert robots.resolve(path).joint_names == ("j1", "j2")  # the floating joint is locked
    with pytest.raises(ConfigError, match=r"arm.urdf: no joint 'j3'; its joints are j1, j2"):
        robots.resolve(path, joints=["j1", "j3"])
    with pytest.raises(ConfigError, match=r"joint 'free' is a .* with 6 degrees of freedom"):
        robots.resolve(path, joints=["j1", "free"])
    with pytest.raises(ConfigError, match="twice"):
        robots.resolve(path, joints=["j1", "j1"])


def test_mesh_paths_are_never_followed(tmp_path):
    geometry = (
        '<visual><geometry><mesh filename="package://nowhere/meshes/l1.stl"/></geometry></visual>'
        '<collision><geometry><mesh filename="file:///nowhere/l1.dae"/></geometry></collision>'
    )
    path = _urdf(
        tmp_path,
        _link("base"),
        _link("l1").replace("</link>", geometry + "</link>"),
        _joint("j1", "base", "l1"),
    )
    robot = robots.resolve(path)
    assert robot.joint_names == ("j1",) and robot.end_effector == "l1"


def test_a_robot_is_rebuilt_from_its_text_without_the_file(ur10):
    text = ur10.read_text()
    ur10.unlink()
    robot = robots.from_urdf_text(text, UR10_JOINTS, "tool0", name="ur10")
    assert robot.n_joints == 6 and robot.urdf == text
    with pytest.raises(DataError, match=r"ur10: not a URDF"):
        robots.from_urdf_text("<robot/>", name="ur10")


def test_dynamics_need_masses(tmp_path):
    light = _two_link(tmp_path, inertial=False)
    robot = robots.resolve(light)
    assert robot.position(np.zeros(2)).shape == (3,)  # kinematics need no masses
    with pytest.raises(DataError, match=r"arm.urdf has no usable masses \(joints j1, j2 move no"):
        robots.require_dynamics(robot)
    with pytest.raises(DataError, match="no usable masses"):
        collect.babbling(light, 1, 50.0, duration=0.1)
    assert robots.require_dynamics(robots.resolve(_two_link(tmp_path))) is not None


def test_a_urdf_digest_is_of_the_content_not_the_path(ur10, tmp_path):
    import hashlib

    digest = robots.urdf_digest(str(ur10))
    assert digest == hashlib.sha256(ur10.read_bytes()).hexdigest()
    moved = tmp_path / "moved" / "arm.urdf"
    moved.parent.mkdir()
    shutil.copy(ur10, moved)
    assert robots.urdf_digest(str(moved)) == digest  # a moved file keeps its cells
    moved.write_text(moved.read_text().replace("ur10", "ur10-edited", 1))
    assert robots.urdf_digest(str(moved)) != digest  # an edited one does not
    assert robots.urdf_digest("panda") is None and robots.urdf_digest(None) is None
    assert robots.urdf_digest(str(tmp_path / "missing.urdf")) is None

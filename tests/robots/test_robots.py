import numpy as np
import pinocchio as pin
import pytest

from robomodel import datasets
from robomodel.errors import ConfigError, DataError
from robomodel.robots import available, load, planar_arm

ROBOTS = available()


def _configurations(robot, n=4, seed=0):
    return robot.limits.sample(np.random.default_rng(seed), n, margin=0.1)


def test_every_robot_of_the_issue_is_available():
    expected = {
        "tiago-arm",
        "baxter-left-arm",
        "baxter-right-arm",
        "pr2-right-arm",
        "panda",
        "ur5",
        "icub-left-arm",
        "kinova",
        "xarm7",
        "kuka-iiwa",
        "planar-2r",
        "planar-3r",
        "anthropomorphic-3r",
    }
    assert expected <= set(ROBOTS)


@pytest.mark.parametrize("name", ROBOTS)
def test_rnea_of_aba_gives_back_the_torque(name):
    robot = load(name)
    rng = np.random.default_rng(1)
    q = _configurations(robot)
    dq = rng.normal(size=q.shape)
    tau = rng.normal(scale=5.0, size=q.shape)
    ddq = robot.forward_dynamics(q, dq, tau)
    np.testing.assert_allclose(robot.inverse_dynamics(q, dq, ddq), tau, atol=1e-8 * 100)


@pytest.mark.parametrize("name", ROBOTS)
def test_mass_matrix_is_symmetric_positive_definite_and_consistent(name):
    robot = load(name)
    q = _configurations(robot)
    M = robot.mass_matrix(q)
    np.testing.assert_allclose(M, np.swapaxes(M, 1, 2), atol=1e-12)
    assert np.all(np.linalg.eigvalsh(M) > 0)
    # tau = M ddq + h(q, dq): RNEA with zero velocity and gravity is M ddq.
    ddq = np.random.default_rng(2).normal(size=q.shape)
    h = robot.nonlinear_effects(q, np.zeros_like(q))
    np.testing.assert_allclose(h, robot.gravity(q), atol=1e-10)
    tau = robot.inverse_dynamics(q, np.zeros_like(q), ddq)
    np.testing.assert_allclose(tau - h, np.einsum("nij,nj->ni", M, ddq), atol=1e-8)


@pytest.mark.parametrize("name", ROBOTS)
def test_jacobian_matches_finite_differences(name):
    robot = load(name)
    q = _configurations(robot, n=1)[0]
    J = robot.jacobian(q)
    eps = 1e-6
    pose = robot.fk(q)
    for j in range(robot.n_joints):
        step = np.zeros(robot.n_joints)
        step[j] = eps
        plus, minus = robot.fk(q + step), robot.fk(q - step)
        linear = (plus.position - minus.position) / (2 * eps)
        angular = pin.log3(plus.rotation @ minus.rotation.T) / (2 * eps)
        np.testing.assert_allclose(J[:3, j], linear, atol=1e-6)
        np.testing.assert_allclose(J[3:, j], angular, atol=1e-6)
    np.testing.assert_allclose(np.linalg.norm(pose.quaternion), 1.0)
    assert pose.quaternion[3] >= 0


@pytest.mark.parametrize("name", ROBOTS)
def test_quaternion_and_rotation_agree(name):
    robot = load(name)
    pose = robot.fk(_configurations(robot))
    for R, quat in zip(pose.rotation, pose.quaternion, strict=True):
        np.testing.assert_allclose(pin.Quaternion(quat).toRotationMatrix(), R, atol=1e-12)
    assert pose.as_array().shape == (4, 7)


@pytest.mark.parametrize("name", ROBOTS)
def test_limits_are_stated_and_samples_stay_inside(name):
    robot = load(name)
    limits = robot.limits
    assert limits.lower.shape == limits.upper.shape == (robot.n_joints,)
    assert np.all(limits.lower < limits.upper)
    assert np.all(limits.velocity > 0) and np.all(limits.effort > 0)
    q = limits.sample(np.random.default_rng(0), 100, margin=0.2)
    finite = np.isfinite(limits.lower)
    assert np.all(q[:, finite] >= limits.lower[finite] + 0.2)
    assert np.all(q[:, finite] <= limits.upper[finite] - 0.2)
    assert robot.end_effector in robot.frames


@pytest.mark.parametrize("lengths", [(0.5, 0.5), (0.4, 0.3, 0.2)])
def test_planar_fk_is_the_closed_form(lengths):
    robot = planar_arm(lengths, (1.0,) * len(lengths))
    q = np.random.default_rng(3).uniform(-np.pi, np.pi, size=(20, len(lengths)))
    angles = np.cumsum(q, axis=1)
    x = np.sum(np.asarray(lengths) * np.cos(angles), axis=1)
    y = np.sum(np.asarray(lengths) * np.sin(angles), axis=1)
    np.testing.assert_allclose(robot.position(q), np.stack([x, y, 0 * x], axis=1), atol=1e-12)


def test_anthropomorphic_fk_is_the_closed_form():
    robot = load("anthropomorphic-3r")
    l1, l2, l3 = 0.4, 0.5, 0.5
    q = np.random.default_rng(4).uniform(-np.pi, np.pi, size=(20, 3))
    r = l2 * np.cos(q[:, 1]) + l3 * np.cos(q[:, 1] + q[:, 2])
    z = l1 + l2 * np.sin(q[:, 1]) + l3 * np.sin(q[:, 1] + q[:, 2])
    expected = np.stack([r * np.cos(q[:, 0]), r * np.sin(q[:, 0]), z], axis=1)
    np.testing.assert_allclose(robot.position(q), expected, atol=1e-12)


def test_planar_gravity_torque_is_the_textbook_one():
    # Stretched horizontally, joint 1 holds m1 g l1/2 + m2 g (l1 + l2/2).
    robot = planar_arm((0.5, 0.5), (1.0, 2.0))
    g = robot.gravity([0.0, 0.0])
    np.testing.assert_allclose(g, [9.81 * (0.25 + 2 * 0.75), 9.81 * 2 * 0.25], rtol=1e-12)
    np.testing.assert_allclose(robot.gravity([np.pi / 2, 0.0]), [0.0, 0.0], atol=1e-12)


def test_baxter_data_start_at_the_raised_pose_of_the_readme():
    data = datasets.load("baxter")
    robot = load("baxter-left-arm", data.joint_names)
    for traj in data:
        start, end = robot.position(traj.q[[0, -1]])
        np.testing.assert_allclose(start, [0.29, 0.49, 1.42], atol=0.02)
        assert np.linalg.norm(start - end) < 0.015  # the README: within 8-11 mm


def test_joint_order_is_respected():
    a = load("baxter-left-arm")
    order = ("left_e0", "left_e1", "left_s0", "left_s1", "left_w0", "left_w1", "left_w2")
    b = load("baxter-left-arm", order)
    q = np.random.default_rng(0).uniform(-1, 1, 7)
    perm = [a.joint_names.index(j) for j in order]
    np.testing.assert_allclose(a.position(q[np.argsort(perm)]), b.position(q))
    np.testing.assert_allclose(a.gravity(q[np.argsort(perm)])[perm], b.gravity(q), atol=1e-12)
    assert b.position(np.zeros((4, 7))).shape == (4, 3)


def test_continuous_joints_take_angles():
    robot = load("kinova")
    q = _configurations(robot, n=1)[0]
    turned = q.copy()
    turned[0] += 2 * np.pi  # joint 1 is continuous: a full turn changes nothing
    np.testing.assert_allclose(robot.position(turned), robot.position(q), atol=1e-12)


def test_payload_adds_its_weight_at_the_end_effector():
    robot = load("planar-2r")
    loaded = robot.with_payload(0.5)
    q = np.array([0.3, -0.2])
    J = robot.jacobian(q)[:3]
    expected = robot.gravity(q) + J.T @ np.array([0.0, 0.5 * 9.81, 0.0])
    np.testing.assert_allclose(loaded.gravity(q), expected, atol=1e-12)
    np.testing.assert_allclose(robot.with_gravity([0, 0, 0]).gravity(q), 0.0, atol=1e-12)


def test_bad_input_is_a_config_error():
    robot = load("planar-2r")
    with pytest.raises(ConfigError, match="unknown robot"):
        load("r2d2")
    with pytest.raises(ConfigError, match="shape"):
        robot.fk(np.zeros(3))
    with pytest.raises(ConfigError, match="no frame"):
        robot.fk(np.zeros(2), frame="nowhere")
    with pytest.raises(ConfigError, match="has joints"):
        load("planar-2r", ["joint1", "elbow"])
    with pytest.raises(ConfigError, match="positive"):
        planar_arm((0.5, -1.0), (1.0, 1.0))


def test_kuka_urdf_explains_the_gravity_load_of_the_real_data():
    # The arm moves slowly in the bundled data, so tau is mostly g(q): joint 2 carries
    # 6.5 to 51.6 N m. Our iiwa 7 URDF (published CAD inertias) predicts it within a few N m.
    data = datasets.load("kuka")
    robot = load("kuka-iiwa", data.joint_names)
    q = np.vstack([t.q[::20] for t in data])
    tau = np.vstack([t.tau[::20] for t in data])
    g = robot.gravity(q)
    assert np.sqrt(np.mean((tau[:, 1] - g[:, 1]) ** 2)) < 4.0
    assert np.corrcoef(tau[:, 1], g[:, 1])[0, 1] > 0.99
    # The heavier iiwa 14 over-predicts the same load.
    heavy = load("kuka-iiwa14", data.joint_names).gravity(q)
    assert np.mean(heavy[:, 1]) > np.mean(g[:, 1])


# -- shared robots are immutable ---------------------------------------------------------------


def _snapshot(robot):
    """Everything a mutation of the shared model could change, as plain arrays."""
    model = robot.model
    return {
        "masses": np.array([inertia.mass for inertia in model.inertias]),
        "levers": np.array([inertia.lever for inertia in model.inertias]),
        "inertias": np.array([inertia.inertia for inertia in model.inertias]),
        "gravity": model.gravity.linear.copy(),
        "effort": model.effortLimit.copy(),
        "lower": model.lowerPositionLimit.copy(),
        "placements": np.array([p.homogeneous for p in model.jointPlacements]),
        "gravity_torque": robot.gravity(robot.neutral() + 0.3),
    }


@pytest.mark.parametrize("name", ["planar-2r", "kuka-iiwa"])
def test_no_api_can_change_the_shared_robot(name):
    robot = load(name)
    before = _snapshot(robot)
    # every API that builds a variant or touches the model, and direct writes to what it hands out
    robot.with_payload(5.0, (0.1, 0.0, 0.0))
    robot.with_gravity([0.0, 0.0, 0.0])
    model = robot.model
    model.gravity.linear[:] = 0.0
    model.inertias[1] = pin.Inertia.Zero()
    model.effortLimit[:] = 1.0
    robot.model.gravity = pin.Motion.Zero()
    robot.model.inertias[1].mass = 99.0
    robot.limits.lower[:] = 0.0
    robot.gravity_vector[:] = 0.0
    robot.link_masses[robot.joint_names[0]] = 0.0
    with pytest.raises(AttributeError, match="read-only"):
        robot.end_effector = robot.frames[0]
    with pytest.raises(AttributeError, match="read-only"):
        robot.model = pin.Model()
    with pytest.raises(ValueError):
        robot._q_index[0] = 1  # the column maps are read-only arrays
    for fresh in (robot, load(name)):
        after = _snapshot(fresh)
        for key, value in before.items():
            np.testing.assert_array_equal(after[key], value, err_msg=key)
    assert load(name) is robot  # still one shared robot per joint order


def test_a_robot_does_not_share_the_model_it_was_built_from():
    model = load("planar-2r").model
    from robomodel.robots import Robot

    robot = Robot(model, ["joint1", "joint2"], "end_effector")
    g = robot.gravity([0.0, 0.0])
    model.gravity.linear[:] = 0.0  # the caller's object, not the robot's
    np.testing.assert_array_equal(robot.gravity([0.0, 0.0]), g)


# -- non-finite and complex joint values are refused ----------------------------------------


_CALLS = {
    "fk": (lambda r, a, z: r.fk(a), "q"),
    "position": (lambda r, a, z: r.position(a), "q"),
    "jacobian": (lambda r, a, z: r.jacobian(a), "q"),
    "mass_matrix": (lambda r, a, z: r.mass_matrix(a), "q"),
    "gravity": (lambda r, a, z: r.gravity(a), "q"),
    "inverse_dynamics q": (lambda r, a, z: r.inverse_dynamics(a, z, z), "q"),
    "inverse_dynamics dq": (lambda r, a, z: r.inverse_dynamics(z, a, z), "dq"),
    "inverse_dynamics ddq": (lambda r, a, z: r.inverse_dynamics(z, z, a), "ddq"),
    "forward_dynamics tau": (lambda r, a, z: r.forward_dynamics(z, z, a), "tau"),
    "forward_dynamics dq": (lambda r, a, z: r.forward_dynamics(z, a, z), "dq"),
    "nonlinear_effects": (lambda r, a, z: r.nonlinear_effects(z, a), "dq"),
    "energy": (lambda r, a, z: r.energy(a, z), "q"),
}


@pytest.mark.parametrize("bad", [np.nan, np.inf, -np.inf, 0.5 + 0.5j])
@pytest.mark.parametrize("call", sorted(_CALLS))
def test_non_finite_or_complex_joint_values_are_data_errors(call, bad):
    robot = load("kuka-iiwa")
    run, field = _CALLS[call]
    zero = np.zeros(robot.n_joints)
    one = zero.astype(type(bad))
    one[3] = bad
    with pytest.raises(DataError) as err:
        run(robot, one, zero)
    assert err.value.field == field and err.value.row is None
    assert "column 3" in str(err.value) or "real numbers" in str(err.value)
    # in a batch the error names the first bad row
    batch = np.zeros((5, robot.n_joints), dtype=one.dtype)
    batch[2] = one
    batch[4] = one
    with pytest.raises(DataError) as err:
        run(robot, batch, np.zeros((5, robot.n_joints)))
    assert err.value.field == field
    if np.isrealobj(batch):
        assert err.value.row == 2


def test_non_numbers_are_data_errors_and_finite_values_still_pass():
    robot = load("planar-2r")
    for bad in (["a", "b"], [True, False], [None, 0.0]):
        with pytest.raises(DataError, match="q"):
            robot.fk(bad)
    # integers, float32 and lists are real numbers; a huge finite value is finite
    np.testing.assert_allclose(robot.fk([0, 0]).position, [1.0, 0.0, 0.0])
    np.testing.assert_allclose(robot.fk(np.zeros(2, dtype=np.float32)).position, [1.0, 0.0, 0.0])
    with np.errstate(over="ignore"):  # the fast test's sum of squares overflows, the exact passes
        assert np.isfinite(robot.gravity([1e200, 0.0])).all()


def test_variants_refuse_non_finite_parameters():
    robot = load("planar-2r")
    for kwargs in ({"mass": np.nan}, {"mass": 1j}, {"mass": 1.0, "offset": (np.nan, 0, 0)}):
        with pytest.raises(ConfigError, match="payload"):
            robot.with_payload(**kwargs)
    for g in ([0.0, np.inf, 0.0], [0.0, 0.0], [1j, 0, 0]):
        with pytest.raises(ConfigError, match="gravity"):
            robot.with_gravity(g)
    for kwargs in ({"velocity_limit": np.nan}, {"effort_limit": (np.nan, 1.0)}):
        with pytest.raises(ConfigError):
            planar_arm(**kwargs)

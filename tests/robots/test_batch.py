import numpy as np
import pytest

from robomodel.errors import ConfigError, DataError
from robomodel.robots import available, load
from robomodel.robots.batch import BatchKinematics


@pytest.mark.parametrize("name", available())
def test_batch_kinematics_equals_pinocchio(name):
    robot = load(name)
    batch = BatchKinematics(robot)
    q = robot.limits.sample(np.random.default_rng(0), 40, margin=0.1)
    position, rotation = batch.fk(q)
    pose = robot.fk(q)
    np.testing.assert_allclose(position, pose.position, atol=1e-12)
    np.testing.assert_allclose(rotation, pose.rotation, atol=1e-12)
    J, _, _ = batch.jacobian(q)
    np.testing.assert_allclose(J, robot.jacobian(q), atol=1e-12)


def test_joint_order_of_the_data_is_respected():
    order = ("left_e0", "left_e1", "left_s0", "left_s1", "left_w0", "left_w1", "left_w2")
    robot = load("baxter-left-arm", order)
    q = robot.limits.sample(np.random.default_rng(1), 5, margin=0.1)
    J, position, _ = BatchKinematics(robot).jacobian(q)
    np.testing.assert_allclose(position, robot.position(q), atol=1e-12)
    np.testing.assert_allclose(J, robot.jacobian(q), atol=1e-12)
    with pytest.raises(ConfigError):
        BatchKinematics(robot).fk(np.zeros(7))


def test_non_finite_or_complex_joints_are_data_errors_naming_the_row():
    robot = load("kuka-iiwa")
    batch = BatchKinematics(robot)
    q = np.zeros((4, robot.n_joints))
    q[1, 2] = np.nan
    with pytest.raises(DataError) as err:
        batch.fk(q)
    assert (err.value.field, err.value.row) == ("q", 1)
    with pytest.raises(DataError):
        batch.jacobian(q.astype(complex) + 1j)

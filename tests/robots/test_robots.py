import numpy as np
import pytest

from robomodel import datasets
from robomodel.errors import ConfigError
from robomodel.robots import load


def test_baxter_data_start_at_the_raised_pose_of_the_readme():
    data = datasets.load("baxter")
    robot = load("baxter-left-arm", data.joint_names)
    for traj in data:
        start, end = robot.fk(traj.q[[0, -1]])
        np.testing.assert_allclose(start, [0.29, 0.49, 1.42], atol=0.02)
        assert np.linalg.norm(start - end) < 0.015  # the README: within 8-11 mm


def test_joint_order_is_respected():
    a = load("baxter-left-arm")
    order = ("left_e0", "left_e1", "left_s0", "left_s1", "left_w0", "left_w1", "left_w2")
    b = load("baxter-left-arm", order)
    q = np.random.default_rng(0).uniform(-1, 1, 7)
    perm = [a.joint_names.index(j) for j in order]
    np.testing.assert_allclose(a.fk(q[np.argsort(perm)]), b.fk(q))
    assert b.fk(np.zeros((4, 7))).shape == (4, 3)


def test_unknown_robot_is_a_config_error():
    with pytest.raises(ConfigError, match="unknown robot"):
        load("r2d2")

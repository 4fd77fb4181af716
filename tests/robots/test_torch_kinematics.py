import numpy as np
import pytest
import torch

from robomodel.errors import ConfigError
from robomodel.robots import load
from robomodel.robots.batch import BatchKinematics
from robomodel.robots.torch_kinematics import TorchKinematics


@pytest.mark.parametrize("name", ["tiago-arm", "panda", "baxter-left-arm"])
def test_torch_kinematics_equals_pinocchio(name):
    robot = load(name)
    q = robot.limits.sample(np.random.default_rng(0), 64, margin=0.0)
    p, R = TorchKinematics(robot, dtype=torch.float64).fk(torch.as_tensor(q))
    pose = robot.fk(q)
    np.testing.assert_allclose(p.numpy(), pose.position, atol=1e-10)
    np.testing.assert_allclose(R.numpy(), pose.rotation, atol=1e-10)


def test_autograd_gives_the_geometric_jacobian():
    robot = load("tiago-arm")
    q = robot.limits.sample(np.random.default_rng(1), 5, margin=0.1)
    fk = TorchKinematics(robot, dtype=torch.float64)
    J, _, _ = BatchKinematics(robot).jacobian(q)
    for i, qi in enumerate(q):
        dp = torch.autograd.functional.jacobian(lambda x: fk.fk(x[None])[0][0], torch.as_tensor(qi))
        np.testing.assert_allclose(dp.numpy(), J[i, :3], atol=1e-10)


def test_float32_is_the_default_and_shapes_are_checked():
    fk = TorchKinematics(load("tiago-arm"))
    p, R = fk.fk(torch.zeros(3, 7))
    assert p.dtype == torch.float32 and p.shape == (3, 3) and R.shape == (3, 3, 3)
    with pytest.raises(ConfigError):
        fk.fk(torch.zeros(3, 6))

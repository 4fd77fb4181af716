"""Computed torque through a model: with the true model it is the textbook controller."""

import numpy as np
import pytest

from robomodel.control import ComputedTorque, Reference
from robomodel.control.learned_computed_torque import LearnedComputedTorque
from robomodel.errors import ConfigError
from robomodel.robots import load


class _Exact:
    def __init__(self, robot):
        self.robot = robot

    def predict_arrays(self, q, dq, ddq):
        return np.atleast_2d(self.robot.inverse_dynamics(q, dq, ddq))


def test_equals_computed_torque_with_the_true_model():
    robot = load("planar-3r")
    ref = Reference(np.array([0.1, 0.2, 0.3]), np.zeros(3), np.array([1.0, 0.0, -1.0]))
    state = np.array([0.0, 0.1, 0.2, 0.5, 0.0, -0.5])
    learned = LearnedComputedTorque(_Exact(robot), 3)(0.0, state, ref)
    assert np.allclose(learned, ComputedTorque(robot)(0.0, state, ref))


def test_bad_model_raises():
    with pytest.raises(ConfigError):
        LearnedComputedTorque(object(), 3)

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


def test_identification_with_the_controller_in_the_loop_beats_pd_data_alone():
    # The bench's ct-learned on short episodes: fitted on PD's identification episodes only,
    # the model is asked for accelerations PD never produced; rounds with computed torque
    # in the loop cover them, and the controller then beats PD on a train trajectory.
    from robomodel.bench.studies.tracking import GAINS, _learned_ct, run_episode
    from robomodel.control import PD
    from robomodel.envs import TrackingEnv

    env = TrackingEnv("planar-3r", duration=0.5, trajectory_seed=1)
    kp, kd = GAINS["planar-3r"]

    def error(controller):
        log = run_episode(env, controller, family="train", index=0, seed=1)
        return log.episode.metrics["integrated_error"]

    pd = error(PD(kp, kd))
    pd_data_only = error(_learned_ct(env, "planar-3r", 1, rounds=0))
    in_the_loop = error(_learned_ct(env, "planar-3r", 1, rounds=2))
    assert pd_data_only > pd  # 14x PD when this was written
    assert in_the_loop < 0.7 * pd  # 0.50x

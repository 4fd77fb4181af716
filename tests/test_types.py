"""Tests of robomodel.types: the shared Reference, and the Protocols robomodel's classes meet."""

import numpy as np
import pytest

from robomodel.control import NeuroEvolution
from robomodel.envs import TrackingEnv
from robomodel.learners.gp import GaussianProcess
from robomodel.learners.linear import RecursiveLeastSquares, Ridge
from robomodel.learners.lwpr import LWPR
from robomodel.learners.xcsf import XCSF
from robomodel.robots import load
from robomodel.types import (
    EpisodeLike,
    Learner,
    LimitsLike,
    OnlineLearner,
    PoseLike,
    Reference,
    RobotLike,
)


def test_controllers_and_envs_share_one_reference():
    import robomodel.control as control
    import robomodel.control.base as base
    import robomodel.envs.tracking as tracking

    assert control.Reference is base.Reference is tracking.Reference is Reference
    env = TrackingEnv("planar-2r", duration=0.1)
    env.reset(seed=0)
    ref = env.reference()
    assert isinstance(ref, Reference) and ref.q.shape == ref.dq.shape == ref.ddq.shape == (2,)


def test_a_robot_is_robot_like_with_its_pose_and_limits():
    robot = load("planar-2r")
    assert isinstance(robot, RobotLike)
    assert not isinstance(robot.limits, RobotLike)
    assert isinstance(robot.fk(robot.neutral()), PoseLike)
    assert isinstance(robot.limits, LimitsLike)
    assert not isinstance(robot.limits, PoseLike)


@pytest.mark.parametrize("learner", [Ridge(), GaussianProcess(), XCSF(), LWPR()])
def test_learners_are_learners(learner):
    assert isinstance(learner, Learner)


def test_online_learners_have_partial_fit():
    assert isinstance(RecursiveLeastSquares(), OnlineLearner)
    assert isinstance(XCSF(), OnlineLearner)
    assert not isinstance(Ridge(), OnlineLearner)
    assert not isinstance(load("planar-2r"), Learner)


def test_a_tracking_episode_is_what_a_learning_controller_updates_from():
    env = TrackingEnv("planar-2r", duration=0.1)
    env.reset(seed=0)
    controller = NeuroEvolution((60, 30), (6, 3), 2, seed=0)
    controller.reset()
    done = False
    while not done:
        _, _, _, done, _ = env.step(controller(env.time, env.state(), env.reference()))
    episode = env.episode()
    assert isinstance(episode, EpisodeLike)
    controller.update(episode)
    assert controller.trials[-1].error == episode.metrics["integrated_error"]
    assert np.isfinite(episode.tau).all()

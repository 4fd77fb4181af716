"""Q-learning of PD gains (Algorithm 2): gains move by the action set, Q fits the returns."""

import numpy as np
import pytest

from robomodel.bench.tracking import GAINS, run_episode
from robomodel.control.qlearning import KD_STEPS, KP_STEPS, QLearningGains
from robomodel.envs import TrackingEnv
from robomodel.errors import ConfigError


def error(env, controller, index=0, learn=True, family="train"):
    log = run_episode(env, controller, family=family, index=index, learn=learn)
    return log.episode.metrics["integrated_error"]


def test_gains_follow_the_action_set_and_stay_bounded():
    env = TrackingEnv("planar-2r", duration=0.5)
    kp, kd = GAINS["planar-2r"]
    agent = QLearningGains(kp, kd, 2, seed=0)
    for _ in range(3):
        error(env, agent)
    kps = np.array([s[1] for s in agent.schedule])
    steps = np.diff(kps[:, 0])
    inside = (kps[1:, 0] > 0.5 * kp[0]) & (kps[1:, 0] < 5 * kp[0])
    # Away from the bounds every change is one of the study's increments.
    assert set(np.round(steps[inside], 6)) <= set(KP_STEPS)
    assert np.all(kps >= 0.5 * np.array(kp) - 1e-9) and np.all(kps <= 5 * np.array(kp) + 1e-9)
    assert len(agent.actions) == len(KP_STEPS) * len(KD_STEPS)
    # The network fits the truncated returns: its loss falls from the first updates.
    assert np.mean(agent.losses[-50:]) < np.mean(agent.losses[:50])


@pytest.mark.parametrize("kwargs", [{"decision_steps": 0}, {"epsilon": 2.0}, {"torque_cost": -1}])
def test_bad_options_raise(kwargs):
    with pytest.raises(ConfigError):
        QLearningGains(60.0, 6.0, 2, **kwargs)


def test_frozen_decides_every_decision_steps():
    # 0.1 s at 1 kHz: 100 steps, 20 gain decisions at 5 steps each, learning or frozen.
    env = TrackingEnv("planar-2r", duration=0.1)
    agent = QLearningGains(60.0, 6.0, 2, seed=0)
    for learn in (True, False):
        run_episode(env, agent, learn=learn)
        assert len(agent.schedule) == 20

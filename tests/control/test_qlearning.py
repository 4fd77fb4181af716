"""Q-learning of PD gains (Algorithm 2): gains move by the action set, Q fits the returns."""

import numpy as np
import pytest

from robomodel.bench.studies.tracking import GAINS, run_episode
from robomodel.control.qlearning import KD_STEPS, KP_STEPS, QLearningGains
from robomodel.envs import TrackingEnv
from robomodel.errors import ConfigError


def error(env, controller, index=0, learn=True, family="train"):
    log = run_episode(env, controller, family=family, index=index, learn=learn)
    return log.episode.metrics["integrated_error"]


def test_gains_follow_the_action_set_and_stay_bounded():
    env = TrackingEnv("planar-2r", duration=1.0)
    kp, kd = GAINS["planar-2r"]
    agent = QLearningGains(kp, kd, 2, batch_size=16, seed=0)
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


@pytest.mark.parametrize(
    "kwargs", [{"horizon": 0}, {"reward_every": 0}, {"epsilon": 2.0}, {"torque_cost": -1}]
)
def test_bad_options_raise(kwargs):
    with pytest.raises(ConfigError):
        QLearningGains(60.0, 6.0, 2, **kwargs)


def test_frozen_decides_every_decision_steps():
    # 0.1 s at 1 kHz: 100 steps; five agent steps of 4 ms make a 20 ms decision: 5 of them,
    # learning or frozen.
    env = TrackingEnv("planar-2r", duration=0.1)
    agent = QLearningGains(60.0, 6.0, 2, seed=0)
    assert agent.decision_steps == 20
    for learn in (True, False):
        run_episode(env, agent, learn=learn)
        assert len(agent.schedule) == 5


def test_torque_cost_lowers_the_reward_and_the_target_is_the_five_term_sum():
    from robomodel.control.base import Reference

    agent = QLearningGains(60.0, 6.0, 2, torque_cost=1.0, torque_scale=2.0, seed=0)
    state = np.zeros(4)
    ref = Reference(np.zeros(2), np.zeros(2), np.zeros(2))
    # No error: the study's reward is 2; a torque of tau_ref on each joint costs c.
    assert agent._reward(state, ref, np.zeros(2)) == pytest.approx(2.0)
    assert agent._reward(state, ref, np.full(2, 2.0)) == pytest.approx(1.0)
    # With zero errors throughout, each of the five agent steps has reward 2 (no torque).
    env = TrackingEnv("planar-2r", duration=0.05)
    agent = QLearningGains(60.0, 6.0, 2, batch_size=1, seed=0)
    run_episode(env, agent)
    assert np.all(agent._returns[: agent._stored] <= 5 * 2.0 + 1e-12)
    assert np.all(agent._returns[: agent._stored] > 0)

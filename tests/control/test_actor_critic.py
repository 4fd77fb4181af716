"""Actor-critic per joint (Algorithm 3): normalised RBFs; frozen, it does not explore."""

import numpy as np
import pytest

from robomodel.bench.studies.tracking import run_episode
from robomodel.control.actor_critic import ActorCritic
from robomodel.envs import TrackingEnv
from robomodel.errors import ConfigError


def error(env, controller, index=0, learn=True, family="train"):
    log = run_episode(env, controller, family=family, index=index, learn=learn)
    return log.episode.metrics["integrated_error"]


def test_features_are_normalised_and_learning_changes_the_critic():
    ac = ActorCritic(60.0, 6.0, 2, seed=0)
    psi = ac.features(np.array([0.01, -0.3]), np.array([0.2, 5.0]))
    assert psi.shape == (2, 49) and np.allclose(psi.sum(axis=1), 1.0)
    env = TrackingEnv("planar-2r", duration=0.5)
    error(env, ac)
    assert np.any(ac.critic != 0) and np.any(ac.actor != 0)
    # Frozen: no exploration, so two replays are identical.
    a = run_episode(env, ac, learn=False).episode.metrics
    b = run_episode(env, ac, learn=False).episode.metrics
    assert a == b


@pytest.mark.parametrize("kwargs", [{"grid": 1}, {"gamma": 1.0}, {"error_range": (0.1,)}])
def test_bad_options_raise(kwargs):
    with pytest.raises(ConfigError):
        ActorCritic(60.0, 6.0, 2, **kwargs)


def test_frozen_decides_every_period_steps():
    # 0.2 s at 1 kHz is 200 steps: 20 decisions at period 10, learning or frozen.
    env = TrackingEnv("planar-2r", duration=0.2)
    ac = ActorCritic(60.0, 6.0, 2, seed=0)
    for learn in (True, False):
        log = run_episode(env, ac, learn=learn)
        assert ac.decisions == 20
        # The actor's torque is held between decisions.
        ff = log.feedforward
        assert np.all(ff[1:10] == ff[0]) and np.all(ff[11:20] == ff[10])

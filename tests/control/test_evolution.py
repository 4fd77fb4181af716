"""Neuro-evolution (Algorithm 1): starts as PD, keeps only improvements, beats PD."""

import itertools

import numpy as np
import pytest

from robomodel.bench.tracking import GAINS, run_episode
from robomodel.control import PD
from robomodel.control.evolution import NeuroEvolution
from robomodel.envs import TrackingEnv
from robomodel.errors import ConfigError


def error(env, controller, index=0, learn=True, family="train"):
    log = run_episode(env, controller, family=family, index=index, learn=learn)
    return log.episode.metrics["integrated_error"]


def test_starts_as_pd_and_best_error_never_rises():
    env = TrackingEnv("planar-2r", duration=0.6)
    kp, kd = GAINS["planar-2r"]
    pd_error = error(env, PD(kp, kd))
    evo = NeuroEvolution(kp, kd, 2, torque_scale=env.robot.limits.effort / 4, seed=0)
    assert 100 <= evo.network.n_params <= 200
    first = error(env, evo)
    assert first == pytest.approx(pd_error)
    bests = []
    for _ in range(15):
        error(env, evo)
        bests.append(evo.best_error)
    assert all(b2 <= b1 for b1, b2 in itertools.pairwise(bests))
    evo.use_best()
    assert error(env, evo, learn=False) == pytest.approx(evo.best_error)
    assert evo.best_error < pd_error


def test_same_seed_same_search():
    env = TrackingEnv("planar-2r", duration=0.2)
    runs = []
    for _ in range(2):
        evo = NeuroEvolution(60.0, 6.0, 2, seed=3)
        runs.append([error(env, evo) for _ in range(3)])
    assert np.array_equal(runs[0], runs[1])


@pytest.mark.parametrize("kwargs", [{"step": 0}, {"decay": 1.5}, {"hidden": ()}])
def test_bad_options_raise(kwargs):
    with pytest.raises(ConfigError):
        NeuroEvolution(60.0, 6.0, 2, **kwargs)

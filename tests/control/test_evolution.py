"""Neuro-evolution (Algorithm 1): starts as PD, keeps only improvements, beats PD."""

import itertools

import numpy as np
import pytest

from robomodel.bench.studies.tracking import GAINS, run_episode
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


def test_improves_on_pd_on_a_3r_arm():
    # A short run of the 3R arm with the bench's settings: the search must find at least
    # a fifth less error than PD within 40 trials (0.62 of PD here; on the bench's 3 s
    # episodes it reaches about half of PD's error in 70).
    env = TrackingEnv("anthropomorphic-3r", duration=0.6)
    kp, kd = GAINS["anthropomorphic-3r"]
    pd_error = error(env, PD(kp, kd))
    evo = NeuroEvolution(kp, kd, 3, hidden=(8, 5), torque_scale=env.robot.limits.effort / 4, seed=2)
    assert 140 <= evo.network.n_params <= 180
    for _ in range(40):
        error(env, evo)
    assert evo.best_error < 0.8 * pd_error


@pytest.mark.parametrize("rule", ["mirror", "half"])
def test_trials_follow_algorithm_1(rule):
    env = TrackingEnv("planar-2r", duration=0.3)
    kp, kd = GAINS["planar-2r"]
    evo = NeuroEvolution(
        kp, kd, 2, torque_scale=env.robot.limits.effort / 4, on_failure=rule, seed=2
    )
    tried = []  # the offset from w_best of the weights each episode runs
    for _ in range(25):
        tried.append(evo.network.params - evo.best)
        error(env, evo)
    trials = evo.trials
    assert trials[0].mode == "first" and trials[0].accepted
    assert np.all(tried[0] == 0)
    for k in range(1, len(trials)):
        before, now = trials[k - 1], trials[k]
        if before.accepted and before.mode != "first":
            assert now.mode == "repeat"
            assert np.allclose(tried[k], tried[k - 1])  # the same direction again
        elif not before.accepted and before.mode == "new" and rule == "mirror":
            assert now.mode == "mirror"
            assert np.allclose(tried[k], -tried[k - 1])  # the other way
        elif not before.accepted and before.mode in ("new", "repeat"):
            assert now.mode == "half"
            assert np.allclose(tried[k], tried[k - 1] / 2)
        else:
            assert now.mode == "new"
    # A kept trial lowers the best error, a rejected one leaves it.
    best = np.inf
    for trial in trials:
        assert trial.accepted == (trial.error < best)
        best = min(best, trial.error)
    assert evo.best_error == best
    counts = evo.acceptance()
    assert sum(t for t, _ in counts.values()) == len(trials)
    assert sum(a for _, a in counts.values()) == sum(t.accepted for t in trials)
    # Hidden layers step at hidden_step of the output layer's size.
    fresh = [k for k in range(1, len(trials)) if trials[k].mode == "new"]
    d = np.concatenate([tried[k] for k in fresh[:5]]).reshape(len(fresh[:5]), -1)
    n_out = evo.network.shapes[-1][0] * (evo.network.shapes[-1][1] + 1)
    ratio = np.std(d[:, :-n_out]) / np.std(d[:, -n_out:])
    assert 0.2 < ratio < 0.4  # hidden_step = 0.3
    modes = {t.mode for t in trials}
    assert ("mirror" in modes) == (rule == "mirror")


def test_same_seed_same_search():
    env = TrackingEnv("planar-2r", duration=0.2)
    runs = []
    for _ in range(2):
        evo = NeuroEvolution(60.0, 6.0, 2, seed=3)
        runs.append([error(env, evo) for _ in range(3)])
    assert np.array_equal(runs[0], runs[1])


@pytest.mark.parametrize(
    "kwargs",
    [
        {"step": 0},
        {"decay": 1.5},
        {"hidden": ()},
        {"hidden_step": -0.1},
        {"on_failure": "double"},
        {"input_scale": (2.0, 0.1, 1.0)},
        {"input_scale": (10.0, 10.0, 0.0, 0.1)},
    ],
)
def test_bad_options_raise(kwargs):
    with pytest.raises(ConfigError):
        NeuroEvolution(60.0, 6.0, 2, **kwargs)

"""Feedback-error learning beats PD after a few short episodes and shifts torque to feed-forward."""

import numpy as np
import pytest

from robomodel.bench.studies.tracking import GAINS, run_episode
from robomodel.control import PD
from robomodel.control.feedback_error import FeedbackErrorLearning, FeedbackErrorRegression
from robomodel.envs import TrackingEnv
from robomodel.errors import ConfigError
from robomodel.learners import RecursiveLeastSquares


def error(env, controller, index=0, learn=True, family="train"):
    log = run_episode(env, controller, family=family, index=index, learn=learn)
    return log.episode.metrics["integrated_error"]


def test_fel_beats_pd_on_its_trajectory():
    env = TrackingEnv("anthropomorphic-3r", duration=1.5)
    kp, kd = GAINS["anthropomorphic-3r"]
    pd_error = error(env, PD(kp, kd))
    fel = FeedbackErrorLearning("anthropomorphic-3r", kp, kd)
    curve = [error(env, fel) for _ in range(4)]
    assert curve[-1] < curve[0]
    learned = error(env, fel, learn=False)
    assert learned < 0.75 * pd_error
    log = run_episode(env, fel, learn=False)
    # What was learned carries the load: the feed-forward torque exceeds the feedback.
    assert np.sqrt(np.mean(log.feedforward**2)) > np.sqrt(np.mean(log.feedback**2))


def test_frozen_fel_does_not_change():
    env = TrackingEnv("planar-2r", duration=0.2)
    fel = FeedbackErrorLearning("planar-2r", 60.0, 6.0)
    error(env, fel)
    before = [w.copy() for w in fel.weights]
    error(env, fel, learn=False)
    assert all(np.array_equal(a, b) for a, b in zip(before, fel.weights, strict=True))


def test_fel_with_a_learner_learns_online():
    env = TrackingEnv("planar-2r", duration=0.5)
    kp, kd = GAINS["planar-2r"]
    fel = FeedbackErrorRegression(RecursiveLeastSquares(), kp, kd, 2, gain=0.2)
    error(env, fel)
    assert fel.model is not None and np.any(fel.feedforward != 0)


@pytest.mark.parametrize("kwargs", [{"learning_rate": 0.0}, {"learning_rate": 2.5}, {"epsilon": 0}])
def test_bad_fel_options_raise(kwargs):
    with pytest.raises(ConfigError):
        FeedbackErrorLearning("planar-2r", 60.0, 6.0, **kwargs)


def test_a_learner_without_partial_fit_raises():
    from sklearn.linear_model import LinearRegression

    with pytest.raises(ConfigError):
        FeedbackErrorRegression(LinearRegression(), 60.0, 6.0, 2)


def test_fel_issgpr_with_the_bench_settings_is_stable_and_beats_pd():
    # At noise_std 0.5 this learner went unstable within one episode (tens of times PD).
    from robomodel.bench.studies.tracking import make_controller

    env = TrackingEnv("anthropomorphic-3r", duration=1.5)
    kp, kd = GAINS["anthropomorphic-3r"]
    pd_error = error(env, PD(kp, kd))
    fel = make_controller("fel:issgpr", env, "anthropomorphic-3r", 0)
    curve = [error(env, fel) for _ in range(2)]
    assert max(curve) < 1.5 * pd_error
    assert error(env, fel, learn=False) < pd_error


def test_fel_lwpr_with_the_bench_settings_is_stable_beats_pd_and_stays_small():
    # At the reference settings ("auto" input scales of the first batch, init_S2 1e-10) this
    # loop grew thousands of fields per output and diverged on new trajectories.
    from robomodel.bench.studies.tracking import make_controller

    env = TrackingEnv("planar-3r", duration=1.5)
    kp, kd = GAINS["planar-3r"]
    pd_errors = [error(env, PD(kp, kd), index=i) for i in range(3)]
    fel = make_controller("fel:lwpr", env, "planar-3r", 0)
    curve = [error(env, fel, index=i) for i in range(3)]
    assert max(c / p for c, p in zip(curve, pd_errors, strict=True)) < 1.2
    assert error(env, fel, index=2, learn=False) < pd_errors[2]
    assert error(env, fel, family="unseen", learn=False) < error(env, PD(kp, kd), family="unseen")
    assert fel.model.n_receptive_fields_.max() < 400

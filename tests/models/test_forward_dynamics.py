"""ForwardDynamics: features, targets and rollouts on real data."""

import numpy as np
import pytest
from sklearn.linear_model import LinearRegression

from robomodel import datasets
from robomodel.errors import ModelError
from robomodel.learners import PCESN
from robomodel.models import ForwardDynamics, Persistence


@pytest.fixture(scope="module")
def baxter():
    return datasets.load("baxter")


def test_delta_and_absolute_targets_agree_for_least_squares(baxter):
    train, test = [baxter[i] for i in range(1, 4)], baxter[0]
    delta = ForwardDynamics(LinearRegression(), target="delta").fit(train).predict(test)
    absolute = ForwardDynamics(LinearRegression(), target="absolute").fit(train).predict(test)
    np.testing.assert_allclose(delta, absolute, atol=1e-8)


def test_least_squares_positions_beat_persistence_on_real_data(baxter):
    train, test = [baxter[i] for i in range(1, 10)], baxter[0]
    truth = test.q[1:]
    pred_ls = ForwardDynamics(LinearRegression()).fit(train).predict(test)[:, :7]
    pred_p = Persistence().fit(train).predict(test)[:, :7]
    assert np.mean((pred_ls - truth) ** 2) < 0.5 * np.mean((pred_p - truth) ** 2)


def test_rollout_of_a_sequence_learner_matches_stepping_by_hand(baxter):
    test = baxter[0].slice(0, 120)
    model = ForwardDynamics(PCESN(n_reservoir=20)).fit([baxter[1].slice(0, 300)])
    out = model.rollout(test, start=50, steps=30, warmup=10)
    learner = model.learner_
    learner.reset()
    x = np.hstack([test.q, test.dq, test.tau])
    for t in range(40, 50):
        learner.step(x[t])
    state = test.state[50].copy()
    for i in range(30):
        state = state + learner.step(np.concatenate([state, test.tau[50 + i]]))
    np.testing.assert_allclose(out[-1], state, rtol=1e-12)
    assert out.shape == (30, 14)


def test_rollout_window_is_checked(baxter):
    model = Persistence().fit([baxter[1]])
    with pytest.raises(ModelError):
        model.rollout(baxter[0], start=baxter[0].n_samples, steps=5)
    with pytest.raises(ModelError, match="not fitted"):
        ForwardDynamics(LinearRegression()).predict(baxter[0])

"""ForwardDynamics: features, targets and rollouts on real data."""

import numpy as np
import pytest
from sklearn.linear_model import LinearRegression

from robomodel import datasets
from robomodel.errors import ConfigError, ModelError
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


def test_state_noise_injection_keeps_a_least_squares_rollout_on_the_data():
    kuka = datasets.load("kuka")
    train, test = [kuka[i] for i in range(1, 10)], kuka[0]
    plain = ForwardDynamics(LinearRegression()).fit(train).rollout(test)
    noisy = ForwardDynamics(LinearRegression(), state_noise=0.03).fit(train).rollout(test)
    err = lambda pred: np.mean((pred[:, :7] - test.q[1:]) ** 2 / test.q[1:].var(axis=0))  # noqa: E731
    persistence = err(np.repeat(test.state[:1], test.n_samples - 1, axis=0))
    assert not err(plain) < persistence  # the plain one-step fit drifts away
    assert err(noisy) < 0.5 * persistence


def test_state_noise_is_seeded_and_checked():
    kuka = datasets.load("kuka")
    train = [kuka[i].slice(0, 200) for i in range(3)]
    a = ForwardDynamics(LinearRegression(), state_noise=0.1, random_state=1).fit(train)
    b = ForwardDynamics(LinearRegression(), state_noise=0.1, random_state=1).fit(train)
    np.testing.assert_array_equal(a.learner_.coef_, b.learner_.coef_)
    with pytest.raises(ConfigError, match="noise_correlation"):
        ForwardDynamics(LinearRegression(), state_noise=0.1, noise_correlation=1.0)


def test_state_noise_grid_is_chosen_on_held_out_training_trajectories():
    kuka = datasets.load("kuka")
    train = [kuka[i] for i in range(1, 6)]
    model = ForwardDynamics(LinearRegression(), state_noise=(0.0, 0.03), noise_validation=2)
    model.fit(train)
    assert set(model.noise_scores_) == {0.0, 0.03}
    assert model.state_noise_ == min(model.noise_scores_, key=model.noise_scores_.get)
    # The plain one-step fit drifts in rollout; the inner validation must see that.
    assert model.state_noise_ == 0.03

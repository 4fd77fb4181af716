"""PC-ESN++: a learner of dynamical systems whose online and batch fits agree."""

import numpy as np
import pytest

from robomodel.errors import ConfigError, DataError, ModelError
from robomodel.learners import PCESN


def _pendulum(T=1500, dt=0.01, seed=0):
    """A damped pendulum driven by a random torque: x_t = [q, dq, u], y = next [q, dq]."""
    rng = np.random.default_rng(seed)
    u = np.convolve(rng.normal(size=T), np.ones(20) / 20, mode="same") * 3
    q, dq = 0.3, 0.0
    X = np.empty((T, 3))
    Y = np.empty((T, 2))
    for t in range(T):
        X[t] = q, dq, u[t]
        ddq = -9.81 * np.sin(q) - 0.5 * dq + u[t]
        dq = dq + dt * ddq
        q = q + dt * dq
        Y[t] = q, dq
    return X, Y


def test_learns_a_pendulum_better_than_persistence():
    X, Y = _pendulum(seed=0)
    Xt, Yt = _pendulum(seed=1)
    model = PCESN(n_reservoir=100, random_state=0).fit(X, Y - X[:, :2])
    pred = model.predict(Xt) + Xt[:, :2]
    err = np.mean((pred - Yt) ** 2, axis=0)
    persistence = np.mean((Xt[:, :2] - Yt) ** 2, axis=0)
    assert np.all(err < 0.05 * persistence)


@pytest.mark.parametrize("lags", [0, 2])
def test_partial_fit_equals_fit_on_the_same_sequences(lags):
    X, Y = _pendulum(T=400)
    seqs, targets = [X[:200], X[200:]], [Y[:200], Y[200:]]
    params = {"n_reservoir": 60, "hebbian_rate": 1e-3, "hebbian_epochs": 0, "readout_lags": lags}
    batch = PCESN(**params).fit(seqs, targets)
    online = PCESN(**params).partial_fit(seqs, targets)
    np.testing.assert_allclose(online.W_in_, batch.W_in_, rtol=1e-12)
    np.testing.assert_allclose(online.posterior_.mean, batch.posterior_.mean, rtol=1e-7, atol=1e-9)
    np.testing.assert_allclose(online.posterior_.b, batch.posterior_.b, rtol=1e-7)
    np.testing.assert_allclose(online.predict(X[:50]), batch.predict(X[:50]), rtol=1e-7, atol=1e-9)


@pytest.mark.parametrize("lags", [0, 3])
def test_step_reproduces_predict(lags):
    X, Y = _pendulum(T=300)
    model = PCESN(n_reservoir=40, readout_lags=lags).fit(X, Y)
    for _ in range(2):  # reset forgets the lagged inputs as well as the state
        model.reset()
        stepped = np.array([model.step(x) for x in X[:100]])
        np.testing.assert_allclose(stepped, model.predict(X[:100]), rtol=1e-10, atol=1e-12)


def test_readout_lags_see_the_previous_inputs_and_carry_across_calls():
    X, Y = _pendulum(T=300)
    model = PCESN(n_reservoir=20, readout_lags=2).fit(X, Y)
    C = model._features(X[:5], learn=False)
    u = C[:, 1:4]  # the standardised inputs
    np.testing.assert_array_equal(C[:, 4:7], np.vstack([u[:1], u[:-1]]))  # u_{t-1}, u_0 first
    np.testing.assert_array_equal(C[:, 7:10], np.vstack([u[:1], u[:1], u[:-2]]))
    assert model.posterior_.mean.shape == (1 + 3 * 3 + 20, 2)
    # Online, the lagged inputs continue across calls (the first call sets the scaling).
    whole = PCESN(n_reservoir=20, readout_lags=2).partial_fit(X[:7], Y[:7])
    whole.partial_fit(X[7:], Y[7:])
    parts = PCESN(n_reservoir=20, readout_lags=2).partial_fit(X[:7], Y[:7])
    parts.partial_fit(X[7:8], Y[7:8]).partial_fit(X[8:], Y[8:])
    np.testing.assert_allclose(parts.posterior_.mean, whole.posterior_.mean, rtol=1e-12)


def test_hebbian_layer_finds_the_principal_directions():
    rng = np.random.default_rng(0)
    # Correlated inputs: the rule's rows must converge to the covariance's eigenvectors.
    A = rng.normal(size=(3, 3))
    X = rng.normal(size=(20_000, 3)) * [3.0, 1.0, 0.3] @ A
    model = PCESN(n_reservoir=5, hebbian_rate=5e-3, hebbian_decay=5e3)
    model.fit(X, np.zeros((len(X), 1)))
    Z = (X - model.input_mean_) / model.input_scale_
    eigval, eigvec = np.linalg.eigh(np.cov(Z.T))
    top = eigvec[:, np.argmax(eigval)]
    assert abs(model.W_in_[0] @ top) > 0.99
    np.testing.assert_allclose(model.W_in_ @ model.W_in_.T, np.eye(3), atol=0.05)


def test_hebbian_layer_converges_on_time_correlated_inputs():
    # Robot data is slow at its sampling rate: neighbouring samples are almost equal.
    # The rule only converges when fit gives it the samples out of time order.
    t = np.arange(20_000) * 0.01
    rng = np.random.default_rng(1)
    latent = np.column_stack([2 * np.sin(0.7 * t), np.sin(1.9 * t + 1), 0.5 * np.sin(4.1 * t)])
    X = latent @ rng.normal(size=(3, 3))
    model = PCESN(n_reservoir=5).fit(X, np.zeros((len(X), 1)))
    Z = (X - model.input_mean_) / model.input_scale_
    eigvec = np.linalg.eigh(np.cov(Z.T))[1][:, ::-1]
    np.testing.assert_allclose(np.abs(model.W_in_[:2] @ eigvec), np.eye(3)[:2], atol=0.05)


def test_inputs_beyond_the_learned_range_are_clipped_to_it():
    X, Y = _pendulum(T=400)
    model = PCESN(n_reservoir=30).fit(X, Y)
    far = X[:20].copy()
    far[:, 2] = 3 * X[:, 2].max()  # a torque three times any learned from
    edge = far.copy()
    edge[:, 2] = X[:, 2].max()
    np.testing.assert_allclose(model.predict(far), model.predict(edge))
    unclipped = PCESN(n_reservoir=30, clip_inputs=False).fit(X, Y)
    assert not np.allclose(unclipped.predict(far), unclipped.predict(edge))
    # Learning from the far inputs widens the range: they are no longer clipped.
    model.partial_fit(far, Y[:20])
    np.testing.assert_array_equal(model.input_high_[2], far[0, 2])


def test_predictive_std_is_positive_and_finite():
    X, Y = _pendulum(T=500)
    mean, std = PCESN(n_reservoir=30).fit(X, Y).predict(X, return_std=True)
    assert mean.shape == std.shape == Y.shape
    assert np.all(np.isfinite(std)) and np.all(std > 0)


def test_cost_state_is_memoryless():
    X, Y = _pendulum(T=300)
    model = PCESN(n_reservoir=30).fit(X, Y)
    size = model.posterior_.cov.nbytes + model.posterior_.mean.nbytes
    model.partial_fit(np.vstack([X] * 5), np.vstack([Y] * 5))
    assert model.posterior_.cov.nbytes + model.posterior_.mean.nbytes == size
    assert model.posterior_.n_seen == 300 + 1500


def test_errors_are_named():
    X, Y = _pendulum(T=100)
    with pytest.raises(ConfigError, match="leak_rate"):
        PCESN(leak_rate=0.0).fit(X, Y)
    model = PCESN(n_reservoir=10).fit(X, Y)
    with pytest.raises(ModelError, match="columns"):
        model.predict(X[:, :2])
    with pytest.raises(ModelError, match="rows"):
        PCESN().fit(X, Y[:50])
    with pytest.raises(ValueError, match="row 3"):
        bad = X.copy()
        bad[3, 1] = np.nan
        model.predict(bad)


def test_a_huge_hebbian_rate_stays_stable():
    # Uncapped, eta |u|^2 far above 2 makes Sanger's rule diverge to inf within a few steps.
    X, Y = _pendulum(T=300)
    for model in (
        PCESN(n_reservoir=10, hebbian_rate=5.0).fit(X, Y),
        PCESN(n_reservoir=10, hebbian_rate=5.0).partial_fit(X, Y),
    ):
        assert np.all(np.isfinite(model.W_in_))
        np.testing.assert_array_less(np.linalg.norm(model.W_in_, axis=1), 1.5)


@pytest.mark.parametrize("spread", [1.0, 1e-10])
def test_an_input_too_large_to_square_is_a_named_error_that_changes_nothing(spread):
    X, Y = _pendulum(T=300)
    X[:, 0] *= spread  # 1e-10: 1e95 lies 1e105 standard deviations out, beyond INPUT_LIMIT
    model = PCESN(n_reservoir=10).fit(X, Y)
    before = {k: np.copy(v) for k, v in vars(model).items() if isinstance(v, np.ndarray)}
    mean, n_seen = model.posterior_.mean.copy(), model.posterior_.n_seen
    bad = X[:3].copy()
    bad[1, 0] = 1e200 if spread == 1.0 else 1e95  # raw / standardised, its square overflows
    with pytest.raises(DataError) as err:
        model.partial_fit(bad, Y[:3])
    assert err.value.field in ("X", "X[0]") and err.value.row == 1
    for name, value in before.items():
        np.testing.assert_array_equal(getattr(model, name), value, err_msg=name)
    np.testing.assert_array_equal(model.posterior_.mean, mean)
    assert model.posterior_.n_seen == n_seen


def test_same_seed_same_numbers():
    X, Y = _pendulum(T=200)
    a = PCESN(n_reservoir=20, random_state=3).fit(X, Y).predict(X)
    b = PCESN(n_reservoir=20, random_state=3).fit(X, Y).predict(X)
    c = PCESN(n_reservoir=20, random_state=4).fit(X, Y).predict(X)
    np.testing.assert_array_equal(a, b)
    assert not np.allclose(a, c)

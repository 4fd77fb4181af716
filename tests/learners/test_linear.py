"""Bayesian linear regression: the recursive posterior equals the batch one."""

import numpy as np
import pytest
from sklearn.linear_model import Ridge

from robomodel.errors import ConfigError, ModelError
from robomodel.learners.linear import BayesianLinearRegression, NIGPosterior


def _data(n=300, d=4, k=3, noise=0.1, seed=0):
    rng = np.random.default_rng(seed)
    X = rng.normal(size=(n, d))
    W = rng.normal(size=(d, k))
    return X, X @ W + 0.5 + noise * rng.normal(size=(n, k))


def test_recursive_posterior_equals_batch():
    X, Y = _data()
    batch = BayesianLinearRegression(prior_scale=2.0, a0=0.5, b0=0.1).fit(X, Y)
    online = BayesianLinearRegression(prior_scale=2.0, a0=0.5, b0=0.1)
    for i in range(0, len(X), 7):  # ragged chunks, to exercise continuation
        online.partial_fit(X[i : i + 7], Y[i : i + 7])
    pb, po = batch.posterior_, online.posterior_
    np.testing.assert_allclose(po.mean, pb.mean, rtol=1e-9, atol=1e-11)
    np.testing.assert_allclose(po.full_cov(), pb.cov, rtol=1e-9, atol=1e-12)
    np.testing.assert_allclose(po.b, pb.b, rtol=1e-9)
    assert po.a == pytest.approx(pb.a)
    m1, s1 = batch.predict(X[:20], return_std=True)
    m2, s2 = online.predict(X[:20], return_std=True)
    np.testing.assert_allclose(m1, m2, rtol=1e-9, atol=1e-11)
    np.testing.assert_allclose(s1, s2, rtol=1e-8)


def test_posterior_mean_is_ridge_with_penalty_one_over_prior_scale_squared():
    X, Y = _data()
    scale = 0.3
    blr = BayesianLinearRegression(prior_scale=scale, fit_intercept=False).fit(X, Y)
    ridge = Ridge(alpha=1 / scale**2, fit_intercept=False).fit(X, Y)
    np.testing.assert_allclose(blr.coef_, ridge.coef_, rtol=1e-8)


def test_noise_is_inferred():
    X, Y = _data(n=4000, noise=0.2)
    model = BayesianLinearRegression().fit(X, Y)
    np.testing.assert_allclose(model.noise_std_, 0.2, rtol=0.05)
    _, std = model.predict(X[:5], return_std=True)
    np.testing.assert_allclose(std, 0.2, rtol=0.06)


def test_predictive_std_grows_away_from_data():
    X, Y = _data(n=100)
    model = BayesianLinearRegression().fit(X, Y[:, 0])
    _, near = model.predict(np.zeros((1, 4)), return_std=True)
    _, far = model.predict(np.full((1, 4), 50.0), return_std=True)
    assert far[0] > 3 * near[0]


def test_recursive_update_stays_symmetric_and_close_to_batch_after_many_updates():
    rng = np.random.default_rng(1)
    p, k, n = 12, 2, 20_000
    C = rng.normal(size=(n, p))
    Y = C @ rng.normal(size=(p, k)) + 0.01 * rng.normal(size=(n, k))
    post = NIGPosterior.prior(p, k, prior_scale=1.0, a0=1e-6, b0=1e-6)
    for c, y in zip(C, Y, strict=True):
        post.update(c, y)
    ref = NIGPosterior.from_batch(C, Y, prior_scale=1.0, a0=1e-6, b0=1e-6)
    np.testing.assert_allclose(post.mean, ref.mean, rtol=1e-7, atol=1e-9)
    np.testing.assert_allclose(post.b, ref.b, rtol=1e-5)
    assert np.all(np.linalg.eigvalsh(post.full_cov()) > 0)


def test_absorbing_rows_equals_updating_one_by_one_and_a_row_too_large_is_refused():
    rng = np.random.default_rng(2)
    C, Y = rng.normal(size=(50, 6)), rng.normal(size=(50, 2))
    one_by_one = NIGPosterior.prior(6, 2, prior_scale=1.0, a0=1e-6, b0=1e-6)
    for c, y in zip(C, Y, strict=True):
        one_by_one.update(c, y)
    rows = NIGPosterior.prior(6, 2, prior_scale=1.0, a0=1e-6, b0=1e-6)
    bad = C.copy()
    bad[30, 2] = 1e200  # c^T Lambda^-1 c overflows
    with pytest.raises(ModelError, match="row 30"):
        rows.absorb(bad, Y)
    assert rows.n_seen == 30
    reference = NIGPosterior.prior(6, 2, prior_scale=1.0, a0=1e-6, b0=1e-6)
    reference.absorb(C[:30], Y[:30])
    np.testing.assert_array_equal(rows.mean, reference.mean)
    np.testing.assert_array_equal(rows.b, reference.b)
    rows.absorb(C[30:], Y[30:])
    np.testing.assert_array_equal(rows.mean, one_by_one.mean)
    np.testing.assert_array_equal(rows.full_cov(), one_by_one.full_cov())
    with pytest.raises(ModelError, match="do not fit"):
        rows.absorb(C[:3, :5], Y[:3])  # one feature short: refused before BLAS reads it
    with pytest.raises(ModelError, match="do not fit"):
        rows.absorb(C[:3], Y[:2])


@pytest.mark.parametrize("bad", [{"prior_scale": 0.0}, {"a0": -1.0}, {"b0": np.nan}])
def test_bad_prior_is_a_config_error(bad):
    X, Y = _data()
    with pytest.raises(ConfigError):
        BayesianLinearRegression(**bad).fit(X, Y)


# scikit-learn's estimator checks: tests/learners/test_registry.py (the "blr" entry).

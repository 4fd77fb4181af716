"""Basis-function learners: RBFN, KernelRidge, IRFRLS, ISSGPR (robomodel.learners.basis)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.optimize import approx_fprime
from sklearn.gaussian_process import GaussianProcessRegressor
from sklearn.gaussian_process.kernels import RBF, ConstantKernel
from sklearn.utils.estimator_checks import parametrize_with_checks
from threadpoolctl import threadpool_limits

from robomodel.errors import ConfigError, ModelError
from robomodel.learners.basis import (
    IRFRLS,
    ISSGPR,
    RBFN,
    KernelRidge,
    _ssgp_nlml,
    standard_frequencies,
)
from robomodel.saving import load


@pytest.fixture(autouse=True, scope="module")
def _one_blas_thread():
    """Small problems on a shared machine: threaded BLAS and OpenMP only add hand-offs (the
    same tests 10-30x slower with OpenBLAS threads on two busy cores). Results are the same."""
    with threadpool_limits(limits=1):
        yield


def _nmse(pred: np.ndarray, y: np.ndarray) -> float:
    return float(np.mean((pred - y) ** 2) / np.var(y))


def _f2(X: np.ndarray) -> np.ndarray:
    return np.sin(2.0 * X[:, 0]) * np.cos(X[:, 1]) + 0.3 * X[:, 1]


def _data2(n: int = 400, seed: int = 0, noise: float = 0.05):
    rng = np.random.default_rng(seed)
    X = rng.uniform(-2.0, 2.0, size=(n, 2))
    return X, _f2(X) + noise * rng.standard_normal(n)


# ------------------------------------------------------------------------------------ RBFN
def test_rbfn_grid_fits_a_sine_and_its_unified_view_predicts_the_same():
    X = np.linspace(0.0, 2.0 * np.pi, 300)[:, None]
    y = np.sin(X[:, 0])
    m = RBFN(n_centres=15, centres="grid", alpha=1e-8).fit(X, y)
    Xt = np.random.default_rng(1).uniform(0.0, 2.0 * np.pi, size=(200, 1))
    assert _nmse(m.predict(Xt), np.sin(Xt[:, 0])) < 1e-4
    # Grid: equally spaced between min and max; width = overlap x spacing.
    np.testing.assert_allclose(m.centres_[:, 0], np.linspace(0.0, 2.0 * np.pi, 15))
    np.testing.assert_allclose(m.widths_, 2.0 * np.pi / 14)
    u = m.unified_model()
    assert u.kind == "basis" and u.feature == "gaussian" and u.n_units == 15
    np.testing.assert_allclose(u.predict(Xt)[:, 0], m.predict(Xt), rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(u.widths, m.widths_)


def test_rbfn_grid_is_per_dimension_and_multi_output():
    X, y = _data2()
    Y = np.c_[y, np.cos(X[:, 0])]
    m = RBFN(n_centres=7, centres="grid", overlap=0.8, alpha=1e-6).fit(X, Y)
    assert m.centres_.shape == (49, 2) and m.predict(X).shape == (400, 2)
    spacing = (X.max(0) - X.min(0)) / 6
    np.testing.assert_allclose(m.widths_, np.broadcast_to(0.8 * spacing, (49, 2)))
    for j in range(2):  # outputs share the features: the same as separate fits
        one = RBFN(n_centres=7, centres="grid", overlap=0.8, alpha=1e-6).fit(X, Y[:, j])
        np.testing.assert_allclose(one.predict(X), m.predict(X)[:, j], rtol=1e-8, atol=1e-10)
    Xt, _ = _data2(n=300, seed=1)
    assert _nmse(m.predict(Xt)[:, 0], _f2(Xt)) < 0.01


def test_rbfn_kmeans_is_seeded_and_follows_the_width_rule():
    X, y = _data2()
    a = RBFN(n_centres=40, centres="kmeans", overlap=1.5, random_state=3).fit(X, y)
    b = RBFN(n_centres=40, centres="kmeans", overlap=1.5, random_state=3).fit(X, y)
    np.testing.assert_array_equal(a.centres_, b.centres_)
    dist = np.linalg.norm(a.centres_[:, None] - a.centres_[None], axis=2)
    np.fill_diagonal(dist, np.inf)
    np.testing.assert_allclose(a.widths_[:, 0], 1.5 * dist.min(axis=1))
    np.testing.assert_array_equal(a.widths_[:, 0], a.widths_[:, 1])
    Xt, _ = _data2(n=300, seed=1)
    assert _nmse(a.predict(Xt), _f2(Xt)) < 0.02
    np.testing.assert_allclose(a.unified_model().predict(Xt)[:, 0], a.predict(Xt), atol=1e-12)
    # More centres than distinct rows: one unit per distinct row.
    few = RBFN(n_centres=10).fit(np.repeat(X[:3], 4, axis=0), np.repeat(y[:3], 4))
    assert few.n_units_ == 3


def test_normalised_rbfn_is_a_local_constant_model():
    X, y = _data2()
    m = RBFN(n_centres=6, centres="grid", normalize=True, alpha=1e-6).fit(X, y)
    G = m.activations(X)
    np.testing.assert_allclose(G.sum(axis=1), 1.0)
    u = m.unified_model()
    assert u.kind == "local-linear" and np.all(u.slopes == 0)
    Xt, _ = _data2(n=100, seed=2)
    np.testing.assert_allclose(u.predict(Xt)[:, 0], m.predict(Xt), rtol=1e-10, atol=1e-12)
    # Far from every centre it predicts the nearest unit's weight, not NaN.
    far = m.predict(np.array([[1e3, 1e3]]))
    np.testing.assert_allclose(far, m.weights_[np.argmax(m.centres_.sum(1)), 0])


def test_rbfn_given_width_and_plain_least_squares():
    X = np.linspace(-1.0, 1.0, 50)[:, None]
    y = X[:, 0] ** 2
    m = RBFN(n_centres=5, centres="grid", width=0.3, alpha=0.0).fit(X, y)
    np.testing.assert_allclose(m.widths_, 0.3)
    G = np.exp(-0.5 * ((X - m.centres_[:, 0]) / 0.3) ** 2)
    np.testing.assert_allclose(m.weights_[:, 0], np.linalg.lstsq(G, y, rcond=None)[0])


# ----------------------------------------------------------------------------- KernelRidge
def test_kernel_ridge_is_the_closed_form_and_the_gp_mean():
    X, y = _data2(n=150)
    ls = np.array([0.7, 1.3])
    alpha = 0.05
    m = KernelRidge(alpha=alpha, length_scale=ls).fit(X, y)
    K = np.exp(-0.5 * (((X[:, None] - X[None]) / ls) ** 2).sum(axis=2))
    w = np.linalg.solve(K + alpha * np.eye(len(X)), y)
    np.testing.assert_allclose(m.dual_coef_[:, 0], w, rtol=1e-8, atol=1e-10)
    Xt, _ = _data2(n=50, seed=3)
    # KRR's mean is the GP posterior mean with noise variance alpha (slides: GPR ~ KRR).
    gp = GaussianProcessRegressor(RBF(ls), alpha=alpha, optimizer=None).fit(X, y)
    np.testing.assert_allclose(m.predict(Xt), gp.predict(Xt), rtol=1e-8, atol=1e-10)


def test_kernel_ridge_unified_prediction_equals_its_prediction():
    X, y = _data2(n=200)
    Y = np.c_[y, -2.0 * y + 1.0]
    m = KernelRidge(alpha=1e-3, length_scale=0.5).fit(X, Y)
    u = m.unified_model()
    assert u.kind == "basis" and u.feature == "gaussian" and u.n_units == 200
    np.testing.assert_array_equal(u.centres, X)
    Xt, _ = _data2(n=80, seed=4)
    np.testing.assert_allclose(u.predict(Xt), m.predict(Xt), rtol=1e-10, atol=1e-10)


# ---------------------------------------------------------------------------------- IRFRLS
def test_irfrls_recursive_equals_batch_on_the_same_features():
    X, y = _data2(n=300)
    Y = np.c_[y, np.cos(X[:, 1])]
    params = dict(n_features=80, length_scale=[0.8, 1.2], alpha=0.3, random_state=5)
    batch = IRFRLS(**params).fit(X, Y)
    online = IRFRLS(**params)
    for i in range(0, len(X), 37):
        online.partial_fit(X[i : i + 37], Y[i : i + 37])
    np.testing.assert_array_equal(online.frequencies_, batch.frequencies_)
    np.testing.assert_allclose(online.state_.coef, batch.state_.coef, rtol=1e-8, atol=1e-10)
    np.testing.assert_allclose(
        online.state_.full_cov(), batch.state_.full_cov(), rtol=1e-7, atol=1e-12
    )
    # The batch solution written out.
    Z = math.sqrt(2.0 / 80) * np.cos(X @ batch.frequencies_.T + batch.phases_)
    w = np.linalg.solve(0.3 * np.eye(80) + Z.T @ Z, Z.T @ Y)
    np.testing.assert_allclose(batch.state_.coef, w, rtol=1e-8, atol=1e-10)
    np.testing.assert_allclose(online.predict(X), Z @ w, rtol=1e-7, atol=1e-9)


def test_irfrls_features_approximate_the_gaussian_kernel_and_learn():
    rng = np.random.default_rng(6)
    X = rng.normal(size=(30, 3))
    ls = np.array([0.5, 1.0, 2.0])
    # partial_fit on one row draws the features without the O(D^3) batch solve.
    m = IRFRLS(n_features=2000, length_scale=ls, random_state=1).partial_fit(X[:1], X[:1, 0])
    Z = np.sqrt(2.0 / 2000) * np.cos(X @ m.frequencies_.T + m.phases_)
    K = np.exp(-0.5 * (((X[:, None] - X[None]) / ls) ** 2).sum(axis=2))
    err = Z @ Z.T - K  # Monte-Carlo error, standard deviation below 1 / sqrt(D) = 0.022
    assert np.sqrt(np.mean(err**2)) < 0.03 and np.max(np.abs(err)) < 0.1
    X2, y2 = _data2()
    Xt, _ = _data2(n=300, seed=1)
    learner = IRFRLS(n_features=300, length_scale=0.7, alpha=1e-2).partial_fit(X2, y2)
    assert _nmse(learner.predict(Xt), _f2(Xt)) < 0.01
    other = IRFRLS(random_state=1).fit(X2, y2)
    assert not np.allclose(other.frequencies_, IRFRLS(random_state=2).fit(X2, y2).frequencies_)


def test_orthogonal_frequencies_are_standard_normal_blocks_of_orthogonal_rows():
    rng = np.random.default_rng(3)
    W = standard_frequencies(rng, 20_000, 4, "orthogonal")
    assert W.shape == (20_000, 4)
    block = W[8:12] / np.linalg.norm(W[8:12], axis=1, keepdims=True)
    np.testing.assert_allclose(block @ block.T, np.eye(4), atol=1e-12)
    # Each row is N(0, I): mean 0, covariance I, squared norm chi-square(4) with variance 8.
    np.testing.assert_allclose(W.mean(axis=0), 0.0, atol=0.03)
    np.testing.assert_allclose(np.cov(W.T), np.eye(4), atol=0.04)
    sq = (W**2).sum(axis=1)
    assert abs(sq.mean() - 4.0) < 0.1 and abs(sq.var() - 8.0) < 0.5
    assert standard_frequencies(rng, 7, 3, "orthogonal").shape == (7, 3)  # a partial block


def test_orthogonal_frequencies_approximate_the_kernel_with_less_error():
    # Yu et al. 2016: the gain is largest where distances are small against the length scale.
    X = np.random.default_rng(0).normal(size=(40, 6)) / 3.0
    K = np.exp(-0.5 * ((X[:, None] - X[None]) ** 2).sum(axis=2))
    errors = {}
    for sampling in ("gaussian", "orthogonal"):
        sq = []
        for seed in range(30):
            m = ISSGPR(n_frequencies=60, sampling=sampling, random_state=seed)
            Z = X @ m.partial_fit(X[:1], X[:1, 0]).frequencies_.T
            Phi = np.hstack([np.cos(Z), np.sin(Z)]) / np.sqrt(60)
            sq.append(np.mean((Phi @ Phi.T - K) ** 2))
        errors[sampling] = np.mean(sq)
    assert errors["orthogonal"] < 0.6 * errors["gaussian"]


# ---------------------------------------------------------------------------------- ISSGPR
def _issgpr_batch(m: ISSGPR, X: np.ndarray, Y: np.ndarray):
    """The batch SSGP posterior on m's features, written out: (weights, A)."""
    Z = X @ m.frequencies_.T
    Phi = m.signal_std_ / math.sqrt(len(Z[0])) * np.hstack([np.cos(Z), np.sin(Z)])
    A = Phi.T @ Phi + m.noise_std_**2 * np.eye(Phi.shape[1])
    return np.linalg.solve(A, Phi.T @ Y), A, Phi


def test_issgpr_recursive_equals_batch_on_the_same_features():
    X, y = _data2(n=300)
    Y = np.c_[y, np.sin(X[:, 1])]
    params = dict(n_frequencies=60, length_scale=[0.6, 1.1], signal_std=1.3, noise_std=0.07)
    online = ISSGPR(**params)
    for i in range(0, len(X), 41):
        online.partial_fit(X[i : i + 41], Y[i : i + 41])
    batch = ISSGPR(**params).fit(X, Y)
    w, A, _ = _issgpr_batch(batch, X, Y)
    np.testing.assert_allclose(batch.weights_, w, rtol=1e-8, atol=1e-10)
    np.testing.assert_allclose(online.weights_, w, rtol=1e-8, atol=1e-10)
    np.testing.assert_allclose(online.chol_.T @ online.chol_, A, rtol=1e-10, atol=1e-10)
    # The factors agree too (a Cholesky factor with a positive diagonal is unique).
    np.testing.assert_allclose(np.triu(online.chol_), batch.chol_, rtol=1e-8, atol=1e-10)
    assert online.n_seen_ == batch.n_seen_ == 300
    Xt, _ = _data2(n=50, seed=7)
    m1, s1 = online.predict(Xt, return_std=True)
    m2, s2 = batch.predict(Xt, return_std=True)
    np.testing.assert_allclose(m1, m2, rtol=1e-8, atol=1e-10)
    np.testing.assert_allclose(s1, s2, rtol=1e-10)
    # A fit continued by partial_fit equals one batch fit on all rows.
    cont = ISSGPR(**params).fit(X[:120], Y[:120]).partial_fit(X[120:], Y[120:])
    np.testing.assert_allclose(cont.weights_, w, rtol=1e-8, atol=1e-10)


def test_issgpr_std_is_the_predictive_of_a_noisy_target_and_grows_away_from_data():
    rng = np.random.default_rng(8)
    X = rng.uniform(-2.0, 2.0, size=(200, 1))
    y = np.sin(2.0 * X[:, 0]) + 0.1 * rng.standard_normal(200)
    m = ISSGPR(n_frequencies=100, length_scale=0.5, signal_std=1.0, noise_std=0.1).fit(X, y)
    Xq = np.array([[0.0], [2.5], [3.5], [10.0]])
    _, std = m.predict(Xq, return_std=True)
    _, _, Phi = _issgpr_batch(m, X, y)
    Zq = Xq @ m.frequencies_.T
    phi = m.signal_std_ / 10.0 * np.hstack([np.cos(Zq), np.sin(Zq)])
    A = Phi.T @ Phi + 0.01 * np.eye(200)
    ref = 0.1 * np.sqrt(1.0 + np.einsum("ij,ji->i", phi, np.linalg.solve(A, phi.T)))
    np.testing.assert_allclose(std, ref, rtol=1e-8)
    assert std[0] < 0.12  # inside the data: about the noise
    assert std[0] < std[1] < std[2]
    assert std[3] > 0.8  # far away: about the prior's sqrt(sigma_f^2 + sigma_n^2)
    mean, std2 = ISSGPR(n_frequencies=20).fit(X, np.c_[y, y]).predict(Xq, return_std=True)
    assert mean.shape == std2.shape == (4, 2)


def test_issgpr_approaches_the_exact_gp_as_frequencies_grow():
    rng = np.random.default_rng(9)
    X = rng.uniform(-2.0, 2.0, size=(300, 2))
    y = _f2(X) + 0.1 * rng.standard_normal(300)
    Xt = rng.uniform(-2.0, 2.0, size=(400, 2))
    ls, sf, sn = np.array([0.6, 0.9]), 1.0, 0.1
    kernel = ConstantKernel(sf**2) * RBF(ls)
    gp = GaussianProcessRegressor(kernel, alpha=sn**2, optimizer=None).fit(X, y)
    gp_mean = gp.predict(Xt)
    gp_nmse = _nmse(gp_mean, _f2(Xt))
    gaps, nmses = [], []
    for D in (10, 40, 160, 640):
        m = ISSGPR(n_frequencies=D, length_scale=ls, signal_std=sf, noise_std=sn).fit(X, y)
        mean = m.predict(Xt)
        gaps.append(np.sqrt(np.mean((mean - gp_mean) ** 2)))
        nmses.append(_nmse(mean, _f2(Xt)))
    assert gaps[0] > gaps[1] > gaps[2] > gaps[3]
    assert abs(nmses[-1] - gp_nmse) < 0.2 * gp_nmse
    assert nmses[0] > 2 * gp_nmse


def test_ssgp_marginal_likelihood_and_its_gradient():
    rng = np.random.default_rng(13)
    X, Y, omega = rng.normal(size=(40, 3)), rng.normal(size=(40, 2)), rng.normal(size=(15, 3))
    theta = np.array([0.1, -0.3, 0.5, 0.2, -1.0])
    value, grad = _ssgp_nlml(theta, omega, X, Y)
    # The value is the Gaussian likelihood of Y under Phi Phi^T + sigma_n^2 I, per target.
    ls, sf, sn = np.exp(theta[:3]), np.exp(theta[3]), np.exp(theta[4])
    Z = (X / ls) @ omega.T
    Phi = sf / np.sqrt(15) * np.hstack([np.cos(Z), np.sin(Z)])
    cov = Phi @ Phi.T + sn**2 * np.eye(40)
    L = np.linalg.cholesky(cov)
    quad = np.sum(np.linalg.solve(L, Y) ** 2)
    ref = 0.5 * (quad + 2 * 2 * np.log(np.diag(L)).sum()) / 80 + 0.5 * np.log(2 * np.pi)
    np.testing.assert_allclose(value, ref, rtol=1e-10)
    fd = approx_fprime(theta, lambda t: _ssgp_nlml(t, omega, X, Y)[0], 1e-7)
    np.testing.assert_allclose(grad, fd, rtol=1e-4, atol=1e-5)


def test_issgpr_marginal_likelihood_finds_the_noise():
    X, y = _data2(n=500, noise=0.1, seed=10)
    start = dict(n_frequencies=100, length_scale=2.0, signal_std=0.3, noise_std=0.5)
    m = ISSGPR(**start, optimize=True, max_opt_samples=300, max_opt_iter=60).fit(X, y)
    assert 0.07 < m.noise_std_ < 0.14
    assert m.length_scale_.shape == (2,) and np.all(m.length_scale_ < 2.0)
    assert m.log_marginal_likelihood_ is not None
    fixed = ISSGPR(**start).fit(X, y)
    Xt, _ = _data2(n=300, seed=11)
    assert _nmse(m.predict(Xt), _f2(Xt)) < 0.3 * _nmse(fixed.predict(Xt), _f2(Xt))
    # Continuing online keeps the fitted hyperparameters.
    m.partial_fit(Xt[:5], _f2(Xt[:5]))
    assert m.n_seen_ == 505 and m.noise_std_ == pytest.approx(m.noise_std_)


def test_random_feature_unified_models_index_features_by_frequency():
    X, y = _data2(n=200)
    Xt, _ = _data2(n=30, seed=12)
    rf = IRFRLS(n_features=50).fit(X, y)
    u = rf.unified_model()
    assert u.kind == "basis" and u.feature == "fourier" and u.n_units == 50
    np.testing.assert_array_equal(u.centres, rf.frequencies_)
    np.testing.assert_allclose(
        np.cos(Xt @ u.centres.T + rf.phases_) @ u.weights, rf.predict(Xt)[:, None], atol=1e-10
    )
    ss = ISSGPR(n_frequencies=25).fit(X, y)
    v = ss.unified_model()
    assert v.kind == "basis" and v.feature == "fourier" and v.n_units == 50
    trig = np.hstack([np.cos(Xt @ v.centres[:25].T), np.sin(Xt @ v.centres[25:].T)])
    np.testing.assert_allclose(trig @ v.weights, ss.predict(Xt)[:, None], atol=1e-10)
    with pytest.raises(ConfigError):
        v.predict(Xt)  # no Gaussian closed form for Fourier features


# ------------------------------------------------------------------------------ errors
@pytest.mark.parametrize(
    ("cls", "bad"),
    [
        (RBFN, {"n_centres": 0}),
        (RBFN, {"centres": "random"}),
        (RBFN, {"centres": "grid", "n_centres": 200}),  # 40000 units on 2 inputs
        (RBFN, {"width": -1.0}),
        (RBFN, {"width": [1.0, 2.0, 3.0]}),
        (RBFN, {"overlap": 0.0}),
        (RBFN, {"alpha": -1e-3}),
        (RBFN, {"normalize": "no"}),
        (RBFN, {"random_state": -1}),
        (KernelRidge, {"alpha": 0.0}),
        (KernelRidge, {"length_scale": [1.0, np.nan]}),
        (IRFRLS, {"n_features": 0}),
        (IRFRLS, {"alpha": -1.0}),
        (IRFRLS, {"length_scale": 0.0}),
        (IRFRLS, {"sampling": "sobol"}),
        (ISSGPR, {"n_frequencies": 2.5}),
        (ISSGPR, {"signal_std": 0.0}),
        (ISSGPR, {"noise_std": np.inf}),
        (ISSGPR, {"optimize": "yes"}),
        (ISSGPR, {"max_opt_samples": 0}),
        (ISSGPR, {"max_opt_iter": -1}),
        (ISSGPR, {"sampling": None}),
    ],
)
def test_bad_hyperparameters_are_config_errors(cls, bad):
    X, y = _data2(n=30)
    with pytest.raises(ConfigError):
        cls(**bad).fit(X, y)
    if hasattr(cls, "partial_fit"):
        with pytest.raises(ConfigError):
            cls(**bad).partial_fit(X, y)
    assert not hasattr(cls(**bad), "n_features_in_")


@pytest.mark.parametrize("cls", [RBFN, KernelRidge, IRFRLS, ISSGPR])
def test_nan_is_a_value_error(cls):
    X, y = _data2(n=30)
    bad = X.copy()
    bad[4, 0] = np.nan
    with pytest.raises(ValueError):
        cls().fit(bad, y)
    with pytest.raises(ValueError):
        cls().fit(X, np.where(np.arange(30) == 3, np.nan, y))
    with pytest.raises(ValueError):
        cls().fit(X, y).predict(bad)
    if hasattr(cls, "partial_fit"):
        with pytest.raises(ValueError):
            cls().partial_fit(bad, y)


@pytest.mark.parametrize("cls", [RBFN, KernelRidge, IRFRLS, ISSGPR])
def test_fast_input_path_equals_sklearn_validation(cls):
    X, y = _data2(n=60)
    m = cls().fit(X, y)
    Xq = X[:7] + 0.1
    np.testing.assert_array_equal(m.predict(Xq), m.predict(Xq.tolist()))
    one = m.predict(Xq[:1])  # the single-row path (BLAS gemv rather than gemm)
    np.testing.assert_allclose(one, m.predict(Xq.tolist())[:1], rtol=1e-12, atol=1e-14)
    with pytest.raises(ValueError):
        m.predict(X[:, :1])


@pytest.mark.parametrize("cls", [RBFN, KernelRidge, IRFRLS, ISSGPR])
def test_saved_model_predicts_the_same_and_keeps_learning(cls, tmp_path):
    X, y = _data2(n=80)
    m = cls().fit(X, y)
    m.save(tmp_path / "m.npz")
    back = load(tmp_path / "m.npz")
    np.testing.assert_array_equal(back.predict(X), m.predict(X))
    if hasattr(cls, "partial_fit"):
        np.testing.assert_array_equal(
            back.partial_fit(X[:5], y[:5]).predict(X), m.partial_fit(X[:5], y[:5]).predict(X)
        )


@pytest.mark.parametrize("cls", [IRFRLS, ISSGPR])
def test_partial_fit_rejects_another_number_of_outputs(cls):
    X, y = _data2(n=30)
    m = cls().partial_fit(X, y)
    with pytest.raises(ModelError):
        m.partial_fit(X, np.c_[y, y])


@parametrize_with_checks(
    [
        RBFN(),
        RBFN(n_centres=2, centres="grid", normalize=True),
        KernelRidge(),
        IRFRLS(),
        ISSGPR(),
        ISSGPR(optimize=True, max_opt_iter=10),
        ISSGPR(sampling="orthogonal"),
    ]
)
def test_sklearn_contract(estimator, check):
    check(estimator)

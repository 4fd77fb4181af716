"""Tests of robomodel.learners.local: LWBR (locally weighted Bayesian regression)."""

from __future__ import annotations

import numpy as np
import pytest
from sklearn.linear_model import LinearRegression
from sklearn.utils.estimator_checks import parametrize_with_checks

from robomodel.errors import ConfigError
from robomodel.learners.local import LWBR


def _f(X: np.ndarray) -> np.ndarray:
    return np.sin(2.0 * X[:, 0]) + 0.5 * X[:, 1] ** 2


def _data(n: int = 600, seed: int = 0, noise: float = 0.02) -> tuple[np.ndarray, np.ndarray]:
    rng = np.random.default_rng(seed)
    X = rng.uniform(-2.0, 2.0, size=(n, 2))
    return X, _f(X) + noise * rng.standard_normal(n)


def _blr_student_t(
    X: np.ndarray, y: np.ndarray, x: np.ndarray, w: np.ndarray, prior_scale: float, a0, b0
) -> tuple[float, float]:
    """Weighted Bayesian linear regression on [1, X - x] with the NIG prior: (mean, std)."""
    phi = np.c_[np.ones(len(X)), X - x]
    lam = np.eye(phi.shape[1]) / prior_scale**2 + phi.T @ (w[:, None] * phi)
    m = np.linalg.solve(lam, phi.T @ (w * y))
    a = a0 + 0.5 * w.sum()
    b = b0 + 0.5 * (y @ (w * y) - m @ lam @ m)
    scale2 = b / a * (1.0 + np.linalg.inv(lam)[0, 0])
    nu = 2 * a
    return m[0], np.sqrt(scale2 * nu / (nu - 2))


def test_recovers_nonlinear_function_better_than_linear_least_squares() -> None:
    X, y = _data()
    Xt = np.random.default_rng(1).uniform(-1.8, 1.8, size=(300, 2))
    lw = LWBR(bandwidth=0.15, n_neighbors=100).fit(X, y)
    mse_lw = np.mean((lw.predict(Xt) - _f(Xt)) ** 2)
    mse_ls = np.mean((LinearRegression().fit(X, y).predict(Xt) - _f(Xt)) ** 2)
    assert mse_lw < 0.02 * mse_ls
    assert mse_lw < 0.01


def test_huge_bandwidth_equals_global_bayesian_linear_regression() -> None:
    rng = np.random.default_rng(2)
    X = rng.normal(size=(80, 3)) * [1.0, 5.0, 0.1] + [0.0, 3.0, -1.0]
    y = X @ [1.0, -0.2, 4.0] + np.sin(X[:, 0]) + 0.1 * rng.standard_normal(80)
    params = dict(prior_scale=2.0, a0=2.0, b0=0.05)
    lw = LWBR(bandwidth=1e8, n_neighbors=None, **params).fit(X, y)
    Xt = rng.normal(size=(5, 3)) * [1.0, 5.0, 0.1] + [0.0, 3.0, -1.0]
    mean, std = lw.predict(Xt, return_std=True)
    # The same model in the learner's standardised coordinates, every weight 1.
    Xs = (X - X.mean(0)) / X.std(0)
    ys = (y - y.mean()) / y.std()
    for i, x in enumerate((Xt - X.mean(0)) / X.std(0)):
        m, s = _blr_student_t(Xs, ys, x, np.ones(len(X)), **params)
        np.testing.assert_allclose(mean[i], m * y.std() + y.mean(), rtol=1e-9)
        np.testing.assert_allclose(std[i], s * y.std(), rtol=1e-7)
    # A weak prior gives back ordinary least squares.
    weak = LWBR(bandwidth=1e8, n_neighbors=None, prior_scale=1e6).fit(X, y)
    ols = LinearRegression().fit(X, y)
    np.testing.assert_allclose(weak.predict(Xt), ols.predict(Xt), rtol=1e-8)


def test_weak_prior_mean_is_weighted_least_squares() -> None:
    X, y = _data(n=200, seed=3)
    h = np.array([0.4, 0.7])
    lw = LWBR(bandwidth=h, n_neighbors=None, prior_scale=1e7, a0=1e-8, b0=1e-8).fit(X, y)
    Xt = np.random.default_rng(4).uniform(-1.5, 1.5, size=(6, 2))
    mean = lw.predict(Xt)
    for i, x in enumerate(Xt):
        # Weights from the learner's definition: bandwidths on standardised inputs.
        w = np.exp(-0.5 * np.sum(((X - x) / (X.std(0) * h)) ** 2, axis=1))
        phi = np.c_[np.ones(len(X)), X - x]
        sw = np.sqrt(w)
        beta = np.linalg.lstsq(phi * sw[:, None], y * sw, rcond=None)[0]
        np.testing.assert_allclose(mean[i], beta[0], rtol=1e-8, atol=1e-10)


def test_std_larger_far_from_data() -> None:
    X, y = _data(n=300, seed=5)
    lw = LWBR(bandwidth=0.3, n_neighbors=50).fit(X, y)
    _, std = lw.predict(np.array([[0.0, 0.0], [2.5, 2.5], [6.0, 6.0], [40.0, -40.0]]), True)
    assert std[0] < std[1] and std[0] < std[2]
    # Just outside the data the std may exceed the prior's: the NIG prior ties the coefficients'
    # scale to the noise's, so large local coefficients raise b. Far away, where every weight
    # underflows, the predictive is the prior's Student-t.
    prior = np.sqrt(lw.b0 / lw.a0 * (1 + lw.prior_scale**2) * 2 * lw.a0 / (2 * lw.a0 - 2))
    np.testing.assert_allclose(std[-1], prior * lw.y_scale_[0], rtol=1e-12)


def test_neighbour_restriction_is_close_to_all_points() -> None:
    X, y = _data(n=500, seed=6)
    Xt = np.random.default_rng(7).uniform(-1.8, 1.8, size=(40, 2))
    # At bandwidth 0.15 the 150th neighbour is about 7 bandwidths away: weight ~ 1e-11.
    near = LWBR(bandwidth=0.15, n_neighbors=150).fit(X, y)
    full = LWBR(bandwidth=0.15, n_neighbors=None).fit(X, y)
    assert near.tree_ is not None and full.tree_ is None
    np.testing.assert_allclose(near.predict(Xt), full.predict(Xt), atol=1e-8)
    # n_neighbors capped at the data size.
    assert LWBR(n_neighbors=10**6).fit(X, y).n_neighbors_ == 500


def test_multioutput_equals_separate_fits() -> None:
    X, y = _data(n=300, seed=8)
    Y = np.c_[y, np.cos(X[:, 1]), 3.0 * X[:, 0]]
    Xt = X[:25] + 0.03
    mean, std = LWBR(bandwidth=0.5).fit(X, Y).predict(Xt, return_std=True)
    assert mean.shape == std.shape == (25, 3)
    for j in range(3):
        m1, s1 = LWBR(bandwidth=0.5).fit(X, Y[:, j]).predict(Xt, return_std=True)
        assert m1.shape == s1.shape == (25,)
        np.testing.assert_allclose(mean[:, j], m1, rtol=1e-10, atol=1e-12)
        np.testing.assert_allclose(std[:, j], s1, rtol=1e-10)
    m2 = LWBR(bandwidth=0.5).fit(X, Y[:, :1]).predict(Xt)
    assert m2.shape == (25, 1)


def test_auto_bandwidth_uses_training_loo_and_is_seeded() -> None:
    rng = np.random.default_rng(9)
    X = rng.uniform(-2.0, 2.0, size=(800, 1))
    y = np.sin(4.0 * X[:, 0]) + 0.02 * rng.standard_normal(800)
    grid = (0.05, 0.2, 3.0)
    a = LWBR(bandwidth="auto", bandwidth_grid=grid, n_neighbors=100, n_loo=200).fit(X, y)
    b = LWBR(bandwidth="auto", bandwidth_grid=grid, n_neighbors=100, n_loo=200).fit(X, y)
    assert a.bandwidth_scores_.shape == (3,)
    np.testing.assert_array_equal(a.bandwidth_scores_, b.bandwidth_scores_)
    assert a.bandwidth_[0] == grid[int(np.argmin(a.bandwidth_scores_))]
    # A fast-varying function: the widest bandwidth is clearly worst.
    assert a.bandwidth_[0] < 3.0
    assert a.bandwidth_scores_[2] > 10 * a.bandwidth_scores_.min()
    # The leave-one-out score is honest: it is about the held-out error, not zero.
    assert a.bandwidth_scores_.min() > 1e-5


def test_low_degrees_of_freedom_give_inf_std_with_a_warning() -> None:
    X, y = _data(n=100, seed=10)
    lw = LWBR(bandwidth=0.5, n_neighbors=50, a0=0.5).fit(X, y)
    with pytest.warns(RuntimeWarning, match="degrees of freedom"):
        mean, std = lw.predict(np.array([[0.0, 0.0], [50.0, 50.0]]), return_std=True)
    assert np.isfinite(std[0]) and np.isinf(std[1])
    assert np.all(np.isfinite(mean))


def test_fast_path_equals_validated_path() -> None:
    X, y = _data(n=200, seed=11)
    lw = LWBR(bandwidth=0.5, n_neighbors=40).fit(X, y)
    rows = X[:4] + 0.01
    fast = lw.predict(rows, return_std=True)
    slow = lw.predict(rows.tolist(), return_std=True)
    np.testing.assert_array_equal(fast[0], slow[0])
    np.testing.assert_array_equal(fast[1], slow[1])
    single = np.array([lw.predict(rows[i : i + 1])[0] for i in range(4)])
    np.testing.assert_allclose(single, fast[0], rtol=1e-12)


@pytest.mark.parametrize(
    ("name", "value"),
    [
        ("bandwidth", 0.0),
        ("bandwidth", -1.0),
        ("bandwidth", [1.0, 2.0, 3.0]),
        ("bandwidth", "wide"),
        ("bandwidth", float("inf")),
        ("n_neighbors", 0),
        ("n_neighbors", 2.5),
        ("prior_scale", 0.0),
        ("a0", -1.0),
        ("b0", 0.0),
        ("n_loo", 0),
        ("random_state", "seed"),
    ],
)
def test_bad_hyperparameters_raise_config_error(name: str, value: object) -> None:
    X, y = _data(n=30)
    with pytest.raises(ConfigError, match=name):
        LWBR(**{name: value}).fit(X, y)


def test_failed_fit_changes_nothing() -> None:
    X, y = _data(n=60)
    lw = LWBR(bandwidth=0.5).fit(X, y)
    before = lw.predict(X[:5])
    lw.set_params(bandwidth=[1.0, 2.0, 3.0])
    with pytest.raises(ConfigError, match="bandwidth"):
        lw.fit(X[:, :1], y)
    assert lw.n_features_in_ == 2
    np.testing.assert_array_equal(lw.predict(X[:5]), before)


def test_bad_bandwidth_grid_raises_config_error() -> None:
    X, y = _data(n=30)
    for grid in [(), (0.5, -1.0), ("a",)]:
        with pytest.raises(ConfigError, match="bandwidth_grid"):
            LWBR(bandwidth="auto", bandwidth_grid=grid).fit(X, y)


# LWBR(n_neighbors=30) is checked as the registry's "lwbr" (tests/learners/test_registry.py).
@parametrize_with_checks([LWBR(bandwidth="auto", n_neighbors=None, n_loo=20)])
def test_sklearn_estimator_checks(estimator, check) -> None:
    check(estimator)

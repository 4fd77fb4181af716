"""Tests of robomodel.learners.gp: GaussianProcess (exact and sparse)."""

from __future__ import annotations

import gpytorch
import numpy as np
import pytest
import torch
from sklearn.utils.estimator_checks import parametrize_with_checks

from robomodel.errors import ConfigError
from robomodel.learners.gp import GaussianProcess


def _sin_data(n: int = 120, seed: int = 0) -> tuple[np.ndarray, np.ndarray]:
    rng = np.random.default_rng(seed)
    X = rng.uniform(-3.0, 3.0, size=(n, 1))
    return X, np.sin(X[:, 0]) + 0.01 * rng.standard_normal(n)


def _f3(X: np.ndarray) -> np.ndarray:
    return np.sin(X[:, 0]) * np.cos(0.5 * X[:, 1]) + 0.2 * X[:, 2] ** 2


def _data3(n: int = 300, seed: int = 1) -> tuple[np.ndarray, np.ndarray]:
    rng = np.random.default_rng(seed)
    X = rng.uniform(-2.0, 2.0, size=(n, 3))
    return X, _f3(X) + 0.01 * rng.standard_normal(n)


SPARSE = {"method": "sparse", "n_inducing": 30}
EXACT = {"method": "exact"}


@pytest.mark.parametrize("kw", [EXACT, SPARSE], ids=["exact", "sparse"])
def test_recovers_sin_1d(kw: dict) -> None:
    X, y = _sin_data()
    gp = GaussianProcess(max_iter=40, **kw).fit(X, y)
    Xt = np.linspace(-2.8, 2.8, 200)[:, None]
    err = gp.predict(Xt) - np.sin(Xt[:, 0])
    assert gp.method_ == kw["method"]
    assert np.sqrt(np.mean(err**2)) < 0.01
    assert np.max(np.abs(err)) < 0.03


@pytest.mark.parametrize(
    "kw", [EXACT, {"method": "sparse", "n_inducing": 60}], ids=["exact", "sparse"]
)
def test_recovers_3d_function(kw: dict) -> None:
    X, y = _data3()
    gp = GaussianProcess(max_iter=40, **kw).fit(X, y)
    Xt = np.random.default_rng(7).uniform(-1.8, 1.8, size=(300, 3))
    rmse = np.sqrt(np.mean((gp.predict(Xt) - _f3(Xt)) ** 2))
    assert rmse < 0.05 * np.std(_f3(Xt))


@pytest.mark.parametrize("kw", [EXACT, SPARSE], ids=["exact", "sparse"])
def test_std_grows_away_from_data(kw: dict) -> None:
    rng = np.random.default_rng(2)
    X = rng.uniform(-1.0, 1.0, size=(80, 1))
    y = np.sin(3 * X[:, 0]) + 0.01 * rng.standard_normal(80)
    gp = GaussianProcess(max_iter=30, **kw).fit(X, y)
    _, std = gp.predict(np.array([[0.0], [1.5], [3.0], [10.0]]), return_std=True)
    assert np.all(np.diff(std) > 0)
    # Far from the data the predictive is the prior plus noise.
    prior = np.sqrt(gp.outputscale_[0] + gp.noise_[0]) * gp.y_scale_[0]
    np.testing.assert_allclose(std[-1], prior, rtol=1e-6)
    # Near the data it is about the noise.
    assert std[0] < 5 * np.sqrt(gp.noise_[0]) * gp.y_scale_[0]


def _gpytorch_predictive(gp: GaussianProcess, X: np.ndarray, y: np.ndarray, Xt: np.ndarray):
    """GPyTorch's own eval-mode predictive (standardised units) of the fitted model."""
    model = gp._to_gpytorch(X, y)
    xt = torch.as_tensor((Xt - gp.x_mean_) / gp.x_scale_)
    with (
        torch.no_grad(),
        gpytorch.settings.max_cholesky_size(10**9),
        gpytorch.settings.sgpr_diagonal_correction(False),
    ):
        latent = model(xt)
        noisy = model.likelihood(latent)
        mean = noisy.mean.numpy().T
        var = noisy.variance.numpy().T
        if gp.method_ == "sparse":
            # GPyTorch's SGPR variance without the diagonal correction is the DTC one
            # (prior variance Q** instead of k**); Titsias' predictive adds k** - Q** back.
            kss = model.scaled_kernel(xt, diag=True).numpy().T
            qss = model.covar_module(xt, diag=True).numpy().T
            var = var + kss - qss
    return mean, var


def _standardised_predict(gp: GaussianProcess, Xt: np.ndarray):
    mean, std = gp.predict(Xt, return_std=True)
    mean = mean.reshape(len(Xt), -1)
    std = std.reshape(len(Xt), -1)
    return (mean - gp.y_mean_) / gp.y_scale_, (std / gp.y_scale_) ** 2


@pytest.mark.parametrize("kw", [EXACT, SPARSE], ids=["exact", "sparse"])
def test_numpy_predictive_equals_gpytorch_posterior(kw: dict) -> None:
    X, y = _data3(n=150)
    Y = np.c_[y, np.cos(X[:, 1])]
    gp = GaussianProcess(max_iter=20, **kw).fit(X, Y)
    Xt = np.random.default_rng(3).uniform(-3.0, 3.0, size=(40, 3))
    mean, var = _standardised_predict(gp, Xt)
    g_mean, g_var = _gpytorch_predictive(gp, X, Y, Xt)
    np.testing.assert_allclose(mean, g_mean, rtol=0, atol=1e-7)
    # Variances agree to 1e-6 of the target variance: the subtraction k** - Q** loses digits
    # to the conditioning of K_uu on both sides, and where K_uu is numerically singular
    # GPyTorch adds 1e-8 of jitter to it (with one torch thread the fit lands there; the
    # variances then differ by up to 2.3e-7).
    np.testing.assert_allclose(var, g_var, rtol=1e-6, atol=1e-6)


def test_sparse_with_all_points_inducing_matches_exact() -> None:
    rng = np.random.default_rng(4)
    X = rng.uniform(-2.0, 2.0, size=(50, 2))
    y = np.sin(X[:, 0]) + 0.5 * X[:, 1] + 0.05 * rng.standard_normal(50)
    exact = GaussianProcess(method="exact", max_iter=30).fit(X, y)
    sparse = GaussianProcess(method="sparse", n_inducing=50, max_iter=30).fit(X, y)
    assert sparse.n_inducing_ == 50
    Xt = rng.uniform(-2.5, 2.5, size=(60, 2))
    m_e, s_e = exact.predict(Xt, return_std=True)
    m_s, s_s = sparse.predict(Xt, return_std=True)
    np.testing.assert_allclose(m_s, m_e, atol=2e-3 * np.std(y))
    np.testing.assert_allclose(s_s, s_e, rtol=0.02)
    np.testing.assert_allclose(sparse.noise_, exact.noise_, rtol=0.02)


@pytest.mark.parametrize("kw", [EXACT, SPARSE], ids=["exact", "sparse"])
def test_same_seed_same_numbers(kw: dict) -> None:
    X, y = _data3(n=200)
    # A subset for the optimisation and k-means for the inducing inputs: both seeded.
    params = dict(max_iter=10, max_opt_samples=120, **kw)
    a = GaussianProcess(random_state=5, **params).fit(X, y)
    b = GaussianProcess(random_state=5, **params).fit(X, y)
    c = GaussianProcess(random_state=6, **params).fit(X, y)
    Xt = X[:20] + 0.1
    np.testing.assert_array_equal(a.predict(Xt), b.predict(Xt))
    np.testing.assert_array_equal(a.lengthscale_, b.lengthscale_)
    assert not np.array_equal(a.lengthscale_, c.lengthscale_)
    assert a.n_opt_samples_ == 120


def test_multioutput_equals_separate_fits() -> None:
    X, y = _data3(n=120)
    Y = np.c_[y, np.cos(X[:, 1]) * X[:, 0]]
    joint = GaussianProcess(max_iter=25).fit(X, Y)
    Xt = np.random.default_rng(8).uniform(-1.8, 1.8, size=(50, 3))
    mean, std = joint.predict(Xt, return_std=True)
    assert mean.shape == std.shape == (50, 2)
    assert joint.lengthscale_.shape == (2, 3)
    for j in range(2):
        single = GaussianProcess(max_iter=25).fit(X, Y[:, j])
        m1, s1 = single.predict(Xt, return_std=True)
        assert m1.shape == s1.shape == (50,)
        np.testing.assert_allclose(mean[:, j], m1, atol=0.02 * np.std(Y[:, j]))
        np.testing.assert_allclose(std[:, j], s1, rtol=0.3)


def test_output_dimensionality_follows_targets() -> None:
    X, y = _sin_data(n=40)
    m1, s1 = GaussianProcess(max_iter=5).fit(X, y).predict(X[:7], return_std=True)
    m2, s2 = GaussianProcess(max_iter=5).fit(X, y[:, None]).predict(X[:7], return_std=True)
    assert m1.shape == s1.shape == (7,)
    assert m2.shape == s2.shape == (7, 1)
    np.testing.assert_allclose(m1, m2[:, 0])


def test_auto_method_and_attributes() -> None:
    X, y = _data3(n=150)
    small = GaussianProcess(max_exact=150, max_iter=3).fit(X, y)
    assert (small.method_, small.n_inducing_) == ("exact", None)
    big = GaussianProcess(max_exact=149, n_inducing=20, max_iter=3, max_opt_samples=100)
    big.fit(X, y)
    assert (big.method_, big.n_inducing_, big.n_opt_samples_) == ("sparse", 20, 100)
    assert big.inducing_points_.shape == (1, 20, 3)
    assert big.noise_[0] >= big.noise_lower_bound


def test_noise_lower_bound_holds_on_noiseless_data() -> None:
    X = np.linspace(-3, 3, 40)[:, None]
    gp = GaussianProcess(max_iter=50, noise_lower_bound=1e-4).fit(X, np.sin(X[:, 0]))
    assert gp.noise_[0] >= 1e-4
    assert np.all(np.isfinite(gp.predict(X, return_std=True)[1]))


def test_fast_path_equals_validated_path() -> None:
    X, y = _data3(n=100)
    gp = GaussianProcess(max_iter=5).fit(X, y)
    rows = X[:3] + 0.05
    fast = gp.predict(rows, return_std=True)
    slow = gp.predict(rows.tolist(), return_std=True)  # a list takes sklearn's validation
    np.testing.assert_array_equal(fast[0], slow[0])
    np.testing.assert_array_equal(fast[1], slow[1])
    single = np.vstack([gp.predict(rows[i : i + 1]) for i in range(3)])[:, 0]
    np.testing.assert_allclose(single, fast[0], rtol=1e-12)


@pytest.mark.parametrize(
    ("name", "value"),
    [
        ("method", "fitc"),
        ("max_exact", 0),
        ("n_inducing", 0),
        ("n_inducing", 2.5),
        ("inducing_init", "grid"),
        ("max_opt_samples", 0),
        ("optimizer", "sgd"),
        ("max_iter", -1),
        ("lr", 0.0),
        ("noise_lower_bound", 0.0),
        ("noise_lower_bound", float("nan")),
        ("random_state", -3),
    ],
)
def test_bad_hyperparameters_raise_config_error(name: str, value: object) -> None:
    X, y = _sin_data(n=20)
    with pytest.raises(ConfigError, match=name):
        GaussianProcess(**{name: value}).fit(X, y)


def test_failed_fit_changes_nothing() -> None:
    X, y = _sin_data(n=30)
    gp = GaussianProcess(max_iter=5).fit(X, y)
    before = gp.predict(X[:5])
    gp.set_params(n_inducing=-1)
    with pytest.raises(ConfigError, match="n_inducing"):
        gp.fit(np.c_[X, X], y)
    assert gp.n_features_in_ == 1
    np.testing.assert_array_equal(gp.predict(X[:5]), before)


def test_adam_optimiser_also_fits() -> None:
    X, y = _sin_data(n=50)
    gp = GaussianProcess(optimizer="adam", max_iter=80, lr=0.1).fit(X, y)
    assert gp.n_iter_ == 80
    Xt = np.linspace(-2.8, 2.8, 50)[:, None]
    assert np.sqrt(np.mean((gp.predict(Xt) - np.sin(Xt[:, 0])) ** 2)) < 0.03


@parametrize_with_checks(
    [
        GaussianProcess(method="exact", max_iter=3),
        GaussianProcess(method="sparse", n_inducing=8, max_iter=3),
    ]
)
def test_sklearn_estimator_checks(estimator, check) -> None:
    check(estimator)

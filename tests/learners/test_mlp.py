"""Tests of robomodel.learners.neural: MLP (PyTorch multilayer perceptron)."""

from __future__ import annotations

import numpy as np
import pytest
import torch
from sklearn.linear_model import LinearRegression

from robomodel.errors import ConfigError, ModelError
from robomodel.learners.neural import MLP


def _f(X: np.ndarray) -> np.ndarray:
    return np.sin(2.0 * X[:, 0]) * np.cos(X[:, 1]) + 0.5 * X[:, 1] ** 2


def _data(n: int = 2000, seed: int = 0, noise: float = 0.01) -> tuple[np.ndarray, np.ndarray]:
    rng = np.random.default_rng(seed)
    X = rng.uniform(-2.0, 2.0, size=(n, 2))
    return X, _f(X) + noise * rng.standard_normal(n)


SMALL = {"hidden_layers": (16,), "max_epochs": 5, "batch_size": 32}


def test_fits_2d_nonlinear_function_and_beats_linear_least_squares() -> None:
    X, y = _data(n=1000)
    Xt = np.random.default_rng(1).uniform(-1.9, 1.9, size=(1000, 2))
    model = MLP(learning_rate=5e-3, batch_size=100, max_epochs=80).fit(X, y)
    mse = np.mean((model.predict(Xt) - _f(Xt)) ** 2)
    mse_ls = np.mean((LinearRegression().fit(X, y).predict(Xt) - _f(Xt)) ** 2)
    assert mse < 5e-3 * np.var(_f(Xt))
    assert mse < 0.01 * mse_ls
    assert model.n_epochs_ == 80 and model.loss_curve_.shape == (80,)
    assert model.loss_curve_[-1] < 0.1 * model.loss_curve_[0]


def test_seeded_runs_reproduce_exactly() -> None:
    X, y = _data(n=300, seed=2)
    a = MLP(random_state=7, **SMALL).fit(X, y).predict(X)
    b = MLP(random_state=7, **SMALL).fit(X, y).predict(X)
    c = MLP(random_state=8, **SMALL).fit(X, y).predict(X)
    np.testing.assert_array_equal(a, b)
    assert np.abs(a - c).max() > 1e-4


def test_leaves_global_torch_state_as_it_was() -> None:
    X, y = _data(n=200, seed=3)
    rng_state = torch.get_rng_state()
    threads = torch.get_num_threads()
    model = MLP(n_threads=1, **SMALL).fit(X, y)
    model.predict(X)
    model.partial_fit(X, y)
    assert torch.equal(torch.get_rng_state(), rng_state)
    assert torch.get_num_threads() == threads


def test_float64_in_and_out_and_output_shapes() -> None:
    X, y = _data(n=200, seed=4)
    one = MLP(**SMALL).fit(X, y).predict(X[:7])
    assert one.dtype == np.float64 and one.shape == (7,)
    Y = np.c_[y, 3.0 * X[:, 0] + 1000.0]
    two = MLP(**SMALL).fit(X, Y).predict(X[:7])
    assert two.dtype == np.float64 and two.shape == (7, 2)
    # The output standardisation puts a large offset back in float64.
    assert np.all(np.abs(two[:, 1] - 1000.0) < 20.0)
    col = MLP(**SMALL).fit(X, y[:, None]).predict(X[:7])
    assert col.shape == (7, 1)


@pytest.mark.parametrize(
    ("activation", "module"),
    [
        ("relu", torch.nn.ReLU),
        ("tanh", torch.nn.Tanh),
        ("elu", torch.nn.ELU),
        ("silu", torch.nn.SiLU),
    ],
)
def test_every_activation_learns(activation: str, module: type) -> None:
    X, y = _data(n=400, seed=5)
    model = MLP(hidden_layers=(32,), activation=activation, max_epochs=20, learning_rate=1e-2)
    model.fit(X, y)
    assert isinstance(model.net_[1], module)
    assert model.loss_curve_[-1] < 0.5 * model.loss_curve_[0]


def test_early_stopping_keeps_best_epoch() -> None:
    # Few noisy rows and a wide net: the validation loss turns up and training stops.
    X, y = _data(n=150, seed=6, noise=0.5)
    model = MLP(
        hidden_layers=(128, 128),
        learning_rate=1e-2,
        max_epochs=500,
        early_stopping=True,
        validation_fraction=0.3,
        patience=5,
    ).fit(X, y)
    curve = model.validation_loss_curve_
    assert model.n_epochs_ < 500
    assert model.best_epoch_ == int(np.argmin(curve))
    assert model.n_epochs_ == model.best_epoch_ + 1 + 5
    # The kept parameters are the best epoch's: the validation rows' loss equals its minimum.
    # The generator draws the initialisation seed, then the split (0.3 * 150 = 45 rows).
    rng = np.random.default_rng(model.random_state)
    rng.integers(2**63 - 1)
    val = rng.permutation(150)[:45]
    Xs = (X[val] - model.x_mean_) / model.x_scale_
    with torch.no_grad():
        pred = model.net_(torch.from_numpy(Xs.astype(np.float32))).numpy()[:, 0]
    ys = (y[val] - model.y_mean_) / model.y_scale_
    np.testing.assert_allclose(np.mean((pred - ys) ** 2), curve.min(), rtol=1e-5)


def test_partial_fit_streams_and_improves() -> None:
    X, y = _data(n=3000, seed=7)
    Xt = np.random.default_rng(8).uniform(-1.9, 1.9, size=(500, 2))
    model = MLP(hidden_layers=(64, 64), learning_rate=3e-3, partial_fit_epochs=2)
    errors = []
    for s in range(0, 3000, 500):
        model.partial_fit(X[s : s + 500], y[s : s + 500])
        errors.append(np.mean((model.predict(Xt) - _f(Xt)) ** 2))
    assert model.n_epochs_ == 12 and model.loss_curve_.shape == (12,)
    assert errors[-1] < 0.5 * errors[0]
    # The standardisation comes from the first batch and stays fixed.
    np.testing.assert_allclose(model.x_mean_, X[:500].mean(axis=0))
    with pytest.raises(ModelError, match="outputs"):
        model.partial_fit(X[:10], np.c_[y[:10], y[:10]])
    with pytest.raises(ValueError, match="features"):
        model.partial_fit(X[:10, :1], y[:10])


def test_fit_after_partial_fit_starts_afresh() -> None:
    X, y = _data(n=300, seed=9)
    fresh = MLP(**SMALL).fit(X, y).predict(X[:5])
    model = MLP(**SMALL).partial_fit(X[:50] + 5.0, y[:50])
    np.testing.assert_array_equal(model.fit(X, y).predict(X[:5]), fresh)


@pytest.mark.parametrize(
    ("name", "value"),
    [
        ("hidden_layers", (64, 0)),
        ("hidden_layers", 64),
        ("hidden_layers", (8.5,)),
        ("activation", "sigmoid"),
        ("learning_rate", 0.0),
        ("learning_rate", float("nan")),
        ("weight_decay", -1e-3),
        ("batch_size", 0),
        ("max_epochs", 0),
        ("max_epochs", 2.5),
        ("patience", 0),
        ("validation_fraction", 1.0),
        ("early_stopping", "yes"),
        ("partial_fit_epochs", 0),
        ("n_threads", 0),
        ("random_state", -1),
    ],
)
def test_bad_hyperparameters_raise_config_error(name: str, value: object) -> None:
    X, y = _data(n=30)
    with pytest.raises(ConfigError, match=name):
        MLP(**{name: value}).fit(X, y)
    with pytest.raises(ConfigError, match=name):
        MLP(**{name: value}).partial_fit(X, y)


def test_early_stopping_needs_two_rows() -> None:
    X, y = _data(n=1)
    with pytest.raises(ConfigError, match="n_samples = 1"):
        MLP(early_stopping=True, **SMALL).fit(X, y)


def test_nan_raises_value_error() -> None:
    X, y = _data(n=50)
    bad = X.copy()
    bad[4, 0] = np.nan
    with pytest.raises(ValueError, match="NaN"):
        MLP(**SMALL).fit(bad, y)
    with pytest.raises(ValueError, match="NaN"):
        MLP(**SMALL).fit(X, np.where(np.arange(50) == 3, np.nan, y))
    with pytest.raises(ValueError, match="NaN"):
        MLP(**SMALL).fit(X, y).predict(bad)


# scikit-learn's estimator checks: tests/learners/test_registry.py (the "mlp" entry).

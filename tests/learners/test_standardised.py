"""The shared Standardised wrapper: the scaler pipeline's numbers, frozen statistics online."""

import numpy as np
import pytest
from sklearn.compose import TransformedTargetRegressor
from sklearn.pipeline import make_pipeline
from sklearn.preprocessing import StandardScaler

from robomodel.errors import ConfigError
from robomodel.learners import RecursiveLeastSquares, Ridge, Standardised


def _data(rng, n=300):
    X = rng.normal([1.0, -20.0, 300.0], [0.1, 5.0, 100.0], size=(n, 3))
    Y = np.column_stack([X @ [2.0, 0.1, 0.01], np.sin(X[:, 0]) * 50]) + 1000.0
    return X, Y


def test_matches_the_scaler_pipeline_and_keeps_the_target_shape():
    X, Y = _data(np.random.default_rng(0))
    ours = Standardised(Ridge(alpha=1e-2)).fit(X, Y)
    pipe = TransformedTargetRegressor(
        regressor=make_pipeline(StandardScaler(), Ridge(alpha=1e-2)), transformer=StandardScaler()
    ).fit(X, Y)
    np.testing.assert_allclose(ours.predict(X), pipe.predict(X), rtol=1e-9, atol=1e-9)
    assert ours.predict(X[:1]).shape == (1, 2)
    assert Standardised(Ridge()).fit(X, Y[:, 0]).predict(X[:2]).shape == (2,)
    # A list takes sklearn's validation path and gives the same numbers as an array.
    np.testing.assert_allclose(ours.predict(X[:2].tolist()), ours.predict(X[:2]))


def test_partial_fit_freezes_the_first_statistics_and_learns():
    rng = np.random.default_rng(1)
    X, Y = _data(rng)
    model = Standardised(RecursiveLeastSquares())
    model.partial_fit(X[:50], Y[:50])
    mean = model.x_mean_.copy()
    for i in range(50, 300, 10):
        model.partial_fit(X[i : i + 10], Y[i : i + 10])
    # The statistics of the first batch, not of all the rows seen.
    np.testing.assert_array_equal(model.x_mean_, mean)
    assert not np.allclose(mean, X.mean(0), rtol=1e-3)
    err = np.abs(model.predict(X) - Y)[:, 0]
    assert np.median(err) < 0.05 * np.std(Y[:, 0])
    assert not hasattr(Standardised(Ridge()), "partial_fit")  # only where the core has one
    with pytest.raises(ConfigError):
        model.partial_fit(X[:, :2], Y)

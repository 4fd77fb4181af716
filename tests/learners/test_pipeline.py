"""The scaler pipeline's fast prediction gives scikit-learn's numbers to the last bit."""

import numpy as np
import pytest
from sklearn.linear_model import LinearRegression

from robomodel.errors import ConfigError
from robomodel.learners.pipeline import learners, make, predict


@pytest.fixture(scope="module")
def data():
    rng = np.random.default_rng(0)
    X = rng.normal(size=(300, 4)) * [1.0, 10.0, 0.1, 3.0] + [0.0, 5.0, -1.0, 2.0]
    Y = np.column_stack([np.sin(X[:, 0]) + X[:, 1], X[:, 2] * X[:, 3]]) * [2.0, 50.0]
    return X, Y


@pytest.mark.parametrize("name", learners())
@pytest.mark.filterwarnings("ignore::sklearn.exceptions.ConvergenceWarning")
def test_fast_predictions_equal_sklearns_to_the_bit(data, name):
    X, Y = data
    quick = {"xcsf": {"n_iterations": 2000}}.get(name)  # its default trains for 20 s here
    est = make(name, 0, quick).fit(X[:250], Y[:250])
    assert np.array_equal(predict(est, X[250:]), est.predict(X[250:]))
    assert np.array_equal(predict(est, X[250:251]), est.predict(X[250:251]))


def test_one_target_keeps_its_one_dimensional_shape(data):
    X, Y = data
    est = make("ridge", 0).fit(X, Y[:, 0])
    assert predict(est, X).shape == (len(X),)
    assert np.array_equal(predict(est, X), est.predict(X))


def test_another_estimator_predicts_as_it_is_and_a_nan_is_still_refused(data):
    X, Y = data
    plain = LinearRegression().fit(X, Y)
    assert np.array_equal(predict(plain, X), plain.predict(X))
    est = make("ls", 0).fit(X, Y)
    bad = X[:1].copy()
    bad[0, 2] = np.nan
    with pytest.raises(ValueError):
        predict(est, bad)
    with pytest.raises(ConfigError):
        make("no-such-learner")

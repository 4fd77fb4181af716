"""The ReservoirPy peer behind our sequence-learner API."""

import numpy as np
import pytest

pytest.importorskip("reservoirpy")

from robomodel.learners.peers import ReservoirPyESN


def _sine_sequences(phase=0.0):
    t = np.linspace(0, 30, 1500) + phase
    x = np.c_[np.sin(t), np.cos(t)]
    return x[:-1], x[1:]


def test_fits_a_smooth_sequence_better_than_persistence():
    X, Y = _sine_sequences()
    Xt, Yt = _sine_sequences(phase=1.0)
    model = ReservoirPyESN(n_reservoir=50, ridge=1e-3).fit(X, Y)
    err = np.mean((model.predict(Xt) - Yt) ** 2)
    assert err < 0.1 * np.mean((Xt - Yt) ** 2)


def test_step_reproduces_predict_and_partial_fit_runs_online():
    X, Y = _sine_sequences()
    model = ReservoirPyESN(n_reservoir=30).fit(X[:300], Y[:300])
    model.reset()
    stepped = np.array([model.step(x) for x in X[:20]])
    np.testing.assert_allclose(stepped, model.predict(X[:20]), rtol=1e-8, atol=1e-10)
    online = ReservoirPyESN(n_reservoir=30).partial_fit(X[:50], Y[:50])
    assert online.step(X[50]).shape == (2,)

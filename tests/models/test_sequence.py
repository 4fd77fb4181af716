"""The cutting-model contract: windows, input checks, and baselines that beat persistence."""

import numpy as np
import pytest

from robomodel.collect.cutting import collect_cuts
from robomodel.control.stiffness import StiffnessParams
from robomodel.errors import ConfigError, DataError, ModelError
from robomodel.models import sequence_baselines as sb
from robomodel.models.sequence import SequenceModel, cut_windows


def test_window_shapes_and_pairing():
    x = np.arange(260, dtype=float).reshape(130, 2)
    u = -x
    w = cut_windows([x, x[:100]], [u, u[:100]], stride=5)
    assert w.past_x.shape == (3, 70, 2) and w.future_u.shape == (3, 50, 2)
    assert np.all(w.cut == 0)
    np.testing.assert_array_equal(w.future_x[1, 0], x[5 + 70])
    np.testing.assert_array_equal(w.future_u[1, 0], u[5 + 70])
    np.testing.assert_array_equal(w.past_x[2, -1], x[10 + 69])
    assert len(cut_windows([x[:50]], [u[:50]])) == 0


def test_bad_input_errors():
    x = np.zeros((130, 2))
    with pytest.raises(ConfigError):
        cut_windows([x], [x], past=0)
    with pytest.raises(DataError, match="cut 0"):
        cut_windows([x], [x[:-1]])
    bad = x.copy()
    bad[7, 1] = np.nan
    with pytest.raises(DataError, match="step 7"):
        cut_windows([bad], [x])
    with pytest.raises(DataError):
        cut_windows([x[:, :1]], [x])
    model = sb.Persistence()
    with pytest.raises(DataError):
        model.predict(np.zeros((2, 70, 2)), np.zeros((3, 70, 2)), np.zeros((2, 50, 2)))
    with pytest.raises(ModelError, match="not fitted"):
        sb.ARMAX().predict(np.zeros((1, 70, 2)), np.zeros((1, 70, 2)), np.zeros((1, 50, 2)))


@pytest.fixture(scope="module")
def cuts():
    tuned = {"potato": StiffnessParams(0.015, 0.12, 800, 800)}  # slow enough not to split
    data = collect_cuts(
        16, seed=0, classes=("tofu", "cheddar", "potato"), tuned_classes=("potato",), tuned=tuned
    )
    X, U, _ = data.cuts("train")
    Xt, Ut, _ = data.cuts("test")
    return X, U, cut_windows(Xt, Ut, stride=10)


def _error(model, w, step: int = -1) -> float:
    pred = model.predict(w.past_x, w.past_u, w.future_u)
    assert pred.shape == w.future_x.shape
    return float(np.linalg.norm(pred - w.future_x, axis=2)[:, step].mean())


def _models():
    from sklearn.neighbors import KNeighborsRegressor

    from robomodel.learners.gp import GaussianProcess
    from robomodel.learners.mixture import GMR

    return {
        "linear-ss": sb.LinearStateSpace(),
        "armax": sb.ARMAX(),
        "knn": sb.OneStepRollout(lambda: KNeighborsRegressor(5), max_rows=20_000),
        "gmm-linear": sb.OneStepRollout(lambda: GMR(5, reg_covar=1e-4), 2, 2, max_rows=5000),
        "gp": sb.OneStepRollout(
            lambda: GaussianProcess(method="sparse", n_inducing=32, max_iter=20),
            2,
            2,
            max_rows=2000,
        ),
        "mlp": sb.WindowMLP(hidden=(32, 32), max_epochs=15),
        "rnn": sb.RecurrentSequence(hidden=16, stride=20, max_epochs=3),
        "rnn-elman": sb.RecurrentSequence(cell="elman", hidden=16, stride=20, max_epochs=3),
    }


@pytest.mark.parametrize("name", list(_models()))
def test_baseline_beats_persistence(cuts, name):
    X, U, w = cuts
    base = _error(sb.Persistence().fit(X, U), w)
    model = _models()[name].fit(X, U)
    assert isinstance(model, SequenceModel)
    assert _error(model, w) < base


def test_constant_velocity_beats_persistence_short_term(cuts):
    # Sawing reverses within 0.5 s, so extrapolating the velocity only helps at short horizons.
    X, U, w = cuts
    base = _error(sb.Persistence().fit(X, U), w, step=9)
    assert _error(sb.ConstantVelocity().fit(X, U), w, step=9) < base


def test_an_unknown_recurrent_cell_is_a_config_error(cuts):
    X, U, _ = cuts
    with pytest.raises(ConfigError, match="cell"):
        sb.RecurrentSequence(cell="lstm").fit(X, U)


def test_gru_training_raises_no_warning(cuts):
    # Reading the loss of a graph that requires grad (float(loss)) warns once per batch.
    import warnings

    X, U, _ = cuts
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        sb.RecurrentSequence(hidden=8, stride=40, max_epochs=2).fit(X, U)


def test_recurrent_fit_reports_each_epoch(cuts):
    X, U, _ = cuts
    heard: list[str] = []
    model = sb.RecurrentSequence(hidden=8, stride=40, max_epochs=3).fit(X, U, progress=heard.append)
    assert len(heard) == len(model.loss_curve_) and heard[0].startswith("epoch 1 of")

"""Every learner refuses data whose scale overflows its arithmetic, and never predicts NaN.

robomodel.learners._validation bounds every value at |a| <= 1e100 (squares and sums of
squares then stay finite in float64 for any data set). These tests run every learner the
project builds by name (the regression bench, the forward-dynamics bench, the package's
exports; ``test_the_roster_covers_every_learner_built_by_name`` keeps the list complete) on
tiny data (30 rows, 3 columns) with small hyperparameters.
"""

from __future__ import annotations

from collections.abc import Callable
from importlib.util import find_spec
from typing import Any

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

import robomodel.learners as learners
from robomodel.errors import ConfigError, DataError, ModelError
from robomodel.learners._validation import VALUE_LIMIT

NAMED = (DataError, ModelError, ConfigError)


def _roster() -> dict[str, Callable[[], Any]]:
    """Name -> a fresh learner with hyperparameters small enough for 30 rows."""
    from robomodel.learners.neural import MLP
    from robomodel.learners.peers import ReservoirPyESN

    L = learners
    roster = {
        "ls": lambda: L.LeastSquares(),
        "ridge": lambda: L.Ridge(alpha=1e-3),
        "rls": lambda: L.RecursiveLeastSquares(),
        "blr": lambda: L.BayesianLinearRegression(),
        "rbfn": lambda: L.RBFN(n_centres=5, random_state=0),
        "krr": lambda: L.KernelRidge(),
        "gp": lambda: L.GaussianProcess(max_iter=3, random_state=0),
        "irfrls": lambda: L.IRFRLS(n_features=20, random_state=0),
        "issgpr": lambda: L.ISSGPR(n_frequencies=10, max_opt_iter=3, random_state=0),
        "lwr": lambda: L.LWR(n_fields=3, random_state=0),
        "lwbr": lambda: L.LWBR(),
        "lwpr": lambda: L.LWPR(random_state=0),
        "xcsf": lambda: L.XCSF(n_iterations=200, population_size=20, random_state=0),
        "gmr": lambda: L.GMR(n_components=2, random_state=0),
        "mlp": lambda: MLP(hidden_layers=(8,), max_epochs=2),
        "pcesn": lambda: L.PCESN(n_reservoir=10),
        "standardised": lambda: L.Standardised(L.RecursiveLeastSquares()),
    }
    if find_spec("reservoirpy") is not None:  # an optional peer (pip install reservoirpy)
        roster["reservoirpy"] = lambda: ReservoirPyESN(n_reservoir=10)
    return roster


ROSTER = _roster()
ONLINE = [name for name, make in ROSTER.items() if hasattr(make(), "partial_fit")]


def _data(seed: int = 0) -> tuple[np.ndarray, np.ndarray]:
    rng = np.random.default_rng(seed)
    X = rng.normal(size=(30, 3))
    Y = np.column_stack([np.sin(X[:, 0]) + X[:, 1], X[:, 2] ** 2]) + 0.05 * rng.normal(size=(30, 2))
    return X, Y


def _fit(name: str, X: np.ndarray, Y: np.ndarray) -> Any:
    return ROSTER[name]().fit(X, Y)


# ----------------------------------------------------------------------------- the roster
def test_the_roster_covers_every_learner_built_by_name() -> None:
    from robomodel.bench.studies import forward_dynamics
    from robomodel.learners import registry

    classes = {type(make()) for make in ROSTER.values()}
    for name in registry.names():
        if not registry.available(name) or not registry.get(name).cls.startswith("robomodel."):
            continue  # scikit-learn's own (linear, knn); an optional peer not installed
        assert registry.get(name).load() in classes, f"learner {name!r} is not tested here"
    for name in forward_dynamics.available_learners():
        learner = forward_dynamics.make_model(name, n_joints=2).learner
        if learner is None or not type(learner).__module__.startswith("robomodel."):
            continue  # persistence has none; "linear" is scikit-learn's own LinearRegression
        assert type(learner) in classes, f"forward-dynamics learner {name!r} is not tested here"
    for name in learners.__all__:
        assert getattr(learners, name) in classes, f"robomodel.learners.{name} is not tested here"
    from robomodel.learners import neural

    # DeepMPC (positions and forces, not X and y) has its own test below.
    assert set(neural.__all__) == {"MLP", "DeepMPC"}


# ----------------------------------------------------------------------- data that is fine
@pytest.mark.parametrize("name", ROSTER)
def test_fit_on_normal_data_predicts_finite_values(name: str) -> None:
    X, Y = _data()
    pred = np.asarray(_fit(name, X, Y).predict(X))
    assert pred.shape == Y.shape
    assert np.all(np.isfinite(pred))


@pytest.mark.parametrize("name", ROSTER)
def test_constant_columns_and_large_in_range_scales_still_fit(name: str) -> None:
    # A locked joint (a constant input column) and a constant target column: whatever divides
    # by a standard deviation must not divide by zero. Then data near the bound (1e90) and
    # far below 1 (1e-90): squares of both are finite, so both must fit.
    X, Y = _data(1)
    X[:, 1] = 0.7
    Y[:, 0] = -2.0
    for Xs, Ys in ((X, Y), (X * 1e90, Y * 1e90), (X * 1e-90, Y), (X, Y * 1e-90)):
        pred = np.asarray(_fit(name, Xs, Ys).predict(Xs))
        assert np.all(np.isfinite(pred))


# --------------------------------------------------------------------- data that overflows
@pytest.mark.parametrize("name", ROSTER)
@pytest.mark.parametrize("arg", ["X", "y"])
def test_fit_refuses_data_whose_squares_overflow(name: str, arg: str) -> None:
    X, Y = _data()
    # The case: a whole argument of magnitude 1e200 (all-NaN or mean predictions).
    huge = {"X": X, "y": Y}
    huge[arg] = huge[arg] * 1e200
    with pytest.raises(DataError) as err:
        _fit(name, huge["X"], huge["y"])
    assert err.value.field == arg and err.value.row == 0
    assert "column 0" in str(err.value)
    # One bad value: the error names its column and row.
    bad = {"X": X.copy(), "y": Y.copy()}
    row, col = (7, 2) if arg == "X" else (11, 1)
    bad[arg][row, col] = -3e150
    with pytest.raises(DataError, match=f"column {col} holds -3e\\+150") as err:
        _fit(name, bad["X"], bad["y"])
    assert err.value.field == arg and err.value.row == row


@pytest.mark.parametrize("name", ROSTER)
@pytest.mark.parametrize("value", [np.nan, np.inf, -np.inf])
def test_fit_refuses_non_finite_data_by_column_and_row(name: str, value: float) -> None:
    X, Y = _data()
    X[5, 1] = value
    with pytest.raises(DataError, match=r"column 1 holds .*non-finite") as err:
        _fit(name, X, Y)
    assert err.value.field == "X" and err.value.row == 5


@pytest.mark.parametrize("name", ONLINE)
def test_partial_fit_refuses_overflowing_rows_and_changes_nothing(name: str) -> None:
    X, Y = _data()
    with pytest.raises(DataError):  # an unfitted learner's first update
        ROSTER[name]().partial_fit(X[:5] * 1e200, Y[:5])
    model = ROSTER[name]().partial_fit(X[:20], Y[:20])
    before = np.asarray(model.predict(X))
    for bad_x, bad_y, arg in ((X[20:] * 1e200, Y[20:], "X"), (X[20:], Y[20:] * 1e200, "y")):
        with pytest.raises(DataError) as err:
            model.partial_fit(bad_x, bad_y)
        assert err.value.field == arg and err.value.row == 0
        np.testing.assert_array_equal(np.asarray(model.predict(X)), before)


@pytest.mark.parametrize("name", ROSTER)
@pytest.mark.parametrize("value", [np.nan, np.inf, -np.inf, 1e200])
def test_predict_refuses_bad_queries_by_column_and_row(name: str, value: float) -> None:
    X, Y = _data()
    model = _fit(name, X, Y)
    Q = X[:6].copy()
    Q[4, 1] = value
    with pytest.raises(DataError, match="column 1") as err:
        model.predict(Q)
    assert err.value.field == "X" and err.value.row == 4


def test_the_bound_itself_is_accepted() -> None:
    X, Y = _data()
    X[3, 0], Y[4, 1] = VALUE_LIMIT, -VALUE_LIMIT
    model = learners.LeastSquares().fit(X, Y)
    assert np.all(np.isfinite(model.predict(X)))


def test_pcesn_step_refuses_a_non_finite_input() -> None:
    X, Y = _data()
    model = ROSTER["pcesn"]().fit(X, Y)
    model.reset()
    with pytest.raises(DataError, match="column 2") as err:
        model.step(np.array([0.1, 0.2, np.nan]))
    assert err.value.field == "x"
    assert np.all(np.isfinite(model.state))  # the NaN never reached the reservoir


def test_deepmpc_refuses_overflowing_positions_forces_and_queries() -> None:
    from robomodel.learners.neural import DeepMPC

    rng = np.random.default_rng(0)
    X = [0.01 * np.cumsum(rng.normal(size=(60, 2)), axis=0) for _ in range(3)]
    U = [rng.normal(size=(60, 2)) for _ in range(3)]
    bad = [x.copy() for x in X]
    bad[1][9, 0] = 1e200
    with pytest.raises(DataError, match="positions column 0 holds 1e\\+200") as err:
        DeepMPC().fit(bad, U)
    assert err.value.field == "cut 1" and err.value.row == 9
    bad = [u.copy() for u in U]
    bad[2][4, 1] = np.nan
    with pytest.raises(DataError, match="forces column 1 holds NaN, a non-finite") as err:
        DeepMPC().fit(X, bad)
    assert err.value.field == "cut 2" and err.value.row == 4
    tiny = {"n_latent_hidden": 4, "n_latent": 4, "n_output_hidden": 4, "recurrent": False}
    model = DeepMPC(block_size=5, pretrain_iter=1, one_block_iter=1, **tiny).fit(X, U)
    past_x, past_u = np.stack([x[:20] for x in X]), np.stack([u[:20] for u in U])
    future_u = np.stack([u[20:30] for u in U])
    assert np.all(np.isfinite(model.predict(past_x, past_u, future_u)))
    past_u[1, 4, 0] = -1e200
    with pytest.raises(DataError, match="past_u\\[1\\] column 0") as err:
        model.predict(past_x, past_u, future_u)
    assert err.value.row == 4


# ------------------------------------------- in range, but beyond what a learner can hold
def test_a_constant_column_of_any_size_standardises_to_about_zero() -> None:
    from robomodel.learners._columns import standardisation

    A = np.column_stack([np.full(30, 7e89), np.full(30, -0.7), np.arange(30.0)])
    mean, scale = standardisation(A)
    Z = (A - mean) / scale
    assert np.all(np.abs(Z[:, :2]) <= 1e-12)  # scale 1 left the mean's rounding: 1e74
    np.testing.assert_allclose(scale[2], np.arange(30.0).std())


def test_fits_that_float64_cannot_hold_are_named_errors() -> None:
    X, Y = _data()
    # Least squares on inputs spread over 1e-300 with targets of 1e99: slopes of 1e399.
    with pytest.raises(DataError, match="fitted coef_ is not finite"):
        learners.LeastSquares().fit(X * 1e-300, Y * 1e99)
    # RBFN on inputs spread over 1e-200: its widths' squares underflow.
    with pytest.raises(DataError, match="too close together"):
        learners.RBFN(n_centres=5).fit(X * 1e-200, Y)
    # Offsets that swallow the spread in float64 leave C^T C singular: named, not LinAlgError.
    with pytest.raises(ModelError, match="not positive definite in float64"):
        learners.BayesianLinearRegression().fit(X + 1e99, Y)
    with pytest.raises(ModelError, match="singular in float64"):
        learners.RecursiveLeastSquares().fit(X + 1e99, Y)


@pytest.mark.parametrize("name", ["mlp", "lwr"])
def test_a_query_too_far_to_extrapolate_to_is_a_named_error(name: str) -> None:
    # MLP computes in float32 (3.4e38); LWR's inputs spread over 1e-150 put 1e99 at 1e249
    # widths from every field.
    X, Y = _data()
    scale = 1.0 if name == "mlp" else 1e-150
    model = _fit(name, X * scale, Y)
    Q = X[:3] * scale
    Q[2] = 1e99
    with pytest.raises(DataError, match="not finite in its arithmetic") as err:
        model.predict(Q)
    assert err.value.field == "X" and err.value.row == 2
    assert np.all(np.isfinite(model.predict(Q[:2])))


# ------------------------------------------------------------------------------------ fuzz
_FAST = ["ls", "ridge", "rls", "blr", "rbfn", "krr", "irfrls", "lwr", "lwbr", "gmr", "pcesn"]


@given(
    name=st.sampled_from(_FAST),
    x_exp=st.integers(-320, 320),
    y_exp=st.integers(-320, 320),
    q_exp=st.integers(-320, 320),
)
def test_fuzz_any_scale_gives_finite_predictions_or_a_named_error(
    name: str, x_exp: int, y_exp: int, q_exp: int
) -> None:
    """Inputs, targets and queries from 1e-320 (subnormal) to 1e320 (inf): a learner either
    refuses them with a named error or predicts finite values, at fit and at predict."""
    X, Y = _data()
    with np.errstate(all="ignore"):  # 1e320 is inf, 1e-320 subnormal
        sx, sy, sq = (np.power(10.0, e) for e in (x_exp, y_exp, q_exp))
        Xs, Ys, Q = X * sx, Y * sy, X[:4] * sq
    try:
        model = _fit(name, Xs, Ys)
    except NAMED:
        return
    for query in (Xs, Q):
        try:
            pred = np.asarray(model.predict(query))
        except NAMED:
            continue
        assert np.all(np.isfinite(pred))

"""Tests of robomodel.learners.xcsf: XCSF (evolved ellipsoids, RLS local linear models)."""

from __future__ import annotations

import numpy as np
import pytest
from sklearn.linear_model import LinearRegression
from sklearn.utils.estimator_checks import parametrize_with_checks

from robomodel.errors import ConfigError, DataError, ModelError
from robomodel.learners.unified import UnifiedModel
from robomodel.learners.xcsf import XCSF


def _nmse(pred: np.ndarray, target: np.ndarray) -> float:
    return float(np.mean((pred - target) ** 2) / np.var(target))


def _f2(X: np.ndarray) -> np.ndarray:
    return np.sin(X[:, 0]) * np.cos(X[:, 1])


def _jacobian_2r(q: np.ndarray) -> np.ndarray:
    """(N, 2, 2) Jacobian of the planar 2R arm's tip with link lengths 1 and 1."""
    s1, c1 = np.sin(q[:, 0]), np.cos(q[:, 0])
    s12, c12 = np.sin(q[:, 0] + q[:, 1]), np.cos(q[:, 0] + q[:, 1])
    return np.stack([np.stack([-s1 - s12, -s12], -1), np.stack([c1 + c12, c12], -1)], 1)


def _match(model: XCSF, X: np.ndarray) -> np.ndarray:
    """(N, E) whether each classifier matches each row, from the public population."""
    pop = model.population_
    diff = X[:, None, model.condition_columns_] - pop["centre"][None]
    return np.einsum("nei,eij,nej->ne", diff, pop["metric"], diff) < 1.0


def test_sine_1d_beats_linear_least_squares() -> None:
    rng = np.random.default_rng(0)
    X = rng.uniform(-3.0, 3.0, size=(1000, 1))
    Xt = np.linspace(-2.9, 2.9, 400)[:, None]
    model = XCSF(n_iterations=5000, population_size=100).fit(X, np.sin(X[:, 0]))
    nmse = _nmse(model.predict(Xt), np.sin(Xt[:, 0]))
    ls = _nmse(LinearRegression().fit(X, np.sin(X[:, 0])).predict(Xt), np.sin(Xt[:, 0]))
    assert nmse < 2e-3
    assert nmse < 0.01 * ls


def test_2d_function_beats_linear_least_squares() -> None:
    rng = np.random.default_rng(1)
    X = rng.uniform(-2.5, 2.5, size=(3000, 2))
    Xt = rng.uniform(-2.4, 2.4, size=(800, 2))
    model = XCSF(n_iterations=6000).fit(X, _f2(X))
    nmse = _nmse(model.predict(Xt), _f2(Xt))
    ls = _nmse(LinearRegression().fit(X, _f2(X)).predict(Xt), _f2(Xt))
    assert nmse < 0.02
    assert nmse < 0.03 * ls
    assert model.n_macro_classifiers_ <= model.population_size


def test_population_stays_within_size() -> None:
    rng = np.random.default_rng(2)
    X = rng.uniform(-1.0, 1.0, size=(1500, 3))
    y = np.sin(3 * X[:, 0]) + X[:, 1] * X[:, 2]
    model = XCSF(population_size=30, set_subsumption=True, input_range=[[-1, 1]] * 3)
    for a in range(0, 1500, 100):
        model.partial_fit(X[a : a + 100], y[a : a + 100])
        num = model.population_["numerosity"]
        assert num.sum() <= 30 and np.all(num >= 1)
        assert model.n_macro_classifiers_ == len(num) <= 30
    assert model.n_samples_seen_ == 1500


def test_condensation_shrinks_the_population_and_keeps_the_error() -> None:
    rng = np.random.default_rng(3)
    X = rng.uniform(-2.5, 2.5, size=(3000, 2))
    Xt = rng.uniform(-2.4, 2.4, size=(800, 2))
    model = XCSF(n_iterations=4000, condensation_fraction=0.0).fit(X, _f2(X))
    before_n, before = model.n_macro_classifiers_, _nmse(model.predict(Xt), _f2(Xt))
    seen = model.n_samples_seen_
    model.condense(1500)
    after_n, after = model.n_macro_classifiers_, _nmse(model.predict(Xt), _f2(Xt))
    assert model.n_samples_seen_ == seen + 1500
    assert after_n < 0.5 * before_n
    assert after < 1.5 * before + 0.005
    # fit's own condensation phase gives a compact population as well.
    compact = XCSF(n_iterations=4000, condensation_fraction=0.3).fit(X, _f2(X))
    assert compact.n_macro_classifiers_ < 0.5 * before_n


def test_accurate_classifier_fitness_approaches_one() -> None:
    rng = np.random.default_rng(4)
    X = rng.uniform(-1.0, 1.0, size=(500, 2))
    y = X @ [2.0, -1.0] + 0.5
    # One classifier whose field covers the whole input box, no GA: it is alone in every match
    # set, its error falls below epsilon0, its accuracy is 1 and F -> 1 - 0.99 * 0.9^k.
    lone = XCSF(
        n_iterations=100,
        population_size=1,
        cover_width_range=(3.0, 3.0),
        theta_ga=1e9,
        condensation_fraction=0.0,
    ).fit(X, y)
    pop = lone.population_
    assert len(pop) == 1 and pop["experience"][0] == 100
    assert pop["error"][0] < lone.epsilon0
    np.testing.assert_allclose(pop["fitness"][0], 1.0 - 0.99 * 0.9**100, rtol=1e-9)
    # A full run on the linear target: every experienced classifier is accurate, and the
    # fitnesses in a match set, relative accuracies, sum to about 1.
    model = XCSF(n_iterations=3000, population_size=50, condensation_fraction=0.0).fit(X, y)
    pop = model.population_
    assert np.all(pop["error"][pop["experience"] > 20] < model.epsilon0)
    totals = np.where(_match(model, X), pop["fitness"], 0.0).sum(axis=1)
    assert 0.85 < np.mean(totals) < 1.1


def test_slopes_on_dq_approximate_the_jacobian_at_the_centre() -> None:
    rng = np.random.default_rng(5)
    q = rng.uniform(-1.0, 1.0, size=(3000, 2))
    dq = rng.uniform(-1.0, 1.0, size=(3000, 2))
    Y = np.einsum("nij,nj->ni", _jacobian_2r(q), dq)
    X = np.c_[q, dq]
    model = XCSF(
        n_iterations=8000, population_size=200, condition_columns=[0, 1], prediction_columns=[2, 3]
    ).fit(X, Y)
    pop = model.population_
    assert pop["centre"].shape[1] == 2 and pop["slopes"].shape[1:] == (2, 2)
    J_true = _jacobian_2r(pop["centre"])
    J_est = np.transpose(pop["slopes"], (0, 2, 1))  # slopes[e, j, i] = d y_i / d dq_j
    w = pop["numerosity"] * (pop["experience"] >= 20)
    err = np.average(np.abs(J_est - J_true).max(axis=(1, 2)), weights=w)
    # A constant Jacobian (global least squares on dq) is wrong by about 1 at these centres.
    J_const = LinearRegression(fit_intercept=False).fit(dq, Y).coef_
    err_const = np.average(np.abs(J_const - J_true).max(axis=(1, 2)), weights=w)
    assert err < 0.2
    assert err < 0.25 * err_const
    # y = J(q) dq has no offset: the local offsets are small.
    assert np.average(np.abs(pop["offset"]).max(axis=1), weights=w) < 0.1


def test_seeded_runs_are_reproducible() -> None:
    rng = np.random.default_rng(6)
    X = rng.uniform(-1.0, 1.0, size=(400, 2))
    y = np.c_[np.sin(3 * X[:, 0]), X[:, 0] * X[:, 1]]
    a = XCSF(n_iterations=1500, population_size=60, random_state=7).fit(X, y)
    b = XCSF(n_iterations=1500, population_size=60, random_state=7).fit(X, y)
    c = XCSF(n_iterations=1500, population_size=60, random_state=8).fit(X, y)
    pa, pb = a.population_, b.population_
    for name in pa.dtype.names:
        np.testing.assert_array_equal(pa[name], pb[name])
    np.testing.assert_array_equal(a.predict(X), b.predict(X))
    assert not np.array_equal(a.predict(X), c.predict(X))
    assert a.predict(X).shape == (400, 2)


def test_partial_fit_sample_by_sample_equals_one_batch() -> None:
    rng = np.random.default_rng(9)
    X = rng.uniform(-3.0, 3.0, size=(600, 1))
    y = np.sin(X[:, 0])
    params = dict(population_size=50, input_range=[[-3.0, 3.0]], random_state=3)
    batch = XCSF(**params).partial_fit(X, y)
    single = XCSF(**params)
    for i in range(len(X)):
        single.partial_fit(X[i : i + 1], y[i : i + 1])
    np.testing.assert_array_equal(batch.predict(X), single.predict(X))
    assert single.n_samples_seen_ == 600
    np.testing.assert_array_equal(batch.input_low_, [-3.0])
    # Online learning continues; the normalisation stays that of the first call.
    for _ in range(5):
        batch.partial_fit(X, y)
    assert _nmse(batch.predict(X), y) < 0.01
    with pytest.raises(ModelError, match="partial_fit"):
        batch.condense(10)
    batch.condense(10, X, y)
    with pytest.raises(ValueError, match="outputs"):
        batch.partial_fit(X, np.c_[y, y])


def test_no_match_uses_the_nearest_classifier() -> None:
    rng = np.random.default_rng(10)
    X = rng.uniform(-1.0, 1.0, size=(300, 1))
    model = XCSF(n_iterations=1000, population_size=20).fit(X, 2.0 * X[:, 0])
    far = np.array([[40.0]])
    assert not _match(model, far).any()
    pop = model.population_
    diff = far[:, None, :] - pop["centre"][None]
    e = int(np.argmin(np.einsum("nei,eij,nej->ne", diff, pop["metric"], diff)))
    expected = pop["offset"][e] + (far[0] - pop["anchor"][e]) @ pop["slopes"][e]
    np.testing.assert_allclose(model.predict(far), expected, rtol=1e-10)


@pytest.mark.parametrize("columns", [(None, None), ([0, 1], [1, 2])])
def test_unified_model_gives_each_classifier_its_local_model(columns) -> None:
    rng = np.random.default_rng(11)
    X = rng.uniform([-1.0, 0.0, -2.0], [1.0, 3.0, 2.0], size=(500, 3))
    y = np.c_[np.sin(2 * X[:, 0]) * X[:, 2], X[:, 1] ** 2]
    cond, pred = columns
    model = XCSF(
        n_iterations=1500,
        population_size=60,
        condition_columns=cond,
        prediction_columns=pred,
        activation_weighting=True,
    ).fit(X, y)
    um = model.unified_model()
    assert isinstance(um, UnifiedModel) and um.kind == "local-linear"
    pop = model.population_
    assert um.n_units == len(pop) and um.slopes.shape == (len(pop), 3, 2)
    Xq = rng.uniform([-1.0, 0.0, -2.0], [1.0, 3.0, 2.0], size=(50, 3))
    # Local model of every unit at every query, and its Gaussian activation.
    diff = Xq[:, None, :] - um.centres[None]
    local = np.einsum("nei,eim->nem", diff, um.slopes) + um.weights[None]
    phi = um.activations(Xq)
    # XCSF's prediction: fitness times activation over the matching classifiers.
    match = -2.0 * np.log(phi) < 1.0
    w = np.where(match, pop["fitness"] * phi, 0.0)
    keep = w.sum(axis=1) > 0
    expected = np.einsum("ne,nem->nm", w, local)[keep] / w.sum(axis=1)[keep, None]
    np.testing.assert_allclose(model.predict(Xq)[keep], expected, rtol=1e-8, atol=1e-10)
    np.testing.assert_array_equal(match, _match(model, Xq))


@pytest.mark.parametrize(
    ("name", "value"),
    [
        ("population_size", 0),
        ("population_size", 2.5),
        ("n_iterations", 0),
        ("epsilon0", 0.0),
        ("beta", 1.5),
        ("nu", -1.0),
        ("theta_ga", -1.0),
        ("selection", "best"),
        ("tournament_fraction", 0.0),
        ("chi", 2.0),
        ("mu", 1.5),
        ("theta_del", -1),
        ("delta", float("nan")),
        ("ga_subsumption", "yes"),
        ("cover_width_range", (1.0, 0.5)),
        ("cover_width_range", (0.0, 1.0)),
        ("cover_width_range", "wide"),
        ("delta_rls", 0.0),
        ("lambda_rls", 1.2),
        ("condensation_fraction", 1.0),
        ("condition_columns", []),
        ("condition_columns", [0, 5]),
        ("condition_columns", [0, 0]),
        ("prediction_columns", [1.5]),
        ("random_state", "seed"),
    ],
)
def test_bad_hyperparameters_raise_config_error(name: str, value: object) -> None:
    X = np.random.default_rng(12).uniform(size=(20, 2))
    params = {"n_iterations": 10, name: value}
    with pytest.raises(ConfigError, match=name):
        XCSF(**params).fit(X, X[:, 0])


def test_bad_input_range_raises_config_error() -> None:
    X = np.random.default_rng(13).uniform(size=(20, 2))
    for bad in ([[0, 1]], [[0, 1], [2, 1]], [[0, np.inf], [0, 1]]):
        with pytest.raises(ConfigError, match="input_range"):
            XCSF(input_range=bad).partial_fit(X, X[:, 0])


def test_nan_input_raises_value_error_and_changes_nothing() -> None:
    rng = np.random.default_rng(14)
    X = rng.uniform(size=(50, 2))
    model = XCSF(n_iterations=200, population_size=20).fit(X, X[:, 0])
    before = model.predict(X)
    Xbad = X.copy()
    Xbad[3, 1] = np.nan
    for call in (
        lambda: model.fit(Xbad, X[:, 0]),
        lambda: model.partial_fit(Xbad, X[:, 0]),
        lambda: model.predict(Xbad),
        lambda: model.fit(X, np.where(np.arange(50) == 7, np.nan, X[:, 0])),
    ):
        with pytest.raises(ValueError):
            call()
    np.testing.assert_array_equal(model.predict(X), before)
    model.set_params(condition_columns=[0, 9])
    with pytest.raises(ConfigError, match="condition_columns"):
        model.fit(X, X[:, 0])
    np.testing.assert_array_equal(model.predict(X), before)


def test_variants_learn() -> None:
    rng = np.random.default_rng(15)
    X = rng.uniform(-3.0, 3.0, size=(600, 2))
    y = np.sin(X[:, 0]) + 0.3 * X[:, 1]
    for params in (
        dict(selection="roulette"),
        dict(rotation=False, set_subsumption=True),
        dict(ga_subsumption=False, lambda_rls=0.999, mu=0.2),
    ):
        model = XCSF(n_iterations=2000, population_size=100, **params).fit(X, y)
        assert _nmse(model.predict(X), y) < 0.02, params
    # No prediction columns: piecewise-constant predictions (XCS-like), coarser but working.
    const = XCSF(n_iterations=2000, population_size=100, prediction_columns=[]).fit(X, y)
    assert const.population_["slopes"].shape[1:] == (0, 1)
    assert _nmse(const.predict(X), y) < 0.2


# The default n_iterations makes a single fit take seconds; the checks run a small config.
# Its wider covering fields let 500 iterations cover the checks' 10-D regression data.
@parametrize_with_checks([XCSF(n_iterations=500, population_size=50, cover_width_range=(0.5, 2.0))])
def test_sklearn_estimator_checks(estimator, check) -> None:
    check(estimator)


@pytest.mark.parametrize("weighted", [False, True])
def test_jacobian_function_is_the_derivative_of_predict_on_dq(weighted: bool) -> None:
    rng = np.random.default_rng(6)
    q = rng.uniform(-1.0, 1.0, size=(2000, 2))
    dq = rng.uniform(-1.0, 1.0, size=(2000, 2))
    Y = np.einsum("nij,nj->ni", _jacobian_2r(q), dq)
    model = XCSF(
        n_iterations=3000,
        population_size=100,
        condition_columns=[0, 1],
        prediction_columns=[2, 3],
        activation_weighting=weighted,
    ).fit(np.c_[q, dq], Y)
    jacobian = model.jacobian_function([2, 3])
    eye = np.eye(2)
    # Inside the data, and far outside it, where no classifier matches (the nearest one's).
    rows = np.vstack([rng.uniform(-1.0, 1.0, (20, 4)), [[5.0, -5.0, 0.3, 0.1]]])
    assert not _match(model, rows[-1:]).any()
    for x in rows:
        J = jacobian(x)
        # The prediction is linear in dq: central differences along dq are exact to rounding.
        plus = model.predict(np.array([np.r_[x[:2], x[2:] + e] for e in eye]))
        minus = model.predict(np.array([np.r_[x[:2], x[2:] - e] for e in eye]))
        np.testing.assert_allclose(J, ((plus - minus) / 2).T, atol=1e-9)
        np.testing.assert_array_equal(J, jacobian(np.r_[x[:2], -x[2:]]))  # dq does not matter
        np.testing.assert_allclose(model.jacobian_function([3])(x), J[:, [1]], rtol=1e-12)


def test_jacobian_function_keeps_the_population_it_was_made_from() -> None:
    rng = np.random.default_rng(7)
    X = rng.uniform(-1.0, 1.0, size=(500, 2))
    model = XCSF(
        n_iterations=1000, population_size=50, condition_columns=[0], prediction_columns=[1]
    ).fit(X, X[:, 0] * X[:, 1])
    before = model.jacobian_function([1])
    x = np.array([0.3, 0.0])
    J = before(x).copy()
    model.partial_fit(X, 3.0 * X[:, 0] * X[:, 1])
    np.testing.assert_array_equal(before(x), J)
    assert not np.array_equal(model.jacobian_function([1])(x), J)


def test_jacobian_function_refuses_columns_a_condition_sees_and_bad_rows() -> None:
    from robomodel.errors import DataError

    rng = np.random.default_rng(8)
    X = rng.uniform(-1.0, 1.0, size=(200, 2))
    model = XCSF(
        n_iterations=300, population_size=30, condition_columns=[0], prediction_columns=[0, 1]
    ).fit(X, X.sum(axis=1))
    with pytest.raises(ConfigError, match=r"columns \[0\] must be prediction columns"):
        model.jacobian_function([0, 1])  # a condition sees column 0
    with pytest.raises(ConfigError, match="columns must be"):
        model.jacobian_function([2])  # there is no column 2
    jacobian = model.jacobian_function([1])
    assert jacobian(np.zeros(2)).shape == (1, 1)
    for bad in (np.zeros(3), [0.0, np.nan], np.zeros((1, 2))):
        with pytest.raises(DataError, match="x"):
            jacobian(bad)


def test_more_outputs_than_fitted_is_a_data_error():
    rng = np.random.default_rng(0)
    X, Y = rng.uniform(-1, 1, (40, 2)), rng.uniform(-1, 1, (40, 2))
    model = XCSF(n_iterations=50, population_size=10, random_state=0).fit(X, Y)
    wider = np.hstack([Y, Y[:, :1]])
    with pytest.raises(DataError, match="y has 3 outputs, but XCSF was fitted with 2"):
        model.partial_fit(X, wider)
    with pytest.raises(DataError, match="y has 3 outputs, but XCSF was fitted with 2"):
        model.condense(5, X, wider)

"""Tests of robomodel.learners.local.LWR (locally weighted regression, fixed fields)."""

from __future__ import annotations

import math
import warnings

import numpy as np
import pytest
from sklearn.utils.estimator_checks import parametrize_with_checks

from robomodel.errors import ConfigError
from robomodel.learners.local import LWR
from robomodel.learners.unified import UnifiedModel


def _sin(n: int = 500, seed: int = 0, noise: float = 0.0) -> tuple[np.ndarray, np.ndarray]:
    rng = np.random.default_rng(seed)
    X = rng.uniform(-3.0, 3.0, size=(n, 1))
    return X, np.sin(2.0 * X[:, 0]) + noise * rng.standard_normal(n)


def _data2(n: int = 800, seed: int = 1) -> tuple[np.ndarray, np.ndarray]:
    rng = np.random.default_rng(seed)
    X = rng.uniform(-2.0, 2.0, size=(n, 2)) * [1.0, 30.0] + [0.0, 100.0]
    Y = np.c_[np.sin(X[:, 0]) * np.cos(X[:, 1] / 30.0), X[:, 0] + 0.01 * X[:, 1]]
    return X, Y


@pytest.mark.parametrize(
    "kw", [{"n_fields": 15}, {"n_fields": 20, "centres": "kmeans"}], ids=["grid", "kmeans"]
)
def test_small_nmse_on_sin(kw: dict) -> None:
    X, y = _sin(noise=0.05)
    model = LWR(**kw).fit(X, y)
    Xt = np.linspace(-2.9, 2.9, 400)[:, None]
    truth = np.sin(2.0 * Xt[:, 0])
    nmse = np.mean((model.predict(Xt) - truth) ** 2) / np.var(truth)
    assert nmse < 2e-3
    assert model.n_fields_ == kw["n_fields"]


@pytest.mark.parametrize("centres", ["grid", "kmeans"])
def test_unified_prediction_equals_predict(centres: str) -> None:
    X, Y = _data2()
    model = LWR(n_fields=(6, 5) if centres == "grid" else 25, centres=centres).fit(X, Y)
    u = model.unified_model()
    assert isinstance(u, UnifiedModel) and u.kind == "local-linear"
    E = model.n_fields_
    assert (
        u.centres.shape == (E, 2) and u.metrics.shape == (E, 2, 2) and u.slopes.shape == (E, 2, 2)
    )
    rng = np.random.default_rng(2)
    # Inside the data and a little beyond it.
    Xt = rng.uniform(-2.5, 2.5, size=(300, 2)) * [1.0, 30.0] + [0.0, 100.0]
    np.testing.assert_allclose(u.predict(Xt), model.predict(Xt), rtol=1e-10, atol=1e-12)
    np.testing.assert_allclose(u.widths, model.widths_, rtol=1e-12)


def _product(n: int = 1500, seed: int = 3) -> tuple[np.ndarray, np.ndarray]:
    """y = sin(x0) x1 + x2: nonlinear in x0 only, like a torque in the acceleration."""
    rng = np.random.default_rng(seed)
    X = rng.uniform(-2.0, 2.0, size=(n, 3))
    return X, np.sin(X[:, 0]) * X[:, 1] + X[:, 2]


@pytest.mark.parametrize(
    "kw", [{"n_fields": 12}, {"n_fields": 12, "centres": "kmeans"}], ids=["grid", "kmeans"]
)
def test_field_columns_leave_the_other_inputs_linear(kw: dict) -> None:
    X, y = _product()
    model = LWR(field_columns=[0], **kw).fit(X, y)
    assert model.n_fields_ == 12
    np.testing.assert_array_equal(model.field_columns_, [0])
    assert np.all(np.isinf(model.widths_[:, 1:])) and np.all(np.isfinite(model.widths_[:, 0]))
    # The blend weights do not depend on x1, x2: the prediction is affine in them.
    rng = np.random.default_rng(4)
    x0 = rng.uniform(-2.0, 2.0, size=50)
    rows = [model.predict(np.c_[x0, np.full(50, v), np.full(50, -v)]) for v in (-1.0, 0.0, 1.0)]
    np.testing.assert_allclose(rows[2] - rows[1], rows[1] - rows[0], atol=1e-10)
    # Fields on x0 alone need not tile x1 and x2: far better than as many fields on all three.
    Xt, yt = _product(n=1000, seed=5)
    on_x0 = np.mean((model.predict(Xt) - yt) ** 2) / np.var(yt)
    full = LWR(n_fields=12, centres="kmeans").fit(X, y)
    on_all = np.mean((full.predict(Xt) - yt) ** 2) / np.var(yt)
    assert on_x0 < 5e-3 and on_x0 < 0.2 * on_all
    u = model.unified_model()
    np.testing.assert_array_equal(u.metrics[:, 1:, :], 0.0)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        np.testing.assert_allclose(u.widths, model.widths_, rtol=1e-12)
    np.testing.assert_allclose(u.predict(Xt).ravel(), model.predict(Xt), rtol=1e-10, atol=1e-12)


def test_neighbouring_fields_intersect_at_overlap() -> None:
    X, y = _sin()
    for overlap in (0.2, 0.5, 0.9):
        u = LWR(n_fields=7, overlap=overlap).fit(X, y).unified_model()
        centres = u.centres[:, 0]
        np.testing.assert_allclose(centres, np.linspace(X.min(), X.max(), 7), rtol=1e-12)
        mid = 0.5 * (centres[2] + centres[3])
        phi = u.activations(np.array([[mid]]))[0]
        np.testing.assert_allclose(phi[2:4], overlap, rtol=1e-12)
    # k-means: each field at its nearest neighbour's midpoint has height `overlap` (isotropic in
    # standardised units).
    model = LWR(n_fields=6, centres="kmeans", overlap=0.3).fit(X, y)
    c = np.sort(model.centres_[:, 0])
    i = int(np.argmin(np.abs(model.centres_[:, 0] - c[2])))
    nearest = np.min(np.abs(np.delete(model.centres_[:, 0], i) - model.centres_[i, 0]))
    width = model.widths_[i, 0]
    np.testing.assert_allclose(math.exp(-0.5 * (0.5 * nearest / width) ** 2), 0.3, rtol=1e-10)


def test_local_models_are_weighted_least_squares() -> None:
    X, Y = _data2(n=300, seed=3)
    model = LWR(n_fields=4, ridge=0.0).fit(X, Y)
    for e in (0, 5, 11):
        c, s = model.centres_[e], model.widths_[e]
        w = np.exp(-0.5 * (((X - c) / s) ** 2).sum(axis=1))
        design = np.c_[np.ones(len(X)), X - c]
        sw = np.sqrt(w)[:, None]
        beta = np.linalg.lstsq(design * sw, Y * sw, rcond=None)[0]
        np.testing.assert_allclose(model.offsets_[e], beta[0], rtol=1e-7, atol=1e-9)
        np.testing.assert_allclose(model.slopes_[e], beta[1:], rtol=1e-7, atol=1e-9)


def test_linear_target_is_reproduced_exactly() -> None:
    rng = np.random.default_rng(4)
    X = rng.uniform(-1.0, 1.0, size=(200, 3))
    y = X @ [2.0, -1.0, 0.5] + 3.0
    model = LWR(n_fields=3, ridge=0.0).fit(X, y)
    Xt = rng.uniform(-1.5, 1.5, size=(50, 3))
    np.testing.assert_allclose(model.predict(Xt), Xt @ [2.0, -1.0, 0.5] + 3.0, rtol=1e-9)


def test_multioutput_equals_separate_fits() -> None:
    X, Y = _data2(n=300, seed=5)
    Xt = X[:30] + 0.05
    both = LWR(n_fields=5).fit(X, Y).predict(Xt)
    assert both.shape == (30, 2)
    for j in range(2):
        one = LWR(n_fields=5).fit(X, Y[:, j]).predict(Xt)
        assert one.shape == (30,)
        np.testing.assert_allclose(both[:, j], one, rtol=1e-10, atol=1e-12)


def test_far_queries_follow_nearest_field() -> None:
    X, y = _sin()
    model = LWR(n_fields=10).fit(X, y)
    far = np.array([[1e4]])
    assert np.isfinite(model.predict(far)[0])
    last = int(np.argmax(model.centres_[:, 0]))
    expected = model.slopes_[last, 0, 0] * (1e4 - model.centres_[last, 0]) + model.offsets_[last, 0]
    np.testing.assert_allclose(model.predict(far)[0], expected, rtol=1e-12)


def test_chunked_and_fast_paths_equal_plain(monkeypatch: pytest.MonkeyPatch) -> None:
    import robomodel.learners.local as local

    X, Y = _data2(n=300, seed=8)
    model = LWR(n_fields=4).fit(X, Y)
    rows = X[:9] + 0.02
    mean = model.predict(rows)
    np.testing.assert_array_equal(model.predict(rows.tolist()), mean)
    monkeypatch.setattr(local, "_CHUNK_ELEMENTS", 40)  # 16 fields x 2: one row per block
    np.testing.assert_allclose(model.predict(rows), mean, rtol=1e-13)


def test_seeded_kmeans_reproduces() -> None:
    X, Y = _data2(n=300, seed=6)
    a = LWR(n_fields=12, centres="kmeans", random_state=5).fit(X, Y)
    b = LWR(n_fields=12, centres="kmeans", random_state=5).fit(X, Y)
    np.testing.assert_array_equal(a.centres_, b.centres_)
    np.testing.assert_array_equal(a.predict(X[:10]), b.predict(X[:10]))


@pytest.mark.parametrize(
    ("kw", "name"),
    [
        ({"n_fields": 0}, "n_fields"),
        ({"n_fields": 2.5}, "n_fields"),
        ({"n_fields": (3, 4, 5)}, "n_fields"),
        ({"n_fields": (3, 4), "centres": "kmeans"}, "n_fields"),
        ({"n_fields": 200}, "kmeans"),  # a 200 x 200 grid is too large
        ({"n_fields": 100, "centres": "kmeans"}, "n_samples"),
        ({"centres": "random"}, "centres"),
        ({"overlap": 0.0}, "overlap"),
        ({"overlap": 1.0}, "overlap"),
        ({"ridge": -1.0}, "ridge"),
        ({"ridge": float("inf")}, "ridge"),
        ({"random_state": "seed"}, "random_state"),
        ({"field_columns": [2]}, "field_columns"),
        ({"field_columns": [0, 0]}, "field_columns"),
        ({"field_columns": []}, "field_columns"),
        ({"field_columns": [0], "n_fields": (3, 4)}, "n_fields"),
    ],
)
def test_bad_hyperparameters_raise_config_error(kw: dict, name: str) -> None:
    X, Y = _data2(n=30)
    with pytest.raises(ConfigError, match=name):
        LWR(**kw).fit(X, Y)


def test_failed_fit_changes_nothing() -> None:
    X, Y = _data2(n=60)
    model = LWR(n_fields=3).fit(X, Y)
    before = model.predict(X[:5])
    model.set_params(n_fields=(3, 3))
    with pytest.raises(ConfigError, match="n_fields"):
        model.fit(X[:, :1], Y)
    assert model.n_features_in_ == 2
    np.testing.assert_array_equal(model.predict(X[:5]), before)


def test_nan_raises_value_error() -> None:
    X, y = _sin(n=50)
    bad = X.copy()
    bad[7, 0] = np.nan
    with pytest.raises(ValueError, match="NaN"):
        LWR().fit(bad, y)
    with pytest.raises(ValueError, match="NaN"):
        LWR().fit(X, y).predict(bad)


@parametrize_with_checks([LWR(n_fields=5, centres="kmeans"), LWR(n_fields=2)])
def test_sklearn_estimator_checks(estimator, check) -> None:
    check(estimator)

"""LeastSquares, Ridge and RecursiveLeastSquares: exact equalities with the batch solutions."""

from __future__ import annotations

import numpy as np
import pytest
from sklearn import linear_model as sk
from sklearn.utils.estimator_checks import parametrize_with_checks
from threadpoolctl import threadpool_limits

from robomodel.errors import ConfigError, ModelError
from robomodel.learners.linear import LeastSquares, RecursiveLeastSquares, Ridge, RLSState


@pytest.fixture(autouse=True, scope="module")
def _one_blas_thread():
    """Small problems on a shared machine: threaded BLAS and OpenMP only add hand-offs (the
    same tests 10-30x slower with OpenBLAS threads on two busy cores). Results are the same."""
    with threadpool_limits(limits=1):
        yield


def _data(n: int = 300, d: int = 4, k: int = 3, noise: float = 0.1, seed: int = 0):
    rng = np.random.default_rng(seed)
    X = rng.normal(size=(n, d)) * [1.0, 3.0, 0.2, 1.0][:d] + 0.5
    W = rng.normal(size=(d, k))
    return X, X @ W + 2.0 + noise * rng.normal(size=(n, k))


def _with_ones(X: np.ndarray) -> np.ndarray:
    return np.hstack([X, np.ones((len(X), 1))])


def test_least_squares_is_the_lstsq_solution_with_intercept():
    X, Y = _data()
    ls = LeastSquares().fit(X, Y)
    sol = np.linalg.lstsq(_with_ones(X), Y, rcond=None)[0]
    np.testing.assert_allclose(ls.coef_, sol[:-1].T, rtol=1e-10)
    np.testing.assert_allclose(ls.intercept_, sol[-1], rtol=1e-10)
    assert ls.rank_ == 4
    one = LeastSquares().fit(X, Y[:, 0])
    assert one.predict(X).shape == (len(X),) and np.ndim(one.intercept_) == 0
    np.testing.assert_allclose(one.predict(X), ls.predict(X)[:, 0], rtol=1e-10)


def test_ridge_penalises_slopes_only():
    X, Y = _data(n=60)
    alpha = 5.0
    r = Ridge(alpha=alpha).fit(X, Y)
    Xc, Yc = X - X.mean(0), Y - Y.mean(0)
    w = np.linalg.solve(alpha * np.eye(4) + Xc.T @ Xc, Xc.T @ Yc)
    np.testing.assert_allclose(r.coef_, w.T, rtol=1e-10)
    np.testing.assert_allclose(r.intercept_, Y.mean(0) - X.mean(0) @ w, rtol=1e-10)
    # A tiny penalty gives back least squares; a huge one only the mean.
    np.testing.assert_allclose(Ridge(alpha=1e-10).fit(X, Y).coef_, LeastSquares().fit(X, Y).coef_)
    big = Ridge(alpha=1e12).fit(X, Y)
    np.testing.assert_allclose(big.predict(X), np.broadcast_to(Y.mean(0), Y.shape), atol=1e-8)


@pytest.mark.parametrize("fit_intercept", [True, False])
def test_rls_with_forgetting_one_equals_batch_ridge_with_alpha_one_over_delta(fit_intercept):
    X, Y = _data()
    delta = 0.05  # a strong penalty, alpha = 20, so that the equality is not LS by accident
    rls = RecursiveLeastSquares(forgetting=1.0, delta=delta, fit_intercept=fit_intercept)
    for i in range(0, len(X), 11):  # ragged chunks: continuation across calls
        rls.partial_fit(X[i : i + 11], Y[i : i + 11])
    C = _with_ones(X) if fit_intercept else X
    ref = sk.Ridge(alpha=1.0 / delta, fit_intercept=False, solver="cholesky").fit(C, Y)
    W = ref.coef_.T
    np.testing.assert_allclose(rls.state_.coef, W, rtol=1e-9, atol=1e-12)
    np.testing.assert_allclose(
        rls.covariance_, np.linalg.inv(C.T @ C + np.eye(C.shape[1]) / delta), rtol=1e-9
    )
    # Our Ridge without intercept on the same design, and RLS's own batch fit, agree too.
    ours = Ridge(alpha=1.0 / delta, fit_intercept=False).fit(C, Y)
    np.testing.assert_allclose(ours.coef_, ref.coef_, rtol=1e-10)
    batch = RecursiveLeastSquares(delta=delta, fit_intercept=fit_intercept).fit(X, Y)
    np.testing.assert_allclose(batch.predict(X), rls.predict(X), rtol=1e-9, atol=1e-10)
    assert rls.state_.n_seen == batch.state_.n_seen == len(X)


def test_rls_with_forgetting_recursion_equals_weighted_batch():
    X, Y = _data(n=400, seed=1)
    lam, delta = 0.97, 10.0
    online = RecursiveLeastSquares(forgetting=lam, delta=delta)
    for x, y in zip(X, Y, strict=True):
        online.partial_fit(x[None], y[None])
    batch = RecursiveLeastSquares(forgetting=lam, delta=delta).fit(X, Y)
    np.testing.assert_allclose(online.state_.coef, batch.state_.coef, rtol=1e-8, atol=1e-10)
    np.testing.assert_allclose(online.covariance_, batch.covariance_, rtol=1e-7, atol=1e-12)
    # The weighted batch written out: row i weighs lam^(n-1-i), the prior lam^n / delta.
    C = _with_ones(X)
    v = lam ** np.arange(len(X) - 1, -1, -1)
    A = lam ** len(X) / delta * np.eye(5) + C.T @ (v[:, None] * C)
    np.testing.assert_allclose(
        batch.state_.coef, np.linalg.solve(A, C.T @ (v[:, None] * Y)), rtol=1e-9
    )


def test_forgetting_tracks_a_changing_function_better():
    rng = np.random.default_rng(2)
    n = 2000
    X = rng.normal(size=(n, 3))
    t = np.arange(n)
    # The slope of the first input drifts and then jumps: a system whose parameters change.
    w0 = np.where(t < n // 2, 1.0 + t / n, -2.0)
    y = w0 * X[:, 0] + X[:, 1] - 0.5 * X[:, 2] + 0.05 * rng.normal(size=n)

    def prequential_mse(forgetting: float) -> float:
        model = RecursiveLeastSquares(forgetting=forgetting, delta=100.0)
        model.partial_fit(X[:10], y[:10])
        errors = np.zeros(n)
        for i in range(10, n):  # predict each row before learning it
            errors[i] = model.predict(X[i : i + 1])[0] - y[i]
            model.partial_fit(X[i : i + 1], y[i : i + 1])
        # After the jump, once a forgetting learner has had 100 rows to settle.
        return float(np.mean(np.square(errors[n // 2 + 100 :])))

    remembering, forgetting = prequential_mse(1.0), prequential_mse(0.95)
    assert forgetting < 0.02 * remembering
    assert forgetting < 4 * 0.05**2  # within a small factor of the noise variance


def test_rls_covariance_stays_exactly_symmetric_and_positive_definite():
    rng = np.random.default_rng(3)
    C = rng.normal(size=(20_000, 8)) * np.logspace(-2, 2, 8)  # badly scaled inputs
    Y = C @ rng.normal(size=(8, 2))
    state = RLSState.prior(8, 2, delta=1e6)
    for c, yy in zip(C, Y, strict=True):
        state.update(c, yy, 0.999)
    P = state.full_cov()
    np.testing.assert_array_equal(P, P.T)
    assert np.all(np.linalg.eigvalsh(P) > 0)
    ref = RLSState.from_batch(C, Y, delta=1e6, forgetting=0.999)
    np.testing.assert_allclose(state.coef, ref.coef, rtol=1e-6, atol=1e-9)


def test_unified_view_of_linear_models_predicts_the_same():
    X, Y = _data(n=100)
    for model in (
        LeastSquares().fit(X, Y),
        Ridge(alpha=3.0).fit(X, Y),
        RecursiveLeastSquares().partial_fit(X, Y),
    ):
        u = model.unified_model()
        assert u.kind == "local-linear" and u.n_units == 1
        np.testing.assert_allclose(u.predict(X), model.predict(X), rtol=1e-10, atol=1e-10)
    one = LeastSquares().fit(X, Y[:, 1])
    np.testing.assert_allclose(one.unified_model().predict(X)[:, 0], one.predict(X), rtol=1e-10)


@pytest.mark.parametrize(
    ("cls", "bad"),
    [
        (Ridge, {"alpha": 0.0}),
        (Ridge, {"alpha": np.nan}),
        (Ridge, {"fit_intercept": "yes"}),
        (LeastSquares, {"fit_intercept": 1}),
        (RecursiveLeastSquares, {"forgetting": 0.0}),
        (RecursiveLeastSquares, {"forgetting": 1.01}),
        (RecursiveLeastSquares, {"delta": -1.0}),
        (RecursiveLeastSquares, {"delta": np.inf}),
    ],
)
def test_bad_hyperparameters_are_config_errors(cls, bad):
    X, Y = _data(n=20)
    with pytest.raises(ConfigError):
        cls(**bad).fit(X, Y)
    if cls is RecursiveLeastSquares:
        with pytest.raises(ConfigError):
            cls(**bad).partial_fit(X, Y)


@pytest.mark.parametrize("cls", [LeastSquares, Ridge, RecursiveLeastSquares])
def test_nan_is_a_value_error(cls):
    X, Y = _data(n=20)
    X[3, 1] = np.nan
    with pytest.raises(ValueError):
        cls().fit(X, Y)
    good = cls().fit(np.nan_to_num(X), Y)
    with pytest.raises(ValueError):
        good.predict(X)


def test_rls_partial_fit_rejects_a_different_shape():
    X, Y = _data(n=20)
    rls = RecursiveLeastSquares().partial_fit(X, Y)
    with pytest.raises(ModelError):
        rls.partial_fit(X, Y[:, :2])
    with pytest.raises(ValueError):
        rls.partial_fit(X[:, :3], Y)


# LeastSquares() and RecursiveLeastSquares() are checked as the registry's "ls" and "rls"
# (tests/learners/test_registry.py).
@parametrize_with_checks(
    [
        Ridge(),
        RecursiveLeastSquares(forgetting=0.99, fit_intercept=False),
    ]
)
def test_sklearn_contract(estimator, check):
    check(estimator)

"""Tests of robomodel.learners.lwpr: LWPR (locally weighted projection regression)."""

from __future__ import annotations

import numpy as np
import pytest
from sklearn.linear_model import Ridge
from sklearn.utils.estimator_checks import parametrize_with_checks

from robomodel.errors import ConfigError, DataError, ModelError
from robomodel.learners.lwpr import LWPR, ReceptiveField
from robomodel.learners.unified import UnifiedModel


def _sine_data(n: int, seed: int = 0, noise: float = 0.05, low: float = -3.0, high: float = 3.0):
    rng = np.random.default_rng(seed)
    X = rng.uniform(low, high, size=(n, 1))
    return X, np.sin(2.0 * X[:, 0]) + noise * rng.standard_normal(n)


def _activations(rfs: list[ReceptiveField], X: np.ndarray) -> np.ndarray:
    """(N, E) activations of RFs, from their public description (original units)."""
    C = np.array([r.centre for r in rfs])
    D = np.array([r.metric for r in rfs])
    diff = X[:, None, :] - C[None]
    return np.exp(-0.5 * np.einsum("nei,eij,nej->ne", diff, D, diff))


# ---------------------------------------------------------------------------------- reference
class _LoopLWPR:
    """The paper's (and reference library's) update, one RF at a time (one output, no pruning).

    An independent, plain transcription used to check the vectorised, padded implementation.
    """

    def __init__(self, d, init_D, init_alpha, diag, meta, lam, penalty, w_gen=0.1):
        self.d, self.diag, self.meta, self.w_gen, self.penalty = d, diag, meta, w_gen, penalty
        self.lam0, self.lam_final, self.tau = lam
        self.M0, self.alpha0 = np.sqrt(init_D) * np.eye(d), init_alpha * np.ones((d, d))
        self.mask = np.eye(d, dtype=bool) if diag else np.triu(np.ones((d, d), dtype=bool))
        self.rfs: list[dict] = []

    def new_rf(self, x, y, template=None):
        d = self.d
        t = template
        nreg = min(2, d) if t is None else t["nreg"]
        rf = dict(
            c=x.copy(), nreg=nreg, trust=False, sum_e2=0.0, SSp=0.0,
            M=(self.M0 if t is None else t["M"]).copy(),
            alpha=(self.alpha0 if t is None else t["alpha"]).copy(),
            beta0=y if t is None else t["beta0"], mean_x=np.zeros(d),
            U=np.zeros((d, d)), P=np.zeros((d, d)), SXY=np.zeros((d, d)), SSX=np.zeros((d, d)),
            **{k: np.zeros(d) for k in ("beta", "SSs2", "SSY", "H", "r", "sum_w", "sum_e_cv2",
                                        "n_data", "lam", "s")},
        )  # fmt: skip
        rf["b"], rf["h"] = np.log(rf["alpha"] + 1e-10), np.zeros((d, d))
        for j in range(nreg):
            rf["U"][j, j] = rf["P"][j, j] = 1.0
            rf["SSs2"][j] = rf["sum_w"][j] = rf["n_data"][j] = 1e-10
            rf["lam"][j] = self.lam0
        self.rfs.append(rf)

    def update(self, x, y):
        if not self.rfs:
            return self.new_rf(x, y)
        ws = [np.exp(-0.5 * np.sum((rf["M"] @ (x - rf["c"])) ** 2)) for rf in self.rfs]
        for rf, w in zip(self.rfs, ws, strict=True):
            if w > 1e-3:
                self.update_rf(rf, w, x, y)
        k = int(np.argmax(ws))
        if ws[k] <= self.w_gen:
            trusted = ws[k] > 0.1 * self.w_gen and self.rfs[k]["trust"]
            self.new_rf(x, y, self.rfs[k] if trusted else None)

    def update_rf(self, rf, w, x, y):
        d, R = self.d, rf["nreg"]
        lam = rf["lam"]
        swl = rf["sum_w"][0] * lam[0]
        rf["mean_x"] = (swl * rf["mean_x"] + w * x) / (swl + w)
        rf["beta0"] = (swl * rf["beta0"] + w * y) / (swl + w)
        xz, yz = x - rf["mean_x"], y - rf["beta0"]
        z, s = [xz], []
        for j in range(R):
            s.append(rf["U"][j] @ z[j])
            z.append(z[j] - rf["P"][j] * s[j])
        e_cv = yz - np.cumsum(rf["beta"][:R] * s)
        target = np.r_[yz, e_cv[:-1]]
        for j in range(R):
            rf["sum_w"][j] = rf["sum_w"][j] * lam[j] + w
            rf["SXY"][j] = rf["SXY"][j] * (0.9 + 0.1 * lam[j]) + w * target[j] * z[j]
            norm = np.linalg.norm(rf["SXY"][j])
            if norm > 1e-12:  # keeps u while the statistics are still ~0
                rf["U"][j] = rf["SXY"][j] / norm
            rf["SSs2"][j] = lam[j] * rf["SSs2"][j] + w * s[j] ** 2
            rf["SSY"][j] = lam[j] * rf["SSY"][j] + w * target[j] * s[j]
            rf["SSX"][j] = lam[j] * rf["SSX"][j] + w * s[j] * z[j]
            rf["beta"][j], rf["P"][j] = rf["SSY"][j] / rf["SSs2"][j], rf["SSX"][j] / rf["SSs2"][j]
        rf["SSp"] = lam[R - 1] * rf["SSp"] + np.sum(w**2 * np.square(s) / rf["SSs2"][:R])
        xu, s = xz.copy(), np.zeros(R)
        for j in range(R):
            s[j] = rf["U"][j] @ xu
            xu = xu - rf["P"][j] * s[j]
        rf["s"][:R] = s
        n_used = R if (rf["n_data"][R - 1] > 2 * d or R == 1) else R - 1
        e = yz - rf["beta"][:n_used] @ s[:n_used]
        ecv = e_cv[n_used - 1]
        if rf["n_data"][0] * (1 - lam[0]) > 0.1:
            rf["sum_e2"] = rf["sum_e2"] * lam[R - 1] + w * e * e
            rf["sum_e_cv2"][:R] = rf["sum_e_cv2"][:R] * lam[:R] + w * e_cv**2
            self.update_metric(rf, w, x, s, e, ecv, n_used)
        rf["trust"] |= rf["n_data"][0] > 2 * d
        mse = rf["sum_e_cv2"][:R] / rf["sum_w"][:R] + 1e-10
        if (
            1 < R < d
            and mse[R - 1] < 0.5 * mse[R - 2]
            and rf["n_data"][R - 1] > 0.99 * rf["n_data"][0]
            and rf["n_data"][R - 1] * (1 - lam[R - 1]) > 0.5
        ):
            rf["U"][R, R] = rf["P"][R, R] = 1.0
            rf["SSs2"][R], rf["sum_w"][R], rf["lam"][R], rf["SSp"] = 1e-10, 1e-10, self.lam0, 0.0
            rf["nreg"] = R = R + 1
        rf["n_data"][:R] = rf["n_data"][:R] * lam[:R] + 1
        lam[:R] = self.tau * lam[:R] + self.lam_final * (1 - self.tau)

    def update_metric(self, rf, w, x, s, e, ecv, n_used):
        d, R, M = self.d, rf["nreg"], rf["M"]
        lam = rf["lam"][:R]
        ok = rf["n_data"][:R] * (1 - lam[0]) > 0.1
        Ps = np.where(ok, s / rf["SSs2"][:R], 0.0)
        h = w * Ps @ s
        W, E = rf["sum_w"][0], rf["sum_e_cv2"][n_used - 1]
        trans = min(1.0, (rf["sum_e2"] / (E + 1e-10)) ** 4)
        H, r = rf["H"][:R], rf["r"][:R]
        dJ1 = (-E / W + ecv**2 - 2 * e * Ps @ H - 2 * (Ps * Ps) @ r) / W
        dx = x - rf["c"]
        D = M.T @ M
        g4 = 4 * self.penalty / d
        dq = 2 * np.outer(M @ dx, dx)  # d(dx' M'M dx)/dM
        dwdM = -0.5 * w * dq
        dJdM = (w / W) * g4 * (M @ D) + dJ1 * dwdM
        if self.meta:
            Pse = e * Ps
            ddJ1 = (
                2 * (e * e * h / w - ecv**2 / W) + E / W**2 + 4 * (Pse / W + Ps * (s @ Pse)) @ H
            ) / W
            ddw = 0.25 * w * dq**2 - w * dx[None, :] ** 2
            rowsq = np.sum(M * M, axis=1)
            ddJ2 = g4 * (np.diag(D)[None, :] + rowsq[:, None] + M * M)
            ddJ = (w / W) * ddJ2 + dJ1 * ddw + ddJ1 * dwdM**2
        max_m = np.abs(M[self.mask]).max()
        for i, j in zip(*np.nonzero(self.mask), strict=True):
            if self.meta:
                step = np.clip(250.0 * trans * dJdM[i, j] * rf["h"][i, j], -0.1, 0.1)
                rf["b"][i, j] = np.clip(rf["b"][i, j] - step, -10, 10)
                rf["alpha"][i, j] = np.exp(rf["b"][i, j])
                decay = max(0.0, 1 - rf["alpha"][i, j] * ddJ[i, j] * trans)
                rf["h"][i, j] = rf["h"][i, j] * decay - rf["alpha"][i, j] * trans * dJdM[i, j]
            delta = rf["alpha"][i, j] * trans * dJdM[i, j]
            if abs(delta) > 0.1 * max_m:
                rf["alpha"][i, j] *= 0.5
            else:
                M[i, j] -= delta
        if h < 1:
            sel = ok
            rf["H"][:R][sel] = (lam * H + w / (1 - h) * s * ecv * trans)[sel]
            rf["r"][:R][sel] = (lam * r + w * w * ecv**2 / (1 - h) * s**2 * trans)[sel]

    def predict(self, x):
        num = den = 0.0
        for rf in self.rfs:
            w = np.exp(-0.5 * np.sum((rf["M"] @ (x - rf["c"])) ** 2))
            if w > 1e-3 and rf["trust"]:
                R = rf["nreg"]
                R = R if (rf["n_data"][R - 1] > 2 * self.d or R == 1) else R - 1
                xu, yk = x - rf["mean_x"], rf["beta0"]
                for j in range(R):
                    sj = rf["U"][j] @ xu
                    yk, xu = yk + rf["beta"][j] * sj, xu - rf["P"][j] * sj
                num, den = num + w * yk, den + w
        return num / den if den > 0 else np.nan


@pytest.mark.parametrize(
    ("diag", "meta"), [(True, False), (False, False), (True, True), (False, True)]
)
def test_vectorised_update_equals_one_rf_at_a_time(diag: bool, meta: bool) -> None:
    rng = np.random.default_rng(1)
    d, n = 3, 400
    X = rng.uniform(-1, 1, size=(n, d)) * [1.0, 0.5, 0.25]  # anisotropic: 3 PLS directions
    y = X @ [1.0, 2.0, 4.0] + 0.3 * np.sin(3 * X[:, 0]) + 0.02 * rng.standard_normal(n)
    lam = dict(init_lambda=0.99, final_lambda=0.995, tau_lambda=0.99)  # short memory: more happens
    kw = dict(diag_only=diag, meta=meta, penalty=1e-4, **lam)
    model = LWPR(init_D=4.0, init_alpha=20.0, norm_in=1.0, norm_out=1.0, **kw).partial_fit(X, y)
    ref = _LoopLWPR(d, 4.0, 20.0, diag, meta, tuple(lam.values()), penalty=1e-4)
    for x, t in zip(X, y, strict=True):
        ref.update(x, t)
    rfs = model.receptive_fields_[0]
    assert len(rfs) == len(ref.rfs) >= 3
    assert max(r["nreg"] for r in ref.rfs) == 3  # projections were added on the way
    for ours, theirs in zip(rfs, ref.rfs, strict=True):
        np.testing.assert_allclose(ours.cholesky, theirs["M"], atol=1e-10)
        np.testing.assert_allclose(ours.coefficients, theirs["beta"][: ours.n_projections])
    Xt = rng.uniform(-1, 1, size=(50, d))
    expected = np.array([ref.predict(x) for x in Xt])
    hit = np.isfinite(expected)
    assert hit.mean() > 0.8
    np.testing.assert_allclose(model.predict(Xt)[hit], expected[hit], atol=1e-10)


@pytest.mark.parametrize(
    ("diag", "meta"), [(True, False), (False, False), (True, True), (False, True)]
)
def test_compiled_update_equals_numpy_update(diag: bool, meta: bool, monkeypatch) -> None:
    # The compiled update (the default) against the NumPy form, on a batch and then one
    # sample a call, with RFs created, pruned and grown past their storage, and projections
    # added past their slots. The diagonal metric's update adds in NumPy's order (equal to
    # the last bit on x86-64); the full one's matrix products round as BLAS does not.
    from robomodel.learners import lwpr

    rng = np.random.default_rng(15)
    d, n = 4, 600
    X = rng.uniform(-1, 1, size=(n, d)) * [1.0, 0.5, 0.25, 0.1]
    Y = np.c_[X @ [1.0, 2.0, 4.0, 8.0] + 0.3 * np.sin(3 * X[:, 0]), np.cos(2 * X[:, 1]) * X[:, 0]]
    Y += 0.02 * rng.standard_normal((n, 2))
    kw = dict(init_D=10.0, init_alpha=20.0, diag_only=diag, meta=meta, penalty=1e-4, w_gen=0.3)
    kw.update(w_prune=0.5, init_lambda=0.99, final_lambda=0.995, tau_lambda=0.99, norm_in=1.0)
    models = []
    for compiled in (True, False):
        monkeypatch.setattr(lwpr, "_COMPILED", compiled)
        model = LWPR(**kw).partial_fit(X[:300], Y[:300])
        for i in range(300, n):
            model.partial_fit(X[i : i + 1], Y[i : i + 1])
        models.append(model)
    ours, ref = models
    assert np.all(ref.n_pruned_ > 0) and ref._S.shape[1] > 8 and ref._layout.n_reg == d
    np.testing.assert_array_equal(ours.n_receptive_fields_, ref.n_receptive_fields_)
    np.testing.assert_array_equal(ours.n_pruned_, ref.n_pruned_)
    assert ours._S.shape == ref._S.shape and ours._layout.n_reg == ref._layout.n_reg
    for a, b in ((ours._S, ref._S), (ours._C, ref._C), (ours._M, ref._M)):
        np.testing.assert_allclose(a, b, rtol=1e-10, atol=1e-10)
    Xt = rng.uniform(-1, 1, size=(200, d)) * [1.0, 0.5, 0.25, 0.1]
    np.testing.assert_allclose(ours.predict(Xt), ref.predict(Xt), rtol=1e-10, atol=1e-12)


# ---------------------------------------------------------------------------------- learning
def test_learns_sine_within_bound_with_rfs_only_where_the_data_are() -> None:
    X, y = _sine_data(2000)
    keep = np.abs(X[:, 0]) > 1.0  # no data in (-1, 1)
    model = LWPR(init_D=20.0, norm_in=1.0).fit(X[keep], y[keep])
    xs = np.linspace(-2.9, 2.9, 300)[:, None]
    inside = np.abs(xs[:, 0]) > 1.1
    err = model.predict(xs[inside]) - np.sin(2 * xs[inside, 0])
    assert np.sqrt(np.mean(err**2)) < 0.05
    centres = np.array([r.centre[0] for r in model.receptive_fields_[0]])
    assert np.all(np.abs(centres) >= 1.0) and np.all(np.abs(centres) <= 3.0)
    assert np.any(centres < 0) and np.any(centres > 0)
    # Nothing is known in the middle of the gap, and the model says so.
    mean, std = model.predict(np.array([[0.0]]), return_std=True)
    assert np.isinf(std[0]) and mean[0] == pytest.approx(model.y_mean_[0])


def test_number_of_rfs_grows_with_narrower_init_D_and_stays_bounded() -> None:
    X, y = _sine_data(1200, seed=2)
    counts = []
    for init_D in (2.0, 20.0, 200.0):
        model = LWPR(init_D=init_D, norm_in=1.0).partial_fit(X[:600], y[:600])
        first = model.n_receptive_fields_[0]
        model.partial_fit(X[600:], y[600:])
        # Twice the data from the same interval adds at most a few RFs: the cover is complete,
        # and its size is that of [-3, 3] tiled with RFs of width about 1/sqrt(init_D).
        assert first <= model.n_receptive_fields_[0] <= first + 2
        assert first <= 6.0 * np.sqrt(init_D) * 2.5
        counts.append(first)
    assert counts[0] < counts[1] < counts[2]


def test_projection_is_added_and_projections_align_with_relevant_subspace() -> None:
    rng = np.random.default_rng(3)
    n = 5000
    X = rng.uniform(-1, 1, size=(n, 10))
    X[:, 1] *= 0.3  # anisotropic: one PLS direction is not enough
    y = X[:, 0] + 3 * X[:, 1] + 0.001 * rng.standard_normal(n)
    # One wide RF; lambda fixed at 0.995 so that its statistics settle within the test's data.
    model = LWPR(init_D=1e-3, norm_in=1.0, update_D=False, init_lambda=0.995, final_lambda=0.995)
    counts = []
    for chunk in np.array_split(np.arange(n), 5):
        model.partial_fit(X[chunk], y[chunk])
        counts.append(model.receptive_fields_[0][0].n_projections)
    (rf,) = model.receptive_fields_[0]
    assert counts[0] == 2 and counts[-1] > 2  # started with 2, added on the way
    in_span = np.linalg.norm(rf.projections[:, :2], axis=1)  # the rows are unit vectors
    assert np.all(in_span[:2] > 0.95)
    np.testing.assert_allclose(rf.slope[:2], [1.0, 3.0], rtol=0.05)
    assert np.linalg.norm(rf.slope[2:]) < 0.1 * np.linalg.norm(rf.slope[:2])
    Xt = rng.uniform(-0.9, 0.9, size=(500, 10)) * np.r_[1.0, 0.3, np.ones(8)]
    assert np.sqrt(np.mean((model.predict(Xt) - Xt[:, 0] - 3 * Xt[:, 1]) ** 2)) < 0.15


@pytest.mark.parametrize("meta", [False, True])
def test_metric_shrinks_rf_along_the_direction_of_high_curvature(meta: bool) -> None:
    rng = np.random.default_rng(4)
    n = 2000
    X = rng.uniform(-1, 1, size=(n, 2))
    y = np.sin(4 * X[:, 0]) + 0.5 * X[:, 1] + 0.02 * rng.standard_normal(n)  # curved along x0
    kw = dict(init_D=4.0, norm_in=1.0, w_gen=0.2, meta=meta, meta_rate=10.0)
    model = LWPR(**kw).fit(X, y)
    D = np.array([r.metric for r in model.receptive_fields_[0] if r.trustworthy])
    assert np.median(D[:, 0, 0]) > 1.5 * 4.0  # narrower along x0 than it started
    assert np.median(D[:, 0, 0]) > 1.5 * np.median(D[:, 1, 1])
    fixed = LWPR(**kw, update_D=False).fit(X, y)
    Xt = rng.uniform(-0.9, 0.9, size=(500, 2))
    truth = np.sin(4 * Xt[:, 0]) + 0.5 * Xt[:, 1]
    mse_adapted = np.mean((model.predict(Xt) - truth) ** 2)
    mse_fixed = np.mean((fixed.predict(Xt) - truth) ** 2)
    assert mse_adapted < 0.25 * mse_fixed
    if meta:
        alpha = np.array([np.diag(r.alpha) for r in model.receptive_fields_[0] if r.trustworthy])
        assert not np.allclose(alpha, 50.0)  # the learning rates were meta-learned


def test_full_metric_aligns_with_rotated_direction_of_curvature() -> None:
    rng = np.random.default_rng(5)
    n = 2000
    X = rng.uniform(-1, 1, size=(n, 2))
    v = np.array([1.0, 1.0]) / np.sqrt(2.0)
    y = np.sin(4 * X @ v) + 0.02 * rng.standard_normal(n)
    model = LWPR(init_D=4.0, norm_in=1.0, w_gen=0.2, diag_only=False).fit(X, y)
    aligned, ratio = [], []
    for r in model.receptive_fields_[0]:
        if r.trustworthy:
            np.testing.assert_array_equal(np.tril(r.cholesky, -1), 0.0)  # M stays triangular
            evals, evecs = np.linalg.eigh(r.metric)
            aligned.append(abs(evecs[:, -1] @ v))  # the direction in which the RF is narrowest
            ratio.append(evals[-1] / evals[0])
    assert np.median(aligned) > 0.9
    assert np.median(ratio) > 1.4


def test_forgetting_follows_the_new_function_after_a_change() -> None:
    rng = np.random.default_rng(6)
    old, new = np.sin, lambda x: 0.5 - np.sin(x)
    xs = np.linspace(-2.8, 2.8, 100)[:, None]
    X1, X2 = rng.uniform(-3, 3, size=(1000, 1)), rng.uniform(-3, 3, size=(1500, 1))
    errors = {}
    for name, lam in {"default": {}, "fast": dict(init_lambda=0.98, final_lambda=0.99)}.items():
        model = LWPR(init_D=4.0, norm_in=1.0, norm_out=1.0, **lam)
        model.partial_fit(X1, old(X1[:, 0]))
        model.partial_fit(X2, new(X2[:, 0]))
        pred = model.predict(xs)
        errors[name] = np.sqrt(np.mean((pred - new(xs[:, 0])) ** 2))
        assert errors[name] < 0.5 * np.sqrt(np.mean((pred - old(xs[:, 0])) ** 2))
    assert errors["fast"] < 0.1
    assert errors["fast"] < 0.5 * errors["default"]  # more forgetting, faster tracking


def test_confidence_bound_tracks_the_noise_and_grows_off_the_data() -> None:
    for noise in (0.1, 0.3):
        X, y = _sine_data(1500, seed=7, noise=noise, low=-2.0, high=2.0)
        model = LWPR(init_D=20.0, norm_in=1.0).fit(X, y)
        _, std = model.predict(np.linspace(-1.8, 1.8, 200)[:, None], return_std=True)
        assert 0.8 * noise < np.median(std) < 2.0 * noise
        _, edge = model.predict(np.array([[1.9], [2.3], [2.6], [6.0]]), return_std=True)
        assert edge[0] < edge[1] < edge[2] and np.isinf(edge[3])


@pytest.fixture(scope="module")
def inverse_dynamics() -> dict[str, np.ndarray]:
    """Panda motor babbling (2 x 10 s at 100 Hz): X = [q, dq, ddq] (21-D), Y = tau (7-D).

    Every fifth 1-s segment is held out. (A whole held-out babbling trajectory visits other
    configurations: there every learner without the physics extrapolates, nearest neighbours
    included, so it would not compare the two learners.)
    """
    from robomodel import collect

    trajs = collect.babbling("panda", n_trajectories=2, rate_hz=100, duration=10.0, seed=0)
    X = np.vstack([np.hstack([t.q, t.dq, t.ddq]) for t in trajs])
    Y = np.vstack([t.tau for t in trajs])
    held = (np.arange(len(X)) // 100) % 5 == 4
    return {"Xtr": X[~held], "Ytr": Y[~held], "Xte": X[held], "Yte": Y[held]}


def test_online_inverse_dynamics_beats_recursive_least_squares(inverse_dynamics) -> None:
    d = inverse_dynamics
    assert d["Xtr"].shape[1] == 21 and d["Ytr"].shape[1] == 7

    def nmse(pred: np.ndarray) -> float:
        return float(np.mean(np.mean((pred - d["Yte"]) ** 2, axis=0) / np.var(d["Yte"], axis=0)))

    # One online pass in time order, the way a robot sees its data.
    lwpr = LWPR(init_D=0.5).partial_fit(d["Xtr"], d["Ytr"])
    # Ridge with a vanishing penalty = RLS without forgetting after the same samples.
    rls = Ridge(alpha=1e-8).fit(d["Xtr"], d["Ytr"])
    nmse_lwpr, nmse_rls = nmse(lwpr.predict(d["Xte"])), nmse(rls.predict(d["Xte"]))
    assert nmse_lwpr < 0.5
    assert nmse_lwpr < 0.5 * nmse_rls
    assert lwpr.n_samples_seen_ == len(d["Xtr"])
    assert np.all(lwpr.n_receptive_fields_ > 10)


# ---------------------------------------------------------------------------------- structure
@pytest.mark.parametrize("diag", [True, False])
def test_unified_model_reproduces_predict(diag: bool) -> None:
    rng = np.random.default_rng(8)
    X = rng.uniform(-1, 1, size=(1000, 3))
    y = np.sin(2 * X[:, 0]) + X[:, 1] * X[:, 2]
    # All projections allowed (max_projections = d) and no cutoff: every RF takes part.
    model = LWPR(init_D=2.0, max_projections=3, w_cutoff=0.0, diag_only=diag)
    model.fit(X * [1.0, 2.0, 0.5], y)  # non-unit scales exercise the normalisation
    um = model.unified_model()
    assert isinstance(um, UnifiedModel) and um.kind == "local-linear"
    assert um.slopes.shape == (um.n_units, 3, 1) and um.n_units > 3
    Xt = rng.uniform(-0.9, 0.9, size=(200, 3)) * [1.0, 2.0, 0.5]
    np.testing.assert_allclose(um.predict(Xt)[:, 0], model.predict(Xt), rtol=1e-8, atol=1e-10)
    # The metrics, in the original input space, give the RFs' activations.
    rfs = [r for r in model.receptive_fields_[0] if r.trustworthy]
    np.testing.assert_allclose(um.activations(Xt), _activations(rfs, Xt), rtol=1e-10)


@pytest.mark.parametrize("diag", [True, False])
def test_single_queries_predict_as_batches(diag: bool) -> None:
    # Few queries after an update go RF by RF; batches through the composed linear maps.
    rng = np.random.default_rng(13)
    X = rng.uniform(-1, 1, size=(800, 3))
    Y = np.c_[np.sin(2 * X[:, 0]) * X[:, 2], X[:, 1] ** 2]
    model = LWPR(init_D=3.0, diag_only=diag).fit(X, Y)
    Xt = np.vstack([rng.uniform(-1, 1, size=(12, 3)), [[9.0, 9.0, 9.0]]])
    single = [model.predict(Xt[i : i + 1], return_std=True) for i in range(len(Xt))]
    mean, std = model.predict(Xt, return_std=True)
    np.testing.assert_allclose(np.vstack([p[0] for p in single]), mean, rtol=1e-10, atol=1e-12)
    np.testing.assert_allclose(np.vstack([p[1] for p in single]), std, rtol=1e-6)
    assert np.all(np.isinf(std[-1])) and np.all(np.isfinite(std[:-1]))


def test_multi_output_is_one_lwpr_per_output() -> None:
    rng = np.random.default_rng(9)
    X = rng.uniform(-1, 1, size=(600, 2))
    Y = np.c_[np.sin(3 * X[:, 0]), X[:, 0] * X[:, 1] * 5.0]
    kw = dict(init_D=10.0, random_state=3)
    both = LWPR(**kw).fit(X, Y)
    Xt = rng.uniform(-1, 1, size=(100, 2))
    for j in range(2):
        alone = LWPR(**kw).fit(X, Y[:, j])
        np.testing.assert_allclose(both.predict(Xt)[:, j], alone.predict(Xt), rtol=1e-12)
        assert both.n_receptive_fields_[j] == alone.n_receptive_fields_[0]
    with pytest.raises(ModelError, match="output=k"):
        both.unified_model()
    assert both.unified_model(output=1).n_units <= both.n_receptive_fields_[1]


def test_partial_fit_in_chunks_equals_one_call_and_fit_is_seeded() -> None:
    X, y = _sine_data(400, seed=10)
    one = LWPR(init_D=10.0, norm_in=1.0, norm_out=1.0).partial_fit(X, y)
    chunked = LWPR(init_D=10.0, norm_in=1.0, norm_out=1.0)
    for a in range(0, 400, 37):
        chunked.partial_fit(X[a : a + 37], y[a : a + 37])
    xs = np.linspace(-3, 3, 50)[:, None]
    np.testing.assert_array_equal(one.predict(xs), chunked.predict(xs))
    assert chunked.n_samples_seen_ == 400
    a = LWPR(init_D=10.0, random_state=5).fit(X, y).predict(xs)
    b = LWPR(init_D=10.0, random_state=5).fit(X, y).predict(xs)
    c = LWPR(init_D=10.0, random_state=6).fit(X, y).predict(xs)
    np.testing.assert_array_equal(a, b)
    assert not np.array_equal(a, c)


def test_meta_learning_can_be_switched_on_while_learning() -> None:
    rng = np.random.default_rng(14)
    X = rng.uniform(-1, 1, size=(800, 2))
    y = np.sin(4 * X[:, 0]) + 0.5 * X[:, 1]
    model = LWPR(init_D=4.0, norm_in=1.0, meta_rate=10.0).partial_fit(X[:400], y[:400])
    before = [np.diag(r.alpha).copy() for r in model.receptive_fields_[0]]
    model.set_params(meta=True).partial_fit(X[400:], y[400:])
    after = [np.diag(r.alpha) for r in model.receptive_fields_[0][: len(before)]]
    assert any(not np.allclose(a, b) for a, b in zip(after, before, strict=True))
    assert model.n_samples_seen_ == 800 and np.all(np.isfinite(model.predict(X)))


def test_pruning_removes_the_overlapping_rf_with_the_larger_error() -> None:
    rng = np.random.default_rng(11)
    X = rng.uniform(-3, 3, size=(1500, 1))
    noise = np.where(X[:, 0] > 0, 0.3, 0.02)  # noisier on the right: larger errors there
    y = np.sin(2 * X[:, 0]) + noise * rng.standard_normal(1500)
    model = LWPR(init_D=8.0, norm_in=1.0, w_gen=0.5).fit(X, y)
    rfs = model.receptive_fields_[0]
    C = np.array([r.centre for r in rfs])
    W = _activations(rfs, C)  # W[a, b]: activation of RF b at the centre of RF a
    np.fill_diagonal(W, 0.0)
    mse = np.array([r.mse for r in rfs])
    # Of the mature, strongly overlapping pairs, the one whose errors differ most.
    pairs = [(a, int(np.argmax(W[a]))) for a in range(len(rfs)) if rfs[a].n_data[0] > 150]
    pairs = [(a, b) for a, b in pairs if W[a, b] > 0.1 and rfs[b].n_data[0] > 150]
    a, b = max(pairs, key=lambda p: max(mse[list(p)]) / min(mse[list(p)]))
    assert max(mse[a], mse[b]) > 1.5 * min(mse[a], mse[b])
    worse, better = (a, b) if mse[a] > mse[b] else (b, a)
    model.set_params(w_prune=0.95 * W[a, b])  # only this pair overlaps enough at C[a]
    model.partial_fit(C[a : a + 1], np.sin(2 * C[a]))
    assert model.n_pruned_[0] == 1
    assert model.n_receptive_fields_[0] == len(rfs) - 1
    left = np.array([r.centre[0] for r in model.receptive_fields_[0]])
    assert not np.any(np.isclose(left, C[worse, 0]))
    assert np.any(np.isclose(left, C[better, 0]))


# ---------------------------------------------------------------------------------- errors
@pytest.mark.parametrize(
    "params",
    [
        {"init_D": -1.0},
        {"init_D": [1.0, 2.0, 3.0]},
        {"init_D": [[1.0, 2.0], [2.0, 1.0]]},  # not positive definite
        {"init_D": [[2.0, 0.5], [0.5, 2.0]]},  # not diagonal, with diag_only=True
        {"init_D": "wide"},
        {"init_alpha": 0.0},
        {"w_gen": 0.0},
        {"w_gen": 1.0},
        {"w_prune": 1.5},
        {"w_cutoff": -0.1},
        {"init_lambda": 1.2},
        {"final_lambda": 0.0},
        {"tau_lambda": -0.5},
        {"add_threshold": 0.0},
        {"max_projections": 0},
        {"max_projections": 3},
        {"penalty": -1e-6},
        {"meta": 1},
        {"meta_rate": -1.0},
        {"diag_only": "yes"},
        {"norm_in": [1.0, -1.0]},
        {"norm_in": "std"},
        {"norm_out": 0.0},
        {"init_S2": 0.0},
        {"n_passes": 0},
        {"random_state": -1},
    ],
)
def test_bad_hyperparameters_raise_config_error(params: dict) -> None:
    X = np.random.default_rng(0).normal(size=(20, 2))
    model = LWPR(**params)
    with pytest.raises(ConfigError):
        model.fit(X, X[:, 0])
    assert not hasattr(model, "n_samples_seen_")  # nothing was learned
    with pytest.raises(ConfigError):
        LWPR(**params).partial_fit(X, X[:, 0])


def test_full_init_D_is_accepted_when_not_diagonal_only() -> None:
    X, y = np.random.default_rng(1).normal(size=(50, 2)), np.zeros(50)
    D = np.array([[2.0, 0.5], [0.5, 2.0]])
    model = LWPR(init_D=D, diag_only=False, norm_in=1.0).fit(X, y)
    np.testing.assert_allclose(model.receptive_fields_[0][0].metric, D)


def test_bad_data_raises_and_changes_nothing() -> None:
    rng = np.random.default_rng(2)
    X, y = rng.normal(size=(30, 2)), rng.normal(size=30)
    bad = X.copy()
    bad[3, 1] = np.nan
    with pytest.raises(ValueError):
        LWPR().fit(bad, y)
    model = LWPR(init_D=1.0).fit(X, y)
    before = model.predict(X)
    with pytest.raises(ValueError):
        model.partial_fit(bad, y)
    with pytest.raises(ValueError):
        model.predict(bad)
    with pytest.raises(ValueError):
        model.partial_fit(X[:, :1], y)
    with pytest.raises(DataError, match="outputs"):
        model.partial_fit(X, np.c_[y, y])
    with pytest.raises(ConfigError, match="diag_only"):
        model.set_params(diag_only=False).partial_fit(X, y)
    np.testing.assert_array_equal(model.set_params(diag_only=True).predict(X), before)
    assert model.n_samples_seen_ == 30


def test_hyperparameters_changed_between_online_updates_are_validated_again() -> None:
    rng = np.random.default_rng(3)
    X, y = rng.normal(size=(40, 2)), rng.normal(size=40)
    init_D = np.array([2.0, 3.0])
    model = LWPR(init_D=init_D).partial_fit(X[:20], y[:20])
    model.partial_fit(X[20:21], y[20:21])  # the fast path for one float64 row
    init_D[0] = -1.0  # changed in place
    with pytest.raises(ConfigError, match="init_D"):
        model.partial_fit(X[21:22], y[21:22])
    init_D[0] = 2.0
    with pytest.raises(ConfigError, match="w_gen"):
        model.set_params(w_gen=2.0).partial_fit(X[21:22], y[21:22])
    model.set_params(w_gen=0.1).partial_fit(X[21:], y[21:])
    assert model.n_samples_seen_ == 40


@parametrize_with_checks([LWPR(init_D=0.05, n_passes=2, diag_only=False, meta=True)])
def test_sklearn_estimator_checks(estimator, check) -> None:
    check(estimator)


def test_a_model_updated_twice_saves_and_reloads_to_the_same_predictions(tmp_path):
    import robomodel

    rng = np.random.default_rng(0)
    X = rng.normal(size=(200, 3))
    Y = np.sin(X).sum(axis=1, keepdims=True)
    model = LWPR().partial_fit(X[:100], Y[:100]).partial_fit(X[100:], Y[100:])
    model.save(tmp_path / "lwpr.npz")  # the cached hyperparameter check is not saved
    loaded = robomodel.load(tmp_path / "lwpr.npz")
    assert np.array_equal(loaded.predict(X), model.predict(X))

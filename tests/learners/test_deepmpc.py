"""Tests of robomodel.learners.neural.deepmpc on a small synthetic system with hidden state.

The system: a point mass in the plane pushed by smooth random forces, with a damping and a
stiffness drawn per sequence and never observed (the stand-in for a material's properties).
"""

from __future__ import annotations

from collections.abc import Iterator

import numpy as np
import pytest
import torch

from robomodel import load
from robomodel.errors import ConfigError, DataError, ModelError
from robomodel.learners.neural.deepmpc import DeepMPC, deepmpc_variant

P, H = 70, 50
SMALL = {
    "n_output_hidden": 32,
    "n_latent": 16,
    "n_latent_hidden": 16,
    "pretrain_iter": 40,
    "one_block_iter": 100,
    "recurrent_iter": 100,
    "max_windows": 1500,
}


def _system(n_seq: int, seed: int, T: int = 260) -> tuple[list[np.ndarray], list[np.ndarray]]:
    rng = np.random.default_rng(seed)
    dt, sub = 0.01, 10
    t = np.arange(T) * dt
    X, U = [], []
    for _ in range(n_seq):
        c, k = rng.uniform(5.0, 40.0), rng.uniform(0.0, 100.0)  # hidden, per sequence
        u = np.zeros((T, 2))
        for a in range(2):
            for f in rng.uniform(0.2, 3.0, 3):
                u[:, a] += rng.uniform(1.0, 4.0) * np.sin(2 * np.pi * f * t + rng.uniform(0, 7))
        x, p, v = np.zeros((T, 2)), rng.normal(0.0, 0.02, 2), np.zeros(2)
        for i in range(T):
            for _ in range(sub):  # u[i] moves the mass from x[i-1] to x[i]
                v = v + (u[i] - c * v - k * p) * dt / sub
                p = p + v * dt / sub
            x[i] = p
        X.append(x)
        U.append(u)
    return X, U


def _windows(X: list[np.ndarray], U: list[np.ndarray], stride: int = 30) -> tuple[np.ndarray, ...]:
    out: list[list[np.ndarray]] = [[], [], [], []]
    for x, u in zip(X, U, strict=True):
        for s in range(0, len(x) - P - H + 1, stride):
            for i, a in enumerate((x[s : s + P], u[s : s + P], u[s + P : s + P + H])):
                out[i].append(a)
            out[3].append(x[s + P : s + P + H])
    return tuple(np.stack(a) for a in out)


def _error_mm(pred: np.ndarray, truth: np.ndarray) -> np.ndarray:
    """Mean L2 error (mm) at each future step."""
    return 1000.0 * np.linalg.norm(pred - truth, axis=2).mean(axis=0)


@pytest.fixture(scope="module")
def data() -> Iterator[dict[str, object]]:
    threads = torch.get_num_threads()
    torch.set_num_threads(1)  # restored after the module: later tests in the worker see theirs
    X, U = _system(50, seed=0)
    test = _windows(*_system(20, seed=1))
    yield {"X": X, "U": U, "test": test}
    torch.set_num_threads(threads)


@pytest.fixture(scope="module")
def models(data: dict[str, object]) -> dict[str, DeepMPC]:
    X, U = data["X"], data["U"]
    return {
        "two_phases": DeepMPC(recurrent=False, **SMALL).fit(X, U),
        "three_phases": DeepMPC(**SMALL).fit(X, U),
    }


def test_output_shapes_for_any_past_and_horizon(models: dict[str, DeepMPC], data) -> None:
    px, pu, fu, _ = data["test"]
    m = models["three_phases"]
    assert m.predict(px, pu, fu).shape == fu.shape
    # P not a multiple of B (the first samples are dropped), H not one either (padded).
    out = m.predict(px[:3, :67], pu[:3, :67], fu[:3, :43])
    assert out.shape == (3, 43, 2) and out.dtype == np.float64
    # the first 43 steps do not depend on how the horizon is padded
    np.testing.assert_allclose(out[:, :40], m.predict(px[:3, :67], pu[:3, :67], fu[:3])[:, :40])


def test_one_block_training_beats_persistence(models: dict[str, DeepMPC], data) -> None:
    px, pu, fu, fx = data["test"]
    ours = _error_mm(models["two_phases"].predict(px, pu, fu), fx)
    hold = _error_mm(np.repeat(px[:, -1:], H, axis=1), fx)
    assert ours[9] < 0.3 * hold[9]
    assert ours[-1] < 0.6 * hold[-1]


def test_recurrent_training_beats_one_block_training_at_the_horizon(models, data) -> None:
    px, pu, fu, fx = data["test"]
    two = _error_mm(models["two_phases"].predict(px, pu, fu), fx)
    three = _error_mm(models["three_phases"].predict(px, pu, fu), fx)
    assert three[-1] < 0.95 * two[-1]
    assert np.abs(models["three_phases"].params_["W_ll"].numpy()).max() > 0
    assert np.abs(models["two_phases"].params_["W_ll"].numpy()).max() == 0


def test_every_phase_lowers_its_loss(models: dict[str, DeepMPC], data) -> None:
    curves = models["three_phases"].loss_curves_
    assert set(curves) == {"autoencoder", "one_block", "recurrent"}
    for c in curves.values():
        assert np.isfinite(c).all() and c[-1] < 0.7 * c[0]
    # phase 3 starts from the pre-trained weights, far below a random start
    cold = DeepMPC(pretrain=False, **{**SMALL, "recurrent_iter": 1}).fit(data["X"], data["U"])
    assert set(cold.loss_curves_) == {"recurrent"}
    assert curves["recurrent"][0] < 0.5 * cold.loss_curves_["recurrent"][0]


def test_save_load_round_trip_gives_identical_predictions(models, data, tmp_path) -> None:
    px, pu, fu, _ = data["test"]
    m = models["three_phases"]
    m.save(tmp_path / "deepmpc.npz")
    back = load(tmp_path / "deepmpc.npz")
    assert isinstance(back, DeepMPC)
    np.testing.assert_array_equal(back.predict(px, pu, fu), m.predict(px, pu, fu))
    assert back.get_params() == m.get_params()


def test_seeded_fits_reproduce(data) -> None:
    X, U = data["X"][:10], data["U"][:10]
    px, pu, fu, _ = data["test"]
    tiny = {**SMALL, "pretrain_iter": 5, "one_block_iter": 5, "recurrent_iter": 5}
    a = DeepMPC(random_state=3, **tiny).fit(X, U).predict(px[:5], pu[:5], fu[:5])
    b = DeepMPC(random_state=3, **tiny).fit(X, U).predict(px[:5], pu[:5], fu[:5])
    c = DeepMPC(random_state=4, **tiny).fit(X, U).predict(px[:5], pu[:5], fu[:5])
    np.testing.assert_array_equal(a, b)
    assert np.abs(a - c).max() > 1e-6


def test_warm_start_continues_phase_three_from_the_fitted_weights(data) -> None:
    X, U = data["X"][:10], data["U"][:10]
    tiny = {**SMALL, "pretrain_iter": 20, "one_block_iter": 20, "recurrent_iter": 20}
    m = DeepMPC(random_state=3, **tiny).fit(X, U)
    before = m.loss_curves_["recurrent"].copy()
    scales = (m.x_scale_.copy(), m.u_mean_.copy(), m.a_scale_.copy())
    m.set_params(warm_start=True).fit(X, U)
    after = m.loss_curves_["recurrent"]
    assert len(after) > len(before)
    np.testing.assert_array_equal(after[: len(before)], before)
    # The continuation starts where the first fit stopped and goes lower.
    assert np.isclose(after[len(before)], before[-1], rtol=1e-5)
    assert after[-1] < before[-1]
    for a, b in zip(scales, (m.x_scale_, m.u_mean_, m.a_scale_), strict=True):
        np.testing.assert_array_equal(a, b)
    assert set(m.loss_curves_) == {"autoencoder", "one_block", "recurrent"}
    # Unfitted, a warm start is an ordinary fit; without phase 3 there is nothing to continue.
    cold = DeepMPC(random_state=3, **tiny).fit(X, U)
    fresh = DeepMPC(random_state=3, warm_start=True, **tiny).fit(X, U)
    np.testing.assert_array_equal(cold.loss_curves_["recurrent"], fresh.loss_curves_["recurrent"])
    two = DeepMPC(recurrent=False, warm_start=True, **tiny).fit(X, U)
    with pytest.raises(ConfigError, match="warm_start"):
        two.fit(X, U)


def test_progress_reports_every_phase_and_changes_nothing(data) -> None:
    X, U = data["X"][:10], data["U"][:10]
    px, pu, fu, _ = data["test"]
    tiny = {**SMALL, "pretrain_iter": 30, "one_block_iter": 30, "recurrent_iter": 30}
    heard: list[str] = []
    a = DeepMPC(random_state=3, **tiny).fit(X, U, progress=heard.append)
    b = DeepMPC(random_state=3, **tiny).fit(X, U)
    for phase in ("phase 1 of 3", "phase 2 of 3", "phase 3 of 3"):
        assert any(msg.startswith(phase) and "loss" in msg for msg in heard), phase
    np.testing.assert_array_equal(
        a.predict(px[:5], pu[:5], fu[:5]), b.predict(px[:5], pu[:5], fu[:5])
    )


def test_variants_by_name() -> None:
    assert deepmpc_variant("deepmpc").get_params() == DeepMPC().get_params()
    assert deepmpc_variant("deepmpc-no-recurrence").recurrent is False
    assert deepmpc_variant("deepmpc-random-init", n_latent=8).pretrain is False
    with pytest.raises(ConfigError, match="unknown DeepMPC variant"):
        deepmpc_variant("deepmpc-lstm")


def test_bad_input_raises_named_errors(models, data) -> None:
    X, U = data["X"], data["U"]
    px, pu, fu, _ = data["test"]
    with pytest.raises(ModelError, match="not fitted"):
        DeepMPC().predict(px, pu, fu)
    with pytest.raises(ConfigError, match="block_size"):
        DeepMPC(block_size=0).fit(X, U)
    with pytest.raises(ConfigError, match="nothing to train"):
        DeepMPC(pretrain=False, recurrent=False).fit(X, U)
    with pytest.raises(DataError, match="shape"):
        DeepMPC().fit([x[:, :1] for x in X], U)
    bad = [x.copy() for x in X]
    bad[2][5, 1] = np.nan
    with pytest.raises(DataError, match="non-finite") as err:
        DeepMPC(**SMALL).fit(bad, U)
    assert err.value.row == 5 and "cut 2" in str(err.value)
    with pytest.raises(DataError, match="long enough"):
        DeepMPC(**SMALL).fit([x[:100] for x in X], [u[:100] for u in U])
    m = models["two_phases"]
    with pytest.raises(DataError, match="two blocks"):
        m.predict(px[:, :15], pu[:, :15], fu)
    with pytest.raises(DataError, match="future_u"):
        m.predict(px, pu, fu[:-1])
    with pytest.raises(DataError, match="shape"):
        m.predict(px, pu[:, :-1], fu)
    nan = fu.copy()
    nan[0, 0, 0] = np.inf
    with pytest.raises(DataError, match="non-finite"):
        m.predict(px, pu, nan)


def test_cutting_bench_registry_builds_the_three_variants() -> None:
    from robomodel.bench.studies.cutting_prediction import DEFAULT_MODELS, MODELS

    for name in ("deepmpc", "deepmpc-no-recurrence", "deepmpc-random-init"):
        model = MODELS[name](7)
        assert isinstance(model, DeepMPC) and model.random_state == 7
        ref = deepmpc_variant(name, random_state=7)
        assert model.get_params() == ref.get_params()
        assert name in DEFAULT_MODELS

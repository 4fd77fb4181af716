"""Saved models: bit-identical after reload, no pickle, tampering and versions refused."""

from __future__ import annotations

import json
import zipfile

import numpy as np
import pytest

import robomodel
from robomodel import datasets
from robomodel.errors import ModelError
from robomodel.learners import PCESN, BayesianLinearRegression
from robomodel.models import ForwardDynamics, Persistence
from robomodel.saving import read_header, save


@pytest.fixture(scope="module")
def kuka():
    return datasets.load("kuka")


@pytest.fixture(scope="module")
def fitted(kuka):
    return ForwardDynamics(PCESN(n_reservoir=60, random_state=0)).fit(kuka.subset([1, 2]))


def test_pcesn_model_reloads_and_predicts_bit_identically(tmp_path, fitted, kuka):
    fitted.save(tmp_path / "m.npz", meta={"data": datasets.checksum("kuka")})
    back = robomodel.load(tmp_path / "m.npz")
    assert type(back) is ForwardDynamics and type(back.learner_) is PCESN
    np.testing.assert_array_equal(back.predict(kuka[0]), fitted.predict(kuka[0]))
    np.testing.assert_array_equal(back.rollout(kuka[0]), fitted.rollout(kuka[0]))
    header = read_header(tmp_path / "m.npz")
    assert header["meta"]["data"] == datasets.checksum("kuka")
    assert header["class"] == "robomodel.models.forward_dynamics:ForwardDynamics"
    # Online learning goes on exactly where it stopped.
    x, y = kuka[3].transitions()
    a, b = fitted.learner_, back.learner_
    for learner in (a, b):
        learner.partial_fit(x[:50], (y - x[:, :14])[:50])
    np.testing.assert_array_equal(a.predict(x[:20]), b.predict(x[:20]))


@pytest.mark.parametrize(
    "model",
    [
        BayesianLinearRegression(prior_scale=2.0),
        PCESN(n_reservoir=30, random_state=1),
        Persistence(),
    ],
    ids=lambda m: type(m).__name__,
)
def test_learners_and_models_round_trip(tmp_path, model, kuka):
    if isinstance(model, Persistence):
        model.fit([kuka[1]])
        X = kuka[0]
    else:
        x, y = kuka[1].transitions()
        model.fit(x, y)
        X = kuka[0].transitions()[0]
    save(model, tmp_path / "m.npz")
    back = robomodel.load(tmp_path / "m.npz")
    np.testing.assert_array_equal(back.predict(X), model.predict(X))


def test_the_file_holds_no_pickle(tmp_path, fitted):
    fitted.save(tmp_path / "m.npz")
    with np.load(tmp_path / "m.npz", allow_pickle=False) as archive:
        assert all(archive[name].dtype != object for name in archive.files)


def _rewrite(src, dst, change):
    with zipfile.ZipFile(src) as zin, zipfile.ZipFile(dst, "w") as zout:
        for item in zin.infolist():
            zout.writestr(item, change(item.filename, zin.read(item.filename)))


def test_a_tampered_array_is_refused(tmp_path, fitted):
    fitted.save(tmp_path / "m.npz")

    def flip(name, data):
        if name == "a0.npy":
            data = data[:-1] + bytes([data[-1] ^ 1])
        return data

    _rewrite(tmp_path / "m.npz", tmp_path / "t.npz", flip)
    with pytest.raises(ModelError, match="modified"):
        robomodel.load(tmp_path / "t.npz")


def test_a_header_naming_foreign_code_cannot_run_it(tmp_path, fitted):
    from robomodel.saving import _digest

    fitted.save(tmp_path / "m.npz")
    with np.load(tmp_path / "m.npz", allow_pickle=False) as archive:
        arrays = {k: archive[k] for k in archive.files}
    header = json.loads(arrays.pop("__header__").tobytes())
    header["tree"]["__object__"] = "os:system"
    header.pop("sha256")
    header["sha256"] = _digest(header, arrays)  # a forger can recompute the hash ...
    blob = np.frombuffer(json.dumps(header).encode(), dtype=np.uint8)
    np.savez(tmp_path / "e.npz", __header__=blob, **arrays)
    with pytest.raises(ModelError, match="outside robomodel"):  # ... but cannot run code
        robomodel.load(tmp_path / "e.npz")


def test_truncated_empty_and_foreign_files_are_refused(tmp_path, fitted):
    fitted.save(tmp_path / "m.npz")
    data = (tmp_path / "m.npz").read_bytes()
    (tmp_path / "cut.npz").write_bytes(data[: len(data) // 2])
    (tmp_path / "empty.npz").write_bytes(b"")
    np.savez(tmp_path / "plain.npz", x=np.ones(3))
    for name in ("cut.npz", "empty.npz", "plain.npz", "missing.npz"):
        with pytest.raises(ModelError):
            robomodel.load(tmp_path / name)


def test_another_version_is_refused_unless_allowed(tmp_path, fitted, monkeypatch):
    fitted.save(tmp_path / "m.npz")
    monkeypatch.setattr(robomodel, "__version__", "99.0.0")
    with pytest.raises(ModelError, match="saved by robomodel 0"):
        robomodel.load(tmp_path / "m.npz")
    assert robomodel.load(tmp_path / "m.npz", allow_other_version=True) is not None


def test_objects_outside_robomodel_are_refused_at_save(tmp_path):
    from robomodel.learners.linear import NIGPosterior

    class Foreign:
        pass

    with pytest.raises(ModelError, match="cannot save"):
        save(Foreign(), tmp_path / "f.npz")
    assert not (tmp_path / "f.npz").exists()
    assert NIGPosterior  # robomodel's own helper classes are fine (see the round trips)


def _learners():
    from robomodel.learners import (
        GMR,
        ISSGPR,
        LWBR,
        LWPR,
        LWR,
        MLP,
        RBFN,
        XCSF,
        LeastSquares,
        RecursiveLeastSquares,
    )

    return [
        LeastSquares(),
        RecursiveLeastSquares(),
        LWBR(n_neighbors=30),
        LWR(n_fields=5, centres="kmeans"),
        LWR(n_fields=4, field_columns=[0]),  # infinite widths on the other columns
        XCSF(n_iterations=500, population_size=40),
        GMR(n_components=3),
        MLP(max_epochs=3),
        LWPR(init_D=1.0),
        RBFN(n_centres=20),
        ISSGPR(n_frequencies=30),
    ]


@pytest.mark.parametrize("learner", _learners(), ids=lambda m: type(m).__name__)
def test_every_family_learner_saves_and_predicts_bit_identically(tmp_path, learner):
    rng = np.random.default_rng(0)
    X = rng.normal(size=(200, 3))
    Y = np.column_stack([np.sin(X[:, 0]), X[:, 1] * X[:, 2]])
    learner.fit(X, Y)
    learner.save(tmp_path / "m.npz")
    back = robomodel.load(tmp_path / "m.npz")
    Xq = rng.normal(size=(50, 3))
    np.testing.assert_array_equal(back.predict(Xq), learner.predict(Xq))


def test_a_trained_ik_network_reloads_bit_identically(tmp_path):
    from robomodel import collect
    from robomodel.data.preprocess import split
    from robomodel.models.inverse_kinematics import InverseKinematics, TrainingConfig

    traj = collect.fk_samples("tiago-arm", 1000, seed=0)[0]
    data = split(np.asarray(traj.q), np.asarray(traj.pose), seed=0)
    model = InverseKinematics(config=TrainingConfig(lr_start=1e-2, max_epochs=2))
    model.fit(*data["train"], data["validation"])
    model.save(tmp_path / "ik.npz")
    back = robomodel.load(tmp_path / "ik.npz")
    pose = data["test"][1]
    np.testing.assert_array_equal(back.predict(pose), model.predict(pose))

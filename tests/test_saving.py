"""Saved models: bit-identical after reload, no pickle, tampering and versions refused."""

from __future__ import annotations

import json
import zipfile

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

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
    with pytest.raises(ModelError, match="corrupted"):
        robomodel.load(tmp_path / "t.npz")


def _forge(src, dst, change):
    """A forger's copy of ``src``: ``change(header)`` edited in, the hash recomputed."""
    from robomodel.saving import _digest

    with np.load(src, allow_pickle=False) as archive:
        arrays = {k: archive[k] for k in archive.files}
    header = json.loads(arrays.pop("__header__").tobytes())
    header.pop("sha256")
    signature = header.pop("hmac", None)  # kept: without the key it cannot be remade
    change(header)
    signature = header.pop("hmac", signature)  # unless the change forges one
    header["sha256"] = _digest(header, arrays)  # a forger can recompute the hash ...
    if signature is not None:
        header["hmac"] = signature
    blob = np.frombuffer(json.dumps(header).encode(), dtype=np.uint8)
    np.savez(dst, __header__=blob, **arrays)
    return dst


def _tree(root):
    return sorted((str(p.relative_to(root)), p.stat().st_size) for p in root.rglob("*"))


@pytest.fixture
def small(tmp_path):
    from robomodel.learners import LeastSquares

    X = np.arange(12.0).reshape(6, 2)
    path = tmp_path / "small.npz"
    LeastSquares().fit(X, X @ [1.0, 2.0]).save(path)
    return path


@pytest.mark.parametrize(
    "name",
    [
        "os:system",
        "builtins:eval",
        # The reported exploits: objects whose finalisers delete what their state names.
        "robomodel.saving:np.lib.npyio.DataSource",
        "robomodel.saving:tempfile._TemporaryFileCloser",
        "robomodel.saving:tempfile.TemporaryDirectory",
        "robomodel.learners.linear:_sk_linear.LinearRegression",
        "robomodel.models.forward_dynamics:ForwardDynamics.__init__",
        "robomodel.learners.linear:LeastSquares.__class__",
        "sklearn.pipeline:Pipeline.__init__",
        "sklearn.utils:_joblib.Parallel",
        "robomodel.saving:Saveable",
        "robomodel.learners.linear : LeastSquares",
    ],
)
def test_a_forged_class_name_is_refused_and_touches_nothing(tmp_path, small, name):
    victim = tmp_path / "victim"
    victim.mkdir()
    (victim / "precious.txt").write_text("keep me")

    def change(header):
        header["tree"] = {
            "__object__": name,
            "state": {
                "_destpath": str(victim),
                "name": str(victim / "precious.txt"),
                "file": None,
                "delete": True,
            },
        }

    forged = _forge(small, tmp_path / "forged.npz", change)
    before = _tree(tmp_path)
    with pytest.raises(ModelError, match="not one of robomodel's saveable classes"):
        robomodel.load(forged)
    import gc

    gc.collect()  # a finaliser, had an object been built, runs here
    assert _tree(tmp_path) == before
    assert (victim / "precious.txt").read_text() == "keep me"


def _reachable_names():
    """Every object one or two attribute steps from a module the loader may import."""
    import importlib

    from robomodel.saving import _MODULES, _SKLEARN, registered

    allowed = set(registered()) | set(_SKLEARN)
    names = []
    for module_name in sorted(_MODULES | {m.partition(":")[0] for m in _SKLEARN}):
        module = importlib.import_module(module_name)
        for attr, value in vars(module).items():
            names.append(f"{module_name}:{attr}")
            names += [f"{module_name}:{attr}.{sub}" for sub in list(vars(type(value)))[:5]]
            if isinstance(value, type) or type(value).__name__ == "module":
                names += [f"{module_name}:{attr}.{sub}" for sub in list(vars(value))[:40]]
    return [n for n in names if n not in allowed]


def test_no_object_reached_through_an_allowed_module_is_built(tmp_path, small):
    from robomodel.saving import _Decoder

    names = _reachable_names()
    assert len(names) > 5000  # the walk found what a forger would try (11,080 here)
    decoder = _Decoder({})
    for name in names:
        with pytest.raises(ModelError, match="not one of robomodel's saveable classes"):
            decoder.decode({"__object__": name, "state": {}})


def test_every_registered_class_is_one_the_loader_can_import():
    """Each saveable class of robomodel sits in a module the loader imports on demand."""
    import importlib
    import pkgutil

    from robomodel.saving import _MODULES, Saveable, registered

    for info in pkgutil.walk_packages(robomodel.__path__, "robomodel."):
        if not info.name.startswith("robomodel.cli"):
            importlib.import_module(info.name)

    def subclasses(cls):
        for sub in cls.__subclasses__():
            yield sub
            yield from subclasses(sub)

    ours = {c for c in subclasses(Saveable) if c.__module__.startswith("robomodel.")}
    assert ours and all(c.__module__ in _MODULES for c in ours)
    assert all(name.partition(":")[0] in _MODULES for name in registered())
    assert all(any(n.startswith(m + ":") for n in registered()) for m in _MODULES)


def test_a_lazily_imported_learner_loads_in_a_fresh_process(tmp_path):
    import subprocess
    import sys

    from robomodel.learners import GMR

    X = np.random.default_rng(0).normal(size=(60, 2))
    GMR(n_components=2).fit(X, X[:, :1] ** 2).save(tmp_path / "gmr.npz")
    code = f"import robomodel; print(type(robomodel.load({str(tmp_path / 'gmr.npz')!r})).__name__)"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "GMR"


@pytest.mark.parametrize(
    "tree, match",
    [
        (
            {"__object__": "robomodel.learners.linear:LeastSquares", "state": {"__class__": 1}},
            "attributes",
        ),
        (
            {"__object__": "robomodel.learners.linear:LeastSquares", "state": {"a b": 1}},
            "attributes",
        ),
        ({"__object__": "robomodel.learners.linear:LeastSquares", "state": [1]}, "attributes"),
        ({"__object__": "robomodel.learners.linear:LeastSquares", "state": {}, "x": 1}, "unknown"),
        ({"__dtype__": "O"}, "cannot be restored"),
        ({"__dtype__": "V8"}, "cannot be restored"),
        ({"__float__": "1e999"}, "special float"),
        ({"__array__": "nowhere"}, "missing array"),
        ({"__generator__": {"__dict__": {"bit_generator": "os"}}}, "bit generator"),
        ({"__sparse__": "lil_matrix", "shape": [1, 1], "parts": {}}, "sparse"),
        ({"__pairs__": [[[1], 2]]}, "malformed"),
        ({"__tuple__": {"a": 1}}, "not a list"),
        ({"plain": "dict"}, "unknown entry"),
        ({}, "unknown entry"),
    ],
)
def test_a_forged_tree_of_anything_but_plain_data_is_refused(tmp_path, small, tree, match):
    def change(header):
        header["tree"] = tree

    with pytest.raises(ModelError, match=match):
        robomodel.load(_forge(small, tmp_path / "forged.npz", change))


def test_a_deep_or_huge_header_is_refused_without_recursion(tmp_path, small, monkeypatch):
    import robomodel.saving as saving

    deep = tmp_path / "deep.npz"
    blob = np.frombuffer(b'{"format": "robomodel-model", "tree": ' + b"[" * 100_000, np.uint8)
    np.savez(deep, __header__=blob)
    with pytest.raises(ModelError, match="deeper than"):
        robomodel.load(deep)
    monkeypatch.setattr(saving, "MAX_HEADER_BYTES", 100)
    with pytest.raises(ModelError, match="over 100"):
        robomodel.load(small)


def test_a_bare_nan_in_the_header_is_refused(tmp_path, small):
    def change(header):
        header["meta"] = {"x": float("nan")}

    with pytest.raises(ModelError, match="not valid JSON"):
        robomodel.load(_forge(small, tmp_path / "nan.npz", change))


def test_a_signed_model_needs_its_key(tmp_path, monkeypatch):
    from robomodel.learners import LeastSquares

    X = np.arange(12.0).reshape(6, 2)
    model = LeastSquares().fit(X, X[:, 0])
    save(model, tmp_path / "signed.npz", key="lab secret")
    save(model, tmp_path / "plain.npz")
    assert robomodel.load(tmp_path / "signed.npz", key="lab secret") is not None
    assert robomodel.load(tmp_path / "signed.npz") is not None  # no key: the hash only
    with pytest.raises(ModelError, match="another key"):
        robomodel.load(tmp_path / "signed.npz", key="not the secret")
    with pytest.raises(ModelError, match="not signed"):
        robomodel.load(tmp_path / "plain.npz", key="lab secret")
    monkeypatch.setenv("ROBOMODEL_MODEL_KEY", "lab secret")
    with pytest.raises(ModelError, match="not signed"):
        robomodel.load(tmp_path / "plain.npz")
    # A forger without the key cannot re-sign an edited file.
    forged = _forge(
        tmp_path / "signed.npz", tmp_path / "forged.npz", lambda h: h["meta"].update(x=1)
    )
    with pytest.raises(ModelError, match="another key"):
        robomodel.load(forged)


def test_a_saved_model_is_readable_as_the_umask_says(tmp_path, small):
    import os

    umask = os.umask(0)
    os.umask(umask)
    assert small.stat().st_mode & 0o777 == 0o666 & ~umask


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


# -- fuzzing: whatever a file holds, loading gives a model or a ModelError ---------------

_JSON = st.recursive(
    st.none() | st.booleans() | st.integers() | st.floats(allow_nan=False) | st.text(max_size=8),
    lambda inner: (
        st.lists(inner, max_size=4) | st.dictionaries(st.text(max_size=12), inner, max_size=4)
    ),
    max_leaves=12,
)
_TAGS = st.sampled_from(
    [
        "__object__",
        "__array__",
        "__dict__",
        "__tuple__",
        "__pairs__",
        "__sparse__",
        "__float__",
        "__dtype__",
        "__generator__",
        "__scalar__",
        "state",
        "shape",
        "parts",
    ]
)
_NAMES = st.sampled_from(
    [
        "robomodel.learners.linear:LeastSquares",
        "robomodel.learners.linear:NIGPosterior",
        "sklearn.pipeline:Pipeline",
        "robomodel.saving:np.lib.npyio.DataSource",
        "os:remove",
        "robomodel.saving:tempfile._TemporaryFileCloser",
        "robomodel.learners.lwpr:LWPR",
    ]
)


def _paths(tree, prefix=()):
    yield prefix
    if isinstance(tree, dict):
        for k, v in tree.items():
            yield from _paths(v, (*prefix, k))
    elif isinstance(tree, list):
        for i, v in enumerate(tree):
            yield from _paths(v, (*prefix, i))


def _replace(tree, path, value):
    if not path:
        return value
    head, rest = path[0], path[1:]
    copy = dict(tree) if isinstance(tree, dict) else list(tree)
    copy[head] = _replace(tree[head], rest, value)
    return copy


@pytest.fixture(scope="module")
def valid_model(tmp_path_factory):
    from robomodel.learners import RecursiveLeastSquares

    X = np.random.default_rng(0).normal(size=(30, 3))
    path = tmp_path_factory.mktemp("fuzz") / "model.npz"
    RecursiveLeastSquares().fit(X, X[:, :2]).save(path)
    return path


def _load_safely(path, root):
    before = _tree(root)
    try:
        robomodel.load(path)
    except ModelError:
        pass
    assert _tree(root) == before


@given(data=st.data())
def test_fuzz_loader_header_mutations_give_a_model_or_a_model_error(tmp_path, valid_model, data):
    """A forger rewrites any part of the tree (and the hash): no other error, no side effect."""
    with np.load(valid_model, allow_pickle=False) as archive:
        header = json.loads(archive["__header__"].tobytes())
    paths = list(_paths(header["tree"]))
    path = data.draw(st.sampled_from(paths))
    value = data.draw(
        _JSON
        | st.dictionaries(_TAGS, _JSON | _NAMES, min_size=1, max_size=3)
        | st.builds(
            lambda n, s: {"__object__": n, "state": s},
            _NAMES,
            st.dictionaries(st.text(max_size=6), _JSON, max_size=3),
        )
    )

    def change(h):
        h["tree"] = _replace(h["tree"], path, value)

    forged = _forge(valid_model, tmp_path / "forged.npz", change)
    _load_safely(forged, tmp_path)


@given(data=st.data())
def test_fuzz_loader_damaged_bytes_give_a_model_or_a_model_error(tmp_path, valid_model, data):
    """Random bytes, truncation and flipped bytes of a valid file."""
    raw = valid_model.read_bytes()
    kind = data.draw(st.sampled_from(["random", "truncate", "flip", "prefix"]))
    if kind == "random":
        blob = data.draw(st.binary(max_size=2000))
    elif kind == "truncate":
        blob = raw[: data.draw(st.integers(0, len(raw) - 1))]
    elif kind == "prefix":
        blob = b"PK\x03\x04" + data.draw(st.binary(max_size=500))
    else:
        blob = bytearray(raw)
        for i in data.draw(st.lists(st.integers(0, len(raw) - 1), min_size=1, max_size=8)):
            blob[i] ^= data.draw(st.integers(1, 255))
        blob = bytes(blob)
    target = tmp_path / "damaged.npz"
    target.write_bytes(blob)
    _load_safely(target, tmp_path)


def test_saved_state_cannot_replace_a_method_or_a_property(tmp_path, small):
    def change(header):
        header["tree"]["state"]["predict"] = 1

    with pytest.raises(ModelError, match="would replace its 'predict'"):
        robomodel.load(_forge(small, tmp_path / "forged.npz", change))


def test_a_signature_of_any_text_is_a_model_error(tmp_path):
    from robomodel.learners import LeastSquares

    X = np.arange(12.0).reshape(6, 2)
    save(LeastSquares().fit(X, X[:, 0]), tmp_path / "signed.npz", key="k")

    def change(header):
        header["hmac"] = "é"

    forged = _forge(tmp_path / "signed.npz", tmp_path / "forged.npz", change)
    with pytest.raises(ModelError, match="another key"):
        robomodel.load(forged, key="k")


def test_a_sparse_matrix_round_trips(tmp_path):
    from scipy import sparse

    from robomodel.learners import LeastSquares

    X = np.arange(12.0).reshape(6, 2)
    model = LeastSquares().fit(X, X[:, 0])
    model.extra_ = sparse.csr_matrix(np.eye(3))
    save(model, tmp_path / "m.npz")
    back = robomodel.load(tmp_path / "m.npz")
    assert (back.extra_ != model.extra_).nnz == 0


def test_a_forged_data_record_is_a_model_error_at_predict(tmp_path, kuka):
    from robomodel.learners import LeastSquares
    from robomodel.models import ForwardDynamics

    model = ForwardDynamics(LeastSquares()).fit(kuka.subset([1]))
    model.save(tmp_path / "fd.npz")

    def change(header):
        header["tree"]["state"]["rate_hz_"] = "abc"

    forged = robomodel.load(_forge(tmp_path / "fd.npz", tmp_path / "forged.npz", change))
    with pytest.raises(ModelError, match="malformed"):
        forged.predict(kuka[0])

"""Cutting data: settings, class-balanced seeded splits, .npz round trip, bad files."""

import numpy as np
import pytest

from robomodel.collect.cutting import collect_cuts, load_cuts, tune_stiffness
from robomodel.control.stiffness import StiffnessParams
from robomodel.errors import ConfigError, DataError

TUNED = {"lemon": StiffnessParams(0.02, 0.08, 600, 600)}


@pytest.fixture(scope="module")
def data():
    return collect_cuts(
        10, seed=3, classes=("butter", "lemon"), tuned_classes=("lemon",), tuned=TUNED
    )


def test_settings_and_balanced_splits(data):
    assert len(data) == 20
    for ci in range(2):
        counts = np.bincount(data.split[data.material == ci], minlength=3)
        np.testing.assert_array_equal(counts, [7, 1, 2])
    # butter: fixed + random; lemon: fixed, tuned and random.
    assert set(data.setting[data.material == 0]) == {0, 2}
    assert set(data.setting[data.material == 1]) == {0, 1, 2}
    for x, u in zip(data.X, data.U, strict=True):
        assert x.shape == u.shape and x.shape[1] == 2
        assert np.all(np.abs(u) <= 30.0 + 1e-9)


def test_same_seed_same_data(data):
    again = collect_cuts(
        10, seed=3, classes=("butter", "lemon"), tuned_classes=("lemon",), tuned=TUNED
    )
    np.testing.assert_array_equal(again.split, data.split)
    np.testing.assert_array_equal(again.X[5], data.X[5])


def test_save_load_round_trip(data, tmp_path):
    path = data.save(tmp_path / "cuts.npz")
    back = load_cuts(path)
    assert back.classes == ("butter", "lemon") and back.note["seed"] == 3
    np.testing.assert_array_equal(back.U[7], data.U[7])
    X, _, cls = back.cuts("test")
    assert len(X) == 4 and set(cls) == {0, 1}


def test_bad_files_raise_data_error(data, tmp_path):
    with pytest.raises(DataError, match="no such file"):
        load_cuts(tmp_path / "missing.npz")
    path = data.save(tmp_path / "cuts.npz")
    arrays = dict(np.load(path))
    arrays.pop("offsets")
    np.savez(tmp_path / "no_offsets.npz", **arrays)
    with pytest.raises(DataError, match="offsets"):
        load_cuts(tmp_path / "no_offsets.npz")
    arrays = dict(np.load(path))
    arrays["X"][3, 0] = np.inf
    np.savez(tmp_path / "inf.npz", **arrays)
    with pytest.raises(DataError, match="row 3"):
        load_cuts(tmp_path / "inf.npz")


def test_bad_options():
    with pytest.raises(ConfigError):
        collect_cuts(10, classes=("granite",))
    with pytest.raises(ConfigError):
        collect_cuts(10, fractions=(0.5, 0.5, 0.5))
    with pytest.raises(ConfigError):
        tune_stiffness(["tofu"], items_per_class=0)

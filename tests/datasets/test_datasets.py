"""Tests of robomodel.datasets: the bundled Baxter and KUKA data."""

from __future__ import annotations

import hashlib
from importlib import resources
from pathlib import Path

import numpy as np
import pytest
import scipy.io

from robomodel import datasets
from robomodel.data import TrajectorySet
from robomodel.datasets import DatasetInfo, _recorded_digests, _verify_checksum
from robomodel.errors import ChecksumError, DataError

FILES = Path(str(resources.files("robomodel.datasets").joinpath("files")))

# Table I of Polydoros & Nalpantidis (IROS 2016).
EXPECTED = {
    "baxter": {
        "file": "BaxterDirectDynamics.mat",
        "n_transitions": 19295,
        "rate_hz": 100.0,
        "robot": "baxter-left-arm",
        "joints": ("left_e0", "left_e1", "left_s0", "left_s1", "left_w0", "left_w1", "left_w2"),
        "prefix": "baxtertraj",
    },
    "kuka": {
        "file": "KukaDirectDynamics.mat",
        "n_transitions": 20068,
        "rate_hz": 120.0,
        "robot": "kuka-iiwa",
        "joints": tuple(f"iiwa_joint_{i}" for i in range(1, 8)),
        "prefix": "kukatraj",
    },
}


@pytest.mark.parametrize("name", sorted(EXPECTED))
def test_load_facts(name: str) -> None:
    facts = EXPECTED[name]
    tset = datasets.load(name)
    assert isinstance(tset, TrajectorySet)
    assert tset.name == name
    assert len(tset) == 10
    assert tset.n_transitions == facts["n_transitions"]
    assert tset.n_samples == facts["n_transitions"] + 10  # one more state per trajectory
    assert tset.joint_names == facts["joints"]
    assert tset.rate_hz == facts["rate_hz"]
    assert tset.robot == facts["robot"]
    assert [traj.name for traj in tset] == [f"{facts['prefix']}{i}" for i in range(1, 11)]
    digest = hashlib.sha256((FILES / facts["file"]).read_bytes()).hexdigest()
    assert facts["file"] in tset.provenance and digest in tset.provenance
    assert "Polydoros" in tset.provenance and "athapoly" in tset.provenance


@pytest.mark.parametrize("name", sorted(EXPECTED))
def test_transitions_round_trip_mat_rows_exactly(name: str) -> None:
    tset = datasets.load(name)
    raw = scipy.io.loadmat(FILES / EXPECTED[name]["file"])
    for traj in tset:
        rows = raw[traj.name]
        x, y = traj.transitions()
        assert np.array_equal(x, rows[:, :21])
        assert np.array_equal(y, rows[:, 21:])
        assert np.array_equal(traj.to_transitions(), rows)
    x_all, y_all = tset.transitions()
    assert x_all.shape == (EXPECTED[name]["n_transitions"], 21)
    assert y_all.shape == (EXPECTED[name]["n_transitions"], 14)


def _differentiator_residual(name: str) -> float:
    """Largest |dq_{t+1} + dq_t / 2 - 100 (q_{t+1} - (q_t + q_{t-1}) / 2)| / max |dq|."""
    worst = 0.0
    for traj in datasets.load(name):
        q, dq = traj.q, traj.dq
        recursion = 100.0 * (q[2:] - 0.5 * (q[1:-1] + q[:-2])) - 0.5 * dq[1:-1]
        worst = max(worst, float(np.abs(dq[2:] - recursion).max() / np.abs(dq).max()))
    return worst


def test_kuka_velocities_are_a_recursive_differentiator_of_its_positions() -> None:
    # The provenance README's finding: on KUKA a one-step model's velocity target is a
    # fixed function of its position target, with a 10 ms step though the rows are 120 Hz.
    assert _differentiator_residual("kuka") < 1e-3
    assert _differentiator_residual("baxter") > 0.1  # Baxter's are measured


def test_load_is_case_insensitive_and_cached() -> None:
    assert datasets.load("BAXTER") is datasets.load("baxter")


def test_unknown_name_lists_available() -> None:
    with pytest.raises(DataError, match=r"baxter.*kuka"):
        datasets.load("pr2")


def test_available_matches_loaded_sets() -> None:
    infos = datasets.available()
    assert sorted(infos) == ["baxter", "kuka"]
    for name, info in infos.items():
        assert isinstance(info, DatasetInfo)
        tset = datasets.load(name)
        assert (info.name, info.file) == (name, EXPECTED[name]["file"])
        assert info.n_trajectories == len(tset)
        assert info.n_transitions == tset.n_transitions
        assert info.rate_hz == tset.rate_hz
        assert info.robot == tset.robot
        assert info.joint_names == tset.joint_names
        assert info.description


def test_recorded_digests_match_files() -> None:
    digests = _recorded_digests()
    for facts in EXPECTED.values():
        path = FILES / facts["file"]
        assert _verify_checksum(path, digests[facts["file"]]) == digests[facts["file"]]


def test_tampered_copy_raises_checksum_error(tmp_path: Path) -> None:
    name = EXPECTED["kuka"]["file"]
    data = bytearray((FILES / name).read_bytes())
    data[len(data) // 2] ^= 0x01
    copy = tmp_path / name
    copy.write_bytes(bytes(data))
    expected = _recorded_digests()[name]
    with pytest.raises(ChecksumError) as info:
        _verify_checksum(copy, expected)
    err = info.value
    assert isinstance(err, DataError)
    assert err.file == str(copy)
    assert expected in str(err)
    assert hashlib.sha256(bytes(data)).hexdigest() in str(err)

"""Tests of robomodel.data.trajectory: validation, transitions, TrajectorySet."""

from __future__ import annotations

import dataclasses
from collections.abc import Iterator
from contextlib import contextmanager

import numpy as np
import pytest

from robomodel.data import Trajectory, TrajectorySet
from robomodel.errors import DataError

T, N = 6, 3


def arrays(seed: int = 0, n_samples: int = T, n_joints: int = N) -> dict[str, np.ndarray]:
    rng = np.random.default_rng(seed)
    quat = rng.normal(size=(n_samples, 4))
    quat /= np.linalg.norm(quat, axis=1, keepdims=True)
    return {
        "t": np.arange(n_samples) * 0.01,
        "q": rng.normal(size=(n_samples, n_joints)),
        "dq": rng.normal(size=(n_samples, n_joints)),
        "tau": rng.normal(size=(n_samples, n_joints)),
        "ddq": rng.normal(size=(n_samples, n_joints)),
        "pose": np.hstack([rng.normal(size=(n_samples, 3)), quat]),
    }


def make(seed: int = 0, **overrides: object) -> Trajectory:
    kwargs: dict[str, object] = {**arrays(seed), "source": "log.csv", "name": f"traj{seed}"}
    kwargs.update(overrides)
    return Trajectory(**kwargs)  # type: ignore[arg-type]


def chained_rows(n_rows: int = 5, n_joints: int = 2, seed: int = 0) -> np.ndarray:
    """(n_rows, 5n) transition rows whose chaining is exact."""
    rng = np.random.default_rng(seed)
    states = rng.normal(size=(n_rows + 1, 2 * n_joints))
    tau = rng.normal(size=(n_rows, n_joints))
    return np.hstack([states[:-1, :n_joints], states[:-1, n_joints:], tau, states[1:]])


@contextmanager
def raises(match: str | None = None, **where: object) -> Iterator[None]:
    """Expect a DataError whose attributes (field, row, file) equal ``where``."""
    with pytest.raises(DataError, match=match) as info:
        yield
    for key, value in where.items():
        assert getattr(info.value, key) == value, (key, str(info.value))


# -- construction ------------------------------------------------------------------------


def test_valid_trajectory_is_float64_readonly_copy() -> None:
    data = arrays()
    q_in = data["q"].astype(np.float32)
    traj = Trajectory(t=data["t"], q=q_in, dq=data["dq"].tolist(), tau=data["tau"])
    for name in ("t", "q", "dq", "tau"):
        arr = getattr(traj, name)
        assert arr.dtype == np.float64
        assert arr.flags.c_contiguous
        assert not arr.flags.writeable
    q_in[0, 0] = 99.0  # the trajectory does not alias its input
    assert traj.q[0, 0] != 99.0
    with pytest.raises(ValueError):
        traj.q[0, 0] = 1.0
    with pytest.raises(dataclasses.FrozenInstanceError):
        traj.q = data["q"]  # type: ignore[misc]


def test_default_joint_names_and_properties() -> None:
    traj = make()
    assert traj.joint_names == ("joint_0", "joint_1", "joint_2")
    assert (traj.n_joints, traj.n_samples, len(traj), traj.n_transitions) == (N, T, T, T - 1)
    assert traj.duration == pytest.approx(0.05)
    np.testing.assert_array_equal(traj.state, np.hstack([traj.q, traj.dq]))
    assert traj.state.shape == (T, 2 * N)


def test_joint_names_coerced_to_tuple_of_str() -> None:
    traj = make(joint_names=["a", "b", 3])
    assert traj.joint_names == ("a", "b", "3")


def test_meta_is_read_only_copy() -> None:
    meta = {"k": 1}
    traj = make(meta=meta)
    meta["k"] = 2
    assert traj.meta["k"] == 1
    with pytest.raises(TypeError):
        traj.meta["k"] = 3  # type: ignore[index]


def test_equality_compares_values_not_source() -> None:
    assert make(source="a.csv") == make(source="b.csv")
    assert make() != make(name="other")
    q = arrays()["q"].copy()
    q[2, 1] = np.nextafter(q[2, 1], np.inf)
    assert make() != make(q=q)


@pytest.mark.parametrize(
    ("overrides", "field", "row"),
    [
        ({"t": np.zeros((T, 1))}, "t", None),
        ({"t": np.array([0.0])}, "t", None),
        ({"t": np.array([0.0, 0.1, np.nan, 0.3, 0.4, 0.5])}, "t", 2),
        ({"t": np.array([0.0, 0.1, 0.2, 0.2, 0.4, 0.5])}, "t", 3),
        ({"t": np.array([0.0, 0.1, 0.2, 0.3, 0.25, 0.5])}, "t", 4),
        ({"q": np.zeros(T)}, "q", None),
        ({"q": np.zeros((T, 0)), "dq": np.zeros((T, 0)), "tau": np.zeros((T, 0))}, "q", None),
        ({"dq": np.zeros((T - 1, N))}, "dq", None),
        ({"tau": np.zeros((T, N + 1))}, "tau", None),
        ({"ddq": np.zeros((T + 1, N))}, "ddq", None),
        ({"pose": np.zeros((T, 6))}, "pose", None),
        ({"q": np.array([["a"] * N] * T)}, "q", None),
        ({"q": [[1.0, 2.0], [1.0]]}, "q", None),
        ({"joint_names": ("a", "b")}, "joint_names", None),
        ({"joint_names": ("a", "b", "a")}, "joint_names", None),
        ({"joint_names": "abc"}, "joint_names", None),
        ({"rate_hz": 0.0}, "rate_hz", None),
        ({"rate_hz": -10.0}, "rate_hz", None),
        ({"rate_hz": float("nan")}, "rate_hz", None),
    ],
)
def test_invalid_fields_name_field_and_row(overrides: dict, field: str, row: int | None) -> None:
    with raises(field=field, row=row, file="log.csv"):
        make(**overrides)


@pytest.mark.parametrize("name", ["q", "dq", "tau", "ddq", "pose"])
@pytest.mark.parametrize("bad", [np.nan, np.inf, -np.inf])
def test_non_finite_names_first_bad_row(name: str, bad: float) -> None:
    value = arrays()[name].copy()
    value[3, 1] = bad
    value[5, 0] = bad
    with raises(match="non-finite", field=name, row=3, file="log.csv"):
        make(**{name: value})


def test_pose_quaternion_must_be_unit() -> None:
    pose = arrays()["pose"].copy()
    pose[4, 3:] *= 1.0 + 1e-7  # within tolerance
    make(pose=pose)
    pose[2, 3:] *= 1.0 + 1e-5
    with raises(match="quaternion", field="pose", row=2):
        make(pose=pose)


def test_missing_required_field() -> None:
    with raises(field="tau"):
        make(tau=None)


# -- transitions -------------------------------------------------------------------------


def test_transitions_shapes_and_values() -> None:
    traj = make()
    x, y = traj.transitions()
    assert x.shape == (T - 1, 3 * N)
    assert y.shape == (T - 1, 2 * N)
    np.testing.assert_array_equal(x[2], np.concatenate([traj.q[2], traj.dq[2], traj.tau[2]]))
    np.testing.assert_array_equal(y[2], np.concatenate([traj.q[3], traj.dq[3]]))
    np.testing.assert_array_equal(traj.to_transitions(), np.hstack([x, y]))


def test_from_transitions_round_trip_is_exact() -> None:
    rows = chained_rows(n_rows=5, n_joints=2)
    traj = Trajectory.from_transitions(rows, rate_hz=50.0, joint_names=("a", "b"), name="r")
    assert traj.n_samples == 6
    assert traj.joint_names == ("a", "b")
    assert traj.meta["tau_last"] == "held"
    np.testing.assert_array_equal(traj.t, np.arange(6) / 50.0)
    np.testing.assert_array_equal(traj.tau[-1], traj.tau[-2])
    x, y = traj.transitions()
    assert np.array_equal(x, rows[:, :6]) and np.array_equal(y, rows[:, 6:])
    assert np.array_equal(traj.to_transitions(), rows)


def test_from_transitions_single_row() -> None:
    rows = chained_rows(n_rows=1, n_joints=3)
    traj = Trajectory.from_transitions(rows, rate_hz=10.0)
    assert traj.n_samples == 2
    assert np.array_equal(traj.to_transitions(), rows)


def test_from_transitions_chaining_within_tolerance() -> None:
    rows = chained_rows()
    rows[3, 0] += 1e-12
    traj = Trajectory.from_transitions(rows, rate_hz=1.0)
    np.testing.assert_allclose(traj.to_transitions(), rows, rtol=0, atol=1e-9)


def test_from_transitions_broken_chaining_names_row() -> None:
    rows = chained_rows(n_rows=6)
    rows[4, 1] += 1e-6  # row 4's state no longer equals row 3's next state
    with raises(field="next_state", row=4, file="x.mat"):
        Trajectory.from_transitions(rows, rate_hz=1.0, source="x.mat")


@pytest.mark.parametrize("shape", [(5, 11), (5,), (0, 10), (5, 0)])
def test_from_transitions_bad_shape(shape: tuple[int, ...]) -> None:
    with raises(field="rows"):
        Trajectory.from_transitions(np.zeros(shape), rate_hz=1.0)


def test_from_transitions_non_finite_and_bad_rate() -> None:
    rows = chained_rows()
    rows[2, 5] = np.nan
    with raises(match="non-finite", field="rows", row=2):
        Trajectory.from_transitions(rows, rate_hz=1.0)
    with raises(field="rate_hz"):
        Trajectory.from_transitions(chained_rows(), rate_hz=0.0)


def test_slice() -> None:
    traj = Trajectory.from_transitions(chained_rows(n_rows=5), rate_hz=10.0, name="r")
    head = traj.slice(1, 4)
    assert head.n_samples == 3
    np.testing.assert_array_equal(head.q, traj.q[1:4])
    np.testing.assert_array_equal(head.t, traj.t[1:4])
    assert head.name == "r" and head.rate_hz == 10.0
    assert "tau_last" not in head.meta  # its last torque is a real one
    tail = traj.slice(-3, None)
    assert tail.n_samples == 3 and tail.meta["tau_last"] == "held"
    with raises(field="t"):
        traj.slice(2, 3)


# -- TrajectorySet -----------------------------------------------------------------------


def test_set_properties_and_sequence() -> None:
    trajs = [make(seed=i) for i in range(4)]
    tset = TrajectorySet(trajs, name="s", provenance="test")
    assert len(tset) == 4
    assert list(tset) == trajs
    assert tset[1] is trajs[1]
    assert tset[-1] is trajs[3]
    assert isinstance(tset[1:3], TrajectorySet) and list(tset[1:3]) == trajs[1:3]
    assert tset[1:3].name == "s"
    assert tset.joint_names == ("joint_0", "joint_1", "joint_2")
    assert tset.n_joints == N
    assert tset.n_samples == 4 * T
    assert tset.n_transitions == 4 * (T - 1)
    assert tset.rate_hz is None
    with pytest.raises(IndexError):
        tset[4]


def test_set_common_rate_and_robot() -> None:
    same = TrajectorySet([make(seed=i, rate_hz=100.0, robot="r") for i in range(2)])
    assert same.rate_hz == 100.0 and same.robot == "r"
    mixed = TrajectorySet([make(rate_hz=100.0, robot="r"), make(rate_hz=50.0, robot="s")])
    assert mixed.rate_hz is None and mixed.robot is None


def test_set_joint_mismatch() -> None:
    with raises(match="joints", field="joint_names", row=1):
        TrajectorySet([make(), make(joint_names=("a", "b", "c"))])


def test_set_empty_or_not_trajectories() -> None:
    with raises(field="trajectories"):
        TrajectorySet([])
    with raises(field="trajectories", row=1):
        TrajectorySet([make(), "not a trajectory"])  # type: ignore[list-item]


def test_set_subset_and_without() -> None:
    trajs = [make(seed=i) for i in range(4)]
    tset = TrajectorySet(trajs)
    assert list(tset.subset([2, 0])) == [trajs[2], trajs[0]]
    assert list(tset.without(1)) == [trajs[0], trajs[2], trajs[3]]
    assert list(tset.without(-1)) == trajs[:3]
    with pytest.raises(IndexError):
        tset.without(4)
    with raises(field="trajectories"):
        tset.subset([])
    with raises(field="trajectories"):
        TrajectorySet(trajs[:1]).without(0)


def test_set_transitions_stack_without_crossing_trajectories() -> None:
    trajs = [make(seed=i) for i in range(3)]
    x, y = TrajectorySet(trajs).transitions()
    assert x.shape == (3 * (T - 1), 3 * N) and y.shape == (3 * (T - 1), 2 * N)
    np.testing.assert_array_equal(x, np.vstack([tr.transitions()[0] for tr in trajs]))
    np.testing.assert_array_equal(y, np.vstack([tr.transitions()[1] for tr in trajs]))
    # The first target of trajectory 1 is its own second state, not a jump from traj 0.
    np.testing.assert_array_equal(y[T - 1, :N], trajs[1].q[1])

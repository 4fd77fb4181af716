"""A model records the robot, joints and rate it was fitted on and refuses other data."""

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st
from sklearn.linear_model import LinearRegression, Ridge

from robomodel.data import Trajectory
from robomodel.errors import DataError, ModelError
from robomodel.eval.metrics import nmse, nmse_where_defined
from robomodel.models import ForwardDynamics, InverseDynamics, Persistence
from robomodel.saving import load

JOINTS = ("shoulder", "elbow")


def _traj(rate=50.0, robot="arm-2", joints=JOINTS, samples=40, stated=True, name="run"):
    t = np.arange(samples) / rate
    q = np.column_stack([np.sin((1 + j) * t) for j in range(len(joints))])
    dq = np.column_stack([(1 + j) * np.cos((1 + j) * t) for j in range(len(joints))])
    tau = np.column_stack([np.cos(3 * t + j) for j in range(len(joints))])
    return Trajectory(
        t=t,
        q=q,
        dq=dq,
        tau=tau,
        joint_names=joints,
        rate_hz=rate if stated else None,
        robot=robot,
        name=name,
        source=f"{name}.npz",
    )


@pytest.fixture(scope="module")
def model():
    return ForwardDynamics(LinearRegression()).fit([_traj(), _traj(name="other")])


def test_fit_records_robot_joints_and_rate(model):
    assert model.data_robot_ == "arm-2"
    assert model.joint_names_ == JOINTS
    assert model.rate_hz_ == 50.0


def test_data_of_another_robot_joints_or_rate_are_refused_with_both_values(model):
    with pytest.raises(ModelError, match=r"'run'.*'arm-b'.*'arm-2'"):
        model.predict(_traj(robot="arm-b"))
    with pytest.raises(ModelError, match=r"names no robot.*'arm-2'"):
        model.rollout(_traj(robot=None))
    with pytest.raises(ModelError, match=r"\['elbow', 'shoulder'\].*\['shoulder', 'elbow'\]"):
        model.predict(_traj(joints=("elbow", "shoulder")))  # the same joints, another order
    with pytest.raises(ModelError, match=r"200 Hz.*50 Hz"):
        model.predict(_traj(rate=200.0))
    with pytest.raises(ModelError, match="3 joints"):
        model.predict(_traj(joints=("a", "b", "c")))
    model.predict(_traj(rate=50.4))  # within 1 %


def test_without_a_stated_rate_the_timestamps_give_it():
    fitted = Persistence().fit([_traj(stated=False)])
    assert fitted.rate_hz_ == pytest.approx(50.0)
    fitted.predict(_traj())  # 50 Hz stated matches 50 Hz measured
    with pytest.raises(ModelError, match="100 Hz"):
        fitted.rollout(_traj(rate=100.0, stated=False))


def test_a_model_of_no_named_robot_takes_any_robot():
    fitted = Persistence().fit([_traj(robot=None)])
    fitted.predict(_traj(robot="arm-2"))


def test_relabel_is_the_deliberate_way_past_the_check(model):
    other = _traj(rate=200.0, robot="arm-b", joints=("hip", "knee"))
    relabelled = model.relabel(other)
    assert (relabelled.robot, relabelled.joint_names, relabelled.rate_hz) == (
        "arm-2",
        JOINTS,
        50.0,
    )
    np.testing.assert_array_equal(relabelled.q, other.q)
    assert model.predict(relabelled).shape == (39, 4)
    three = _traj(joints=("a", "b", "c"))
    assert model.relabel(three) is three  # no label fixes a joint count


def test_the_record_survives_saving(model, tmp_path):
    model.save(tmp_path / "m.npz")
    back = load(tmp_path / "m.npz")
    assert (back.data_robot_, back.joint_names_, back.rate_hz_) == ("arm-2", JOINTS, 50.0)
    with pytest.raises(ModelError, match="arm-b"):
        back.predict(_traj(robot="arm-b"))


def test_fit_refuses_trajectories_that_disagree():
    with pytest.raises(ModelError, match="joint names"):
        Persistence().fit([_traj(), _traj(joints=("a", "b"))])
    with pytest.raises(ModelError, match="different robots"):
        Persistence().fit([_traj(), _traj(robot="arm-b")])
    with pytest.raises(ModelError, match="sampling rates: 50 to 100 Hz"):
        ForwardDynamics(LinearRegression()).fit([_traj(), _traj(rate=100.0)])


def test_inverse_dynamics_refuses_another_robot_or_other_joints():
    fitted = InverseDynamics(Ridge(), window=5, order=2).fit([_traj()])
    assert fitted.predict(_traj(rate=200.0)).shape == (40, 2)  # tau(q, dq, ddq) has no rate
    with pytest.raises(ModelError, match="arm-b"):
        fitted.predict(_traj(robot="arm-b"))
    with pytest.raises(ModelError, match="hip"):
        fitted.predict(_traj(joints=("hip", "knee")))


_names = st.sampled_from([JOINTS, ("elbow", "shoulder"), ("hip", "knee"), ("a", "b", "c")])


@given(
    rate=st.floats(1.0, 1000.0),
    stated=st.booleans(),
    robot=st.sampled_from([None, "arm-2", "arm-b", ""]),
    joints=_names,
)
def test_fuzz_predict_on_any_labels_returns_or_names_a_model_error(
    model, rate, stated, robot, joints
):
    traj = _traj(rate=rate, robot=robot, joints=joints, samples=5, stated=stated)
    matches = robot == "arm-2" and joints == JOINTS and abs(rate - 50.0) <= 0.5
    try:
        states = model.predict(traj)
    except ModelError as error:
        assert not matches, error
        return
    assert matches and states.shape == (4, 4) and np.isfinite(states).all()


@given(
    values=st.lists(st.floats(-1e6, 1e6, allow_nan=False), min_size=1, max_size=12),
    constant=st.floats(-1e6, 1e6, allow_nan=False),
)
def test_fuzz_nmse_where_defined_flags_exactly_the_constant_columns(values, constant):
    truth = np.column_stack([np.asarray(values), np.full(len(values), constant)])
    err, defined = nmse_where_defined(truth, np.zeros_like(truth))
    assert not defined[1] and np.isnan(err[1])
    spread = max(values) - min(values)
    if spread > 1e-6 * max(1.0, max(abs(v) for v in values)):
        assert defined[0] and np.isfinite(err[0]) and err[0] >= 0
    if not defined[0]:
        assert np.isnan(err[0])
    with pytest.raises(DataError, match="constant"):
        nmse(truth, np.zeros_like(truth))

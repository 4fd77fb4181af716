"""The model contract: every model kind fits, predicts, records what it was fitted for and
saves one way (robomodel.models.base), and the task table names each kind."""

import hashlib
import shutil
from dataclasses import replace

import numpy as np
import pytest

import robomodel
from robomodel import collect, robots
from robomodel.data.preprocess import split
from robomodel.errors import ConfigError, ModelError
from robomodel.learners import registry
from robomodel.models import (
    TASK_TABLE,
    TASKS,
    FittedFor,
    ForwardDynamics,
    ForwardKinematics,
    InverseDynamics,
    InverseKinematics,
    Model,
    Persistence,
    ResidualForwardDynamics,
    ResidualInverseDynamics,
    RigidBodyDynamics,
    RigidBodyForwardDynamics,
    TrainingConfig,
    VelocityKinematics,
    task,
)
from robomodel.models.tasks import names
from robomodel.saving import Saveable
from robomodel.types import InverseDynamicsLike

ROBOT = "planar-2r"
KINDS = {
    "forward-dynamics": lambda: ForwardDynamics(registry.make("ls")),
    "persistence": Persistence,
    "residual-forward-dynamics": lambda: ResidualForwardDynamics(ROBOT, registry.make("ls")),
    "rigid-body-forward-dynamics": lambda: RigidBodyForwardDynamics(ROBOT),
    "inverse-dynamics": lambda: InverseDynamics(registry.make("ls")),
    "residual-inverse-dynamics": lambda: ResidualInverseDynamics(ROBOT, registry.make("ls")),
    "rigid-body-dynamics": lambda: RigidBodyDynamics(ROBOT),
    "forward-kinematics": lambda: ForwardKinematics(registry.make("ridge")),
    "velocity-kinematics": lambda: VelocityKinematics(registry.make("ls"), robot=ROBOT),
    "inverse-kinematics": lambda: InverseKinematics(
        robot=ROBOT, config=TrainingConfig(lr_start=1e-2, max_epochs=3)
    ),
}


@pytest.fixture(scope="module")
def data():
    return collect.babbling(ROBOT, 3, 100, seed=0, duration=2.0, span=0.5)


@pytest.fixture(scope="module")
def fitted(data):
    return {kind: build().fit(data[1:]) for kind, build in KINDS.items()}


def _columns(arrays):
    return sum(np.atleast_2d(a).shape[1] for a in arrays.values())


def test_the_task_table_names_every_task_and_every_kind(fitted):
    assert names() == TASKS == tuple(TASK_TABLE)
    for model in fitted.values():
        entry = task(model.task)
        kinds = [c for c in (entry.model, entry.rigid_body, entry.residual) if c is not None]
        assert any(isinstance(model, cls) for cls in kinds)
        assert isinstance(model, Model) and isinstance(model, Saveable)
    for entry in TASK_TABLE.values():
        for cls in (entry.model, entry.rigid_body, entry.residual):
            assert cls is None or cls.task == entry.name
        assert entry.inputs == entry.model.input_fields and entry.predicts
    with pytest.raises(ConfigError, match=r"unknown task 'dynamics'.*inverse-dynamics"):
        task("dynamics")


@pytest.mark.parametrize("kind", KINDS)
def test_predict_has_the_shape_of_the_targets_and_equals_predict_arrays(kind, fitted, data):
    model, traj = fitted[kind], data[0]
    predicted, truth = model.predict(traj), model.targets(traj)
    assert predicted.shape == truth.shape and np.isfinite(predicted).all()
    arrays = model.input_arrays(traj)
    assert tuple(arrays) == model.input_fields
    np.testing.assert_array_equal(model.predict_arrays(**arrays), predicted)
    assert len(model.inputs) == _columns(arrays) and len(model.outputs) == predicted.shape[1]
    assert len(set(model.inputs)) == len(model.inputs)


def test_the_layout_names_columns_as_the_csv_files_do(fitted):
    assert fitted["inverse-dynamics"].inputs == (
        "q_joint1",
        "q_joint2",
        "dq_joint1",
        "dq_joint2",
        "ddq_joint1",
        "ddq_joint2",
    )
    assert fitted["forward-dynamics"].outputs[-1] == "next_dq_joint2"
    assert fitted["forward-kinematics"].outputs == ("pose_x", "pose_y", "pose_z")
    assert fitted["inverse-kinematics"].inputs[3:] == ("pose_qx", "pose_qy", "pose_qz", "pose_qw")


@pytest.mark.parametrize("kind", KINDS)
def test_the_fitted_for_record_is_kept_and_other_data_are_refused(kind, fitted, data):
    model, traj = fitted[kind], data[0]
    assert model.fitted_for == FittedFor(ROBOT, None, traj.joint_names, 100.0)
    other = replace(traj, robot="other-arm", name="run", source="run.npz")
    with pytest.raises(ModelError, match=r"'run'.*'other-arm'.*fitted on 'planar-2r'"):
        model.predict(other)
    with pytest.raises(ModelError, match=r"\['hip', 'knee'\]"):
        model.predict(replace(traj, joint_names=("hip", "knee")))
    np.testing.assert_array_equal(model.predict(other, allow_mismatch=True), model.predict(traj))


def test_only_forward_dynamics_checks_the_rate(fitted, data):
    slow = replace(data[0], rate_hz=50.0)
    for kind, model in fitted.items():
        if model.rate_matters:
            with pytest.raises(ModelError, match=r"50 Hz.*100 Hz"):
                model.predict(slow)
            assert isinstance(model, ForwardDynamics)
        else:
            assert model.predict(slow).shape == model.targets(slow).shape, kind
    # Relabelling takes the rate only where it matters: elsewhere it sets how ddq is estimated.
    assert fitted["forward-dynamics"].relabel(slow).rate_hz == 100.0
    assert fitted["inverse-dynamics"].relabel(slow).rate_hz == 50.0


@pytest.mark.parametrize("kind", KINDS)
def test_save_and_load_give_the_same_model(kind, fitted, data, tmp_path):
    model = fitted[kind]
    model.save(tmp_path / "m.npz")
    back = robomodel.load(tmp_path / "m.npz")
    assert type(back) is type(model) and back.fitted_for == model.fitted_for
    assert (back.inputs, back.outputs) == (model.inputs, model.outputs)
    np.testing.assert_array_equal(back.predict(data[0]), model.predict(data[0]))


@pytest.mark.parametrize("kind", KINDS)
def test_an_unfitted_model_says_so_and_predict_takes_a_trajectory(kind, fitted, data):
    with pytest.raises(ModelError, match="not fitted"):
        KINDS[kind]().predict(data[0])
    if kind.endswith("dynamics") or kind == "persistence":  # kinematics take arrays too
        with pytest.raises(ModelError, match=r"takes a Trajectory.*predict_arrays\(q, dq"):
            fitted[kind].predict(data[0].q)


def test_the_array_forms_of_earlier_versions_are_predict_arrays(fitted, data):
    traj = data[0]
    fk, vk = fitted["forward-kinematics"], fitted["velocity-kinematics"]
    ik = fitted["inverse-kinematics"]
    np.testing.assert_array_equal(fk.predict(traj.q), fk.predict_arrays(traj.q))
    np.testing.assert_array_equal(vk.predict(traj.q, traj.dq), vk.predict(traj))
    np.testing.assert_array_equal(ik.predict(traj.pose), ik.predict(traj))
    with pytest.raises(ModelError, match="fitted on 2 joints, got 3 columns of q"):
        fk.predict(np.zeros((4, 3)))


def test_fit_takes_one_trajectory_or_an_iterable_and_refuses_none(data):
    one = InverseDynamics(registry.make("ls")).fit(data[0])
    np.testing.assert_array_equal(
        one.predict(data[1]), InverseDynamics(registry.make("ls")).fit([data[0]]).predict(data[1])
    )
    for build in (KINDS["forward-dynamics"], KINDS["forward-kinematics"]):
        with pytest.raises(ModelError, match="needs at least one trajectory"):
            build().fit([])
        with pytest.raises(ModelError, match="takes a Trajectory or an iterable"):
            build().fit(np.zeros((3, 2)))


def test_a_urdf_at_another_path_is_the_same_robot(data, tmp_path):
    source = robots.urdf_path("ur_description/urdf/ur10_robot.urdf")
    first, moved, edited = tmp_path / "a.urdf", tmp_path / "b.urdf", tmp_path / "c.urdf"
    shutil.copy(source, first)
    shutil.copy(source, moved)
    edited.write_text(first.read_text() + "\n<!-- edited -->\n")
    train = [replace(t, robot=str(first)) for t in data[1:]]
    model = ForwardDynamics(registry.make("ls")).fit(train)
    assert model.fitted_for.urdf_digest == hashlib.sha256(first.read_bytes()).hexdigest()
    expected = model.predict(replace(data[0], robot=str(first)))
    np.testing.assert_array_equal(model.predict(replace(data[0], robot=str(moved))), expected)
    with pytest.raises(ModelError, match=r"c\.urdf"):
        model.predict(replace(data[0], robot=str(edited)))


def test_a_model_from_a_file_that_predates_the_record_takes_any_data(fitted, data, tmp_path):
    model = ForwardKinematics(registry.make("ridge")).fit(data[1:])
    for key in ("joint_names_", "data_robot_", "data_urdf_digest_", "rate_hz_"):
        delattr(model, key)  # what the versions before the record saved
    model.save(tmp_path / "old.npz")
    back = robomodel.load(tmp_path / "old.npz")
    other = replace(data[0], robot="other-arm", joint_names=("hip", "knee"))
    expected = fitted["forward-kinematics"].predict(data[0])
    np.testing.assert_array_equal(back.predict(other), expected)
    assert back.inputs == ("q_joint_0", "q_joint_1")  # Trajectory's default joint names


def test_a_malformed_record_is_a_model_error(data):
    model = InverseDynamics(registry.make("ls")).fit(data[1:])
    model.data_urdf_digest_ = 3
    with pytest.raises(ModelError, match="malformed"):
        model.predict(data[0])


def test_inverse_kinematics_on_trajectories_is_the_fit_on_their_arrays(data):
    config = TrainingConfig(lr_start=1e-2, max_epochs=3)
    on_trajectories = InverseKinematics(robot=ROBOT, config=config).fit(data[1:])
    q = np.vstack([t.q for t in data[1:]])
    pose = np.vstack([t.pose for t in data[1:]])
    held = split(q, pose, (0.9, 0.1, 0.0), seed=0)
    on_arrays = InverseKinematics(robot=ROBOT, config=config)
    on_arrays.fit(*held["train"], held["validation"])
    np.testing.assert_array_equal(on_trajectories.predict(data[0]), on_arrays.predict(data[0]))
    assert on_arrays.fitted_for == FittedFor(None, None, data[0].joint_names, None)
    with pytest.raises(ModelError, match=r"\['hip', 'knee'\].*robot 'planar-2r'"):
        InverseKinematics(robot=ROBOT, config=config).fit(
            replace(data[1], joint_names=("hip", "knee"))
        )


def test_an_inverse_dynamics_model_is_what_a_controller_takes(fitted):
    for kind in ("inverse-dynamics", "residual-inverse-dynamics", "rigid-body-dynamics"):
        assert isinstance(fitted[kind], InverseDynamicsLike)

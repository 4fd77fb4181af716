"""The regression benchmark: cells, records, tables, figures; learners and physics models."""

from __future__ import annotations

import json

import pytest

from robomodel.bench.engine import run
from robomodel.bench.studies.regression import RegressionSpec, RegressionStudy, make_learner
from robomodel.errors import ConfigError

SMALL = dict(
    datasets=("simulate:planar-2r",),
    folds=(0,),
    simulate_trajectories=3,
    simulate_duration=4.0,
)


def test_batch_records_and_the_physics_models(tmp_path):
    spec = RegressionSpec(learners=("ls", "rbd", "residual:ls"), **SMALL)
    summary = run(RegressionStudy(spec), tmp_path, show_progress=False)
    assert not summary.failed
    mean = {
        r["learner"]: r["value"]
        for r in summary.records
        if r["metric"] == "nmse" and "joint" not in r
    }
    assert mean["rbd"] < 1e-2 < mean["ls"]  # the identified model explains the torque
    assert mean["residual:ls"] < mean["ls"]
    metrics = {r["metric"] for r in summary.records}
    assert {"nmse", "fit_seconds", "predict_seconds_per_sample"} <= metrics
    joints = {r.get("joint") for r in summary.records if r["metric"] == "nmse"}
    assert {"joint1", "joint2"} <= joints
    table = (tmp_path / "results.md").read_text()
    assert "| rbd |" in table and "/ LS" in table
    assert (tmp_path / "simulate-planar-2r_inverse-dynamics_batch_trajectory.png").exists()
    assert json.loads((tmp_path / "results.json").read_text())


def test_online_learning_curve_improves_with_samples(tmp_path):
    spec = RegressionSpec(
        learners=("rls",),
        protocol="online",
        split="random",
        online_checkpoints=(30, 300, 800),
        **SMALL,
    )
    summary = run(RegressionStudy(spec), tmp_path, show_progress=False)
    curve = {r["n_train"]: r["value"] for r in summary.records if r["metric"] == "nmse"}
    assert curve[800] < curve[30]
    assert any(r["metric"] == "update_seconds" for r in summary.records)


def test_kinematics_tasks_run(tmp_path):
    for task in ("forward-kinematics", "velocity-kinematics"):
        spec = RegressionSpec(task=task, learners=("ls",), **SMALL)
        summary = run(RegressionStudy(spec), tmp_path / task, show_progress=False)
        assert not summary.failed, summary.failed
        # The planar hand stays in its plane: z has no variance and no record.
        assert {r["joint"] for r in summary.records if "joint" in r} == {"x", "y"}


def test_names_are_checked():
    with pytest.raises(ConfigError, match="unknown learner"):
        RegressionSpec(learners=("magic",))
    with pytest.raises(ConfigError, match="inverse dynamics only"):
        RegressionSpec(task="forward-kinematics", learners=("rbd",))
    with pytest.raises(ConfigError, match="unknown learner"):
        make_learner("residual:ls")


def test_random_split_holds_out_a_fifth_of_every_trajectory():
    from robomodel.bench.studies.regression import _random_split, load_data

    data = load_data("simulate:planar-2r", 3, 4.0, 0)
    train, test = _random_split(data, 0, 0)
    assert test.n_samples == sum(t.n_samples // 5 for t in data)
    assert sum(t.n_samples for t in train) + test.n_samples == data.n_samples
    # No sample is on both sides (rows are unique: a babbling arm never repeats a state).
    seen = {tuple(row) for t in train for row in t.q}
    assert not any(tuple(row) in seen for row in test.q)
    other, _ = _random_split(data, 1, 0)
    assert other[0].n_samples == train[0].n_samples and not (other[0].q == train[0].q).all()


@pytest.mark.parametrize("learner", ["lwr", "residual:lwr"])
def test_local_fields_see_the_joint_positions_unless_told(learner):
    from robomodel.bench.studies.regression import _model, load_data

    data = load_data("simulate:planar-2r", 2, 2.0, 0)

    def field_columns(params):
        spec = RegressionSpec(learners=(learner,), learner_params={learner: params}, **SMALL)
        model = _model(spec, learner, data).fit(list(data))
        core = model.learner_.regressor_.steps[-1][1]
        return core.field_columns_.tolist()

    assert field_columns({"n_fields": 5}) == [0, 1]  # q of the 2R; inputs are q, dq, ddq
    assert field_columns({"n_fields": 5, "field_columns": None}) == list(range(6))


def test_the_robot_override_names_the_nominal_model_of_the_physics_models(tmp_path):
    import shutil

    from robomodel.bench.studies.regression import _model, load_data
    from robomodel.robots import urdf_path

    plain = RegressionSpec(learners=("rbd",), **SMALL)
    assert "robot" not in plain.to_dict()  # a spec without one is the spec of before
    data = load_data("simulate:planar-2r", 3, 4.0, 0)
    assert _model(plain, "rbd", data).robot == "planar-2r"  # the data's robot
    path = tmp_path / "arm.urdf"
    shutil.copy(urdf_path("ur_description/urdf/ur5_robot.urdf"), path)
    spec = RegressionSpec(learners=("rbd", "residual:ls"), robot=str(path), **SMALL)
    assert spec.to_dict()["robot"] == str(path)
    assert _model(spec, "rbd", data).robot == str(path)
    assert _model(spec, "residual:ls", data).robot == str(path)
    study = RegressionStudy(spec)
    cell = study.cells()[0]
    before = study.cell_inputs(cell)
    assert before["robot"] == str(path) and len(before["robot_sha256"]) == 64
    path.write_text(path.read_text().replace("ur5", "ur5b"))  # other content, other cells
    assert study.cell_inputs(cell)["robot_sha256"] != before["robot_sha256"]
    with pytest.raises(ConfigError):
        RegressionSpec(robot="", **SMALL)

"""fit, predict and evaluate for every task, on a robot given by a URDF path (the UR10 of
example-robot-data, which the registry does not name): a user's own arm, end to end."""

import json
import shutil
import subprocess
import sys
from dataclasses import replace

import numpy as np
import pytest
from typer.testing import CliRunner

import robomodel
from robomodel import collect, robots
from robomodel.cli import app
from robomodel.data import TrajectorySet, read, write

runner = CliRunner()


def _run(args):
    return runner.invoke(app, [str(a) for a in args], env={"COLUMNS": "200"})


def _ok(args):
    result = _run(args)
    assert result.exit_code == 0, result.output
    return result


@pytest.fixture(scope="module")
def arm(tmp_path_factory):
    """A UR10 URDF under a user's name, and short train and test logs of it."""
    folder = tmp_path_factory.mktemp("arm")
    urdf = folder / "my_arm.urdf"
    shutil.copy(robots.urdf_path("ur_description/urdf/ur10_robot.urdf"), urdf)
    robot = robots.resolve(str(urdf))
    for name, seed in (("train", 0), ("test", 1)):
        data = collect.generate(
            "sines", robot, n_trajectories=2, rate_hz=100, seed=seed, duration=3
        )
        write(data, folder / f"{name}.npz")
    write(collect.fk_samples(robot, 600, 0), folder / "poses.npz")
    return folder, urdf


CASES = [
    ("forward-dynamics", "linear", "train.npz", "test.npz", "rollout_nmse_position"),
    ("inverse-dynamics", "rbd", "train.npz", "test.npz", "torque_rms_nm"),
    ("inverse-dynamics", "residual:ridge", "train.npz", "test.npz", "torque_rms_nm"),
    ("forward-kinematics", "ridge", "train.npz", "test.npz", "position_error_m_mean"),
    ("velocity-kinematics", "ridge", "train.npz", "test.npz", "velocity_rms_m_s"),
    ("inverse-kinematics", "simple-mlp", "poses.npz", "poses.npz", "success_rate"),
]


@pytest.mark.parametrize(("task", "learner", "train", "test", "measure"), CASES)
def test_each_task_fits_saves_reloads_predicts_and_evaluates(
    arm, task, learner, train, test, measure
):
    folder, urdf = arm
    model = folder / f"{task}-{learner.replace(':', '-')}.npz"
    params = ["--params", "{max_epochs: 2}"] if task == "inverse-kinematics" else []
    fit = _ok(
        [
            "fit",
            "--task",
            task,
            "--learner",
            learner,
            "--data",
            folder / train,
            "--robot",
            urdf,
            "--save",
            model,
            *params,
        ]
    )
    assert "saved" in fit.output
    predictions = folder / f"{model.stem}-predicted.csv"
    _ok(["predict", "--model", model, "--data", folder / test, "--out", predictions])
    assert predictions.stat().st_size > 0
    scores = folder / f"{model.stem}.json"
    _ok(["evaluate", "--model", model, "--data", folder / test, "--out", scores])
    report = json.loads(scores.read_text())
    assert report["task"] == task
    assert measure in report["mean"]
    value = report["mean"][measure]
    assert value is None or isinstance(value, float | str)
    assert len(report["trajectories"]) == len(read(folder / test))


def test_a_model_of_a_urdf_reloads_bit_identically_in_a_fresh_process_without_the_file(
    arm, tmp_path
):
    folder, urdf = arm
    own = tmp_path / "gone.urdf"
    shutil.copy(urdf, own)
    train = read(folder / "train.npz")
    labelled = tmp_path / "train.npz"
    write(TrajectorySet([replace(t, robot=str(own)) for t in train]), labelled)
    model = tmp_path / "residual.npz"
    _ok(
        [
            "fit",
            "--task",
            "inverse-dynamics",
            "--learner",
            "residual:ridge",
            "--data",
            labelled,
            "--save",
            model,
        ]
    )
    here = robomodel.load(model).predict(read(labelled)[0])
    own.unlink()  # the URDF is gone: the model carries its text
    code = (
        "import sys, numpy as np, robomodel\n"
        "from robomodel.data import read\n"
        "m = robomodel.load(sys.argv[1])\n"
        "np.save(sys.argv[3], m.predict(read(sys.argv[2])[0]))\n"
    )
    out = tmp_path / "there.npy"
    subprocess.run([sys.executable, "-c", code, model, labelled, out], check=True)
    assert np.array_equal(np.load(out), here)


@pytest.mark.parametrize(
    "command",
    [
        ["fit", "--task", "inverse-dynamics", "--learner", "rbd", "--data", "{data}"],
        ["bench", "regression", "--data", "{data}", "--learners", "rbd"],
        ["bench", "ik-bench", "--poses", "5"],
    ],
)
def test_an_unknown_robot_is_refused_before_any_work(arm, tmp_path, command):
    folder, _ = arm
    out = tmp_path / "out"
    where = ["--save", out] if command[0] == "fit" else ["--out", out]
    args = [str(a).format(data=folder / "train.npz") for a in command]
    result = _run([*args, "--robot", "no-such-arm", *where])
    assert result.exit_code == 1, result.output
    assert "unknown robot 'no-such-arm'" in result.output
    assert not out.exists()


def test_joints_name_a_logs_columns_by_the_urdfs_joints(arm, tmp_path):
    folder, urdf = arm
    log = tmp_path / "log.csv"
    train = read(folder / "train.npz")
    anonymous = [replace(t, joint_names=tuple(str(j) for j in range(6)), robot=None) for t in train]
    write(TrajectorySet(anonymous), log)
    model = tmp_path / "rbd.npz"
    base = ["fit", "--task", "inverse-dynamics", "--learner", "rbd", "--data", log]
    refused = _run([*base, "--robot", urdf, "--save", model])
    assert refused.exit_code == 1 and "0" in refused.output
    joints = ",".join(robots.resolve(str(urdf)).joint_names)
    _ok([*base, "--robot", urdf, "--joints", joints, "--save", model])
    assert robomodel.load(model).fitted_for.joint_names == tuple(joints.split(","))


def test_evaluate_tracking_puts_the_closed_loop_beside_the_offline_scores(arm, tmp_path):
    folder, _urdf = arm
    model = tmp_path / "rbd.npz"
    _ok(
        [
            "fit",
            "--task",
            "inverse-dynamics",
            "--learner",
            "rbd",
            "--data",
            folder / "train.npz",
            "--save",
            model,
        ]
    )
    scores = tmp_path / "scores.json"
    args = ["evaluate", "--model", model, "--data", folder / "test.npz", "--control", "tracking"]
    result = _ok([*args, "--references", 1, "--duration", 1, "--out", scores])
    assert "closed loop" in result.output and "torque RMS" in result.output
    loop = {row["controller"]: row for row in json.loads(scores.read_text())["tracking"]}
    assert set(loop) == {"learned", "urdf", "pd"}
    # The identified rigid body with friction tracks better than PD without a model.
    assert loop["learned"]["joint_rms_rad"] < loop["pd"]["joint_rms_rad"]

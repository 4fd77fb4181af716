"""Every robot option takes a registry name or a URDF path: end to end on the UR10's URDF.

example-robot-data ships the UR10, which robomodel's registry does not name: a user's own
robot. Sizes are the smallest that exercise each command.
"""

import json
import shutil

import numpy as np
import pytest
from typer.testing import CliRunner

from robomodel.cli import app
from robomodel.data import read
from robomodel.robots import urdf_path

runner = CliRunner()


@pytest.fixture
def ur10(tmp_path):
    path = tmp_path / "ur10.urdf"
    shutil.copy(urdf_path("ur_description/urdf/ur10_robot.urdf"), path)
    return path


def _ok(args):
    result = runner.invoke(app, [str(a) for a in args], env={"COLUMNS": "200"})
    assert result.exit_code == 0, result.output
    return result


def test_data_generate_then_regression_with_the_urdf_as_the_nominal_model(ur10, tmp_path):
    data = tmp_path / "d.npz"
    _ok(
        [
            "data",
            "generate",
            "babbling",
            "--robot",
            ur10,
            "--trajectories",
            "3",
            "--duration",
            "1",
            "--rate",
            "50",
            "--out",
            data,
            "--quiet",
        ]
    )
    trajs = read(data)
    assert trajs.robot == str(ur10) and trajs.n_joints == 6
    out = tmp_path / "reg"
    _ok(
        [
            "bench",
            "regression",
            "--data",
            data,
            "--robot",
            ur10,
            "--learners",
            "ls,rbd,residual:lwpr",
            "--folds",
            "1",
            "--out",
            out,
            "--quiet",
        ]
    )
    records = json.loads((out / "results.json").read_text())
    nmse = {r["learner"]: r["value"] for r in records if r["metric"] == "nmse" and "joint" not in r}
    assert set(nmse) == {"ls", "rbd", "residual:lwpr"}
    assert nmse["rbd"] < nmse["ls"]  # the URDF's rigid body explains the torque


def test_data_generate_takes_the_joints_and_the_end_effector(ur10, tmp_path):
    out = tmp_path / "fk.npz"
    joints = "shoulder_pan_joint,shoulder_lift_joint,elbow_joint"
    _ok(
        [
            "data",
            "generate",
            "fk-samples",
            "--robot",
            ur10,
            "--joints",
            joints,
            "--end-effector",
            "forearm_link",
            "--samples",
            "20",
            "--out",
            out,
        ]
    )
    traj = read(out)[0]
    assert traj.joint_names == tuple(joints.split(",")) and traj.pose.shape == (20, 7)


def test_control_bench_tracking_on_the_urdf(ur10, tmp_path):
    out = tmp_path / "trk"
    _ok(
        [
            "control",
            "bench",
            "tracking",
            "--robot",
            ur10,
            "--duration",
            "0.05",
            "--controllers",
            "pd,ct-true",
            "--out",
            out,
        ]
    )
    records = json.loads((out / "results.json").read_text())
    errors = [r["value"] for r in records if r["metric"] == "integrated_error"]
    assert errors and np.all(np.isfinite(errors))
    assert {r["arm"] for r in records} == {str(ur10)}


def test_control_bench_rmrc_on_the_urdf(ur10, tmp_path):
    out = tmp_path / "rmrc"
    _ok(
        [
            "control",
            "bench",
            "rmrc",
            "--robot",
            ur10,
            "--goals",
            "1",
            "--redundancy-goals",
            "0",
            "--trajectories",
            "2",
            "--trajectory-duration",
            "2",
            "--duration",
            "0.3",
            "--movement-time",
            "0.2",
            "--practice",
            "0",
            "--controllers",
            "true,learned",
            "--jacobian",
            "lwpr",
            "--dynamics",
            "rbd",
            "--quiet",
            "--out",
            out,
        ]
    )
    records = json.loads((out / "results.json").read_text())
    finals = [r["value"] for r in records if r["metric"] == "final_error_m"]
    assert len(finals) == 2 and np.all(np.isfinite(finals))


def test_robots_show_a_urdf(ur10):
    shown = _ok(["robots", "show", ur10])
    assert "shoulder_pan_joint" in shown.output and "tool0" in shown.output


def test_the_old_arm_option_is_a_hidden_alias(tmp_path):
    help_text = _ok(["control", "bench", "tracking", "--help"]).output
    assert "--robot" in help_text and "--arm" not in help_text
    assert "path to a URDF" in " ".join(help_text.split())
    both = runner.invoke(
        app, ["control", "bench", "tracking", "--arm", "planar-2r", "--robot", "planar-3r"]
    )
    assert both.exit_code == 1 and "old name of --robot" in both.output


def test_a_bad_urdf_is_a_one_line_named_error(tmp_path):
    bad = tmp_path / "bad.urdf"
    bad.write_text("<robot name='x'></robot>")
    result = runner.invoke(
        app, ["data", "generate", "babbling", "--robot", str(bad), "--out", str(tmp_path / "d.npz")]
    )
    assert result.exit_code == 1 and "bad.urdf: not a URDF" in result.output
    assert "Traceback" not in result.output

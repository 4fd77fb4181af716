"""A plain NumPy log (``np.savez(path, t=..., q=..., dq=..., tau=...)``) reads as trajectories."""

from __future__ import annotations

import json

import numpy as np
import pytest
from typer.testing import CliRunner

from robomodel.cli import app
from robomodel.data import read, read_npz, write_npz
from robomodel.errors import ConfigError, DataError

T, N = 40, 2


def _log(**overrides):
    rng = np.random.default_rng(0)
    arrays = {
        "t": np.arange(T) / 100.0,
        "q": rng.normal(size=(T, N)),
        "dq": rng.normal(size=(T, N)),
        "tau": rng.normal(size=(T, N)),
    }
    arrays.update(overrides)
    return {k: v for k, v in arrays.items() if v is not None}


def _save(tmp_path, **overrides):
    path = tmp_path / "log.npz"
    np.savez(path, **_log(**overrides))
    return path


def test_a_plain_log_is_one_trajectory_with_its_arrays(tmp_path):
    path = _save(tmp_path)
    (traj,) = read_npz(path, robot="ur10")
    arrays = _log()
    for key in ("t", "q", "dq", "tau"):
        np.testing.assert_array_equal(getattr(traj, key), arrays[key])
    assert traj.joint_names == ("joint_0", "joint_1") and traj.robot == "ur10"
    assert read(path)[0].q.tolist() == traj.q.tolist()  # the reader by suffix finds it


def test_names_ids_and_a_rate_instead_of_time(tmp_path):
    ids = np.repeat([7, 3], T // 2)
    path = _save(tmp_path, t=None, trajectory=ids, joint_names=np.array(["shoulder", "elbow"]))
    trajs = read(path, rate_hz=50.0)
    assert [t.meta["trajectory_id"] for t in trajs] == [7, 3]  # by first appearance
    assert trajs[0].joint_names == ("shoulder", "elbow") and trajs[0].rate_hz == 50.0
    np.testing.assert_allclose(trajs[1].t, np.arange(T // 2) / 50.0)
    np.testing.assert_array_equal(trajs[1].q, _log()["q"][T // 2 :])


def test_one_joint_may_be_a_vector(tmp_path):
    (traj,) = read_npz(_save(tmp_path, q=np.zeros(T), dq=np.zeros(T), tau=np.ones(T)))
    assert traj.q.shape == (T, 1)


@pytest.mark.parametrize(
    ("overrides", "field", "message"),
    [
        ({"torque": np.zeros((T, N))}, "torque", "not part of a log"),
        ({"tau": None}, "tau", "needs q, dq and tau"),
        ({"dq": np.zeros((T - 1, N))}, "dq", r"expected \(T, n\) with T = 40"),
        ({"q": np.zeros((T, N), dtype=bool)}, "q", "expected numbers"),
        ({"t": None}, "t", "give the log's rate_hz"),
        ({"trajectory": np.linspace(0, 1, T)}, "trajectory", "not an integer"),
    ],
)
def test_a_bad_log_is_a_named_error(tmp_path, overrides, field, message):
    path = _save(tmp_path, **overrides)
    with pytest.raises(DataError, match=message) as info:
        read_npz(path)
    assert info.value.field == field and str(path) in str(info.value)


def test_a_nan_names_its_row(tmp_path):
    q = _log()["q"].copy()
    q[5, 1] = np.nan
    with pytest.raises(DataError) as info:
        read_npz(_save(tmp_path, q=q))
    assert info.value.field == "q" and info.value.row == 5


def test_options_that_do_not_apply_are_refused(tmp_path):
    with pytest.raises(ConfigError, match="own time 't'"):
        read_npz(_save(tmp_path), rate_hz=100.0)
    archive = tmp_path / "set.npz"
    write_npz(read_npz(_save(tmp_path)), archive)
    for option in ({"rate_hz": 10.0}, {"robot": "ur10"}, {"joint_names": ("a", "b")}):
        with pytest.raises(ConfigError, match="plain NumPy log only"):
            read_npz(archive, **option)
    assert len(read_npz(archive)) == 1


def test_a_plain_log_runs_the_regression_study(tmp_path):
    rng = np.random.default_rng(1)
    q, dq = rng.normal(size=(600, N)), rng.normal(size=(600, N))
    tau = q @ np.array([[1.0, 0.5], [0.0, 2.0]]) + 0.1 * dq
    path = tmp_path / "arm.npz"
    np.savez(path, t=np.arange(600) / 100.0, q=q, dq=dq, tau=tau)
    out = tmp_path / "out"
    args = ["bench", "regression", "--data", str(path), "--learners", "ls", "--split", "random"]
    result = CliRunner().invoke(app, [*args, "--folds", "1", "--quiet", "--out", str(out)])
    assert result.exit_code == 0, result.output
    nmse = [r for r in json.loads((out / "results.json").read_text()) if r["metric"] == "nmse"]
    assert nmse and max(r["value"] for r in nmse) < 0.01  # linear data: LS fits it


def test_fit_takes_a_rate_for_a_log_without_time_and_refuses_it_with_time(tmp_path):
    runner = CliRunner()
    timeless = _save(tmp_path, t=None)
    args = ["fit", "--data", str(timeless), "--learner", "linear", "--rate", "100"]
    result = runner.invoke(app, [*args, "--save", str(tmp_path / "m.npz")], terminal_width=300)
    assert result.exit_code == 0, result.output
    timed = tmp_path / "timed.npz"
    np.savez(timed, **_log())
    args = ["fit", "--data", str(timed), "--learner", "linear", "--rate", "100"]
    refused = runner.invoke(app, [*args, "--save", str(tmp_path / "n.npz")], terminal_width=300)
    assert refused.exit_code == 1 and "its own timing" in refused.output


# -- the robot label travels with a CSV ---------------------------------------------------------


def _labelled(robot="planar-2r"):
    from robomodel.data import Trajectory, TrajectorySet

    arrays = _log()
    trajs = [
        Trajectory(**arrays, joint_names=("a", "b"), robot=robot, name=f"x{i}") for i in range(2)
    ]
    return TrajectorySet(trajs)


def test_a_csv_keeps_the_robot_label(tmp_path):
    from robomodel.data import read_csv, write_csv

    path = tmp_path / "x.csv"
    write_csv(_labelled(), path)
    assert path.read_text().splitlines()[0].startswith("trajectory,robot,t,")
    back = read_csv(path)
    assert [t.robot for t in back] == ["planar-2r", "planar-2r"]
    assert read_csv(path, robot="planar-2r")[0].robot == "planar-2r"
    with pytest.raises(ConfigError, match="names its robot 'planar-2r', not 'ur5'"):
        read_csv(path, robot="ur5")
    write_csv(_labelled(robot=None), path)  # no label: no column, as before
    assert "robot" not in path.read_text().splitlines()[0]


def test_a_robot_column_names_one_robot_per_trajectory(tmp_path):
    from robomodel.data import read_csv, write_csv

    path = tmp_path / "x.csv"
    write_csv(_labelled(), path)
    lines = path.read_text().splitlines()
    lines[3] = lines[3].replace("planar-2r", "ur5", 1)  # data row 2, in trajectory 0
    path.write_text("\n".join(lines) + "\n")
    with pytest.raises(DataError, match="one robot per trajectory") as info:
        read_csv(path)
    assert info.value.field == "robot" and info.value.row == 2

"""The command line: help that teaches, exit codes, output folder."""

import json
import os

import numpy as np
import pytest
from typer.testing import CliRunner

from robomodel.cli import app

runner = CliRunner()


def test_help_teaches():
    result = runner.invoke(app, ["--help"])
    assert result.exit_code == 0
    assert "bench forward-dynamics" in result.output
    result = runner.invoke(app, ["bench", "forward-dynamics", "--help"])
    assert result.exit_code == 0 and "--folds" in result.output and "--seed" in result.output


def test_datasets_lists_both_robots():
    result = runner.invoke(app, ["datasets"])
    assert result.exit_code == 0
    assert "baxter" in result.output and "kuka" in result.output


def test_bench_writes_the_folder(tmp_path):
    args = ["bench", "forward-dynamics", "--dataset", "kuka", "--learners", "linear,persistence"]
    args += ["--protocols", "one-step", "--folds", "2", "--out", str(tmp_path), "--quiet"]
    result = runner.invoke(app, args)
    assert result.exit_code == 0, result.output
    records = json.loads((tmp_path / "results.json").read_text())
    assert {r["fold"] for r in records} == {0, 1}


def test_bad_learner_exits_1_with_a_message(tmp_path):
    args = ["bench", "forward-dynamics", "--learners", "magic", "--out", str(tmp_path)]
    result = runner.invoke(app, args)
    assert result.exit_code == 1
    assert "unknown learner" in result.output


def test_own_data_file_runs_and_a_mat_file_needs_its_rate(tmp_path):
    from robomodel import datasets
    from robomodel.data import write_npz

    own = tmp_path / "arm.npz"
    write_npz(datasets.load("kuka").subset(range(3)), own)
    args = ["bench", "forward-dynamics", "--data", str(own), "--learners", "linear"]
    args += ["--protocols", "one-step", "--out", str(tmp_path / "out"), "--quiet"]
    result = runner.invoke(app, args)
    assert result.exit_code == 0, result.output
    assert len(json.loads((tmp_path / "out" / "results.json").read_text())) == 3 * 16
    from importlib.resources import files

    mat = str(files("robomodel.datasets") / "files" / "KukaDirectDynamics.mat")
    args = ["bench", "forward-dynamics", "--data", mat, "--learners", "linear", "--folds", "1"]
    result = runner.invoke(app, [*args, "--out", str(tmp_path / "m"), "--quiet"])
    assert result.exit_code == 1 and "rate_hz" in result.output


def test_robots_list_and_show():
    result = runner.invoke(app, ["robots", "list"], terminal_width=200)
    assert result.exit_code == 0
    for name in ("tiago-arm", "kuka-iiwa", "planar-2r", "icub-left-arm"):
        assert name in result.output
    result = runner.invoke(app, ["robots", "show", "tiago-arm", "--frames"], terminal_width=200)
    assert result.exit_code == 0
    assert "arm_7_joint" in result.output and "arm_tool_link" in result.output
    assert "2.749" in result.output  # arm_1's upper limit
    result = runner.invoke(app, ["robots", "show", "r2d2"])
    assert result.exit_code == 1 and "unknown robot" in result.output


def test_generate_then_bench_on_the_generated_file(tmp_path):
    out = tmp_path / "sim.npz"
    args = ["data", "generate", "sines", "--robot", "planar-2r", "--trajectories", "3"]
    args += ["--rate", "50", "--duration", "4", "--out", str(out), "--quiet"]
    result = runner.invoke(app, args)
    assert result.exit_code == 0, result.output
    args = ["bench", "forward-dynamics", "--data", str(out), "--learners", "linear,persistence"]
    args += ["--protocols", "one-step,horizons", "--out", str(tmp_path / "fd"), "--quiet"]
    result = runner.invoke(app, args)
    assert result.exit_code == 0, result.output
    records = json.loads((tmp_path / "fd" / "results.json").read_text())
    assert {r["fold"] for r in records} == {0, 1, 2}
    assert any(r["protocol"] == "horizons" for r in records)
    # The figure of a --data file lands in --out, named after the file.
    assert (tmp_path / "fd" / "sim_horizons.png").exists()
    assert not list(tmp_path.glob("*.png"))


def test_generate_fk_samples_as_csv(tmp_path):
    out = tmp_path / "fk.csv"
    args = ["data", "generate", "fk-samples", "--robot", "tiago-arm", "--samples", "300"]
    args += ["--min-height", "0.3", "--out", str(out)]
    result = runner.invoke(app, args)
    assert result.exit_code == 0, result.output
    assert len(out.read_text().splitlines()) == 301


def test_import_a_bag_to_npz(tmp_path):
    from robomodel import datasets
    from robomodel.data import read, write_bag

    data = datasets.load("kuka")[:2]
    bag = tmp_path / "run.bag"
    write_bag(data, bag)
    out = tmp_path / "run.npz"
    result = runner.invoke(app, ["data", "import", str(bag), "--rate", "120", "--out", str(out)])
    assert result.exit_code == 0, result.output
    back = read(out)
    assert len(back) == 2 and back.joint_names == data.joint_names


def test_generate_to_an_unknown_format_exits_1(tmp_path):
    args = ["data", "generate", "sines", "--robot", "planar-2r", "--trajectories", "1"]
    args += ["--duration", "1", "--out", str(tmp_path / "x.parquet"), "--quiet"]
    result = runner.invoke(app, args)
    assert result.exit_code == 1 and "cannot write" in result.output


def test_fit_save_then_predict(tmp_path):
    model = tmp_path / "kuka.npz"
    args = ["fit", "--dataset", "kuka", "--learner", "linear", "--exclude", "0"]
    result = runner.invoke(app, [*args, "--save", str(model)])
    assert result.exit_code == 0, result.output
    out = tmp_path / "pred.npz"
    args = ["predict", "--model", str(model), "--dataset", "kuka", "--out", str(out)]
    result = runner.invoke(app, args, terminal_width=200)
    assert result.exit_code == 0, result.output
    assert "position" in result.output
    from robomodel.data import read

    assert len(read(out)) == 10
    (tmp_path / "bad.npz").write_bytes(b"PK\x03\x04 not really")
    result = runner.invoke(
        app,
        ["predict", "--model", str(tmp_path / "bad.npz"), "--dataset", "kuka"],
        terminal_width=300,
    )
    assert result.exit_code == 1 and "readable robomodel model" in result.output


def test_report_writes_a_page(tmp_path):
    args = ["bench", "forward-dynamics", "--dataset", "kuka", "--learners", "persistence"]
    args += ["--protocols", "one-step", "--folds", "1", "--out", str(tmp_path), "--quiet"]
    assert runner.invoke(app, args).exit_code == 0
    result = runner.invoke(app, ["report", str(tmp_path)])
    assert result.exit_code == 0, result.output
    assert "<table>" in (tmp_path / "report.html").read_text()
    assert runner.invoke(app, ["report", str(tmp_path / "nothing")]).exit_code == 2


def test_import_a_foreign_csv_with_a_column_map(tmp_path):
    log = tmp_path / "log.csv"
    rows = ["stamp,pos1,pos2,vel1,vel2,eff1,eff2"]
    rows += [f"{0.01 * i},{0.1 * i},{-0.1 * i},1,-1,0.5,0.25" for i in range(20)]
    log.write_text("\n".join(rows) + "\n")
    out = tmp_path / "log.npz"
    args = ["data", "import", str(log), "--out", str(out), "--joints", "shoulder,elbow"]
    args += ["--column", "t=stamp", "--column", "q=pos1;pos2", "--column", "dq=vel1;vel2"]
    args += ["--column", "tau=eff1;eff2"]
    result = runner.invoke(app, args)
    assert result.exit_code == 0, result.output
    from robomodel.data import read

    traj = read(out)[0]
    assert traj.joint_names == ("shoulder", "elbow")
    assert traj.q[5].tolist() == pytest.approx([0.5, -0.5])
    bad = runner.invoke(app, ["data", "import", str(log), "--out", str(out), "--column", "q"])
    assert bad.exit_code == 1


def test_import_refuses_a_robot_it_cannot_load_before_reading_the_log(tmp_path):
    log = tmp_path / "log.csv"
    log.write_text("t,q_a,dq_a,tau_a\n0,0,0,0\n0.01,0,0,0\n")
    out = tmp_path / "log.npz"
    for robot in ("ur10", str(tmp_path / "missing.urdf")):
        result = runner.invoke(
            app,
            ["data", "import", str(log), "--robot", robot, "--out", str(out)],
            terminal_width=300,
        )
        assert result.exit_code == 1 and "error:" in result.output, robot
        assert not out.exists()
    ok = runner.invoke(app, ["data", "import", str(log), "--robot", "planar-2r", "--out", str(out)])
    assert ok.exit_code == 0, ok.output
    from robomodel.data import read

    assert read(out)[0].robot == "planar-2r"


def test_control_bench_adaptation_writes_results_and_names_a_bad_arm(tmp_path):
    args = ["control", "bench", "adaptation", "--baseline", "1", "--field", "1", "--after", "1"]
    ok = runner.invoke(app, [*args, "--learner", "rls", "--quiet", "--out", str(tmp_path)])
    assert ok.exit_code == 0, ok.output
    assert (tmp_path / "results.json").exists() and (tmp_path / "results.md").exists()
    bad = runner.invoke(app, [*args, "--arm", "nope", "--out", str(tmp_path / "bad")])
    assert bad.exit_code == 1 and "nope" in bad.output


def test_control_bench_tracking_writes_records_and_the_search_line(tmp_path):
    args = ["control", "bench", "tracking", "--arm", "planar-2r", "--duration", "0.2"]
    args += ["--controllers", "pd,evolution,evolution-half", "--episodes", "4"]
    ok = runner.invoke(app, [*args, "--out", str(tmp_path)])
    assert ok.exit_code == 0, ok.output
    records = json.loads((tmp_path / "results.json").read_text())
    curve = [r for r in records if r["controller"] == "evolution" and r.get("episode") == 3]
    assert curve and all(r["index"] == 0 for r in curve)  # Algorithm 1: one task
    tried = {
        r["metric"]: r["value"]
        for r in records
        if r["controller"] == "evolution-half" and r["metric"].startswith("trials_")
    }
    assert tried["trials_mirror"] == 0 and sum(tried.values()) == 4
    table = (tmp_path / "results.md").read_text()
    assert "evolution's search" in table and "evolution-half's search" in table
    bad = runner.invoke(app, [*args, "--episodes", "magic=3", "--out", str(tmp_path / "b")])
    assert bad.exit_code == 1 and "magic" in bad.output


# -- predict: undefined nMSE, divergence, data the model was not fitted on (issue 23) ------


def _arm(path, *, rate=50.0, robot="arm-2", joints=("shoulder", "elbow"), samples=60, lock=None):
    """Write two small trajectories of a 2-joint arm to ``path`` (.npz or .csv); return it."""
    from robomodel.data import Trajectory, TrajectorySet, write

    rng = np.random.default_rng(0)
    trajs = []
    for k in range(2):
        t = np.arange(samples) / rate
        q = np.column_stack([np.sin((1 + j) * t + k) for j in range(len(joints))])
        dq = np.column_stack([(1 + j) * np.cos((1 + j) * t + k) for j in range(len(joints))])
        if lock is not None:  # a locked joint: constant position, zero velocity
            q[:, lock], dq[:, lock] = 0.3, 0.0
        trajs.append(
            Trajectory(
                t=t,
                q=q,
                dq=dq,
                tau=rng.normal(size=q.shape),
                joint_names=joints,
                rate_hz=rate,
                robot=robot,
                name=f"run{k}",
            )
        )
    write(TrajectorySet(trajs), path)
    return path


def _fit(tmp_path, data, learner="linear"):
    model = tmp_path / f"{learner}.npz"
    result = runner.invoke(
        app, ["fit", "--data", str(data), "--learner", learner, "--save", str(model)]
    )
    assert result.exit_code == 0, result.output
    return model


def _predict(model, data, *extra):
    return runner.invoke(
        app, ["predict", "--model", str(model), "--data", str(data), *extra], terminal_width=250
    )


def _said(result):
    """The output with line wrapping undone (the console wraps at its width)."""
    return " ".join(result.output.split())


def test_predict_reports_a_locked_joint_as_undefined_and_averages_the_others(tmp_path):
    from robomodel.eval import nmse
    from robomodel.saving import load

    model = _fit(tmp_path, _arm(tmp_path / "train.npz"))
    locked = _arm(tmp_path / "locked.npz", lock=1)
    result = _predict(model, locked, "--out", str(tmp_path / "pred.npz"))
    assert result.exit_code == 0, result.output
    said = "trajectory 0: q elbow; dq elbow: constant in the data, nMSE undefined"
    assert said in _said(result) and "trajectory 1: q elbow" in _said(result)
    # The position cell is the mean over the defined joint (shoulder) only.
    from robomodel.data import read

    traj = read(locked)[0]
    states = load(model).predict(traj)
    shoulder = nmse(traj.state[1:, :1], states[:, :1])[0]
    assert f"{shoulder:.3g}" in result.output
    assert len(read(tmp_path / "pred.npz")) == 2


def test_predict_on_a_trajectory_of_one_transition_says_so_and_goes_on(tmp_path):
    from robomodel.data import read

    model = _fit(tmp_path, _arm(tmp_path / "train.npz"))
    short = _arm(tmp_path / "short.npz", samples=2)
    result = _predict(model, short, "--out", str(tmp_path / "pred.npz"))
    assert result.exit_code == 0, result.output
    assert _said(result).count("one transition: nMSE undefined for every joint") == 2
    assert "undefined" in result.output and "not written to --out" in _said(result)
    assert "nothing written" in result.output and not (tmp_path / "pred.npz").exists()
    assert read(short)  # the input is untouched and still readable


def test_a_diverged_rollout_is_recorded_and_its_finite_part_written(tmp_path):
    from robomodel.data import read
    from robomodel.saving import load

    data = _arm(tmp_path / "arm.npz")
    path = _fit(tmp_path, data)
    model = load(path)
    model.learner_.coef_ = np.full_like(model.learner_.coef_, 1e150)  # explodes in 3 steps
    model.save(path)
    states = model.rollout(read(data)[0])
    step = int(np.argmax(~np.isfinite(states).all(axis=1))) + 1
    assert step >= 3
    out = tmp_path / "pred.npz"
    result = _predict(path, data, "--rollout", "--out", str(out))
    assert result.exit_code == 0, result.output
    assert f"diverged at step {step}" in result.output
    assert f"trajectory 0: rollout diverged at step {step} of 59" in result.output
    written = read(out)
    assert [t.n_samples for t in written] == [step - 1] * 2  # the finite part
    assert np.isfinite(written[0].q).all()


def test_predict_refuses_a_kuka_model_on_baxter_data(tmp_path):
    from robomodel import datasets
    from robomodel.data import write_npz

    kuka = tmp_path / "kuka.npz"
    write_npz(datasets.load("kuka")[:1][0].slice(0, 200), kuka)
    model = _fit(tmp_path, kuka)
    args = ["predict", "--model", str(model), "--dataset", "baxter"]
    result = runner.invoke(app, args, terminal_width=300)
    assert result.exit_code == 1
    assert "baxter-left-arm" in result.output and "kuka-iiwa" in result.output
    assert "--allow-mismatch" in result.output


def test_predict_refuses_another_rate_or_other_joints_unless_allowed(tmp_path):
    model = _fit(tmp_path, _arm(tmp_path / "train.npz", rate=50.0))
    fast = _arm(tmp_path / "fast.npz", rate=200.0)
    result = _predict(model, fast)
    assert result.exit_code == 1
    assert "200 Hz" in result.output and "50 Hz" in result.output
    assert _predict(model, _arm(tmp_path / "near.npz", rate=50.2)).exit_code == 0  # within 1 %
    renamed = _arm(tmp_path / "renamed.npz", joints=("hip", "knee"))
    result = _predict(model, renamed)
    assert result.exit_code == 1 and "hip" in result.output and "shoulder" in result.output
    other = _arm(tmp_path / "other.npz", robot="arm-b")
    result = _predict(model, other)
    assert result.exit_code == 1 and "arm-b" in result.output and "arm-2" in result.output
    for data in (fast, renamed, other):
        assert _predict(model, data, "--allow-mismatch").exit_code == 0
    # No label makes a 3-joint arm a 2-joint one.
    three = _arm(tmp_path / "three.npz", joints=("a", "b", "c"))
    result = _predict(model, three, "--allow-mismatch")
    assert result.exit_code == 1 and "3 joints" in result.output


def test_predict_refuses_a_file_that_holds_no_forward_dynamics_model(tmp_path):
    from sklearn.linear_model import LinearRegression

    from robomodel.saving import save

    path = tmp_path / "learner.npz"
    save(LinearRegression().fit(np.eye(3), np.eye(3)), path)
    result = _predict(path, _arm(tmp_path / "arm.npz"))
    assert result.exit_code == 1 and "LinearRegression" in result.output


def test_fit_records_the_robot_in_the_saved_meta(tmp_path):
    from robomodel.saving import read_header

    meta = read_header(_fit(tmp_path, _arm(tmp_path / "arm.npz")))["meta"]
    assert meta["robot"] == "arm-2" and meta["rate_hz"] == 50.0
    assert meta["joint_names"] == ["shoulder", "elbow"]


# -- --rate: only where the file carries no timing ----------------------------------------


def test_rate_is_refused_for_a_file_with_its_own_timing(tmp_path):
    npz = _arm(tmp_path / "arm.npz")
    csv = _arm(tmp_path / "arm.csv")
    for data in (npz, csv):
        args = ["fit", "--data", str(data), "--learner", "persistence", "--rate", "100"]
        result = runner.invoke(app, [*args, "--save", str(tmp_path / "m.npz")], terminal_width=300)
        assert result.exit_code == 1, result.output
        assert "--rate" in result.output and data.name in result.output
        assert "Traceback" not in result.output and not (tmp_path / "m.npz").exists()
    assert "own time column 't'" in result.output
    model = _fit(tmp_path, npz, "persistence")
    result = _predict(model, npz, "--rate", "50")
    assert result.exit_code == 1 and "its own timing" in result.output
    bundled = runner.invoke(
        app, ["predict", "--model", str(model), "--dataset", "kuka", "--rate", "1"]
    )
    assert bundled.exit_code == 1 and "'kuka' has its own rate" in bundled.output
    args = ["bench", "forward-dynamics", "--dataset", "kuka", "--rate", "50"]
    bench = runner.invoke(app, [*args, "--out", str(tmp_path / "b")], terminal_width=300)
    assert bench.exit_code == 1 and "own rates" in bench.output
    assert not (tmp_path / "b").exists()


def test_rate_gives_the_timing_of_a_csv_without_a_time_column(tmp_path):
    csv = _arm(tmp_path / "arm.csv")
    lines = csv.read_text().splitlines()
    column = lines[0].split(",").index("t")
    csv.write_text(
        "\n".join(",".join(c for j, c in enumerate(row.split(",")) if j != column) for row in lines)
    )
    model = _fit(tmp_path, _arm(tmp_path / "arm.npz"), "persistence")
    result = _predict(model, csv, "--rate", "50", "--allow-mismatch")
    assert result.exit_code == 0, result.output
    assert _predict(model, csv).exit_code == 1  # no time and no rate: the reader says so


# -- outputs: every write error is one named line, before any work --------------------------


def _write_commands(tmp_path):
    """(command line without the output path, the output option, its kind) for every
    command that writes; each parses with these arguments alone."""
    model = tmp_path / "model.npz"
    model.write_bytes(b"x")  # --model must exist; the output is checked before it is read
    csv = tmp_path / "log.csv"
    csv.write_text("t,q_a,dq_a,tau_a\n0,0,0,0\n1,1,1,1\n")
    folder = tmp_path / "results"
    folder.mkdir()
    return [
        (["bench", "forward-dynamics", "--dataset", "kuka"], "--out", "folder"),
        (["bench", "regression"], "--out", "folder"),
        (["bench", "cutting-prediction"], "--out", "folder"),
        (["bench", "cutting-control"], "--out", "folder"),
        (["bench", "ik-study"], "--out", "folder"),
        (["control", "bench", "rmrc"], "--out", "folder"),
        (["control", "bench", "adaptation"], "--out", "folder"),
        (["control", "bench", "tracking"], "--out", "folder"),
        (["ik", "preprocess", str(csv)], "--out", "folder"),
        (["ik", "configs"], "--out", "folder"),
        (["ik", "bench"], "--out", "folder"),
        (["data", "generate", "sines", "--robot", "planar-2r"], "--out", "file"),
        (["data", "import", str(csv)], "--out", "file"),
        (["fit", "--learner", "linear", "--dataset", "kuka"], "--save", "file"),
        (["predict", "--model", str(model), "--dataset", "kuka"], "--out", "file"),
        (["report", str(folder)], "--out", "file"),
        (["tune", "--learner", "linear"], "--out", "file"),
        (["ik", "generate"], "--out", "file"),
        (["ik", "train"], "--save", "file"),
        (["ik", "train", "--save", str(tmp_path / "m.npz")], "--log", "file"),
        (["ik", "solve", "--pose", "0.5,0,0.8,0,0,0,1"], "--out", "file"),
    ]


def test_every_output_of_the_wrong_kind_is_one_named_error(tmp_path):
    a_file = tmp_path / "notes.txt"
    a_file.write_text("not a folder")
    a_folder = tmp_path / "a-folder"
    a_folder.mkdir()
    for args, option, kind in _write_commands(tmp_path):
        wrong, said = (a_file, "is a file") if kind == "folder" else (a_folder, "is a folder")
        result = runner.invoke(app, [*args, option, str(wrong)], terminal_width=300)
        assert result.exit_code == 1, (args, result.output)
        assert f"{option} {wrong}: {said}" in result.output, (args, result.output)
        # Under a regular file nothing can be created: named too.
        below = a_file / "sub" / ("out" if kind == "folder" else "out.npz")
        result = runner.invoke(app, [*args, option, str(below)], terminal_width=300)
        assert result.exit_code == 1, (args, result.output)
        assert f"cannot be created, {a_file} is a file" in result.output, (args, result.output)
        assert "Traceback" not in result.output
    assert a_file.read_text() == "not a folder" and not list(a_folder.iterdir())


@pytest.mark.skipif(
    not hasattr(os, "geteuid") or os.geteuid() == 0, reason="root writes read-only folders"
)
def test_a_read_only_output_folder_is_named(tmp_path):
    locked = tmp_path / "locked"
    locked.mkdir()
    locked.chmod(0o500)
    try:
        args = ["bench", "forward-dynamics", "--dataset", "kuka", "--out", str(locked)]
        result = runner.invoke(app, args, terminal_width=300)
        assert result.exit_code == 1 and "not writable" in result.output
        args = ["fit", "--learner", "linear", "--dataset", "kuka", "--save"]
        result = runner.invoke(app, [*args, str(locked / "m.npz")], terminal_width=300)
        assert result.exit_code == 1 and f"{locked} is not writable" in result.output
    finally:
        locked.chmod(0o700)


def test_an_os_error_while_writing_is_one_line_naming_the_path(tmp_path, monkeypatch):
    import robomodel.data

    data = _arm(tmp_path / "arm.npz")
    model = _fit(tmp_path, data, "persistence")
    out = tmp_path / "pred.npz"

    def refuse(trajs, path):
        raise PermissionError(13, "Permission denied", str(path))

    monkeypatch.setattr(robomodel.data, "write", refuse)
    result = _predict(model, data, "--out", str(out))
    assert result.exit_code == 1
    assert f"cannot write {out} (--out {out}): Permission denied" in result.output
    assert "Traceback" not in result.output


def test_writes_names_an_os_error_outside_the_outputs_and_passes_results_through(tmp_path):
    import typer

    from robomodel.cli._common import writes

    @writes(out="file")
    def command(out=None, source=None):
        if source is not None:
            raise FileNotFoundError(2, "No such file or directory", str(source))
        return "done"

    assert command(out=tmp_path / "x.csv") == "done"
    with pytest.raises(typer.Exit) as exit_:
        command(out=tmp_path / "x.csv", source=tmp_path / "in.csv")
    assert exit_.value.exit_code == 1
    from robomodel.cli._common import os_error_message

    out = {"--out": tmp_path / "x.csv"}
    inside = OSError(28, "No space left on device", str(tmp_path / ".x.csv.1a2b.tmp"))
    said = os_error_message(inside, out)
    assert said == f"cannot write {tmp_path / '.x.csv.1a2b.tmp'} (--out {out['--out']}): " + (
        "No space left on device"
    )
    elsewhere = PermissionError(13, "Permission denied", str(tmp_path / "in.csv"))
    assert (
        os_error_message(elsewhere, out) == f"cannot use {tmp_path / 'in.csv'}: Permission denied"
    )
    assert os_error_message(BrokenPipeError(32, "Broken pipe"), out) == (
        "Broken pipe (BrokenPipeError)"
    )


# -- parameters: list options, indices, seeds, folds, specs (each a named error) --------------


def _fails_naming(args, *words, code=1):
    result = runner.invoke(app, args)
    assert result.exit_code == code, result.output
    assert "Traceback" not in result.output
    for word in words:
        assert word in result.output, result.output
    return result.output


@pytest.mark.parametrize(
    ("args", "words"),
    [
        (["bench", "forward-dynamics", "--learners", ","], ["--learners", "empty item"]),
        (["bench", "forward-dynamics", "--learners", "linear,"], ["--learners", "empty item"]),
        (["bench", "forward-dynamics", "--learners", "linear,linear"], ["more than once"]),
        (["bench", "forward-dynamics", "--learners", "residual:magic"], ["--learners"]),
        (["bench", "forward-dynamics", "--protocols", "vibes"], ["--protocols", "one-step"]),
        (["bench", "regression", "--learners", "ls,,rbd"], ["--learners", "empty item"]),
        (["bench", "ik-study", "--tables", "encoding,nope"], ["--tables", "classic"]),
        (["control", "bench", "rmrc", "--goal-sets", "near,farther"], ["--goal-sets", "far"]),
        (["control", "bench", "tracking", "--controllers", "pd,magic"], ["--controllers"]),
        (["bench", "cutting-prediction", "--models", "knn,,gp"], ["--models", "empty item"]),
    ],
)
def test_list_options_refuse_empty_repeated_and_unknown_items(tmp_path, args, words):
    """`--learners ,` once ran every learner; now each bad list is a one-line named error."""
    output = _fails_naming([*args, "--out", str(tmp_path / "out")], *words)
    assert not (tmp_path / "out").exists()  # refused before any work
    assert output.count("error:") == 1 and len(output.strip().splitlines()) <= 2


@pytest.mark.parametrize("index", ["99", "-1", "10", "x", "1,1"])
def test_fit_exclude_is_checked_against_the_data(tmp_path, index):
    """`--exclude 99` and `--exclude -1` were ignored; kuka has 10 trajectories."""
    args = ["fit", "--dataset", "kuka", "--learner", "linear", "--exclude", index]
    output = _fails_naming([*args, "--save", str(tmp_path / "m.npz")], "--exclude")
    if index.lstrip("-").isdigit():
        assert "10 trajectories" in output
    assert not (tmp_path / "m.npz").exists()


@pytest.mark.parametrize(
    "args",
    [
        ["bench", "forward-dynamics", "--seed", "-1"],
        ["bench", "regression", "--seed", "-1"],
        ["bench", "ik-study", "--seed", "-1"],
        ["fit", "--dataset", "kuka", "--learner", "linear", "--seed", "-1"],
        ["control", "bench", "rmrc", "--seed", "-1"],
        ["bench", "forward-dynamics", "--seed", str(2**32)],
    ],
)
def test_a_negative_or_huge_seed_is_a_usage_error_naming_seed(tmp_path, args):
    out = ["--save", str(tmp_path / "m.npz")] if args[0] == "fit" else ["--out", str(tmp_path)]
    _fails_naming([*args, *out], "--seed", code=2)


def test_jobs_must_be_at_least_one(tmp_path):
    _fails_naming(["bench", "regression", "--jobs", "0", "--out", str(tmp_path)], "--jobs", code=2)


def test_regression_folds_0_runs_every_fold_as_its_help_says(tmp_path):
    from robomodel import collect
    from robomodel.data import write_npz

    data = tmp_path / "arm.npz"
    write_npz(collect.babbling("planar-2r", 3, 50.0, seed=0, duration=2.0), data)
    args = ["bench", "regression", "--data", str(data), "--learners", "ls", "--folds", "0"]
    result = runner.invoke(app, [*args, "--out", str(tmp_path / "out"), "--quiet"])
    assert result.exit_code == 0, result.output
    records = json.loads((tmp_path / "out" / "results.json").read_text())
    assert {r["fold"] for r in records} == {0, 1, 2}


@pytest.mark.parametrize(
    ("text", "words"),
    [
        ("forward-dynamics:\n  seed: abc\n", ["field 'seed': 'abc' is not of type 'integer'"]),
        ("learners: linear\n", ["field 'learners'", "expected a list"]),
        ("learnrs: [linear]\n", ["unknown setting(s) 'learnrs'", "allowed:"]),
        ("seed: 1\nseed: 2\n", ["repeated key 'seed'"]),
    ],
)
def test_a_bad_spec_file_is_one_line_naming_the_file_and_the_field(tmp_path, text, words):
    spec, save = tmp_path / "spec.yaml", str(tmp_path / "m.npz")
    spec.write_text(text)
    for args in (
        ["bench", "forward-dynamics", "--spec", str(spec), "--out", str(tmp_path / "out")],
        ["fit", "--dataset", "kuka", "--learner", "linear", "--spec", str(spec), "--save", save],
        ["tune", "--learner", "lwbr", "--spec", str(spec), "--out", str(tmp_path / "t.yaml")],
    ):
        output = _fails_naming(args, "spec.yaml", *words)
        assert output.count("error:") == 1


def test_fuzz_check_output_refuses_exactly_what_cannot_be_written():
    """check_output passes a path exactly when it can then be created as that kind (as any
    user who may write the folders), and changes nothing itself."""
    import tempfile
    from pathlib import Path

    from hypothesis import given
    from hypothesis import strategies as st

    from robomodel.cli._common import check_output
    from robomodel.errors import ConfigError

    @given(
        parts=st.lists(
            st.sampled_from(["f", "d", "e", "g", "new", "x.npz"]), min_size=1, max_size=4
        ),
        kind=st.sampled_from(["file", "folder"]),
    )
    def check(parts, kind):
        with tempfile.TemporaryDirectory() as tmp:
            root = Path(tmp)
            (root / "d" / "e").mkdir(parents=True)
            (root / "f").write_text("f")
            (root / "d" / "g").write_text("g")
            before = sorted(p.relative_to(root) for p in root.rglob("*"))
            path = root.joinpath(*parts)
            try:
                check_output(path, kind)
                refused = None
            except ConfigError as error:
                refused = error
            assert sorted(p.relative_to(root) for p in root.rglob("*")) == before
            try:
                if kind == "folder":
                    path.mkdir(parents=True, exist_ok=True)
                else:
                    path.parent.mkdir(parents=True, exist_ok=True)
                    path.write_bytes(b"")
                created = True
            except OSError:
                created = False
            assert created == (refused is None), (parts, kind, refused)

    check()


def test_the_list_parsers_keep_order_and_read_placeholders():
    from robomodel.cli._common import indices, names
    from robomodel.errors import ConfigError

    choices = ("pd", "ct-true", "fel:LEARNER")
    assert names(" fel:lwpr , pd ", "--controllers", choices) == ("fel:lwpr", "pd")
    assert names("  ", "--controllers", choices) == ()  # empty: the option's default
    with pytest.raises(ConfigError, match="unknown controller 'fel:'"):
        names("fel:", "--controllers", choices, what="controller")
    with pytest.raises(ConfigError, match=r"--learners 'x': no x"):
        names("x", "--learners", check=lambda n: (_ for _ in ()).throw(ConfigError("no x")))
    assert indices("3,0", "--exclude", 4) == (3, 0)
    with pytest.raises(ConfigError, match="--exclude 4: no such index; the data have 4"):
        indices("4", "--exclude", 4)


def test_import_refuses_a_rate_for_a_csv_with_its_own_time_column(tmp_path):
    log = tmp_path / "log.csv"
    log.write_text("t,q_a,dq_a,tau_a\n0,0,0,0\n0.01,1,1,1\n0.02,2,1,1\n")
    out = tmp_path / "log.npz"
    result = runner.invoke(app, ["data", "import", str(log), "--rate", "50", "--out", str(out)])
    assert result.exit_code == 1 and "log.csv has its own time column" in result.output
    assert not out.exists()
    untimed = tmp_path / "untimed.csv"
    untimed.write_text("q_a,dq_a,tau_a\n0,0,0\n1,1,1\n2,1,1\n")
    args = ["data", "import", str(untimed), "--rate", "50", "--out", str(out)]
    assert runner.invoke(app, args).exit_code == 0
    from robomodel.data import read

    assert read(out)[0].t.tolist() == pytest.approx([0.0, 0.02, 0.04])

"""The command line: help that teaches, exit codes, output folder."""

import json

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

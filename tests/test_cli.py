"""The command line: help that teaches, exit codes, output folder."""

import json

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

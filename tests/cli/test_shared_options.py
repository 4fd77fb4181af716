"""The shared options do what their one help text says, in every command that has them:
the engine's options reach the engine, old spellings still work for one release, and bad
input is one named line (never a traceback)."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import pytest
from typer.testing import CliRunner

from robomodel.bench.engine import RunSummary
from robomodel.cli import app

runner = CliRunner()

ENGINE_ARGS = ["--engine", "ray", "--address", "ray://head:10001", "--jobs", "3"]
ENGINE_ARGS += ["--no-resume", "--fail-fast", "--quiet"]
ENGINE_KWARGS = {"engine": "ray", "address": "ray://head:10001", "jobs": 3, "resume": False}
ENGINE_KWARGS |= {"fail_fast": True, "show_progress": False}


def _fake_run(calls: list[dict[str, Any]]) -> Any:
    """A stand-in for the engine: records what it was given, writes the report it would."""

    def run(study: Any, out: Path, *args: Any, **kwargs: Any) -> RunSummary:
        calls.append({"study": study, "out": Path(out), **kwargs})
        Path(out).mkdir(parents=True, exist_ok=True)
        (Path(out) / "results.md").write_text("# results\n")
        return RunSummary(records=[])

    return run


@pytest.mark.parametrize(
    ("args", "target"),
    [
        (["bench", "regression", "--dataset", "kuka"], "robomodel.bench.engine.run"),
        (["bench", "ik-study", "--tables", "encoding"], "robomodel.bench.engine.run"),
        (["bench", "forward-dynamics", "--dataset", "kuka"], "robomodel.bench.engine.run"),
    ],
)
def test_the_engine_options_reach_the_engine(tmp_path, monkeypatch, args, target):
    calls: list[dict[str, Any]] = []
    monkeypatch.setattr(target, _fake_run(calls))
    result = runner.invoke(app, [*args, *ENGINE_ARGS, "--out", str(tmp_path)])
    assert result.exit_code == 0, result.output
    (call,) = calls
    assert {k: call.get(k) for k in ENGINE_KWARGS} == ENGINE_KWARGS
    assert call["out"] == tmp_path


def test_a_benchmark_writes_under_results_by_default(tmp_path, monkeypatch):
    calls: list[dict[str, Any]] = []
    monkeypatch.setattr("robomodel.bench.engine.run", _fake_run(calls))
    monkeypatch.chdir(tmp_path)
    result = runner.invoke(app, ["bench", "ik-study", "--tables", "encoding", "--quiet"])
    assert result.exit_code == 0, result.output
    assert calls[0]["out"] == Path("results/ik-study")


def test_folds_0_runs_every_fold_in_forward_dynamics_as_in_regression(tmp_path, monkeypatch):
    calls: list[dict[str, Any]] = []
    monkeypatch.setattr("robomodel.bench.engine.run", _fake_run(calls))
    args = ["bench", "forward-dynamics", "--dataset", "kuka", "--out", str(tmp_path)]
    for folds, expected in (("0", None), ("2", (0, 1))):
        result = runner.invoke(app, [*args, "--folds", folds, "--quiet"])
        assert result.exit_code == 0, result.output
        assert calls.pop()["study"].spec.folds == expected  # None: every trajectory once


# -- old spellings: hidden, still accepted for one release, with a note ----------------------


def test_ik_bench_workers_is_the_old_name_of_solver_processes(tmp_path, monkeypatch):
    # --jobs is the engine's (solvers side by side), as in every benchmark; the processes a
    # solver splits its poses across are --solver-processes, once --workers.
    calls: list[dict[str, Any]] = []
    monkeypatch.setattr("robomodel.bench.engine.run", _fake_run(calls))
    args = ["ik", "bench", "--poses", "2", "--out", str(tmp_path), "--quiet"]
    assert runner.invoke(app, [*args, "--solver-processes", "2"]).exit_code == 0
    old = runner.invoke(app, [*args, "--workers", "3"])
    assert old.exit_code == 0 and "--workers is now --solver-processes" in old.output
    assert [c["study"].spec.solver_processes for c in calls] == [2, 3]
    assert [c["jobs"] for c in calls] == [1, 1]
    both = runner.invoke(app, [*args, "--solver-processes", "2", "--workers", "3"])
    assert both.exit_code == 1 and "--workers is the old name of --solver-processes" in both.output
    # The old name keeps the new one's bounds.
    assert runner.invoke(app, [*args, "--workers", "0"]).exit_code == 2
    assert "--workers" not in runner.invoke(app, ["ik", "bench", "--help"]).output


def test_ik_study_max_epochs_is_the_old_name_of_epochs(tmp_path, monkeypatch):
    calls: list[dict[str, Any]] = []
    monkeypatch.setattr("robomodel.bench.engine.run", _fake_run(calls))
    args = ["bench", "ik-study", "--tables", "encoding", "--out", str(tmp_path), "--quiet"]
    for given in (["--epochs", "7"], ["--max-epochs", "5"], []):
        assert runner.invoke(app, [*args, *given]).exit_code == 0
    assert [c["study"].spec.max_epochs for c in calls] == [7, 5, 200]


# -- bad input: a non-zero exit and one named line ---------------------------------------------


@pytest.mark.parametrize(
    ("args", "code", "words"),
    [
        (["ik", "solve", "--pose", "a,b,c,d,e,f,g"], 1, ["--pose", "7 numbers"]),
        (["ik", "train", "--params", "[1", "--samples", "20"], 1, ["--params", "line 1"]),
        (["bench", "cutting-control", "--model", "missing.npz"], 2, ["--model"]),
        (["bench", "cutting-prediction", "--data", "missing.npz"], 2, ["--data"]),
        (["bench", "forward-dynamics", "--folds", "-1"], 2, ["--folds"]),
        (["bench", "regression", "--split", "magic"], 2, ["--split", "trajectory"]),
        (["control", "bench", "tracking", "--seed", "-1"], 2, ["--seed"]),
    ],
)
def test_bad_input_is_one_named_line_and_a_non_zero_exit(tmp_path, monkeypatch, args, code, words):
    monkeypatch.chdir(tmp_path)  # "missing.npz" is missing here; defaults land here too
    extra = ["--save", "m.npz"] if args[:2] == ["ik", "train"] else []
    result = runner.invoke(app, [*args, *extra], terminal_width=300)
    assert result.exit_code == code, result.output
    assert result.exception is None or isinstance(result.exception, SystemExit)
    assert "Traceback" not in result.output
    for word in words:
        assert word in result.output, result.output
    if code == 1:  # a robomodel error: one line (a usage error is Typer's framed box)
        assert len(result.output.strip().splitlines()) == 1, result.output
    assert not list(tmp_path.iterdir())  # refused before any work

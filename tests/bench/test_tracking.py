"""The tracking study on the engine: one cell per controller, resume, failures, Ray = local."""

from __future__ import annotations

import json

import numpy as np
import pytest
from typer.testing import CliRunner

from robomodel.bench.engine import run
from robomodel.bench.studies import tracking
from robomodel.bench.studies.tracking import TrackingSpec, TrackingStudy, run_tracking
from robomodel.cli import app
from robomodel.errors import ConfigError

# 0.1 s episodes: every controller kind in a few seconds.
SMALL = TrackingSpec(
    "planar-2r",
    ("pd", "fel-trig", "qlearning"),
    {"pd": 1, "fel-trig": 2, "qlearning": 2},
    seed=0,
    duration=0.1,
)
# Without Q-learning's network: for the tests of the engine's bookkeeping.
PAIR = TrackingSpec("planar-2r", ("pd", "fel-trig"), {"fel-trig": 2}, duration=0.1)


def _timeless(records):
    """The records without their timing metrics (step compute time varies run to run)."""
    return [r for r in records if not r["metric"].startswith("step_ms")]


def _table(out):
    """results.md without the two step-time columns (timing values)."""
    rows = []
    for line in (out / "results.md").read_text().splitlines():
        if line.startswith("| ") and not line.startswith("| controller"):
            line = "|".join(line.split("|")[:-3])
        rows.append(line)
    return rows


def test_one_cell_per_controller_with_its_figure_arrays(tmp_path):
    summary = run(TrackingStudy(SMALL), tmp_path, show_progress=False)
    assert summary.ran == ["pd", "fel-trig", "qlearning"] and not summary.failed
    assert [r["controller"] for r in summary.records[:1]] == ["pd"]
    curve = summary.arrays["fel-trig"]["curve"]
    ratios = [
        r["value"]
        for r in summary.records
        if r["controller"] == "fel-trig" and r["metric"] == "ratio_to_pd" and "frozen" not in r
    ]
    assert curve.tolist() == ratios and len(ratios) == 2
    assert "schedule_kp" in summary.arrays["qlearning"]
    assert "schedule_kp" not in summary.arrays["fel-trig"]
    frozen = summary.arrays["pd"]
    assert frozen["q"].shape == frozen["q_desired"].shape == (len(frozen["t"]), 2)
    for name in ("learning_curves", "joint_trajectories", "torques", "gains_schedule"):
        assert (tmp_path / f"{name}.png").is_file()
    meta = json.loads((tmp_path / "spec.json").read_text())
    assert meta["study"] == "tracking"
    assert set(meta["spec"]) == {
        "study",
        "arm",
        "controllers",
        "episodes",
        "seed",
        "duration_s",
        "control_rate_hz",
        "integrator",
        "gains",
        "train_trajectories",
        "unseen_trajectories",
    }
    assert meta["spec"]["gains"] == {"kp": [60.0, 30.0], "kd": [6.0, 3.0]}


def test_a_second_run_takes_every_cell_from_the_store(tmp_path):
    first = run(TrackingStudy(PAIR), tmp_path, show_progress=False)
    table = (tmp_path / "results.md").read_text()
    again = run(TrackingStudy(PAIR), tmp_path, show_progress=False)
    assert again.ran == [] and again.skipped == ["pd", "fel-trig"]
    assert again.records == first.records  # timing included: the stored records
    assert (tmp_path / "results.md").read_text() == table
    for label, arrays in first.arrays.items():
        for name, value in arrays.items():
            assert again.arrays[label][name].tobytes() == value.tobytes()


def test_a_cell_does_not_depend_on_the_other_controllers(tmp_path):
    # fel-trig after pd in one process (the env and PD's episodes kept) or alone.
    both = run(TrackingStudy(PAIR), tmp_path / "all", show_progress=False)
    alone = TrackingSpec("planar-2r", ("fel-trig",), {"fel-trig": 2}, duration=0.1)
    one = run(TrackingStudy(alone), tmp_path / "one", show_progress=False)
    mine = [r for r in both.records if r["controller"] == "fel-trig"]
    assert _timeless(one.records) == _timeless(mine)


def test_a_failing_controller_does_not_stop_the_others(tmp_path, monkeypatch):
    make = tracking.make_controller

    def broken(name, *args):
        if name == "fel-trig":
            raise RuntimeError("fel-trig is broken")
        return make(name, *args)

    monkeypatch.setattr(tracking, "make_controller", broken)
    summary = run(TrackingStudy(PAIR), tmp_path, show_progress=False)
    assert list(summary.failed) == ["fel-trig"]
    assert "fel-trig is broken" in summary.failed["fel-trig"]
    assert summary.ran == ["pd"]
    table = (tmp_path / "results.md").read_text()
    assert "| pd |" in table and "| fel-trig |" not in table
    monkeypatch.setattr(tracking, "make_controller", make)
    fixed = run(TrackingStudy(PAIR), tmp_path, show_progress=False)
    assert fixed.ran == ["fel-trig"] and not fixed.failed
    assert "| fel-trig |" in (tmp_path / "results.md").read_text()


def test_ray_gives_the_local_records(tmp_path, ray_runtime):
    spec = PAIR
    local = run_tracking(
        spec.arm, spec.controllers, spec.episodes, 0, tmp_path / "local", duration=0.1
    )
    ray_run = run(TrackingStudy(spec), tmp_path / "ray", engine="ray", jobs=2, show_progress=False)
    assert _timeless(ray_run.records) == _timeless(local.records)
    assert _table(tmp_path / "ray") == _table(tmp_path / "local")
    for label, arrays in local.arrays.items():
        for name, value in arrays.items():
            assert np.array_equal(ray_run.arrays[label][name], value)


def test_bad_settings_fail_before_any_cell():
    with pytest.raises(ConfigError, match="nope"):
        TrackingStudy(TrackingSpec("planar-2r", ("pd", "nope")))
    with pytest.raises(ConfigError, match="fel:ridge"):
        TrackingStudy(TrackingSpec("planar-2r", ("fel:ridge",)))
    with pytest.raises(ConfigError, match="episodes of 'pd'"):
        TrackingStudy(TrackingSpec("planar-2r", ("pd",), {"pd": 0}))
    with pytest.raises(ConfigError, match="no-such-arm"):
        TrackingStudy(TrackingSpec("no-such-arm", ("pd",)))


def test_the_command_runs_on_the_engine_and_resumes(tmp_path):
    runner = CliRunner()
    args = ["control", "bench", "tracking", "--robot", "planar-2r", "--duration", "0.1"]
    args += ["--controllers", "pd,fel-trig", "--episodes", "2", "--quiet", "--out", str(tmp_path)]
    first = runner.invoke(app, [*args, "--jobs", "1", "--engine", "local", "--fail-fast"])
    assert first.exit_code == 0, first.output
    cells = sorted((tmp_path / "cells").glob("*.json"))
    assert len(cells) == 2 and (tmp_path / "results.parquet").is_file()
    records = json.loads((tmp_path / "results.json").read_text())
    again = runner.invoke(app, args)
    assert again.exit_code == 0, again.output
    assert json.loads((tmp_path / "results.json").read_text()) == records  # from the store
    fresh = runner.invoke(app, [*args, "--no-resume"])
    assert fresh.exit_code == 0, fresh.output
    assert _timeless(json.loads((tmp_path / "results.json").read_text())) == _timeless(records)


def test_the_command_exits_non_zero_when_a_cell_failed(tmp_path, monkeypatch):
    make = tracking.make_controller

    def broken(name, *args):
        if name == "fel-trig":
            raise RuntimeError("fel-trig is broken")
        return make(name, *args)

    monkeypatch.setattr(tracking, "make_controller", broken)
    args = ["control", "bench", "tracking", "--duration", "0.1", "--controllers", "pd,fel-trig"]
    result = CliRunner().invoke(app, [*args, "--quiet", "--out", str(tmp_path)])
    assert result.exit_code == 1
    assert "1 cells failed" in result.output and "| pd |" in result.output

"""The forward-dynamics study's presets (headline, full) and leave-one-segment-out."""

from __future__ import annotations

import json

import numpy as np
import pytest
from typer.testing import CliRunner

from robomodel.bench.engine import cell_key
from robomodel.bench.studies.forward_dynamics import (
    PRESETS,
    Cell,
    ForwardDynamicsStudy,
    StudySpec,
    available_learners,
    cells,
    preset_spec,
    study_data,
)
from robomodel.cli import app
from robomodel.data import Trajectory, TrajectorySet, write_csv
from robomodel.errors import ConfigError

runner = CliRunner()


def test_the_headline_is_the_named_comparison_on_three_folds_and_says_so():
    spec = preset_spec("headline")
    wanted = ("pcesn", "pcesn-sim", "gp", "persistence", "linear", "reservoirpy")
    assert spec.learners == tuple(n for n in wanted if n in available_learners())
    assert {"pcesn", "gp", "persistence", "linear"} <= set(spec.learners)
    assert spec.protocols == ("one-step", "rollout", "timing")
    assert spec.folds == (0, 1, 2) and spec.timing_refit_sizes == (250, 500)
    assert spec.timing_checkpoints == (1_000, 3_000, 10_000)
    written = json.loads(json.dumps(spec.to_dict()))
    assert written["preset"] == "headline"
    assert StudySpec.from_dict(written) == spec  # a rerun of its spec.json is the same grid
    grid = cells(spec)
    assert len(grid) == 2 * len(spec.learners) * (3 * 2 + 1)
    assert {c.fold for c in grid} == {0, 1, 2}


def test_the_full_preset_is_the_default_grid_and_the_label_changes_no_cell():
    default, full = StudySpec(), preset_spec("full")
    assert "preset" not in default.to_dict()  # the default run's spec.json is as before
    assert {k: v for k, v in full.to_dict().items() if k != "preset"} == default.to_dict()
    assert set(PRESETS) == {"headline", "full"}
    cell = Cell("baxter", "linear", "one-step", 0)
    a, b = ForwardDynamicsStudy(default), ForwardDynamicsStudy(full)
    assert cell_key(a, cell) == cell_key(b, cell)
    with pytest.raises(ConfigError, match="unknown preset"):
        preset_spec("quick")
    with pytest.raises(ConfigError, match="preset"):
        StudySpec.from_dict({"preset": "quick"})


def test_a_segment_count_changes_the_data_and_the_keys_only_when_set():
    assert not {"segments", "segment_seconds"} & set(StudySpec().to_dict())
    cut = StudySpec(datasets=("baxter",), learners=("linear",), segments=2)
    assert cut.to_dict()["segments"] == 2
    assert len(study_data(cut, "baxter")) == 20
    cell = Cell("baxter", "linear", "one-step", 0)
    plain = ForwardDynamicsStudy(StudySpec(datasets=("baxter",), learners=("linear",)))
    assert cell_key(plain, cell) != cell_key(ForwardDynamicsStudy(cut), cell)
    with pytest.raises(ConfigError, match="not both"):
        StudySpec(segments=2, segment_seconds=1.0)


def _log(tmp_path, n: int = 600, rate: float = 100.0):
    """One recording of a 2-joint arm whose next state is linear in the state and torque."""
    rng = np.random.default_rng(0)
    tau = rng.normal(size=(n, 2))
    q, dq = np.zeros((n, 2)), np.zeros((n, 2))
    for i in range(1, n):
        dq[i] = 0.9 * dq[i - 1] + 0.05 * tau[i - 1]
        q[i] = q[i - 1] + dq[i - 1] / rate
    traj = Trajectory(
        t=np.arange(n) / rate, q=q, dq=dq, tau=tau, joint_names=("a", "b"), name="log"
    )
    path = tmp_path / "arm.csv"
    write_csv(TrajectorySet([traj]), path)
    return path


def test_one_recording_is_refused_then_runs_leave_one_segment_out(tmp_path):
    path = _log(tmp_path)
    out = tmp_path / "out"
    base = ["bench", "forward-dynamics", "--data", str(path), "--learners", "linear"]
    base += ["--protocols", "one-step", "--quiet"]
    refused = runner.invoke(app, [*base, "--out", str(out)], terminal_width=300)
    assert refused.exit_code == 1
    assert "holds one trajectory" in refused.output and "--segments K" in refused.output
    assert not (out / "results.json").exists()
    both = runner.invoke(app, [*base, "--segments", "3", "--segment", "1", "--out", str(out)])
    assert both.exit_code == 1 and "not both" in both.output
    ran = runner.invoke(app, [*base, "--segment", "2", "--folds", "2", "--out", str(out)])
    assert ran.exit_code == 0, ran.output
    spec = json.loads((out / "spec.json").read_text())["spec"]
    assert spec["segment_seconds"] == 2.0 and "segments" not in spec
    assert spec["folds"] == [0, 1]
    records = json.loads((out / "results.json").read_text())
    assert {r["fold"] for r in records} == {0, 1}
    assert "leave-one-segment-out" in (out / "results.md").read_text()
    # The headline's three folds, of data that has two.
    two = tmp_path / "two"
    ran = runner.invoke(app, [*base, "--preset", "headline", "--segments", "2", "--out", str(two)])
    assert ran.exit_code == 0, ran.output
    assert json.loads((two / "spec.json").read_text())["spec"]["folds"] == [0, 1]


def test_the_headline_option_records_its_preset_and_a_rerun_of_its_spec_is_the_same(tmp_path):
    out, again = tmp_path / "headline", tmp_path / "again"
    args = ["bench", "forward-dynamics", "--preset", "headline", "--dataset", "kuka"]
    args += ["--learners", "persistence,linear", "--protocols", "one-step,timing", "--quiet"]
    first = runner.invoke(app, [*args, "--out", str(out)], terminal_width=300)
    assert first.exit_code == 0, first.output
    spec = json.loads((out / "spec.json").read_text())["spec"]
    assert spec["preset"] == "headline" and spec["folds"] == [0, 1, 2]
    assert spec["timing_refit_sizes"] == [250, 500]  # the preset's, under the options given
    assert spec["learners"] == ["persistence", "linear"]
    table = (out / "results.md").read_text()
    assert "Preset: headline" in table and "Test folds: trajectories 0, 1, 2 of each" in table
    # The command ends by saying where the tables and figures are.
    assert f"tables: {out / 'results.md'}" in first.output
    assert str(out / "kuka_timing.png") in first.output.splitlines()[-1]
    rerun = ["bench", "forward-dynamics", "--spec", str(out / "spec.json"), "--quiet"]
    second = runner.invoke(app, [*rerun, "--out", str(again)], terminal_width=300)
    assert second.exit_code == 0, second.output
    assert json.loads((again / "spec.json").read_text())["spec"] == spec

    def nmse(folder):
        records = json.loads((folder / "results.json").read_text())
        return [r for r in records if r["metric"] == "nmse"]

    assert nmse(out) and nmse(again) == nmse(out)

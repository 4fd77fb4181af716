"""The RMRC study on the benchmark engine: cells, resume, failures, Ray, the command."""

import json

from typer.testing import CliRunner

from robomodel.bench.engine import cell_key, run
from robomodel.bench.studies.rmrc import RMRCSettings, RMRCStudy, run_rmrc_bench
from robomodel.bench.studies.rmrc import cells as rmrc_cells
from robomodel.cli import app

# A few short trials: every kind of cell (models, practice, reaching, redundancy) in seconds.
SMALL = dict(
    arm="planar-3r",
    controllers=("true", "constant-J", "learned"),
    jacobian="lwpr",
    dynamics=("rbd", "lwpr+online"),
    n_goals=1,
    n_redundancy_goals=1,
    trajectories=2,
    trajectory_duration=2.0,
    duration=0.2,
    movement_time=0.1,
    practice=1,
)
TIMING = {"step_time_us_median", "step_time_us_p95"}


def _settings(**changes) -> RMRCSettings:
    return RMRCSettings(**{**SMALL, **changes})


def _untimed(records):
    return [r for r in records if r["metric"] not in TIMING]


def _untimed_md(text):
    """results.md without its compute-time table (the only timed numbers)."""
    return text.split("## Compute time per control step")[0]


def test_cells_and_groups_share_one_fit_of_the_models():
    study = RMRCStudy(_settings())
    labels = [study.cell_label(c) for c in study.cells()]
    assert labels == [
        "models",
        "practice/learned:lwpr+online",
        "reaching/true",
        "reaching/constant-J",
        "reaching/learned:rbd",
        "reaching/learned:lwpr+online",
        "redundancy/true",
        "redundancy/learned:rbd",
        "redundancy/learned:lwpr+online",
    ]
    groups = [[study.cell_label(c) for c in g] for g in study.groups(study.cells())]
    assert groups[0] == [
        label for label in labels if "true" not in label and "constant" not in label
    ]
    assert sorted(groups[1:]) == [["reaching/constant-J"], ["reaching/true"], ["redundancy/true"]]


def test_a_learning_setting_reruns_the_learned_cells_only():
    a, b = RMRCStudy(_settings()), RMRCStudy(_settings(prior_error=0.3))
    changed = {a.cell_label(c) for c in a.cells() if cell_key(a, c) != cell_key(b, c)}
    assert "reaching/true" not in changed and "reaching/constant-J" not in changed
    assert {"models", "reaching/learned:rbd"} <= changed
    seeded = RMRCStudy(_settings(seed=1))
    assert all(cell_key(a, c) != cell_key(seeded, c) for c in a.cells())


def test_a_second_run_takes_every_cell_from_the_store_and_a_lone_cell_reproduces(tmp_path):
    out = tmp_path / "rmrc"
    first = run(RMRCStudy(_settings()), out, show_progress=False)
    assert not first.failed and len(first.ran) == 9
    md = (out / "results.md").read_text()
    again = run(RMRCStudy(_settings()), out, show_progress=False)
    assert again.ran == [] and sorted(again.skipped) == sorted(first.ran)
    assert again.records == first.records
    assert (out / "results.md").read_text() == md
    assert {"paths.png", "task_errors.png", "practice.png", "redundancy.png"} <= {
        p.name for p in out.iterdir()
    }
    # The online model's test cell alone, as after a kill: its worker fits the models and
    # practises again, and gives the records the whole run gave.
    study = RMRCStudy(_settings())
    (cell,) = [c for c in study.cells() if c.label == "reaching/learned:lwpr+online"]
    (out / "cells" / f"{cell_key(study, cell)}.json").unlink()
    resumed = run(study, out, show_progress=False)
    assert resumed.ran == ["reaching/learned:lwpr+online"]
    assert _untimed(resumed.records) == _untimed(first.records)
    assert _untimed_md((out / "results.md").read_text()) == _untimed_md(md)


def test_models_that_cannot_be_fitted_fail_their_cells_only(tmp_path, monkeypatch):
    def broken(*args, **kwargs):
        raise RuntimeError("no babbling today")

    monkeypatch.setattr(rmrc_cells, "_Models", broken)
    out = tmp_path / "rmrc"
    summary = run(RMRCStudy(_settings(controllers=("true", "learned"))), out, show_progress=False)
    assert sorted(summary.ran) == ["reaching/true", "redundancy/true"]
    assert "reaching/learned:rbd" in summary.failed
    assert all("no babbling today" in error for error in summary.failed.values())
    md = (out / "results.md").read_text()
    assert "| true |" in md and "learned:rbd |" not in md


def test_run_rmrc_bench_returns_the_records_with_nan_for_no_time(tmp_path):
    settings = _settings(controllers=("constant-J",), n_redundancy_goals=0)
    records = run_rmrc_bench(settings, tmp_path / "rmrc", progress=None)
    stored = json.loads((tmp_path / "rmrc" / "results.json").read_text())
    assert len(records) == len(stored) > 0
    for r, s in zip(records, stored, strict=True):
        if s["value"] is None:
            assert r["value"] != r["value"]  # NaN: never within 1 cm
        else:
            assert r == s


def test_ray_engine_gives_the_local_records(tmp_path, ray_runtime):
    settings = _settings(controllers=("true", "learned"), dynamics=("rbd",), n_redundancy_goals=0)
    local = run(RMRCStudy(settings), tmp_path / "local", show_progress=False)
    ray_run = run(RMRCStudy(settings), tmp_path / "ray", engine="ray", jobs=2, show_progress=False)
    assert not ray_run.failed
    assert _untimed(ray_run.records) == _untimed(local.records)
    md = {name: (tmp_path / name / "results.md").read_text() for name in ("local", "ray")}
    assert _untimed_md(md["ray"]) == _untimed_md(md["local"])


def test_the_command_resumes_and_exits_1_when_a_cell_failed(tmp_path, monkeypatch):
    runner = CliRunner()
    out = tmp_path / "rmrc"
    args = [
        "control", "bench", "rmrc", "--robot", "planar-3r", "--controllers", "true,learned",
        "--jacobian", "lwpr", "--dynamics", "rbd", "--goals", "1", "--redundancy-goals", "0",
        "--trajectories", "2", "--trajectory-duration", "2", "--duration", "0.2",
        "--movement-time", "0.1", "--practice", "0", "--jobs", "1", "--engine", "local",
        "--quiet", "--out", str(out),
    ]  # fmt: skip
    result = runner.invoke(app, args, env={"COLUMNS": "200"})
    assert result.exit_code == 0, result.output
    assert "# RMRC on planar-3r" in result.output
    result = runner.invoke(app, [*args, "--resume"], env={"COLUMNS": "200"})
    assert result.exit_code == 0 and "3 cells were already in" in result.output
    monkeypatch.setattr(rmrc_cells, "_Models", lambda *a, **k: 1 / 0)
    result = runner.invoke(app, [*args, "--no-resume"], env={"COLUMNS": "200"})
    assert result.exit_code == 1
    assert "2 cells failed" in result.output

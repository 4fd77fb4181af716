"""The adaptation study on the engine: one cell per controller, resume, failures, Ray, CLI."""

from __future__ import annotations

import json

from typer.testing import CliRunner

from robomodel.bench.engine import run
from robomodel.bench.studies import adaptation
from robomodel.bench.studies.adaptation import AdaptationSettings, AdaptationStudy
from robomodel.bench.studies.adaptation import cells as adaptation_cells
from robomodel.cli import app

runner = CliRunner()

# The compute time of a step or an update: the only values that differ between two runs.
TIMING = {"step_time_us_median", "step_time_us_p95", "update_time_us_median"}


def _small(**overrides) -> AdaptationSettings:
    """One trial per phase, 0.2 s each: seconds for both cells."""
    settings = {"learner": "rls", "baseline": 1, "field": 1, "after": 1}
    settings |= {"movement_time": 0.2, "duration": 0.2, "n_targets": 2}
    return AdaptationSettings(**(settings | overrides))


def _results(records: list[dict]) -> list[dict]:
    """The records without their timing values, in a canonical order."""
    rows = [
        {k: v for k, v in r.items() if k != "value" or r["metric"] not in TIMING} for r in records
    ]
    return sorted(rows, key=lambda r: json.dumps(r, sort_keys=True))


def test_each_controller_is_one_cell_and_a_rerun_takes_both_from_the_store(tmp_path):
    study = AdaptationStudy(_small())
    first = run(study, tmp_path, show_progress=False)
    assert sorted(first.ran) == ["adaptive", "fixed"] and not first.failed
    trials = [r for r in first.records if r["metric"] == "peak_deviation_m"]
    assert [(r["controller"], r["trial"], r["field_on"]) for r in trials] == [
        ("fixed", 0, False),
        ("fixed", 1, True),
        ("fixed", 2, False),
        ("adaptive", 0, False),
        ("adaptive", 1, True),
        ("adaptive", 2, False),
    ]
    # Only the adaptive controller learns, so only it has update times.
    updates = [r["controller"] for r in first.records if r["metric"] == "update_time_us_median"]
    assert updates == ["adaptive"]
    # The path figure's trials travel as arrays: (samples, 2) hand offsets from the start.
    assert set(first.arrays) == {"fixed", "adaptive"}
    assert set(first.arrays["fixed"]) == {"path_0", "path_1", "path_2"}
    assert first.arrays["fixed"]["path_0"].shape[1] == 2
    table = (tmp_path / "results.md").read_text()

    again = run(AdaptationStudy(_small()), tmp_path, show_progress=False)
    assert sorted(again.skipped) == ["adaptive", "fixed"] and not again.ran
    assert again.records == first.records  # timing values included: read back, not rerun
    assert (tmp_path / "results.md").read_text() == table
    assert (tmp_path / "adaptation_paths.png").stat().st_size > 0


def test_a_changed_setting_reruns_the_cells(tmp_path):
    run(AdaptationStudy(_small()), tmp_path, show_progress=False)
    changed = run(AdaptationStudy(_small(strength=5.0)), tmp_path, show_progress=False)
    assert sorted(changed.ran) == ["adaptive", "fixed"]


def test_the_wrapper_keeps_its_signature_and_reports_trials(tmp_path):
    seen = []
    records = adaptation.run_adaptation_bench(_small(), tmp_path, lambda d, t: seen.append((d, t)))
    assert seen == [(i, 6) for i in range(1, 7)]
    assert {r["controller"] for r in records} == {"fixed", "adaptive"}
    stored = json.loads((tmp_path / "results.json").read_text())
    assert stored == records
    spec = json.loads((tmp_path / "spec.json").read_text())
    assert spec["study"] == "adaptation" and spec["spec"] == _small().to_dict()


def test_a_failing_controller_does_not_stop_the_other(tmp_path, monkeypatch):
    def broken(*args, **kwargs):
        raise RuntimeError("no learner today")

    monkeypatch.setattr(adaptation_cells, "residual_learner", broken)
    summary = run(AdaptationStudy(_small()), tmp_path, show_progress=False)
    assert list(summary.failed) == ["adaptive"] and "no learner today" in summary.failed["adaptive"]
    assert summary.ran == ["fixed"]
    assert {r["controller"] for r in summary.records} == {"fixed"}
    # The table shows the fixed controller and no value for the failed one.
    lines = (tmp_path / "results.md").read_text().splitlines()
    rows = [line for line in lines if line.startswith(("| baseline", "| field", "| after"))]
    assert len(rows) == 5 and all(line.endswith(" | - |") for line in rows)
    assert all(line.split(" | ")[1][0] in "+-" and line.split(" | ")[1] != "-" for line in rows)
    # Fixed, the adaptive cell runs on resume; the fixed one comes from the store.
    monkeypatch.undo()
    resumed = run(AdaptationStudy(_small()), tmp_path, show_progress=False)
    assert resumed.ran == ["adaptive"] and resumed.skipped == ["fixed"]


def test_a_pool_of_two_gives_the_in_process_records(tmp_path):
    local = run(AdaptationStudy(_small()), tmp_path / "local", show_progress=False)
    pool = run(AdaptationStudy(_small()), tmp_path / "pool", jobs=2, show_progress=False)
    assert _results(pool.records) == _results(local.records)


def test_ray_engine_gives_the_local_records(tmp_path, ray_runtime):
    local = run(AdaptationStudy(_small()), tmp_path / "local", show_progress=False)
    study = AdaptationStudy(_small(), progress=lambda d, t: None)  # the callback stays here
    ray_run = run(study, tmp_path / "ray", engine="ray", jobs=2, show_progress=False)
    assert not ray_run.failed
    assert _results(ray_run.records) == _results(local.records)
    assert ray_run.arrays["adaptive"]["path_1"].tobytes() == (
        local.arrays["adaptive"]["path_1"].tobytes()
    )


def test_the_command_takes_the_engine_options_and_resumes(tmp_path):
    out = tmp_path / "adapt"
    args = ["control", "bench", "adaptation", "--learner", "rls", "--baseline", "1"]
    args += ["--field", "1", "--after", "1", "--quiet", "--out", str(out)]
    first = runner.invoke(app, [*args, "--jobs", "1", "--engine", "local", "--fail-fast"])
    assert first.exit_code == 0, first.output
    assert "| field, first 8 |" in first.output
    records = json.loads((out / "results.json").read_text())
    cells = sorted(p.name for p in (out / "cells").iterdir())
    again = runner.invoke(app, args)
    assert again.exit_code == 0, again.output
    assert "2 cells were already in" in again.output
    assert json.loads((out / "results.json").read_text()) == records  # from the store
    assert sorted(p.name for p in (out / "cells").iterdir()) == cells
    fresh = runner.invoke(app, [*args, "--no-resume"])
    assert fresh.exit_code == 0, fresh.output
    assert _results(json.loads((out / "results.json").read_text())) == _results(records)


def test_the_command_exits_1_when_a_cell_failed(tmp_path, monkeypatch):
    monkeypatch.setattr(
        adaptation_cells,
        "residual_learner",
        lambda *a, **k: (_ for _ in ()).throw(RuntimeError("x")),
    )
    args = ["control", "bench", "adaptation", "--learner", "rls", "--baseline", "1"]
    args += ["--field", "1", "--after", "1", "--quiet", "--out", str(tmp_path)]
    result = runner.invoke(app, args)
    assert result.exit_code == 1
    assert "1 cells failed" in result.output
    assert (tmp_path / "results.md").exists()  # the fixed controller's results are written

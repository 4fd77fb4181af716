import json

import numpy as np
import pytest
from typer.testing import CliRunner

from robomodel.bench.engine import ResultStore, cell_key, run
from robomodel.bench.studies.ik_bench import IkBenchSpec, IkBenchStudy
from robomodel.cli import app
from robomodel.errors import ConfigError

runner = CliRunner()


def test_train_then_bench_every_solver(tmp_path):
    model = tmp_path / "ik.npz"
    args = ["ik", "train", "--samples", "2000", "--epochs", "3", "--lr", "0.01"]
    result = runner.invoke(app, [*args, "--save", str(model), "--log", str(tmp_path / "log.csv")])
    assert result.exit_code == 0, result.output
    solvers = f"nr,lm,batch,learned:{model},hybrid:{model}"
    args = ["ik", "bench", "--poses", "30", "--solvers", solvers, "--out", str(tmp_path / "b")]
    result = runner.invoke(app, args)
    assert result.exit_code == 0, result.output
    records = json.loads((tmp_path / "b" / "results.json").read_text())
    rate = {r["solver"].split(":")[0]: r["value"] for r in records if r["metric"] == "success_rate"}
    assert rate["batch"] >= 0.9 and rate["hybrid"] >= 0.9
    assert rate["lm"] > rate["nr"] or rate["nr"] < 0.5  # KDL's baselines fail from zeros
    assert rate["learned"] < 0.5  # a network alone is far from 1e-5 m
    assert np.isfinite([r["value"] for r in records]).all()
    assert (tmp_path / "b" / "ik_errors.png").stat().st_size > 1000
    bad = runner.invoke(app, ["ik", "bench", "--solvers", "magic", "--out", str(tmp_path / "x")])
    assert bad.exit_code == 1 and "unknown solver" in bad.output


def test_tracik_runs_beside_ours_on_the_same_poses(tmp_path):
    pytest.importorskip("pytracik")
    from robomodel.bench.studies.ik_bench import run_ik_bench

    # TRAC-IK's budget is wall-clock: a generous one keeps the test independent of the load.
    records = run_ik_bench("tiago-arm", 40, 3, ["batch", "tracik"], tmp_path, tracik_timeout=0.05)
    loose = {r["solver"]: r["value"] for r in records if r["metric"] == "success_rate_1mm"}
    assert loose["tracik"] >= 0.9 and loose["batch"] >= 0.9


# -- the bench on the engine: one cell per solver, resumable, Ray = local ---------------------

TIMING = {"seconds_total", "solves_per_second", "cpu_seconds", "solves_per_cpu_second"}


def _untimed(records):
    """The records less their timing metrics (what must not depend on how the cells ran)."""
    return [r for r in records if r["metric"] not in TIMING]


def _study(**settings):
    return IkBenchStudy(IkBenchSpec(**{"n_poses": 6, "solvers": ("batch", "lm"), **settings}))


def test_a_second_run_takes_every_cell_from_the_store(tmp_path):
    first = run(_study(), tmp_path, show_progress=False)
    table = (tmp_path / "results.md").read_text()
    assert sorted(first.ran) == ["batch", "lm"] and not first.failed
    again = run(_study(), tmp_path, show_progress=False)
    assert again.ran == [] and sorted(again.skipped) == ["batch", "lm"]
    assert again.records == first.records  # timings too: they come from the store
    assert (tmp_path / "results.md").read_text() == table
    assert again.arrays["batch"]["error"].tobytes() == first.arrays["batch"]["error"].tobytes()


def test_a_killed_run_measures_only_the_missing_cell_again(tmp_path):
    study = _study()
    first = run(study, tmp_path, show_progress=False)
    (tmp_path / "cells" / f"{cell_key(study, 'lm')}.json").unlink()  # lm was in flight
    assert ResultStore(tmp_path).read(cell_key(study, "batch")) is not None
    again = run(_study(), tmp_path, show_progress=False)
    assert again.ran == ["lm"] and again.skipped == ["batch"]
    assert _untimed(again.records) == _untimed(first.records)


def test_a_failing_solver_does_not_stop_the_others(tmp_path):
    broken = tmp_path / "broken.npz"
    broken.write_bytes(b"not a model")
    out = tmp_path / "out"
    summary = run(_study(solvers=(f"hybrid:{broken}", "batch")), out, show_progress=False)
    assert list(summary.failed) == [f"hybrid:{broken}"] and summary.ran == ["batch"]
    assert {r["solver"] for r in summary.records} == {"batch"}
    table = (out / "results.md").read_text()
    assert "| batch | 1 |" in table and f"the cell failed, see cells/): hybrid:{broken}" in table


def test_the_cell_keys_follow_what_each_solver_depends_on(tmp_path):
    model = tmp_path / "m.npz"
    model.write_bytes(b"one")
    solvers = ("nr", "batch", "ikpy", "tracik", f"hybrid:{model}")

    def keys(**settings):
        study = _study(solvers=solvers, **settings)
        return {s: cell_key(study, s) for s in solvers}

    base = keys()
    changed = {
        "solver_processes": keys(solver_processes=2),
        "ikpy_poses": keys(ikpy_poses=3),
        "tracik_timeout": keys(tracik_timeout=0.05),
        "seed": keys(seed=1),
    }
    differ = {k: {s for s in solvers if v[s] != base[s]} for k, v in changed.items()}
    assert differ["solver_processes"] == {"batch", f"hybrid:{model}"}
    assert differ["ikpy_poses"] == {"ikpy"}
    assert differ["tracik_timeout"] == {"tracik"}
    assert differ["seed"] == set(solvers)
    model.write_bytes(b"two")  # a retrained model is other data: its cell runs again
    assert {s for s, k in keys().items() if k != base[s]} == {f"hybrid:{model}"}


def test_a_missing_model_or_an_unknown_solver_is_a_config_error(tmp_path):
    with pytest.raises(ConfigError, match="no model file"):
        run(_study(solvers=(f"learned:{tmp_path / 'none.npz'}",)), tmp_path, show_progress=False)
    for solvers in (("magic",), ("hybrid:",), ("nr:learned:",)):
        with pytest.raises(ConfigError, match="unknown solver"):
            IkBenchSpec(solvers=solvers)
    with pytest.raises(ConfigError, match="solver_processes"):
        IkBenchSpec(solver_processes=0)


def test_run_ik_bench_raises_when_a_solver_fails(tmp_path):
    from robomodel.bench.studies.ik_bench import run_ik_bench
    from robomodel.errors import RobomodelError

    broken = tmp_path / "broken.npz"
    broken.write_bytes(b"not a model")
    with pytest.raises(RobomodelError, match=f"solver hybrid:{broken} failed"):
        run_ik_bench("tiago-arm", 3, 0, [f"hybrid:{broken}"], tmp_path / "out")


def test_ray_gives_the_local_records(tmp_path, ray_runtime):
    local = run(_study(), tmp_path / "local", show_progress=False)
    remote = run(_study(), tmp_path / "ray", engine="ray", jobs=2, show_progress=False)
    assert _untimed(remote.records) == _untimed(local.records)
    assert remote.arrays["lm"]["error"].tobytes() == local.arrays["lm"]["error"].tobytes()
    assert [r["workers"] for r in remote.records] == [r["workers"] for r in local.records]

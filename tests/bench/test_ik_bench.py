import json

import numpy as np
from typer.testing import CliRunner

from robomodel.cli import app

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
    import pytest

    pytest.importorskip("pytracik")
    from robomodel.bench.ik import run_ik_bench

    # TRAC-IK's budget is wall-clock: a generous one keeps the test independent of the load.
    records = run_ik_bench("tiago-arm", 40, 3, ["batch", "tracik"], tmp_path, tracik_timeout=0.05)
    loose = {r["solver"]: r["value"] for r in records if r["metric"] == "success_rate_1mm"}
    assert loose["tracik"] >= 0.9 and loose["batch"] >= 0.9

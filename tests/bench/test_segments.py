"""One long log: cut into segments for leave-one-segment-out, or refused up front."""

from __future__ import annotations

import json

import numpy as np
import pytest
from typer.testing import CliRunner

from robomodel.cli import app
from robomodel.data import Trajectory, TrajectorySet, write_csv
from robomodel.errors import DataError

runner = CliRunner()


def _log(n: int = 1000, rate: float = 100.0) -> TrajectorySet:
    rng = np.random.default_rng(0)
    q, dq = rng.normal(size=(n, 2)), rng.normal(size=(n, 2))
    tau = q @ np.array([[1.0, 0.3], [0.0, 2.0]]) + 0.2 * dq
    traj = Trajectory(
        t=np.arange(n) / rate, q=q, dq=dq, tau=tau, joint_names=("a", "b"), name="log"
    )
    return TrajectorySet([traj])


def test_segments_cover_the_log_once_in_order():
    log = _log()
    pieces = log.segments(4)
    assert [p.name for p in pieces] == ["log/0", "log/1", "log/2", "log/3"]
    assert [p.meta["segment"] for p in pieces] == [0, 1, 2, 3]
    np.testing.assert_array_equal(np.concatenate([p.q for p in pieces]), log[0].q)
    by_time = log.segments(seconds=3.0)
    assert [p.n_samples for p in by_time] == [300, 300, 300, 100]
    stub = log.segments(seconds=9.99)  # 999 samples and a last one: it joins the first
    assert [p.n_samples for p in stub] == [1000]


@pytest.mark.parametrize(
    ("count", "seconds", "message"),
    [
        (None, None, "not both or neither"),
        (3, 1.0, "not both or neither"),
        (0, None, "count >= 1"),
        (600, None, "too few for 600 segments"),
        (None, float("nan"), "finite and > 0"),
    ],
)
def test_bad_segments_are_named(count, seconds, message):
    with pytest.raises(DataError, match=message):
        _log().segments(count, seconds)


def test_one_long_log_is_refused_up_front_then_runs_in_segments(tmp_path):
    path = tmp_path / "arm.csv"
    write_csv(_log(), path)
    out = tmp_path / "out"
    base = ["bench", "regression", "--data", str(path), "--learners", "ls", "--quiet"]
    refused = runner.invoke(app, [*base, "--out", str(out)], terminal_width=300)
    assert refused.exit_code == 1
    assert "holds one trajectory" in refused.output and "--segments K" in refused.output
    assert not (out / "results.json").exists()
    ran = runner.invoke(app, [*base, "--segments", "4", "--folds", "2", "--out", str(out)])
    assert ran.exit_code == 0, ran.output
    records = json.loads((out / "results.json").read_text())
    assert {r["fold"] for r in records} == {0, 1}
    assert json.loads((out / "spec.json").read_text())["spec"]["segments"] == 4
    nmse = [r["value"] for r in records if r["metric"] == "nmse"]
    assert max(nmse) < 0.01  # the log is linear in q and dq: every held-out piece is fitted

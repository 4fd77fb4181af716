"""Hyperparameter search: validation trajectories only; a spec the benchmark reads."""

from __future__ import annotations

import optuna
import pytest

from robomodel.bench import tune as tune_module
from robomodel.bench.studies.forward_dynamics import StudySpec, cells
from robomodel.bench.tune import tune
from robomodel.errors import ConfigError
from robomodel.eval import protocols
from robomodel.learners.registry import Dim

SPEC = StudySpec(datasets=("kuka",), learners=("lwbr",), protocols=("one-step",))


def _small_space(learner):
    return {"n_neighbors": Dim(20, 60, integer=True)}


@pytest.fixture
def small(monkeypatch):
    monkeypatch.setattr(tune_module, "search_space", _small_space)
    seen = []
    real = protocols.one_step

    def spy(model, traj):
        seen.append(traj.name)
        return real(model, traj)

    monkeypatch.setattr(tune_module.protocols, "one_step", spy)
    return seen


def test_tuning_never_touches_the_test_trajectories(small, tmp_path):
    from robomodel.bench.studies.forward_dynamics import load_dataset

    data = load_dataset("kuka")
    tuned, summary = tune(SPEC, "lwbr", 3, pool=(7, 8, 9))
    assert set(small) == {data[i].name for i in (7, 8, 9)}
    assert tuned.folds == tuple(range(7))
    assert 20 <= tuned.learner_params["lwbr"]["n_neighbors"] <= 60
    assert summary["trials_total"] == 3
    assert tuned.tuning["pool"] == [7, 8, 9]
    # The benchmark reads the written spec; its cells test only outside the pool.
    tuned.to_yaml(tmp_path / "tuned.yaml")
    again = StudySpec.from_yaml(tmp_path / "tuned.yaml")
    assert again == tuned
    assert {c.fold for c in cells(again)} <= set(range(7))


def test_a_storage_resumes_the_study(small, tmp_path):
    storage = f"sqlite:///{tmp_path / 'study.db'}"
    tune(SPEC, "lwbr", 2, pool=(8, 9), storage=storage)
    _, summary = tune(SPEC, "lwbr", 1, pool=(8, 9), storage=storage)
    assert summary["trials_run"] == 1 and summary["trials_total"] == 3
    study = optuna.load_study(study_name="kuka-lwbr", storage=storage)
    assert len(study.trials) == 3


def test_bad_requests_are_config_errors():
    with pytest.raises(ConfigError, match="no search space"):
        tune(SPEC, "persistence", 1)
    with pytest.raises(ConfigError, match="pool"):
        tune(SPEC, "lwbr", 1, pool=(3,))
    with pytest.raises(ConfigError, match="storage"):
        tune(SPEC, "lwbr", 2, jobs=2)


def test_the_command_writes_a_spec_that_bench_reads(small, tmp_path):
    from typer.testing import CliRunner

    from robomodel.cli import app

    spec = tmp_path / "fd.yaml"
    SPEC.to_yaml(spec)
    out = tmp_path / "tuned.yaml"
    args = ["tune", "--spec", str(spec), "--learner", "lwbr", "--trials", "2", "--pool", "8,9"]
    result = CliRunner().invoke(app, [*args, "--out", str(out)])
    assert result.exit_code == 0, result.output
    assert StudySpec.from_yaml(out).folds == tuple(range(8))

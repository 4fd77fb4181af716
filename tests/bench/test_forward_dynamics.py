"""The study runner: cells, records and the output folder on a small grid."""

import json

import numpy as np
import pytest

from robomodel.bench.studies.forward_dynamics import Cell, StudySpec, cells, run_cell
from robomodel.bench.studies.forward_dynamics.runner import run_study
from robomodel.errors import ConfigError

SMALL = {"pcesn": {"n_reservoir": 30}}


def test_cells_are_independent_and_complete():
    spec = StudySpec(
        datasets=("baxter", "kuka"),
        learners=("persistence", "linear"),
        protocols=("one-step", "horizons", "timing"),
        folds=(0, 1),
    )
    grid = cells(spec)
    # horizons where a kinematic model exists (both arms have one); timing once per learner.
    assert Cell("baxter", "linear", "horizons", 0) in grid
    assert Cell("kuka", "linear", "horizons", 0) in grid
    assert sum(c.protocol == "timing" for c in grid) == 4
    assert sum(c.protocol == "horizons" for c in grid) == 4  # one fixed test trajectory each
    assert len({c.key for c in grid}) == len(grid)


def test_unknown_names_are_config_errors():
    with pytest.raises(ConfigError, match="learner"):
        StudySpec(learners=("magic",))
    with pytest.raises(ConfigError, match="protocol"):
        StudySpec(protocols=("vibes",))
    with pytest.raises(ConfigError, match="fold 12"):
        cells(StudySpec(datasets=("baxter",), learners=("linear",), folds=(12,)))


def test_one_cell_gives_joint_and_mean_records():
    spec = StudySpec(datasets=("kuka",), learners=("linear",), protocols=("one-step",))
    records = run_cell(Cell("kuka", "linear", "one-step", 3), spec)
    means = [r for r in records if "joint" not in r]
    assert {r["target"] for r in means} == {"position", "velocity"}
    assert len(records) == 2 + 2 * 7
    pos = [r["value"] for r in records if r["target"] == "position" and "joint" in r]
    assert next(r["value"] for r in means if r["target"] == "position") == pytest.approx(
        np.mean(pos)
    )


def test_study_writes_results_tables_and_figures(tmp_path):
    spec = StudySpec(
        datasets=("baxter",),
        learners=("pcesn", "linear", "persistence"),
        protocols=("one-step", "rollout", "convergence", "horizons"),
        folds=(0,),
        convergence_sizes=(1, 2),
        horizons=(50, 100),
        learner_params=SMALL,
    )
    run_study(spec, tmp_path, show_progress=False)
    records = json.loads((tmp_path / "results.json").read_text())
    fields = {"dataset", "learner", "protocol", "fold", "target", "metric", "value"}
    assert all(fields <= set(r) for r in records)
    assert {r["protocol"] for r in records} == set(spec.protocols)
    table = (tmp_path / "results.md").read_text()
    assert "PC-ESN++" in table and "reported" in table
    for name in ("baxter_convergence.png", "baxter_horizons.png"):
        assert (tmp_path / name).stat().st_size > 10_000
    meta = json.loads((tmp_path / "spec.json").read_text())
    assert meta["spec"]["folds"] == [0] and meta["machine"]["cores"] >= 1

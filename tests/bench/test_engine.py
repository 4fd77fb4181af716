"""The engine: stable keys, resume, failures that do not stop the others, Ray = local."""

from __future__ import annotations

import json
import math
import os
import signal
import subprocess
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pytest

from robomodel.bench.engine import CellOutput, ResultStore, cell_key, run
from robomodel.bench.studies.forward_dynamics import ForwardDynamicsStudy, StudySpec
from robomodel.bench.studies.forward_dynamics.runner import run_study


@dataclass
class ToyStudy:
    """Cells are integers; cell 3 fails when ``broken``; values are deterministic."""

    n: int = 6
    broken: bool = False
    scale: float = 1.0
    ran: list[int] = field(default_factory=list)
    name: str = "toy"

    def spec_dict(self):
        return {"n": self.n, "scale": self.scale}

    def cells(self):
        return list(range(self.n))

    def groups(self, cells):
        return [list(cells[i : i + 2]) for i in range(0, len(cells), 2)]

    def cell_label(self, cell):
        return f"toy/{cell}"

    def cell_inputs(self, cell):
        return {"scale": self.scale}

    def data_checksum(self, cell):
        return "no-data"

    def run_cell(self, cell):
        self.ran.append(cell)
        if self.broken and cell == 3:
            raise RuntimeError("cell 3 is broken")
        value = math.inf if cell == 5 else self.scale * cell**2
        return [{"cell": cell, "metric": "square", "value": value}]

    def write_outputs(self, records, out, arrays):
        (out / "toy.md").write_text(f"{len(records)} records\n")


def test_resume_skips_finished_cells_and_gives_the_same_records(tmp_path):
    first = run(ToyStudy(), tmp_path, show_progress=False)
    assert len(first.ran) == 6 and not first.skipped
    again_study = ToyStudy()
    again = run(again_study, tmp_path, show_progress=False)
    assert again_study.ran == [] and len(again.skipped) == 6
    assert again.records == first.records
    assert math.isinf(next(r["value"] for r in again.records if r["cell"] == 5))
    stored = json.loads((tmp_path / "results.json").read_text())
    assert next(r for r in stored if r["cell"] == 5)["diverged"] is True
    fresh = run(ToyStudy(), tmp_path, resume=False, show_progress=False)
    assert len(fresh.ran) == 6


def test_a_changed_input_reruns_only_the_cells_it_touches(tmp_path):
    study = ToyStudy()
    keys = [cell_key(study, c) for c in study.cells()]
    assert keys == [cell_key(ToyStudy(), c) for c in range(6)]  # stable across instances
    assert len(set(keys)) == 6
    run(study, tmp_path, show_progress=False)
    rescaled = ToyStudy(scale=2.0)
    run(rescaled, tmp_path, show_progress=False)
    assert sorted(rescaled.ran) == list(range(6))


def test_forward_dynamics_keys_ignore_the_rest_of_the_grid():
    small = ForwardDynamicsStudy(StudySpec(datasets=("kuka",), learners=("linear",)))
    large = ForwardDynamicsStudy(StudySpec(datasets=("kuka",), learners=("linear", "persistence")))
    tuned = ForwardDynamicsStudy(
        StudySpec(
            datasets=("kuka",),
            learners=("linear", "persistence"),
            learner_params={"persistence": {"x": 1}},
        )
    )
    for cell in small.cells():
        assert cell_key(small, cell) == cell_key(large, cell) == cell_key(tuned, cell)
    persistence = [c for c in large.cells() if c.learner == "persistence"]
    assert all(cell_key(large, c) != cell_key(tuned, c) for c in persistence)


def test_a_failed_cell_is_recorded_and_the_others_finish(tmp_path):
    summary = run(ToyStudy(broken=True), tmp_path, show_progress=False)
    assert list(summary.failed) == ["toy/3"]
    assert "cell 3 is broken" in summary.failed["toy/3"]
    assert len(summary.records) == 5
    stored = ResultStore(tmp_path).get(cell_key(ToyStudy(), 3))
    assert stored["status"] == "error" and "RuntimeError" in stored["error"]
    # A rerun retries only the failed cell.
    fixed = ToyStudy()
    run(fixed, tmp_path, show_progress=False)
    assert fixed.ran == [3]


def test_fail_fast_stops_at_the_first_failure(tmp_path):
    study = ToyStudy(broken=True)
    summary = run(study, tmp_path, fail_fast=True, show_progress=False)
    assert summary.failed and 4 not in study.ran and 5 not in study.ran


def test_parquet_holds_the_same_records(tmp_path):
    pq = pytest.importorskip("pyarrow.parquet")
    run(ToyStudy(), tmp_path, show_progress=False)
    rows = pq.read_table(tmp_path / "results.parquet").to_pylist()
    # A column missing from a record is null in its row.
    rows = [{k: v for k, v in r.items() if v is not None or k == "value"} for r in rows]
    assert rows == json.loads((tmp_path / "results.json").read_text())


def test_process_pool_gives_the_same_records(tmp_path):
    serial = run(ToyStudy(), tmp_path / "serial", show_progress=False)
    pooled = run(ToyStudy(), tmp_path / "pool", jobs=2, show_progress=False)
    key = lambda r: r["cell"]  # noqa: E731
    assert sorted(pooled.records, key=key) == sorted(serial.records, key=key)


def test_the_study_gives_identical_records_in_process_and_in_a_pool(tmp_path):
    # To the last bit: every cell runs with one BLAS thread wherever it runs.
    serial = run_study(SMALL_FD, tmp_path / "serial", show_progress=False)
    pooled = run_study(SMALL_FD, tmp_path / "pool", jobs=2, show_progress=False)
    assert _by_cell(pooled.records) == _by_cell(serial.records)


SMALL_FD = StudySpec(
    datasets=("kuka",),
    learners=("pcesn", "linear"),
    protocols=("one-step", "rollout"),
    folds=(0, 1),
    learner_params={"pcesn": {"n_reservoir": 50}},
)


def _by_cell(records):
    return sorted(records, key=lambda r: json.dumps(r, sort_keys=True))


def test_ray_engine_gives_the_local_records(tmp_path, ray_runtime):
    local = run_study(SMALL_FD, tmp_path / "local", show_progress=False)
    ray_run = run_study(SMALL_FD, tmp_path / "ray", jobs=2, engine="ray", show_progress=False)
    assert _by_cell(ray_run.records) == _by_cell(local.records)
    meta = json.loads((tmp_path / "ray" / "spec.json").read_text())
    assert meta["engine"] == "ray" and meta["wall_seconds"] > 0


def test_a_killed_run_resumes_with_only_the_missing_cells(tmp_path):
    out = tmp_path / "fd"
    spec = tmp_path / "spec.yaml"
    StudySpec(learner_params={"pcesn": {"n_reservoir": 60}}).to_yaml(spec)
    cmd = [sys.executable, "-m", "robomodel.cli", "bench", "forward-dynamics", "--spec", str(spec)]
    cmd += ["--dataset", "kuka", "--learners", "pcesn,linear", "--protocols", "one-step"]
    cmd += ["--out", str(out), "--quiet"]
    env = {**os.environ, "PYTHONUNBUFFERED": "1"}
    proc = subprocess.Popen(cmd, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    cells_dir = out / "cells"
    deadline = time.monotonic() + 120
    while time.monotonic() < deadline and proc.poll() is None:
        if cells_dir.exists() and len(list(cells_dir.glob("*.json"))) >= 2:
            break
        time.sleep(0.05)
    proc.send_signal(signal.SIGKILL)
    proc.wait()
    done_before = {p.name for p in cells_dir.glob("*.json")}
    assert 2 <= len(done_before) < 20, "the run must be killed midway"
    mtimes = {p.name: p.stat().st_mtime_ns for p in cells_dir.glob("*.json")}
    result = subprocess.run(cmd, env=env, capture_output=True, text=True, timeout=600)
    assert result.returncode == 0, result.stderr
    assert f"{len(done_before)} cells were already in" in result.stdout
    assert len(list(cells_dir.glob("*.json"))) == 20
    for name, mtime in mtimes.items():
        assert (cells_dir / name).stat().st_mtime_ns == mtime  # finished cells untouched
    records = json.loads((out / "results.json").read_text())
    assert {(r["learner"], r["fold"]) for r in records} == {
        (learner, f) for learner in ("pcesn", "linear") for f in range(10)
    }


def test_spec_round_trips_through_yaml(tmp_path):
    spec = StudySpec(
        datasets=("kuka",),
        learners=("pcesn",),
        folds=(0, 2),
        learner_params={"pcesn": {"n_reservoir": 50}},
    )
    spec.to_yaml(tmp_path / "spec.yaml")
    assert StudySpec.from_yaml(tmp_path / "spec.yaml") == spec
    (tmp_path / "bad.yaml").write_text("forward-dynamics:\n  learnrs: [pcesn]\n")
    from robomodel.errors import ConfigError

    with pytest.raises(ConfigError, match="unknown setting"):
        StudySpec.from_yaml(tmp_path / "bad.yaml")
    assert Path(tmp_path / "spec.yaml").read_text().startswith("forward-dynamics:")


class FigureStudy(ToyStudy):
    """Cells that give their figure data as arrays beside the records."""

    def run_cell(self, cell):
        records = super().run_cell(cell)
        return CellOutput(records, {"curve": np.linspace(0, cell, 5), "hits": np.arange(cell)})

    def write_outputs(self, records, out, arrays):
        self.seen = arrays


def test_a_cells_arrays_reach_write_outputs_and_survive_a_resume(tmp_path):
    first = FigureStudy(n=3)
    run(first, tmp_path, show_progress=False)
    again = FigureStudy(n=3)
    summary = run(again, tmp_path, show_progress=False)
    assert again.ran == [] and sorted(again.seen) == ["toy/0", "toy/1", "toy/2"]
    for label, arrays in first.seen.items():
        assert arrays["curve"].tobytes() == again.seen[label]["curve"].tobytes()
        assert arrays["hits"].tolist() == again.seen[label]["hits"].tolist()
    assert summary.arrays.keys() == again.seen.keys()
    # Figure data never enters the results.
    assert all(set(r) == {"cell", "metric", "value"} for r in summary.records)


class NumericalNote(UserWarning):
    """A library's warning, as GPyTorch's jitter notes are."""


@dataclass
class NoisyStudy(ToyStudy):
    """Cells 1 and 4 warn as a library does (cell 4 twice, with two texts); cell 2 warns as
    robomodel does (pointing into robomodel's code); cell 5 warns into a filter that ignores
    it."""

    name: str = "noisy"

    def run_cell(self, cell):
        import warnings

        import robomodel

        if cell in (1, 4):
            warnings.warn("added jitter of 1e-08\nsecond line", NumericalNote, stacklevel=1)
        if cell == 4:
            warnings.warn("added jitter of 1e-07", NumericalNote, stacklevel=1)
        if cell == 2:
            warnings.warn_explicit(
                "GaussianProcess: kept the best hyperparameters",
                RuntimeWarning,
                filename=robomodel.__file__,
                lineno=1,
            )
        if cell == 5:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                warnings.warn("nobody hears this", NumericalNote, stacklevel=1)
        return super().run_cell(cell)


@pytest.mark.parametrize("jobs", [1, 2])
def test_cells_warnings_are_told_once_per_kind_at_the_end(tmp_path, capfd, jobs):
    summary = run(NoisyStudy(), tmp_path, jobs=jobs, show_progress=False)
    captured = capfd.readouterr()
    assert "jitter" not in captured.err and "jitter" not in captured.out  # not streamed
    note = f"{__name__}.NumericalNote"
    assert summary.warnings() == [
        "RuntimeWarning, raised by robomodel: GaussianProcess: kept the best hyperparameters "
        "(once, in cell toy/2)",
        f"{note}: added jitter of 1e-08 (2 times, in 2 cells: toy/1, toy/4)",
        f"{note}: added jitter of 1e-07 (once, in cell toy/4)",
    ]
    kinds = json.loads((tmp_path / "spec.json").read_text())["warnings"]
    assert [(k["message"], k["count"], k["cells"]) for k in kinds] == [
        ("GaussianProcess: kept the best hyperparameters", 1, ["toy/2"]),
        ("added jitter of 1e-08", 2, ["toy/1", "toy/4"]),
        ("added jitter of 1e-07", 1, ["toy/4"]),
    ]
    assert [k["robomodel"] for k in kinds] == [True, False, False]
    # A resumed run runs nothing, so it has nothing to tell; its spec.json says none.
    again = run(NoisyStudy(), tmp_path, jobs=jobs, show_progress=False)
    assert again.warnings() == [] and "warnings" not in json.loads(
        (tmp_path / "spec.json").read_text()
    )


def test_a_warning_a_filter_makes_an_error_fails_its_cell(tmp_path):
    import warnings

    with warnings.catch_warnings():
        warnings.simplefilter("error", NumericalNote)
        summary = run(NoisyStudy(), tmp_path, show_progress=False)
    assert sorted(summary.failed) == ["toy/1", "toy/4"]
    assert "NumericalNote: added jitter" in summary.failed["toy/1"]


def test_the_summary_names_the_files_the_study_wrote(tmp_path):
    (tmp_path / "notes.txt").write_text("the user's")
    summary = run(ToyStudy(), tmp_path, show_progress=False)
    assert summary.outputs == ["toy.md"]

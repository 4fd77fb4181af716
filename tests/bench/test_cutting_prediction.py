"""The cutting-prediction bench end to end on a few cuts: records, table, figure, progress."""

import json
import pickle

import pytest
from typer.testing import CliRunner

from robomodel.bench.engine import cell_key, run
from robomodel.bench.studies import cutting_prediction as cutting
from robomodel.cli import app
from robomodel.collect.cutting import collect_cuts
from robomodel.control.stiffness import StiffnessParams
from robomodel.errors import ConfigError, DataError, RobomodelError
from robomodel.models import sequence_baselines as sb

runner = CliRunner()


@pytest.fixture(scope="module")
def cuts_file(tmp_path_factory):
    tuned = {"potato": StiffnessParams(0.015, 0.12, 800, 800)}
    data = collect_cuts(
        8, seed=0, classes=("tofu", "cheddar", "potato"), tuned_classes=("potato",), tuned=tuned
    )
    return data.save(tmp_path_factory.mktemp("cuts") / "cuts.npz")


@pytest.fixture(scope="module")
def other_cuts_file(tmp_path_factory):
    """Other cuts (another seed, one class): other data for the same settings."""
    data = collect_cuts(4, seed=1, classes=("tofu",), tuned_classes=())
    return data.save(tmp_path_factory.mktemp("other") / "cuts.npz")


def test_bench_writes_records_table_and_figure_and_reports_progress(
    cuts_file, tmp_path, monkeypatch
):
    def tiny_rnn(seed: int) -> sb.RecurrentSequence:
        return sb.RecurrentSequence(hidden=8, stride=40, max_epochs=2, random_state=seed)

    monkeypatch.setitem(cutting.MODELS, "rnn", tiny_rnn)
    heard: list[str] = []
    models = ["persistence", "linear-ss", "rnn"]
    cutting.run_cutting_prediction(tmp_path, models=models, data=cuts_file, progress=heard.append)

    records = json.loads((tmp_path / "results.json").read_text())
    for name in models:
        mine = [r for r in records if r["model"] == name and r["metric"] == "mean_l2_mm"]
        assert [r["horizon_s"] for r in mine] == [round(k / 100, 4) for k in range(1, 51)]
        assert all(r["value"] > 0 for r in mine)
    err = {
        r["model"]: r["value"]
        for r in records
        if r["metric"] == "mean_l2_mm" and r["horizon_s"] == 0.5
    }
    assert err["linear-ss"] < err["persistence"]
    table = (tmp_path / "results.md").read_text()
    assert all(f"| {name} |" in table for name in models)
    assert (tmp_path / "error_vs_horizon.png").stat().st_size > 10_000
    assert "fitting persistence" in heard and "testing rnn" in heard
    assert any(msg.startswith("fitting rnn: epoch 1 of") for msg in heard)


def test_unknown_model_is_a_config_error_and_writes_nothing(cuts_file, tmp_path):
    with pytest.raises(ConfigError, match="unknown models"):
        cutting.run_cutting_prediction(tmp_path / "out", models=["lstm"], data=cuts_file)
    assert not (tmp_path / "out").exists()


# -- on the engine: resume, failures, Ray, the command line ------------------------------------

FAST = ("persistence", "linear-ss")
TIMING = ("predict_seconds", "fit_seconds")


def _study(cuts_file, models=FAST, seed=0):
    spec = cutting.CuttingPredictionSpec(models=tuple(models), seed=seed, data=str(cuts_file))
    return cutting.CuttingPredictionStudy(spec, cuts_file)


def _results(records):
    """The records but their timings, in a comparable order."""
    kept = [r for r in records if r["metric"] not in TIMING]
    return sorted(kept, key=lambda r: json.dumps(r, sort_keys=True))


def _table_but_times(path):
    """results.md without its two timing columns (predict and fit)."""
    return [line.rsplit("|", 3)[0] for line in path.read_text().splitlines()]


def test_a_rerun_takes_every_model_from_the_store_with_the_same_records_and_table(
    cuts_file, tmp_path
):
    first = run(_study(cuts_file), tmp_path, show_progress=False)
    assert first.ran == list(FAST) and not first.failed
    table = (tmp_path / "results.md").read_text()
    again = run(_study(cuts_file), tmp_path, show_progress=False)
    assert again.ran == [] and again.skipped == list(FAST)
    assert again.records == first.records  # timings too: they come from the store
    assert (tmp_path / "results.md").read_text() == table
    assert json.loads((tmp_path / "spec.json").read_text())["spec"]["models"] == list(FAST)
    # The wrapper returns what the store holds, and fits nothing again.
    records = cutting.run_cutting_prediction(tmp_path, models=FAST, data=cuts_file)
    assert records == first.records
    # A run killed before linear-ss finished: the rerun fits linear-ss only.
    (tmp_path / "cells" / f"{cell_key(_study(cuts_file), 'linear-ss')}.json").unlink()
    resumed = run(_study(cuts_file), tmp_path, show_progress=False)
    assert resumed.ran == ["linear-ss"] and resumed.skipped == ["persistence"]
    assert _results(resumed.records) == _results(first.records)


def test_keys_follow_the_model_the_seed_and_the_data_not_the_other_models(
    cuts_file, other_cuts_file
):
    one = _study(cuts_file, models=("linear-ss",))
    both = _study(cuts_file)
    assert cell_key(one, "linear-ss") == cell_key(both, "linear-ss")
    assert cell_key(one, "linear-ss") != cell_key(_study(cuts_file, seed=1), "linear-ss")
    assert cell_key(one, "linear-ss") != cell_key(_study(other_cuts_file), "linear-ss")


class _Broken:
    def fit(self, X, U):
        raise RuntimeError("this model cannot be fitted")


def test_a_failing_model_does_not_stop_the_others(cuts_file, tmp_path, monkeypatch):
    monkeypatch.setitem(cutting.MODELS, "broken", lambda seed: _Broken())
    models = ("persistence", "broken", "linear-ss")
    summary = run(_study(cuts_file, models), tmp_path, show_progress=False)
    assert list(summary.failed) == ["broken"] and "cannot be fitted" in summary.failed["broken"]
    assert {r["model"] for r in summary.records} == {"persistence", "linear-ss"}
    table = (tmp_path / "results.md").read_text()
    assert "| persistence |" in table and "| linear-ss |" in table and "broken" not in table
    with pytest.raises(RobomodelError, match="1 models failed \\(broken\\)"):
        cutting.run_cutting_prediction(tmp_path, models=models, data=cuts_file)


def test_a_changed_cuts_file_fails_the_cell_instead_of_mixing_data(cuts_file, other_cuts_file):
    study = _study(cuts_file)
    study.data_checksum("persistence")  # the driver's checksum, sent to the workers
    worker = pickle.loads(pickle.dumps(study))
    assert worker._loaded is None  # the cuts are read where the cell runs, not shipped
    worker.cuts = other_cuts_file  # as if another run had rewritten the file meanwhile
    with pytest.raises(DataError, match="cuts changed"):
        worker.run_cell("persistence")


def test_ray_gives_the_local_records(cuts_file, tmp_path, ray_runtime):
    local = run(_study(cuts_file), tmp_path / "local", show_progress=False)
    ray_run = run(_study(cuts_file), tmp_path / "ray", engine="ray", jobs=2, show_progress=False)
    assert not ray_run.failed and _results(ray_run.records) == _results(local.records)
    assert _table_but_times(tmp_path / "ray" / "results.md") == _table_but_times(
        tmp_path / "local" / "results.md"
    )


def test_the_command_resumes_runs_a_pool_and_exits_1_on_a_failed_model(
    cuts_file, tmp_path, monkeypatch
):
    out = tmp_path / "out"
    base = ["bench", "cutting-prediction", "--data", str(cuts_file), "--out", str(out), "--quiet"]
    first = runner.invoke(app, [*base, "--models", ",".join(FAST), "--jobs", "2"])
    assert first.exit_code == 0, first.output
    assert "| linear-ss |" in first.output
    records = json.loads((out / "results.json").read_text())
    again = runner.invoke(app, [*base, "--models", ",".join(FAST)])
    assert again.exit_code == 0, again.output
    meta = json.loads((out / "spec.json").read_text())
    assert meta["cells"]["ran"] == 0 and meta["cells"]["skipped"] == 2
    assert json.loads((out / "results.json").read_text()) == records
    fresh = runner.invoke(app, [*base, "--models", "persistence", "--no-resume"])
    assert fresh.exit_code == 0 and json.loads((out / "spec.json").read_text())["cells"]["ran"] == 1

    monkeypatch.setitem(cutting.MODELS, "broken", lambda seed: _Broken())
    bad = runner.invoke(app, [*base, "--models", "persistence,broken", "--fail-fast"])
    assert bad.exit_code == 1 and "1 cells failed" in bad.output


def test_collected_cuts_are_kept_in_the_folder_and_reused_for_the_same_settings(
    cuts_file, tmp_path, monkeypatch
):
    import robomodel.collect.cutting as collect

    calls = []

    def fake_collect(cuts_per_class, *, seed):
        calls.append((cuts_per_class, seed))
        return collect.load_cuts(cuts_file)  # its note: seed 0, 8 cuts per class

    monkeypatch.setattr(collect, "collect_cuts", fake_collect)
    spec = cutting.CuttingPredictionSpec(models=FAST, seed=0, cuts_per_class=8)
    path = cutting.prepare_cuts(tmp_path, spec)
    assert path == tmp_path / "cuts.npz" and calls == [(8, 0)]
    assert cutting.prepare_cuts(tmp_path, spec) == path and calls == [(8, 0)]
    reseeded = cutting.CuttingPredictionSpec(models=FAST, seed=1, cuts_per_class=8)
    cutting.prepare_cuts(tmp_path, reseeded)
    assert calls == [(8, 0), (8, 1)]
    given = cutting.CuttingPredictionSpec(models=FAST, data=str(cuts_file))
    assert cutting.prepare_cuts(tmp_path / "other", given) == cuts_file and len(calls) == 2

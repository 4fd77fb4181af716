"""The cutting-prediction bench end to end on a few cuts: records, table, figure, progress."""

import json

import pytest

from robomodel.bench import cutting
from robomodel.collect.cutting import collect_cuts
from robomodel.control.stiffness import StiffnessParams
from robomodel.errors import ConfigError
from robomodel.models import sequence_baselines as sb


@pytest.fixture(scope="module")
def cuts_file(tmp_path_factory):
    tuned = {"potato": StiffnessParams(0.015, 0.12, 800, 800)}
    data = collect_cuts(
        8, seed=0, classes=("tofu", "cheddar", "potato"), tuned_classes=("potato",), tuned=tuned
    )
    return data.save(tmp_path_factory.mktemp("cuts") / "cuts.npz")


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

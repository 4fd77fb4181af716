import json

from typer.testing import CliRunner

from robomodel.bench.studies.ik_study import IkStudy, IkStudySpec, StudyCell
from robomodel.cli import app

runner = CliRunner()

SMALL = IkStudySpec(
    samples_small=600,
    samples=400,
    max_epochs=3,
    patience=2,
    epoch_caps={"deep-mlp": 1, "cnn": 1, "lstm": 1},
    train_caps={"lstm": 100, "deep-mlp": 200},
    ours_epochs=3,
    ours_params={"num_layers": [2], "units": [32], "activation": "silu"},
)


def test_every_table_has_its_cells_and_the_study_column():
    cells = IkStudy(SMALL).cells()
    tables = {c.table for c in cells}
    assert tables == {"encoding", "scaler", "network", "curriculum", "classic"}
    assert len(cells) == 4 + 5 + 6 + 5 + 1


def test_a_curriculum_cell_and_the_classic_table(tmp_path):
    study = IkStudy(SMALL)
    records = study.run_cell(StudyCell("curriculum", "count-plateau"))
    metrics = {r["metric"] for r in records}
    assert {"mse", "position_error_m", "orientation", "orientation_error_rad"} <= metrics
    classic = study.run_cell(StudyCell("classic", "solvers"))
    failures = {r["method"]: r["value"] for r in classic if r["metric"] == "failures"}
    assert failures["hybrid (ours)"] <= 1  # of 40 test poses
    assert failures["nr"] > failures["hybrid (ours)"]
    study.write_outputs(records + classic, tmp_path, {})
    text = (tmp_path / "results.md").read_text()
    assert "Table 5" in text and "Table 6" in text and "9456" in text
    assert (tmp_path / "ik_study.png").stat().st_size > 1000


def test_the_command_runs_one_table(tmp_path):
    args = ["bench", "ik-study", "--out", str(tmp_path), "--tables", "encoding"]
    args += ["--samples-small", "500", "--max-epochs", "2", "--quiet"]
    result = runner.invoke(app, args)
    assert result.exit_code == 0, result.output
    records = json.loads((tmp_path / "results.json").read_text())
    assert {r["variant"] for r in records} == {"none", "quaternion", "matrix", "6d"}
    bad = runner.invoke(app, ["bench", "ik-study", "--out", str(tmp_path), "--tables", "x"])
    assert bad.exit_code == 1

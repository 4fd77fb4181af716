"""``--spec FILE``: every study reruns the spec.json of a results folder, and refuses edits."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import pytest
from typer.testing import CliRunner

from robomodel.bench import registry
from robomodel.bench.specs import read_study_spec, settings_from_dict
from robomodel.bench.studies.adaptation import AdaptationSettings, AdaptationStudy
from robomodel.bench.studies.cutting_control import CuttingControlSpec, CuttingControlStudy
from robomodel.bench.studies.cutting_prediction import CuttingPredictionSpec
from robomodel.bench.studies.forward_dynamics import ForwardDynamicsStudy, StudySpec
from robomodel.bench.studies.ik_bench import IkBenchSpec, IkBenchStudy
from robomodel.bench.studies.ik_study import IkStudy, IkStudySpec
from robomodel.bench.studies.regression import RegressionSpec, RegressionStudy
from robomodel.bench.studies.rmrc import RMRCSettings, RMRCStudy
from robomodel.bench.studies.tracking import TrackingSpec, TrackingStudy
from robomodel.cli import app
from robomodel.errors import ConfigError

runner = CliRunner()


def _plain(value: Any) -> Any:
    return json.loads(json.dumps(value))


# Non-default settings, so that a round trip that fell back on a default would show.
STUDIES = [
    ForwardDynamicsStudy(StudySpec(datasets=("kuka",), learners=("linear",), seed=3)),
    RegressionStudy(RegressionSpec(learners=("ls", "rbd"), folds=(0,), seed=4, split="random")),
    TrackingStudy(TrackingSpec("planar-3r", ("pd", "fel:lwpr"), {"fel:lwpr": 3}, 5, 0.5)),
    RMRCStudy(RMRCSettings("planar-2r", 6, ("true", "learned"), "lwpr", ("rbd",), n_goals=3)),
    AdaptationStudy(AdaptationSettings("planar-3r", 7, "rls", 2, 3, 4, strength=9.0)),
    IkStudy(IkStudySpec(samples=500, samples_small=400, max_epochs=3, tables=("encoding",))),
    IkBenchStudy(IkBenchSpec(n_poses=5, solvers=("nr",), seed=8)),
    CuttingControlStudy(CuttingControlSpec(seed=9, trials=2)),
]


@pytest.mark.parametrize("study", STUDIES, ids=lambda s: s.name)
def test_a_run_s_spec_builds_the_same_study(study, tmp_path):
    written = _plain(study.spec_dict())
    again = type(study).from_spec(written, "spec.json", tmp_path)
    assert _plain(again.spec_dict()) == written


def test_every_registered_study_reads_spec_files():
    for name in registry.names():
        assert callable(getattr(registry.get(name).load(), "from_spec", None)), name


def test_cutting_prediction_settings_round_trip():
    spec = CuttingPredictionSpec(models=("knn", "gp"), seed=2, cuts_per_class=5)
    again = settings_from_dict(CuttingPredictionSpec, _plain(spec.to_dict()), "spec.json")
    assert again.to_dict() == spec.to_dict()


def test_an_edited_derived_value_or_an_unknown_field_is_refused(tmp_path):
    written = _plain(RMRCStudy(RMRCSettings("planar-2r")).spec_dict())
    with pytest.raises(ConfigError, match=r"spec.json: field 'span' is derived"):
        RMRCStudy.from_spec({**written, "span": written["span"] * 2}, "spec.json", tmp_path)
    with pytest.raises(ConfigError, match=r"spec.json: unknown field 'goalz'"):
        RMRCStudy.from_spec({**written, "goalz": 3}, "spec.json", tmp_path)
    with pytest.raises(ConfigError, match=r"spec.json: .*n_goals"):
        RMRCStudy.from_spec({**written, "n_goals": "many"}, "spec.json", tmp_path)


def test_a_results_spec_of_another_study_is_refused(tmp_path):
    path = tmp_path / "spec.json"
    path.write_text(json.dumps({"study": "tracking", "spec": {"arm": "planar-2r"}}))
    with pytest.raises(ConfigError, match="the spec of a 'tracking' run, not of 'rmrc'"):
        read_study_spec(path, "rmrc")
    assert read_study_spec(path, "tracking") == ({"arm": "planar-2r"}, True)
    yaml = tmp_path / "settings.yaml"
    yaml.write_text("rmrc:\n  n_goals: 4\n")  # a YAML of settings, under the study's name
    assert read_study_spec(yaml, "rmrc") == ({"n_goals": 4}, False)


def test_every_committed_results_spec_builds_the_study_that_wrote_it(tmp_path):
    """The spec.json beside each committed table reruns it (robomodel bench NAME --spec)."""
    root = Path(__file__).parents[2] / "docs"
    found = sorted(root.glob("*/spec.json")) + sorted(root.glob("*/*/spec.json"))
    assert len(found) >= 5
    for path in found:
        payload = json.loads(path.read_text())
        name = payload.get("study", "forward-dynamics")
        settings, by_run = read_study_spec(path, name)
        assert by_run, path
        study = registry.get(name).load().from_spec(settings, str(path), tmp_path)
        written = _plain(study.spec_dict())
        assert {k: written[k] for k in settings} == _plain(settings), path


ADAPTATION = ["bench", "adaptation", "--learner", "rls", "--baseline", "1", "--field", "1"]
ADAPTATION += ["--after", "1", "--quiet"]


def test_spec_reruns_a_results_folder_and_seed_replaces_its_seed(tmp_path):
    first = runner.invoke(app, [*ADAPTATION, "--seed", "3", "--out", str(tmp_path / "a")])
    assert first.exit_code == 0, first.output
    spec = tmp_path / "a" / "spec.json"
    again = runner.invoke(
        app, ["bench", "adaptation", "--spec", str(spec), "--quiet", "--out", str(tmp_path / "b")]
    )
    assert again.exit_code == 0, again.output
    a, b = (json.loads((tmp_path / d / "spec.json").read_text())["spec"] for d in "ab")
    assert a == b and a["seed"] == 3 and a["baseline"] == 1
    records = [json.loads((tmp_path / d / "results.json").read_text()) for d in "ab"]
    untimed = [[r for r in rs if "time" not in r["metric"]] for rs in records]
    assert untimed[0] == untimed[1] and len(untimed[0]) > 10
    assert "warning" not in again.output  # a spec.json of today's code sets everything
    reseeded = runner.invoke(
        app, ["bench", "adaptation", "--spec", str(spec), "--seed", "4", "--out", str(tmp_path)]
    )
    assert reseeded.exit_code == 0, reseeded.output
    assert json.loads((tmp_path / "spec.json").read_text())["spec"]["seed"] == 4


def test_spec_with_the_study_s_own_options_is_refused_before_any_cell(tmp_path):
    spec = tmp_path / "spec.yaml"
    spec.write_text("adaptation:\n  learner: rls\n")
    result = runner.invoke(
        app,
        ["bench", "adaptation", "--spec", str(spec), "--field", "2", "--out", str(tmp_path / "o")],
    )
    assert result.exit_code == 1
    assert "--spec gives every setting of the study: leave out --field" in result.output
    assert not (tmp_path / "o").exists()


def test_a_setting_newer_than_the_run_is_named_with_the_default_used(tmp_path, monkeypatch):
    from robomodel.bench.engine import RunSummary

    ran = []

    def fake_run(study, out, **kwargs):
        ran.append(study)
        (out / "results.md").write_text("# results\n")
        return RunSummary(records=[])

    monkeypatch.setattr("robomodel.bench.engine.run", fake_run)
    tmp_path.mkdir(exist_ok=True)
    old = Path(__file__).parents[2] / "docs/control-rmrc/planar-3r-no-broyden/spec.json"
    result = runner.invoke(app, ["bench", "rmrc", "--spec", str(old), "--out", str(tmp_path)])
    assert result.exit_code == 0, result.output
    assert "sets no 'broyden'" in result.output and "True, is used" in result.output
    assert ran[0].settings.n_goals == 6

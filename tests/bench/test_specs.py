"""Benchmark specs: a schema per kind, one safe loader, a named one-line error for each fault.

Every spec file a user writes or gets goes through :func:`robomodel.bench.specs.load_spec`:
the property is that it gives back a spec whose fields have the documented types and
ranges, or raises ConfigError naming the file and the field; never another exception,
never a guess (a bare string for a list), never a silently ignored typo.
"""

from __future__ import annotations

import dataclasses
import inspect
import json
import math
import os
from pathlib import Path
from typing import Any

import pytest
import yaml
from hypothesis import given
from hypothesis import strategies as st
from jsonschema import Draft202012Validator

from robomodel.bench import specs
from robomodel.bench.studies import adaptation, forward_dynamics, ik_study, regression, rmrc
from robomodel.bench.studies.adaptation import AdaptationSettings
from robomodel.bench.studies.forward_dynamics import StudySpec
from robomodel.bench.studies.ik_study import IkStudySpec
from robomodel.bench.studies.regression import RegressionSpec
from robomodel.bench.studies.rmrc import RMRCSettings
from robomodel.errors import ConfigError

DOCS = Path(__file__).resolve().parents[2] / "docs"
VALID = {
    "datasets": ["kuka"],
    "learners": ["linear", "pcesn"],
    "protocols": ["one-step", "rollout"],
    "folds": [0, 2],
    "seed": 7,
    "horizons": [100, 200],
    "horizon_warmup": 50,
    "convergence_sizes": [1, 2],
    "timing_checkpoints": [1000],
    "timing_refit_sizes": [250],
    "learner_params": {"pcesn": {"n_reservoir": 50, "leak_rate": 0.3}},
    "data_rate_hz": 100.0,
    "tuning": {"learner": "pcesn", "pool": [7, 8, 9], "best_value": -3.5, "storage": None},
}


def _error(call: Any) -> str:
    """The message of the ConfigError ``call`` raises (the test fails on any other outcome)."""
    with pytest.raises(ConfigError) as info:
        call()
    message = str(info.value)
    assert "\n" not in message, "an error is one line"
    return message


def _spec_file(tmp_path: Path, body: Any, name: str = "spec.yaml") -> Path:
    path = tmp_path / name
    path.write_text(body if isinstance(body, str) else yaml.safe_dump(body))
    return path


# ---------------------------------------------------------------- the schemas


def _settings_fields(cls: type) -> set[str]:
    if dataclasses.is_dataclass(cls):
        return {f.name for f in dataclasses.fields(cls)}
    return set(inspect.signature(cls.__init__).parameters) - {"self"}


@pytest.mark.parametrize(
    ("module", "cls"),
    [
        (forward_dynamics, StudySpec),
        (regression, RegressionSpec),
        (ik_study, IkStudySpec),
        (rmrc, RMRCSettings),
        (adaptation, AdaptationSettings),
    ],
)
def test_each_spec_kind_has_a_valid_schema_of_exactly_its_settings(module, cls):
    Draft202012Validator.check_schema(module.SCHEMA)
    assert set(specs.schema_fields(module.SCHEMA)) == _settings_fields(cls)
    # The defaults are valid under it.
    settings = cls()
    # Private attributes are what the settings resolve (RMRCSettings' robot), not settings.
    public = {k: v for k, v in vars(settings).items() if not k.startswith("_")}
    payload = settings.to_dict() if dataclasses.is_dataclass(cls) else public
    specs.check(json.loads(json.dumps(payload)), module.SCHEMA)


def _committed_specs() -> list[Path]:
    return sorted(DOCS.rglob("spec.json"))


def test_every_committed_spec_still_validates_and_round_trips():
    """The results under docs/ were made from these specs: they must load unchanged."""
    files = _committed_specs()
    assert len(files) >= 6, "the committed results folders hold their spec.json"
    derived = set(RMRCSettings().to_dict()) - set(vars(RMRCSettings()))
    for path in files:
        payload = json.loads(path.read_text())
        study = payload.get("study", "forward-dynamics")  # early forward-dynamics runs lack it
        if study not in ("rmrc", "adaptation"):
            spec = StudySpec.from_dict(payload["spec"], source=str(path))
            again = json.loads(json.dumps(spec.to_dict()))
            assert again == {"tuning": None, **payload["spec"]}, path
            continue
        # Written by the engine, the settings are under "spec"; by the old loops, at the top.
        payload = {"study": study, **payload["spec"]} if "spec" in payload else payload
        if study == "rmrc":
            settings = {k: v for k, v in payload.items() if k != "study" and k not in derived}
            specs.check(settings, rmrc.SCHEMA, str(path))
            # Rebuilt, the settings give the same values, the derived ones included (an older
            # file may lack a setting added since; its default applies).
            built = json.loads(json.dumps(RMRCSettings(**settings).to_dict()))
            assert {k: built[k] for k in payload if k != "study"} == settings | {
                k: payload[k] for k in derived
            }, path
        else:
            settings = {k: v for k, v in payload.items() if k != "study"}
            specs.check(settings, adaptation.SCHEMA, str(path))
            assert AdaptationSettings(**settings).to_dict() == settings, path


# ---------------------------------------------------------------- the cases


def test_a_seed_that_is_no_integer_names_the_file_and_the_field(tmp_path):
    path = _spec_file(tmp_path, "forward-dynamics:\n  seed: abc\n")
    message = _error(lambda: StudySpec.from_yaml(path))
    assert message == f"{path}: field 'seed': 'abc' is not of type 'integer'"


def test_a_bare_string_for_a_list_is_refused_not_iterated(tmp_path):
    path = _spec_file(tmp_path, "learners: linear\n")
    message = _error(lambda: StudySpec.from_yaml(path))
    assert str(path) in message and "field 'learners'" in message
    assert "expected a list, e.g. ['linear']" in message


@pytest.mark.parametrize(
    ("change", "field", "words"),
    [
        ({"seed": -1}, "seed", "minimum of 0"),
        ({"seed": 2**32}, "seed", "maximum"),
        ({"seed": True}, "seed", "not of type 'integer'"),
        ({"seed": 1.0}, "seed", "not of type 'integer'"),
        ({"folds": [0, 0]}, "folds", "repeated"),
        ({"folds": []}, "folds", "at least 1"),
        ({"folds": [-1]}, "folds[0]", "minimum of 0"),
        ({"protocols": ["vibes"]}, "protocols[0]", "not one of one-step"),
        ({"learners": ["magic"]}, "learners[0]", "unknown learner 'magic'"),
        ({"learners": [["linear"]]}, "learners[0]", "not of type 'string'"),
        ({"horizons": [10**30]}, "horizons[0]", "maximum"),
        ({"data_rate_hz": 0}, "data_rate_hz", "not more than 0"),
        ({"learner_params": {"pcsen": {}}}, "learner_params", "no learner 'pcsen'"),
        ({"learner_params": {"pcesn": 3}}, "learner_params.pcesn", "not of type 'object'"),
        ({"tuning": [1]}, "tuning", "not of type 'object' or 'null'"),
    ],
)
def test_wrong_values_name_the_file_and_the_field(tmp_path, change, field, words):
    path = _spec_file(tmp_path, {**VALID, **change})
    message = _error(lambda: StudySpec.from_yaml(path))
    assert message.startswith(f"{path}: field '{field}': "), message
    assert words in message


def test_an_unknown_setting_is_refused_with_the_allowed_ones(tmp_path):
    path = _spec_file(tmp_path, {"forward-dynamics": {**VALID, "learnrs": ["linear"]}})
    message = _error(lambda: StudySpec.from_yaml(path))
    assert "unknown setting(s) 'learnrs'" in message
    assert "allowed: datasets, learners, protocols" in message


@pytest.mark.parametrize(
    ("text", "words"),
    [
        ("seed: 1\nseed: 2\n", "repeated key 'seed' at line 2"),
        ("!!python/object/apply:os.system ['true']\n", "could not determine a constructor"),
        ("seed: [1\n", "not valid YAML"),
        ("", "not an empty file"),
        ("- linear\n", "not a list"),
        ("just words\n", "not a str"),
        ("forward-dynamics: {seed: 1}\nextra: 2\n", "must be the only top-level key"),
        ("forward-dynamics: [1]\n", "field 'forward-dynamics'"),
        ("seed: 2001-01-01\n", "a date is not spec data"),
        ("seed: .nan\n", "nan is not a finite number"),
        ("learner_params: {pcesn: {leak_rate: .inf}}\n", "inf is not a finite number"),
        ("1: linear\n", "key 1 is not a string"),
        ("? [a, b]\n: 1\n", "unhashable key"),
        ("a: &a [*a]\n", "nested deeper than"),
        ("[" * 2000 + "]" * 2000, "nesting depth"),
    ],
)
def test_hostile_yaml_files_are_named_errors(tmp_path, text, words):
    path = _spec_file(tmp_path, text)
    message = _error(lambda: StudySpec.from_yaml(path))
    assert message.startswith(str(path)) and words in message, message


def test_an_alias_bomb_is_refused_by_its_size_not_expanded(tmp_path):
    lines = ["a0: &a0 [x, x, x, x, x, x, x, x, x, x]"]
    lines += [f"a{i}: &a{i} [{', '.join([f'*a{i - 1}'] * 10)}]" for i in range(1, 9)]
    path = _spec_file(tmp_path, "\n".join(lines) + "\n")  # 10**9 values if expanded
    assert "more than 20,000 values" in _error(lambda: StudySpec.from_yaml(path))


def test_json_specs_refuse_repeated_keys_and_nan(tmp_path):
    for body, words in (
        ('{"seed": 1, "seed": 2}', "repeated key 'seed'"),
        ('{"seed": NaN}', "NaN"),
    ):
        path = _spec_file(tmp_path, body, "spec.json")
        assert words in _error(lambda p=path: specs.load_spec(p, forward_dynamics.SCHEMA))


def test_size_encoding_and_missing_files_are_named(tmp_path):
    big = _spec_file(tmp_path, "seed: 1\n" + "#" * specs.MAX_SPEC_BYTES)
    assert "larger than" in _error(lambda: StudySpec.from_yaml(big))
    binary = tmp_path / "binary.yaml"
    binary.write_bytes(b"seed: \xff\xfe\n")
    assert "not UTF-8" in _error(lambda: StudySpec.from_yaml(binary))
    assert "cannot read the spec" in _error(lambda: StudySpec.from_yaml(tmp_path / "none.yaml"))
    assert "cannot read the spec" in _error(lambda: StudySpec.from_yaml(tmp_path))


def test_a_valid_spec_round_trips_unchanged(tmp_path):
    spec = StudySpec.from_dict(VALID)
    assert spec.learners == ("linear", "pcesn") and spec.folds == (0, 2)
    assert spec.tuning == VALID["tuning"] and spec.learner_params == VALID["learner_params"]
    spec.to_yaml(tmp_path / "spec.yaml")
    again = StudySpec.from_yaml(tmp_path / "spec.yaml")
    assert again == spec
    assert json.loads(json.dumps(again.to_dict())) == VALID


# ---------------------------------------------------------------- the other spec kinds


@pytest.mark.parametrize(
    ("build", "words"),
    [
        (lambda: RegressionSpec(seed="abc"), "field 'seed': 'abc' is not of type 'integer'"),
        (lambda: RegressionSpec(learners="ls"), "field 'learners': expected a list"),
        (lambda: RegressionSpec(folds=(0, 0)), "field 'folds': has repeated items"),
        (lambda: RegressionSpec(simulate_trajectories=1), "simulate_trajectories"),
        (lambda: RegressionSpec(simulate_duration=math.nan), "not a finite number"),
        (lambda: RegressionSpec(learner_params={"lss": {}}), "unknown learner 'lss'"),
        (lambda: IkStudySpec(tables="classic"), "field 'tables': expected a list"),
        (lambda: IkStudySpec(epoch_caps={"cnnn": 1}), "field 'epoch_caps'"),
        (lambda: IkStudySpec(lr_start=0.0), "field 'lr_start'"),
        (lambda: RMRCSettings(seed=-1), "field 'seed'"),
        (lambda: RMRCSettings(controllers="true"), "field 'controllers': expected a list"),
        (lambda: RMRCSettings(n_goals="x"), "field 'n_goals'"),
        (lambda: AdaptationSettings(baseline=2.5), "field 'baseline'"),
        (lambda: AdaptationSettings(kp=-1.0), "field 'kp'"),
    ],
)
def test_the_other_spec_kinds_refuse_wrong_types_naming_the_field(build, words):
    assert words in _error(build)


def test_an_rmrc_bare_name_is_still_a_list_of_one():
    """The Python API's convenience (dynamics="rbd") is kept; it is not a spec file."""
    assert RMRCSettings(dynamics="rbd").dynamics == ("rbd",)


# ---------------------------------------------------------------- fuzzing

_SCALARS = (
    st.none()
    | st.booleans()
    | st.integers(min_value=-(2**70), max_value=2**70)
    | st.floats(allow_nan=True, allow_infinity=True)
    | st.text(max_size=12)
)
_VALUES = st.recursive(
    _SCALARS,
    lambda inner: (
        st.lists(inner, max_size=4)
        | st.dictionaries(st.text(max_size=8) | st.sampled_from(list(VALID)), inner, max_size=4)
    ),
    max_leaves=20,
)


def _disk(root: Path) -> list[tuple[str, int, int]]:
    return sorted(
        (str(p.relative_to(root)), p.stat().st_size, p.stat().st_mtime_ns) for p in root.rglob("*")
    )


def _well_typed(spec: StudySpec) -> None:
    """What an accepted spec promises: every field of its documented type."""
    for name in ("datasets", "learners", "protocols", "horizons", "convergence_sizes"):
        value = getattr(spec, name)
        assert isinstance(value, tuple) and value and len(set(value)) == len(value)
    assert all(isinstance(s, str) for s in (*spec.datasets, *spec.learners, *spec.protocols))
    assert type(spec.seed) is int and 0 <= spec.seed <= specs.SEED_MAX
    assert spec.folds is None or all(type(f) is int and f >= 0 for f in spec.folds)
    assert all(isinstance(p, dict) for p in spec.learner_params.values())
    assert spec.data_rate_hz is None or (math.isfinite(spec.data_rate_hz) and spec.data_rate_hz)


@given(
    document=_VALUES,
    form=st.sampled_from(["yaml", "json", "section"]),
    raw=st.none() | st.text(max_size=60),
)
def test_fuzz_spec_documents_give_a_spec_or_a_config_error(tmp_path, document, form, raw):
    """Random JSON-ish documents (and random text) as spec files: a well-typed spec, or
    ConfigError; and reading changes nothing on disk."""
    if form == "section":
        document = {"forward-dynamics": document}
    if raw is not None:
        text = raw
    elif form == "json":
        text = json.dumps(document)  # NaN and Infinity too: json writes them
    else:
        text = yaml.safe_dump(document)
    path = tmp_path / f"fuzz.{'json' if form == 'json' else 'yaml'}"
    path.write_text(text)
    before, cwd = _disk(tmp_path), os.getcwd()
    try:
        _well_typed(StudySpec.from_yaml(path))
    except ConfigError as error:
        assert "\n" not in str(error) and str(path) in str(error)
    assert _disk(tmp_path) == before and os.getcwd() == cwd


def _mutations() -> st.SearchStrategy[tuple[str, str, Any]]:
    field = st.sampled_from(list(VALID))
    return st.tuples(
        st.sampled_from(["set", "drop", "add", "wrap", "item", "huge", "stringify"]),
        field,
        _VALUES,
    )


def _mutate(spec: dict[str, Any], how: str, field: str, value: Any) -> dict[str, Any]:
    out = json.loads(json.dumps(spec))
    if field not in out and how not in ("set", "add"):  # dropped by an earlier step
        return out
    if how == "set":
        out[field] = value
    elif how == "drop":
        out.pop(field)
    elif how == "add":
        out[f"{field}_x"] = value
    elif how == "wrap":
        out[field] = [out[field]]
    elif how == "item" and isinstance(out[field], list) and out[field]:
        out[field][0] = value
    elif how == "huge":
        out[field] = 10**400 if isinstance(out[field], int) else [10**400]
    elif how == "stringify":
        out[field] = str(out[field])
    return out


@given(steps=st.lists(_mutations(), min_size=1, max_size=3))
def test_fuzz_spec_mutations_of_a_valid_spec(steps):
    """Wrong types, missing and extra fields, huge numbers and nested lists in a valid spec:
    a well-typed spec (that round-trips) or a ConfigError naming the field; nothing else."""
    payload = VALID
    for how, field, value in steps:
        payload = _mutate(payload, how, field, value)
    try:
        spec = StudySpec.from_dict(payload, source="mutated.yaml")
    except ConfigError as error:
        assert str(error).startswith("mutated.yaml: ") and "\n" not in str(error)
        return
    _well_typed(spec)
    assert StudySpec.from_dict(json.loads(json.dumps(spec.to_dict()))) == spec

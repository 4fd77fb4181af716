"""Benchmark specs: one JSON Schema per kind, one safe loader, one named error.

A spec is what a study run depends on (learners, data sets, folds, seed...).
Each spec kind keeps its JSON Schema next to its class (``SCHEMA`` in
:mod:`~robomodel.bench.studies.forward_dynamics`, :mod:`~robomodel.bench.studies.regression`,
...), built from the small helpers here; :func:`load_spec` reads a spec file
safely and :func:`check` validates plain data against a schema. Every problem
is one :class:`~robomodel.errors.ConfigError` whose one-line message names the
file and the field, so a typo in a spec is never silently ignored:

>>> from robomodel.errors import ConfigError
>>> schema = record({"seed": SEED, "learners": array(string())})
>>> check({"seed": 3, "learners": ["linear"]}, schema, "spec.yaml")
{'seed': 3, 'learners': ['linear']}
>>> try:
...     check({"seed": "abc"}, schema, "spec.yaml")
... except ConfigError as error:
...     print(error)
spec.yaml: field 'seed': 'abc' is not of type 'integer'
>>> try:
...     check({"learners": "linear"}, schema, "spec.yaml")
... except ConfigError as error:
...     print(error)
spec.yaml: field 'learners': expected a list, e.g. ['linear'], not the string 'linear'

Types are JSON's, strictly: an integer is an ``int`` (not ``True``, not
``1.0``), a number is finite (no NaN, no infinity), a list is a list (a bare
string is refused, never iterated letter by letter), and a mapping has only
string keys. Unknown fields are refused with the list of the allowed ones.
"""

from __future__ import annotations

import json
import math
import numbers
import re
import reprlib
from collections.abc import Iterable, Mapping, Sequence
from functools import cache
from pathlib import Path
from typing import Any, ClassVar

from robomodel.errors import ConfigError

__all__ = [
    "COUNT_MAX",
    "MAX_SPEC_BYTES",
    "SEED",
    "SEED_MAX",
    "FromSettings",
    "array",
    "boolean",
    "check",
    "integer",
    "load_spec",
    "mapping",
    "number",
    "read_spec_file",
    "read_study_spec",
    "record",
    "settings_from_dict",
    "string",
]

MAX_SPEC_BYTES = 1 << 20  # a spec is settings, not data: 1 MiB is far more than any needs
MAX_NODES = 20_000  # values in one spec, counted through YAML aliases (no "billion laughs")
MAX_DEPTH = 32  # nesting of lists and mappings
SEED_MAX = 2**32 - 1  # numpy's and scikit-learn's integer seeds end here
COUNT_MAX = 10**9  # sizes, steps, checkpoints: beyond this a run never ends

# ------------------------------------------------------------------ schema helpers


def integer(minimum: int | None = None, maximum: int | None = COUNT_MAX) -> dict[str, Any]:
    """An integer in [minimum, maximum] (either end open when None)."""
    schema: dict[str, Any] = {"type": "integer"}
    if minimum is not None:
        schema["minimum"] = minimum
    if maximum is not None:
        schema["maximum"] = maximum
    return schema


def number(
    minimum: float | None = None,
    maximum: float | None = None,
    *,
    exclusive_minimum: float | None = None,
    exclusive_maximum: float | None = None,
) -> dict[str, Any]:
    """A finite number, bounded where given."""
    schema: dict[str, Any] = {"type": "number"}
    for key, value in (
        ("minimum", minimum),
        ("maximum", maximum),
        ("exclusiveMinimum", exclusive_minimum),
        ("exclusiveMaximum", exclusive_maximum),
    ):
        if value is not None:
            schema[key] = value
    return schema


def boolean() -> dict[str, Any]:
    """True or false (not 0 or 1)."""
    return {"type": "boolean"}


def string(choices: Iterable[str] | None = None) -> dict[str, Any]:
    """A string, one of ``choices`` when given."""
    return {"type": "string"} if choices is None else {"type": "string", "enum": list(choices)}


def array(
    items: dict[str, Any], *, min_items: int = 1, unique: bool = True, nullable: bool = False
) -> dict[str, Any]:
    """A list of ``items``: non-empty and without repeats unless told (``nullable``: or null)."""
    schema: dict[str, Any] = {"type": ["array", "null"] if nullable else "array", "items": items}
    if min_items:
        schema["minItems"] = min_items
    if unique:
        schema["uniqueItems"] = True
    return schema


def mapping(
    values: dict[str, Any] | None = None,
    keys: Iterable[str] | None = None,
    *,
    nullable: bool = False,
) -> dict[str, Any]:
    """A mapping of free names (or of ``keys`` only) to ``values`` (anything when None)."""
    schema: dict[str, Any] = {"type": ["object", "null"] if nullable else "object"}
    if values is not None:
        schema["additionalProperties"] = values
    if keys is not None:
        schema["propertyNames"] = {"enum": list(keys)}
    return schema


def record(properties: dict[str, dict[str, Any]]) -> dict[str, Any]:
    """A mapping of these fields only (each optional: the spec class has a default)."""
    return {"type": "object", "properties": properties, "additionalProperties": False}


SEED = integer(0, SEED_MAX)

# ------------------------------------------------------------------ validation


@cache
def _validator_class() -> Any:
    """Draft 2020-12 with strict types: tuples are arrays (a spec's ``asdict``), ``True`` is
    no integer, ``1.0`` is no integer, and numbers are finite."""
    from jsonschema import Draft202012Validator, validators

    def is_array(_: Any, value: Any) -> bool:
        return isinstance(value, list | tuple)

    def is_integer(_: Any, value: Any) -> bool:
        return isinstance(value, numbers.Integral) and not isinstance(value, bool)

    def is_number(_: Any, value: Any) -> bool:
        if isinstance(value, bool) or not isinstance(value, numbers.Real):
            return False
        return isinstance(value, numbers.Integral) or math.isfinite(value)

    checker = Draft202012Validator.TYPE_CHECKER.redefine_many(
        {"array": is_array, "integer": is_integer, "number": is_number}
    )
    return validators.extend(Draft202012Validator, type_checker=checker)


_SHOW = reprlib.Repr()
_SHOW.maxstring, _SHOW.maxother, _SHOW.maxlist, _SHOW.maxtuple = 60, 60, 6, 6
_SHOW.maxdict, _SHOW.maxlevel = 4, 3
_PLAIN_KEY = re.compile(r"[A-Za-z0-9_\-+:]+")


def _show(value: Any) -> str:
    """A short, one-line repr of a value from a spec (values may be huge or hostile)."""
    return _SHOW.repr(value)


def _where(path: Iterable[Any]) -> str:
    """The JSON path of a field, as a user writes it: ``learner_params.pcesn`` or
    ``learners[2]``."""
    out = ""
    for part in path:
        if isinstance(part, int):
            out += f"[{part}]"
        else:
            name = part if _PLAIN_KEY.fullmatch(str(part)) else _show(part)
            out += f".{name}" if out else name
    return out


def _types(expected: str | list[str]) -> str:
    names = [expected] if isinstance(expected, str) else list(expected)
    return " or ".join(repr(n) for n in names)


def _message(error: Any) -> str:
    """What is wrong, in one line (jsonschema's wording where it is short and clear)."""
    kind, value, instance = error.validator, error.validator_value, error.instance
    if kind == "additionalProperties":
        allowed = list(error.schema.get("properties", {}))
        unknown = [k for k in instance if k not in allowed]
        names = ", ".join(_show(k) for k in unknown[:5]) + (", ..." if len(unknown) > 5 else "")
        return f"unknown setting(s) {names}; allowed: {', '.join(allowed)}"
    if kind == "type":
        wanted = [value] if isinstance(value, str) else list(value)
        if "array" in wanted and isinstance(instance, str):
            return f"expected a list, e.g. [{instance[:40]!r}], not the string {_show(instance)}"
        if "number" in wanted and isinstance(instance, float) and not math.isfinite(instance):
            return f"{instance!r} is not a finite number"
        return f"{_show(instance)} is not of type {_types(value)}"
    if kind == "enum":
        return f"{_show(instance)} is not one of {', '.join(map(str, value))}"
    if kind in ("minimum", "maximum", "exclusiveMinimum", "exclusiveMaximum"):
        words = {
            "minimum": "less than the minimum of",
            "maximum": "more than the maximum of",
            "exclusiveMinimum": "not more than",
            "exclusiveMaximum": "not less than",
        }
        return f"{_show(instance)} is {words[kind]} {value}"
    if kind == "minItems":
        return f"needs at least {value} item(s), got {_show(instance)}"
    if kind == "uniqueItems":
        return f"has repeated items: {_show(instance)}"
    message = str(error.message).replace("\n", " ")
    return message if len(message) <= 300 else message[:297] + "..."


def _check_plain(payload: Any, source: str) -> None:
    """ConfigError unless ``payload`` is plain JSON data of bounded size and depth: mappings
    with string keys, lists, strings, booleans, None and finite numbers. Iterative, and
    counting through shared (aliased) values, so no document can exhaust the stack or the
    time of the schema check."""
    # Each entry: (value, depth, parent entry, key); a field's path is built only for a message.
    stack: list[tuple[Any, int, Any, Any]] = [(payload, 0, None, None)]
    nodes = 0

    def where(entry: tuple[Any, int, Any, Any]) -> str:
        path = []
        while entry[2] is not None:
            path.append(entry[3])
            entry = entry[2]
        return f"field {_where(reversed(path))!r}" if path else "the top level"

    while stack:
        entry = stack.pop()
        value, depth = entry[0], entry[1]
        nodes += 1
        if nodes > MAX_NODES:
            raise ConfigError(f"{source}: more than {MAX_NODES:,} values: not a spec")
        if depth > MAX_DEPTH:
            raise ConfigError(f"{source}: {where(entry)}: nested deeper than {MAX_DEPTH}")
        if isinstance(value, dict):
            for key, item in value.items():
                if not isinstance(key, str):
                    raise ConfigError(f"{source}: {where(entry)}: key {_show(key)} is not a string")
                stack.append((item, depth + 1, entry, key))
        elif isinstance(value, list | tuple):
            stack.extend((item, depth + 1, entry, i) for i, item in enumerate(value))
        elif isinstance(value, float) and not math.isfinite(value):
            raise ConfigError(f"{source}: {where(entry)}: {value!r} is not a finite number")
        elif not (value is None or isinstance(value, str | bool | numbers.Real)):
            raise ConfigError(
                f"{source}: {where(entry)}: a {type(value).__name__} is not spec data "
                "(use numbers, strings, lists and mappings)"
            )


def check(payload: Any, schema: dict[str, Any], source: str = "spec") -> Any:
    """``payload`` itself if it is plain data valid under ``schema``; else a one-line
    ConfigError naming ``source`` (the file) and the field.

    Of several problems, the one nearest the top of the document is reported
    (jsonschema's ``best_match``), so the message points at the setting to fix.
    """
    from jsonschema.exceptions import best_match

    _check_plain(payload, source)
    error = best_match(_validator_class()(schema).iter_errors(payload))
    if error is None:
        return payload
    path = list(error.absolute_path)
    where = f"field {_where(path)!r}: " if path else ""
    raise ConfigError(f"{source}: {where}{_message(error)}")


# ------------------------------------------------------------------ reading files


@cache
def _yaml_loader() -> Any:
    """PyYAML's safe loader (no tags that build objects) refusing repeated keys, which YAML
    would resolve silently by keeping the last. libyaml's parser where present: it is fast
    and bounds the nesting depth itself (the pure-Python one recurses)."""
    import yaml

    base = yaml.CSafeLoader if yaml.__with_libyaml__ else yaml.SafeLoader

    class UniqueKeyLoader(base):
        def construct_mapping(self, node: Any, deep: bool = False) -> dict[Any, Any]:
            self.flatten_mapping(node)
            seen: set[Any] = set()
            for key_node, _ in node.value:
                key = self.construct_object(key_node, deep=deep)
                try:
                    repeated = key in seen
                    seen.add(key)
                except TypeError:  # unhashable: SafeLoader names it below
                    continue
                if repeated:
                    raise yaml.constructor.ConstructorError(
                        None, None, f"repeated key {_show(key)}", key_node.start_mark
                    )
            return super().construct_mapping(node, deep=deep)

    return UniqueKeyLoader


def _yaml_problem(error: Exception) -> str:
    """A YAML error in one line: the problem and where (line, column)."""
    problem = getattr(error, "problem", None) or str(error).split("\n", 1)[0]
    mark = getattr(error, "problem_mark", None)
    where = f" at line {mark.line + 1}, column {mark.column + 1}" if mark is not None else ""
    return f"{problem}{where}"


def read_spec_file(path: str | Path, max_bytes: int = MAX_SPEC_BYTES) -> Any:
    """The plain data of a YAML (or, by its ``.json`` suffix, JSON) spec file, read safely.

    Bounded to ``max_bytes``; YAML builds only plain values (``yaml.SafeLoader``)
    and, like the JSON reader, refuses a repeated key. Any failure is a
    ConfigError naming the file.
    """
    import yaml

    p = Path(path)
    try:
        with p.open("rb") as handle:
            raw = handle.read(max_bytes + 1)
    except OSError as err:
        raise ConfigError(f"cannot read the spec {p}: {err.strerror or err}") from None
    if len(raw) > max_bytes:
        raise ConfigError(f"{p}: larger than {max_bytes:,} bytes: not a spec")
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError as err:
        raise ConfigError(f"{p}: not UTF-8 text (byte {err.start})") from None
    try:
        if p.suffix.lower() == ".json":
            return json.loads(text, object_pairs_hook=_unique_pairs, parse_constant=_no_constant)
        return yaml.load(text, Loader=_yaml_loader())  # a SafeLoader: builds plain data only
    except json.JSONDecodeError as err:
        raise ConfigError(f"{p}: not valid JSON: {err.msg} at line {err.lineno}") from None
    except yaml.YAMLError as err:
        raise ConfigError(f"{p}: not valid YAML: {_yaml_problem(err)}") from None
    except (ValueError, RecursionError) as err:
        reason = "nested too deeply" if isinstance(err, RecursionError) else str(err)
        raise ConfigError(f"{p}: not a spec: {reason}") from None


def _unique_pairs(pairs: list[tuple[str, Any]]) -> dict[str, Any]:
    out: dict[str, Any] = {}
    for key, value in pairs:
        if key in out:
            raise ValueError(f"repeated key {_show(key)}")
        out[key] = value
    return out


def _no_constant(name: str) -> float:
    raise ValueError(f"{name} is not a finite number")


def load_spec(
    source: str | Path | Mapping[str, Any],
    schema: dict[str, Any],
    *,
    section: str | None = None,
    name: str | None = None,
) -> dict[str, Any]:
    """A validated spec as a plain dict, from a file path or from data already read.

    ``section``: a file may hold its settings under the study's name (``{section:
    {...}}``, as ``to_yaml`` writes it); that key must then be the only one.
    ``name`` says where data came from in messages (default: the path, or "spec").
    """
    if isinstance(source, Mapping):
        payload: Any = source
        where = name or "spec"
    else:
        payload = read_spec_file(source)
        where = name or str(source)
    if not isinstance(payload, Mapping):
        kind = "an empty file" if payload is None else f"a {type(payload).__name__}"
        raise ConfigError(f"{where}: a spec is a mapping of settings (name: value), not {kind}")
    if section is not None and section in payload:
        if len(payload) != 1:
            others = sorted(str(k) for k in payload if k != section)
            raise ConfigError(f"{where}: {section!r} must be the only top-level key, not {others}")
        payload = payload[section]
        if not isinstance(payload, Mapping):
            raise ConfigError(f"{where}: field {section!r}: a spec is a mapping of settings")
    return dict(check(payload, schema, where))


def read_study_spec(path: str | Path, study: str) -> tuple[dict[str, Any], bool]:
    """The settings of ``study`` in a spec file, and whether a run wrote the file.

    The file is the ``spec.json`` a run wrote into its results folder, or a YAML or
    JSON file of settings, bare or under the study's name. The spec of another study's
    run is refused, naming both.
    """
    payload = read_spec_file(path)
    if not isinstance(payload, Mapping):
        kind = "an empty file" if payload is None else f"a {type(payload).__name__}"
        raise ConfigError(f"{path}: a spec is a mapping of settings (name: value), not {kind}")
    # A results folder's spec.json: {"study", "spec", "machine", ...} as the engine writes it;
    # older runs wrote {"spec", "machine", ...} (forward dynamics) or the settings beside
    # {"study": NAME} (rmrc, adaptation).
    ran = payload.get("study", study)
    if ran != study:
        raise ConfigError(f"{path}: the spec of a {ran!r} run, not of {study!r}")
    by_run = "study" in payload or "machine" in payload
    if isinstance(payload.get("spec"), Mapping) and by_run:
        payload = payload["spec"]
    elif "study" in payload:
        payload = {k: v for k, v in payload.items() if k != "study"}
    return load_spec(payload, {"type": "object"}, section=study, name=str(path)), by_run


def _frozen(value: Any) -> Any:
    """JSON's lists as tuples (a spec's sequences are tuples), all the way down."""
    if isinstance(value, list):
        return tuple(_frozen(v) for v in value)
    return value


def _plain(value: Any) -> Any:
    return json.loads(json.dumps(value, default=str))


def settings_from_dict(
    cls: Any,
    payload: Mapping[str, Any],
    source: str,
    written: Any = None,
    renamed: Mapping[str, str] | None = None,
) -> Any:
    """``cls(**settings)`` from the plain data of a spec file (what ``written(spec)`` wrote).

    Keys that are ``cls``'s arguments (``renamed`` maps a written name to the argument's)
    build it, and ``cls`` checks them as it checks any call. Any other key must be one
    that ``written`` (default: ``spec.to_dict()``) derives from them, with the value it
    derives: an edited derived value (a spec.json whose ``span`` was changed by hand) is
    refused instead of silently ignored, and so is an unknown key. Errors name ``source``.
    """
    import inspect

    renamed = dict(renamed or {})
    arguments = set(inspect.signature(cls).parameters)
    given = {renamed.get(k, k): v for k, v in payload.items()}
    try:
        spec = cls(**{k: _frozen(v) for k, v in given.items() if k in arguments})
    except ConfigError as error:
        raise ConfigError(f"{source}: {error}") from None
    derived = _plain(written(spec) if written else spec.to_dict())
    for key, value in payload.items():
        if renamed.get(key, key) in arguments:
            continue
        if key not in derived:
            raise ConfigError(
                f"{source}: unknown field {key!r}; the settings are {', '.join(sorted(arguments))}"
            )
        if _plain(value) != derived[key]:
            raise ConfigError(
                f"{source}: field {key!r} is derived from the other settings "
                f"({reprlib.repr(derived[key])}), not {reprlib.repr(value)}: remove it or fix it"
            )
    return spec


class FromSettings:
    """``from_spec`` for a study built as ``cls(settings)`` from one settings class
    (``settings_class``) whose ``to_dict`` writes its arguments (:func:`settings_from_dict`)."""

    settings_class: ClassVar[Any]

    @classmethod
    def from_spec(cls, settings: Mapping[str, Any], source: str, out: Path) -> Any:
        """The study of the settings of a spec file (``--spec FILE``): the spec.json of
        a results folder, or YAML; ``source`` names the file in errors."""
        return cls(settings_from_dict(cls.settings_class, settings, source))


def schema_fields(schema: dict[str, Any]) -> Sequence[str]:
    """The fields a record schema allows (for tests and messages)."""
    return tuple(schema.get("properties", {}))

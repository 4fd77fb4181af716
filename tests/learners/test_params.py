"""Tests of robomodel.learners._params: the constraints, the checker, every learner's use."""

from __future__ import annotations

import importlib
import inspect
import math
import pkgutil
import re
from typing import Any, ClassVar

import numpy as np
import pytest
from sklearn.base import BaseEstimator

import robomodel.learners
from robomodel.errors import ConfigError
from robomodel.learners._params import (
    RANDOM_STATE,
    ArrayLike,
    Boolean,
    Check,
    Columns,
    Constraint,
    Constraints,
    InstanceOf,
    Integer,
    Options,
    Real,
    Sequence,
    check_params,
    validate_params,
)


# ------------------------------------------------------------------------------ the constraints
@pytest.mark.parametrize(
    ("constraint", "good", "bad"),
    [
        (
            Integer(1, None),
            [1, 7, np.int64(3), np.uint8(1), 10**30],
            [0, -1, 1.0, 2.5, True, np.bool_(True), "3", None, math.nan],
        ),
        (Integer(0, 3), [0, 3], [-1, 4]),
        (
            Real(0, None, closed="neither"),
            [1e-300, 1, 2.5, np.float32(0.5), np.float64(3.0), np.int64(2)],
            [0, 0.0, -1e-9, math.nan, math.inf, True, "1.0", None, np.array(1.0), [1.0]],
        ),
        (Real(0, 1, closed="right"), [1, 0.5], [0, 1.0001]),
        (Real(0, 1, closed="left"), [0, 0.5], [1, -0.1]),
        (Real(0, 1), [0, 1], [-0.1, 1.1, math.nan]),
        (Real(), [-1e300, 0, 1e300], [math.inf, -math.inf, math.nan]),
        (Real(0, None, allow_inf=True), [0, math.inf], [-math.inf, math.nan, -1]),
        (Boolean(), [True, False, np.bool_(False)], [0, 1, "True", None, 1.0]),
        (Options("a", "b"), ["a", "b", np.str_("a")], ["c", "A", 1, None, ("a",)]),
        (InstanceOf(np.random.Generator), [np.random.default_rng(0)], [0, None]),
        (
            ArrayLike(ndims=(0, 1), low=0, closed="neither"),
            [1, 2.5, [1.0, 2.0], np.array([0.1, 3.0]), (4,)],
            [0, -1.0, [1.0, 0.0], [1.0, math.nan], [1.0, math.inf], np.eye(2), "1.5", None, [[1]]],
        ),
        (ArrayLike(ndims=(1,), min_size=1), [[0.0], (1, 2)], [[], 1.0, ["a"]]),
        (ArrayLike(ndims=(2,)), [np.zeros((3, 2)), [[1, 2]]], [np.zeros(3), [[1, math.nan]]]),
        (
            Sequence(Integer(1, None), min_length=1),
            [(1,), [2, 3], (np.int64(4),)],
            [(), [0], (1.0,), np.array([1, 2]), 3, "12", (True,)],
        ),
        (Sequence(Integer(1, None)), [(), (1, 2)], [None, (0,)]),
        (Columns(), [[0], (2, 1), np.array([0, 5])], [[], [0, 0], [-1], [0.0], [[0]], "0", 0]),
        (Columns(allow_empty=True), [[], ()], [[1, 1]]),
        (Columns(distinct=False), [[0, 0]], [[], [-1]]),
        (Check(lambda v: v % 2 == 0, "an even number"), [2, 0], [1, "x", None]),
    ],
)
def test_each_constraint_accepts_its_values_and_refuses_others(
    constraint: Constraint, good: list[Any], bad: list[Any]
) -> None:
    for value in good:
        assert constraint.accepts(value), (constraint, value)
    for value in bad:
        assert not constraint.accepts(value), (constraint, value)


@pytest.mark.parametrize(
    ("constraint", "words"),
    [
        (Integer(1, None), "an integer >= 1"),
        (Integer(0, 3), "an integer in [0, 3]"),
        (Real(0, None, closed="neither"), "a finite number > 0"),
        (Real(0, 1, closed="right"), "a finite number in (0, 1]"),
        (Real(None, 1, closed="neither"), "a finite number < 1"),
        (Real(0, None, allow_inf=True), "a number >= 0"),
        (Boolean(), "True or False"),
        (Options("grid", "kmeans"), "one of 'grid', 'kmeans'"),
        (Options("auto"), "'auto'"),
        (Columns(), "a non-empty sequence of distinct column indices"),
        (Check(bool, "something true"), "something true"),
    ],
)
def test_constraints_describe_themselves(constraint: Constraint, words: str) -> None:
    assert str(constraint) == words


def test_validate_params_names_owner_parameter_allowed_values_and_value() -> None:
    constraints = {"n": [Integer(1, None)], "seed": RANDOM_STATE, "mode": [None, Options("a")]}
    validate_params("Thing", constraints, {"n": 2, "seed": None, "mode": None})  # all fine
    with pytest.raises(ConfigError) as info:
        validate_params("Thing", constraints, {"n": 2, "seed": -3, "mode": None})
    assert str(info.value) == (
        "Thing: seed must be None, an integer >= 0 or a numpy.random.Generator; got -3"
    )
    assert isinstance(info.value, ValueError)  # what scikit-learn's checks expect
    with pytest.raises(ConfigError, match=r"^Thing: mode must be None or 'a'; got 'b'$"):
        validate_params("Thing", constraints, {"n": 2, "seed": 0, "mode": "b"})
    # The first refused parameter, in declaration order, is the one named.
    with pytest.raises(ConfigError, match="Thing: n must be an integer >= 1; got True"):
        validate_params("Thing", constraints, {"n": True, "seed": -1, "mode": "b"})


def test_check_params_reads_the_estimators_parameters() -> None:
    class Toy(BaseEstimator):
        _parameter_constraints: ClassVar[Constraints] = {"alpha": [Real(0, None, closed="neither")]}

        def __init__(self, alpha: float = 1.0) -> None:
            self.alpha = alpha

    check_params(Toy())
    with pytest.raises(ConfigError, match=r"Toy: alpha must be a finite number > 0; got nan"):
        check_params(Toy(alpha=math.nan))


# ------------------------------------------------------------------------------ every learner
def _learner_classes() -> list[type]:
    """Every estimator class defined in robomodel.learners and its subpackages."""
    found: dict[str, type] = {}
    for info in pkgutil.walk_packages(robomodel.learners.__path__, "robomodel.learners."):
        module = importlib.import_module(info.name)
        for obj in vars(module).values():
            if (
                inspect.isclass(obj)
                and issubclass(obj, BaseEstimator)
                and obj.__module__ == info.name
                and not obj.__name__.startswith("_")
            ):
                found[f"{obj.__module__}.{obj.__qualname__}"] = obj
    return [found[k] for k in sorted(found)]


CLASSES = _learner_classes()


def test_the_learners_are_found() -> None:
    names = {c.__name__ for c in CLASSES}
    assert {"RBFN", "LWPR", "XCSF", "MLP", "DeepMPC", "PCESN", "Standardised"} <= names
    assert len(names) >= 19


def _init_params(cls: type) -> list[inspect.Parameter]:
    return [p for p in inspect.signature(cls.__init__).parameters.values() if p.name != "self"]


@pytest.mark.parametrize("cls", CLASSES, ids=lambda c: c.__name__)
def test_every_parameter_is_declared_and_every_declaration_is_a_parameter(cls: type) -> None:
    est = cls() if cls.__name__ != "Standardised" else cls(robomodel.learners.Ridge())
    declared = cls._parameter_constraints
    assert set(declared) == set(est.get_params(deep=False))
    assert set(declared) == {p.name for p in _init_params(cls)}
    for name, allowed in declared.items():
        assert isinstance(allowed, list) and allowed, name
        assert all(c is None or isinstance(c, Constraint) for c in allowed), name
    check_params(est)  # the defaults are allowed


@pytest.mark.parametrize("cls", CLASSES, ids=lambda c: c.__name__)
def test_hyperparameters_after_the_first_are_keyword_only(cls: type) -> None:
    params = _init_params(cls)
    positional = [p.name for p in params if p.kind is not inspect.Parameter.KEYWORD_ONLY]
    assert len(positional) <= 1, positional
    assert all(p.kind is not inspect.Parameter.VAR_POSITIONAL for p in params)


# Small settings, so that a value a learner wrongly accepted would still fit quickly.
_SMALL: dict[str, dict[str, Any]] = {
    "XCSF": {"n_iterations": 20, "population_size": 10},
    "MLP": {"hidden_layers": (4,), "max_epochs": 1},
    "GaussianProcess": {"max_iter": 1},
    "PCESN": {"n_reservoir": 10},
    "ReservoirPyESN": {"n_reservoir": 10},
    "DeepMPC": {
        "block_size": 2,
        "pretrain_iter": 1,
        "one_block_iter": 1,
        "recurrent_iter": 1,
        "max_windows": 20,
    },
}


class _BadType:
    """A value of no type any learner accepts."""

    def __repr__(self) -> str:
        return "<BadType>"


def _bad_values(allowed: list[Any]) -> list[Any]:
    """Values that no constraint of ``allowed`` accepts, generated from the constraints' kinds."""
    candidates: list[Any] = [_BadType(), "not-an-option"]
    for c in allowed:
        if isinstance(c, Integer):
            candidates += [True, 2.5]
            candidates += [] if c.low is None else [c.low - 1]
            candidates += [] if c.high is None else [c.high + 1]
        elif isinstance(c, Real):
            candidates += [math.nan, math.inf, True]
            candidates += [] if c.low is None else [c.low - 1.0, float(c.low)]
            candidates += [] if c.high is None else [c.high + 1.0, float(c.high)]
        elif isinstance(c, Boolean):
            candidates += [1, "True"]
        elif isinstance(c, ArrayLike):
            candidates += [[math.nan], np.zeros((2, 2, 2)), "1.5"]
            candidates += [] if c.low is None else [c.low - 1.0]
        elif isinstance(c, Columns):
            candidates += [[-1], [0.5]]
        elif isinstance(c, Sequence):
            candidates += [(0,), (2.5,)]
    return [v for v in candidates if not any(_accepts(c, v) for c in allowed)]


def _accepts(c: Any, value: Any) -> bool:
    return value is None if c is None else c.accepts(value)


def _data(cls: type) -> tuple[Any, Any]:
    rng = np.random.default_rng(0)
    if cls.__name__ == "DeepMPC":  # cuts of (T, 2) positions and forces
        cuts = [rng.normal(size=(30, 2)) for _ in range(4)]
        return cuts[:2], cuts[2:]
    X = rng.uniform(-1, 1, size=(40, 3))
    return X, np.sin(X[:, 0]) + X[:, 1]


@pytest.mark.parametrize("cls", CLASSES, ids=lambda c: c.__name__)
def test_a_bad_value_of_each_parameter_is_refused_at_fit_naming_it(cls: type) -> None:
    X, y = _data(cls)
    base = dict(_SMALL.get(cls.__name__, {}))
    if cls.__name__ == "Standardised":
        base["estimator"] = robomodel.learners.Ridge()
    n_checked = 0
    for name, allowed in cls._parameter_constraints.items():
        bad_values = _bad_values(allowed)
        assert bad_values, name
        for value in bad_values:
            est = cls(**{**base, name: value})
            methods = ["fit"] + (["partial_fit"] if hasattr(est, "partial_fit") else [])
            for method in methods:
                pattern = rf"^{cls.__name__}: {re.escape(name)} must be .*; got "
                with pytest.raises(ConfigError, match=pattern):
                    getattr(cls(**{**base, name: value}), method)(X, y)
                n_checked += 1
    assert n_checked >= 2 * len(cls._parameter_constraints)

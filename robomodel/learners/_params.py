"""Declarative checks of a learner's hyperparameters, in the manner of scikit-learn's.

Every learner declares, for each ``__init__`` parameter, the values it accepts::

    _parameter_constraints = {
        "n_centres": [Integer(1, None)],
        "alpha": [Real(0, None, closed="left")],
        "centres": [Options("kmeans", "grid")],
        "width": [None, ArrayLike(low=0, closed="neither")],
        "random_state": RANDOM_STATE,
    }

and calls :func:`check_params` where it validates (``fit``, the first ``partial_fit``). A
value is accepted when any constraint of its list accepts it (``None`` in the list accepts
None); otherwise a :class:`~robomodel.errors.ConfigError` names the class, the parameter, what
is allowed and what was given. The constraints check each value on its own; what relates two
parameters, or a parameter to the data (a width per input column, a grid that must stay
small), stays in the learner's ``fit``, after :func:`check_params`.

Numbers are strict: ``True`` is not an integer nor a number, ``2.0`` is not an integer, and
NaN and infinities are refused unless a constraint allows infinity (``Real(allow_inf=True)``).
scikit-learn's own validator is private (``sklearn.utils._param_validation``), hence this one.
"""

from __future__ import annotations

import math
import numbers
from collections.abc import Callable, Mapping
from typing import Any, Literal

import numpy as np

from robomodel.errors import ConfigError

__all__ = [
    "RANDOM_STATE",
    "ArrayLike",
    "Boolean",
    "Check",
    "Columns",
    "Constraint",
    "ConstraintList",
    "Constraints",
    "InstanceOf",
    "Integer",
    "Options",
    "Real",
    "Sequence",
    "check_params",
    "validate_params",
]

Closed = Literal["both", "left", "right", "neither"]


class Constraint:
    """A set of values a hyperparameter may take: ``accepts(value)`` and a description."""

    def accepts(self, value: Any) -> bool:
        """True when ``value`` is in the set."""
        raise NotImplementedError

    def __str__(self) -> str:  # the description that error messages quote
        raise NotImplementedError

    def __repr__(self) -> str:
        return f"<{type(self).__name__}: {self}>"


def _bounds(low: float | None, high: float | None, closed: Closed) -> str:
    """The interval in words: ``>= 1``, ``> 0``, ``in (0, 1]``, or '' when unbounded."""
    left = closed in ("both", "left")
    right = closed in ("both", "right")
    if low is not None and high is not None:
        return f" in {'[' if left else '('}{low:g}, {high:g}{']' if right else ')'}"
    if low is not None:
        return f" {'>=' if left else '>'} {low:g}"
    if high is not None:
        return f" {'<=' if right else '<'} {high:g}"
    return ""


def _within(x: Any, low: float | None, high: float | None, closed: Closed) -> Any:
    """Whether x (a number or an array) lies between the bounds; NaN never does."""
    ok = True
    if low is not None:
        ok = (x >= low) if closed in ("both", "left") else (x > low)
    if high is not None:
        ok = ok & ((x <= high) if closed in ("both", "right") else (x < high))
    return ok


# An online partial_fit may check its hyperparameters on every call, so the scalar checks
# below avoid generic helpers: a learner's whole check costs a few microseconds.
class Integer(Constraint):
    """An integer (Python or NumPy, never a bool) in [low, high]; None: unbounded."""

    def __init__(self, low: int | None = None, high: int | None = None) -> None:
        self.low, self.high = low, high

    def accepts(self, value: Any) -> bool:
        if type(value) is not int:  # bool is a subclass of int, not int itself
            if isinstance(value, bool) or not isinstance(value, numbers.Integral):
                return False
        return (self.low is None or value >= self.low) and (self.high is None or value <= self.high)

    def __str__(self) -> str:
        return f"an integer{_bounds(self.low, self.high, 'both')}"


class Real(Constraint):
    """A real number (an int, a float or a NumPy one, never a bool) within the bounds.

    ``closed`` says which bounds belong to the interval. NaN is always refused and an
    infinity unless ``allow_inf`` (and the bounds admit it).
    """

    def __init__(
        self,
        low: float | None = None,
        high: float | None = None,
        closed: Closed = "both",
        *,
        allow_inf: bool = False,
    ) -> None:
        self.low, self.high, self.closed, self.allow_inf = low, high, closed, allow_inf
        self._left, self._right = closed in ("both", "left"), closed in ("both", "right")

    def accepts(self, value: Any) -> bool:
        if type(value) is not float:
            if isinstance(value, bool) or not isinstance(value, numbers.Real):
                return False  # np.bool_ is not a numbers.Real
        if value != value or (not self.allow_inf and (value == math.inf or value == -math.inf)):
            return False  # NaN, or an infinity
        low, high = self.low, self.high
        if low is not None and not (value >= low if self._left else value > low):
            return False
        return high is None or bool(value <= high if self._right else value < high)

    def __str__(self) -> str:
        kind = "a number" if self.allow_inf else "a finite number"
        return kind + _bounds(self.low, self.high, self.closed)


class Boolean(Constraint):
    """True or False (a Python or NumPy bool; 0 and 1 are not)."""

    def accepts(self, value: Any) -> bool:
        return type(value) is bool or isinstance(value, np.bool_)

    def __str__(self) -> str:
        return "True or False"


class Options(Constraint):
    """One of the given strings."""

    def __init__(self, *options: str) -> None:
        self.options = options

    def accepts(self, value: Any) -> bool:
        return isinstance(value, str) and value in self.options

    def __str__(self) -> str:
        if len(self.options) == 1:
            return repr(self.options[0])
        return "one of " + ", ".join(repr(o) for o in self.options)


class InstanceOf(Constraint):
    """An instance of ``cls``."""

    def __init__(self, cls: type, description: str | None = None) -> None:
        self.cls = cls
        self.description = description or f"a {cls.__module__}.{cls.__qualname__}"

    def accepts(self, value: Any) -> bool:
        return isinstance(value, self.cls)

    def __str__(self) -> str:
        return self.description


class ArrayLike(Constraint):
    """A number or an array of them (anything ``numpy.asarray`` reads as float64) with
    ``ndim`` in ``ndims``, every value finite and within the bounds.

    The shape the data need (one value per input column) is checked at ``fit``.
    """

    def __init__(
        self,
        ndims: tuple[int, ...] = (0, 1),
        low: float | None = None,
        high: float | None = None,
        closed: Closed = "both",
        *,
        min_size: int = 0,
    ) -> None:
        self.ndims, self.low, self.high, self.closed = ndims, low, high, closed
        self.min_size = min_size

    def accepts(self, value: Any) -> bool:
        if isinstance(value, str | bytes):  # "1.5" is text, not a number
            return False
        try:
            arr = np.asarray(value, dtype=np.float64)
        except (TypeError, ValueError):
            return False
        return (
            arr.ndim in self.ndims
            and arr.size >= self.min_size
            and bool(np.all(np.isfinite(arr)))
            and bool(np.all(_within(arr, self.low, self.high, self.closed)))
        )

    def __str__(self) -> str:
        shapes = {0: "a number", 1: "a 1-D array", 2: "a 2-D array"}
        kinds = " or ".join(shapes.get(n, f"a {n}-D array") for n in self.ndims)
        if self.min_size:
            kinds = kinds.replace("a 1-D", "a non-empty 1-D")
        return f"{kinds} of finite values{_bounds(self.low, self.high, self.closed)}"


class Sequence(Constraint):
    """A tuple or list of at least ``min_length`` items, each accepted by ``item``."""

    def __init__(self, item: Constraint, min_length: int = 0) -> None:
        self.item, self.min_length = item, min_length

    def accepts(self, value: Any) -> bool:
        return (
            isinstance(value, tuple | list)
            and len(value) >= self.min_length
            and all(self.item.accepts(v) for v in value)
        )

    def __str__(self) -> str:
        size = {0: "", 1: "non-empty "}.get(self.min_length, f"at least {self.min_length}-item ")
        return f"a {size}tuple or list, each item {self.item}"


class Columns(Constraint):
    """Column indices >= 0, as a 1-D sequence or array of integers (non-empty unless
    ``allow_empty``, distinct unless not ``distinct``); whether they are below the input width
    is checked at ``fit`` (:func:`~robomodel.learners._columns.column_indices`)."""

    def __init__(self, allow_empty: bool = False, *, distinct: bool = True) -> None:
        self.allow_empty, self.distinct = allow_empty, distinct

    def accepts(self, value: Any) -> bool:
        try:
            arr = np.asarray(value)
        except (TypeError, ValueError):
            return False
        if arr.ndim == 1 and arr.size == 0:
            return self.allow_empty
        return (
            arr.ndim == 1
            and arr.dtype.kind in "iu"
            and bool(np.all(arr >= 0))
            and (not self.distinct or len(np.unique(arr)) == arr.size)
        )

    def __str__(self) -> str:
        which = "distinct column indices" if self.distinct else "column indices"
        return f"{'a' if self.allow_empty else 'a non-empty'} sequence of {which}"


class Check(Constraint):
    """The odd case: ``accepts`` is ``predicate``, described by ``description``."""

    def __init__(self, predicate: Callable[[Any], bool], description: str) -> None:
        self.predicate, self.description = predicate, description

    def accepts(self, value: Any) -> bool:
        try:
            return bool(self.predicate(value))
        except (TypeError, ValueError):
            return False

    def __str__(self) -> str:
        return self.description


#: What one parameter may be: any of these (None: the value None).
ConstraintList = list[Constraint | None]
#: A class's ``_parameter_constraints``: parameter name -> its ConstraintList.
Constraints = dict[str, ConstraintList]

#: None, a seed (an integer >= 0) or a numpy Generator: what ``numpy.random.default_rng`` takes.
RANDOM_STATE: ConstraintList = [
    None,
    Integer(0, None),
    InstanceOf(np.random.Generator, "a numpy.random.Generator"),
]


def _describe(allowed: ConstraintList) -> str:
    words = ["None" if c is None else str(c) for c in allowed]
    return words[0] if len(words) == 1 else ", ".join(words[:-1]) + " or " + words[-1]


def validate_params(
    owner: str, constraints: Mapping[str, ConstraintList], params: Mapping[str, Any]
) -> None:
    """ConfigError at the first parameter in ``constraints`` whose value in ``params`` no
    constraint of its list accepts; ``owner`` (a class name) heads the message."""
    for name, allowed in constraints.items():
        _check_one(owner, name, allowed, params[name])


def _check_one(owner: str, name: str, allowed: ConstraintList, value: Any) -> None:
    for c in allowed:
        if (value is None) if c is None else c.accepts(value):
            return
    raise ConfigError(f"{owner}: {name} must be {_describe(allowed)}; got {value!r}")


def check_params(estimator: Any) -> None:
    """Check ``estimator``'s hyperparameters against its class's ``_parameter_constraints``.

    Raises
    ------
    ConfigError
        Naming the class, the first parameter whose value is refused, what it may be and
        the value given.
    """
    cls = type(estimator)
    # getattr, not get_params(deep=False): the same values for an estimator (its __init__
    # stores them unchanged), without get_params' signature inspection on every call of an
    # online partial_fit. The tests check that the declared names are get_params' names.
    for name, allowed in cls._parameter_constraints.items():
        _check_one(cls.__name__, name, allowed, getattr(estimator, name))

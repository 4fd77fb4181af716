"""The controller contract, and the checks every controller makes at its boundary.

**Non-finite input.** A NaN in a state or a reference passes through every
controller's arithmetic and comes out as a NaN torque; a learning controller
would also learn from it for good. Each controller therefore checks what it is
given, and does one of two things, said in its docstring:

- *raise* a :class:`~robomodel.errors.DataError` naming the input (``state``,
  ``reference.q``, ...): the joint-space controllers (PD, computed torque, the
  learning controllers, RMRC), which run simulated episodes, where stopping the
  episode with a named error is the safe outcome;
- *stop safely, flagged*: the 1 kHz cutting path (the guard, the real-time
  loop, the stiffness cutter, the cutting plant's substep), which must never
  raise inside its loop: it commands no force and sets a ``fault`` flag that
  the caller reads.

Gains are checked at construction: NaN, inf or out-of-range values are a
:class:`~robomodel.errors.ConfigError` naming the parameter.
"""

from __future__ import annotations

import math
from typing import Any, Protocol

import numpy as np

from robomodel.arrays import finite_array
from robomodel.errors import ConfigError, DataError
from robomodel.types import Reference

# Reference is defined in robomodel.types, where envs share it without importing control;
# controllers go on naming it from here.
__all__ = ["Controller", "Reference", "finite_inputs", "per_joint", "positive"]


class Controller(Protocol):
    """Maps time (s), the measured state [q, dq] (2n,) and a reference to a torque (n,)."""

    def reset(self) -> None: ...

    def __call__(self, t: float, state: np.ndarray, reference: Reference) -> np.ndarray: ...


def finite_inputs(
    who: str, state: Any, reference: Any, fields: tuple[str, ...] = ("q", "dq")
) -> tuple[np.ndarray, ...]:
    """``state`` and the ``fields`` of ``reference`` as float64 arrays, in that order.

    A DataError names the first that is NaN, inf, complex or not numbers
    (``state``, ``reference.q``, ...); ``who`` (the controller) starts its message.
    """
    out = [finite_array(state, "state", who)]
    for name in fields:
        try:
            value = getattr(reference, name)
        except AttributeError:
            raise DataError(f"{who}: the reference has no {name!r}", field="reference") from None
        out.append(finite_array(value, f"reference.{name}", who))
    return tuple(out)


def positive(name: str, value: Any, *, allow_zero: bool = False) -> float:
    """``value`` as a float; a ConfigError naming ``name`` unless it is finite and > 0
    (>= 0 with ``allow_zero``)."""
    if isinstance(value, bool) or not isinstance(value, int | float | np.integer | np.floating):
        raise ConfigError(f"{name} must be a real number, got {value!r}")
    value = float(value)
    if not math.isfinite(value) or value < 0 or (value == 0 and not allow_zero):
        raise ConfigError(
            f"{name} must be finite and {'>= 0' if allow_zero else '> 0'}, got {value}"
        )
    return value


def per_joint(value: Any, name: str, n: int, *, allow_zero: bool = True) -> np.ndarray:
    """``value`` (a number or n numbers) as an (n,) float64 array; a ConfigError naming
    ``name`` unless every entry is finite and >= 0 (> 0 without ``allow_zero``)."""
    rule = ">= 0" if allow_zero else "> 0"
    try:
        arr = np.broadcast_to(finite_array(value, name), (n,)).copy()
    except (DataError, ValueError) as err:
        raise ConfigError(f"{name} must be one or {n} finite numbers {rule}, got {value}") from err
    if np.any(arr < 0) or (not allow_zero and np.any(arr == 0)):
        raise ConfigError(f"{name} must be one or {n} finite numbers {rule}, got {value}")
    return arr

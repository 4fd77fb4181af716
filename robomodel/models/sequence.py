"""The contract of every cutting model: predict future knife positions from past and future forces.

A cut is a pair of arrays sampled at 100 Hz: positions ``X`` (T, 2) = (Px, Pz)
in metres and forces ``U`` (T, 2) = (Fx, Fz) in newtons. ``U[t]`` is the
(mean) force applied over the 10 ms that end at ``X[t]``, i.e. the force that
moved the knife from ``X[t-1]`` to ``X[t]``. A model sees ``P`` steps of the
past (positions and forces) and the ``H`` future forces, and predicts the
``H`` future positions:

.. math::

    \\hat x_{t+1 : t+H} = f\\big(x_{t-P+1 : t},\\; u_{t-P+1 : t},\\; u_{t+1 : t+H}\\big)

so ``future_u[k]`` drives the knife from ``future_x[k-1]`` (``past_x[-1]``
for ``k = 0``) to ``future_x[k]``. :func:`cut_windows` builds exactly that
pairing, so every model and every benchmark agree on it.

The default window sizes are the study's: ``P = 70`` steps (0.7 s) of past
and ``H = 50`` steps (0.5 s) of future.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Protocol, Self, runtime_checkable

import numpy as np

from robomodel.errors import ConfigError, DataError

__all__ = [
    "HORIZON",
    "PAST",
    "RATE_HZ",
    "SequenceModel",
    "Windows",
    "check_cuts",
    "check_windows",
    "cut_windows",
]

RATE_HZ = 100.0
"""Sample rate of cuts and models (Hz)."""
PAST = 70
"""Steps of past positions and forces a model sees (0.7 s at 100 Hz)."""
HORIZON = 50
"""Steps of future forces given and positions predicted (0.5 s at 100 Hz)."""


@runtime_checkable
class SequenceModel(Protocol):
    """A model of cutting dynamics: past positions and forces, future forces -> future positions.

    ``fit(X, U)`` takes one (T_i, 2) position array (m) and one (T_i, 2)
    force array (N) per cut, sampled at 100 Hz, and returns the fitted model.
    ``predict(past_x, past_u, future_u)`` takes (N, P, 2), (N, P, 2) and
    (N, H, 2) arrays and returns the (N, H, 2) future positions, with the
    pairing of :func:`cut_windows`. Models may accept any ``P`` and ``H`` they
    were built for; the benchmark uses :data:`PAST` and :data:`HORIZON`.
    """

    def fit(self, X: Sequence[np.ndarray], U: Sequence[np.ndarray]) -> Self: ...

    def predict(
        self, past_x: np.ndarray, past_u: np.ndarray, future_u: np.ndarray
    ) -> np.ndarray: ...


@dataclass(frozen=True)
class Windows:
    """Windows cut from cuts, the arrays a :class:`SequenceModel` predicts on.

    Attributes
    ----------
    past_x, past_u
        (N, P, 2) past positions (m) and forces (N).
    future_u
        (N, H, 2) future forces (N).
    future_x
        (N, H, 2) future positions (m), the targets.
    cut
        (N,) index of the cut each window comes from.
    start
        (N,) index in its cut of the window's first past step.
    """

    past_x: np.ndarray
    past_u: np.ndarray
    future_u: np.ndarray
    future_x: np.ndarray
    cut: np.ndarray
    start: np.ndarray

    def __len__(self) -> int:
        return int(self.past_x.shape[0])

    def subset(self, index: np.ndarray) -> Windows:
        """The windows at ``index`` (an integer or boolean array)."""
        return Windows(
            self.past_x[index],
            self.past_u[index],
            self.future_u[index],
            self.future_x[index],
            self.cut[index],
            self.start[index],
        )


def check_cuts(
    X: Sequence[np.ndarray], U: Sequence[np.ndarray], *, min_length: int = 2
) -> tuple[list[np.ndarray], list[np.ndarray]]:
    """Validate cuts: as many ``X`` as ``U``, each (T_i, 2), matching lengths, finite.

    Returns float64 copies. Raises :class:`~robomodel.errors.DataError` naming
    the cut (``row``) and array (``field``) otherwise.
    """
    if isinstance(X, np.ndarray) and X.ndim == 2:
        X = [X]
    if isinstance(U, np.ndarray) and U.ndim == 2:
        U = [U]
    X, U = list(X), list(U)
    if len(X) != len(U):
        raise DataError(f"{len(X)} position arrays but {len(U)} force arrays", field="U")
    if not X:
        raise DataError("no cuts given", field="X")
    xs, us = [], []
    for i, (x, u) in enumerate(zip(X, U, strict=True)):
        x = np.asarray(x, dtype=np.float64)
        u = np.asarray(u, dtype=np.float64)
        for name, a in (("X", x), ("U", u)):
            if a.ndim != 2 or a.shape[1] != 2:
                raise DataError(f"cut {i}: expected shape (T, 2), got {a.shape}", field=name, row=i)
            if not np.all(np.isfinite(a)):
                bad = int(np.argwhere(~np.isfinite(a))[0, 0])
                raise DataError(f"cut {i}: non-finite value at step {bad}", field=name, row=i)
        if x.shape[0] != u.shape[0]:
            raise DataError(
                f"cut {i}: {x.shape[0]} positions but {u.shape[0]} forces", field="U", row=i
            )
        if x.shape[0] < min_length:
            raise DataError(
                f"cut {i}: {x.shape[0]} steps, fewer than the {min_length} needed", field="X", row=i
            )
        xs.append(x)
        us.append(u)
    return xs, us


def check_windows(
    past_x: np.ndarray, past_u: np.ndarray, future_u: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Validate the inputs of :meth:`SequenceModel.predict`; float64 copies or a DataError."""
    arrays = []
    for name, a in (("past_x", past_x), ("past_u", past_u), ("future_u", future_u)):
        a = np.asarray(a, dtype=np.float64)
        if a.ndim != 3 or a.shape[2] != 2:
            raise DataError(f"expected shape (N, steps, 2), got {a.shape}", field=name)
        if not np.all(np.isfinite(a)):
            bad = int(np.argwhere(~np.isfinite(a))[0, 0])
            raise DataError("non-finite value", field=name, row=bad)
        arrays.append(a)
    px, pu, fu = arrays
    if px.shape != pu.shape:
        raise DataError(f"past_x {px.shape} and past_u {pu.shape} differ", field="past_u")
    if fu.shape[0] != px.shape[0]:
        raise DataError(f"{px.shape[0]} past windows but {fu.shape[0]} future", field="future_u")
    if px.shape[1] < 1 or fu.shape[1] < 1:
        raise DataError("windows need at least one past and one future step", field="past_x")
    return px, pu, fu


def cut_windows(
    X: Sequence[np.ndarray],
    U: Sequence[np.ndarray],
    *,
    past: int = PAST,
    horizon: int = HORIZON,
    stride: int = 1,
) -> Windows:
    """Cut every window of ``past + horizon`` steps from each cut, ``stride`` steps apart.

    For a window starting at step ``s`` of a cut (x, u):

    - ``past_x = x[s : s+P]``, ``past_u = u[s : s+P]``;
    - ``future_u = u[s+P : s+P+H]``, ``future_x = x[s+P : s+P+H]``.

    ``u[t]`` is the force that moved the knife from ``x[t-1]`` to ``x[t]``,
    so ``future_u[k]`` drives the knife to ``future_x[k]``. Cuts shorter
    than ``P + H`` give no window.

    Parameters
    ----------
    X, U
        One (T_i, 2) position array (m) and one (T_i, 2) force array (N) per cut.
    past, horizon
        P and H, in steps (>= 1).
    stride
        Steps between the starts of consecutive windows (>= 1).

    Returns
    -------
    Windows
        Arrays (N, P, 2), (N, P, 2), (N, H, 2), (N, H, 2) plus the cut and
        start index of each window. N may be 0.
    """
    for name, value in (("past", past), ("horizon", horizon), ("stride", stride)):
        if not isinstance(value, (int, np.integer)) or isinstance(value, bool) or value < 1:
            raise ConfigError(f"{name} must be an integer >= 1, got {value!r}")
    xs, us = check_cuts(X, U, min_length=1)
    length = past + horizon
    px, pu, fu, fx, cut, start = [], [], [], [], [], []
    for i, (x, u) in enumerate(zip(xs, us, strict=True)):
        n = (x.shape[0] - length) // stride + 1
        if n <= 0:
            continue
        s = np.arange(n) * stride
        idx = s[:, None] + np.arange(length)[None, :]
        wx, wu = x[idx], u[idx]
        px.append(wx[:, :past])
        pu.append(wu[:, :past])
        fu.append(wu[:, past:])
        fx.append(wx[:, past:])
        cut.append(np.full(n, i, dtype=np.int64))
        start.append(s.astype(np.int64))
    if not px:
        empty_p = np.zeros((0, past, 2))
        empty_h = np.zeros((0, horizon, 2))
        none = np.zeros(0, dtype=np.int64)
        return Windows(empty_p, empty_p.copy(), empty_h, empty_h.copy(), none, none.copy())
    return Windows(
        np.concatenate(px),
        np.concatenate(pu),
        np.concatenate(fu),
        np.concatenate(fx),
        np.concatenate(cut),
        np.concatenate(start),
    )

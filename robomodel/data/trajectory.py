"""Trajectory and TrajectorySet: validated, immutable robot logs.

A :class:`Trajectory` is one continuous recording of an n-joint arm sampled at
T instants: time ``t``, joint positions ``q``, velocities ``dq`` and applied
torques ``tau``, optionally accelerations ``ddq`` and an end-effector ``pose``.
Every array is float64, C-contiguous and read-only, and is checked on
construction, so code that receives a Trajectory never needs to check it again.

The forward-dynamics view of a trajectory is its transitions

.. math:: x_k = [q_k, \\dot q_k, \\tau_k] \\mapsto y_k = [q_{k+1}, \\dot q_{k+1}],
   \\quad k = 0, \\dots, T - 2.
"""

from __future__ import annotations

import itertools
import math
import operator
import os
from collections.abc import Iterable, Iterator, Mapping, Sequence
from dataclasses import dataclass, field, replace
from types import MappingProxyType
from typing import Any, overload

import numpy as np

from robomodel.errors import DataError

__all__ = ["Trajectory", "TrajectorySet"]

#: Absolute tolerance on |q| - 1 for the pose quaternion.
QUATERNION_NORM_TOL = 1e-6
#: Absolute tolerance of the chaining check in :meth:`Trajectory.from_transitions`.
CHAIN_TOL = 1e-9

_ARRAY_FIELDS = ("t", "q", "dq", "tau", "ddq", "pose")


def _first_bad_row(bad: np.ndarray) -> int:
    """Index of the first row with any True entry in ``bad`` ((T,) or (T, m))."""
    if bad.ndim > 1:
        bad = bad.any(axis=tuple(range(1, bad.ndim)))
    return int(np.flatnonzero(bad)[0])


def _as_float_array(value: Any, name: str, source: str | None) -> np.ndarray:
    """Return a read-only float64 C-contiguous copy of ``value`` or raise DataError."""
    try:
        arr = np.asarray(value)
    except (TypeError, ValueError) as exc:  # ragged nested lists and the like
        raise DataError(f"cannot convert to an array: {exc}", file=source, field=name) from exc
    # Refuse strings, objects and complex numbers rather than coerce them silently.
    if arr.dtype.kind not in "biuf":
        raise DataError(
            f"expected real numbers, got an array of dtype {arr.dtype}", file=source, field=name
        )
    out = np.array(arr, dtype=np.float64, order="C", copy=True)
    out.flags.writeable = False
    return out


def checked_rate(rate_hz: Any, source: str | os.PathLike[str] | None) -> float:
    """``rate_hz`` as a finite float > 0 (Hz); DataError naming ``source`` otherwise."""
    if isinstance(rate_hz, bool):  # float(True) is 1.0: a flag passed by mistake
        raise DataError(f"expected a number, got {rate_hz!r}", file=source, field="rate_hz")
    try:
        rate = float(rate_hz)
    except (TypeError, ValueError, OverflowError) as exc:  # Overflow: an int past 1e308
        raise DataError(
            f"expected a number, got {rate_hz!r}", file=source, field="rate_hz"
        ) from exc
    if not (math.isfinite(rate) and rate > 0):
        raise DataError(f"must be finite and > 0, got {rate!r}", file=source, field="rate_hz")
    return rate


def _check_finite(arr: np.ndarray, name: str, source: str | None) -> None:
    finite = np.isfinite(arr)
    if not finite.all():
        row = _first_bad_row(~finite)
        raise DataError("non-finite value (NaN or inf)", file=source, field=name, row=row)


def _check_rows(arr: np.ndarray, name: str, n_samples: int, source: str | None) -> None:
    if arr.shape[0] != n_samples:
        raise DataError(f"has {arr.shape[0]} rows but t has {n_samples}", file=source, field=name)


@dataclass(frozen=True, eq=False, repr=False)
class Trajectory:
    """One recorded trajectory of an n-joint robot, validated on construction.

    Parameters
    ----------
    t : ndarray, shape (T,)
        Sample times in s, finite and strictly increasing; T >= 2.
    q : ndarray, shape (T, n)
        Joint positions in rad.
    dq : ndarray, shape (T, n)
        Joint velocities in rad/s.
    tau : ndarray, shape (T, n)
        Applied joint torques in N m.
    ddq : ndarray, shape (T, n), optional
        Joint accelerations in rad/s^2.
    pose : ndarray, shape (T, 7), optional
        End-effector position (x, y, z) in m and unit quaternion (qx, qy, qz, qw),
        scalar last; the quaternion norm must be within 1e-6 of 1.
    joint_names : tuple of str
        n unique names; ``("joint_0", ..., "joint_<n-1>")`` when empty.
    rate_hz : float, optional
        Nominal sampling rate in Hz (> 0).
    robot, name : str, optional
        Which robot, and a label for this trajectory.
    source : str, optional
        The file the trajectory was read from; named in error messages. It is
        not part of equality: the same data read from two files compare equal.
    meta : Mapping
        Free-form metadata, stored as a read-only mapping.

    Raises
    ------
    DataError
        If any field is malformed. ``error.file`` is ``source``, ``error.field``
        the field name and ``error.row`` the first bad row, where a row applies.

    Notes
    -----
    All arrays are copied to float64, C-contiguous and made read-only, so a
    Trajectory never changes after construction and never aliases its inputs.
    """

    t: np.ndarray
    q: np.ndarray
    dq: np.ndarray
    tau: np.ndarray
    ddq: np.ndarray | None = None
    pose: np.ndarray | None = None
    joint_names: tuple[str, ...] = ()
    rate_hz: float | None = None
    robot: str | None = None
    name: str | None = None
    source: str | None = None
    meta: Mapping[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        src = None if self.source is None else str(self.source)
        set_ = object.__setattr__  # the dataclass is frozen; this is construction
        set_(self, "source", src)

        t = _as_float_array(self.t, "t", src)
        if t.ndim != 1:
            raise DataError(f"expected a 1-D array, got shape {t.shape}", file=src, field="t")
        n_samples = t.shape[0]
        if n_samples < 2:
            raise DataError(f"needs at least 2 samples, got {n_samples}", file=src, field="t")
        _check_finite(t, "t", src)
        increasing = np.diff(t) > 0
        if not increasing.all():
            # Report the sample that fails to come after its predecessor.
            row = _first_bad_row(~increasing) + 1
            raise DataError("time is not strictly increasing", file=src, field="t", row=row)
        set_(self, "t", t)

        n_joints: int | None = None
        for name in ("q", "dq", "tau", "ddq"):
            value = getattr(self, name)
            if value is None:
                if name == "ddq":
                    continue
                raise DataError("is required", file=src, field=name)
            arr = _as_float_array(value, name, src)
            if arr.ndim != 2:
                raise DataError(
                    f"expected a 2-D array (T, n), got shape {arr.shape}", file=src, field=name
                )
            _check_rows(arr, name, n_samples, src)
            if n_joints is None:
                if arr.shape[1] == 0:
                    raise DataError("has no columns (no joints)", file=src, field=name)
                n_joints = arr.shape[1]
            elif arr.shape[1] != n_joints:
                raise DataError(
                    f"has {arr.shape[1]} columns but q has {n_joints}", file=src, field=name
                )
            _check_finite(arr, name, src)
            set_(self, name, arr)
        assert n_joints is not None

        if self.pose is not None:
            pose = _as_float_array(self.pose, "pose", src)
            if pose.ndim != 2 or pose.shape[1] != 7:
                raise DataError(
                    f"expected shape (T, 7) (xyz + quaternion), got {pose.shape}",
                    file=src,
                    field="pose",
                )
            _check_rows(pose, "pose", n_samples, src)
            _check_finite(pose, "pose", src)
            norm_error = np.abs(np.linalg.norm(pose[:, 3:], axis=1) - 1.0)
            if (norm_error > QUATERNION_NORM_TOL).any():
                row = _first_bad_row(norm_error > QUATERNION_NORM_TOL)
                raise DataError(
                    f"quaternion is not unit (|norm - 1| = {norm_error[row]:.3g} > "
                    f"{QUATERNION_NORM_TOL:g})",
                    file=src,
                    field="pose",
                    row=row,
                )
            set_(self, "pose", pose)

        set_(self, "joint_names", self._checked_joint_names(n_joints, src))

        if self.rate_hz is not None:
            set_(self, "rate_hz", checked_rate(self.rate_hz, src))

        for name in ("robot", "name"):
            value = getattr(self, name)
            if value is not None and not isinstance(value, str):
                raise DataError(f"expected a str, got {value!r}", file=src, field=name)

        if not isinstance(self.meta, Mapping):
            raise DataError(
                f"expected a mapping, got {type(self.meta).__name__}", file=src, field="meta"
            )
        set_(self, "meta", MappingProxyType(dict(self.meta)))

    def _checked_joint_names(self, n_joints: int, src: str | None) -> tuple[str, ...]:
        names = self.joint_names
        if isinstance(names, str):  # tuple("abc") would silently give 3 joints
            raise DataError(
                "expected a sequence of names, got a single str", file=src, field="joint_names"
            )
        try:
            names = tuple(str(name) for name in names)
        except TypeError as exc:
            raise DataError(
                f"expected a sequence of names, got {names!r}", file=src, field="joint_names"
            ) from exc
        if not names:
            return tuple(f"joint_{i}" for i in range(n_joints))
        if len(names) != n_joints:
            raise DataError(
                f"has {len(names)} names but the arrays have {n_joints} joints",
                file=src,
                field="joint_names",
            )
        if "" in names:
            raise DataError("contains an empty name", file=src, field="joint_names")
        if len(set(names)) != len(names):
            dupes = sorted({name for name in names if names.count(name) > 1})
            raise DataError(f"names are not unique: {dupes}", file=src, field="joint_names")
        return names

    # -- construction from the transition layout ---------------------------------------

    @classmethod
    def from_transitions(
        cls,
        rows: np.ndarray,
        *,
        rate_hz: float,
        joint_names: Sequence[str] = (),
        robot: str | None = None,
        name: str | None = None,
        source: str | None = None,
        meta: Mapping[str, Any] | None = None,
    ) -> Trajectory:
        """Build a trajectory from chained transition rows.

        Parameters
        ----------
        rows : ndarray, shape (T, 5n)
            One transition per row: ``[q_k, dq_k, tau_k, q_{k+1}, dq_{k+1}]``
            (the layout of the bundled .mat files; for n = 7, columns 0-6, 7-13,
            14-20, 21-27, 28-34). The first 2n columns of row k + 1 must equal the
            last 2n columns of row k within an absolute 1e-9.
        rate_hz : float
            Sampling rate in Hz; the times are ``arange(T + 1) / rate_hz``.
        joint_names, robot, name, source, meta
            As in :class:`Trajectory`.

        Returns
        -------
        Trajectory
            T + 1 samples. The last torque is not recorded, so it holds the last
            row's torque and ``meta["tau_last"] == "held"``; ``transitions()``
            gives back ``rows[:, :3n]`` and ``rows[:, 3n:]``.

        Raises
        ------
        DataError
            If ``rows`` is not a finite 2-D array with a positive width divisible
            by 5 (field ``"rows"``), or if the chaining breaks (field
            ``"next_state"``, row = the first row whose state differs from the
            previous row's next state).

        Notes
        -----
        :meth:`to_transitions` returns ``rows`` bit for bit when the chaining is
        exact (as in the bundled files); otherwise the targets come back as the
        next row's state, which is within 1e-9 of them.
        """
        src = None if source is None else str(source)
        arr = _as_float_array(rows, "rows", src)
        if arr.ndim != 2 or arr.shape[0] < 1 or arr.shape[1] == 0 or arr.shape[1] % 5:
            raise DataError(
                f"expected a (T, 5n) array with T >= 1, got shape {arr.shape}",
                file=src,
                field="rows",
            )
        _check_finite(arr, "rows", src)
        n = arr.shape[1] // 5
        mismatch = np.abs(arr[1:, : 2 * n] - arr[:-1, 3 * n :]) > CHAIN_TOL
        if mismatch.any():
            row = _first_bad_row(mismatch) + 1
            raise DataError(
                f"state of row {row} differs from the next state of row {row - 1} "
                f"by more than {CHAIN_TOL:g}",
                file=src,
                field="next_state",
                row=row,
            )
        rate = checked_rate(rate_hz, src)
        last = arr[-1]
        meta_out = dict(meta or {})
        meta_out["tau_last"] = "held"
        return cls(
            t=np.arange(arr.shape[0] + 1, dtype=np.float64) / rate,
            q=np.vstack([arr[:, :n], last[3 * n : 4 * n]]),
            dq=np.vstack([arr[:, n : 2 * n], last[4 * n :]]),
            tau=np.vstack([arr[:, 2 * n : 3 * n], last[2 * n : 3 * n]]),
            joint_names=joint_names,  # coerced and checked by __post_init__
            rate_hz=rate,
            robot=robot,
            name=name,
            source=src,
            meta=meta_out,
        )

    # -- views ---------------------------------------------------------------------------

    @property
    def n_joints(self) -> int:
        """Number of joints n."""
        return self.q.shape[1]

    @property
    def n_samples(self) -> int:
        """Number of samples T."""
        return self.t.shape[0]

    @property
    def n_transitions(self) -> int:
        """Number of transitions T - 1."""
        return self.t.shape[0] - 1

    @property
    def duration(self) -> float:
        """Time from the first to the last sample, ``t[-1] - t[0]``, in s."""
        return float(self.t[-1] - self.t[0])

    @property
    def state(self) -> np.ndarray:
        """State ``[q, dq]``, shape (T, 2n)."""
        return np.hstack([self.q, self.dq])

    def __len__(self) -> int:
        return self.n_samples

    def transitions(self) -> tuple[np.ndarray, np.ndarray]:
        """Forward-dynamics pairs of consecutive samples.

        Returns
        -------
        X : ndarray, shape (T - 1, 3n)
            ``[q_k, dq_k, tau_k]`` for k = 0 .. T - 2.
        Y : ndarray, shape (T - 1, 2n)
            ``[q_{k+1}, dq_{k+1}]`` for k = 0 .. T - 2.
        """
        x = np.hstack([self.q[:-1], self.dq[:-1], self.tau[:-1]])
        y = np.hstack([self.q[1:], self.dq[1:]])
        return x, y

    def to_transitions(self) -> np.ndarray:
        """Rows in the transition layout of :meth:`from_transitions`.

        Returns
        -------
        ndarray, shape (T - 1, 5n)
            ``[q_k, dq_k, tau_k, q_{k+1}, dq_{k+1}]`` for k = 0 .. T - 2.
        """
        x, y = self.transitions()
        return np.hstack([x, y])

    def slice(self, start: int | None, stop: int | None) -> Trajectory:
        """Samples ``start:stop`` (Python slice semantics, step 1) as a new trajectory.

        Parameters
        ----------
        start, stop : int or None
            Bounds as in ``seq[start:stop]``; negative values count from the end.

        Returns
        -------
        Trajectory
            The selected samples, same metadata. ``meta["tau_last"]`` is dropped
            when the last sample (whose torque was held) is not included.

        Raises
        ------
        DataError
            If fewer than 2 samples are selected.
        """
        lo, hi, _ = slice(start, stop).indices(self.n_samples)
        if hi - lo < 2:
            raise DataError(
                f"slice [{start}:{stop}] of {self.n_samples} samples leaves {max(hi - lo, 0)}; "
                "a trajectory needs at least 2",
                file=self.source,
                field="t",
            )
        meta = dict(self.meta)
        if hi < self.n_samples:
            meta.pop("tau_last", None)
        arrays = {
            name: None if getattr(self, name) is None else getattr(self, name)[lo:hi]
            for name in _ARRAY_FIELDS
        }
        return replace(self, **arrays, meta=meta)

    # -- comparison ----------------------------------------------------------------------

    def __eq__(self, other: object) -> bool:
        """Bitwise-equal arrays and equal metadata; ``source`` is not compared."""
        if not isinstance(other, Trajectory):
            return NotImplemented
        for name in _ARRAY_FIELDS:
            a, b = getattr(self, name), getattr(other, name)
            if (a is None) != (b is None):
                return False
            if a is not None and not np.array_equal(a, b):
                return False
        return (
            self.joint_names == other.joint_names
            and self.rate_hz == other.rate_hz
            and self.robot == other.robot
            and self.name == other.name
            and dict(self.meta) == dict(other.meta)
        )

    __hash__ = None  # type: ignore[assignment]  # equality is by value over arrays

    def __repr__(self) -> str:
        extras = [name for name in ("ddq", "pose") if getattr(self, name) is not None]
        return (
            f"Trajectory(name={self.name!r}, robot={self.robot!r}, n_samples={self.n_samples}, "
            f"n_joints={self.n_joints}, duration={self.duration:.6g}, rate_hz={self.rate_hz!r}"
            + (f", with={extras}" if extras else "")
            + ")"
        )


class TrajectorySet(Sequence[Trajectory]):
    """An immutable, non-empty sequence of trajectories of the same joints.

    Parameters
    ----------
    trajectories : iterable of Trajectory
        At least one; all with the same ``joint_names``.
    name : str, optional
        A label for the set (e.g. the dataset name).
    provenance : str
        Where the data come from: who recorded it, how, and from which file.

    Raises
    ------
    DataError
        If the set is empty, an item is not a Trajectory, or the joint names differ
        (``error.row`` is the index of the first differing trajectory).
    """

    __slots__ = ("_name", "_provenance", "_trajectories")

    def __init__(
        self,
        trajectories: Iterable[Trajectory],
        *,
        name: str | None = None,
        provenance: str = "",
    ) -> None:
        trajs = tuple(trajectories)
        if not trajs:
            raise DataError("a TrajectorySet needs at least one trajectory", field="trajectories")
        for i, traj in enumerate(trajs):
            if not isinstance(traj, Trajectory):
                raise DataError(
                    f"item {i} is a {type(traj).__name__}, not a Trajectory",
                    field="trajectories",
                    row=i,
                )
        first = trajs[0].joint_names
        for i, traj in enumerate(trajs[1:], start=1):
            if traj.joint_names != first:
                raise DataError(
                    f"trajectory {i} ({traj.name!r}) has joints {traj.joint_names}, "
                    f"but trajectory 0 ({trajs[0].name!r}) has {first}",
                    file=traj.source,
                    field="joint_names",
                    row=i,
                )
        self._trajectories = trajs
        self._name = name
        self._provenance = str(provenance)

    # -- sequence protocol -----------------------------------------------------------------

    def __len__(self) -> int:
        return len(self._trajectories)

    def __iter__(self) -> Iterator[Trajectory]:
        return iter(self._trajectories)

    @overload
    def __getitem__(self, index: int) -> Trajectory: ...

    @overload
    def __getitem__(self, index: slice) -> TrajectorySet: ...

    def __getitem__(self, index: int | slice) -> Trajectory | TrajectorySet:
        if isinstance(index, slice):
            return self._derived(self._trajectories[index])
        return self._trajectories[operator.index(index)]

    def _derived(self, trajectories: Iterable[Trajectory]) -> TrajectorySet:
        return TrajectorySet(trajectories, name=self._name, provenance=self._provenance)

    # -- properties ------------------------------------------------------------------------

    @property
    def name(self) -> str | None:
        """Label of the set."""
        return self._name

    @property
    def provenance(self) -> str:
        """Where the data come from."""
        return self._provenance

    @property
    def joint_names(self) -> tuple[str, ...]:
        """The joint names shared by every trajectory."""
        return self._trajectories[0].joint_names

    @property
    def n_joints(self) -> int:
        """Number of joints n."""
        return self._trajectories[0].n_joints

    @property
    def rate_hz(self) -> float | None:
        """The common sampling rate, or None if unknown or not shared."""
        rates = {traj.rate_hz for traj in self._trajectories}
        return rates.pop() if len(rates) == 1 else None

    @property
    def robot(self) -> str | None:
        """The common robot, or None if unknown or not shared."""
        robots = {traj.robot for traj in self._trajectories}
        return robots.pop() if len(robots) == 1 else None

    @property
    def n_samples(self) -> int:
        """Total number of samples, sum of T_i."""
        return sum(traj.n_samples for traj in self._trajectories)

    @property
    def n_transitions(self) -> int:
        """Total number of transitions, sum of T_i - 1."""
        return sum(traj.n_transitions for traj in self._trajectories)

    # -- selection -------------------------------------------------------------------------

    def subset(self, indices: Iterable[int]) -> TrajectorySet:
        """The trajectories at ``indices``, in that order.

        Parameters
        ----------
        indices : iterable of int
            Positions in this set (negative values count from the end).

        Returns
        -------
        TrajectorySet

        Raises
        ------
        IndexError
            If an index is out of range.
        DataError
            If ``indices`` is empty.
        """
        return self._derived(self._trajectories[operator.index(i)] for i in indices)

    def without(self, index: int) -> TrajectorySet:
        """All trajectories but the one at ``index`` (for leave-one-out).

        Raises
        ------
        IndexError
            If ``index`` is out of range.
        DataError
            If the set holds a single trajectory (the result would be empty).
        """
        n = len(self._trajectories)
        i = operator.index(index)
        if not -n <= i < n:
            raise IndexError(f"trajectory index {index} out of range for a set of {n}")
        i %= n
        return self._derived(self._trajectories[:i] + self._trajectories[i + 1 :])

    def segments(self, count: int | None = None, seconds: float | None = None) -> TrajectorySet:
        """Each trajectory cut into contiguous pieces, for leave-one-segment-out on long logs.

        Give ``count`` (pieces of equal length, to a sample) or ``seconds`` (pieces of that
        duration from each trajectory's start; a last piece under 2 samples joins the one
        before). Piece k of trajectory ``NAME`` is named ``NAME/k`` and keeps
        ``meta["segment"] = k``; samples are not copied between pieces, so held-out pieces
        share no sample with the others.

        Raises
        ------
        DataError
            If neither or both are given, ``count`` < 1, ``seconds`` not finite and > 0, or
            a trajectory is too short for ``count`` pieces of at least 2 samples.
        """
        if (count is None) == (seconds is None):
            raise DataError("give the number of segments or their duration, not both or neither")
        pieces = []
        for traj in self._trajectories:
            n = traj.n_samples
            if count is not None:
                if isinstance(count, bool) or not isinstance(count, int) or count < 1:
                    raise DataError(f"segments: expected a count >= 1, got {count!r}")
                if n < 2 * count:
                    raise DataError(
                        f"{traj.name or 'a trajectory'} has {n} samples: too few for {count} "
                        "segments of at least 2",
                        file=traj.source,
                        field="t",
                    )
                edges = np.linspace(0, n, count + 1).round().astype(int)
            else:
                if not (
                    isinstance(seconds, int | float) and math.isfinite(seconds) and seconds > 0
                ):
                    raise DataError(f"segment duration must be finite and > 0 s, got {seconds!r}")
                k = np.floor((traj.t - traj.t[0]) / seconds).astype(int)
                edges = np.append(np.flatnonzero(np.diff(k)) + 1, n)
                edges = np.insert(edges, 0, 0)
                if edges[-1] - edges[-2] < 2 and len(edges) > 2:  # a stub joins the piece before
                    edges = np.delete(edges, -2)
            for j, (a, b) in enumerate(itertools.pairwise(edges)):
                piece = traj.slice(int(a), int(b))
                name = f"{traj.name}/{j}" if traj.name else str(j)
                pieces.append(replace(piece, name=name, meta={**piece.meta, "segment": j}))
        return self._derived(pieces)

    def transitions(self) -> tuple[np.ndarray, np.ndarray]:
        """Transitions of every trajectory, stacked in order.

        Returns
        -------
        X : ndarray, shape (sum(T_i - 1), 3n)
        Y : ndarray, shape (sum(T_i - 1), 2n)
            As in :meth:`Trajectory.transitions`; never pairs samples of two
            different trajectories.
        """
        pairs = [traj.transitions() for traj in self._trajectories]
        return np.vstack([x for x, _ in pairs]), np.vstack([y for _, y in pairs])

    # -- comparison ------------------------------------------------------------------------

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, TrajectorySet):
            return NotImplemented
        return (
            self._name == other._name
            and self._provenance == other._provenance
            and self._trajectories == other._trajectories
        )

    __hash__ = None  # type: ignore[assignment]

    def __repr__(self) -> str:
        return (
            f"TrajectorySet(name={self._name!r}, n_trajectories={len(self)}, "
            f"n_joints={self.n_joints}, n_transitions={self.n_transitions}, "
            f"rate_hz={self.rate_hz!r}, robot={self.robot!r})"
        )

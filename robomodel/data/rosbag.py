"""Read and write ``sensor_msgs/JointState`` logs in ROS 1 and ROS 2 bags.

:func:`read_bag` turns the JointState messages of one topic into a
:class:`~robomodel.data.TrajectorySet`: ``position`` -> ``q``, ``velocity`` ->
``dq``, ``effort`` -> ``tau``, stamped by ``header.stamp``. A log is rarely clean,
so the reader states what it does about it rather than guessing silently:

- joints are picked by name, so messages that list them in another order (or list
  more joints) are reordered; a message that lacks a requested joint is refused;
- messages out of time order are sorted; exact duplicates (same stamp, same values)
  are dropped, and a stamp repeated with different values is refused;
- a gap longer than ``max_gap_s`` splits the log into separate trajectories, since
  interpolating across a dropout would invent data;
- stamps that are not uniform are resampled onto the grid ``t_k = t_0 + k / rate_hz``
  by linear interpolation (JointState positions are not wrapped, so no unwrapping).

Every count (duplicates, sorted, reordered, gaps, dropped segments) is kept in the
trajectories' ``meta``. Anything wrong with the bag, from a missing file or a
truncated chunk to a NaN or a short ``position`` array, raises
:class:`~robomodel.errors.DataError` naming the file, the message field and the
message's index on the topic, never a raw exception of rosbags, sqlite or MCAP.

:func:`write_bag` writes trajectories back as JointState messages, to a ROS 1 ``.bag``
file or a ROS 2 bag directory (sqlite3 or MCAP storage), atomically.

Both go through the `rosbags <https://gitlab.com/ternaris/rosbags>`_ library, imported
on first use.
"""

from __future__ import annotations

import functools
import io
import math
import os
import shutil
import tempfile
import types
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any, Literal

import numpy as np

from robomodel.archive import inflate_limit
from robomodel.data.trajectory import Trajectory, TrajectorySet, checked_rate
from robomodel.errors import DataError

if TYPE_CHECKING:
    from rosbags.typesys.store import Typestore

__all__ = ["read_bag", "write_bag"]

PathLike = str | os.PathLike[str]

#: The message type read and written, in rosbags' (ROS 2) spelling.
JOINT_STATE = "sensor_msgs/msg/JointState"
#: Suffixes of the bag files :func:`read_bag` opens (a ROS 2 bag may also be a folder).
BAG_SUFFIXES = (".bag", ".mcap", ".db3")
#: Largest relative deviation of a sample interval from the median for stamps to count
#: as uniform (read without resampling when ``rate_hz`` is None).
UNIFORM_TOL = 0.01
#: Default ``max_gap_s`` of :func:`read_bag`, in sample periods of the target rate.
MAX_GAP_PERIODS = 5.0
#: Default first stamp (ns) of :func:`write_bag` when a trajectory carries no ``t0_ns``:
#: ROS reads a zero stamp as "not set", so t = 0 must not map to stamp 0.
DEFAULT_T0_NS = 1_000_000_000
#: Metadata version of the ROS 2 bags written (rosbags writes 8 or 9).
ROSBAG2_VERSION = 8

_NS = 1_000_000_000


# -- rosbags, imported on first use -------------------------------------------------------


@functools.cache
def _typestore(ros_version: int) -> Typestore:
    """ROS 1 Noetic or ROS 2 Humble type store (built once; about 0.1 s)."""
    from rosbags.typesys import Stores, get_typestore

    return get_typestore(Stores.ROS1_NOETIC if ros_version == 1 else Stores.ROS2_HUMBLE)


class _InflateLimit(DataError):
    """A compressed chunk, message or file of a bag inflates past :func:`inflate_limit`."""


def _inflate_limit_error() -> _InflateLimit:
    return _InflateLimit(
        "a compressed chunk, message or storage file of the bag inflates past the limit of "
        f"{inflate_limit() / 2**20:g} MiB (raise it with ROBOMODEL_MAX_INFLATE_MB if the "
        "file is trusted)"
    )


def _bounded(factory: Callable[[], Any], *, multi: bool) -> Callable[[bytes], bytes]:
    """A one-shot decompressor like ``bz2.decompress`` that stops at the inflate limit.

    ``factory`` makes a streaming decompressor (``decompress(data, max_length)``,
    ``eof``, ``unused_data``, ``needs_input``); ``multi``: concatenated streams are
    read on, as ``bz2.decompress`` and ``zstd.decompress`` do (``lz4.frame`` reads
    one frame).
    """

    def inflate(data: bytes) -> bytes:
        limit = inflate_limit()
        out: list[bytes] = []
        total = 0
        rest = bytes(data)
        while True:
            stream = factory()
            piece = stream.decompress(rest, max_length=limit + 1 - total)
            total += len(piece)
            if total > limit:
                raise _inflate_limit_error()
            out.append(piece)
            if not stream.eof:
                # Input used up before the end of the stream: what the one-shot
                # functions call truncated data.
                raise EOFError("compressed data ended before the end-of-stream marker")
            rest = stream.unused_data
            if not (multi and rest):
                return b"".join(out)

    return inflate


class _BoundedReader(io.RawIOBase):
    """A readable stream that fails once more than the inflate limit has been read from it."""

    def __init__(self, inner: Any) -> None:
        self.inner = inner
        self.limit = inflate_limit()
        self.total = 0

    def readable(self) -> bool:
        return True

    def readinto(self, buffer: Any) -> int:
        view = memoryview(buffer).cast("B")
        piece = self.inner.read(min(len(view), self.limit + 1 - self.total))
        self.total += len(piece)
        if self.total > self.limit:
            raise _inflate_limit_error()
        view[: len(piece)] = piece
        return len(piece)

    def close(self) -> None:
        self.inner.close()
        super().close()


@functools.cache
def _bound_rosbags() -> None:
    """Make every decompression that rosbags does stop at :func:`inflate_limit` bytes.

    rosbags inflates ROS 1 chunks (bz2, lz4), MCAP chunks (lz4, zstd) and ROS 2
    compressed messages and storage files (zstd) with one-shot calls that trust the
    data: a few kilobytes can inflate to gigabytes (or, for a compressed storage
    file, fill the temporary folder). Its decompressor tables are swapped, once per
    process, for bounded ones that behave the same below the limit; the limit is
    read at each call, per chunk, message or file (what is held in memory at once).
    """
    import bz2

    import lz4.frame
    import rosbags.rosbag1.reader as rosbag1_reader
    import rosbags.rosbag2.reader as rosbag2_reader
    import rosbags.rosbag2.storage_mcap as storage_mcap

    zstd = rosbag2_reader.zstd
    tables = (rosbag1_reader.decompressors, storage_mcap.DECOMPRESSORS)
    if not all(isinstance(table, dict) for table in tables) or not hasattr(zstd, "open"):
        raise ImportError("this rosbags version's decompressors cannot be bounded; pin rosbags")
    bz2_inflate = _bounded(bz2.BZ2Decompressor, multi=True)
    lz4_inflate = _bounded(lz4.frame.LZ4FrameDecompressor, multi=False)
    zstd_inflate = _bounded(zstd.ZstdDecompressor, multi=True)
    rosbag1_reader.decompressors.update({"bz2": bz2_inflate, "lz4": lz4_inflate})
    storage_mcap.DECOMPRESSORS.update(
        {"lz4": lambda data, _: lz4_inflate(data), "zstd": lambda data, _: zstd_inflate(data)}
    )

    def zstd_open(fileobj: Any, mode: str = "rb") -> io.BufferedReader:
        return io.BufferedReader(_BoundedReader(zstd.open(fileobj, mode)))

    rosbag2_reader.zstd = types.SimpleNamespace(open=zstd_open, decompress=zstd_inflate)


def _rosbags_failure(exc: BaseException, p: Path, doing: str) -> DataError:
    """A DataError for any exception rosbags (or sqlite, MCAP, the OS) raised on ``p``."""
    if isinstance(exc, PermissionError):
        return DataError(f"permission denied while {doing}: {exc}", file=p)
    # On a truncated or corrupt bag rosbags raises its own errors but also KeyError,
    # AssertionError, UnicodeDecodeError, MemoryError, apsw.CorruptError, ...: any of
    # them means the bag cannot be read.
    return DataError(
        f"cannot read the bag (truncated or corrupt?) while {doing}: {type(exc).__name__}: {exc}",
        file=p,
    )


# -- locating the bag --------------------------------------------------------------------


def _bag_location(path: PathLike) -> tuple[Path, int]:
    """The path to hand to rosbags, and the ROS version (1 or 2) of the bag there."""
    p = Path(path)
    if p.name == "metadata.yaml" and p.is_file():
        p = p.parent
    if not p.exists():
        raise DataError("no such file or directory", file=p)
    if p.is_dir():
        if not (p / "metadata.yaml").is_file():
            raise DataError("a folder but not a ROS 2 bag (it has no metadata.yaml)", file=p)
        if p.suffix == ".bag":
            # rosbags' AnyReader takes every path ending in .bag for a ROS 1 file.
            raise DataError(
                "a ROS 2 bag folder named '*.bag' cannot be opened by rosbags; rename it",
                file=p,
            )
        for db3 in sorted(p.glob("*.db3")):
            _check_sqlite_size(db3, p)
        return p, 2
    if not p.is_file():
        raise DataError("not a regular file or folder", file=p)
    suffix = p.suffix.lower()
    if suffix not in BAG_SUFFIXES:
        raise DataError(
            f"unknown bag type {p.suffix!r}; expected a ROS 2 bag folder or a file ending "
            f"in one of {list(BAG_SUFFIXES)}",
            file=p,
        )
    if p.stat().st_size == 0:
        raise DataError("empty file", file=p)
    if suffix != p.suffix:
        # rosbags chooses the reader by the exact suffix.
        raise DataError(
            f"rosbags recognises only the lower-case suffix {suffix!r}; rename the file", file=p
        )
    if suffix == ".db3":
        _check_sqlite_size(p, p)
    return p, 1 if suffix == ".bag" else 2


def _check_sqlite_size(db3: Path, p: Path) -> None:
    """Refuse a sqlite3 file whose size is not a whole number of pages (truncated).

    SQLite reads such a file without complaint as long as the lost bytes held no
    data, so a chopped file is caught here rather than by rosbags.
    """
    try:
        with db3.open("rb") as fh:
            head = fh.read(100)
    except OSError as exc:
        raise DataError(f"cannot read {db3.name!r}: {exc}", file=p) from exc
    if len(head) < 100 or not head.startswith(b"SQLite format 3\0"):
        return  # not sqlite at all: rosbags says so
    page = int.from_bytes(head[16:18], "big")
    page = 65536 if page == 1 else page
    size = db3.stat().st_size
    if page and size % page:
        raise DataError(
            f"truncated sqlite3 storage {db3.name!r}: {size} bytes is not a whole number "
            f"of {page}-byte pages",
            file=p,
        )


# -- reading messages --------------------------------------------------------------------


@dataclass
class _Messages:
    """The selected columns of every message on a topic, in the order read."""

    topic: str
    names: tuple[str, ...]
    recv_ns: np.ndarray  # (m,) int64, bag receive time
    stamp_ns: np.ndarray  # (m,) int64, header.stamp
    q: np.ndarray  # (m, n)
    dq: np.ndarray | None  # (m, n), None when derived
    tau: np.ndarray  # (m, n)
    reordered: int


def _choose_topic(topics: dict[str, Any], topic: str | None, p: Path) -> str:
    joint_topics = sorted(name for name, info in topics.items() if info.msgtype == JOINT_STATE)
    if topic is not None:
        if not isinstance(topic, str):
            raise DataError(f"expected a topic name, got {topic!r}", file=p, field="topic")
        if topic not in topics:
            raise DataError(
                f"no topic {topic!r} in the bag; its JointState topics are {joint_topics}",
                file=p,
                field="topic",
            )
        if topics[topic].msgtype != JOINT_STATE:
            raise DataError(
                f"topic {topic!r} holds {topics[topic].msgtype}, not {JOINT_STATE}; "
                f"the JointState topics are {joint_topics}",
                file=p,
                field="topic",
            )
        return topic
    if not joint_topics:
        others = {name: info.msgtype for name, info in sorted(topics.items())}
        raise DataError(f"no {JOINT_STATE} topic in the bag (topics: {others})", file=p)
    if len(joint_topics) > 1:
        raise DataError(
            f"several {JOINT_STATE} topics: {joint_topics}; choose one with topic=",
            file=p,
            field="topic",
        )
    return joint_topics[0]


def _checked_joint_names(joint_names: Sequence[str] | None, p: Path) -> tuple[str, ...] | None:
    if joint_names is None:
        return None
    if isinstance(joint_names, str):
        raise DataError(
            "expected a sequence of names, got a single str", file=p, field="joint_names"
        )
    names = tuple(joint_names)
    if not names or not all(isinstance(name, str) and name for name in names):
        raise DataError(
            f"expected non-empty joint names, got {joint_names!r}", file=p, field="joint_names"
        )
    if len(set(names)) != len(names):
        raise DataError(f"names are not unique: {names}", file=p, field="joint_names")
    return names


class _Selector:
    """Checks one message and picks the requested joints' columns from it."""

    def __init__(self, wanted: tuple[str, ...] | None, derive_velocity: bool, p: Path) -> None:
        self.wanted = wanted
        self.derive_velocity = derive_velocity
        self.p = p
        self.first: tuple[str, ...] | None = None
        self.cache: dict[tuple[str, ...], np.ndarray] = {}
        self.reordered = 0

    def _index(self, names: tuple[str, ...], i: int) -> np.ndarray:
        idx = self.cache.get(names)
        if idx is not None:
            return idx
        if not names:
            raise DataError("message lists no joint names", file=self.p, field="name", row=i)
        if len(set(names)) != len(names):
            dupes = sorted({name for name in names if names.count(name) > 1})
            raise DataError(
                f"message names a joint twice: {dupes}", file=self.p, field="name", row=i
            )
        assert self.wanted is not None
        where = {name: j for j, name in enumerate(names)}
        missing = [name for name in self.wanted if name not in where]
        if missing:
            raise DataError(
                f"message {i} lacks joint {missing[0]!r} (it has {list(names)})",
                file=self.p,
                field="name",
                row=i,
            )
        idx = np.array([where[name] for name in self.wanted], dtype=np.intp)
        self.cache[names] = idx
        return idx

    def _column(self, values: Any, field: str, n: int, idx: np.ndarray, i: int) -> np.ndarray:
        arr = np.asarray(values, dtype=np.float64)
        if arr.shape != (n,):
            if arr.size == 0:
                hint = ""
                if field == "velocity":
                    hint = "; pass derive_velocity=True to differentiate q"
                raise DataError(
                    f"is not recorded (empty) in message {i}{hint}",
                    file=self.p,
                    field=field,
                    row=i,
                )
            raise DataError(
                f"has {arr.size} values but the message names {n} joints",
                file=self.p,
                field=field,
                row=i,
            )
        out = arr[idx]
        bad = ~np.isfinite(out)
        if bad.any():
            assert self.wanted is not None
            joint = self.wanted[int(np.flatnonzero(bad)[0])]
            raise DataError(
                f"non-finite value (NaN or inf) for joint {joint!r}",
                file=self.p,
                field=field,
                row=i,
            )
        return out

    def __call__(self, msg: Any, i: int) -> tuple[np.ndarray, np.ndarray | None, np.ndarray]:
        names = tuple(str(name) for name in msg.name)
        if self.first is None:
            self.first = names
            if self.wanted is None:
                self.wanted = names  # an empty list is refused by _index
        elif names != self.first:
            self.reordered += 1
        idx = self._index(names, i)
        n = len(names)
        q = self._column(msg.position, "position", n, idx, i)
        dq = None if self.derive_velocity else self._column(msg.velocity, "velocity", n, idx, i)
        tau = self._column(msg.effort, "effort", n, idx, i)
        return q, dq, tau


def _read_messages(
    p: Path,
    ros_version: int,
    topic: str | None,
    joint_names: tuple[str, ...] | None,
    derive_velocity: bool,
) -> _Messages:
    from rosbags.highlevel import AnyReader

    select = _Selector(joint_names, derive_velocity, p)
    recv: list[int] = []
    stamps: list[int] = []
    qs: list[np.ndarray] = []
    dqs: list[np.ndarray] = []
    taus: list[np.ndarray] = []
    _bound_rosbags()
    doing = "opening it"
    try:
        with AnyReader([p], default_typestore=_typestore(ros_version)) as reader:
            doing = "listing its topics"
            chosen = _choose_topic(reader.topics, topic, p)
            connections = reader.topics[chosen].connections
            expected = reader.topics[chosen].msgcount
            doing = f"reading topic {chosen!r}"
            for i, (conn, timestamp, raw) in enumerate(reader.messages(connections=connections)):
                msg = reader.deserialize(raw, conn.msgtype)
                stamp = msg.header.stamp
                q, dq, tau = select(msg, i)
                recv.append(int(timestamp))
                stamps.append(int(stamp.sec) * _NS + int(stamp.nanosec))
                qs.append(q)
                if dq is not None:
                    dqs.append(dq)
                taus.append(tau)
    except _InflateLimit as exc:
        raise DataError(exc.reason, file=p) from exc
    except DataError:
        raise
    except Exception as exc:
        raise _rosbags_failure(exc, p, doing) from exc
    if not qs:
        raise DataError(f"topic {chosen!r} holds no messages", file=p, field="topic")
    if len(qs) != expected:
        raise DataError(
            f"the bag's index counts {expected} messages on topic {chosen!r} but {len(qs)} "
            "could be read (truncated or inconsistent bag?)",
            file=p,
            field="topic",
        )
    assert select.wanted is not None
    return _Messages(
        topic=chosen,
        names=select.wanted,
        recv_ns=np.array(recv, dtype=np.int64),
        stamp_ns=np.array(stamps, dtype=np.int64),
        q=np.vstack(qs),
        dq=None if derive_velocity else np.vstack(dqs),
        tau=np.vstack(taus),
        reordered=select.reordered,
    )


# -- from messages to trajectories -------------------------------------------------------


def _time_base(msgs: _Messages, p: Path) -> tuple[np.ndarray, str]:
    """Stamps (ns) to use, and where they come from."""
    zero = msgs.stamp_ns == 0
    if zero.all():
        return msgs.recv_ns, "receive_time"
    if zero.any():
        row = int(np.flatnonzero(zero)[0])
        raise DataError(
            "header.stamp is zero (unset) in this message but set in others",
            file=p,
            field="header.stamp",
            row=row,
        )
    return msgs.stamp_ns, "header.stamp"


def _dedupe(
    ns: np.ndarray, values: list[np.ndarray], p: Path
) -> tuple[np.ndarray, np.ndarray, int, int]:
    """Sort by time and drop exact duplicates.

    Returns the kept message indices (bag order), their stamps, the number of
    messages that came earlier than their predecessor, and the number dropped.
    """
    out_of_order = int(np.count_nonzero(np.diff(ns) < 0))
    order = np.argsort(ns, kind="stable")
    sorted_ns = ns[order]
    same = np.flatnonzero(np.diff(sorted_ns) == 0) + 1  # positions repeating the previous
    keep = np.ones(order.size, dtype=bool)
    for pos in same:
        # Compare with the first message of the run of equal stamps.
        first = pos - 1
        while not keep[first]:
            first -= 1
        a, b = order[first], order[pos]
        if any(not np.array_equal(v[a], v[b]) for v in values):
            raise DataError(
                f"message {b} has the same stamp ({sorted_ns[pos]} ns) as message {a} "
                "but different values",
                file=p,
                field="header.stamp",
                row=int(b),
            )
        keep[pos] = False
    return order[keep], sorted_ns[keep], out_of_order, int(same.size)


def _resample(t: np.ndarray, y: np.ndarray, grid: np.ndarray) -> np.ndarray:
    """Linear interpolation of each column of ``y`` (T, n) from ``t`` onto ``grid``."""
    return np.column_stack([np.interp(grid, t, y[:, j]) for j in range(y.shape[1])])


def read_bag(
    path: PathLike,
    *,
    topic: str | None = None,
    joint_names: Sequence[str] | None = None,
    rate_hz: float | None = None,
    robot: str | None = None,
    max_gap_s: float | None = None,
    derive_velocity: bool = False,
) -> TrajectorySet:
    """Read the ``sensor_msgs/JointState`` messages of a ROS 1 or ROS 2 bag.

    Parameters
    ----------
    path : str or path-like
        A ROS 1 ``.bag`` file; a ROS 2 bag folder (with ``metadata.yaml``, sqlite3 or
        MCAP storage) or its ``metadata.yaml``; or a bare ROS 2 ``.db3`` / ``.mcap``
        storage file (read on its own: the other files of a split bag are not).
    topic : str, optional
        The JointState topic to read. By default the bag's only JointState topic; a
        bag with several needs this.
    joint_names : sequence of str, optional
        The joints to keep, in this column order. By default those of the first
        message, in its order. Each message's columns are picked by name, so
        messages that list the joints in another order are reordered.
    rate_hz : float, optional
        Resample every trajectory onto ``t_k = t_0 + k / rate_hz`` (linear
        interpolation of q, dq and tau; no low-pass filter, so resample a fast log
        to a much lower rate only if it holds no content above the new Nyquist rate).
        When None, the stamps must be uniform (every interval within 1% of the
        median); they are then kept as recorded and ``rate_hz`` is the measured rate,
        (number of intervals) / (their total time).
    robot : str, optional
        Robot label stored on each trajectory.
    max_gap_s : float, optional
        An interval between consecutive stamps longer than this splits the log into
        separate trajectories rather than being interpolated across. Default: 5
        sample periods of ``rate_hz`` (or of the median interval when it is None).
    derive_velocity : bool
        If True, dq is not read but computed from q (after resampling) with
        ``np.gradient``, second-order central differences; for bags that do not
        record velocity. If False, a message with an empty ``velocity`` is refused.

    Returns
    -------
    TrajectorySet
        One trajectory per segment between gaps, named ``<stem>_<k>`` (``stem``:
        the bag's file or folder name without suffix). Times are in s from the
        first kept stamp of the bag, on one clock for all segments; ``source`` is
        the path read. ``meta`` holds ``format`` ("rosbag1" / "rosbag2"), ``topic``,
        ``message_count``, ``time_source`` ("header.stamp", or "receive_time" when
        every header stamp is zero), ``t0_ns`` (absolute stamp of t = 0),
        ``out_of_order`` (messages stamped earlier than their predecessor; sorted),
        ``duplicates_dropped``, ``reordered_messages`` (name lists differing from the
        first message's), ``gaps`` ([[t_before, t_after], ...] in s),
        ``segment`` (k), ``segments_dropped`` (segments shorter than 2 samples),
        ``resampled`` and ``dq`` ("recorded" or "derived").

    Raises
    ------
    DataError
        If the path is missing, not a bag, empty, truncated or corrupt; if there is
        no JointState topic, several and no ``topic``, or the topic is empty; if a
        message lacks a requested joint (``field="name"``), has a ``position``,
        ``velocity`` or ``effort`` array of the wrong length or empty, or a NaN or
        inf value (``field`` is that array); if a stamp repeats with different values
        or only some stamps are zero (``field="header.stamp"``); if the stamps are not
        uniform and no ``rate_hz`` is given; or if no segment has 2 samples.
        ``error.row`` is the index of the message on the topic in the bag's
        (receive-time) order.

    Examples
    --------
    >>> import tempfile, numpy as np
    >>> t = np.arange(5) / 100.0
    >>> traj = Trajectory(t=t, q=np.c_[t, -t], dq=np.ones((5, 2)), tau=np.zeros((5, 2)),
    ...                   joint_names=("shoulder", "elbow"))
    >>> with tempfile.TemporaryDirectory() as tmp:
    ...     write_bag(traj, f"{tmp}/arm.bag")
    ...     tset = read_bag(f"{tmp}/arm.bag")
    >>> tset[0].name, tset.joint_names, round(tset.rate_hz, 6)
    ('arm_0', ('shoulder', 'elbow'), 100.0)
    """
    p, ros_version = _bag_location(path)
    wanted = _checked_joint_names(joint_names, p)
    rate = None if rate_hz is None else checked_rate(rate_hz, p)
    if max_gap_s is not None:
        try:
            if isinstance(max_gap_s, bool):
                raise TypeError("a bool is not a duration")
            max_gap = float(max_gap_s)
        except (TypeError, ValueError, OverflowError) as exc:  # Overflow: an int past 1e308
            raise DataError(
                f"expected a number, got {max_gap_s!r}", file=p, field="max_gap_s"
            ) from exc
        if not (math.isfinite(max_gap) and max_gap > 0):
            raise DataError(f"must be finite and > 0, got {max_gap_s!r}", file=p, field="max_gap_s")

    msgs = _read_messages(p, ros_version, topic, wanted, bool(derive_velocity))
    ns_all, time_source = _time_base(msgs, p)
    values = [v for v in (msgs.q, msgs.dq, msgs.tau) if v is not None]
    kept, ns, out_of_order, dropped = _dedupe(ns_all, values, p)
    if ns.size < 2:
        raise DataError(
            f"topic {msgs.topic!r} holds {ns.size} distinct stamp(s); "
            "a trajectory needs at least 2",
            file=p,
            field="header.stamp",
        )
    t0_ns = int(ns[0])
    t = (ns - t0_ns) / _NS
    dt = np.diff(t)
    period = 1.0 / rate if rate is not None else float(np.median(dt))
    gap = MAX_GAP_PERIODS * period if max_gap_s is None else max_gap
    cuts = np.flatnonzero(dt > gap) + 1
    bounds = list(zip([0, *cuts.tolist()], [*cuts.tolist(), t.size], strict=True))
    gaps = [[float(t[c - 1]), float(t[c])] for c in cuts]

    out_rate = rate
    if rate is None:
        inner = np.ones(dt.size, dtype=bool)
        inner[cuts - 1] = False
        ref = float(np.median(dt[inner])) if inner.any() else period
        off = inner & (np.abs(dt - ref) > UNIFORM_TOL * ref)
        if off.any():
            k = int(np.flatnonzero(off)[0]) + 1
            raise DataError(
                f"stamps are not uniform within {UNIFORM_TOL:.0%} (sample intervals from "
                f"{dt[inner].min():.6g} to {dt[inner].max():.6g} s, median {ref:.6g} s); "
                "pass rate_hz to resample them",
                file=p,
                field="header.stamp",
                row=int(kept[k]),
            )
        n_intervals = sum(hi - lo - 1 for lo, hi in bounds)
        span = sum(t[hi - 1] - t[lo] for lo, hi in bounds)
        out_rate = n_intervals / span if n_intervals else None

    stem = p.stem if p.is_file() else p.name
    base_meta: dict[str, Any] = {
        "format": f"rosbag{ros_version}",
        "topic": msgs.topic,
        "message_count": int(ns_all.size),
        "time_source": time_source,
        "t0_ns": t0_ns,
        "out_of_order": out_of_order,
        "duplicates_dropped": dropped,
        "reordered_messages": msgs.reordered,
        "gaps": gaps,
        "resampled": rate is not None,
        "dq": "derived" if derive_velocity else "recorded",
    }
    segments: list[dict[str, np.ndarray]] = []
    grid_bytes = 0.0  # what the resampled arrays will take
    for lo, hi in bounds:
        if hi - lo < 2:
            continue
        ts = t[lo:hi]
        cols = {
            name: arr[kept[lo:hi]]
            for name, arr in (("q", msgs.q), ("dq", msgs.dq), ("tau", msgs.tau))
            if arr is not None
        }
        if rate is not None:
            # The relative slack keeps a last grid point that rounding puts a hair late.
            intervals = float(np.floor((ts[-1] - ts[0]) * rate * (1 + 1e-12)))  # may be inf
            if intervals < 1:
                continue
            grid_bytes += (intervals + 1) * (1 + 3 * msgs.q.shape[1]) * 8
            if grid_bytes > inflate_limit():
                raise DataError(
                    f"resampling {t[-1] - t[0]:.6g} s at {rate:g} Hz would take more than the "
                    f"limit of {inflate_limit() / 2**20:g} MiB (raise it with "
                    "ROBOMODEL_MAX_INFLATE_MB, or choose a lower rate)",
                    file=p,
                    field="rate_hz",
                )
            grid = ts[0] + np.arange(int(intervals) + 1) / rate
            cols = {name: _resample(ts, arr, grid) for name, arr in cols.items()}
            ts = grid
        if derive_velocity:
            cols["dq"] = np.gradient(cols["q"], ts, axis=0)
        segments.append({"t": ts, **cols})
    if not segments:
        raise DataError(
            f"no segment between gaps holds 2 samples ({len(bounds)} segments, gaps over "
            f"{gap:.6g} s)",
            file=p,
            field="header.stamp",
        )
    base_meta["segments_dropped"] = len(bounds) - len(segments)
    trajectories = [
        Trajectory(
            **arrays,
            joint_names=msgs.names,
            rate_hz=out_rate,
            robot=robot,
            name=f"{stem}_{k}",
            source=str(p),
            meta={**base_meta, "segment": k},
        )
        for k, arrays in enumerate(segments)
    ]
    return TrajectorySet(trajectories, name=stem, provenance=f"read from {p}, topic {msgs.topic}")


# -- writing -----------------------------------------------------------------------------


def _as_set(trajs: TrajectorySet | Trajectory) -> TrajectorySet:
    if isinstance(trajs, TrajectorySet):
        return trajs
    if isinstance(trajs, Trajectory):
        return TrajectorySet([trajs])
    raise TypeError(f"expected a TrajectorySet or a Trajectory, got {type(trajs).__name__}")


def _stamps(
    tset: TrajectorySet, t0_ns: int | None, gap_s: float | None, p: Path
) -> list[np.ndarray]:
    """Stamp (ns, int64) of every sample of every trajectory, on one increasing clock."""
    if t0_ns is None:
        t0 = tset[0].meta.get("t0_ns", DEFAULT_T0_NS)
        if not isinstance(t0, int) or isinstance(t0, bool):
            t0 = DEFAULT_T0_NS
    elif isinstance(t0_ns, int) and not isinstance(t0_ns, bool):
        t0 = t0_ns
    else:
        raise DataError(f"expected an int (ns), got {t0_ns!r}", file=p, field="t0_ns")
    if gap_s is None:
        gap = 10.0 * max(float(np.diff(traj.t).max()) for traj in tset)
    else:
        try:
            gap = float(gap_s)
        except (TypeError, ValueError, OverflowError) as exc:
            raise DataError(f"expected a number, got {gap_s!r}", file=p, field="gap_s") from exc
        if not (math.isfinite(gap) and gap > 0):
            raise DataError(f"must be finite and > 0, got {gap_s!r}", file=p, field="gap_s")
    out = []
    end = -math.inf
    for i, traj in enumerate(tset):
        shift = max(0.0, end + gap - float(traj.t[0]))
        first = t0 + round((float(traj.t[0]) + shift) * _NS)
        last = t0 + round((float(traj.t[-1]) + shift) * _NS)
        if first <= 0 or last >= 2**31 * _NS:
            raise DataError(
                f"trajectory {i} would be stamped from {first} to {last} ns, outside ROS "
                "time (0 means 'unset'; at most 2**31 s); choose t0_ns",
                file=p,
                field="t0_ns",
            )
        ns = t0 + np.rint((traj.t + shift) * _NS).astype(np.int64)
        if (np.diff(ns) <= 0).any():
            row = int(np.flatnonzero(np.diff(ns) <= 0)[0]) + 1
            raise DataError(
                f"trajectory {i}: samples closer than 1 ns get the same stamp",
                file=p,
                field="t",
                row=row,
            )
        out.append(ns)
        end = float(traj.t[-1]) + shift
    return out


def _is_bag(p: Path, ros_version: int) -> bool:
    if ros_version == 1:
        return p.is_file() and not p.is_symlink()
    return p.is_dir() and not p.is_symlink() and (p / "metadata.yaml").is_file()


def write_bag(
    trajectories: TrajectorySet | Trajectory,
    path: PathLike,
    *,
    topic: str = "/joint_states",
    version: Literal[1, 2] | None = None,
    storage: Literal["sqlite3", "mcap"] = "sqlite3",
    overwrite: bool = False,
    t0_ns: int | None = None,
    gap_s: float | None = None,
) -> None:
    """Write trajectories as ``sensor_msgs/JointState`` messages to a ROS 1 or 2 bag.

    Sample k becomes one message: ``header.stamp`` (also the receive time) is
    ``t0_ns + round(t_k * 1e9)`` ns, ``name`` the joint names, ``position`` q,
    ``velocity`` dq, ``effort`` tau. The trajectories of a set are written one after
    another on one topic; one that would start less than ``gap_s`` after the previous
    one ends is shifted later, so that :func:`read_bag` splits the bag back into the
    same trajectories. ddq, pose, names, robot and meta are not stored.

    Parameters
    ----------
    trajectories : TrajectorySet or Trajectory
        What to write.
    path : str or path-like
        A ``.bag`` file (ROS 1) or a ROS 2 bag folder, created atomically: the bag is
        written under a temporary name in the same folder and renamed into place.
    topic : str
        The topic name.
    version : {1, 2}, optional
        ROS version; by default 1 if ``path`` ends in ``.bag``, else 2.
    storage : {"sqlite3", "mcap"}
        Storage of a ROS 2 bag (metadata version 8; types of ROS 2 Humble). A ROS 1
        bag is written in format 2.0 with the types of ROS 1 Noetic.
    overwrite : bool
        Replace an existing bag at ``path``. Only a file (ROS 1) or a folder holding
        a ``metadata.yaml`` (ROS 2) is ever replaced.
    t0_ns : int, optional
        Stamp (ns) of t = 0. By default the first trajectory's ``meta["t0_ns"]`` (set
        by :func:`read_bag`, so a read bag is written back with its own stamps), else
        1 s (:data:`DEFAULT_T0_NS`): a zero stamp means "unset" in ROS.
    gap_s : float, optional
        Least time between the end of one trajectory and the start of the next.
        Default: 10 times the longest sample interval of the set.

    Raises
    ------
    DataError
        If ``path`` exists (and ``overwrite`` is False, or it is not a bag), its
        folder does not exist, its suffix does not match ``version``, an argument is
        invalid, or a stamp would not fit ROS time.
    """
    from rosbags.rosbag1 import Writer as Writer1
    from rosbags.rosbag2 import StoragePlugin
    from rosbags.rosbag2 import Writer as Writer2

    tset = _as_set(trajectories)
    target = Path(path)
    is_bag_suffix = target.suffix == ".bag"
    ros_version = version if version is not None else (1 if is_bag_suffix else 2)
    if ros_version not in (1, 2):
        raise DataError(f"expected 1 or 2, got {version!r}", file=target, field="version")
    if is_bag_suffix != (ros_version == 1):
        raise DataError(
            "a ROS 1 bag must end in .bag and a ROS 2 bag (a folder) must not: "
            "readers tell them apart by the suffix",
            file=target,
            field="version",
        )
    plugins = {"sqlite3": StoragePlugin.SQLITE3, "mcap": StoragePlugin.MCAP}
    if storage not in plugins:
        raise DataError(
            f"expected one of {sorted(plugins)}, got {storage!r}", file=target, field="storage"
        )
    if not isinstance(topic, str) or not topic:
        raise DataError(f"expected a topic name, got {topic!r}", file=target, field="topic")
    if target.exists() or target.is_symlink():
        if not overwrite:
            raise DataError("exists already; pass overwrite=True to replace it", file=target)
        if not _is_bag(target, ros_version):
            raise DataError(
                f"exists and is not a ROS {ros_version} bag; not replacing it", file=target
            )
    if not target.parent.is_dir():
        raise DataError("the folder to write into does not exist", file=target)
    stamps = _stamps(tset, t0_ns, gap_s, target)

    typestore = _typestore(ros_version)
    types = typestore.types
    joint_state, header, time = (
        types[JOINT_STATE],
        types["std_msgs/msg/Header"],
        types["builtin_interfaces/msg/Time"],
    )
    names = list(tset.joint_names)
    tmpdir = Path(tempfile.mkdtemp(prefix=f".{target.name}.", suffix=".tmp", dir=target.parent))
    inner = tmpdir / target.name  # so a ROS 2 bag's storage file gets the final name
    try:
        if ros_version == 1:
            writer: Any = Writer1(inner)
        else:
            writer = Writer2(inner, version=ROSBAG2_VERSION, storage_plugin=plugins[storage])
        seq = 0
        with writer:
            conn = writer.add_connection(topic, JOINT_STATE, typestore=typestore)
            for traj, ns in zip(tset, stamps, strict=True):
                for k, stamp in enumerate(ns.tolist()):
                    head = {"stamp": time(sec=stamp // _NS, nanosec=stamp % _NS), "frame_id": ""}
                    if ros_version == 1:
                        head["seq"] = seq % 2**32  # uint32 in ROS 1
                    msg = joint_state(
                        header=header(**head),
                        name=names,
                        position=np.array(traj.q[k]),
                        velocity=np.array(traj.dq[k]),
                        effort=np.array(traj.tau[k]),
                    )
                    if ros_version == 1:
                        raw = typestore.serialize_ros1(msg, JOINT_STATE)
                    else:
                        raw = typestore.serialize_cdr(msg, JOINT_STATE)
                    writer.write(conn, stamp, raw)
                    seq += 1
        if target.exists():
            if target.is_dir():  # a folder cannot be replaced in one step: swap it out
                old = tmpdir / ".replaced"
                os.rename(target, old)
                try:
                    os.rename(inner, target)
                except BaseException:
                    os.rename(old, target)
                    raise
            else:
                os.replace(inner, target)
        else:
            os.rename(inner, target)
    except DataError:
        raise
    except OSError:
        raise
    except Exception as exc:
        raise DataError(
            f"rosbags could not write the bag: {type(exc).__name__}: {exc}", file=target
        ) from exc
    finally:
        shutil.rmtree(tmpdir, ignore_errors=True)

"""Read and write trajectories: MATLAB transition files, CSV logs and .npz archives.

Every reader returns a :class:`~robomodel.data.TrajectorySet` whose trajectories
carry ``source`` (the file read), and turns anything wrong with the file (missing,
empty, truncated, corrupt, malformed) into a :class:`~robomodel.errors.DataError`
that names the file and, where it applies, the field and the first bad row.
Writers write to a temporary file in the target folder and rename it into place,
so a failed write leaves any existing file untouched. No format uses pickle.
"""

from __future__ import annotations

import csv
import inspect
import io
import json
import math
import os
import re
import struct
import zlib
from collections.abc import Callable, Iterator, Mapping, Sequence
from contextlib import contextmanager
from pathlib import Path
from typing import IO, Any

import numpy as np
import scipy.io

from robomodel.archive import inflate_limit
from robomodel.archive import read_npz as read_npz_arrays
from robomodel.data.rosbag import BAG_SUFFIXES, read_bag
from robomodel.data.trajectory import Trajectory, TrajectorySet, checked_rate
from robomodel.errors import ConfigError, DataError
from robomodel.files import atomic_write

__all__ = [
    "read",
    "read_csv",
    "read_mat_transitions",
    "read_npz",
    "write_csv",
    "write_npz",
]

PathLike = str | os.PathLike[str]

#: Pose columns of the default CSV layout: position (m), then quaternion, w last.
POSE_COLUMNS = ("pose_x", "pose_y", "pose_z", "pose_qx", "pose_qy", "pose_qz", "pose_qw")
#: Fields that ``read_csv(columns=...)`` can map.
CSV_FIELDS = ("t", "trajectory", "q", "dq", "tau", "ddq", "pose")
_JOINT_FIELDS = ("q", "dq", "tau", "ddq")

NPZ_FORMAT = "robomodel.TrajectorySet"
NPZ_VERSION = 1
_NPZ_REQUIRED = ("t", "q", "dq", "tau")
_NPZ_OPTIONAL = ("ddq", "pose")


# -- shared helpers ----------------------------------------------------------------------


def _existing_file(path: PathLike) -> Path:
    """Return ``path`` as a Path, or raise DataError if it is missing, not a file or empty."""
    p = Path(path)
    if not p.exists():
        raise DataError("no such file", file=p)
    if not p.is_file():
        raise DataError("not a regular file", file=p)
    if p.stat().st_size == 0:
        raise DataError("empty file", file=p)
    return p


def _as_set(trajs: TrajectorySet | Trajectory) -> TrajectorySet:
    if isinstance(trajs, TrajectorySet):
        return trajs
    if isinstance(trajs, Trajectory):
        return TrajectorySet([trajs])
    raise TypeError(f"expected a TrajectorySet or a Trajectory, got {type(trajs).__name__}")


@contextmanager
def _atomic_open(path: PathLike, *, binary: bool) -> Iterator[IO[Any]]:
    """:func:`robomodel.files.atomic_write`, with an OS error (a folder at ``path``, no
    permission, disk full) as a DataError naming ``path``."""
    try:
        with atomic_write(path, binary=binary) as fh:
            yield fh
    except OSError as exc:
        raise DataError(f"cannot write: {exc.strerror or exc}", file=Path(path)) from exc


def _natural_key(name: str) -> tuple[tuple[Any, ...], str]:
    """Sort key putting ``traj2`` before ``traj10``."""
    parts = re.split(r"(\d+)", name)
    return tuple(int(p) if i % 2 else p for i, p in enumerate(parts)), name


# -- MATLAB ------------------------------------------------------------------------------

# MATLAB 5 numeric data types (miINT8 .. miUINT64) and their item sizes in bytes.
_MAT5_ITEMSIZE = {1: 1, 2: 1, 3: 2, 4: 2, 5: 4, 6: 4, 7: 4, 9: 8, 12: 8, 13: 8}
_MI_INT8, _MI_INT32, _MI_UINT32, _MI_MATRIX, _MI_COMPRESSED = 1, 5, 6, 14, 15
_MX_CLASSES = (
    "cell struct object char sparse double single int8 uint8 int16 uint16 int32 uint32 "
    "int64 uint64 function opaque"
).split()
_MX_DOUBLE, _MX_SINGLE = 6, 7


def _mat5_byte_order(data: bytes) -> str | None:
    """``"<"`` or ``">"`` if scipy would read ``data`` with its compiled MATLAB 5 reader.

    The same test as scipy's (``scipy.io.matlab._miobase._get_matfile_version`` and
    ``MatFile5Reader.guess_byte_order``), so that nothing reaches that reader
    unchecked: no zero in the first 4 bytes, a major version of 1 at byte 124 or
    125, and little-endian only if bytes 126-127 are ``IM``. Any minor version and
    any other endian mark pass scipy's test too.
    """
    if len(data) < 128 or 0 in data[:4]:
        return None  # too short, or MATLAB 4 (no header), which scipy parses in Python
    major = data[125] if data[126] == ord("I") else data[124]
    if major != 1:
        return None  # v7.3 (HDF5) or not a MAT file: scipy says what it is
    return "<" if data[126:128] == b"IM" else ">"


def _inflate_mat5(compressed: memoryview, budget: int, p: Path) -> bytes:
    """One miCOMPRESSED element, inflated to at most ``budget`` bytes (a zlib bomb stops)."""
    inflater = zlib.decompressobj()
    try:
        inner = inflater.decompress(compressed, budget + 1)
    except zlib.error as exc:
        raise DataError(f"corrupt MATLAB 5 file: {exc}", file=p) from exc
    if len(inner) > budget:
        limit = inflate_limit()
        raise DataError(
            f"the file's compressed variables inflate past the limit of {limit / 2**20:g} MiB "
            "(raise it with ROBOMODEL_MAX_INFLATE_MB if the file is trusted)",
            file=p,
        )
    if not inflater.eof:
        raise DataError("truncated MATLAB 5 file: incomplete compressed data", file=p)
    return inner


def _check_mat5(data: bytes, p: Path) -> None:
    """Check that a MATLAB 5 file holds only well-formed real float matrices.

    scipy's compiled reader crashes the interpreter (segfault) on some corrupt
    files, e.g. one flipped byte in a type code or in the complex flag. So walk the
    file in Python first and let scipy see only what this reader accepts anyway:
    top-level real double or single matrices whose data size matches their
    dimensions. Compressed variables are inflated here, within
    :func:`robomodel.archive.inflate_limit` bytes in all, before scipy inflates
    them again. Files that scipy does not read as MATLAB 5 are left for it to
    diagnose.

    Raises
    ------
    DataError
        If the file is truncated or corrupt, inflates past the limit, or a
        variable (``error.field``) is not a real float matrix.
    """
    order = _mat5_byte_order(data)
    if order is None:
        return
    buf = memoryview(data)[128:]
    budget = inflate_limit()
    off = 0
    while len(buf) - off >= 8:
        mtype, nbytes = struct.unpack_from(order + "II", buf, off)
        end = off + 8 + nbytes
        if end > len(buf):
            raise DataError("truncated MATLAB 5 file: a variable runs past the end", file=p)
        if mtype == _MI_COMPRESSED:
            inner = _inflate_mat5(buf[off + 8 : end], budget, p)
            budget -= len(inner)
            _check_mat5_matrix(memoryview(inner), order, p)
        else:
            _check_mat5_matrix(buf[off:end], order, p)
        off = end


def _mat5_elements(buf: memoryview, order: str, p: Path) -> list[tuple[int, memoryview]]:
    """(type, data) of each tagged element in ``buf``."""
    elements = []
    off = 0
    while len(buf) - off >= 8:
        word, nbytes = struct.unpack_from(order + "II", buf, off)
        if word >> 16:  # small element: 2-byte length, 2-byte type, data in 4 bytes
            mtype, start, size, step = word & 0xFFFF, off + 4, word >> 16, 8
            if size > 4:
                raise DataError("corrupt MATLAB 5 file: bad small element", file=p)
        else:
            mtype, start, size, step = word, off + 8, nbytes, 8 + -(-nbytes // 8) * 8
        if start + size > len(buf):
            raise DataError("truncated MATLAB 5 file: an element runs past the end", file=p)
        elements.append((mtype, buf[start : start + size]))
        off += step
    return elements


def _check_mat5_matrix(buf: memoryview, order: str, p: Path) -> None:
    """Check one top-level miMATRIX element (tag included) in ``buf``."""
    (mtype, nbytes) = struct.unpack_from(order + "II", buf) if len(buf) >= 8 else (0, 0)
    if mtype != _MI_MATRIX or 8 + nbytes > len(buf):
        raise DataError(f"corrupt MATLAB 5 file: element of type {mtype}, not a matrix", file=p)
    parts = _mat5_elements(buf[8 : 8 + nbytes], order, p)
    kinds = [kind for kind, _ in parts[:3]]
    if kinds != [_MI_UINT32, _MI_INT32, _MI_INT8] or len(parts[0][1]) != 8:
        raise DataError("corrupt MATLAB 5 file: bad matrix header", file=p)
    flags = struct.unpack_from(order + "I", parts[0][1])[0]
    mx_class, is_complex = flags & 0xFF, bool(flags & 0x800)
    dims_raw = parts[1][1]
    if len(dims_raw) % 4 or len(dims_raw) < 8:
        raise DataError("corrupt MATLAB 5 file: bad matrix dimensions", file=p)
    dims = struct.unpack(f"{order}{len(dims_raw) // 4}i", dims_raw)
    name = bytes(parts[2][1]).decode("latin-1")
    if mx_class not in (_MX_DOUBLE, _MX_SINGLE):
        what = _MX_CLASSES[mx_class - 1] if 1 <= mx_class <= len(_MX_CLASSES) else "unknown"
        raise DataError(
            f"expected a 2-D float matrix, got a MATLAB {what} array", file=p, field=name
        )
    if is_complex:
        raise DataError("expected a real matrix, got a complex one", file=p, field=name)
    if min(dims) < 0 or len(parts) != 4:
        raise DataError("corrupt MATLAB 5 file: bad matrix layout", file=p, field=name)
    if parts[3][0] not in _MAT5_ITEMSIZE:
        raise DataError(
            f"corrupt MATLAB 5 file: unknown data type code {parts[3][0]}", file=p, field=name
        )
    expected = math.prod(dims) * _MAT5_ITEMSIZE[parts[3][0]]
    if len(parts[3][1]) != expected:
        raise DataError(
            f"corrupt MATLAB 5 file: {len(parts[3][1])} data bytes for dimensions {dims}",
            file=p,
            field=name,
        )


def read_mat_transitions(
    path: PathLike,
    *,
    rate_hz: float,
    joint_names: Sequence[str] = (),
    robot: str | None = None,
) -> TrajectorySet:
    """Read a MATLAB 5 file whose every variable is one trajectory of transitions.

    Parameters
    ----------
    path : str or path-like
        A MATLAB 5 (``-v7`` or older) .mat file. Each variable that is not a dunder
        entry is a (T, 5n) float matrix in the layout of
        :meth:`Trajectory.from_transitions`: ``[q_k, dq_k, tau_k, q_{k+1}, dq_{k+1}]``.
    rate_hz : float
        Sampling rate in Hz (the files carry no time stamps).
    joint_names : sequence of str
        Names of the n joints, in column order; ``joint_0``, ... when empty.
    robot : str, optional
        Robot label stored on each trajectory; a ``robot`` column must agree with it.

    Returns
    -------
    TrajectorySet
        One trajectory of T + 1 samples per variable, named after it, in natural
        order of the names (``traj2`` before ``traj10``).

    Raises
    ------
    DataError
        If the file is missing, empty, truncated or not a MATLAB 5 file; if it holds
        no trajectory variable; or if a variable (``error.field``) is not a 2-D float
        matrix with a width divisible by 5, holds a non-finite value, or breaks the
        chaining of consecutive rows (``error.row`` is the first bad row).
    """
    p = _existing_file(path)
    rate = checked_rate(rate_hz, p)
    data = p.read_bytes()
    _check_mat5(data, p)
    try:
        contents = scipy.io.loadmat(io.BytesIO(data), squeeze_me=False, mat_dtype=False)
    except NotImplementedError as exc:  # scipy's answer to v7.3 (HDF5) files
        raise DataError(
            "MATLAB v7.3 (HDF5) files are not supported; save with -v7", file=p
        ) from exc
    except Exception as exc:
        # On a truncated or corrupt file scipy raises a zoo of types (MatReadError,
        # ValueError, OSError, IndexError, zlib.error, ...): any of them means the
        # file cannot be read.
        raise DataError(
            f"cannot read as a MATLAB 5 file (truncated or corrupt?): {type(exc).__name__}: {exc}",
            file=p,
        ) from exc

    names = sorted(
        (key for key in contents if not (key.startswith("__") and key.endswith("__"))),
        key=_natural_key,
    )
    if not names:
        raise DataError("no trajectory variables in the file", file=p)

    trajectories = []
    for var in names:
        value = contents[var]
        if not isinstance(value, np.ndarray) or value.ndim != 2 or value.dtype.kind != "f":
            what = (
                f"array of dtype {value.dtype} and shape {value.shape}"
                if isinstance(value, np.ndarray)
                else type(value).__name__
            )
            raise DataError(f"expected a 2-D float matrix, got an {what}", file=p, field=var)
        if value.shape[0] == 0 or value.shape[1] == 0 or value.shape[1] % 5:
            raise DataError(
                f"expected a (T, 5n) transition matrix, got shape {value.shape}",
                file=p,
                field=var,
            )
        try:
            traj = Trajectory.from_transitions(
                value,
                rate_hz=rate,
                joint_names=joint_names,
                robot=robot,
                name=var,
                source=str(p),
            )
        except DataError as exc:
            if exc.field not in ("rows", "next_state"):
                raise  # an argument error (rate_hz, joint_names), already names the file
            reason = exc.reason if exc.field == "rows" else f"broken chaining: {exc.reason}"
            raise DataError(reason, file=p, field=var, row=exc.row) from exc
        trajectories.append(traj)
    return TrajectorySet(trajectories, name=p.stem, provenance=f"read from {p}")


# -- CSV ---------------------------------------------------------------------------------


def _read_csv_records(p: Path) -> tuple[list[str], list[list[str]]]:
    """Header (stripped names) and data records of a CSV file."""
    records: list[list[str]] = []
    try:
        # utf-8-sig: spreadsheet exports often start with a byte-order mark.
        with p.open(newline="", encoding="utf-8-sig") as fh:
            for record in csv.reader(fh):
                records.append(record)
    except UnicodeDecodeError as exc:
        raise DataError(f"not UTF-8 text: {exc}", file=p) from exc
    except csv.Error as exc:
        raise DataError(f"malformed CSV: {exc}", file=p, row=max(len(records) - 1, 0)) from exc
    while records and not any(cell.strip() for cell in records[-1]):
        records.pop()  # trailing blank lines are not rows
    if not records:
        raise DataError("empty file (no header)", file=p)
    header = [name.strip() for name in records[0]]
    seen: set[str] = set()
    for name in header:
        if name and name in seen:
            raise DataError("duplicate column name in the header", file=p, field=name)
        seen.add(name)
    data = records[1:]
    if not data:
        raise DataError("no data rows after the header", file=p)
    for i, record in enumerate(data):
        if len(record) != len(header):
            raise DataError(
                f"row has {len(record)} fields but the header has {len(header)} "
                "(truncated or malformed file?)",
                file=p,
                row=i,
            )
    return header, data


def _parse_column(data: list[list[str]], j: int, name: str, p: Path) -> np.ndarray:
    """Column ``j`` as float64; DataError naming the first non-numeric or non-finite cell."""
    cells = [record[j] for record in data]
    try:
        # float() parses the shortest repr exactly, so written values come back bitwise.
        values = np.array([float(cell) for cell in cells], dtype=np.float64)
    except ValueError:
        for i, cell in enumerate(cells):
            try:
                float(cell)
            except ValueError:
                raise DataError(f"not a number: {cell!r}", file=p, field=name, row=i) from None
        raise  # unreachable: some cell failed above
    finite = np.isfinite(values)
    if not finite.all():
        row = int(np.flatnonzero(~finite)[0])
        raise DataError(f"non-finite value {cells[row]!r}", file=p, field=name, row=row)
    return values


def _csv_layout(
    header: list[str],
    columns: Mapping[str, str | Sequence[str]] | None,
    joint_names: tuple[str, ...],
    p: Path,
) -> tuple[dict[str, Any], tuple[str, ...]]:
    """Which header column(s) hold each field, and the joint names to use."""
    if columns is not None and not isinstance(columns, Mapping):
        raise DataError(
            f"expected a mapping of field to header names, got {type(columns).__name__}",
            file=p,
            field="columns",
        )
    mapping = dict(columns or {})
    for key in mapping:
        if key not in CSV_FIELDS:
            raise DataError(
                f"unknown field {key!r} in columns; expected some of {list(CSV_FIELDS)}",
                file=p,
                field=key,
            )
    present = set(header)

    def require(name: str) -> str:
        if name not in present:
            raise DataError("column missing from the header", file=p, field=name)
        return name

    inferred = tuple(name[2:] for name in header if name.startswith("q_") and len(name) > 2)
    defaults = joint_names or inferred  # names that build q_<joint>, dq_<joint>, ...
    layout: dict[str, Any] = {}

    for key in ("t", "trajectory"):
        if key in mapping:
            name = mapping[key]
            if not isinstance(name, str):
                raise DataError(f"expected one header name, got {name!r}", file=p, field=key)
            layout[key] = require(name)
        else:
            layout[key] = key if key in present else None

    for key in (*_JOINT_FIELDS, "pose"):
        if key in mapping:
            names = mapping[key]
            if (
                not isinstance(names, Sequence)
                or isinstance(names, str)
                or not all(isinstance(n, str) for n in names)
            ):
                raise DataError(
                    f"expected a list of header names, got {names!r}", file=p, field=key
                )
            layout[key] = [require(name) for name in names]
            continue
        optional = key in ("ddq", "pose")
        if key == "pose":
            wanted = list(POSE_COLUMNS)
        else:
            wanted = [f"{key}_{joint}" for joint in defaults]
        if not wanted and not optional:
            raise DataError(
                "no q_<joint> columns in the header; name the columns with columns=",
                file=p,
                field=key,
            )
        if optional and not any(name in present for name in wanted):
            layout[key] = None
        else:
            # q, dq, tau must all be there; ddq and pose all or none.
            layout[key] = [require(name) for name in wanted]

    n = len(layout["q"])
    for key in _JOINT_FIELDS[1:]:
        if layout[key] is not None and len(layout[key]) != n:
            raise DataError(f"maps {len(layout[key])} columns but q maps {n}", file=p, field=key)
    if layout["pose"] is not None and len(layout["pose"]) != 7:
        raise DataError(f"maps {len(layout['pose'])} columns, needs 7", file=p, field="pose")

    if joint_names:
        names_out = joint_names
    elif "q" not in mapping:
        names_out = inferred
    else:
        names_out = ()  # a foreign log: Trajectory's joint_0, joint_1, ...
    return layout, names_out


def rate_of(t: np.ndarray) -> float | None:
    """The sampling rate (Hz) of the time stamps ``t`` where they are uniform (every
    interval within 1 % of the median), else None: a log with a time column says its rate.

    The rate is rounded to 6 decimals, so that stamps written as decimal text (0.01, 0.02,
    ...) give 100.0 Hz, not 99.99999999999.
    """
    t = np.asarray(t, dtype=np.float64)
    if t.ndim != 1 or len(t) < 2:
        return None
    dt = np.diff(t)
    median = float(np.median(dt))
    if not median > 0 or np.max(np.abs(dt - median)) > 0.01 * median:
        return None
    return float(np.round(1.0 / median, 6))


def read_csv(
    path: PathLike,
    *,
    columns: Mapping[str, str | Sequence[str]] | None = None,
    rate_hz: float | None = None,
    joint_names: Sequence[str] = (),
    robot: str | None = None,
) -> TrajectorySet:
    """Read trajectories from a CSV file with a header row.

    Default layout (the one :func:`write_csv` writes), by header name: optional
    ``trajectory`` (integer id; rows with the same id form one trajectory, ids
    ordered by first appearance), ``t`` (s), ``q_<joint>``, ``dq_<joint>``,
    ``tau_<joint>`` for each joint, optional ``ddq_<joint>``, optional
    ``pose_x, pose_y, pose_z, pose_qx, pose_qy, pose_qz, pose_qw``, optional ``robot``
    (the robot's label, one per trajectory). Other columns are ignored.

    Parameters
    ----------
    path : str or path-like
        The CSV file (UTF-8, comma separated).
    columns : mapping, optional
        Header names for a foreign log, overriding the default layout per field:
        ``"t"`` and ``"trajectory"`` map to one name; ``"q"``, ``"dq"``, ``"tau"``,
        ``"ddq"`` to one name per joint, in joint order; ``"pose"`` to 7 names.
    rate_hz : float, optional
        Sampling rate in Hz. Required when there is no time column, in which case
        ``t = arange(T) / rate_hz`` per trajectory.
    joint_names : sequence of str
        Joint names. When empty they are read from the ``q_<joint>`` columns in
        order, or, if ``q`` is mapped by ``columns``, default to ``joint_0``, ....
    robot : str, optional
        Robot label stored on each trajectory.

    Returns
    -------
    TrajectorySet
        Named after the file stem; a trajectory is named ``<stem>`` or, with a
        trajectory column, ``<stem>[<id>]`` with ``meta["trajectory_id"] = id``.

    Raises
    ------
    DataError
        If the file is missing or empty, has a header but no data, a row with the
        wrong number of fields (``error.row``, data rows counted from 0), a
        non-numeric or non-finite cell (``error.field`` is the column), a required
        or mapped column missing from the header (``error.field`` is its name), no
        time column and no ``rate_hz``, or if a trajectory fails validation (rows
        are reported as data rows of the file).
    """
    p = _existing_file(path)
    if rate_hz is not None:
        rate_hz = checked_rate(rate_hz, p)
    if isinstance(joint_names, str):  # tuple("abc") would silently give 3 joints
        raise DataError("expected a sequence of names, got a str", file=p, field="joint_names")
    header, data = _read_csv_records(p)
    layout, names = _csv_layout(header, columns, tuple(joint_names), p)
    index = {name: j for j, name in enumerate(header)}

    def block(key: str) -> np.ndarray | None:
        cols = layout[key]
        if cols is None:
            return None
        return np.column_stack([_parse_column(data, index[c], c, p) for c in cols])

    arrays = {key: block(key) for key in (*_JOINT_FIELDS, "pose")}
    tname = layout["t"]
    t_all = None if tname is None else _parse_column(data, index[tname], tname, p)
    if t_all is None and rate_hz is None:
        raise DataError(
            "no time column 't' (map one with columns={'t': ...}) and no rate_hz given",
            file=p,
            field="t",
        )

    tcol = layout["trajectory"]
    ids = None if tcol is None else _parse_column(data, index[tcol], tcol, p)
    labels = None if "robot" not in index else [r[index["robot"]].strip() for r in data]
    return _split_log(
        p,
        _groups(ids, len(data), p, tcol),
        t_all,
        rate_hz,
        arrays,
        names,
        lambda rows: robot if labels is None else _robot_label(labels, rows, robot, p),
        t_field=tname,
    )


def _groups(
    ids: np.ndarray | None, n: int, p: Path, field: str | None
) -> list[tuple[int | None, np.ndarray]]:
    """The rows of each trajectory of a log, by its trajectory ids (in order of first
    appearance; None: one trajectory of all ``n`` rows)."""
    if ids is None:
        return [(None, np.arange(n))]
    fractional = ids != np.round(ids)
    if fractional.any():
        row = int(np.flatnonzero(fractional)[0])
        raise DataError("trajectory id is not an integer", file=p, field=field, row=row)
    _, first = np.unique(ids, return_index=True)
    return [(int(ids[i]), np.flatnonzero(ids == ids[i])) for i in np.sort(first)]


def _split_log(
    p: Path,
    groups: list[tuple[int | None, np.ndarray]],
    t_all: np.ndarray | None,
    rate_hz: float | None,
    arrays: dict[str, np.ndarray | None],
    names: tuple[str, ...],
    robot_of: Callable[[np.ndarray], str | None],
    t_field: str | None = None,
) -> TrajectorySet:
    """The trajectories of a flat log (a CSV, a plain NumPy archive): one per group of rows,
    timed by ``t_all`` or ``rate_hz``; an invalid one is a DataError naming the file's row
    (and ``t_field``, the log's name for the time column)."""
    trajectories = []
    for traj_id, rows in groups:
        if t_all is not None:
            t = t_all[rows]
        else:
            assert rate_hz is not None
            t = np.arange(rows.size, dtype=np.float64) / rate_hz
        try:
            traj = Trajectory(
                t=t,
                **{key: None if a is None else a[rows] for key, a in arrays.items()},
                joint_names=names,
                rate_hz=rate_hz if rate_hz is not None else rate_of(t),
                robot=robot_of(rows),
                name=p.stem if traj_id is None else f"{p.stem}[{traj_id}]",
                source=str(p),
                meta={} if traj_id is None else {"trajectory_id": traj_id},
            )
        except DataError as exc:
            where = "" if traj_id is None else f"trajectory {traj_id}: "
            row = None if exc.row is None else int(rows[exc.row])  # back to the file's rows
            field = t_field if exc.field == "t" and t_field else exc.field
            raise DataError(where + exc.reason, file=p, field=field, row=row) from exc
        trajectories.append(traj)
    return TrajectorySet(trajectories, name=p.stem, provenance=f"read from {p}")


def _robot_label(labels: list[str], rows: np.ndarray, given: str | None, p: Path) -> str:
    """The one robot a trajectory's ``robot`` column names (``given``, if any, must agree)."""
    label = labels[rows[0]]
    for row in rows:
        if labels[row] != label or not labels[row]:
            what = "is empty" if not labels[row] else f"is {labels[row]!r}, above it {label!r}"
            raise DataError(
                f"the robot column {what}: one robot per trajectory",
                file=p,
                field="robot",
                row=int(row),
            )
    if given is not None and given != label:
        raise ConfigError(f"{p}: the log names its robot {label!r}, not {given!r}")
    return label


def write_csv(trajs: TrajectorySet | Trajectory, path: PathLike) -> None:
    """Write trajectories to CSV in the default layout of :func:`read_csv`.

    Values are written as the shortest repr of each float64, so reading the file
    back gives bitwise-equal arrays. The robot label, where the trajectories have one,
    is a ``robot`` column, so that the physics models find the robot again. Names,
    rate and meta are not stored (CSV has no place for them; use :func:`write_npz`).

    Parameters
    ----------
    trajs : TrajectorySet or Trajectory
        What to write; a ``trajectory`` column (ids 0, 1, ...) is added when there
        is more than one trajectory.
    path : str or path-like
        Target file, replaced atomically.

    Raises
    ------
    DataError
        If some trajectories have ``ddq`` (or ``pose``, or a robot label) and others do
        not.
    """
    tset = _as_set(trajs)
    multi = len(tset) > 1
    labelled = [traj.robot is not None for traj in tset]
    if any(labelled) and not all(labelled):
        raise DataError(
            f"trajectory {labelled.index(False)} names no robot but others do; CSV needs all "
            "or none",
            file=path,
            field="robot",
        )
    extras = []
    for key in ("ddq", "pose"):
        has = [getattr(traj, key) is not None for traj in tset]
        if any(has) and not all(has):
            raise DataError(
                f"trajectory {has.index(False)} has no {key} but others do; CSV needs all or none",
                file=path,
                field=key,
            )
        if all(has):
            extras.append(key)

    joints = tset.joint_names
    header = ["trajectory"] if multi else []
    header += ["robot"] if all(labelled) else []
    header += ["t"] + [f"{key}_{j}" for key in ("q", "dq", "tau") for j in joints]
    if "ddq" in extras:
        header += [f"ddq_{j}" for j in joints]
    if "pose" in extras:
        header += list(POSE_COLUMNS)

    with _atomic_open(path, binary=False) as fh:
        writer = csv.writer(fh, lineterminator="\n")
        writer.writerow(header)
        for i, traj in enumerate(tset):
            parts = [traj.t[:, None], traj.q, traj.dq, traj.tau]
            parts += [getattr(traj, key) for key in extras]
            prefix = [str(i)] if multi else []
            prefix += [traj.robot] if all(labelled) else []
            writer.writerows(
                prefix + [repr(value) for value in row] for row in np.hstack(parts).tolist()
            )


# -- npz ---------------------------------------------------------------------------------


def _json_exact(value: Any, field: str, file: PathLike | None) -> Any:
    """``value`` if it survives a JSON round trip unchanged, else DataError."""
    try:
        back = json.loads(json.dumps(value, allow_nan=False))
    except (TypeError, ValueError) as exc:
        raise DataError(f"not JSON-serialisable: {exc}", file=file, field=field) from exc
    if back != value:
        raise DataError(
            "does not survive a JSON round trip unchanged (use str keys, lists, not tuples)",
            file=file,
            field=field,
        )
    return value


def write_npz(trajs: TrajectorySet | Trajectory, path: PathLike) -> None:
    """Write trajectories and all their metadata to one .npz archive.

    Arrays are stored as ``traj{i}/t``, ``traj{i}/q``, ``traj{i}/dq``,
    ``traj{i}/tau`` and, when present, ``traj{i}/ddq``, ``traj{i}/pose``; a
    ``__header__`` string array holds JSON: format and version, the set's name and
    provenance, and per trajectory its name, robot, rate_hz, joint_names, meta and
    the arrays stored. :func:`read_npz` gives back an equal set, bit for bit.

    Parameters
    ----------
    trajs : TrajectorySet or Trajectory
        What to write.
    path : str or path-like
        Target file, written exactly there (no suffix is added), atomically.

    Raises
    ------
    DataError
        If a trajectory's meta does not survive a JSON round trip unchanged
        (``error.field`` is ``traj{i}/meta``).
    """
    tset = _as_set(trajs)
    arrays: dict[str, np.ndarray] = {}
    entries = []
    for i, traj in enumerate(tset):
        stored = [key for key in (*_NPZ_REQUIRED, *_NPZ_OPTIONAL) if getattr(traj, key) is not None]
        for key in stored:
            arrays[f"traj{i}/{key}"] = getattr(traj, key)
        meta = _json_exact(dict(traj.meta), f"traj{i}/meta", traj.source)
        entries.append(
            {
                "name": traj.name,
                "robot": traj.robot,
                "rate_hz": traj.rate_hz,
                "joint_names": list(traj.joint_names),
                "meta": meta,
                "arrays": stored,
            }
        )
    header = {
        "format": NPZ_FORMAT,
        "version": NPZ_VERSION,
        "name": tset.name,
        "provenance": tset.provenance,
        "trajectories": entries,
    }
    arrays["__header__"] = np.array(json.dumps(header, allow_nan=False))
    with _atomic_open(path, binary=True) as fh:
        np.savez(fh, allow_pickle=False, **arrays)


def _npz_get(archive: Mapping[str, np.ndarray], key: str, p: Path) -> np.ndarray:
    try:
        return archive[key]
    except KeyError as exc:
        raise DataError("array missing from the archive", file=p, field=key) from exc


def _npz_header(archive: Any, p: Path) -> dict[str, Any]:
    """The decoded and checked JSON header of an archive written by write_npz."""
    field = "__header__"
    raw = _npz_get(archive, field, p)
    if raw.ndim != 0 or raw.dtype.kind != "U":
        raise DataError(
            f"expected a JSON string, got an array of dtype {raw.dtype} and shape {raw.shape}",
            file=p,
            field=field,
        )
    try:
        header = json.loads(str(raw[()]))
    except ValueError as exc:
        raise DataError(f"not valid JSON: {exc}", file=p, field=field) from exc
    except RecursionError as exc:  # lists nested thousands deep
        raise DataError("not valid JSON: nested too deeply", file=p, field=field) from exc

    def bad(what: str) -> DataError:
        return DataError(f"garbled header: {what}", file=p, field=field)

    if not isinstance(header, dict):
        raise bad("not a JSON object")
    if header.get("format") != NPZ_FORMAT:
        raise bad(f"format is {header.get('format')!r}, expected {NPZ_FORMAT!r}")
    if header.get("version") != NPZ_VERSION:
        raise bad(f"unsupported version {header.get('version')!r}, expected {NPZ_VERSION}")
    if not isinstance(header.get("name"), str | None):
        raise bad("name is not a string")
    if not isinstance(header.get("provenance", ""), str):
        raise bad("provenance is not a string")
    entries = header.get("trajectories")
    if not isinstance(entries, list) or not entries:
        raise bad("no trajectory list")
    for i, entry in enumerate(entries):
        if not isinstance(entry, dict):
            raise bad(f"trajectory entry {i} is not an object")
        for key in ("name", "robot"):
            if not isinstance(entry.get(key), str | None):
                raise bad(f"trajectory entry {i}: {key!r} is not a string or null")
        rate = entry.get("rate_hz")
        if not (rate is None or (isinstance(rate, int | float) and not isinstance(rate, bool))):
            raise bad(f"trajectory entry {i}: 'rate_hz' is not a number or null")
        names = entry.get("joint_names")
        if not (isinstance(names, list) and all(isinstance(s, str) for s in names)):
            raise bad(f"trajectory entry {i}: 'joint_names' is not a list of strings")
        if not isinstance(entry.get("meta"), dict):
            raise bad(f"trajectory entry {i}: 'meta' is not an object")
        stored = entry.get("arrays")
        if not (
            isinstance(stored, list)
            and all(isinstance(name, str) for name in stored)
            and set(_NPZ_REQUIRED) <= set(stored) <= {*_NPZ_REQUIRED, *_NPZ_OPTIONAL}
        ):
            raise bad(f"trajectory entry {i}: 'arrays' is not a valid list of array names")
    return header


def read_npz(
    path: PathLike,
    *,
    rate_hz: float | None = None,
    joint_names: Sequence[str] = (),
    robot: str | None = None,
) -> TrajectorySet:
    """Read an archive written by :func:`write_npz`, or a plain NumPy log.

    A plain log is what ``np.savez(path, t=t, q=q, dq=dq, tau=tau)`` writes: arrays
    ``q``, ``dq``, ``tau`` (T, n) (or (T,) for one joint), ``t`` (T,) in s, or no ``t``
    and a ``rate_hz``; optional ``ddq`` (T, n), ``pose`` (T, 7: xyz, quaternion w
    last), ``trajectory`` (T,) integer ids (rows with the same id form one
    trajectory, ids ordered by first appearance) and ``joint_names`` (n,) strings.
    Any other array is refused, so that a misspelt ``tau`` is never ignored.

    Parameters
    ----------
    path : str or path-like
        The .npz file. It is read by :func:`robomodel.archive.read_npz`: no
        pickle (loading cannot run code), and at most ``ROBOMODEL_MAX_INFLATE_MB``
        (512 MiB by default) inflated.
    rate_hz, joint_names, robot
        For a plain log only (an archive of :func:`write_npz` stores them): the
        sampling rate when there is no ``t``, the joints' names when there is no
        ``joint_names`` array (default ``joint_0``, ...), and the robot label.

    Returns
    -------
    TrajectorySet
        Equal to the set written (arrays bitwise, all metadata); ``source`` of each
        trajectory is ``path``.

    Raises
    ------
    DataError
        If the file is missing, empty, truncated, not a zip archive or would
        inflate past the limit; if the
        ``__header__`` is missing or garbled; if an array it lists is missing or
        unreadable (``error.field`` is the array name); or if a trajectory fails
        validation (``error.field`` is ``traj{i}/<field>``).
    """
    p = _existing_file(path)
    with p.open("rb") as fh:
        magic = fh.read(6)
    if magic == b"\x93NUMPY":
        raise DataError("holds a single .npy array, not a .npz archive", file=p)
    if not magic.startswith(b"PK"):
        raise DataError("not a .npz archive (no zip signature)", file=p)
    archive = read_npz_arrays(p)  # bounded: no pickle, no zip bomb, no forged shapes
    # robomodel's archives name their arrays traj<i>/<field>: one without its header is
    # damaged, not a plain log.
    if "__header__" not in archive and not any("/" in key for key in archive):
        return _read_plain_npz(archive, p, rate_hz, joint_names, robot)
    given = [k for k, v in (("rate_hz", rate_hz), ("robot", robot)) if v is not None]
    if given or joint_names:
        option = (given or ["joint_names"])[0]
        raise ConfigError(
            f"{p}: an archive written by robomodel stores its own time, joints and robot: "
            f"{option} applies to a plain NumPy log only"
        )
    header = _npz_header(archive, p)
    trajectories = [
        _npz_trajectory(archive, i, entry, p) for i, entry in enumerate(header["trajectories"])
    ]
    try:
        return TrajectorySet(
            trajectories, name=header.get("name"), provenance=header.get("provenance", "")
        )
    except DataError as exc:
        raise DataError(exc.reason, file=p, field=exc.field, row=exc.row) from exc


_PLAIN_ARRAYS = ("t", "q", "dq", "tau", "ddq", "pose", "trajectory", "joint_names")


def _plain_array(
    archive: Mapping[str, np.ndarray], key: str, p: Path, rows: int | None
) -> np.ndarray:
    """Array ``key`` of a plain log as float64 (T, ...) with a named error for anything else."""
    a = archive[key]
    if a.dtype.kind not in "fiu" or a.dtype == np.bool_:
        raise DataError(f"expected numbers, got an array of dtype {a.dtype}", file=p, field=key)
    if key in _JOINT_FIELDS and a.ndim == 1:  # one joint
        a = a[:, None]
    ndim = 1 if key in ("t", "trajectory") else 2
    if a.ndim != ndim or (rows is not None and a.shape[0] != rows):
        expected = "(T,)" if ndim == 1 else "(T, n)"
        raise DataError(
            f"shape {a.shape}, expected {expected}"
            + ("" if rows is None else f" with T = {rows} (the rows of q)"),
            file=p,
            field=key,
        )
    return a.astype(np.float64)


def _read_plain_npz(
    archive: Mapping[str, np.ndarray],
    p: Path,
    rate_hz: float | None,
    joint_names: Sequence[str],
    robot: str | None,
) -> TrajectorySet:
    """A plain NumPy log (see :func:`read_npz`) as trajectories, grouped as read_csv does."""
    unknown = sorted(set(archive) - set(_PLAIN_ARRAYS))
    if unknown:
        raise DataError(
            f"array {unknown[0]!r} is not part of a log; a plain .npz holds "
            f"{', '.join(_PLAIN_ARRAYS)}",
            file=p,
            field=unknown[0],
        )
    for key in ("q", "dq", "tau"):
        if key not in archive:
            raise DataError(
                f"no array {key!r}: a log needs q, dq and tau (and t, or a rate)",
                file=p,
                field=key,
            )
    q = _plain_array(archive, "q", p, None)
    arrays = {"q": q}
    for key in ("dq", "tau", "ddq", "pose"):
        if key in archive:
            arrays[key] = _plain_array(archive, key, p, q.shape[0])
    if "t" in archive:
        if rate_hz is not None:
            raise ConfigError(f"{p}: the log has its own time 't': rate_hz does not apply")
        t_all = _plain_array(archive, "t", p, q.shape[0])
    elif rate_hz is None:
        raise DataError("no time array 't': give the log's rate_hz", file=p, field="t")
    else:
        t_all, rate_hz = None, checked_rate(rate_hz, p)
    names = tuple(joint_names)
    if "joint_names" in archive:
        stored = archive["joint_names"]
        if stored.dtype.kind != "U" or stored.ndim != 1:
            raise DataError(
                f"expected a 1-D array of strings, got dtype {stored.dtype}",
                file=p,
                field="joint_names",
            )
        if names and names != tuple(stored.tolist()):
            raise ConfigError(f"{p}: joint_names given, and the log names its own joints")
        names = tuple(str(n) for n in stored.tolist())
    names = names or tuple(f"joint_{j}" for j in range(q.shape[1]))
    ids = _plain_array(archive, "trajectory", p, q.shape[0]) if "trajectory" in archive else None
    groups = _groups(ids, q.shape[0], p, "trajectory")
    return _split_log(p, groups, t_all, rate_hz, arrays, names, lambda rows: robot)


def _npz_trajectory(archive: Any, i: int, entry: dict[str, Any], p: Path) -> Trajectory:
    """Trajectory ``i`` of an archive, from its header entry and arrays."""
    arrays = {key: _npz_get(archive, f"traj{i}/{key}", p) for key in entry["arrays"]}
    try:
        return Trajectory(
            **arrays,
            joint_names=tuple(entry["joint_names"]),
            rate_hz=entry.get("rate_hz"),
            robot=entry.get("robot"),
            name=entry.get("name"),
            source=str(p),
            meta=entry["meta"],
        )
    except DataError as exc:
        field = None if exc.field is None else f"traj{i}/{exc.field}"
        raise DataError(exc.reason, file=p, field=field, row=exc.row) from exc


# -- dispatch ----------------------------------------------------------------------------

_READERS: dict[str, Any] = {
    ".mat": read_mat_transitions,
    ".csv": read_csv,
    ".npz": read_npz,
    **dict.fromkeys(BAG_SUFFIXES, read_bag),
}


def read(path: PathLike, **kwargs: Any) -> TrajectorySet:
    """Read trajectories, choosing the reader by file suffix.

    Parameters
    ----------
    path : str or path-like
        A ``.mat`` (:func:`read_mat_transitions`), ``.csv`` (:func:`read_csv`) or
        ``.npz`` (:func:`read_npz`) file; a ROS bag (:func:`~robomodel.data.read_bag`):
        a ``.bag``, ``.mcap`` or ``.db3`` file, or a ROS 2 bag folder (one holding a
        ``metadata.yaml``) or its ``metadata.yaml``. The suffix is matched
        case-insensitively.
    **kwargs
        Passed to the reader (e.g. ``rate_hz`` for .mat).

    Returns
    -------
    TrajectorySet

    Raises
    ------
    DataError
        If the suffix is unknown, or as the reader raises.
    ConfigError
        If ``kwargs`` holds an option (not None) that the reader does not take,
        e.g. ``rate_hz`` for a .npz, which stores its own time.
    """
    p = Path(path)
    if (p.is_dir() and (p / "metadata.yaml").is_file()) or (
        p.name == "metadata.yaml" and p.is_file()
    ):
        return read_bag(p, **kwargs)
    reader = _READERS.get(p.suffix.lower())
    if reader is None:
        raise DataError(
            f"unknown file type {p.suffix!r}; expected one of {sorted(_READERS)} "
            "or a ROS 2 bag folder",
            file=p,
        )
    if reader is read_mat_transitions and kwargs.get("rate_hz") is None:
        raise DataError("a .mat transition file stores no time: give its rate_hz", file=p)
    takes = inspect.signature(reader).parameters
    # An option left at None is one not given; any other this reader lacks is an error.
    kwargs = {key: value for key, value in kwargs.items() if key in takes or value is not None}
    unknown = sorted(set(kwargs) - set(takes))
    if unknown:
        raise ConfigError(
            f"option(s) {unknown} do not apply to {p.suffix} files (file {str(p)!r}); "
            f"{reader.__name__} takes {[k for k in takes if k != 'path']}"
        )
    return reader(p, **kwargs)


# -- writers by suffix -------------------------------------------------------------------


def write_mat_transitions(trajs: TrajectorySet | Trajectory, path: PathLike) -> None:
    """Write each trajectory as a (T - 1, 35) matrix of transitions, the bundled layout.

    Columns q_t, dq_t, tau_t, q_{t+1}, dq_{t+1} (for 7 joints; 5n in general);
    the variables are named ``traj1``, ``traj2``, ... Time, joint names and the
    rest are not stored: :func:`read_mat_transitions` needs the rate back.
    """
    trajs = _as_set(trajs)
    matrices = {f"traj{i + 1}": traj.to_transitions() for i, traj in enumerate(trajs)}
    with _atomic_open(path, binary=True) as fh:
        scipy.io.savemat(fh, matrices, format="5", do_compression=False)


_WRITERS: dict[str, Any] = {
    ".npz": write_npz,
    ".csv": write_csv,
    ".mat": write_mat_transitions,
}


def write(trajs: TrajectorySet | Trajectory, path: PathLike) -> None:
    """Write trajectories in the format of ``path``'s suffix: .npz, .csv or .mat.

    ``.npz`` keeps every field and the metadata; ``.csv`` the time series; ``.mat``
    only the transitions (see :func:`write_mat_transitions`).
    """
    p = Path(path)
    writer = _WRITERS.get(p.suffix.lower())
    if writer is None:
        raise DataError(f"cannot write {p.suffix!r} files; use one of {sorted(_WRITERS)}", file=p)
    if not p.parent.exists():
        try:
            p.parent.mkdir(parents=True)
        except OSError as exc:  # a file where a folder should be, no permission
            raise DataError(f"cannot make its folder: {exc.strerror or exc}", file=p) from exc
    writer(trajs, p)

"""The engine's store: one file per finished cell, each saying which cell it is.

A results folder is shared, copied and edited by hand, so a cell file is
evidence to check, not a result to trust. Each file under ``cells/`` states
its format, its cell's key, label and study, its status, seconds and error,
its records, the named arrays its figures need (``arrays``, only where it has any:
:class:`CellResult`), and ``sha256``: the SHA-256 of all the other fields written as
canonical JSON (:func:`canonical_json`; records in their stored form, a
diverged value as ``null`` with ``"diverged": true``). :meth:`ResultStore.read`
uses a file only if it is a regular file (not a symbolic link, folder or
pipe) of at most :data:`MAX_CELL_BYTES`, UTF-8 JSON without NaN or repeated
fields, of the expected shape, whose checksum holds and which names the cell
asked for. Anything else is :class:`Rejected` with the reason, and the
engine reruns that cell and reports it, so a file copied over another cell's,
an edited value or a truncated write never reaches the results.

The checksum is unkeyed: it detects corruption, edits and swapped files, not
a forger who recomputes it. Whoever can write the folder can write its
results; the store only guarantees that what it uses is a well-formed cell
of the run that asked for it.

:func:`output_lock` takes an exclusive lock on the output folder so two runs
never write one folder at once.
"""

from __future__ import annotations

import errno
import hashlib
import json
import math
import os
import re
import stat
from collections.abc import Iterator, Mapping
from contextlib import contextmanager
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Literal

import numpy as np

from robomodel.errors import ConfigError
from robomodel.files import atomic_write

__all__ = [
    "CELL_FORMAT",
    "LOCK_NAME",
    "MAX_CELL_BYTES",
    "CellResult",
    "Rejected",
    "ResultStore",
    "canonical_json",
    "check_arrays",
    "check_records",
    "jsonable",
    "output_lock",
    "restore",
    "write_json_atomic",
]

#: The version of the cell-file layout; a file of another version is rerun.
CELL_FORMAT = 1
#: A cell file larger than this is not read (real ones are kilobytes).
MAX_CELL_BYTES = 64 * 2**20
#: The lock file that :func:`output_lock` holds inside the output folder.
LOCK_NAME = ".robomodel.lock"

_FIELDS = frozenset(
    {"format", "key", "label", "study", "status", "seconds", "error", "records", "sha256"}
)
# A cell's figure data: named arrays of these dtypes; non-finite floats as these strings.
_ARRAY_DTYPES = {"float64": np.float64, "int64": np.int64, "bool": np.bool_}
_NON_FINITE = {"nan": math.nan, "inf": math.inf, "-inf": -math.inf}
_ARRAY_NAME = re.compile(r"[A-Za-z_][0-9A-Za-z_.-]{0,127}")
# Keys name files under cells/: no separators, no dots, nothing to escape.
_KEY = re.compile(r"[0-9A-Za-z_-]{1,128}")
_SHA256 = re.compile(r"[0-9a-f]{64}")
_SCALARS = (str, int, float, bool, type(None))
_INT64 = (-(2**63), 2**63 - 1)  # what a results.parquet column holds


def canonical_json(payload: Any) -> bytes:
    """The one JSON text of ``payload`` the checksum covers: sorted keys, no spaces, no NaN.

    ASCII escapes keep any string (even a lone surrogate) encodable, and Python
    writes the shortest repr of a float, so parsing this text and writing it
    again gives the same bytes: a stored value is read back to the last bit.
    """
    text = json.dumps(payload, sort_keys=True, allow_nan=False, separators=(",", ":"))
    return text.encode("ascii")


def write_json_atomic(path: Path, payload: Any) -> None:
    """Write JSON to a temporary file beside ``path``, then rename it into place."""
    with atomic_write(path, binary=False) as fh:
        json.dump(payload, fh, indent=1, allow_nan=False)
        fh.write("\n")


def jsonable(record: dict[str, Any]) -> dict[str, Any]:
    """JSON has no infinity: a diverged value is written as null with ``diverged``."""
    value = record.get("value")
    if isinstance(value, float) and not math.isfinite(value):
        return {**record, "value": None, "diverged": True}
    return record


def restore(record: dict[str, Any]) -> dict[str, Any]:
    """Undo :func:`jsonable`: a diverged value is infinite again for tables and figures."""
    if record.get("diverged") and record.get("value") is None:
        return {k: v for k, v in record.items() if k != "diverged"} | {"value": math.inf}
    return record


def check_arrays(arrays: Mapping[str, Any]) -> dict[str, np.ndarray]:
    """A cell's figure data as the store keeps it: float64, int64 or bool arrays by name.

    Raises ``ValueError`` (the cell fails with the reason) for a name that is not a
    plain identifier or an array of another kind (object, complex, text).
    """
    out = {}
    for name, value in arrays.items():
        if not isinstance(name, str) or not _ARRAY_NAME.fullmatch(name):
            raise ValueError(f"the cell's array name {name!r} is not a plain identifier")
        a = np.asarray(value)
        if a.dtype.kind == "b":
            out[name] = a.astype(np.bool_)
        elif a.dtype.kind in "iu":
            out[name] = a.astype(np.int64)
        elif a.dtype.kind == "f":
            out[name] = a.astype(np.float64)
        else:
            raise ValueError(f"the cell's array {name!r} has dtype {a.dtype}, not numbers")
    return out


def _array_to_json(a: np.ndarray) -> dict[str, Any]:
    data = a.ravel().tolist()
    if a.dtype == np.float64:  # JSON has no NaN or infinity
        data = [v if math.isfinite(v) else repr(v) for v in data]
    return {"dtype": str(a.dtype), "shape": list(a.shape), "data": data}


def _array_from_json(name: str, form: Any) -> np.ndarray:
    where = f"field 'arrays' {name!r}"
    if not isinstance(form, dict) or set(form) != {"dtype", "shape", "data"}:
        raise _Reject(f"{where} is not an object of dtype, shape and data")
    dtype = _ARRAY_DTYPES.get(form["dtype"]) if isinstance(form["dtype"], str) else None
    shape, data = form["shape"], form["data"]
    if dtype is None:
        raise _Reject(f"{where} has a dtype that is not {', '.join(_ARRAY_DTYPES)}")
    if not isinstance(shape, list) or not all(type(n) is int and n >= 0 for n in shape):
        raise _Reject(f"{where} has a shape that is not a list of sizes")
    if not isinstance(data, list) or len(data) != math.prod(shape):
        raise _Reject(f"{where} does not hold as many values as its shape")
    if dtype is np.bool_:
        ok = all(type(v) is bool for v in data)
    elif dtype is np.int64:
        ok = all(type(v) is int and _INT64[0] <= v <= _INT64[1] for v in data)
    else:
        ok = all(
            type(v) is float
            or (type(v) is int and _INT64[0] <= v <= _INT64[1])
            or (type(v) is str and v in _NON_FINITE)
            for v in data
        )
    if not ok:
        raise _Reject(f"{where} holds a value that is not of its dtype")
    if dtype is np.float64:
        data = [_NON_FINITE[v] if type(v) is str else v for v in data]
    return np.array(data, dtype=dtype).reshape(shape)


class _Reject(Exception):
    """Why a cell file is not used (internal: :meth:`ResultStore.read` returns it as data)."""


@dataclass(frozen=True)
class Rejected:
    """A cell file that is not used, and why (a phrase: "fails its checksum")."""

    key: str
    reason: str


@dataclass
class CellResult:
    """What one cell produced: records, or the error that stopped it.

    ``records`` are the study's own (a diverged value infinite); the file holds
    them through :func:`jsonable`. ``arrays`` are what its figures need beyond the
    records (a path, a learning curve), by name (:func:`check_arrays`); the file holds
    them to the last bit, NaN and infinities included.
    """

    key: str
    label: str
    records: list[dict[str, Any]]
    seconds: float
    status: Literal["ok", "error"] = "ok"
    error: str | None = None
    study: str = ""
    arrays: dict[str, np.ndarray] = field(default_factory=dict)

    def to_dict(self) -> dict[str, Any]:
        """The cell file's content, its checksum included."""
        payload = {
            "format": CELL_FORMAT,
            "key": self.key,
            "label": self.label,
            "study": self.study,
            "status": self.status,
            "seconds": self.seconds,
            "error": self.error,
            "records": [jsonable(r) for r in self.records],
        }
        if self.arrays:  # only where there are any: a cell file without them is as before
            payload["arrays"] = {n: _array_to_json(a) for n, a in self.arrays.items()}
        return payload | {"sha256": hashlib.sha256(canonical_json(payload)).hexdigest()}


def check_records(records: list[dict[str, Any]]) -> None:
    """Raise ``ValueError`` if the store could not hold these records as they are.

    The engine calls it on a cell's fresh records, so a study that returns
    something the store would refuse (a NumPy integer, a list value) fails
    that cell with the reason instead of rerunning it forever.
    """
    try:
        _check_records(json.loads(canonical_json([jsonable(r) for r in records])))
    except (TypeError, ValueError, _Reject) as err:  # not JSON, an inf field, a list value
        raise ValueError(f"the cell's records cannot be stored: {err}") from err


def _check_records(records: Any) -> None:
    """Stored records' shape: objects of scalars; ``value``, ``metric``, ``diverged`` typed."""
    if not isinstance(records, list):
        raise _Reject("field 'records' is not a list")
    for i, record in enumerate(records):
        if not isinstance(record, dict):
            raise _Reject(f"records[{i}] is not an object")
        for name, value in record.items():
            if not isinstance(value, _SCALARS):
                raise _Reject(f"records[{i}][{name!r}] is not a string, number, boolean or null")
            if type(value) is int and not _INT64[0] <= value <= _INT64[1]:
                raise _Reject(f"records[{i}][{name!r}] is an integer beyond 64 bits")
        value = record.get("value")
        if value is not None and (isinstance(value, bool) or not isinstance(value, (int, float))):
            raise _Reject(f"records[{i}]['value'] is not a number or null")
        if "metric" in record and not isinstance(record["metric"], str):
            raise _Reject(f"records[{i}]['metric'] is not a string")
        if "diverged" in record and not isinstance(record["diverged"], bool):
            raise _Reject(f"records[{i}]['diverged'] is not true or false")


def _check_cell(payload: Any) -> CellResult:
    """A parsed cell file as a :class:`CellResult`, or :class:`_Reject` with what is wrong."""
    if not isinstance(payload, dict):
        raise _Reject("is not a JSON object")
    missing = sorted(_FIELDS - payload.keys())
    if missing:
        raise _Reject(f"lacks the field(s) {', '.join(map(repr, missing))}")
    extra = sorted(payload.keys() - _FIELDS - {"arrays"})
    if extra:
        raise _Reject(f"has unexpected field(s) {', '.join(map(repr, extra))}")
    if type(payload["format"]) is not int or payload["format"] != CELL_FORMAT:
        raise _Reject(f"is not a cell file of format {CELL_FORMAT}")
    for name in ("key", "label", "study"):
        if not isinstance(payload[name], str):
            raise _Reject(f"field {name!r} is not a string")
    if payload["status"] not in ("ok", "error"):
        raise _Reject("field 'status' is not 'ok' or 'error'")
    seconds = payload["seconds"]
    if isinstance(seconds, bool) or not isinstance(seconds, (int, float)):
        raise _Reject("field 'seconds' is not a number")
    finite = seconds <= _INT64[1] if isinstance(seconds, int) else math.isfinite(seconds)
    if not (finite and seconds >= 0):
        raise _Reject("field 'seconds' is not a finite non-negative number")
    if payload["error"] is not None and not isinstance(payload["error"], str):
        raise _Reject("field 'error' is not a string or null")
    _check_records(payload["records"])
    arrays = payload.get("arrays", {})
    if not isinstance(arrays, dict) or ("arrays" in payload and not arrays):
        raise _Reject("field 'arrays' is not an object of arrays")
    if not all(_ARRAY_NAME.fullmatch(name) for name in arrays):
        raise _Reject("field 'arrays' has a name that is not a plain identifier")
    checksum = payload["sha256"]
    if not isinstance(checksum, str) or not _SHA256.fullmatch(checksum):
        raise _Reject("field 'sha256' is not a SHA-256 hex digest")
    body = {k: v for k, v in payload.items() if k != "sha256"}
    if hashlib.sha256(canonical_json(body)).hexdigest() != checksum:
        raise _Reject("fails its checksum (edited or corrupted)")
    return CellResult(
        key=payload["key"],
        label=payload["label"],
        records=[restore(r) for r in payload["records"]],
        seconds=seconds,
        status=payload["status"],
        error=payload["error"],
        study=payload["study"],
        arrays={name: _array_from_json(name, form) for name, form in arrays.items()},
    )


def _refuse_constant(name: str) -> Any:
    raise _Reject(f"holds {name}, which JSON has not")


def _finite_float(text: str) -> float:
    """A JSON number as a float; one past the float range (``1e999``) is refused, not inf."""
    value = float(text)
    if not math.isfinite(value):
        raise _Reject(f"holds the number {text[:20]!r}, beyond the range of a float")
    return value


def _refuse_repeats(pairs: list[tuple[str, Any]]) -> dict[str, Any]:
    """An object with a field twice is ambiguous: readers disagree on which one counts."""
    out: dict[str, Any] = {}
    for name, value in pairs:
        if name in out:
            raise _Reject(f"repeats the field {name!r}")
        out[name] = value
    return out


def _parse(blob: bytes) -> Any:
    """Strict JSON of a cell file: UTF-8, no NaN or Infinity, no repeated fields."""
    try:
        text = blob.decode("utf-8")
    except UnicodeDecodeError as err:
        raise _Reject(f"is not UTF-8 text (byte {err.start})") from None
    try:
        return json.loads(
            text,
            parse_constant=_refuse_constant,
            parse_float=_finite_float,
            object_pairs_hook=_refuse_repeats,
        )
    except json.JSONDecodeError as err:
        raise _Reject(f"is not valid JSON ({err.msg} at line {err.lineno})") from None
    except RecursionError:
        raise _Reject("is nested too deeply") from None
    except ValueError as err:  # e.g. an integer of more digits than Python converts
        raise _Reject(f"is not valid JSON ({err})") from None


def _read_regular(path: Path, max_bytes: int) -> bytes | None:
    """The bytes of a regular file at ``path`` (no link followed), None if there is none."""
    try:
        info = os.lstat(path)
    except FileNotFoundError:
        return None
    except OSError as err:
        raise _Reject(f"cannot be read ({err.strerror})") from None
    if stat.S_ISLNK(info.st_mode):
        raise _Reject("is a symbolic link")
    if not stat.S_ISREG(info.st_mode):
        raise _Reject("is not a regular file")
    if info.st_size > max_bytes:
        raise _Reject(f"is larger than {max_bytes} bytes")
    flags = os.O_RDONLY | os.O_NOFOLLOW | os.O_NONBLOCK | getattr(os, "O_CLOEXEC", 0)
    try:
        fd = os.open(path, flags)
    except FileNotFoundError:
        return None
    except OSError as err:
        if err.errno == errno.ELOOP:  # swapped for a link since lstat
            raise _Reject("is a symbolic link") from None
        raise _Reject(f"cannot be read ({err.strerror})") from None
    try:
        if not stat.S_ISREG(os.fstat(fd).st_mode):  # swapped since lstat
            raise _Reject("is not a regular file")
        with os.fdopen(fd, "rb", closefd=False) as fh:
            blob = fh.read(max_bytes + 1)
    except OSError as err:
        raise _Reject(f"cannot be read ({err.strerror})") from None
    finally:
        os.close(fd)
    if len(blob) > max_bytes:
        raise _Reject(f"is larger than {max_bytes} bytes")
    return blob


class ResultStore:
    """Finished cells of an output folder, one checked JSON file per cell under ``cells/``.

    Parameters
    ----------
    out
        The output folder; ``cells/`` is made in it.
    max_bytes
        The largest cell file :meth:`read` opens.
    """

    def __init__(self, out: Path, *, max_bytes: int = MAX_CELL_BYTES) -> None:
        self.root = Path(out) / "cells"
        self.max_bytes = max_bytes
        if self.root.is_symlink() or (self.root.exists() and not self.root.is_dir()):
            # Writing through it would put results (and remove files) outside the folder.
            raise ConfigError(f"{self.root} is not a folder of cell files; move it away")
        try:
            self.root.mkdir(parents=True, exist_ok=True)
        except OSError as err:
            raise ConfigError(f"cannot make {self.root}: {err.strerror}") from err

    def path(self, key: str) -> Path:
        """The file of the cell ``key``."""
        if not isinstance(key, str) or not _KEY.fullmatch(key):
            raise ConfigError(f"a cell key is letters, digits, '-' and '_', not {key!r}")
        return self.root / f"{key}.json"

    def ensure_writable(self, key: str) -> Path:
        """The file of ``key``, after checking that no folder is in the way of writing it."""
        path = self.path(key)
        if path.is_dir() and not path.is_symlink():
            # A rename cannot replace a folder, and the store removes no folder of the user's.
            raise ConfigError(f"{path} is a folder, not a cell file; remove it and run again")
        return path

    def put(self, result: CellResult) -> CellResult:
        """Write ``result``'s file, and return the cell as :meth:`read` will give it back."""
        payload = result.to_dict()
        path = self.ensure_writable(result.key)
        try:
            write_json_atomic(path, payload)
        except OSError as err:
            raise ConfigError(f"cannot write {path}: {err.strerror}") from err
        # Read back as the file will be: the study's field order, each float to the last bit.
        return _check_cell(json.loads(json.dumps(payload, allow_nan=False)))

    def read(
        self, key: str, *, label: str | None = None, study: str | None = None
    ) -> CellResult | Rejected | None:
        """The stored cell ``key``; :class:`Rejected` if its file is not usable; None if none.

        ``label`` and ``study``, when given, are what the cell must be: a file
        of another cell (a copy over this one) is rejected. Never raises for
        what the file holds.
        """
        try:
            blob = _read_regular(self.path(key), self.max_bytes)
            if blob is None:
                return None
            cell = _check_cell(_parse(blob))
            if cell.key != key:
                raise _Reject(f"is the file of another cell ({cell.label!r}, key {cell.key})")
            if label is not None and cell.label != label:
                raise _Reject(f"is labelled {cell.label!r}, not {label!r}")
            if study is not None and cell.study != study:
                raise _Reject(f"belongs to study {cell.study!r}, not {study!r}")
        except _Reject as why:
            return Rejected(key, str(why))
        return cell

    def get(self, key: str) -> dict[str, Any] | None:
        """The stored cell as a dict (records as written), or None if missing or rejected."""
        cell = self.read(key)
        if not isinstance(cell, CellResult):
            return None
        return json.loads(json.dumps(cell.to_dict(), allow_nan=False))

    def finished(self, key: str) -> bool:
        """Whether the store holds a usable, successful cell ``key``."""
        cell = self.read(key)
        return isinstance(cell, CellResult) and cell.status == "ok"

    def clear(self) -> None:
        """Remove every cell file (and partial writes); folders are left for the user."""
        try:
            for p in self.root.iterdir():
                if p.name.endswith((".json", ".tmp")) and (p.is_symlink() or not p.is_dir()):
                    p.unlink()
        except OSError as err:
            raise ConfigError(f"cannot clear {self.root}: {err.strerror}") from err

    def remove_partial_writes(self) -> None:
        """Remove the temporary files of writes a killed run left (call under the lock)."""
        try:
            for p in self.root.glob(".*.json.*.tmp"):
                if p.is_symlink() or p.is_file():
                    p.unlink()
        except OSError as err:
            raise ConfigError(f"cannot clean {self.root}: {err.strerror}") from err


@contextmanager
def output_lock(out: Path) -> Iterator[Path]:
    """Hold an exclusive lock on the folder ``out`` (made if missing) while the block runs.

    The lock is an ``flock`` (through ``filelock``) on ``out/.robomodel.lock``.
    The operating system releases it when its process ends, however it ends,
    so a killed run never leaves a stale lock: the file may stay, but it
    locks nothing. Forked pool workers share the lock and never release it.
    A second run on the folder does not wait: it stops with a
    :class:`~robomodel.errors.ConfigError` that says so.
    """
    from filelock import FileLock, Timeout

    out = Path(out)
    lock_path = out / LOCK_NAME
    try:
        out.mkdir(parents=True, exist_ok=True)
        lock = FileLock(lock_path, timeout=0)
        lock.acquire()
    except Timeout:
        raise ConfigError(
            f"another robomodel run is writing {out} (lock file {lock_path}); "
            "wait for it or choose another --out"
        ) from None
    except OSError as err:
        raise ConfigError(
            f"cannot lock the output folder {out}: {err.strerror or err} (lock file {lock_path})"
        ) from err
    try:
        yield lock_path
    finally:
        lock.release()

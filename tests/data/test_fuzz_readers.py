"""Fuzzing every data reader: hostile files give a named error, never anything else.

Each reader gets (a) random bytes, (b) structured mutations of a valid file that
robomodel's own writers (or scipy's ``savemat`` and rosbags' writers) made, and
(c) hostile arguments. The property checked is the same everywhere: the reader
either returns a valid set (all arrays finite) or raises DataError, ModelError or
ConfigError with a message; any other exception (IndexError, struct.error,
UnicodeDecodeError, RecursionError, MemoryError, sqlite3 errors ...) is a bug.
And reading never changes the disk: the whole test folder (which also holds the
working directory and the temporary directory the reader sees) is the same
afterwards, and so is the folder around it.

The profile (tests/conftest.py) runs 40 derandomised examples per test in CI;
``HYPOTHESIS_PROFILE=long`` searches further.
"""

from __future__ import annotations

import csv
import hashlib
import io
import json
import math
import shutil
import sqlite3
import stat
import struct
import tempfile
import zipfile
import zlib
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from dataclasses import dataclass
from functools import cache
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import scipy.io
from hypothesis import given
from hypothesis import strategies as st
from rosbags.rosbag1 import Writer as Writer1
from rosbags.rosbag2 import StoragePlugin
from rosbags.rosbag2 import Writer as Writer2
from rosbags.typesys import Stores, get_typestore

from robomodel.data import (
    Trajectory,
    TrajectorySet,
    read,
    read_bag,
    read_csv,
    read_mat_transitions,
    read_npz,
    write_bag,
    write_csv,
    write_npz,
)
from robomodel.errors import ConfigError, DataError, ModelError

NAMED = (DataError, ModelError, ConfigError)
# zipfile warns when the fuzz writes a member twice: that is the point.
pytestmark = pytest.mark.filterwarnings("ignore:Duplicate name:UserWarning")
ARRAYS = ("t", "q", "dq", "tau", "ddq", "pose")
ENV = "ROBOMODEL_MAX_INFLATE_MB"


# -- the property: a named error or a valid set, and nothing on disk changes --------------


def assert_valid(result: object) -> None:
    """A reader's result: a non-empty TrajectorySet whose every array is finite."""
    assert isinstance(result, TrajectorySet) and len(result) > 0
    for traj in result:
        for name in ARRAYS:
            value = getattr(traj, name)
            if value is not None:
                assert np.isfinite(value).all(), name


def outcome(call: Callable[[], object]) -> object:
    """Run ``call``; a named error (with a message) or a valid result passes, else it raises."""
    try:
        result = call()
    except NAMED as exc:
        assert str(exc).strip(), "a named error without a message"
        return exc
    assert_valid(result)
    return result


def _tree(root: Path, skip: Path | None = None) -> dict[str, tuple[int, int, bytes]]:
    """Kind, size and content hash of everything under ``root`` (``skip`` left out)."""
    out = {}
    for path in sorted(root.rglob("*")):
        if skip is not None and (path == skip or skip in path.parents):
            continue
        info = path.lstat()
        digest = b""
        if stat.S_ISREG(info.st_mode):
            digest = hashlib.sha256(path.read_bytes()).digest()
        out[str(path.relative_to(root))] = (stat.S_IFMT(info.st_mode), info.st_size, digest)
    return out


@dataclass
class Sandbox:
    """A test folder that is the reader's whole world: inputs, cwd, temp dir, output."""

    root: Path

    @property
    def out(self) -> Path:
        """The one folder a command may write into."""
        return self.root / "out"

    @contextmanager
    def case(self) -> Iterator[Path]:
        """A fresh input folder for one example, removed after it."""
        work = Path(tempfile.mkdtemp(dir=self.root / "in"))
        yield work
        shutil.rmtree(work)

    @contextmanager
    def untouched(self) -> Iterator[None]:
        """Assert the block changes nothing on disk outside ``out``.

        The test folder is compared by content, the folder around it (other tests'
        folders) by listing.
        """
        before = _tree(self.root, skip=self.out)
        around = sorted(p.name for p in self.root.parent.iterdir())
        yield
        assert _tree(self.root, skip=self.out) == before, "the reader changed the disk"
        assert sorted(p.name for p in self.root.parent.iterdir()) == around

    def check(self, call: Callable[[], object]) -> object:
        """:func:`outcome` of ``call``, with the disk checked around it."""
        with self.untouched():
            return outcome(call)


@pytest.fixture
def sandbox(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> Sandbox:
    """The test folder, with the working directory and the temporary directory inside it.

    A reader that wrote next to the cwd or left a temporary file would then change
    the folder, which the checks see.
    """
    for name in ("in", "out", "cwd", "tmp"):
        (tmp_path / name).mkdir()
    monkeypatch.chdir(tmp_path / "cwd")
    monkeypatch.setattr(tempfile, "tempdir", str(tmp_path / "tmp"))
    monkeypatch.delenv(ENV, raising=False)
    return Sandbox(tmp_path)


# -- strategies shared by the readers ---------------------------------------------------

BYTE_MUTATIONS = ("truncate", "flip", "overwrite", "insert", "delete", "zero", "ff", "repeat")


@st.composite
def mutated(draw: st.DrawFn, blob: bytes, max_steps: int = 3) -> bytes:
    """``blob`` after 1 to ``max_steps`` byte-level mutations (kinds: BYTE_MUTATIONS).

    Positions favour the first and last 256 bytes, where formats keep their
    headers, sizes and indexes.
    """
    data = bytearray(blob)
    for _ in range(draw(st.integers(1, max_steps))):
        n = len(data)
        if n == 0:
            break
        pos = draw(
            st.one_of(
                st.integers(0, min(n - 1, 255)),
                st.integers(max(0, n - 256), n - 1),
                st.integers(0, n - 1),
            )
        )
        kind = draw(st.sampled_from(BYTE_MUTATIONS))
        size = draw(st.integers(1, 16))
        if kind == "truncate":
            del data[pos:]
        elif kind == "flip":
            data[pos] ^= 1 << draw(st.integers(0, 7))
        elif kind == "overwrite":
            chunk = draw(st.binary(min_size=1, max_size=16))
            data[pos : pos + len(chunk)] = chunk
        elif kind == "insert":
            data[pos:pos] = draw(st.binary(min_size=1, max_size=16))
        elif kind == "delete":
            del data[pos : pos + size]
        elif kind == "zero":
            data[pos : pos + size] = bytes(len(data[pos : pos + size]))
        elif kind == "ff":
            data[pos : pos + size] = b"\xff" * len(data[pos : pos + size])
        else:  # repeat a chunk in place
            data[pos:pos] = data[pos : pos + size]
    return bytes(data)


HOSTILE_NUMBERS = st.sampled_from(
    [math.nan, math.inf, -math.inf, 0.0, -0.0, -1.0, 5e-324, 1e-300, 1e300, 1e308, -1e308]
)
#: JSON-able values of every type, odd sizes included (an int too big for a float).
HOSTILE_JSON = st.one_of(
    st.none(),
    st.booleans(),
    st.integers(-(10**30), 10**30),
    st.sampled_from([10**400, -(10**400), 2**63, -(2**63) - 1]),
    HOSTILE_NUMBERS,
    st.floats(),
    st.text(max_size=20),
    st.lists(st.integers(), max_size=3),
    st.lists(st.text(max_size=3), max_size=3),
    st.dictionaries(st.text(max_size=3), st.integers(), max_size=2),
)
#: What a caller might pass as a rate: numbers of every kind and things that are not.
HOSTILE_RATE = st.one_of(
    st.floats(),
    st.integers(-5, 10**6),
    st.sampled_from([10**400, True, "100", "fast", None, [100.0], 1j, 1e-320, 1e300]),
)


def deep_json(depth: int) -> str:
    """A JSON list nested ``depth`` deep: deeper than Python's recursion limit parses."""
    return "[" * depth + "]" * depth


def small_set(seed: int = 0, *, n_samples: int = 6, extras: bool = False, multi: bool = False):
    """A small 2-joint set (1 or 2 trajectories), with or without ddq and pose."""
    rng = np.random.default_rng(seed)

    def one(i: int) -> Trajectory:
        quat = rng.normal(size=(n_samples, 4))
        quat /= np.linalg.norm(quat, axis=1, keepdims=True)
        fields: dict[str, Any] = {
            "t": np.cumsum(rng.uniform(1e-3, 1e-2, size=n_samples)),
            "q": rng.normal(size=(n_samples, 2)),
            "dq": rng.normal(size=(n_samples, 2)),
            "tau": rng.normal(size=(n_samples, 2)),
            "joint_names": ("shoulder", "elbow"),
            "rate_hz": 100.0,
            "name": f"part{i}",
            "robot": "arm",
            "meta": {"k": [1, 2.5], "s": "x"},
        }
        if extras:
            fields["ddq"] = rng.normal(size=(n_samples, 2))
            fields["pose"] = np.hstack([rng.normal(size=(n_samples, 3)), quat])
        return Trajectory(**fields)

    return TrajectorySet([one(i) for i in range(2 if multi else 1)], name="demo", provenance="p")


def write_bytes(folder: Path, name: str, data: bytes) -> Path:
    path = folder / name
    path.write_bytes(data)
    return path


@cache
def written(kind: str, **options: Any) -> bytes:
    """The bytes robomodel's writer makes for :func:`small_set` (``kind``: csv or npz)."""
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / f"set.{kind}"
        {"csv": write_csv, "npz": write_npz}[kind](small_set(**options), path)
        return path.read_bytes()


# -- CSV ----------------------------------------------------------------------------------

CSV_CELLS = st.one_of(
    st.sampled_from(
        [
            *("nan", "NaN", "inf", "-inf", "infinity", "1e999", "-1e999", "1e308", "1e-400"),
            *("-0", "", " ", "0x10", "1_000", "\uff11", "1,5", "1e", "--1", "9" * 400, "\x00"),
            "\u22121",
        ]
    ),
    st.text(max_size=8),
    st.floats().map(repr),
    st.integers(-(10**20), 10**20).map(str),
)
CSV_MUTATIONS = (
    "drop-column",
    "duplicate-column",
    "rename-header",
    "cell",
    "short-row",
    "long-row",
    "repeat-time",
    "unsort-time",
    "zero-rows",
    "one-row",
    "nul",
    "non-utf8",
    "trajectory-id",
    "quote",
    "blank-lines",
    "crlf-bom",
    "huge-everywhere",
    "empty-header-name",
)


@st.composite
def mutated_csv(draw: st.DrawFn) -> bytes:
    """A CSV from write_csv (1 or 2 trajectories, with or without extras), mutated."""
    options = {"multi": draw(st.booleans()), "extras": draw(st.booleans())}
    text = written("csv", **options).decode()
    rows = list(csv.reader(io.StringIO(text)))
    header, body = rows[0], rows[1:]
    for _ in range(draw(st.integers(1, 3))):
        if not header:
            break
        kind = draw(st.sampled_from(CSV_MUTATIONS))
        j = draw(st.integers(0, len(header) - 1))
        i = draw(st.integers(0, max(len(body) - 1, 0)))
        if kind == "drop-column":
            header = header[:j] + header[j + 1 :]
            body = [r[:j] + r[j + 1 :] for r in body]
        elif kind == "duplicate-column":
            header = [*header, header[j]]
            body = [[*r, r[j]] if len(r) > j else r for r in body]
        elif kind == "rename-header":
            header = header.copy()
            header[j] = draw(st.text(max_size=8))
        elif kind == "empty-header-name":
            header = header.copy()
            header[j] = ""
        elif kind == "cell" and body and len(body[i]) > j:
            body[i] = body[i].copy()
            body[i][j] = draw(CSV_CELLS)
        elif kind == "short-row" and body:
            body[i] = body[i][:-1]
        elif kind == "long-row" and body:
            body[i] = [*body[i], "1.0"]
        elif kind in ("repeat-time", "unsort-time") and len(body) > 1 and "t" in header:
            k = header.index("t")
            other = draw(st.integers(0, len(body) - 1))
            body[i], body[other] = body[i].copy(), body[other].copy()
            if kind == "repeat-time":
                body[i][k] = body[other][k]
            else:
                body[i][k], body[other][k] = body[other][k], body[i][k]
        elif kind == "zero-rows":
            body = []
        elif kind == "one-row":
            body = body[:1]
        elif kind == "trajectory-id" and "trajectory" in header and body:
            k = header.index("trajectory")
            body[i] = body[i].copy()
            body[i][k] = draw(st.sampled_from(["0.5", "-1", "1e300", "nan", "2", "x", "1e20"]))
        elif kind == "huge-everywhere":
            body = [[r[0], *["1e308"] * (len(r) - 1)] for r in body]
        # nul, non-utf8, quote, blank-lines and crlf-bom act on the text below.
    out = io.StringIO()
    csv.writer(out, lineterminator="\n").writerows([header, *body])
    data = out.getvalue().encode()
    kinds = draw(st.sets(st.sampled_from(["nul", "non-utf8", "quote", "blank", "crlf-bom"])))
    pos = draw(st.integers(0, len(data)))
    if "nul" in kinds:
        data = data[:pos] + b"\x00" + data[pos:]
    if "non-utf8" in kinds:
        data = data[:pos] + draw(st.sampled_from([b"\xff", b"\xc3", b"\xed\xa0\x80"])) + data[pos:]
    if "quote" in kinds:
        data = data[:pos] + b'"' + data[pos:]
    if "blank" in kinds:
        data = data[:pos] + b"\n\n" + data[pos:]
    if "crlf-bom" in kinds:
        data = b"\xef\xbb\xbf" + data.replace(b"\n", b"\r\n")
    return data


CSV_COLUMNS = st.one_of(
    st.none(),
    st.dictionaries(
        st.sampled_from(["t", "trajectory", "q", "dq", "tau", "ddq", "pose", "bogus"]),
        st.one_of(
            st.sampled_from(["t", "q_shoulder", "trajectory", "missing", ""]),
            st.lists(
                st.sampled_from(["q_shoulder", "q_elbow", "dq_elbow", "tau_shoulder", "t", "x"]),
                max_size=8,
            ),
            st.integers(),
            st.none(),
        ),
        max_size=4,
    ),
)
CSV_KWARGS = st.fixed_dictionaries(
    {},
    optional={
        "rate_hz": HOSTILE_RATE,
        "columns": CSV_COLUMNS,
        "joint_names": st.one_of(
            st.lists(st.text(max_size=6), max_size=3), st.text(max_size=3), st.just(("a", "a"))
        ),
        "robot": st.one_of(st.none(), st.text(max_size=5), st.integers()),
    },
)


@given(data=st.binary(max_size=400), kwargs=CSV_KWARGS)
def test_fuzz_csv_random_bytes(sandbox: Sandbox, data: bytes, kwargs: dict[str, Any]) -> None:
    with sandbox.case() as work:
        path = write_bytes(work, "log.csv", data)
        sandbox.check(lambda: read_csv(path, **kwargs))


@given(data=st.text(alphabet=st.sampled_from('t,q_a,dq_a,tau_a\n0123456789.e-+"x '), max_size=300))
def test_fuzz_csv_random_text_in_its_alphabet(sandbox: Sandbox, data: str) -> None:
    with sandbox.case() as work:
        path = write_bytes(work, "log.csv", data.encode())
        sandbox.check(lambda: read_csv(path))


@given(data=mutated_csv(), kwargs=CSV_KWARGS)
def test_fuzz_csv_structured_mutations(
    sandbox: Sandbox, data: bytes, kwargs: dict[str, Any]
) -> None:
    with sandbox.case() as work:
        path = write_bytes(work, "log.csv", data)
        sandbox.check(lambda: read_csv(path, **kwargs))


@given(data=st.data())
def test_fuzz_csv_byte_mutations(sandbox: Sandbox, data: st.DataObject) -> None:
    blob = data.draw(mutated(written("csv", multi=True, extras=True)))
    with sandbox.case() as work:
        path = write_bytes(work, "log.csv", blob)
        sandbox.check(lambda: read_csv(path))


# -- .npz ---------------------------------------------------------------------------------


def npy_bytes(descr: str, shape: tuple[int, ...], payload: bytes, fortran: bool = False) -> bytes:
    """A .npy member with a header written by hand (so it may lie)."""
    header = repr({"descr": descr, "fortran_order": fortran, "shape": shape})
    header += " " * (63 - (len(header) + 10) % 64) + "\n"
    return b"\x93NUMPY\x01\x00" + struct.pack("<H", len(header)) + header.encode() + payload


def npy_of(array: np.ndarray) -> bytes:
    buf = io.BytesIO()
    np.lib.format.write_array(buf, array, allow_pickle=False)
    return buf.getvalue()


def zip_members(members: list[tuple[str, bytes]], *, compress: bool) -> bytes:
    """A zip of the members exactly as listed (duplicates and all)."""
    buf = io.BytesIO()
    method = zipfile.ZIP_DEFLATED if compress else zipfile.ZIP_STORED
    with zipfile.ZipFile(buf, "w", method) as archive:
        for name, payload in members:
            archive.writestr(name, payload)
    return buf.getvalue()


def npz_contents() -> tuple[dict[str, Any], dict[str, np.ndarray]]:
    """The header (decoded) and arrays of a valid archive of a 2-trajectory set."""
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "set.npz"
        write_npz(small_set(multi=True, extras=True), path)
        with np.load(path, allow_pickle=False) as archive:
            arrays = {key: archive[key] for key in archive.files}
    header = json.loads(str(arrays.pop("__header__")[()]))
    return header, arrays


def _json_paths(value: Any, prefix: tuple[Any, ...] = ()) -> list[tuple[Any, ...]]:
    """Every path (keys and indexes) into a decoded JSON value, the root included."""
    paths = [prefix]
    if isinstance(value, dict):
        for key, item in value.items():
            paths += _json_paths(item, (*prefix, key))
    elif isinstance(value, list):
        for k, item in enumerate(value):
            paths += _json_paths(item, (*prefix, k))
    return paths


def _set_path(value: Any, path: tuple[Any, ...], new: Any, *, delete: bool = False) -> Any:
    if not path:
        return new
    key, rest = path[0], path[1:]
    copy = dict(value) if isinstance(value, dict) else list(value)
    if delete and not rest:
        del copy[key]
        return copy
    copy[key] = _set_path(copy[key], rest, new, delete=delete)
    return copy


def hostile_array(draw: st.DrawFn, good: np.ndarray) -> np.ndarray | bytes:
    """A replacement for one array of a valid archive: wrong in one way or another.

    Returns raw .npy bytes for the kinds numpy will not write (object dtype, a
    header that lies about the shape).
    """
    kind = draw(
        st.sampled_from(
            [
                "nan",
                "inf",
                "huge",
                "zero-rows",
                "one-row",
                "fewer-rows",
                "more-columns",
                "ndim",
                "scalar",
                "int",
                "bool",
                "complex",
                "str",
                "bytes",
                "float16",
                "big-endian",
                "fortran",
                "structured",
                "datetime",
                "object",
                "forged-shape",
                "negative-shape",
                "repeat-time",
                "unsort-time",
            ]
        )
    )
    a = np.array(good)
    if a.dtype.kind not in "biuf":  # class names and the like: numbers of the same shape
        a = np.arange(a.size, dtype=np.float64).reshape(a.shape)
    row = draw(st.integers(0, max(len(a) - 1, 0))) if a.ndim else 0
    if kind in ("nan", "inf", "huge") and a.size:
        a = a.astype(np.float64)
        a.reshape(-1)[draw(st.integers(0, a.size - 1))] = {
            "nan": np.nan,
            "inf": -np.inf,
            "huge": 1e308,
        }[kind]
        return a
    if kind == "zero-rows":
        return a[:0]
    if kind == "one-row":
        return a[:1]
    if kind == "fewer-rows":
        return a[:-1]
    if kind == "more-columns":
        return np.hstack([a.reshape(len(a), -1), np.zeros((len(a), 1))])
    if kind == "ndim":
        return a[..., None, None]
    if kind == "scalar":
        return np.float64(draw(HOSTILE_NUMBERS)).reshape(())
    if kind == "int":
        return a.astype(np.int64)
    if kind == "bool":
        return a > 0
    if kind == "complex":
        return a.astype(np.complex128) + 1j
    if kind == "str":
        return a.astype(str)
    if kind == "bytes":
        return a.astype("S8")
    if kind == "float16":
        return a.astype(np.float16)
    if kind == "big-endian":
        return a.astype(">f8")
    if kind == "fortran":
        return np.asfortranarray(a)
    if kind == "structured":
        return np.zeros(len(a), dtype=[("x", "f8"), ("y", "i4")])
    if kind == "datetime":
        return np.zeros(len(a), dtype="M8[s]")
    if kind == "object":
        return npy_bytes("|O", (2,), b"\x80\x04N.")  # a pickle of None
    if kind == "forged-shape":
        return npy_bytes("<f8", (10**12, 7), a.tobytes())
    if kind == "negative-shape":
        return npy_bytes("<f8", (-1, 2), a.tobytes())
    if a.ndim == 1 and len(a) > 1:  # repeat-time, unsort-time on t
        a = a.copy()
        other = draw(st.integers(0, len(a) - 1))
        if kind == "repeat-time":
            a[row] = a[other]
        else:
            a[row], a[other] = a[other], a[row]
    return a


NPZ_MUTATIONS = (
    "header-value",
    "header-delete",
    "header-root",
    "header-deep",
    "header-not-json",
    "header-dtype",
    "array",
    "drop-array",
    "extra-array",
    "duplicate-member",
    "rename-member",
)


@st.composite
def mutated_npz(draw: st.DrawFn) -> bytes:
    """A valid archive of write_npz with its header or arrays made wrong, re-zipped."""
    header, arrays = npz_contents()
    members: dict[str, Any] = {f"{k}.npy": v for k, v in arrays.items()}
    raw_header: Any = json.dumps(header)
    extra: list[tuple[str, bytes]] = []
    for _ in range(draw(st.integers(1, 3))):
        kind = draw(st.sampled_from(NPZ_MUTATIONS))
        if kind == "header-value":
            path = draw(st.sampled_from(_json_paths(header)[1:]))
            header = _set_path(header, path, draw(HOSTILE_JSON))
            raw_header = json.dumps(header)  # NaN and inf become NaN, Infinity
        elif kind == "header-delete":
            path = draw(st.sampled_from(_json_paths(header)[1:]))
            header = _set_path(header, path, None, delete=True)
            raw_header = json.dumps(header)
        elif kind == "header-root":
            raw_header = json.dumps(draw(HOSTILE_JSON))
        elif kind == "header-deep":
            raw_header = deep_json(draw(st.sampled_from([50, 5000, 100_000])))
        elif kind == "header-not-json":
            raw_header = draw(st.text(max_size=20))
        elif kind == "header-dtype":
            raw_header = draw(
                st.sampled_from([np.arange(3), np.array(b"{}"), np.array(["{}", "{}"]), None])
            )
        elif kind == "array":
            name = draw(st.sampled_from(sorted(arrays)))
            members[f"{name}.npy"] = hostile_array(draw, arrays[name])
        elif kind == "drop-array":
            members.pop(draw(st.sampled_from(sorted(members))), None)
        elif kind == "extra-array":
            extra.append((draw(st.sampled_from(["junk.npy", "x", "traj9/t.npy"])), b"junk"))
        elif kind == "duplicate-member":
            name = draw(st.sampled_from(sorted(members)))
            extra.append((name, npy_of(np.zeros(3))))
        elif kind == "rename-member":
            old = draw(st.sampled_from(sorted(members)))
            new = draw(st.sampled_from(["../evil.npy", "/abs.npy", "a\x00b.npy", "\u00e9.npy"]))
            members[new] = members.pop(old)
    if raw_header is not None:
        members["__header__.npy"] = (
            np.array(raw_header) if isinstance(raw_header, str) else raw_header
        )
    listed = [(name, v if isinstance(v, bytes) else npy_of(v)) for name, v in members.items()]
    return zip_members(listed + extra, compress=draw(st.booleans()))


@given(data=st.binary(max_size=400), prefix=st.sampled_from([b"", b"PK\x03\x04", b"\x93NUMPY"]))
def test_fuzz_npz_random_bytes(sandbox: Sandbox, data: bytes, prefix: bytes) -> None:
    with sandbox.case() as work:
        path = write_bytes(work, "set.npz", prefix + data)
        sandbox.check(lambda: read_npz(path))


@given(data=mutated_npz())
def test_fuzz_npz_structured_mutations(sandbox: Sandbox, data: bytes) -> None:
    with sandbox.case() as work:
        path = write_bytes(work, "set.npz", data)
        sandbox.check(lambda: read_npz(path))


@given(data=st.data(), compressed=st.booleans())
def test_fuzz_npz_byte_mutations(sandbox: Sandbox, data: st.DataObject, compressed: bool) -> None:
    header, arrays = npz_contents()
    members = [(f"{k}.npy", npy_of(v)) for k, v in arrays.items()]
    members.append(("__header__.npy", npy_of(np.array(json.dumps(header)))))
    blob = data.draw(mutated(zip_members(members, compress=compressed)))
    with sandbox.case() as work:
        path = write_bytes(work, "set.npz", blob)
        sandbox.check(lambda: read_npz(path))


# -- .mat ---------------------------------------------------------------------------------

MAT_WIDTH = 35  # 7 joints: q, dq, tau, q', dq'


def chained_rows(n_rows: int = 4, n_joints: int = 7, seed: int = 0) -> np.ndarray:
    """(n_rows, 5n) transition rows whose chaining is exact (the bundled layout)."""
    rng = np.random.default_rng(seed)
    states = rng.normal(size=(n_rows + 1, 2 * n_joints))
    tau = rng.normal(size=(n_rows, n_joints))
    return np.hstack([states[:-1, :n_joints], states[:-1, n_joints:], tau, states[1:]])


def savemat_bytes(variables: dict[str, Any], *, compress: bool, fmt: str = "5") -> bytes:
    buf = io.BytesIO()
    scipy.io.savemat(buf, variables, format=fmt, do_compression=compress)
    return buf.getvalue()


MAT_VALUES = (
    "valid",
    "nan",
    "inf",
    "huge",
    "zero-rows",
    "one-row",
    "width-34",
    "width-36",
    "3-d",
    "int",
    "complex",
    "char",
    "cell",
    "struct",
    "sparse",
    "logical",
    "broken-chain",
    "single",
)


@st.composite
def mat_variables(draw: st.DrawFn) -> dict[str, Any]:
    """One to three variables, each a valid (T, 35) matrix or wrong in one way."""
    out: dict[str, Any] = {}
    for k in range(draw(st.integers(1, 3))):
        kind = draw(st.sampled_from(MAT_VALUES))
        rows = chained_rows(n_rows=draw(st.integers(1, 4)), seed=k)
        if kind in ("nan", "inf", "huge"):
            rows[draw(st.integers(0, len(rows) - 1)), draw(st.integers(0, MAT_WIDTH - 1))] = {
                "nan": np.nan,
                "inf": np.inf,
                "huge": 1e308,
            }[kind]
        make: dict[str, Callable[[np.ndarray], Any]] = {
            "zero-rows": lambda r: r[:0],
            "one-row": lambda r: r[:1],
            "width-34": lambda r: r[:, :34],
            "width-36": lambda r: np.hstack([r, r[:, :1]]),
            "3-d": lambda r: r[None],
            "int": lambda r: r.astype(np.int32),
            "complex": lambda r: r + 1j,
            "char": lambda r: "not numbers",
            "cell": lambda r: np.array([r, "x"], dtype=object),
            "struct": lambda r: {"rows": r},
            "logical": lambda r: r > 0,
            "single": lambda r: r.astype(np.float32),
        }
        value: Any = make.get(kind, lambda r: r)(rows)
        if kind == "sparse":
            import scipy.sparse

            value = scipy.sparse.csc_matrix(rows)
        if kind == "broken-chain" and len(rows) > 1:
            rows[1, 0] += 1.0
            value = rows
        name = draw(st.sampled_from(["traj1", "traj2", "traj10", "x" * 31, "a_b"]))
        out[name] = value
    return out


@st.composite
def mutated_mat(draw: st.DrawFn) -> bytes:
    """savemat output of hostile variables (v5 or v4, compressed or not), maybe byte-mutated."""
    variables = draw(mat_variables())
    fmt = draw(st.sampled_from(["5", "5", "4"]))
    try:
        blob = savemat_bytes(variables, compress=draw(st.booleans()), fmt=fmt)
    except (ValueError, TypeError, NotImplementedError):  # v4 cannot hold cells and structs
        blob = savemat_bytes(variables, compress=False, fmt="5")
    if draw(st.booleans()):
        blob = draw(mutated(blob))
    return blob


def mat_header(order: str = "<") -> bytes:
    text = b"MATLAB 5.0 MAT-file, fuzzed".ljust(116) + bytes(8)
    return text + struct.pack(order + "H", 0x0100) + (b"IM" if order == "<" else b"MI")


def mat_element(mtype: int, payload: bytes) -> bytes:
    return struct.pack("<II", mtype, len(payload)) + payload + bytes(-len(payload) % 8)


def mat_matrix(name: bytes, dims: tuple[int, ...], data: bytes, mx_class: int = 6) -> bytes:
    """A miMATRIX element of a real double matrix, built by hand (so dims may lie)."""
    body = mat_element(6, struct.pack("<II", mx_class, 0))
    body += mat_element(5, struct.pack(f"<{len(dims)}i", *dims))
    body += mat_element(1, name)
    body += mat_element(9, data)
    return mat_element(14, body)


MAT_VERSION_BYTES = st.sampled_from(
    [
        *(b"\x00\x01IM", b"\x01\x00MI", b"\x05\x01IM", b"\x01\x05MI", b"\x01\x00XM"),
        *(b"\x01\x00\x00\x00", b"\x00\x02IM", b"\x02\x00MI", b"\x00\x00IM", b"\xff\xffIM"),
    ]
)


@given(data=st.binary(max_size=400), header=st.booleans(), version=MAT_VERSION_BYTES)
def test_fuzz_mat_random_bytes(sandbox: Sandbox, data: bytes, header: bool, version: bytes) -> None:
    blob = (mat_header()[:124] + version + data) if header else data
    with sandbox.case() as work:
        path = write_bytes(work, "log.mat", blob)
        sandbox.check(lambda: read_mat_transitions(path, rate_hz=100.0))


@given(data=mutated_mat(), rate=st.one_of(st.just(100.0), HOSTILE_RATE))
def test_fuzz_mat_structured_mutations(sandbox: Sandbox, data: bytes, rate: Any) -> None:
    with sandbox.case() as work:
        path = write_bytes(work, "log.mat", data)
        sandbox.check(lambda: read_mat_transitions(path, rate_hz=rate, joint_names=()))


@given(
    data=st.data(),
    compress=st.booleans(),
    version=MAT_VERSION_BYTES,
)
def test_fuzz_mat_byte_mutations(
    sandbox: Sandbox, data: st.DataObject, compress: bool, version: bytes
) -> None:
    blob = savemat_bytes(
        {"traj1": chained_rows(), "traj2": chained_rows(seed=1)}, compress=compress
    )
    if data.draw(st.booleans()):
        blob = blob[:124] + version + blob[128:]  # a version or byte order scipy reads otherwise
    blob = data.draw(mutated(blob))
    with sandbox.case() as work:
        path = write_bytes(work, "log.mat", blob)
        sandbox.check(lambda: read_mat_transitions(path, rate_hz=100.0))


@given(
    dims=st.lists(st.integers(-(2**31), 2**31 - 1), min_size=1, max_size=4),
    n_values=st.integers(0, 40),
    name=st.binary(max_size=8),
    mx_class=st.integers(0, 20),
    compress=st.booleans(),
)
def test_fuzz_mat_hand_built_headers(
    sandbox: Sandbox, dims: list[int], n_values: int, name: bytes, mx_class: int, compress: bool
) -> None:
    """Matrices whose dimensions, class and name are anything, around scipy's compiled reader."""
    element = mat_matrix(name, tuple(dims), np.ones(n_values).tobytes(), mx_class)
    if compress:
        element = struct.pack("<II", 15, len(z := zlib.compress(element))) + z
    with sandbox.case() as work:
        path = write_bytes(work, "log.mat", mat_header() + element)
        sandbox.check(lambda: read_mat_transitions(path, rate_hz=100.0))


def test_mat_zlib_bomb_is_refused_at_the_limit(sandbox: Sandbox, monkeypatch) -> None:
    """A compressed variable inflating past ROBOMODEL_MAX_INFLATE_MB is refused, naming it."""
    monkeypatch.setenv(ENV, "1")
    rows = np.zeros((2**21 // (8 * MAT_WIDTH) + 10, MAT_WIDTH))  # a little over 2 MiB
    bomb = zlib.compress(mat_matrix(b"traj1", rows.shape, rows.tobytes()), 9)
    assert len(bomb) < 10_000
    with sandbox.case() as work:
        path = write_bytes(
            work, "bomb.mat", mat_header() + struct.pack("<II", 15, len(bomb)) + bomb
        )
        with sandbox.untouched(), pytest.raises(DataError, match=ENV) as info:
            read_mat_transitions(path, rate_hz=100.0)
        assert info.value.file == str(path) and "1 MiB" in str(info.value)
        monkeypatch.setenv(ENV, "4")  # the user raises the limit: the (valid) file reads
        assert len(read_mat_transitions(path, rate_hz=100.0)) == 1


@pytest.mark.parametrize("version", [b"\x05\x01IM", b"\x00\x01IX", b"\x01\x00XY", b"\x01\x07MI"])
def test_mat_odd_version_bytes_are_checked_before_scipy(sandbox: Sandbox, version: bytes) -> None:
    """scipy reads any minor version and any endian mark as MATLAB 5: the walker must too.

    Before, these files skipped the check, and the bad type code (byte 184)
    crashed the interpreter in scipy's compiled reader.
    """
    blob = bytearray(savemat_bytes({"traj1": chained_rows()}, compress=False))
    blob[124:128] = version
    blob[184] = 245
    with sandbox.case() as work:
        path = write_bytes(work, "log.mat", bytes(blob))
        with pytest.raises(DataError, match="MATLAB 5") as info:
            read_mat_transitions(path, rate_hz=100.0)
        assert info.value.file == str(path)


# -- ROS bags -----------------------------------------------------------------------------

NS = 1_000_000_000
JS = "sensor_msgs/msg/JointState"
#: (version, storage, name) of the three kinds of bag: a ROS 1 file, ROS 2 folders.
BAG_KINDS = [(1, "sqlite3", "log.bag"), (2, "sqlite3", "log"), (2, "mcap", "log")]
BAG_IDS = ["ros1", "ros2-sqlite3", "ros2-mcap"]
TYPESTORES = {1: get_typestore(Stores.ROS1_NOETIC), 2: get_typestore(Stores.ROS2_HUMBLE)}


def bag_trajectory(n_samples: int = 8) -> Trajectory:
    t = np.arange(n_samples) / 100.0
    return Trajectory(
        t=t,
        q=np.c_[np.sin(t), np.cos(t)],
        dq=np.c_[np.cos(t), -np.sin(t)],
        tau=np.c_[t, -t],
        joint_names=("a", "b"),
    )


@cache
def written_bag(version: int, storage: str, name: str) -> dict[str, bytes]:
    """The files of a small valid bag written by write_bag: {relative path: bytes}."""
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / name
        write_bag(bag_trajectory(), path, version=version, storage=storage)  # type: ignore[arg-type]
        if path.is_file():
            return {name: path.read_bytes()}
        return {f"{name}/{p.name}": p.read_bytes() for p in sorted(path.iterdir())}


def lay_out(folder: Path, files: dict[str, bytes]) -> Path:
    """Write the files of a bag under ``folder``; return the bag's path (file or folder)."""
    for rel, data in files.items():
        target = folder / rel
        target.parent.mkdir(parents=True, exist_ok=True)
        target.write_bytes(data)
    return folder / next(iter(files)).split("/")[0]


BAG_KWARGS = st.fixed_dictionaries(
    {},
    optional={
        "topic": st.one_of(
            st.none(), st.sampled_from(["/joint_states", "/other", ""]), st.integers()
        ),
        "joint_names": st.one_of(
            st.none(),
            st.sampled_from([("a",), ("b", "a"), ("a", "a"), ("c",), (), ("",)]),
            st.text(max_size=2),
        ),
        "rate_hz": st.one_of(st.none(), HOSTILE_RATE),
        "max_gap_s": st.one_of(st.none(), HOSTILE_RATE),
        "derive_velocity": st.booleans(),
    },
)


@pytest.mark.parametrize("suffix", [".bag", ".db3", ".mcap"])
@given(
    data=st.binary(max_size=300), magic=st.sampled_from([b"", b"#ROSBAG V2.0\n", b"\x89MCAP0\r\n"])
)
def test_fuzz_bag_random_bytes(sandbox: Sandbox, suffix: str, data: bytes, magic: bytes) -> None:
    if suffix == ".db3" and magic:
        magic = b"SQLite format 3\x00"
    with sandbox.case() as work:
        path = write_bytes(work, f"log{suffix}", magic + data)
        sandbox.check(lambda: read_bag(path))


@given(yaml_text=st.text(max_size=200), storage=st.binary(max_size=200))
def test_fuzz_bag_random_ros2_folder(sandbox: Sandbox, yaml_text: str, storage: bytes) -> None:
    with sandbox.case() as work:
        folder = work / "log"
        folder.mkdir()
        (folder / "metadata.yaml").write_text(yaml_text)
        (folder / "log.db3").write_bytes(storage)
        sandbox.check(lambda: read_bag(folder))
        sandbox.check(lambda: read(folder / "metadata.yaml"))


@pytest.mark.parametrize(("version", "storage", "name"), BAG_KINDS, ids=BAG_IDS)
@given(data=st.data(), kwargs=BAG_KWARGS)
def test_fuzz_bag_byte_mutations(
    sandbox: Sandbox, version: int, storage: str, name: str, data: st.DataObject, kwargs: dict
) -> None:
    """A valid bag with its file (ROS 1) or its storage file (ROS 2) corrupted."""
    files = dict(written_bag(version, storage, name))
    target = data.draw(st.sampled_from([k for k in files if not k.endswith(".yaml")]))
    files[target] = data.draw(mutated(files[target]))
    with sandbox.case() as work:
        path = lay_out(work, files)
        sandbox.check(lambda: read_bag(path, **kwargs))


@pytest.mark.parametrize("storage", ["sqlite3", "mcap"])
@given(data=st.data())
def test_fuzz_bag_metadata_mutations(sandbox: Sandbox, storage: str, data: st.DataObject) -> None:
    """A ROS 2 bag whose metadata.yaml has values of the wrong type, size or sign."""
    import yaml

    files = dict(written_bag(2, storage, "log"))
    meta = yaml.safe_load(files["log/metadata.yaml"])
    for _ in range(data.draw(st.integers(1, 3))):
        paths = _json_paths(meta)[1:]
        if not paths:
            break
        path = data.draw(st.sampled_from(paths))
        if data.draw(st.booleans()):
            meta = _set_path(meta, path, None, delete=True)
        else:
            meta = _set_path(meta, path, data.draw(HOSTILE_JSON))
    text = yaml.safe_dump(meta)
    if data.draw(st.booleans()):
        text = data.draw(st.sampled_from(["", "[", "a: b: c", "!!python/object:os.system {}"]))
    files["log/metadata.yaml"] = text.encode()
    with sandbox.case() as work:
        folder = lay_out(work, files)
        sandbox.check(lambda: read_bag(folder))


SQL_MUTATIONS = st.sampled_from(
    [
        "UPDATE messages SET data = randomblob(abs(random()) % 64) WHERE id = {i}",
        "UPDATE messages SET data = substr(data, 1, {n}) WHERE id = {i}",
        "UPDATE messages SET data = zeroblob({n}) WHERE id = {i}",
        "UPDATE messages SET data = 'text' WHERE id = {i}",
        "UPDATE messages SET data = NULL WHERE id = {i}",
        "UPDATE messages SET timestamp = {big} WHERE id = {i}",
        "UPDATE messages SET timestamp = -{big} WHERE id = {i}",
        "UPDATE messages SET timestamp = 'x' WHERE id = {i}",
        "UPDATE messages SET timestamp = (SELECT timestamp FROM messages WHERE id = 1)",
        "UPDATE messages SET topic_id = {n} WHERE id = {i}",
        "DELETE FROM messages WHERE id = {i}",
        "INSERT INTO messages (topic_id, timestamp, data) SELECT topic_id, timestamp, data "
        "FROM messages WHERE id = {i}",
        "UPDATE topics SET type = 'std_msgs/msg/String'",
        "UPDATE topics SET type = 'no/such/Type'",
        "UPDATE topics SET serialization_format = 'ros1'",
        "UPDATE topics SET name = NULL",
        "INSERT INTO topics (name, type, serialization_format, offered_qos_profiles, "
        "type_description_hash) SELECT name, type, serialization_format, offered_qos_profiles, "
        "type_description_hash FROM topics",
        "DROP TABLE messages",
        "DROP TABLE topics",
        "DELETE FROM schema",
        "UPDATE schema SET schema_version = {big}",
        "UPDATE metadata SET metadata = '{{'",
    ]
)


@given(
    statements=st.lists(
        st.tuples(SQL_MUTATIONS, st.integers(1, 8), st.integers(0, 70)), min_size=1, max_size=3
    ),
    big=st.sampled_from([2**63 - 1, 2**62, 10**12]),
)
def test_fuzz_bag_sqlite_mutations(sandbox: Sandbox, statements: list, big: int) -> None:
    """A ROS 2 sqlite3 bag edited with SQL: rows, types and tables wrong or missing."""
    files = dict(written_bag(2, "sqlite3", "log"))
    with sandbox.case() as work:
        folder = lay_out(work, files)
        db = sqlite3.connect(folder / "log.db3")
        try:
            for sql, i, n in statements:
                try:
                    db.execute(sql.format(i=i, n=n, big=big))
                except sqlite3.DatabaseError:
                    pass  # a constraint refused the edit: the bag stays as it was
            db.commit()
        finally:
            db.close()
        sandbox.check(lambda: read_bag(folder))


# Bags whose compressed chunks, messages or files inflate a few kB into megabytes.
BOMBS = ["ros1-bz2", "ros1-lz4", "mcap-chunks", "sqlite3-messages", "sqlite3-file", "mcap-file"]


def compressed_writer(folder: Path, kind: str) -> tuple[Path, Any, int]:
    """(path, rosbags writer, ROS version) of a bag compressed the way ``kind`` says."""
    from rosbags.rosbag2 import CompressionFormat, CompressionMode

    if kind.startswith("ros1"):
        path = folder / "bomb.bag"
        writer: Any = Writer1(path)
        fmt = Writer1.CompressionFormat.BZ2 if kind == "ros1-bz2" else Writer1.CompressionFormat.LZ4
        writer.set_compression(fmt)
        return path, writer, 1
    path = folder / "bomb"
    plugin = StoragePlugin.MCAP if kind.startswith("mcap") else StoragePlugin.SQLITE3
    writer = Writer2(path, version=8, storage_plugin=plugin)
    mode = {
        "mcap-chunks": CompressionMode.STORAGE,
        "sqlite3-messages": CompressionMode.MESSAGE,
    }.get(kind, CompressionMode.FILE)
    writer.set_compression(mode, CompressionFormat.ZSTD)
    return path, writer, 2


def write_bomb(folder: Path, kind: str, size: int) -> Path:
    """A bag with one JointState topic whose two messages are ``size`` zero bytes each."""
    path, writer, version = compressed_writer(folder, kind)
    with writer:
        conn = writer.add_connection("/joint_states", JS, typestore=TYPESTORES[version])
        writer.write(conn, NS, bytes(size))
        writer.write(conn, NS + 10**7, bytes(size))
    return path


@pytest.mark.parametrize("kind", BOMBS)
def test_compressed_bags_within_the_limit_read_as_before(sandbox: Sandbox, kind: str) -> None:
    """The bounded decompressors give rosbags the same bytes: a compressed log reads exactly."""
    traj = bag_trajectory()
    with sandbox.case() as work:
        path, writer, version = compressed_writer(work, kind)
        ts = TYPESTORES[version]
        types = ts.types
        with writer:
            conn = writer.add_connection("/joint_states", JS, typestore=ts)
            for k, t in enumerate(traj.t):
                stamp = NS + round(t * NS)
                head: dict[str, Any] = {
                    "stamp": types["builtin_interfaces/msg/Time"](
                        sec=stamp // NS, nanosec=stamp % NS
                    ),
                    "frame_id": "",
                }
                if version == 1:
                    head["seq"] = k
                msg = types[JS](
                    header=types["std_msgs/msg/Header"](**head),
                    name=list(traj.joint_names),
                    position=np.array(traj.q[k]),
                    velocity=np.array(traj.dq[k]),
                    effort=np.array(traj.tau[k]),
                )
                raw = ts.serialize_ros1(msg, JS) if version == 1 else ts.serialize_cdr(msg, JS)
                writer.write(conn, stamp, raw)
        (back,) = sandbox.check(lambda: read_bag(path))
        assert np.array_equal(back.q, traj.q) and np.array_equal(back.tau, traj.tau)


@pytest.mark.parametrize("kind", BOMBS)
def test_bag_bomb_is_refused_at_the_limit(sandbox: Sandbox, monkeypatch, kind: str) -> None:
    """A bag that inflates past ROBOMODEL_MAX_INFLATE_MB is refused, naming the limit."""
    with sandbox.case() as work:
        path = write_bomb(work, kind, 3 * 2**20)
        assert sum(p.stat().st_size for p in [path, *path.rglob("*")] if p.is_file()) < 2**20
        monkeypatch.setenv(ENV, "1")
        with sandbox.untouched(), pytest.raises(DataError, match=ENV) as info:
            read_bag(path)
        assert info.value.file == str(path) and "1 MiB" in str(info.value)
        monkeypatch.setenv(ENV, "8")  # raised: the zeros inflate, and are no JointState
        with sandbox.untouched(), pytest.raises(DataError) as info:
            read_bag(path)
        assert ENV not in str(info.value)


@dataclass
class Msg:
    """One raw JointState message, written exactly as given."""

    stamp_ns: int
    recv_ns: int
    names: list[str]
    position: list[float]
    velocity: list[float]
    effort: list[float]


def write_messages(path: Path, msgs: list[Msg], version: int, storage: str) -> Path:
    """A bag of these messages on /joint_states, in this order, unchecked (rosbags writers)."""
    ts = TYPESTORES[version]
    types = ts.types
    if version == 1:
        writer: Any = Writer1(path)
    else:
        plugin = StoragePlugin.MCAP if storage == "mcap" else StoragePlugin.SQLITE3
        writer = Writer2(path, version=9, storage_plugin=plugin)
    with writer:
        conn = writer.add_connection("/joint_states", JS, typestore=ts)
        for i, m in enumerate(msgs):
            head: dict[str, Any] = {
                "stamp": types["builtin_interfaces/msg/Time"](
                    sec=m.stamp_ns // NS, nanosec=m.stamp_ns % NS
                ),
                "frame_id": "",
            }
            if version == 1:
                head["seq"] = i
            msg = types[JS](
                header=types["std_msgs/msg/Header"](**head),
                name=m.names,
                position=np.array(m.position, dtype=np.float64),
                velocity=np.array(m.velocity, dtype=np.float64),
                effort=np.array(m.effort, dtype=np.float64),
            )
            raw = ts.serialize_ros1(msg, JS) if version == 1 else ts.serialize_cdr(msg, JS)
            writer.write(conn, m.recv_ns, raw)
    return path


STAMPS = st.one_of(
    st.integers(NS, NS + 10**8),
    st.sampled_from([0, 1, NS, NS + 1, 2**31 * NS - 1]),
)
FLOATS = st.one_of(st.floats(-10, 10), HOSTILE_NUMBERS)
VALUES = st.lists(FLOATS, max_size=3)
MESSAGES = st.lists(
    st.builds(
        Msg,
        stamp_ns=STAMPS,
        recv_ns=STAMPS.filter(lambda ns: ns > 0),
        names=st.one_of(
            st.just(["a", "b"]),
            st.sampled_from([["b", "a"], ["a"], ["a", "a"], [], ["a", "b", "c"], ["", "b"]]),
        ),
        position=st.one_of(st.just([0.0, 1.0]), VALUES),
        velocity=st.one_of(st.just([0.0, 1.0]), VALUES),
        effort=st.one_of(st.just([0.0, 1.0]), VALUES),
    ),
    max_size=8,
)


@pytest.mark.parametrize(("version", "storage", "name"), BAG_KINDS, ids=BAG_IDS)
@given(msgs=MESSAGES, kwargs=BAG_KWARGS)
def test_fuzz_bag_hostile_messages(
    sandbox: Sandbox, version: int, storage: str, name: str, msgs: list[Msg], kwargs: dict
) -> None:
    """Well-formed bags of ill-formed logs: NaN, short arrays, repeated or zero stamps ..."""
    with sandbox.case() as work:
        path = write_messages(work / name, msgs, version, storage)
        sandbox.check(lambda: read_bag(path, **kwargs))


def test_bag_resampling_past_the_limit_is_refused(sandbox: Sandbox) -> None:
    """rate_hz=1e12 over 70 ms would need 500 GiB of grid: refused, naming rate_hz."""
    with sandbox.case() as work:
        path = lay_out(work, written_bag(1, "sqlite3", "log.bag"))
        for rate in (1e9, 1e12, 1.7e308):
            with sandbox.untouched(), pytest.raises(DataError, match=ENV) as info:
                read_bag(path, rate_hz=rate, max_gap_s=10.0)
            assert info.value.field == "rate_hz"


# -- the cutting archive (collect.cutting.load_cuts) ---------------------------------------


def cutting_data() -> Any:
    """A small valid CuttingData: 3 cuts of 2 classes, made by hand (no simulation)."""
    from robomodel.collect.cutting import CuttingData
    from robomodel.envs.cutting import PROPERTY_NAMES

    rng = np.random.default_rng(0)
    return CuttingData(
        X=[rng.normal(size=(k, 2)) for k in (3, 4, 2)],
        U=[rng.normal(size=(k, 2)) for k in (3, 4, 2)],
        material=np.array([0, 1, 1]),
        setting=np.array([0, 1, 2]),
        split=np.array([0, 1, 2]),
        properties=rng.normal(size=(3, len(PROPERTY_NAMES))),
        params=rng.normal(size=(3, 4)),
        classes=("butter", "lemon"),
        note={"seed": 3},
    )


@cache
def cutting_files() -> tuple[dict[str, np.ndarray], bytes]:
    """The arrays and the JSON note of :func:`cutting_data`, as CuttingData.save writes them."""
    with tempfile.TemporaryDirectory() as tmp:
        path = cutting_data().save(Path(tmp) / "cuts.npz")
        with np.load(path, allow_pickle=False) as archive:
            arrays = {key: archive[key] for key in archive.files}
        return arrays, path.with_suffix(".json").read_bytes()


NOTES = st.one_of(
    st.just(None),  # no note
    st.sampled_from([b"", b"{", b"[]", b"\xff\xfe", b"null", b'"x"', b"1e999"]),
    st.just(deep_json(100_000).encode()),
    st.builds(lambda v: json.dumps({"seed": v}).encode(), HOSTILE_JSON),
)


@given(data=st.data(), note=NOTES)
def test_fuzz_cutting_archive(sandbox: Sandbox, data: st.DataObject, note: bytes | None) -> None:
    """load_cuts on a CuttingData.save archive with arrays made wrong, or its bytes mutated."""
    from robomodel.collect.cutting import load_cuts

    arrays, good_note = cutting_files()
    members = {f"{k}.npy": npy_of(v) for k, v in arrays.items()}
    for _ in range(data.draw(st.integers(0, 3))):
        name = data.draw(st.sampled_from(sorted(arrays)))
        if data.draw(st.booleans()):
            members.pop(f"{name}.npy", None)
        else:
            value = hostile_array(data.draw, arrays[name])
            members[f"{name}.npy"] = value if isinstance(value, bytes) else npy_of(value)
    blob = zip_members(list(members.items()), compress=data.draw(st.booleans()))
    if data.draw(st.booleans()):
        blob = data.draw(mutated(blob))
    with sandbox.case() as work:
        path = write_bytes(work, "cuts.npz", blob)
        if note is not None:
            write_bytes(work, "cuts.json", note if data.draw(st.booleans()) else good_note)
        with sandbox.untouched():
            try:
                back = load_cuts(path)
            except NAMED as exc:
                assert str(exc)
            else:
                assert all(np.isfinite(x).all() for x in [*back.X, *back.U])
                assert isinstance(back.note, dict)


# -- the split files (data.preprocess.load_split) ----------------------------------------


@given(data=st.data())
def test_fuzz_split_files(sandbox: Sandbox, data: st.DataObject) -> None:
    """load_split with one of its six .npy files replaced by a hostile one."""
    from robomodel.data.preprocess import load_split, save_split, split

    with sandbox.case() as work:
        rng = np.random.default_rng(0)
        save_split(split(rng.normal(size=(10, 2)), rng.normal(size=(10, 1))), work)
        name = data.draw(st.sampled_from(sorted(p.name for p in work.iterdir())))
        good = np.load(work / name, allow_pickle=False)
        kind = data.draw(st.sampled_from(["array", "bytes", "random"]))
        if kind == "array":
            value = hostile_array(data.draw, good)
            blob = value if isinstance(value, bytes) else npy_of(value)
        elif kind == "bytes":
            blob = data.draw(mutated(npy_of(good)))
        else:
            blob = data.draw(st.binary(max_size=200))
        write_bytes(work, name, blob)
        with sandbox.untouched():
            try:
                parts = load_split(work)
            except NAMED as exc:
                assert str(exc)
            else:
                for X, Y in parts.values():
                    assert X.dtype.kind == "f" and Y.dtype.kind == "f" and len(X) == len(Y)
                    assert np.isfinite(X).all() and np.isfinite(Y).all()


def test_split_file_with_a_forged_shape_is_refused_without_allocating(sandbox: Sandbox) -> None:
    """A 100-byte .npy claiming 10^12 x 7 doubles is refused before numpy allocates 56 TB."""
    from robomodel.data.preprocess import load_split, save_split, split

    with sandbox.case() as work:
        save_split(split(np.zeros((10, 2)), np.zeros((10, 1))), work)
        write_bytes(work, "X_train.npy", npy_bytes("<f8", (10**12, 7), bytes(64)))
        with sandbox.untouched(), pytest.raises(DataError, match="claims shape") as info:
            load_split(work)
        assert info.value.file == str(work / "X_train.npy")


# -- the bundled data sets (robomodel.datasets) -------------------------------------------


@pytest.fixture
def bundled(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> Iterator[Path]:
    """A stand-in for the package's data folder, with the loader's caches emptied around it."""
    import robomodel.datasets as ds

    folder = tmp_path / "in" / "bundled"
    folder.mkdir(parents=True)
    ds._recorded_digests.cache_clear()
    ds._load.cache_clear()
    monkeypatch.setattr(ds, "_files", lambda: folder)
    yield folder
    # The real files again for whoever loads next (the caches hold the stand-ins).
    ds._recorded_digests.cache_clear()
    ds._load.cache_clear()


SUMS_LINES = st.one_of(
    st.just("{digest}  BaxterDirectDynamics.mat"),
    st.just("{digest} *BaxterDirectDynamics.mat"),
    st.sampled_from(["", "   ", "{digest}", "nothex  BaxterDirectDynamics.mat", "0" * 64 + "  x"]),
    st.text(max_size=70),
)


@given(
    data=st.data(),
    lines=st.lists(SUMS_LINES, min_size=0, max_size=3),
    sums_bytes=st.one_of(st.none(), st.binary(max_size=80)),
    name=st.one_of(
        st.sampled_from(["baxter", "BAXTER", "kuka", ""]),
        st.text(max_size=5),
        st.integers(),
        st.none(),
        st.lists(st.integers(), max_size=1),
    ),
)
def test_fuzz_bundled_dataset_files(
    sandbox: Sandbox,
    bundled: Path,
    data: st.DataObject,
    lines: list[str],
    sums_bytes: bytes | None,
    name: Any,
) -> None:
    """load/checksum with a forged data folder: SHA256SUMS garbled, the .mat file hostile.

    When the digest listed matches the (hostile) file, the file is parsed, so the
    .mat reader's own checks are what stands between it and the caller.
    """
    from robomodel import datasets

    blob = data.draw(mutated_mat())
    digest = hashlib.sha256(blob).hexdigest()
    if data.draw(st.booleans()):
        digest = digest.upper()
    (bundled / "BaxterDirectDynamics.mat").write_bytes(blob)
    sums = "\n".join(line.replace("{digest}", digest) for line in lines).encode()
    (bundled / "SHA256SUMS").write_bytes(sums if sums_bytes is None else sums_bytes)
    try:
        for call in (lambda: datasets.load(name), lambda: datasets.checksum(name)):
            datasets._recorded_digests.cache_clear()
            datasets._load.cache_clear()
            with sandbox.untouched():
                try:
                    result = call()
                except NAMED as exc:
                    assert str(exc)
                else:
                    assert isinstance(result, str | TrajectorySet)
                    if isinstance(result, TrajectorySet):
                        assert_valid(result)
    finally:
        for p in bundled.iterdir():
            p.unlink()


# -- the command line: robomodel data import ----------------------------------------------


@given(
    data=st.data(),
    kind=st.sampled_from(["csv", "csv-random", "bag", "bag-random"]),
    out_name=st.sampled_from(["set.npz", "set.csv", "set.mat", "set.txt", "", "sub/set.npz"]),
    options=st.lists(
        st.one_of(
            st.tuples(
                st.just("--rate"), st.sampled_from(["100", "0", "-1", "nan", "inf", "1e999", "x"])
            ),
            st.tuples(st.just("--joints"), st.sampled_from(["shoulder", "a,a", ",", "x", "a,b"])),
            st.tuples(st.just("--topic"), st.sampled_from(["/joint_states", "/none", ""])),
            st.tuples(st.just("--robot"), st.text(max_size=4).filter(lambda s: "\x00" not in s)),
            st.tuples(
                st.just("--column"),
                st.sampled_from(
                    ["t=t", "q=q_shoulder;q_elbow", "q=", "=x", "x", "bogus=t", "t=a;b"]
                ),
            ),
        ),
        max_size=3,
    ),
)
def test_fuzz_cli_data_import(
    sandbox: Sandbox, data: st.DataObject, kind: str, out_name: str, options: list
) -> None:
    """The whole path of ``robomodel data import``: one line of error and exit 1, or a file.

    Only the output folder may change, and no exception but typer's exit escapes.
    """
    from typer.testing import CliRunner

    from robomodel.cli import app

    with sandbox.case() as work:
        if kind == "csv":
            source = write_bytes(work, "log.csv", data.draw(mutated_csv()))
        elif kind == "csv-random":
            source = write_bytes(work, "log.csv", data.draw(st.binary(max_size=200)))
        elif kind == "bag":
            files = dict(written_bag(1, "sqlite3", "log.bag"))
            files["log.bag"] = data.draw(mutated(files["log.bag"]))
            source = lay_out(work, files)
        else:
            source = write_bytes(work, "log.bag", data.draw(st.binary(max_size=200)))
        out = sandbox.out / out_name
        args = ["data", "import", str(source), "--out", str(out)]
        args += [item for option in options for item in option]
        with sandbox.untouched():
            result = CliRunner().invoke(app, args)
        assert result.exception is None or isinstance(result.exception, SystemExit), (
            result.exception
        )
        assert "Traceback" not in result.output
        if result.exit_code == 0:
            assert out.is_file()
            if out.suffix == ".npz":
                assert_valid(read_npz(out))
        else:
            assert result.exit_code in (1, 2) and result.output.strip()
        shutil.rmtree(sandbox.out)
        sandbox.out.mkdir()


# -- dispatch by suffix (robomodel.data.read) ----------------------------------------------


@given(
    data=st.data(),
    suffix=st.sampled_from(
        [*(".mat", ".MAT", ".csv", ".Csv", ".npz", ".bag", ".db3", ".mcap"), ".txt", "", ".yaml"]
    ),
    kwargs=st.fixed_dictionaries(
        {},
        optional={
            "rate_hz": st.one_of(st.none(), HOSTILE_RATE),
            "topic": st.sampled_from([None, "/joint_states"]),
            "robot": st.sampled_from([None, "arm"]),
        },
    ),
)
def test_fuzz_read_dispatch(
    sandbox: Sandbox, data: st.DataObject, suffix: str, kwargs: dict
) -> None:
    """read() on any suffix, with content of any format and options that may not apply."""
    content = data.draw(
        st.one_of(
            st.binary(max_size=200),
            st.sampled_from(
                [
                    written("csv"),
                    written("npz"),
                    savemat_bytes({"traj1": chained_rows()}, compress=False),
                    written_bag(1, "sqlite3", "log.bag")["log.bag"],
                ]
            ),
        )
    )
    with sandbox.case() as work:
        path = write_bytes(work, f"log{suffix}", content)
        sandbox.check(lambda: read(path, **kwargs))


def test_read_refuses_options_the_reader_does_not_take(sandbox: Sandbox) -> None:
    """rate_hz on a .npz (which stores its time) was a raw TypeError: now a ConfigError."""
    with sandbox.case() as work:
        path = write_bytes(work, "set.npz", written("npz"))
        with pytest.raises(ConfigError, match="rate_hz"):
            read(path, rate_hz=100.0)
        assert len(read(path, rate_hz=None)) == 1  # None: not given


# -- what the fuzzing found, one named test each ---------------------------------------


def npz_with_header(folder: Path, header: Any) -> Path:
    """A valid archive of :func:`small_set` whose ``__header__`` is replaced."""
    _, arrays = npz_contents()
    members = [(f"{k}.npy", npy_of(v)) for k, v in arrays.items()]
    raw = header if isinstance(header, str) else json.dumps(header)
    members.append(("__header__.npy", npy_of(np.array(raw))))
    return write_bytes(folder, "set.npz", zip_members(members, compress=False))


def test_npz_header_nested_too_deep_is_named(sandbox: Sandbox) -> None:
    """Was a RecursionError out of json.loads."""
    with sandbox.case() as work:
        path = npz_with_header(work, deep_json(100_000))
        with pytest.raises(DataError, match="nested too deeply") as info:
            read_npz(path)
        assert info.value.field == "__header__"


def test_npz_header_array_list_of_non_strings_is_named(sandbox: Sandbox) -> None:
    """Was a TypeError (unhashable list) while checking the header's array names."""
    header, _ = npz_contents()
    header["trajectories"][0]["arrays"] = [["t"], "q", "dq", "tau"]
    with sandbox.case() as work:
        with pytest.raises(DataError, match="'arrays'") as info:
            read_npz(npz_with_header(work, header))
        assert info.value.field == "__header__"


@pytest.mark.parametrize("rate", [10**400, True, -(10**400)])
def test_rate_past_float_or_a_bool_is_named(sandbox: Sandbox, rate: Any) -> None:
    """10**400 was an OverflowError; True was read silently as 1 Hz."""
    with sandbox.case() as work:
        mat = write_bytes(work, "a.mat", savemat_bytes({"t": chained_rows()}, compress=False))
        csv_path = write_bytes(work, "a.csv", written("csv"))
        for call in (
            lambda: read_mat_transitions(mat, rate_hz=rate),
            lambda: read_csv(csv_path, rate_hz=rate),
            lambda: read_bag(lay_out(work, written_bag(1, "sqlite3", "log.bag")), rate_hz=rate),
            lambda: read_bag(work / "log.bag", max_gap_s=rate),
        ):
            with pytest.raises(DataError) as info:
                call()
            assert info.value.field in ("rate_hz", "max_gap_s")


@pytest.mark.parametrize("columns", [{"q": None}, {"q": 3}, {"dq": {"a": 1}}, ["t"], "t"])
def test_csv_column_map_of_the_wrong_type_is_named(sandbox: Sandbox, columns: Any) -> None:
    """{"q": None} was a TypeError (None is not iterable)."""
    with sandbox.case() as work:
        path = write_bytes(work, "a.csv", written("csv"))
        with pytest.raises(DataError) as info:
            read_csv(path, columns=columns)
        assert info.value.file == str(path) and info.value.field in ("q", "dq", "columns")


def test_cutting_archive_that_is_not_one_is_named(sandbox: Sandbox) -> None:
    """An empty file was an EOFError out of np.load; str arrays were TypeErrors."""
    from robomodel.collect.cutting import load_cuts

    arrays, _ = cutting_files()
    with sandbox.case() as work:
        empty = write_bytes(work, "empty.npz", b"")
        with pytest.raises(DataError) as info:
            load_cuts(empty)
        assert info.value.file == str(empty)
        for name in ("offsets", "X", "classes", "material"):
            bad = dict(arrays)
            bad[name] = np.arange(2) if name == "classes" else np.array(["a", "b"])
            members = [(f"{k}.npy", npy_of(v)) for k, v in bad.items()]
            path = write_bytes(work, f"{name}.npz", zip_members(members, compress=True))
            with pytest.raises(DataError) as info:
                load_cuts(path)
            assert info.value.field == name


@pytest.mark.parametrize("note", [b"\xff", b"{", b"[1, 2]", deep_json(50_000).encode()])
def test_cutting_note_that_is_not_a_json_object_is_named(sandbox: Sandbox, note: bytes) -> None:
    """A non-UTF-8, broken, non-object or deep note was a raw decode or recursion error."""
    from robomodel.collect.cutting import load_cuts

    with sandbox.case() as work:
        path = cutting_data().save(work / "cuts.npz")
        write_bytes(work, "cuts.json", note)
        with sandbox.untouched(), pytest.raises(DataError, match="note") as info:
            load_cuts(path)
        assert info.value.file == str(work / "cuts.json")


def test_split_file_with_nan_or_one_dimension_is_named(sandbox: Sandbox) -> None:
    """A NaN in a split file was read silently; a 3-D one was returned as it was."""
    from robomodel.data.preprocess import load_split, save_split, split

    with sandbox.case() as work:
        save_split(split(np.zeros((10, 2)), np.zeros((10, 1))), work)
        x = np.load(work / "X_train.npy")
        x[1, 0] = np.nan
        write_bytes(work, "X_train.npy", npy_of(x))
        with pytest.raises(DataError, match="non-finite") as info:
            load_split(work)
        assert info.value.row == 1 and info.value.file == str(work / "X_train.npy")
        write_bytes(work, "X_train.npy", npy_of(np.zeros((7, 2, 1))))
        with pytest.raises(DataError, match="2-D"):
            load_split(work)


def test_dataset_checksum_of_an_unhashable_name_and_a_garbled_sums_file(
    sandbox: Sandbox, bundled: Path
) -> None:
    """checksum([]) was a TypeError; a non-UTF-8 SHA256SUMS a UnicodeDecodeError."""
    from robomodel import datasets

    with pytest.raises(DataError, match="unknown dataset"):
        datasets.checksum([])  # type: ignore[arg-type]
    (bundled / "SHA256SUMS").write_bytes(b"\xff\xfe not text")
    with pytest.raises(DataError, match="checksum file") as info:
        datasets.checksum("BAXTER")
    assert info.value.file == str(bundled / "SHA256SUMS")
    datasets._recorded_digests.cache_clear()
    (bundled / "SHA256SUMS").write_text("z" * 64 + "  BaxterDirectDynamics.mat\n")
    with pytest.raises(DataError, match="malformed checksum line"):
        datasets.checksum("baxter")
    datasets._recorded_digests.cache_clear()
    (bundled / "SHA256SUMS").write_text("")  # was a KeyError for "BAXTER" (upper case)
    with pytest.raises(DataError, match="no recorded SHA-256"):
        datasets.checksum("BAXTER")


def test_writing_onto_a_folder_is_named(sandbox: Sandbox) -> None:
    """A folder where the file goes was a raw IsADirectoryError out of os.replace."""
    from robomodel.data.io import write

    target = sandbox.out / "set.npz"
    target.mkdir()
    for path in (target, sandbox.out / "set.csv" / "x.csv"):
        if path.suffix == ".csv":
            (sandbox.out / "set.csv").write_text("a file, not a folder")
        with pytest.raises(DataError, match="cannot") as info:
            write(small_set(), path)
        assert info.value.file == str(path)
    assert sorted(p.name for p in sandbox.out.iterdir()) == ["set.csv", "set.npz"]

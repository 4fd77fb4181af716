"""Tests of robomodel.archive: .npz archives from strangers, read within bounds.

Hostile archives (a zip bomb, a header that lies about its shape, objects that
need pickle, duplicate or encrypted members) are refused with a DataError that
names the file and, where one array is at fault, the array; the inflation limit
is documented, named in the message and raised through ROBOMODEL_MAX_INFLATE_MB.
"""

from __future__ import annotations

import io
import struct
import tracemalloc
import zipfile
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from robomodel.archive import DEFAULT_INFLATE_MB, inflate_limit, read_npz
from robomodel.errors import ConfigError, DataError

ENV = "ROBOMODEL_MAX_INFLATE_MB"
# zipfile warns when a test writes a member twice: that is the point.
pytestmark = pytest.mark.filterwarnings("ignore:Duplicate name:UserWarning")


@pytest.fixture(autouse=True)
def _default_limit(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.delenv(ENV, raising=False)


def npy(array: np.ndarray) -> bytes:
    buf = io.BytesIO()
    np.lib.format.write_array(buf, array, allow_pickle=False)
    return buf.getvalue()


def forged_npy(descr: object, shape: tuple[int, ...], payload: bytes = b"") -> bytes:
    """A .npy member whose header says what it likes."""
    header = repr({"descr": descr, "fortran_order": False, "shape": shape})
    header += " " * (63 - (len(header) + 10) % 64) + "\n"
    return b"\x93NUMPY\x01\x00" + struct.pack("<H", len(header)) + header.encode() + payload


def write_zip(path: Path, members: list[tuple[str, bytes]], *, compress: bool = False) -> Path:
    method = zipfile.ZIP_DEFLATED if compress else zipfile.ZIP_STORED
    with zipfile.ZipFile(path, "w", method) as archive:
        for name, payload in members:
            archive.writestr(name, payload)
    return path


def test_reads_what_numpy_writes(tmp_path: Path) -> None:
    arrays = {
        "x": np.arange(6.0).reshape(2, 3),
        "i": np.arange(4, dtype=np.int32),
        "b": np.array([True, False]),
        "s": np.array("a header"),
        "c": np.array([1 + 2j]),
        "f": np.asfortranarray(np.ones((3, 2))),
        "e": np.zeros((0, 7)),
    }
    for save in (np.savez, np.savez_compressed):
        path = tmp_path / f"{save.__name__}.npz"
        save(path, **arrays)
        back = read_npz(path)
        assert sorted(back) == sorted(arrays)
        for name, value in arrays.items():
            assert back[name].dtype == value.dtype and np.array_equal(back[name], value)


def test_zip_bomb_past_the_limit_names_the_limit_and_the_variable(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    path = tmp_path / "bomb.npz"
    np.savez_compressed(path, x=np.zeros(3 * 2**20 // 8))  # 3 MiB of zeros
    assert path.stat().st_size < 20_000
    monkeypatch.setenv(ENV, "1")
    with pytest.raises(DataError, match=rf"3 MiB, past the limit of 1 MiB.*{ENV}") as info:
        read_npz(path)
    assert info.value.file == str(path)
    monkeypatch.setenv(ENV, "4")  # the user trusts the file: raising the limit reads it
    assert read_npz(path)["x"].shape == (3 * 2**20 // 8,)
    monkeypatch.delenv(ENV)
    assert np.array_equal(read_npz(path)["x"], np.zeros(3 * 2**20 // 8))  # within 512 MiB


def test_max_bytes_overrides_the_limit(tmp_path: Path) -> None:
    path = tmp_path / "a.npz"
    np.savez(path, x=np.zeros(1000))
    with pytest.raises(DataError, match="past the limit"):
        read_npz(path, max_bytes=1000)
    assert read_npz(path, max_bytes=10_000)["x"].size == 1000


@pytest.mark.parametrize("value", ["", "0", "-5", "nan", "inf", "1e999", "lots", "0x10"])
def test_a_bad_limit_is_a_config_error_naming_the_variable(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, value: str
) -> None:
    path = tmp_path / "a.npz"
    np.savez(path, x=np.zeros(3))
    monkeypatch.setenv(ENV, value)
    with pytest.raises(ConfigError, match=ENV):
        read_npz(path)


def test_the_limit_defaults_to_512_mib_and_takes_fractions(monkeypatch) -> None:
    assert inflate_limit() == DEFAULT_INFLATE_MB * 2**20 == 512 * 2**20
    monkeypatch.setenv(ENV, "0.5")
    assert inflate_limit() == 2**19


def test_forged_shape_is_refused_without_allocating(tmp_path: Path) -> None:
    """A header claiming 2 GiB over 80 bytes of data is refused before numpy allocates it."""
    path = write_zip(tmp_path / "forged.npz", [("q.npy", forged_npy("<f8", (2**28,), bytes(80)))])
    tracemalloc.start()
    try:
        with pytest.raises(DataError, match=r"claims shape \(268435456,\)") as info:
            read_npz(path)
        _, peak = tracemalloc.get_traced_memory()
    finally:
        tracemalloc.stop()
    assert peak < 50 * 2**20
    assert info.value.file == str(path) and info.value.field == "q"


@pytest.mark.parametrize("shape", [(-1,), (10**12, 7), (2**62, 2**62)])
def test_impossible_shapes_are_refused(tmp_path: Path, shape: tuple[int, ...]) -> None:
    path = write_zip(tmp_path / "forged.npz", [("q.npy", forged_npy("<f8", shape, bytes(16)))])
    with pytest.raises(DataError, match="claims shape") as info:
        read_npz(path)
    assert info.value.field == "q"


@pytest.mark.parametrize(
    "descr",
    ["|O", [("a", "|O")], [("x", "<f8"), ("y", "<i4")], "<M8[s]"],
    ids=["object", "object-field", "record", "datetime"],
)
def test_objects_and_records_are_refused(tmp_path: Path, descr: object) -> None:
    """Objects need pickle (code); records and dates are not data robomodel reads."""
    path = write_zip(tmp_path / "obj.npz", [("meta.npy", forged_npy(descr, (1,), bytes(16)))])
    with pytest.raises(DataError, match="cannot be read safely") as info:
        read_npz(path)
    assert info.value.field == "meta"


def test_object_array_saved_by_numpy_is_refused(tmp_path: Path) -> None:
    path = tmp_path / "pickled.npz"
    np.savez(path, meta=np.array([{"a": 1}], dtype=object), allow_pickle=True)
    with pytest.raises(DataError, match="object") as info:
        read_npz(path)
    assert info.value.field == "meta"


def test_duplicate_members_are_refused(tmp_path: Path) -> None:
    path = write_zip(
        tmp_path / "dupe.npz", [("x.npy", npy(np.zeros(2))), ("x.npy", npy(np.ones(2)))]
    )
    with pytest.raises(DataError, match="twice") as info:
        read_npz(path)
    assert info.value.field == "x"
    path = write_zip(tmp_path / "alias.npz", [("x.npy", npy(np.zeros(2))), ("x", npy(np.ones(2)))])
    with pytest.raises(DataError, match="twice"):
        read_npz(path)


def _patch(data: bytes, signature: bytes, offset: int, value: bytes) -> bytes:
    """Set ``value`` at ``offset`` of every record that starts with ``signature``."""
    out = bytearray(data)
    start = out.find(signature)
    while start >= 0:
        out[start + offset : start + offset + len(value)] = value
        start = out.find(signature, start + 1)
    return bytes(out)


def test_encrypted_member_is_refused(tmp_path: Path) -> None:
    data = write_zip(tmp_path / "a.npz", [("x.npy", npy(np.zeros(4)))]).read_bytes()
    data = _patch(data, b"PK\x03\x04", 6, b"\x01\x00")  # general purpose flag: encrypted
    data = _patch(data, b"PK\x01\x02", 8, b"\x01\x00")
    path = tmp_path / "encrypted.npz"
    path.write_bytes(data)
    with pytest.raises(DataError, match="encrypted") as info:
        read_npz(path)
    assert info.value.file == str(path) and info.value.field == "x"


@pytest.mark.parametrize("method", [1, 6, 99])  # shrunk, imploded, AES: not supported
def test_unsupported_compression_is_refused(tmp_path: Path, method: int) -> None:
    data = write_zip(tmp_path / "a.npz", [("x.npy", npy(np.zeros(4)))]).read_bytes()
    data = _patch(data, b"PK\x03\x04", 8, struct.pack("<H", method))
    data = _patch(data, b"PK\x01\x02", 10, struct.pack("<H", method))
    path = tmp_path / "garbled.npz"
    path.write_bytes(data)
    with pytest.raises(DataError, match=r"compression|corrupt|readable") as info:
        read_npz(path)
    assert info.value.file == str(path)


def test_a_central_directory_that_understates_sizes_is_caught(tmp_path: Path) -> None:
    """A member claiming 100 bytes but inflating to 80 kB: numpy reads no more than claimed."""
    data = write_zip(tmp_path / "a.npz", [("x.npy", npy(np.zeros(10_000)))], compress=True)
    data = _patch(data.read_bytes(), b"PK\x01\x02", 24, struct.pack("<I", 100))
    data = _patch(data, b"PK\x03\x04", 22, struct.pack("<I", 100))
    path = tmp_path / "liar.npz"
    path.write_bytes(data)
    with pytest.raises(DataError) as info:
        read_npz(path)
    assert info.value.file == str(path)


@pytest.mark.parametrize(
    "content",
    [b"", b"PK", b"PK\x03\x04" + bytes(40), b"\x93NUMPY\x01\x00", b"not a zip at all"],
)
def test_not_an_archive(tmp_path: Path, content: bytes) -> None:
    path = tmp_path / "x.npz"
    path.write_bytes(content)
    with pytest.raises(DataError, match="npz") as info:
        read_npz(path)
    assert info.value.file == str(path)


def test_missing_file_and_folder(tmp_path: Path) -> None:
    with pytest.raises(DataError) as info:
        read_npz(tmp_path / "missing.npz")
    assert info.value.file == str(tmp_path / "missing.npz")
    with pytest.raises(DataError):
        read_npz(tmp_path)


def test_a_garbled_header_is_a_data_error(tmp_path: Path) -> None:
    """numpy's header tokenizer raises TokenError (not ValueError) on an unclosed bracket."""
    good = npy(np.zeros(2))
    bad = good.replace(b"(2,)", b"(2,(")
    path = write_zip(tmp_path / "h.npz", [("x.npy", bad)])
    with pytest.raises(DataError) as info:
        read_npz(path)
    assert info.value.field == "x"


@st.composite
def mutated_archive(draw: st.DrawFn) -> bytes:
    """A small archive of numpy's writer, with up to three bytes changed or a cut."""
    buf = io.BytesIO()
    save = draw(st.sampled_from([np.savez, np.savez_compressed]))
    save(buf, q=np.arange(12.0).reshape(4, 3), name=np.array("x"), n=np.arange(3))
    data = bytearray(buf.getvalue())
    for _ in range(draw(st.integers(1, 3))):
        pos = draw(st.integers(0, len(data) - 1))
        if draw(st.booleans()):
            data[pos] = draw(st.integers(0, 255))
        else:
            del data[pos:]
            break
    return bytes(data)


@given(data=st.one_of(mutated_archive(), st.binary(max_size=300).map(lambda b: b"PK\x03\x04" + b)))
def test_fuzz_archive_bytes(tmp_path: Path, data: bytes) -> None:
    """Mutated and random archives: a dict of arrays or a DataError, nothing else."""
    path = tmp_path / "fuzz.npz"
    path.write_bytes(data)
    try:
        arrays = read_npz(path)
    except DataError as exc:
        assert exc.file == str(path)
    else:
        assert all(isinstance(v, np.ndarray) and v.dtype.kind in "biufcUS" for v in arrays.values())
    assert [p.name for p in tmp_path.iterdir()] == ["fuzz.npz"]


@given(value=st.text(max_size=12))
def test_fuzz_limit_values(monkeypatch: pytest.MonkeyPatch, value: str) -> None:
    """Any value of the variable gives a limit >= 0 bytes or a ConfigError naming it."""
    if "\x00" in value:
        return  # the environment cannot hold NUL
    monkeypatch.setenv(ENV, value)
    try:
        limit = inflate_limit()
    except ConfigError as exc:
        assert ENV in str(exc)
    else:
        assert isinstance(limit, int) and limit >= 0

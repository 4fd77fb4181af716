"""Reading ``.npz`` archives from strangers: no pickle, bounded memory, named errors.

``np.load`` alone trusts an archive's sizes: a few megabytes of deflated zeros
inflate to gigabytes, and a forged ``.npy`` header claiming a shape of
10^12 elements is allocated before the read fails. :func:`read_npz` checks,
before inflating anything, that

* the archive is a zip whose members are ``.npy`` arrays of plain numeric,
  boolean or string dtype (never objects, so never pickle);
* the members' inflated sizes sum to at most :func:`inflate_limit` bytes
  (512 MiB unless ``max_bytes`` or the environment variable
  ``ROBOMODEL_MAX_INFLATE_MB`` says otherwise);
* each array's header (shape times item size) agrees with its member's size.

Every failure is a :class:`~robomodel.errors.DataError` naming the file and,
where it is one array's fault, the array.
"""

from __future__ import annotations

import os
import struct
import tokenize
import zipfile
import zlib
from pathlib import Path

import numpy as np

from robomodel.errors import ConfigError, DataError

__all__ = ["DEFAULT_INFLATE_MB", "inflate_limit", "read_npz"]

DEFAULT_INFLATE_MB = 512
_ENV = "ROBOMODEL_MAX_INFLATE_MB"
_KINDS = "biufcUS"  # bool, integers, floats, complex, strings: nothing that needs pickle
# What zipfile and numpy raise on a corrupt archive (RuntimeError: an encrypted member;
# NotImplementedError: a garbled compression method; TokenError and SyntaxError, e.g.
# IndentationError: numpy's tokenizer on a garbled .npy header).
_ZIP_ERRORS = (
    ValueError,
    SyntaxError,
    tokenize.TokenError,
    OSError,
    EOFError,
    RuntimeError,
    zipfile.BadZipFile,
    zlib.error,
    struct.error,
    NotImplementedError,
)


def inflate_limit() -> int:
    """Bytes an archive may inflate to: ``ROBOMODEL_MAX_INFLATE_MB`` MiB, else 512 MiB."""
    raw = os.environ.get(_ENV)
    if raw is None:
        return DEFAULT_INFLATE_MB * 2**20
    try:
        mb = float(raw)
    except ValueError:
        mb = float("nan")
    if not mb > 0 or mb == float("inf"):
        raise ConfigError(f"{_ENV}={raw!r} is not a positive number of megabytes")
    return int(mb * 2**20)


def _array_header(fh: zipfile.ZipExtFile) -> tuple[tuple[int, ...], np.dtype]:
    version = np.lib.format.read_magic(fh)
    if version == (1, 0):
        shape, _, dtype = np.lib.format.read_array_header_1_0(fh)
    elif version == (2, 0):
        shape, _, dtype = np.lib.format.read_array_header_2_0(fh)
    else:
        raise ValueError(f".npy format version {version} is not supported")
    return shape, dtype


def read_npz(
    path: str | os.PathLike[str], *, max_bytes: int | None = None
) -> dict[str, np.ndarray]:
    """Every array of the ``.npz`` archive at ``path``, by name, within the bounds above.

    Raises
    ------
    DataError
        If the file is not a zip of ``.npy`` arrays, would inflate past the
        limit, holds an array of objects or a header that disagrees with its
        data, or is truncated or corrupt.
    """
    p = Path(path)
    limit = inflate_limit() if max_bytes is None else max_bytes
    arrays: dict[str, np.ndarray] = {}
    try:
        with zipfile.ZipFile(p) as archive:
            members = archive.infolist()
            total = sum(m.file_size for m in members)
            if total > limit:
                raise DataError(
                    f"the archive would inflate to {total / 2**20:.0f} MiB, past the limit of "
                    f"{limit / 2**20:.0f} MiB (raise it with {_ENV} if the file is trusted)",
                    file=p,
                )
            for member in members:
                name = member.filename.removesuffix(".npy")
                if name in arrays:
                    raise DataError("the archive holds this array twice", file=p, field=name)
                arrays[name] = _read_member(archive, member, p, name)
    except DataError:
        raise
    except _ZIP_ERRORS as exc:
        raise DataError(
            f"not a readable .npz archive (truncated or corrupt?): {type(exc).__name__}: {exc}",
            file=p,
        ) from exc
    return arrays


def _read_member(
    archive: zipfile.ZipFile, member: zipfile.ZipInfo, p: Path, name: str
) -> np.ndarray:
    try:
        with archive.open(member) as fh:
            shape, dtype = _array_header(fh)
            if dtype.kind not in _KINDS or dtype.fields is not None:
                raise DataError(
                    f"an array of dtype {dtype} cannot be read safely", file=p, field=name
                )
            claimed = int(np.prod(shape, dtype=object)) * dtype.itemsize
            if any(s < 0 for s in shape) or claimed > member.file_size:
                raise DataError(
                    f"the array claims shape {shape} of {dtype}, more than its "
                    f"{member.file_size} bytes hold",
                    file=p,
                    field=name,
                )
        with archive.open(member) as fh:
            return np.lib.format.read_array(fh, allow_pickle=False)
    except DataError:
        raise
    except _ZIP_ERRORS as exc:
        raise DataError(
            f"cannot read the array (corrupt archive?): {type(exc).__name__}: {exc}",
            file=p,
            field=name,
        ) from exc

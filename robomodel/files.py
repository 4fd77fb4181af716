"""Writing a file atomically: readers see the old file or the new one, never half of one.

:func:`atomic_write` writes to a fresh temporary file beside the target and
renames it into place. The temporary file is created exclusively with mode
0o666, so the user's umask sets its permissions exactly as ``open`` would
(``tempfile.mkstemp`` would make it 0600, readable by its owner only, and
reading the umask means setting it, which races with other threads); a file
or symlink planted under its name cannot redirect the write, and the rename
replaces the target itself, never what a symlink there points to.
"""

from __future__ import annotations

import os
import secrets
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import IO, Any

__all__ = ["GENERATED_END", "atomic_write", "replace_generated", "table_command"]

GENERATED_END = "<!-- end of the generated table -->"


@contextmanager
def atomic_write(path: str | os.PathLike[str], *, binary: bool = True) -> Iterator[IO[Any]]:
    """A handle on a temporary file that becomes ``path`` when the block ends without error.

    The parent folder is created if need be. On any error the temporary file
    is removed and the error (an ``OSError`` for a full disk, a folder in the
    way, no permission) propagates for the caller to name.
    """
    target = Path(path)
    target.parent.mkdir(parents=True, exist_ok=True)
    tmp = target.with_name(f".{target.name}.{secrets.token_hex(6)}.tmp")
    fd = os.open(tmp, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o666)
    try:
        fh = os.fdopen(fd, "wb") if binary else os.fdopen(fd, "w", encoding="utf-8", newline="")
        with fh:
            yield fh
            fh.flush()
            os.fsync(fh.fileno())
        os.replace(tmp, target)
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise


def replace_generated(path: str | os.PathLike[str], begin: str, table: str) -> None:
    """Put ``table`` between the ``begin`` marker and :data:`GENERATED_END` of the Markdown
    file ``path`` (a page of the docs that a registry generates), keeping the rest."""
    from robomodel.errors import ConfigError

    text = Path(path).read_text(encoding="utf-8")
    head, found, rest = text.partition(begin)
    _, end, tail = rest.partition(GENERATED_END)
    if not found or not end:
        raise ConfigError(f"{path}: no generated-table markers ({begin} ... {GENERATED_END})")
    with atomic_write(path, binary=False) as fh:
        fh.write(f"{head}{begin}\n{table}{GENERATED_END}{tail}")


def table_command(argv: list[str], update: Callable[[str], None], table: Callable[[], str]) -> None:
    """A registry's ``python -m MODULE``: print its table, or ``--update FILE`` rewrites it."""
    if argv[:1] == ["--update"] and len(argv) == 2:
        update(argv[1])
    else:
        print(table(), end="")

"""Atomic writes: all or nothing, permissions as the umask says, symlinks replaced."""

from __future__ import annotations

import os

import pytest

from robomodel.files import atomic_write


@pytest.mark.parametrize("umask", [0o022, 0o077])
def test_the_file_is_as_readable_as_the_umask_says(tmp_path, umask):
    before = os.umask(umask)
    try:
        with atomic_write(tmp_path / "sub" / "f.bin") as fh:
            fh.write(b"data")
    finally:
        os.umask(before)
    assert (tmp_path / "sub" / "f.bin").stat().st_mode & 0o777 == 0o666 & ~umask


def test_a_failed_write_leaves_the_old_file_and_no_temporary(tmp_path):
    target = tmp_path / "f.txt"
    target.write_text("old")
    with pytest.raises(RuntimeError), atomic_write(target, binary=False) as fh:
        fh.write("half")
        raise RuntimeError("disk gone")
    assert target.read_text() == "old"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["f.txt"]


def test_a_symlink_at_the_target_is_replaced_not_followed(tmp_path):
    outside = tmp_path / "outside.txt"
    outside.write_text("keep")
    link = tmp_path / "out" / "report.html"
    link.parent.mkdir()
    link.symlink_to(outside)
    with atomic_write(link, binary=False) as fh:
        fh.write("page")
    assert not link.is_symlink() and link.read_text() == "page"
    assert outside.read_text() == "keep"

"""Atomic writes: whole or not at all, with the mode a plain open() would give."""

import os

import pytest

from apes_common.files import write_atomic


def test_write_atomic_replaces_whole_and_leaves_no_temporary(tmp_path):
    p = write_atomic(tmp_path / "a.json", "one")
    assert p.read_text() == "one"
    write_atomic(p, b"two")
    assert p.read_bytes() == b"two" and sorted(x.name for x in tmp_path.iterdir()) == ["a.json"]
    mask = os.umask(0)
    os.umask(mask)
    assert p.stat().st_mode & 0o777 == 0o666 & ~mask


def test_a_failed_write_keeps_the_old_file(tmp_path):
    p = write_atomic(tmp_path / "a.txt", "old")
    with pytest.raises(TypeError):
        write_atomic(p, 12345)  # not bytes
    assert p.read_text() == "old" and sorted(x.name for x in tmp_path.iterdir()) == ["a.txt"]

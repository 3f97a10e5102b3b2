"""dep_core/io/atomic.py beyond tests/test_export.py's atomicity checks: the words of each
write failure, durability (the file and its folder are fsynced), permissions and text mode."""
from __future__ import annotations

import errno
import os
import stat
from pathlib import Path

import pytest

from dep_core.io import atomic
from dep_core.io.atomic import ExportError, atomic_open, atomic_write, write_group


@pytest.mark.parametrize("code, words", [
    (errno.ENOENT, "cannot write: the folder '/d/out' does not exist"),
    (errno.ENOTDIR, "cannot write: '/d/out' is not a folder"),
    (errno.EACCES, "cannot write: permission denied"),
    (errno.EPERM, "cannot write: permission denied"),
    (errno.EROFS, "cannot write: read-only file system"),
    (errno.ENOSPC, "cannot write: no space left on device"),
    (errno.EDQUOT, "cannot write: disk quota exceeded"),
    (errno.EISDIR, "cannot write: it is a folder"),
    (errno.EIO, "cannot write: Input/output error"),
])
def test_each_failure_is_said_in_words(code, words):
    err = OSError(code, os.strerror(code))
    assert atomic._describe(err, Path("/d/out/a.csv")) == words


def test_a_failure_without_strerror_is_still_said():
    assert atomic._describe(OSError("odd"), Path("/d/a.csv")) == "cannot write: odd"


def test_export_error_names_the_file_then_the_problem(tmp_path):
    err = ExportError(tmp_path / "a.csv", "cannot write: x")
    assert (err.path, err.problem) == (str(tmp_path / "a.csv"), "cannot write: x")
    assert str(err) == f"{tmp_path / 'a.csv'}: cannot write: x"


def test_umask_is_the_process_umask():
    old = os.umask(0o027)
    try:
        assert atomic._umask() == 0o027
    finally:
        os.umask(old)
    assert atomic._umask() == old


def test_a_written_file_gets_the_permissions_of_a_plain_open(tmp_path):
    old = os.umask(0o027)
    try:
        atomic_write(tmp_path / "a.bin", lambda fh: fh.write(b"x"))
    finally:
        os.umask(old)
    assert stat.S_IMODE((tmp_path / "a.bin").stat().st_mode) == 0o640


@pytest.fixture
def fsynced(monkeypatch):
    """The kinds ('file' or 'folder') of what os.fsync was called on, in order."""
    seen, real = [], os.fsync

    def record(fd):
        seen.append("folder" if stat.S_ISDIR(os.fstat(fd).st_mode) else "file")
        return real(fd)

    monkeypatch.setattr(atomic.os, "fsync", record)
    return seen


def test_the_file_then_its_folder_are_fsynced(tmp_path, fsynced):
    atomic_write(tmp_path / "a.txt", lambda fh: fh.write("x"), mode="w")
    assert fsynced == ["file", "folder"]
    fsynced.clear()
    with atomic_open(tmp_path / "b.txt") as fh:
        fh.write("y")
    assert fsynced == ["file", "folder"]
    fsynced.clear()
    write_group([(tmp_path / "c.csv", lambda fh: fh.write("1"), "w"),
                 (tmp_path / "c.json", lambda fh: fh.write("{}"), "w")])
    assert fsynced == ["file", "file", "folder"]          # one folder, synced once


def test_a_folder_that_cannot_be_synced_is_no_error(tmp_path, monkeypatch):
    def refuse(fd):
        if stat.S_ISDIR(os.fstat(fd).st_mode):
            raise OSError(errno.EINVAL, "not on this file system")

    monkeypatch.setattr(atomic.os, "fsync", refuse)
    assert atomic_write(tmp_path / "a.txt", lambda fh: fh.write("x"), mode="w").read_text() == "x"


def test_text_mode_is_utf8_with_lf(tmp_path):
    p = atomic_write(tmp_path / "t.txt", lambda fh: fh.write("δ = 1\nε\n"), mode="w")
    assert p.read_bytes() == "δ = 1\nε\n".encode()
    with atomic_open(tmp_path / "u.txt", "w") as fh:
        fh.write("δ\n")
    assert (tmp_path / "u.txt").read_bytes() == "δ\n".encode()


def test_write_group_returns_the_paths_in_order_and_leaves_no_temporary(tmp_path):
    got = write_group([(tmp_path / "b.csv", lambda fh: fh.write(b"1"), "wb"),
                       (str(tmp_path / "a.json"), lambda fh: fh.write("{}"), "w")])
    assert got == [tmp_path / "b.csv", tmp_path / "a.json"]
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a.json", "b.csv"]


def test_a_failing_second_file_leaves_neither(tmp_path):
    def boom(fh):
        raise RuntimeError("bug in the writer")

    with pytest.raises(RuntimeError, match="bug in the writer"):
        write_group([(tmp_path / "a.csv", lambda fh: fh.write("1"), "w"),
                     (tmp_path / "a.json", boom, "w")])
    assert list(tmp_path.iterdir()) == []


def test_a_folder_in_place_of_the_file_is_said(tmp_path):
    with pytest.raises(ExportError) as err:
        atomic_write(tmp_path, lambda fh: fh.write(b"x"))
    assert str(err.value) == f"{tmp_path}: cannot write: it is a folder"


def test_the_temporary_is_hidden_beside_the_destination(tmp_path):
    seen = []
    atomic_write(tmp_path / "a.csv", lambda fh: seen.extend(p.name for p in tmp_path.iterdir()))
    assert len(seen) == 1 and seen[0].startswith(".a.csv.") and seen[0].endswith(".tmp")


def test_discarding_closes_the_descriptor_once_and_only_its_own(tmp_path, monkeypatch):
    closed, real = [], os.close

    def record(fd):
        closed.append(fd)
        real(fd)

    staged = atomic._Staged(tmp_path / "a.csv")
    fd = staged.fd
    monkeypatch.setattr(atomic.os, "close", record)
    staged.discard()
    staged.discard()                                    # twice: nothing more
    assert closed == [fd] and list(tmp_path.iterdir()) == []
    closed.clear()
    with pytest.raises(RuntimeError):                  # opened, then a failing writer
        atomic_write(tmp_path / "b.csv", lambda fh: (_ for _ in ()).throw(RuntimeError("x")))
    assert closed == [] and list(tmp_path.iterdir()) == []   # the file object closed it


def test_a_descriptor_that_will_not_close_is_no_error(tmp_path, monkeypatch):
    staged = atomic._Staged(tmp_path / "a.csv")
    fd = staged.fd

    def refuse(_fd):
        raise OSError(errno.EBADF, "bad file descriptor")

    monkeypatch.setattr(atomic.os, "close", refuse)
    staged.discard()
    monkeypatch.undo()
    os.close(fd)
    assert list(tmp_path.iterdir()) == []

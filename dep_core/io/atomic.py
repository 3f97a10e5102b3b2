"""The one way this project writes a file: atomically.

The data goes to a hidden temporary file in the destination's folder, is flushed and fsynced,
and is then renamed over the destination with :func:`os.replace`, so a reader sees either the
old file or the complete new one, never a part; on any failure (disk full, permission, Ctrl-C,
a bug in the writer) nothing is left behind. :func:`write_group` does the same for several
files that belong together (a descriptor file and its JSON).
"""
from __future__ import annotations

import contextlib
import errno
import os
import tempfile
from collections.abc import Callable, Iterator, Sequence
from pathlib import Path
from typing import IO, Any

from ..core.errors import DepError

PathLike = str | os.PathLike


class ExportError(DepError):
    """An output file that cannot be written. ``str(err)`` reads ``"<file>: <problem>"``."""

    def __init__(self, path: PathLike, problem: str):
        self.path = str(path)
        self.problem = problem
        super().__init__(f"{self.path}: {problem}")


def _umask() -> int:
    """The process umask, read without changing it where the OS allows."""
    try:
        with open("/proc/self/status") as fh:
            for line in fh:
                if line.startswith("Umask:"):
                    return int(line.split()[1], 8)
    except (OSError, ValueError):
        pass
    old = os.umask(0o022)  # no read-only API elsewhere; restore at once
    os.umask(old)
    return old


def _describe(err: OSError, path: Path) -> str:
    """A short, user-facing description of why ``path`` could not be written."""
    folder = path.parent
    code = err.errno
    if code == errno.ENOENT:
        return f"cannot write: the folder {str(folder)!r} does not exist"
    if code == errno.ENOTDIR:
        return f"cannot write: {str(folder)!r} is not a folder"
    if code in (errno.EACCES, errno.EPERM):
        return "cannot write: permission denied"
    if code == errno.EROFS:
        return "cannot write: read-only file system"
    if code == errno.ENOSPC:
        return "cannot write: no space left on device"
    if code == errno.EDQUOT:
        return "cannot write: disk quota exceeded"
    if code == errno.EISDIR:
        return "cannot write: it is a folder"
    return f"cannot write: {err.strerror or err}"


def _fsync_dir(folder: Path) -> None:
    """Make the rename durable (best effort: not every OS lets a folder be opened)."""
    try:
        fd = os.open(folder, os.O_RDONLY)
    except OSError:
        return
    try:
        os.fsync(fd)
    except OSError:
        pass
    finally:
        os.close(fd)


class _Staged:
    """A temporary file beside ``path``: :meth:`commit` renames it over ``path``, :meth:`discard`
    removes it."""

    def __init__(self, path: PathLike):
        self.path = Path(path)
        if self.path.is_dir():
            raise ExportError(self.path, "cannot write: it is a folder")
        try:
            fd, tmp = tempfile.mkstemp(prefix=f".{self.path.name}.", suffix=".tmp",
                                       dir=self.path.parent)
        except OSError as err:
            raise ExportError(self.path, _describe(err, self.path)) from None
        self.tmp = Path(tmp)
        self.fd = fd
        try:  # mkstemp makes 0600; give the result the permissions a plain open() would
            os.fchmod(fd, 0o666 & ~_umask())
        except (OSError, AttributeError):
            pass

    def open(self, mode: str) -> IO:
        kw = {} if "b" in mode else {"encoding": "utf-8", "newline": "\n"}
        fh = os.fdopen(self.fd, mode, **kw)
        self.fd = -1
        return fh

    def commit(self) -> None:
        try:
            os.replace(self.tmp, self.path)
        except OSError as err:
            self.discard()
            raise ExportError(self.path, _describe(err, self.path)) from None

    def discard(self) -> None:
        if self.fd >= 0:
            with contextlib.suppress(OSError):
                os.close(self.fd)
            self.fd = -1
        with contextlib.suppress(OSError):
            os.unlink(self.tmp)


def _write_staged(staged: _Staged, write_fn: Callable[[IO], Any], mode: str) -> None:
    """Run ``write_fn`` on the staged file, flush and fsync it; discard it on any failure."""
    try:
        with staged.open(mode) as fh:
            write_fn(fh)
            fh.flush()
            os.fsync(fh.fileno())
    except OSError as err:
        staged.discard()
        raise ExportError(staged.path, _describe(err, staged.path)) from None
    except BaseException:  # a bug, Cancelled or Ctrl-C: no partial file, then re-raise
        staged.discard()
        raise


def atomic_write(path: PathLike, write_fn: Callable[[IO], Any], mode: str = "wb") -> Path:
    """Write a file atomically: into a temporary file in the same folder, then rename.

    Parameters
    ----------
    path : str or Path
        The destination. Its folder must exist.
    write_fn : callable
        ``write_fn(fileobj)`` writes the content into the open temporary file.
    mode : {'wb', 'w'}
        Binary, or text (UTF-8, ``\\n`` line endings).

    Returns
    -------
    Path
        ``path``.

    Raises
    ------
    ExportError
        The file cannot be written (missing folder, permission denied, disk full, ...).
        Nothing is left behind: neither a partial ``path`` nor a temporary file.
        Exceptions raised by ``write_fn`` itself (other than ``OSError``) propagate unchanged,
        after the same clean-up.

    Examples
    --------
    >>> import tempfile, os
    >>> d = tempfile.mkdtemp()
    >>> p = atomic_write(os.path.join(d, "a.txt"), lambda fh: fh.write("hello\\n"), mode="w")
    >>> p.read_text()
    'hello\\n'
    """
    return write_group([(path, write_fn, mode)])[0]


@contextlib.contextmanager
def atomic_open(path: PathLike, mode: str = "w") -> Iterator[IO]:
    """Context-manager form of :func:`atomic_write`.

    The file appears at ``path`` only if the ``with`` block finishes without an exception.

    Examples
    --------
    >>> import tempfile, os
    >>> p = os.path.join(tempfile.mkdtemp(), "b.txt")
    >>> with atomic_open(p) as fh:
    ...     _ = fh.write("x")
    >>> open(p).read()
    'x'
    """
    staged = _Staged(path)
    try:
        fh = staged.open(mode)
    except BaseException:
        staged.discard()
        raise
    try:
        with fh:
            yield fh
            fh.flush()
            os.fsync(fh.fileno())
    except OSError as err:
        staged.discard()
        raise ExportError(staged.path, _describe(err, staged.path)) from None
    except BaseException:
        staged.discard()
        raise
    staged.commit()
    _fsync_dir(staged.path.parent)


def write_group(items: Sequence[tuple[PathLike, Callable[[IO], Any], str]]) -> list[Path]:
    """Write several files as one unit: stage all of them, then rename each into place.

    If a later rename fails, the files already renamed by this call are removed, so a data file
    never stays without its JSON.
    """
    staged: list[_Staged] = []
    try:
        for path, write_fn, mode in items:
            s = _Staged(path)
            staged.append(s)
            _write_staged(s, write_fn, mode)
    except BaseException:
        for s in staged:
            s.discard()
        raise
    done: list[Path] = []
    try:
        for s in staged:
            s.commit()
            done.append(s.path)
    except BaseException:
        for s in staged:
            s.discard()
        for p in done:
            with contextlib.suppress(OSError):
                os.unlink(p)
        raise
    for folder in {s.path.parent for s in staged}:
        _fsync_dir(folder)
    return done

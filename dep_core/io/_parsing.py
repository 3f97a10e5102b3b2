"""What the mesh readers share: the parsed-file record, number conversion that names the
culprit, vectorised token counting, size checks before allocation, and a guard that keeps native
libraries' printing off the user's terminal."""
from __future__ import annotations

import contextlib
import os
import sys
import tempfile
import threading
from collections.abc import Iterator

import numpy as np

from ..core.errors import MeshError

HEADER_SCAN = 1 << 20  # headers live in the first MiB; never search a whole big file for one


class Parsed:
    """What a parser hands back: vertices, flat polygon corner list, and notes."""

    def __init__(self, vertices: np.ndarray, corners: np.ndarray, sizes: np.ndarray,
                 fmt: str, warnings: list[str] | None = None, info: dict | None = None):
        self.vertices = vertices
        self.corners = corners  # all polygon corners, concatenated
        self.sizes = sizes      # corners per polygon
        self.format = fmt
        self.warnings = warnings or []
        self.info = info or {}


def floats(tokens: list, src: str, what: str) -> np.ndarray:
    try:
        return np.array(list(map(float, tokens)), dtype=np.float64)
    except (ValueError, TypeError):
        bad = next((t for t in tokens if not is_float(t)), b"?")
        raise MeshError(src, f"unparsable {what}: {bad[:40]!r} is not a number") from None


def ints(tokens: list, src: str, what: str) -> np.ndarray:
    try:
        return np.array(list(map(int, tokens)), dtype=np.int64)
    except OverflowError:
        raise MeshError(src, f"{what}: an index is too large (out of range)") from None
    except (ValueError, TypeError):
        bad = next((t for t in tokens if not is_int(t)), b"?")
        raise MeshError(src, f"unparsable {what}: {bad[:40]!r} is not an integer") from None


def is_float(t) -> bool:
    try:
        float(t)
        return True
    except (ValueError, TypeError):
        return False


def is_int(t) -> bool:
    try:
        int(t)
        return True
    except (ValueError, TypeError):
        return False


def check_size(src: str, declared: str, need: int, have: int) -> None:
    """Reject a header whose counts cannot fit in the file, before allocating for them."""
    if need > have:
        raise MeshError(src, f"the header declares {declared}, which needs at least {need} bytes, "
                        f"but the file has only {have} bytes after the header (truncated file or "
                        "corrupt header)")


def text_lines(body: bytes, src: str, fmt: str) -> list[bytes]:
    if b"\x00" in body:
        raise MeshError(src, f"unparsable content: binary data inside a text {fmt} file")
    return body.split(b"\n")


def tokens_per_line(block: bytes) -> np.ndarray:
    """Number of whitespace-separated tokens on each ``\\n``-separated line of ``block``.

    Vectorised (a Python loop of ``line.split()`` costs ~1 s on a 160K-vertex file); the
    tokens are exactly those of ``block.split()``.
    """
    a = np.frombuffer(block, np.uint8)
    if a.size == 0:
        return np.zeros(1, np.int64)
    ws = (a == 32) | ((a >= 9) & (a <= 13))  # bytes.split()'s whitespace: space, \t\n\v\f\r
    start = ~ws
    start[1:] &= ws[:-1]
    newlines = np.flatnonzero(a == 10)
    before = np.cumsum(start, dtype=np.int64)  # tokens started up to each byte
    ends = np.concatenate([[0], before[newlines], [before[-1]]])
    return np.diff(ends)


def gather(tokens: list, idx: np.ndarray) -> list:
    return [tokens[i] for i in idx.tolist()]


def ranges(starts: np.ndarray, lengths: np.ndarray) -> np.ndarray:
    """Concatenated ``arange(s, s + n)`` for every (s, n), vectorised."""
    total = int(lengths.sum())
    return np.repeat(starts, lengths) + (np.arange(total) - np.repeat(np.cumsum(lengths) -
                                                                      lengths, lengths))


CONTROL = bytes(c for c in range(32) if c not in b"\t\n\r\x0c") + b"\x7f"


def looks_binary(chunk: bytes) -> bool:
    """NUL bytes or more than 5% control characters (bytes >= 128 count as text: UTF-8)."""
    if b"\x00" in chunk:
        return True
    return len(chunk.translate(None, CONTROL)) < 0.95 * len(chunk)


def first_line(log: list) -> str:
    text = log[0] if log else ""
    return (text.strip().splitlines() or [""])[0][:200]


NATIVE_LOCK = threading.Lock()


@contextlib.contextmanager
def quiet_native() -> Iterator[list]:
    """Send C-level stdout/stderr (file descriptors 1 and 2) to a temp file around a native call.

    libigl reports problems with ``printf``/``std::cerr``, which Python cannot capture; the
    user's terminal (and the CLI's one-line error contract) must not see them. Yields a list
    that receives the captured text once the block ends.
    """
    captured: list[str] = []
    with NATIVE_LOCK:
        for s in (sys.stdout, sys.stderr):
            with contextlib.suppress(Exception):
                s.flush()
        try:
            saved = (os.dup(1), os.dup(2))
        except OSError:  # no fds 1/2 (a detached process): nothing to protect
            yield captured
            return
        sink = tempfile.TemporaryFile()  # noqa: SIM115 (closed in the finally below)
        try:
            os.dup2(sink.fileno(), 1)
            os.dup2(sink.fileno(), 2)
            yield captured
        finally:
            flush_c_stdio()
            os.dup2(saved[0], 1)
            os.dup2(saved[1], 2)
            os.close(saved[0])
            os.close(saved[1])
            sink.seek(0)
            captured.append(sink.read().decode("utf-8", "replace"))
            sink.close()


def flush_c_stdio() -> None:
    """Flush C stdio buffers so buffered native output lands in the sink, not later on screen."""
    try:
        import ctypes

        ctypes.CDLL(None).fflush(None)
    except Exception:  # noqa: BLE001, S110 (not on every platform; best effort)
        pass

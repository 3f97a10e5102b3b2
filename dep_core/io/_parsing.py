"""What the mesh readers share: the parsed-file record, number conversion that names the
culprit, vectorised token counting, size checks before allocation, and a guard that keeps native
libraries' printing off the user's terminal."""
from __future__ import annotations

import contextlib
import os
import re
import sys
import tempfile
import threading
from collections.abc import Callable, Iterator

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


#: ``where(i) -> str``: where token ``i`` of a list is in the file, e.g. ``" on line 12"``.
Where = Callable[[int], str] | None


def floats(tokens: list, src: str, what: str, where: Where = None) -> np.ndarray:
    try:
        return np.array(list(map(float, tokens)), dtype=np.float64)
    except (ValueError, TypeError):
        i = next((k for k, t in enumerate(tokens) if not is_float(t)), None)
        bad = tokens[i] if i is not None else b"?"
        loc = where(i) if where is not None and i is not None else ""
        raise MeshError(src, f"unparsable {what}{loc}: {bad[:40]!r} is not a number") from None


def ints(tokens: list, src: str, what: str, where: Where = None) -> np.ndarray:
    try:
        return np.array(list(map(int, tokens)), dtype=np.int64)
    except OverflowError:
        raise MeshError(src, f"{what}: an index is too large (out of range)") from None
    except (ValueError, TypeError):
        i = next((k for k, t in enumerate(tokens) if not is_int(t)), None)
        bad = tokens[i] if i is not None else b"?"
        loc = where(i) if where is not None and i is not None else ""
        raise MeshError(src, f"unparsable {what}{loc}: {bad[:40]!r} is not an integer") from None


class LineMap:
    """Where a token of a block of lines is in the file: ``counts`` tokens on each line of the
    block, ``numbers`` the 1-based file line number of each line (error messages only)."""

    def __init__(self, counts: np.ndarray, numbers: np.ndarray):
        self.ends = np.cumsum(counts)
        self.numbers = np.asarray(numbers)

    def line_index(self, token: int) -> int:
        return int(np.searchsorted(self.ends, token, side="right"))

    def line(self, token: int) -> int:
        i = min(self.line_index(token), len(self.numbers) - 1)
        return int(self.numbers[i])

    def at(self, positions: np.ndarray | None = None) -> Callable[[int], str]:
        """``where`` for a list of tokens gathered at ``positions`` (all tokens if None)."""
        if positions is None:
            return lambda i: f" on line {self.line(i)}"
        return lambda i: f" on line {self.line(int(positions[i]))}"


def line_of_token(block: bytes, token: int, first_line: int = 1) -> int:
    """The file line number of token ``token`` of ``block.split()`` (``block`` starts on line
    ``first_line``); for error messages, so the linear scan is fine."""
    a = np.frombuffer(block, np.uint8)
    ws = (a == 32) | ((a >= 9) & (a <= 13))
    start = ~ws
    start[1:] &= ws[:-1]
    starts = np.flatnonzero(start)
    if starts.size == 0:
        return first_line
    off = int(starts[min(token, starts.size - 1)])
    return first_line + block.count(b"\n", 0, off)


# --------------------------------------------------------------------------------------------
# text encodings: byte-order marks
# --------------------------------------------------------------------------------------------

_BOMS = (  # longest first: the UTF-32 LE mark starts with the UTF-16 LE one
    (b"\xff\xfe\x00\x00", "utf-32-le"), (b"\x00\x00\xfe\xff", "utf-32-be"),
    (b"\xef\xbb\xbf", "utf-8"), (b"\xff\xfe", "utf-16-le"), (b"\xfe\xff", "utf-16-be"),
)


def bom_encoding(data: bytes) -> str | None:
    """The encoding a byte-order mark at the start of ``data`` announces, or None."""
    for mark, name in _BOMS:
        if data.startswith(mark):
            return name
    return None


def transcode(data: bytes, src: str) -> tuple[bytes, str | None]:
    """Text with a byte-order mark as UTF-8 bytes without it: ``(text, encoding)``.

    UTF-16 and UTF-32 files (Windows tools write them, with a BOM) are decoded and re-encoded
    as UTF-8, so the parsers only ever see ASCII-compatible bytes; a UTF-8 BOM is dropped.
    Data without a BOM is returned as is, with ``None``.
    """
    enc = bom_encoding(data)
    if enc is None:
        return data, None
    mark = next(m for m, n in _BOMS if n == enc)
    if enc == "utf-8":
        return data[len(mark):], enc
    try:
        text = data[len(mark):].decode(enc)
    except UnicodeDecodeError as err:
        raise MeshError(src, f"the file starts with a {enc.upper()} byte-order mark but is not "
                        f"valid {enc.upper()} text (byte {err.start + len(mark)})") from None
    return text.encode("utf-8"), enc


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


_LONE_CR = re.compile(rb"\r(?!\n)")


def cr_line_ends(data: bytes) -> bool:
    """True when the first line of ``data`` ends in a CR alone (classic Mac OS, Rhino's PLY
    headers): then the file's lines end so, and a reader that splits on LF sees one line."""
    m = re.search(rb"[\r\n]", data[:HEADER_SCAN])
    return m is not None and m.group() == b"\r" and data[m.start() + 1:m.start() + 2] != b"\n"


def with_lf(data: bytes) -> bytes:
    """Text whose lines end in CR alone (its first line does) with those line ends made LF:
    the text readers split lines on LF and count lines by LF. Other text is returned as it is
    (a stray CR inside a file of LF lines is no line end). The length is unchanged, so offsets
    and sizes stay those of the file.

    >>> with_lf(b"OFF\\r3 1 0\\r\\n0 0 0\\n")
    b'OFF\\n3 1 0\\r\\n0 0 0\\n'
    >>> with_lf(b"OFF\\n2\\r2 0\\n")
    b'OFF\\n2\\r2 0\\n'
    """
    if not cr_line_ends(data):
        return data
    return _LONE_CR.sub(b"\n", data)


def text_lines(body: bytes, src: str, fmt: str) -> list[bytes]:
    if b"\x00" in body:
        raise MeshError(src, f"unparsable content: binary data inside a text {fmt} file")
    return body.split(b"\n")


def count_tokens(block: bytes) -> int:
    """``len(block.split())`` without making the tokens (vectorised over the bytes).

    >>> count_tokens(b" 1 2\\n3\\t4 ")
    4
    """
    a = np.frombuffer(block, np.uint8)
    if a.size == 0:
        return 0
    ws = (a == 32) | ((a >= 9) & (a <= 13))  # bytes.split()'s whitespace
    return int(np.count_nonzero(~ws[1:] & ws[:-1])) + int(not ws[0])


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


@contextlib.contextmanager
def quiet_library(*loggers: str) -> Iterator[list]:
    """Keep a Python library's printing, logging and warnings off the terminal.

    Around a call into trimesh, meshio or VTK: Python-level ``sys.stdout``/``sys.stderr`` go to
    a buffer (meshio prints its warnings through rich), the named loggers stop propagating and
    record into it, Python warnings are recorded, and C-level output is captured as in
    :func:`quiet_native`. Yields a list that receives, once the block ends, the captured
    messages (one string each, stripped, empty ones dropped), for the caller to turn into mesh
    warnings or into the reason of a MeshError.
    """
    import io
    import logging
    import warnings as _warnings

    messages: list[str] = []
    buffer = io.StringIO()

    class _Collect(logging.Handler):
        def emit(self, record):
            if record.levelno >= logging.WARNING:
                with contextlib.suppress(Exception):
                    messages.append(record.getMessage())

    handler = _Collect()
    saved = []
    for name in loggers:
        log = logging.getLogger(name)
        saved.append((log, log.propagate))
        log.addHandler(handler)
        log.propagate = False
    caught: list = []
    native: list = []
    try:
        with _warnings.catch_warnings(record=True) as caught, quiet_native() as native:
            _warnings.simplefilter("always")
            with contextlib.redirect_stdout(buffer), contextlib.redirect_stderr(buffer):
                yield messages
    finally:
        for log, propagate in saved:
            log.removeHandler(handler)
            log.propagate = propagate
        text = buffer.getvalue() + "\n" + (native[0] if native else "")
        # rich wraps long lines: a message is a paragraph, joined back into one line
        for para in re.split(r"\n(?=\S*(?:Warning|Error|WARNING|ERROR)\b)|\n\s*\n", text):
            para = " ".join(para.split())
            if para:
                messages.append(para)
        messages.extend(str(w.message) for w in (caught or []))


@contextlib.contextmanager
def file_with(data: bytes, src: str, suffix: str) -> Iterator[str]:
    """A path to a file holding exactly ``data``, for readers that want a file name (meshio,
    libigl, VTK): ``src`` itself when it is that file, else a temporary copy named ``*suffix``
    (when the bytes were decoded from UTF-16, or came without a file: :func:`parse_mesh`)."""
    try:
        same = os.path.isfile(src) and os.path.getsize(src) == len(data)
        if same:
            with open(src, "rb") as fh:
                same = fh.read(65536) == data[:65536]
    except OSError:
        same = False
    if same:
        yield src
        return
    with tempfile.TemporaryDirectory() as tmp:
        path = os.path.join(tmp, "mesh" + suffix)
        with open(path, "wb") as fh:
            fh.write(data)
        yield path

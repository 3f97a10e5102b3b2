"""Reading triangle meshes from files: OFF, OBJ, PLY (ascii and binary), STL (ascii and binary).

The rules (CONTRACTS §4):

* The format comes from the file's **content** (magic bytes, header); the extension is only a
  hint, used to word error messages. A file whose extension disagrees with its content is read
  as what it is, with a warning.
* Counts that a header declares are checked against the file size **before** anything of that
  size is allocated: a 100-byte OFF that declares 10^10 vertices is rejected at once.
* Polygons are fan-triangulated (with a warning); STL, a triangle soup, has its exactly
  coincident corners welded (first appearance order). Otherwise the rows of the mesh are the
  file's vertices in file order.
* Every problem with the file becomes a :class:`~dep_core.core.errors.MeshError` naming the file and
  the problem; problems DEP tolerates become strings in :attr:`Mesh.warnings`.

Why our own parsers and not libigl's readers for the four formats: on this project's hostile
corpus libigl's readers return silently wrong data for a truncated OFF (the missing index is
filled in), turn OBJ index ``0`` into ``-1``, reject valid OBJ corners such as ``3//1``, and try a
huge allocation on garbage. The parsers here are vectorised with numpy (a 160K-vertex OFF loads in
about half a second) and check every count. libigl is still used, with its printing kept off the
terminal, for the Medit ``.mesh`` format, which our parsers do not read.
"""
from __future__ import annotations

import contextlib
import os
import re
import stat
import struct
import sys
import tempfile
import threading
from collections.abc import Iterator
from pathlib import Path

import numpy as np

from ..core.errors import MeshError
from ..core.mesh import Mesh, mesh_from_arrays, unique_rows

__all__ = ["SUPPORTED_FORMATS", "detect_format", "load_mesh"]

#: Formats :func:`load_mesh` reads, and the extensions that go with them.
SUPPORTED_FORMATS = {
    "off": (".off",),
    "obj": (".obj",),
    "ply": (".ply",),
    "stl": (".stl",),
    "medit": (".mesh",),
}
_EXT_TO_FORMAT = {e: f for f, exts in SUPPORTED_FORMATS.items() for e in exts}
_HEADER_SCAN = 1 << 20  # headers live in the first MiB; never search a whole big file for one


class _Parsed:
    """What a parser hands back: vertices, flat polygon corner list, and notes."""

    def __init__(self, vertices: np.ndarray, corners: np.ndarray, sizes: np.ndarray,
                 fmt: str, warnings: list[str] | None = None, info: dict | None = None):
        self.vertices = vertices
        self.corners = corners  # all polygon corners, concatenated
        self.sizes = sizes      # corners per polygon
        self.format = fmt
        self.warnings = warnings or []
        self.info = info or {}


# --------------------------------------------------------------------------------------------
# public entry point
# --------------------------------------------------------------------------------------------

def load_mesh(path: str | os.PathLike) -> Mesh:
    """Read a triangle mesh file and validate it.

    Parameters
    ----------
    path : str or os.PathLike
        An OFF, OBJ, PLY (ascii or binary) or STL (ascii or binary) file, or a Medit ``.mesh``.
        The format is detected from the content; the extension is only a hint.

    Returns
    -------
    Mesh
        Vertices in file order (STL: welded corners in first-appearance order), triangles
        (polygons fan-triangulated). ``mesh.warnings`` lists what was tolerated (wrong
        extension, polygons, duplicate / unreferenced vertices, zero-area faces, several
        components, non-manifold edges, boundaries); ``mesh.source_info`` says what the loader
        did.

    Raises
    ------
    MeshError
        For any file that cannot be used: missing, a directory, unreadable, empty, unknown
        format, garbage, truncated, counts larger than the file, NaN/inf coordinates, face
        indices out of range, no faces (a point cloud). No other exception escapes for a bad
        file.

    Examples
    --------
    >>> import tempfile, os
    >>> d = tempfile.mkdtemp()
    >>> p = os.path.join(d, "tri.off")
    >>> _ = open(p, "w").write("OFF\\n3 1 0\\n0 0 0\\n1 0 0\\n0 1 0\\n3 0 1 2\\n")
    >>> m = load_mesh(p)
    >>> m.n_vertices, m.n_faces, m.source_info["format"]
    (3, 1, 'off')
    """
    src = os.fspath(path) if isinstance(path, os.PathLike) else str(path)
    try:
        data = _read_file(src)
        ext = Path(src).suffix.lower()
        fmt = detect_format(data)
        if fmt is None:
            raise MeshError(src, _unknown_format_message(data, ext))
        parsed = _PARSERS[fmt](data, src, ext)
        return _build_mesh(parsed, src, ext)
    except MeshError:
        raise
    except MemoryError:
        raise MeshError(src, "the file is too large to load into memory") from None
    except RecursionError:
        raise MeshError(src, "unparsable content (nested too deeply)") from None
    except Exception as err:  # a parser bug or a corner we did not foresee: still the file's fault
        raise MeshError(src, f"unparsable content ({type(err).__name__}: {err})") from err


def detect_format(data: bytes) -> str | None:
    """The format of a mesh file from its first bytes: 'off', 'obj', 'ply', 'stl', 'medit' or None.

    A binary STL is recognised by its size (84 + 50 × the declared triangle count, exactly),
    so a binary STL whose 80-byte header starts with ``solid`` is still binary.

    Examples
    --------
    >>> detect_format(b"OFF\\n3 1 0\\n")
    'off'
    >>> detect_format(b"ply\\nformat ascii 1.0\\n")
    'ply'
    >>> detect_format(b"hello") is None
    True
    """
    if len(data) >= 84:
        (n,) = struct.unpack_from("<I", data, 80)
        if len(data) == 84 + 50 * n:
            return "stl"
    head = data[:_HEADER_SCAN].lstrip(b"\xef\xbb\xbf").lstrip()
    if re.match(rb"ply\r?\n", head):
        return "ply"
    if _looks_binary(head[:4096]):
        return None
    word = b""
    for line in head[:65536].splitlines():  # the first word that is not a comment
        line = line.split(b"#", 1)[0].strip()
        if line:
            word = line.split(None, 1)[0]
            break
    if re.fullmatch(rb"(ST)?C?N?4?n?OFF(BINARY)?", word):
        return "off"
    if word == b"MeshVersionFormatted":
        return "medit"
    if word == b"solid":
        return "stl"
    return "obj" if word in _OBJ_KEYWORDS else None


# --------------------------------------------------------------------------------------------
# file access, sniffing, the final Mesh
# --------------------------------------------------------------------------------------------

def _read_file(src: str) -> bytes:
    """The file's bytes, or a MeshError saying why not (never blocks on a FIFO or a device)."""
    try:
        st = os.stat(src)
    except FileNotFoundError:
        raise MeshError(src, "no such file") from None
    except PermissionError:
        raise MeshError(src, "permission denied") from None
    except (OSError, ValueError) as err:
        raise MeshError(src, f"cannot access the file ({err})") from None
    if stat.S_ISDIR(st.st_mode):
        raise MeshError(src, "is a directory, not a mesh file")
    if not stat.S_ISREG(st.st_mode):
        raise MeshError(src, "not a regular file")
    try:
        with open(src, "rb") as fh:
            data = fh.read()
    except PermissionError:
        raise MeshError(src, "permission denied") from None
    except OSError as err:
        raise MeshError(src, f"cannot read the file ({err.strerror or err})") from None
    if not data.strip():
        raise MeshError(src, "the file is empty")
    return data


_CONTROL = bytes(c for c in range(32) if c not in b"\t\n\r\x0c") + b"\x7f"


def _looks_binary(chunk: bytes) -> bool:
    """NUL bytes or more than 5% control characters (bytes >= 128 count as text: UTF-8)."""
    if b"\x00" in chunk:
        return True
    return len(chunk.translate(None, _CONTROL)) < 0.95 * len(chunk)


def _unknown_format_message(data: bytes, ext: str) -> str:
    hint = _EXT_TO_FORMAT.get(ext)
    if hint == "stl" and len(data) >= 84:
        (n,) = struct.unpack_from("<I", data, 80)
        return (f"not a valid STL: as binary STL the header declares {n} triangles "
                f"({84 + 50 * n} bytes) but the file has {len(data)} bytes (truncated or corrupt)")
    what = "binary data" if _looks_binary(data[:4096]) else "text"
    start = data[:24]
    if hint:
        return (f"unparsable content: the extension says {hint.upper()} but the file ({what}, "
                f"starting {start!r}) is not a valid OFF, OBJ, PLY or STL file")
    return (f"unknown format: the content ({what}, starting {start!r}) is not OFF, OBJ, PLY "
            "or STL")


def _build_mesh(p: _Parsed, src: str, ext: str) -> Mesh:
    warnings = []
    expected = SUPPORTED_FORMATS.get(p.format, ())
    if ext not in expected:
        said = f"the extension '{ext}'" if ext else "the file has no extension; its content"
        if ext:
            warnings.append(f"{said} does not match the content, which is "
                            f"{p.format.upper()}; read as {p.format.upper()}")
        else:
            warnings.append(f"{said} is {p.format.upper()}")
    warnings.extend(p.warnings)
    faces, tri_warnings, n_poly = _triangulate(p.corners, p.sizes)
    warnings.extend(tri_warnings)
    mesh = mesh_from_arrays(p.vertices, faces, name=src)
    mesh.warnings[:0] = warnings
    mesh.source_info.update({"format": p.format, "polygons_triangulated": n_poly, **p.info})
    return mesh


def _triangulate(corners: np.ndarray, sizes: np.ndarray) -> tuple[np.ndarray, list[str], int]:
    """Fan-triangulate polygons given as a flat corner list; keeps the file's face order.

    Polygon ``(a, b, c, d, ...)`` becomes ``(a, b, c), (a, c, d), ...``. Polygons with fewer than
    three corners are dropped (with a warning).
    """
    warnings = []
    corners = np.asarray(corners, dtype=np.int64)
    sizes = np.asarray(sizes, dtype=np.int64)
    starts = np.cumsum(sizes) - sizes
    small = sizes < 3
    if small.any():
        warnings.append(f"{int(small.sum())} faces with fewer than 3 vertices ignored")
        starts, sizes = starts[~small], sizes[~small]
    if sizes.size and (sizes == 3).all():
        idx = starts[:, None] + np.arange(3)
        return corners[idx], warnings, 0
    ntri = sizes - 2
    first = np.repeat(starts, ntri)
    # j = 1..k-2 within each polygon
    j = np.arange(int(ntri.sum())) - np.repeat(np.cumsum(ntri) - ntri, ntri) + 1
    faces = np.stack([corners[first], corners[first + j], corners[first + j + 1]], axis=1)
    n_poly = int((sizes > 3).sum())
    if n_poly:
        warnings.append(f"{n_poly} polygons with more than 3 vertices triangulated (fan) into "
                        f"{int(ntri[sizes > 3].sum())} triangles")
    return faces.reshape(-1, 3), warnings, n_poly


# --------------------------------------------------------------------------------------------
# number conversion that names the culprit
# --------------------------------------------------------------------------------------------

def _floats(tokens: list, src: str, what: str) -> np.ndarray:
    try:
        return np.array(list(map(float, tokens)), dtype=np.float64)
    except (ValueError, TypeError):
        bad = next((t for t in tokens if not _is_float(t)), b"?")
        raise MeshError(src, f"unparsable {what}: {bad[:40]!r} is not a number") from None


def _ints(tokens: list, src: str, what: str) -> np.ndarray:
    try:
        return np.array(list(map(int, tokens)), dtype=np.int64)
    except OverflowError:
        raise MeshError(src, f"{what}: an index is too large (out of range)") from None
    except (ValueError, TypeError):
        bad = next((t for t in tokens if not _is_int(t)), b"?")
        raise MeshError(src, f"unparsable {what}: {bad[:40]!r} is not an integer") from None


def _is_float(t) -> bool:
    try:
        float(t)
        return True
    except (ValueError, TypeError):
        return False


def _is_int(t) -> bool:
    try:
        int(t)
        return True
    except (ValueError, TypeError):
        return False


def _need(src: str, declared: str, need: int, have: int) -> None:
    """Reject a header whose counts cannot fit in the file, before allocating for them."""
    if need > have:
        raise MeshError(src, f"the header declares {declared}, which needs at least {need} bytes, "
                        f"but the file has only {have} bytes after the header (truncated file or "
                        "corrupt header)")


def _text_lines(body: bytes, src: str, fmt: str) -> list[bytes]:
    if b"\x00" in body:
        raise MeshError(src, f"unparsable content: binary data inside a text {fmt} file")
    return body.split(b"\n")


# --------------------------------------------------------------------------------------------
# OFF
# --------------------------------------------------------------------------------------------

def _parse_off(data: bytes, src: str, ext: str) -> _Parsed:
    data = data.lstrip(b"\xef\xbb\xbf")
    head = data[:_HEADER_SCAN]
    # Header: keyword, then "nv nf [ne]" on the same line or the next non-comment line.
    pos, counts, keyword = 0, None, None
    while pos < len(head) and counts is None:
        end = head.find(b"\n", pos)
        end = len(head) if end < 0 else end
        line = head[pos:end].split(b"#", 1)[0].split()
        pos = end + 1
        if not line:
            continue
        if keyword is None:
            keyword, line = line[0], line[1:]
            if b"BINARY" in line or keyword.endswith(b"BINARY"):
                raise MeshError(src, "binary OFF is not supported (save it as ascii OFF, PLY or "
                                "STL)")
            if b"4OFF" in keyword or b"nOFF" in keyword:
                raise MeshError(src, f"OFF variant {keyword.decode('latin-1')!r} (not 3D) is not "
                                "supported")
            if not line:
                continue
        counts = line
    if counts is None:
        raise MeshError(src, "truncated OFF: the header has no vertex and face counts")
    if len(counts) < 2:
        raise MeshError(src, "unparsable OFF header: expected 'vertices faces edges' counts, got "
                        f"{b' '.join(counts)[:60]!r}")
    nv, nf = (int(c) if _is_int(c) else None for c in counts[:2])
    if nv is None or nf is None:
        raise MeshError(src, "unparsable OFF header: the counts "
                        f"{b' '.join(counts[:3])[:60]!r} are not integers")
    if nv < 0 or nf < 0:
        raise MeshError(src, f"OFF header declares negative counts ({nv} vertices, {nf} faces)")
    body = data[pos:]
    # Each vertex needs >= 3 tokens, each face >= 1 (its count), each token >= 2 bytes with
    # its separator (the very last may lack one).
    _need(src, f"{nv} vertices and {nf} faces", 2 * (3 * nv + nf) - 1, len(body))
    lines = _text_lines(body, src, "OFF")
    if b"#" in body:
        lines = [ln.split(b"#", 1)[0] for ln in lines]
        lines = [ln for ln in lines if ln.strip()]
    else:
        while lines and not lines[-1].strip():
            lines.pop()
        if re.search(rb"(^|\n)[ \t\r\x0b\x0c]*\n", body.rstrip()):  # blank lines inside
            lines = [ln for ln in lines if ln.strip()]
    if len(lines) < nv:
        raise MeshError(src, f"truncated OFF: the header declares {nv} vertices but the file "
                        f"has {len(lines)} vertex lines")
    if len(lines) < nv + nf:
        raise MeshError(src, f"truncated OFF: the header declares {nf} faces but the file ends "
                        f"after {len(lines) - nv}")
    vertices = _off_vertices(lines[:nv], src)
    corners, sizes = _off_faces(lines[nv:nv + nf], src)
    warnings = []
    if len(lines) > nv + nf:
        warnings.append(f"{len(lines) - nv - nf} lines after the last declared face ignored")
    return _Parsed(vertices, corners, sizes, "off", warnings)


def _tokens_per_line(block: bytes) -> np.ndarray:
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


def _gather(tokens: list, idx: np.ndarray) -> list:
    return [tokens[i] for i in idx.tolist()]


def _ranges(starts: np.ndarray, lengths: np.ndarray) -> np.ndarray:
    """Concatenated ``arange(s, s + n)`` for every (s, n), vectorised."""
    total = int(lengths.sum())
    return np.repeat(starts, lengths) + (np.arange(total) - np.repeat(np.cumsum(lengths) -
                                                                      lengths, lengths))


def _off_vertices(lines: list[bytes], src: str) -> np.ndarray:
    nv = len(lines)
    if nv == 0:
        return np.zeros((0, 3))
    block = b"\n".join(lines)
    tokens = block.split()
    counts = _tokens_per_line(block)
    short = np.flatnonzero(counts < 3)
    if short.size:
        i = int(short[0])
        raise MeshError(src, f"OFF vertex {i} has {int(counts[i])} coordinates, expected 3"
                        + (" (truncated file?)" if i == nv - 1 else ""))
    if (counts == counts[0]).all():  # x y z [colour / normal ...], the same on every line
        return _floats(tokens, src, "OFF vertex").reshape(nv, int(counts[0]))[:, :3].copy()
    starts = np.cumsum(counts) - counts
    idx = (starts[:, None] + np.arange(3)).ravel()
    return _floats(_gather(tokens, idx), src, "OFF vertex").reshape(nv, 3)


def _off_faces(lines: list[bytes], src: str) -> tuple[np.ndarray, np.ndarray]:
    nf = len(lines)
    if nf == 0:
        return np.zeros(0, np.int64), np.zeros(0, np.int64)
    block = b"\n".join(lines)
    tokens = block.split()
    counts = _tokens_per_line(block)
    if (counts == 4).all() and all(t == b"3" for t in tokens[::4]):  # triangles, no extras
        ints = _ints(tokens, src, "OFF face").reshape(nf, 4)
        return ints[:, 1:].ravel(), np.full(nf, 3, np.int64)
    starts = np.cumsum(counts) - counts
    ks = _ints(_gather(tokens, starts), src, "OFF face vertex count")
    bad = np.flatnonzero((ks < 0) | (counts < ks + 1))
    if bad.size:
        i = int(bad[0])
        raise MeshError(src, f"OFF face {i} declares {int(ks[i])} vertices but lists "
                        f"{int(counts[i]) - 1}" + (" (truncated file?)" if i == nf - 1 else ""))
    # anything after the indices on a face line is a face colour: ignored
    corners = _ints(_gather(tokens, _ranges(starts + 1, ks)), src, "OFF face")
    return corners, ks


# --------------------------------------------------------------------------------------------
# OBJ
# --------------------------------------------------------------------------------------------

_OBJ_KEYWORDS = {
    b"v", b"vt", b"vn", b"vp", b"f", b"fo", b"l", b"p", b"o", b"g", b"s", b"usemtl", b"mtllib",
    b"maplib", b"usemap", b"cstype", b"deg", b"bmat", b"step", b"curv", b"curv2", b"surf",
    b"parm", b"trim", b"hole", b"scrv", b"sp", b"end", b"con", b"mg", b"bevel", b"c_interp",
    b"d_interp", b"lod", b"shadow_obj", b"trace_obj", b"ctech", b"stech", b"call", b"csh",
}


def _parse_obj(data: bytes, src: str, ext: str) -> _Parsed:
    lines = [ln.strip() for ln in _text_lines(data.lstrip(b"\xef\xbb\xbf"), src, "OBJ")]
    vlines = [ln for ln in lines if ln[:2] in (b"v ", b"v\t")]
    flines = [ln for ln in lines if ln[:2] in (b"f ", b"f\t") or ln[:3] in (b"fo ", b"fo\t")]
    vertices = _obj_vertices(vlines, src)
    warnings = []
    unknown = sum(1 for ln in lines if ln and not ln.startswith(b"#")
                  and ln.split(None, 1)[0] not in _OBJ_KEYWORDS)
    if unknown:
        warnings.append(f"{unknown} unrecognised OBJ lines ignored")
    block = b"\n".join(flines)
    if b"-" not in block:  # no relative indices: faces do not depend on their position
        corners, sizes = _obj_faces_absolute(flines, block, src)
    else:
        corners, sizes = _obj_faces_relative(lines, src)
    return _Parsed(vertices, corners, sizes, "obj", warnings)


def _obj_vertices(vlines: list[bytes], src: str) -> np.ndarray:
    nv = len(vlines)
    if nv == 0:
        return np.zeros((0, 3))
    block = b"\n".join(vlines)
    tokens = block.split()
    counts = _tokens_per_line(block)
    short = np.flatnonzero(counts < 4)
    if short.size:
        i = int(short[0])
        raise MeshError(src, f"OBJ vertex {i + 1} has {int(counts[i]) - 1} coordinates, "
                        "expected 3")
    if (counts == 4).all():  # 'v x y z' everywhere
        del tokens[::4]
        return _floats(tokens, src, "OBJ vertex").reshape(nv, 3)
    starts = np.cumsum(counts) - counts  # a 4th value (w) or a colour may follow x y z
    idx = (starts[:, None] + np.arange(1, 4)).ravel()
    return _floats(_gather(tokens, idx), src, "OBJ vertex").reshape(nv, 3)


def _obj_corner_token(t: bytes) -> bytes:
    return t.split(b"/", 1)[0]  # 'v/vt/vn', 'v//vn', 'v/vt' -> 'v'


def _obj_faces_absolute(flines, block, src) -> tuple[np.ndarray, np.ndarray]:
    nf = len(flines)
    if nf == 0:
        return np.zeros(0, np.int64), np.zeros(0, np.int64)
    if b"/" in block:
        block = re.sub(rb"/\S*", b"", block)
    tokens = block.split()
    counts = _tokens_per_line(block)
    if (counts == 4).all():
        idx = _ints(tokens[1::4] + tokens[2::4] + tokens[3::4], src, "OBJ face")
        corners = idx.reshape(3, nf).T.ravel()
    else:
        starts = np.cumsum(counts) - counts
        corners = _ints(_gather(tokens, _ranges(starts + 1, counts - 1)), src, "OBJ face")
    sizes = counts - 1
    if corners.size and corners.min() == 0:
        raise MeshError(src, "OBJ face index 0 is invalid (OBJ indices start at 1)")
    return corners - 1, sizes


def _obj_faces_relative(lines, src) -> tuple[np.ndarray, np.ndarray]:
    """Faces with negative indices: -1 is the last vertex defined *before* that face."""
    corners, sizes, nv = [], [], 0
    for ln in lines:
        head = ln[:3]
        if head[:2] in (b"v ", b"v\t"):
            nv += 1
        elif head[:2] in (b"f ", b"f\t") or head in (b"fo ", b"fo\t"):
            t = [_obj_corner_token(x) for x in ln.split()[1:]]
            for x in t:
                if not _is_int(x):
                    raise MeshError(src, f"unparsable OBJ face: {x[:40]!r} is not an integer")
                i = int(x)
                if i == 0:
                    raise MeshError(src, "OBJ face index 0 is invalid (OBJ indices start at 1)")
                corners.append(i - 1 if i > 0 else nv + i)
            sizes.append(len(t))
    try:
        return np.array(corners, np.int64), np.array(sizes, np.int64)
    except OverflowError:
        raise MeshError(src, "OBJ face: an index is too large (out of range)") from None


# --------------------------------------------------------------------------------------------
# PLY
# --------------------------------------------------------------------------------------------

_PLY_TYPES = {
    b"char": "i1", b"int8": "i1", b"uchar": "u1", b"uint8": "u1",
    b"short": "i2", b"int16": "i2", b"ushort": "u2", b"uint16": "u2",
    b"int": "i4", b"int32": "i4", b"uint": "u4", b"uint32": "u4",
    b"float": "f4", b"float32": "f4", b"double": "f8", b"float64": "f8",
}


class _PlyElement:
    def __init__(self, name: bytes, count: int):
        self.name = name
        self.count = count
        self.props: list[tuple] = []  # (name, type) or (name, count_type, item_type)

    @property
    def has_lists(self) -> bool:
        return any(len(p) == 3 for p in self.props)


def _parse_ply(data: bytes, src: str, ext: str) -> _Parsed:
    fmt, elements, body_start = _ply_header(data, src)
    body = memoryview(data)[body_start:]
    if fmt == "ascii":
        min_item = {e.name: 2 * len(e.props) for e in elements}
        _check_ply_size(elements, min_item, len(body) + 1, src)
        values = _ply_ascii(bytes(body), elements, src)
    else:
        endian = "<" if fmt == "binary_little_endian" else ">"
        min_item = {e.name: sum(np.dtype(p[1]).itemsize for p in e.props) for e in elements}
        _check_ply_size(elements, min_item, len(body), src)
        values = _ply_binary(body, elements, endian, src)
    vertex = next((e for e in elements if e.name == b"vertex"), None)
    if vertex is None:
        raise MeshError(src, "PLY file has no 'vertex' element")
    names = [p[0] for p in vertex.props]
    if not all(c in names for c in (b"x", b"y", b"z")):
        raise MeshError(src, "PLY 'vertex' element lacks x, y, z properties")
    vv = values[b"vertex"]
    vertices = np.stack([np.asarray(vv[c], np.float64) for c in (b"x", b"y", b"z")], axis=1)
    face = next((e for e in elements if e.name == b"face"), None)
    corners, sizes = np.zeros(0, np.int64), np.zeros(0, np.int64)
    if face is not None and face.count:
        lists = [p[0] for p in face.props if len(p) == 3]
        key = next((n for n in (b"vertex_indices", b"vertex_index") if n in lists),
                   lists[0] if lists else None)
        if key is None:
            raise MeshError(src, "PLY 'face' element has no list of vertex indices")
        corners, sizes = values[b"face"][key]
        corners = _as_index(corners, src)
    return _Parsed(vertices, corners, sizes, "ply", info={"ply_format": fmt})


def _as_index(values: np.ndarray, src: str) -> np.ndarray:
    values = np.asarray(values)
    if values.dtype.kind == "f":
        if not np.all(np.isfinite(values)) or not np.all(values == np.round(values)):
            raise MeshError(src, "PLY face indices must be integers")
        if values.size and np.abs(values).max() > 2 ** 62:
            raise MeshError(src, "PLY face index out of range (too large)")
    return values.astype(np.int64)


def _ply_header(data: bytes, src: str):
    head = data[:_HEADER_SCAN]
    m = re.search(rb"(^|\n)end_header[ \t]*\r?\n", head)
    if m is None:
        if re.search(rb"(^|\n)end_header[ \t]*\r?$", head):
            m_end = len(head)
            body_start = m_end
        else:
            raise MeshError(src, "truncated PLY: the header has no 'end_header' line")
    else:
        body_start = m.end()
    lines = head[:body_start].decode("latin-1").splitlines()
    fmt, elements = None, []
    for ln in lines[1:]:
        t = ln.split()
        if not t or t[0] in ("comment", "obj_info", "end_header"):
            continue
        if t[0] == "format":
            if len(t) < 2 or t[1] not in ("ascii", "binary_little_endian", "binary_big_endian"):
                raise MeshError(src, f"unknown PLY format line {ln[:60]!r}")
            fmt = t[1]
        elif t[0] == "element":
            if len(t) != 3 or not t[2].isdigit():
                raise MeshError(src, f"unparsable PLY header line {ln[:60]!r}")
            elements.append(_PlyElement(t[1].encode(), int(t[2])))
        elif t[0] == "property":
            if not elements:
                raise MeshError(src, "PLY header has a property before any element")
            elements[-1].props.append(_ply_property(t, ln, src))
        else:
            raise MeshError(src, f"unparsable PLY header line {ln[:60]!r}")
    if fmt is None:
        raise MeshError(src, "PLY header has no 'format' line")
    return fmt, elements, body_start


def _ply_property(t: list[str], ln: str, src: str) -> tuple:
    bt = [x.encode() for x in t]
    if len(bt) == 5 and bt[1] == b"list" and bt[2] in _PLY_TYPES and bt[3] in _PLY_TYPES:
        if _PLY_TYPES[bt[2]][0] == "f":
            raise MeshError(src, f"PLY list count type must be an integer: {ln[:60]!r}")
        return (bt[4], _PLY_TYPES[bt[2]], _PLY_TYPES[bt[3]])
    if len(bt) == 3 and bt[1] in _PLY_TYPES:
        return (bt[2], _PLY_TYPES[bt[1]])
    raise MeshError(src, f"unparsable PLY property line {ln[:60]!r}")


def _check_ply_size(elements, min_item, have, src):
    need = sum(e.count * min_item[e.name] for e in elements if e.props)
    declared = ", ".join(f"{e.count} {e.name.decode('latin-1')}" for e in elements)
    _need(src, declared, need, have)


def _ply_binary(body: memoryview, elements, endian: str, src: str) -> dict:
    out, off = {}, 0
    for e in elements:
        if not e.props or e.count == 0:
            out[e.name] = {p[0]: (np.zeros(0, np.int64), np.zeros(0, np.int64)) if len(p) == 3
                           else np.zeros(0) for p in e.props}
            continue
        if not e.has_lists:
            dt = np.dtype([(f"p{i}", endian + p[1]) for i, p in enumerate(e.props)])
            arr = _frombuffer(body, dt, e.count, off, e, src)
            out[e.name] = {p[0]: arr[f"p{i}"] for i, p in enumerate(e.props)}
            off += dt.itemsize * e.count
            continue
        res = _ply_binary_uniform(body, e, endian, off)
        if res is None:
            res = _ply_binary_walk(body, e, endian, off, src)
        out[e.name], off = res
    return out


def _frombuffer(body, dt, count, off, e, src):
    if off + dt.itemsize * count > len(body):
        raise MeshError(src, f"truncated PLY: the file ends inside element "
                        f"'{e.name.decode('latin-1')}'")
    return np.frombuffer(body, dtype=dt, count=count, offset=off)


def _ply_binary_uniform(body, e, endian, off):
    """Fast path: every list of the element has as many items as in its first record."""
    fields, pos = [], off
    for i, p in enumerate(e.props):
        if len(p) == 2:
            fields.append((f"p{i}", endian + p[1]))
            pos += np.dtype(p[1]).itemsize
            continue
        csize = np.dtype(p[1]).itemsize
        if pos + csize > len(body):
            return None
        k = int(np.frombuffer(body, endian + p[1], 1, pos)[0])
        if k < 0 or k > 1 << 16:
            return None
        fields.append((f"c{i}", endian + p[1]))
        fields.append((f"p{i}", endian + p[2], (k,)) if k else (f"p{i}", endian + p[2], (0,)))
        pos += csize + k * np.dtype(p[2]).itemsize
    dt = np.dtype(fields)
    if dt.itemsize == 0 or off + dt.itemsize * e.count > len(body):
        return None
    arr = np.frombuffer(body, dtype=dt, count=e.count, offset=off)
    vals = {}
    for i, p in enumerate(e.props):
        if len(p) == 2:
            vals[p[0]] = arr[f"p{i}"]
            continue
        k = arr.dtype[f"p{i}"].shape[0] if arr.dtype[f"p{i}"].shape else 0
        if not np.all(arr[f"c{i}"] == k):
            return None
        vals[p[0]] = (arr[f"p{i}"].reshape(-1), np.full(e.count, k, np.int64))
    return vals, off + dt.itemsize * e.count


def _ply_binary_walk(body, e, endian, off, src):
    """General path: records of varying length, read one by one (polygon soups)."""
    n_body = len(body)
    fixed = [(np.dtype(p[1]).itemsize if len(p) == 2 else None) for p in e.props]
    count_fmt = {p[0]: endian + {"i1": "b", "u1": "B", "i2": "h", "u2": "H", "i4": "i",
                                 "u4": "I"}[p[1]] for p in e.props if len(p) == 3}
    starts = {p[0]: [] for p in e.props}
    counts = {p[0]: [] for p in e.props if len(p) == 3}
    buf = body.obj if isinstance(body, memoryview) else body
    base = len(buf) - n_body  # body is a suffix view of the file bytes
    pos = off
    for _ in range(e.count):
        for p, size in zip(e.props, fixed):
            if size is not None:
                starts[p[0]].append(pos)
                pos += size
                continue
            if pos + struct.calcsize(count_fmt[p[0]]) > n_body:
                raise MeshError(src, f"truncated PLY: the file ends inside element "
                                f"'{e.name.decode('latin-1')}'")
            (k,) = struct.unpack_from(count_fmt[p[0]], buf, base + pos)
            if k < 0:
                raise MeshError(src, f"PLY list with negative length {k}")
            pos += struct.calcsize(count_fmt[p[0]])
            starts[p[0]].append(pos)
            counts[p[0]].append(k)
            pos += k * np.dtype(p[2]).itemsize
        if pos > n_body:
            raise MeshError(src, f"truncated PLY: the file ends inside element "
                            f"'{e.name.decode('latin-1')}'")
    raw = np.frombuffer(body, np.uint8)
    vals = {}
    for p in e.props:
        st = np.array(starts[p[0]], np.int64)
        if len(p) == 2:
            size = np.dtype(p[1]).itemsize
            vals[p[0]] = raw[st[:, None] + np.arange(size)].copy().view(endian + p[1]).ravel()
            continue
        ks = np.array(counts[p[0]], np.int64)
        isize = np.dtype(p[2]).itemsize
        # byte offsets of every list item, in record order
        item_start = np.repeat(st, ks) + isize * (
            np.arange(int(ks.sum())) - np.repeat(np.cumsum(ks) - ks, ks))
        items = raw[item_start[:, None] + np.arange(isize)].copy().view(endian + p[2]).ravel()
        vals[p[0]] = (items, ks)
    return vals, pos


def _ply_ascii(body: bytes, elements, src: str) -> dict:
    if b"\x00" in body:
        raise MeshError(src, "unparsable content: binary data inside an ascii PLY file")
    tokens = body.split()
    out, pos = {}, 0
    for e in elements:
        if not e.props or e.count == 0:
            out[e.name] = {p[0]: (np.zeros(0, np.int64), np.zeros(0, np.int64)) if len(p) == 3
                           else np.zeros(0) for p in e.props}
            continue
        res = _ply_ascii_uniform(tokens, e, pos, src)
        if res is None:
            res = _ply_ascii_walk(tokens, e, pos, src)
        out[e.name], pos = res
    return out


def _ply_ascii_uniform(tokens, e, pos, src):
    layout, width = [], 0  # (prop, column of count or None, first column, k)
    for p in e.props:
        if len(p) == 2:
            layout.append((p, None, width, 1))
            width += 1
            continue
        if pos + width >= len(tokens) or not _is_int(tokens[pos + width]):
            return None
        k = int(tokens[pos + width])
        if k < 0 or k > 1 << 16:
            return None
        layout.append((p, width, width + 1, k))
        width += 1 + k
    if pos + width * e.count > len(tokens):
        raise MeshError(src, f"truncated PLY: the file ends inside element "
                        f"'{e.name.decode('latin-1')}'")
    table = _floats(tokens[pos:pos + width * e.count], src,
                    f"PLY {e.name.decode('latin-1')}").reshape(e.count, width)
    vals = {}
    for p, ccol, first, k in layout:
        if ccol is None:
            vals[p[0]] = table[:, first]
            continue
        if not np.all(table[:, ccol] == k):
            return None
        vals[p[0]] = (table[:, first:first + k].ravel(), np.full(e.count, k, np.int64))
    return vals, pos + width * e.count


def _ply_ascii_walk(tokens, e, pos, src):
    n = len(tokens)
    cols = {p[0]: [] for p in e.props}
    counts = {p[0]: [] for p in e.props if len(p) == 3}
    for _ in range(e.count):
        for p in e.props:
            if pos >= n:
                raise MeshError(src, f"truncated PLY: the file ends inside element "
                                f"'{e.name.decode('latin-1')}'")
            if len(p) == 2:
                cols[p[0]].append(tokens[pos])
                pos += 1
                continue
            if not _is_int(tokens[pos]) or int(tokens[pos]) < 0:
                raise MeshError(src, f"unparsable PLY list length {tokens[pos][:40]!r}")
            k = int(tokens[pos])
            if pos + 1 + k > n:
                raise MeshError(src, f"truncated PLY: the file ends inside element "
                                f"'{e.name.decode('latin-1')}'")
            cols[p[0]].extend(tokens[pos + 1:pos + 1 + k])
            counts[p[0]].append(k)
            pos += 1 + k
    what = f"PLY {e.name.decode('latin-1')}"
    vals = {}
    for p in e.props:
        v = _floats(cols[p[0]], src, what)
        vals[p[0]] = v if len(p) == 2 else (v, np.array(counts[p[0]], np.int64))
    return vals, pos


# --------------------------------------------------------------------------------------------
# STL
# --------------------------------------------------------------------------------------------

def _parse_stl(data: bytes, src: str, ext: str) -> _Parsed:
    if len(data) >= 84 and len(data) == 84 + 50 * struct.unpack_from("<I", data, 80)[0]:
        n = struct.unpack_from("<I", data, 80)[0]
        dt = np.dtype([("normal", "<f4", (3,)), ("v", "<f4", (3, 3)), ("attr", "<u2")])
        soup = np.frombuffer(data, dtype=dt, count=n, offset=84)["v"].reshape(-1, 3)
        kind = "binary"
    else:
        soup = _stl_ascii(data, src)
        kind = "ascii"
    soup = soup.astype(np.float64)
    if not np.isfinite(soup).all():
        raise MeshError(src, f"{int((~np.isfinite(soup).all(axis=1)).sum())} STL corners have "
                        "NaN or infinite coordinates")
    vertices, inverse = _weld(soup)
    n_tri = soup.shape[0] // 3
    info = {"stl_format": kind, "stl_corners": int(soup.shape[0])}
    return _Parsed(vertices, inverse, np.full(n_tri, 3, np.int64), "stl", info=info)


def _stl_ascii(data: bytes, src: str) -> np.ndarray:
    if b"\x00" in data:
        raise MeshError(src, "unparsable content: binary data inside an ascii STL file")
    coords = re.findall(rb"\bvertex\s+(\S+)\s+(\S+)\s+(\S+)", data)
    n_loops = len(re.findall(rb"\bendloop\b", data))
    if not re.search(rb"\bendsolid\b", data[-4096:]) and not re.search(rb"\bendsolid\b", data):
        raise MeshError(src, "truncated ascii STL: no 'endsolid' at the end")
    if len(coords) % 3 or len(coords) != 3 * n_loops:
        raise MeshError(src, f"unparsable ascii STL: {len(coords)} 'vertex' lines in "
                        f"{n_loops} facets (each facet needs exactly 3)")
    flat = [c for xyz in coords for c in xyz]
    return _floats(flat, src, "STL vertex").reshape(-1, 3)


def _weld(soup: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Merge exactly coincident points; welded rows in first-appearance order."""
    if soup.shape[0] == 0:
        return soup.reshape(0, 3), np.zeros(0, np.int64)
    first, inverse = unique_rows(soup)
    return soup[first], inverse


# --------------------------------------------------------------------------------------------
# Medit .mesh through libigl (the one format read by a native reader)
# --------------------------------------------------------------------------------------------

_MEDIT_WIDTH = {b"Vertices": 4, b"Triangles": 4, b"Quadrilaterals": 5, b"Tetrahedra": 5,
                b"Edges": 3, b"Hexahedra": 9, b"Corners": 1, b"Ridges": 1,
                b"RequiredVertices": 1, b"Normals": 3, b"Tangents": 3}


def _parse_medit(data: bytes, src: str, ext: str) -> _Parsed:
    if b"\x00" in data:
        raise MeshError(src, "binary Medit (.meshb) is not supported")
    need = 0
    for kw, n in re.findall(rb"\b(" + b"|".join(_MEDIT_WIDTH) + rb")\s+(\d+)", data):
        need += 2 * _MEDIT_WIDTH[kw] * int(n)
    _need(src, "Medit element counts", need, len(data))
    import igl

    failure = None
    with tempfile.TemporaryDirectory() as tmp:
        # libigl picks the reader from the extension; give it the right one.
        target = src
        if ext != ".mesh":
            target = os.path.join(tmp, "mesh.mesh")
            with open(target, "wb") as fh:
                fh.write(data)
        with _quiet_native() as log:
            try:
                v, _tets, f = igl.readMESH(target)
            except Exception as err:  # noqa: BLE001 (libigl: RuntimeError, ValueError, ...)
                failure = err
    if failure is not None:
        said = _first_line(log)
        raise MeshError(src, "unparsable Medit file" + (f" (libigl: {said})" if said else ""))
    v = np.asarray(v, np.float64)
    f = np.asarray(f, np.int64)
    if f.size and f.shape[1] != 3:
        raise MeshError(src, "Medit file: expected triangles")
    return _Parsed(v, f.ravel(), np.full(f.shape[0], 3, np.int64), "medit",
                   info={"reader": "libigl"})


def _first_line(log: list) -> str:
    text = log[0] if log else ""
    return (text.strip().splitlines() or [""])[0][:200]


_NATIVE_LOCK = threading.Lock()


@contextlib.contextmanager
def _quiet_native() -> Iterator[list]:
    """Send C-level stdout/stderr (file descriptors 1 and 2) to a temp file around a native call.

    libigl reports problems with ``printf``/``std::cerr``, which Python cannot capture; the
    user's terminal (and the CLI's one-line error contract) must not see them. Yields a list
    that receives the captured text once the block ends.
    """
    captured: list[str] = []
    with _NATIVE_LOCK:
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
            _flush_c_stdio()
            os.dup2(saved[0], 1)
            os.dup2(saved[1], 2)
            os.close(saved[0])
            os.close(saved[1])
            sink.seek(0)
            captured.append(sink.read().decode("utf-8", "replace"))
            sink.close()


def _flush_c_stdio() -> None:
    """Flush C stdio buffers so buffered native output lands in the sink, not later on screen."""
    try:
        import ctypes

        ctypes.CDLL(None).fflush(None)
    except Exception:  # noqa: BLE001, S110 (not on every platform; best effort)
        pass


_PARSERS = {"off": _parse_off, "obj": _parse_obj, "ply": _parse_ply, "stl": _parse_stl,
            "medit": _parse_medit}

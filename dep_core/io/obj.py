"""Wavefront OBJ reader: ``v`` and ``f`` records (absolute and negative relative indices,
``v/vt/vn`` corners); other records are skipped. A line ending in a backslash continues on the
next line (Rhino writes long faces so); error messages give the file line."""
from __future__ import annotations

import re

import numpy as np

from ..core.errors import MeshError
from ._cells import not_surface_warning
from ._parsing import (
    LineMap,
    Parsed,
    floats,
    gather,
    ints,
    is_int,
    ranges,
    text_lines,
    tokens_per_line,
    with_lf,
)

KEYWORDS = {
    b"v", b"vt", b"vn", b"vp", b"f", b"fo", b"l", b"p", b"o", b"g", b"s", b"usemtl", b"mtllib",
    b"maplib", b"usemap", b"cstype", b"deg", b"bmat", b"step", b"curv", b"curv2", b"surf",
    b"parm", b"trim", b"hole", b"scrv", b"sp", b"end", b"con", b"mg", b"bevel", b"c_interp",
    b"d_interp", b"lod", b"shadow_obj", b"trace_obj", b"ctech", b"stech", b"call", b"csh",
}

#: OBJ records of cells that are not surface cells (ignored with the readers' one warning).
_NOT_SURFACE = {b"l": "line", b"p": "point"}


def parse(data: bytes, src: str, ext: str) -> Parsed:
    lines = [ln.strip() for ln in text_lines(with_lf(data.lstrip(b"\xef\xbb\xbf")), src, "OBJ")]
    joined = 0
    if b"\\" in data:
        lines, joined = _join_continuations(lines)
    vlines = [ln for ln in lines if _is_v(ln)]
    flines = [ln for ln in lines if _is_f(ln)]
    planar: list = []
    vertices = _obj_vertices(vlines, lines, src, planar)
    warnings = []
    if planar:
        warnings.append("the OBJ vertices have two coordinates (x y): read as a planar mesh, "
                        "z = 0")
    unknown = sum(1 for ln in lines if ln and not ln.startswith(b"#")
                  and ln.split(None, 1)[0] not in KEYWORDS)
    if unknown:
        warnings.append(f"{unknown} unrecognised OBJ lines ignored")
    cells = {what: n for key, what in _NOT_SURFACE.items()
             if (n := sum(1 for ln in lines if ln[:2] in (key + b" ", key + b"\t")))}
    if cells:
        warnings.append(not_surface_warning(cells))
    block = b"\n".join(flines)
    if b"-" not in block:  # no relative indices: faces do not depend on their position
        corners, sizes = _obj_faces_absolute(flines, block, lines, src)
    else:
        corners, sizes = _obj_faces_relative(lines, src)
    info = {"obj_continued_lines": joined} if joined else {}
    return Parsed(vertices, corners, sizes, "obj", warnings, info)


def _is_v(ln: bytes) -> bool:
    return ln[:2] in (b"v ", b"v\t")


def _is_f(ln: bytes) -> bool:
    return ln[:2] in (b"f ", b"f\t") or ln[:3] in (b"fo ", b"fo\t")


def _join_continuations(lines: list[bytes]) -> tuple[list[bytes], int]:
    """Join every line ending in a backslash with the next one; the joined line takes the first
    line's place and empty lines the others', so line numbers stay those of the file. Comment
    lines do not continue."""
    out, joined, i = [], 0, 0
    while i < len(lines):
        ln, parts = lines[i], []
        while ln.endswith(b"\\") and not ln.startswith(b"#") and i + 1 < len(lines):
            parts.append(ln[:-1])
            i += 1
            ln = lines[i]
            joined += 1
        if parts:
            out.append(b" ".join(parts + [ln]).strip())
            out.extend([b""] * len(parts))
        else:
            out.append(ln)
        i += 1
    return out, joined


def _line_of(lines: list[bytes], pred, j: int) -> int:
    """The file line number of the j-th line (0-based) for which ``pred`` holds."""
    for n, ln in enumerate(lines):
        if pred(ln):
            if j == 0:
                return n + 1
            j -= 1
    return len(lines)


def _obj_vertices(vlines: list[bytes], lines: list[bytes], src: str,
                  planar: list) -> np.ndarray:
    nv = len(vlines)
    if nv == 0:
        return np.zeros((0, 3))
    block = b"\n".join(vlines)
    tokens = block.split()
    counts = tokens_per_line(block)
    row = LineMap(counts, np.arange(nv))

    def where(i: int, idx=None) -> str:
        j = row.line(int(idx[i]) if idx is not None else i)
        return f" on line {_line_of(lines, _is_v, j)}"

    if (counts == 3).all():  # 'v x y' everywhere: a planar mesh (PyMesh writes 2D OBJ so)
        tokens = [t for i, t in enumerate(tokens) if i % 3]
        xy = floats(tokens, src, "OBJ vertex", lambda i: where(i // 2 * 3 + 1 + i % 2))
        planar.append(nv)
        return np.concatenate([xy.reshape(nv, 2), np.zeros((nv, 1))], axis=1)
    short = np.flatnonzero(counts < 4)
    if short.size:
        i = int(short[0])
        raise MeshError(src, f"OBJ vertex {i + 1} on line {_line_of(lines, _is_v, i)} has "
                        f"{int(counts[i]) - 1} coordinates, expected 3")
    if (counts == 4).all():  # 'v x y z' everywhere
        idx = np.flatnonzero(np.arange(len(tokens)) % 4)
        del tokens[::4]
        return floats(tokens, src, "OBJ vertex", lambda i: where(i, idx)).reshape(nv, 3)
    starts = np.cumsum(counts) - counts  # a 4th value (w) or a colour may follow x y z
    idx = (starts[:, None] + np.arange(1, 4)).ravel()
    return floats(gather(tokens, idx), src, "OBJ vertex",
                  lambda i: where(i, idx)).reshape(nv, 3)


def _obj_corner_token(t: bytes) -> bytes:
    return t.split(b"/", 1)[0]  # 'v/vt/vn', 'v//vn', 'v/vt' -> 'v'


def _obj_faces_absolute(flines, block, lines, src) -> tuple[np.ndarray, np.ndarray]:
    nf = len(flines)
    if nf == 0:
        return np.zeros(0, np.int64), np.zeros(0, np.int64)
    if b"/" in block:
        block = re.sub(rb"/\S*", b"", block)
    tokens = block.split()
    counts = tokens_per_line(block)
    row = LineMap(counts, np.arange(nf))

    def at(idx):
        return lambda i: f" on line {_line_of(lines, _is_f, row.line(int(idx[i])))}"

    if (counts == 4).all():
        pick = np.concatenate([np.arange(1, 4 * nf, 4), np.arange(2, 4 * nf, 4),
                               np.arange(3, 4 * nf, 4)])
        idx = ints(tokens[1::4] + tokens[2::4] + tokens[3::4], src, "OBJ face", at(pick))
        corners = idx.reshape(3, nf).T.ravel()
    else:
        pick = ranges(np.cumsum(counts) - counts + 1, counts - 1)
        corners = ints(gather(tokens, pick), src, "OBJ face", at(pick))
    sizes = counts - 1
    if corners.size and corners.min() == 0:
        first = int(np.flatnonzero(corners == 0)[0])
        face = int(np.searchsorted(np.cumsum(sizes), first, side="right"))
        raise MeshError(src, f"OBJ face index 0 on line {_line_of(lines, _is_f, face)} is "
                        "invalid (OBJ indices start at 1)")
    return corners - 1, sizes


def _obj_faces_relative(lines, src) -> tuple[np.ndarray, np.ndarray]:
    """Faces with negative indices: -1 is the last vertex defined *before* that face."""
    corners, sizes, nv = [], [], 0
    for n, ln in enumerate(lines, 1):
        head = ln[:3]
        if head[:2] in (b"v ", b"v\t"):
            nv += 1
        elif head[:2] in (b"f ", b"f\t") or head in (b"fo ", b"fo\t"):
            t = [_obj_corner_token(x) for x in ln.split()[1:]]
            for x in t:
                if not is_int(x):
                    raise MeshError(src, f"unparsable OBJ face on line {n}: {x[:40]!r} is not "
                                    "an integer")
                i = int(x)
                if i == 0:
                    raise MeshError(src, f"OBJ face index 0 on line {n} is invalid (OBJ indices "
                                    "start at 1)")
                corners.append(i - 1 if i > 0 else nv + i)
            sizes.append(len(t))
    try:
        return np.array(corners, np.int64), np.array(sizes, np.int64)
    except OverflowError:
        raise MeshError(src, "OBJ face: an index is too large (out of range)") from None

"""Wavefront OBJ reader: ``v`` and ``f`` records (absolute and negative relative indices,
``v/vt/vn`` corners); other records are skipped."""
from __future__ import annotations

import re

import numpy as np

from ..core.errors import MeshError
from ._parsing import Parsed, floats, gather, ints, is_int, ranges, text_lines, tokens_per_line

KEYWORDS = {
    b"v", b"vt", b"vn", b"vp", b"f", b"fo", b"l", b"p", b"o", b"g", b"s", b"usemtl", b"mtllib",
    b"maplib", b"usemap", b"cstype", b"deg", b"bmat", b"step", b"curv", b"curv2", b"surf",
    b"parm", b"trim", b"hole", b"scrv", b"sp", b"end", b"con", b"mg", b"bevel", b"c_interp",
    b"d_interp", b"lod", b"shadow_obj", b"trace_obj", b"ctech", b"stech", b"call", b"csh",
}


def parse(data: bytes, src: str, ext: str) -> Parsed:
    lines = [ln.strip() for ln in text_lines(data.lstrip(b"\xef\xbb\xbf"), src, "OBJ")]
    vlines = [ln for ln in lines if ln[:2] in (b"v ", b"v\t")]
    flines = [ln for ln in lines if ln[:2] in (b"f ", b"f\t") or ln[:3] in (b"fo ", b"fo\t")]
    vertices = _obj_vertices(vlines, src)
    warnings = []
    unknown = sum(1 for ln in lines if ln and not ln.startswith(b"#")
                  and ln.split(None, 1)[0] not in KEYWORDS)
    if unknown:
        warnings.append(f"{unknown} unrecognised OBJ lines ignored")
    block = b"\n".join(flines)
    if b"-" not in block:  # no relative indices: faces do not depend on their position
        corners, sizes = _obj_faces_absolute(flines, block, src)
    else:
        corners, sizes = _obj_faces_relative(lines, src)
    return Parsed(vertices, corners, sizes, "obj", warnings)


def _obj_vertices(vlines: list[bytes], src: str) -> np.ndarray:
    nv = len(vlines)
    if nv == 0:
        return np.zeros((0, 3))
    block = b"\n".join(vlines)
    tokens = block.split()
    counts = tokens_per_line(block)
    short = np.flatnonzero(counts < 4)
    if short.size:
        i = int(short[0])
        raise MeshError(src, f"OBJ vertex {i + 1} has {int(counts[i]) - 1} coordinates, "
                        "expected 3")
    if (counts == 4).all():  # 'v x y z' everywhere
        del tokens[::4]
        return floats(tokens, src, "OBJ vertex").reshape(nv, 3)
    starts = np.cumsum(counts) - counts  # a 4th value (w) or a colour may follow x y z
    idx = (starts[:, None] + np.arange(1, 4)).ravel()
    return floats(gather(tokens, idx), src, "OBJ vertex").reshape(nv, 3)


def _obj_corner_token(t: bytes) -> bytes:
    return t.split(b"/", 1)[0]  # 'v/vt/vn', 'v//vn', 'v/vt' -> 'v'


def _obj_faces_absolute(flines, block, src) -> tuple[np.ndarray, np.ndarray]:
    nf = len(flines)
    if nf == 0:
        return np.zeros(0, np.int64), np.zeros(0, np.int64)
    if b"/" in block:
        block = re.sub(rb"/\S*", b"", block)
    tokens = block.split()
    counts = tokens_per_line(block)
    if (counts == 4).all():
        idx = ints(tokens[1::4] + tokens[2::4] + tokens[3::4], src, "OBJ face")
        corners = idx.reshape(3, nf).T.ravel()
    else:
        starts = np.cumsum(counts) - counts
        corners = ints(gather(tokens, ranges(starts + 1, counts - 1)), src, "OBJ face")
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
                if not is_int(x):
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

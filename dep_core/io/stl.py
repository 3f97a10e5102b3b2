"""STL reader (ASCII and binary): a triangle soup whose exactly coincident corners are welded in
first-appearance order."""
from __future__ import annotations

import re
import struct

import numpy as np

from ..core.errors import MeshError
from ..core.mesh import unique_rows
from ._parsing import Parsed, floats, with_lf


def parse(data: bytes, src: str, ext: str) -> Parsed:
    if len(data) >= 84 and len(data) == 84 + 50 * struct.unpack_from("<I", data, 80)[0]:
        n = struct.unpack_from("<I", data, 80)[0]
        dt = np.dtype([("normal", "<f4", (3,)), ("v", "<f4", (3, 3)), ("attr", "<u2")])
        soup = np.frombuffer(data, dtype=dt, count=n, offset=84)["v"].reshape(-1, 3)
        kind = "binary"
    else:
        soup = _stl_ascii(with_lf(data), src)  # (lines may end in CR alone)
        kind = "ascii"
    soup = soup.astype(np.float64)
    if not np.isfinite(soup).all():
        raise MeshError(src, f"{int((~np.isfinite(soup).all(axis=1)).sum())} STL corners have "
                        "NaN or infinite coordinates")
    vertices, inverse = _weld(soup)
    n_tri = soup.shape[0] // 3
    info = {"stl_format": kind, "stl_corners": int(soup.shape[0])}
    return Parsed(vertices, inverse, np.full(n_tri, 3, np.int64), "stl", info=info)


_VERTEX = re.compile(rb"\bvertex\s+(\S+)\s+(\S+)\s+(\S+)")


def _stl_ascii(data: bytes, src: str) -> np.ndarray:
    if b"\x00" in data:
        raise MeshError(src, "unparsable content: binary data inside an ascii STL file")
    coords = _VERTEX.findall(data)
    n_loops = len(re.findall(rb"\bendloop\b", data))
    if not re.search(rb"\bendsolid\b", data[-4096:]) and not re.search(rb"\bendsolid\b", data):
        raise MeshError(src, "truncated ascii STL: no 'endsolid' at the end")
    if len(coords) % 3 or len(coords) != 3 * n_loops:
        raise MeshError(src, f"unparsable ascii STL: {len(coords)} 'vertex' lines in "
                        f"{n_loops} facets (each facet needs exactly 3)")
    flat = [c for xyz in coords for c in xyz]

    def where(i: int) -> str:  # the line of the i-th coordinate (for the message only)
        for k, m in enumerate(_VERTEX.finditer(data)):
            if k == i // 3:
                line = data.count(b"\n", 0, m.start()) + 1
                return f" on line {line}"
        return ""

    return floats(flat, src, "STL vertex", where).reshape(-1, 3)


def _weld(soup: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Merge exactly coincident points; welded rows in first-appearance order."""
    if soup.shape[0] == 0:
        return soup.reshape(0, 3), np.zeros(0, np.int64)
    first, inverse = unique_rows(soup)
    return soup[first], inverse

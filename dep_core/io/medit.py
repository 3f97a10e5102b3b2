"""Medit ``.mesh`` reader through libigl, with its printing kept off the terminal."""
from __future__ import annotations

import re

import numpy as np

from ..core.errors import MeshError
from ._parsing import Parsed, check_size, file_with, first_line, quiet_native

_MEDIT_WIDTH = {b"Vertices": 4, b"Triangles": 4, b"Quadrilaterals": 5, b"Tetrahedra": 5,
                b"Edges": 3, b"Hexahedra": 9, b"Corners": 1, b"Ridges": 1,
                b"RequiredVertices": 1, b"Normals": 3, b"Tangents": 3}


def parse(data: bytes, src: str, ext: str) -> Parsed:
    if b"\x00" in data:
        raise MeshError(src, "binary Medit (.meshb) is not supported")
    need = 0
    for kw, n in re.findall(rb"\b(" + b"|".join(_MEDIT_WIDTH) + rb")\s+(\d+)", data):
        need += 2 * _MEDIT_WIDTH[kw] * int(n)
    check_size(src, "Medit element counts", need, len(data))
    import igl

    failure = None
    # libigl reads a file and picks the reader from its extension: give it one that is right
    with file_with(data, src if ext == ".mesh" else "", ".mesh") as target, \
            quiet_native() as log:
        try:
            v, _tets, f = igl.readMESH(target)
        except Exception as err:  # noqa: BLE001 (libigl: RuntimeError, ValueError, ...)
            failure = err
    if failure is not None:
        said = first_line(log)
        raise MeshError(src, "unparsable Medit file" + (f" (libigl: {said})" if said else ""))
    v = np.asarray(v, np.float64)
    f = np.asarray(f, np.int64)
    tets = np.asarray(_tets)
    if f.size == 0 and tets.size:
        raise MeshError(src, f"a volume mesh ({tets.shape[0]} tetrahedra) with no triangles: DEP "
                        "needs a surface mesh (extract its boundary first)")
    if f.size and f.shape[1] != 3:
        raise MeshError(src, "Medit file: expected triangles")
    return Parsed(v, f.ravel(), np.full(f.shape[0], 3, np.int64), "medit",
                   info={"reader": "libigl"})

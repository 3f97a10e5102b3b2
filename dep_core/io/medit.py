"""Medit ``.mesh`` reader (ASCII; the binary ``.meshb`` is refused by name): our own.

A Medit file is a list of keywords, most followed by a count and that many records of numbers
(line breaks carry no meaning; ``#`` starts a comment). Read here (docs/SPEC.md §4):

* ``Dimension`` 3, or 2 (a planar mesh: z = 0); ``Vertices`` (coordinates and a reference);
* the surface elements ``Triangles`` and ``Quadrilaterals`` (and their second-order forms
  ``TrianglesP2``, ``QuadrilateralsQ2``, read by their corners) are the faces, in file order;
* the other elements (``Edges``, ``Tetrahedra``, ``Hexahedra``, ``Prisms``, ``Pyramids``, ...)
  are ignored with the warning every reader gives for cells that are not surface cells
  (:mod:`._cells`); a file with volume elements only is refused as a volume mesh;
* every other section (``Corners``, ``Ridges``, ``RequiredVertices``, ``Normals``,
  ``Tangents``, ``NormalAtVertices``, ...: annotations of vertices and edges) is skipped.

Declared counts are checked against the size of their section before anything is allocated;
errors name the file line. libigl's reader, used before, knew only triangles and tetrahedra in
3-D and refused the rest in its own words.
"""
from __future__ import annotations

import re
import warnings

import numpy as np

from ..core.errors import MeshError
from ._cells import from_blocks, kind_of
from ._parsing import (
    Parsed,
    check_size,
    count_tokens,
    floats,
    ints,
    line_of_token,
    with_lf,
)

#: Element sections: keyword -> (meshio cell type, nodes per element); each record is the nodes
#: (1-based) and a reference number.
ELEMENTS = {
    b"Edges": ("line", 2), b"Triangles": ("triangle", 3), b"Quadrilaterals": ("quad", 4),
    b"Tetrahedra": ("tetra", 4), b"Hexahedra": ("hexahedron", 8), b"Prisms": ("wedge", 6),
    b"Pyramids": ("pyramid", 5), b"EdgesP2": ("line3", 3), b"TrianglesP2": ("triangle6", 6),
    b"QuadrilateralsQ2": ("quad9", 9), b"TetrahedraP2": ("tetra10", 10),
    b"HexahedraQ2": ("hexahedron27", 27),
}
#: A keyword: a word that starts a line and starts with a letter (numbers such as ``1e5`` start
#: with a digit; ``nan`` and ``inf`` are values, for validation to refuse; a word inside a
#: record is a value that is not a number, and named as such).
_WORD = re.compile(rb"\n[ \t]*([A-Za-z][A-Za-z0-9_]*)(?!\S)")
_NOT_KEYWORDS = {b"nan", b"inf", b"infinity"}
_COMMENT = re.compile(rb"#[^\n]*")
_FIRST = re.compile(rb"\s*(\S+)")


def parse(data: bytes, src: str, ext: str) -> Parsed:
    if b"\x00" in data:
        raise MeshError(src, "binary Medit (.meshb) is not supported")
    text = _COMMENT.sub(b"", with_lf(data))  # comments out, line numbers kept
    dim, version, points, blocks, skipped = 3, None, None, [], []
    for word, section, line in _sections(text):
        if word == b"End":
            break
        if word in (b"MeshVersionFormatted", b"Dimension"):
            number = _first(section)
            if not number.isdigit():
                raise MeshError(src, f"unparsable Medit file: '{word.decode()}' on line {line} "
                                f"is followed by {number[:20]!r}, not a number")
            if word == b"Dimension":
                dim = int(number)
                if dim not in (2, 3):
                    raise MeshError(src, f"Medit Dimension {dim} (line {line}): only 2 and 3 "
                                    "are read")
            else:
                version = int(number)
        elif word == b"Vertices":
            table = _records(section, dim + 1, "vertices", line, src, integers=False)
            points = table[:, :dim]
        elif word in ELEMENTS:
            cell_type, nodes = ELEMENTS[word]
            if kind_of(cell_type) == "surface":
                table = _records(section, nodes + 1, word.decode(), line, src, integers=True)
                cells = table[:, :nodes] - 1
            else:  # left out (volumes, edges): counted, not read (they may be most of the file)
                cells = np.zeros((_count(section, nodes + 1, word.decode(), line, src), 0),
                                 np.int64)
            blocks.append((cell_type, cells, word.decode(), line))
        else:
            skipped.append(word.decode("latin-1"))
    if points is None:
        raise MeshError(src, "the Medit file has no Vertices section")
    if len(points) == 0:
        raise MeshError(src, "the mesh has no vertices (the Medit file declares 0 vertices)")
    for _type, cells, word, line in blocks:
        _check_indices(cells, len(points), word, line, src)
    info = {"reader": "own", "medit_dimension": dim, "medit_version": version}
    if skipped:
        info["medit_sections_skipped"] = sorted(set(skipped))
    return from_blocks(points, [(t, c) for t, c, _w, _l in blocks], src, "medit", "Medit file",
                       info)


def _sections(text: bytes):
    """``(keyword, the bytes up to the next keyword, line of the keyword)`` in file order."""
    text = b"\n" + text  # (a keyword follows an LF: the search jumps from LF to LF)
    found = [m for m in _WORD.finditer(text) if m.group(1).lower() not in _NOT_KEYWORDS]
    line, pos = 0, 0
    for i, m in enumerate(found):
        line += text.count(b"\n", pos, m.start(1))
        pos = m.start(1)
        end = found[i + 1].start(1) if i + 1 < len(found) else len(text)
        yield m.group(1), text[m.end(1):end], line


def _first(section: bytes) -> bytes:
    """The first word of a section (its count), or b'' if it has none."""
    m = _FIRST.match(section)
    return m.group(1) if m else b""


def _records(section: bytes, width: int, what: str, line: int, src: str,
             integers: bool) -> np.ndarray:
    """The ``(count, width)`` table of a section that starts with its count."""
    count = _first(section)
    if not count.isdigit():
        raise MeshError(src, f"unparsable Medit file: section '{what}' on line {line} starts "
                        f"with {count[:20] or b'nothing'!r}, not a count")
    n = int(count)
    check_size(src, f"{n} {what} (Medit section on line {line})", 2 * n * width,
               len(section))
    try:  # C speed, no token list; text that is not numbers: the checked path says where
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", DeprecationWarning)
            flat = np.fromstring(section, dtype=np.float64, sep=" ")
    except ValueError:
        flat = np.zeros(0)
    if flat.size == 1 + n * width and (not integers or np.array_equal(flat, np.round(flat))):
        table = flat[1:].reshape(n, width)
        return table.astype(np.int64) if integers else table
    return _records_checked(section, n, width, what, line, src, integers)


def _count(section: bytes, width: int, what: str, line: int, src: str) -> int:
    """The number of records of a section that is not read, checked against its numbers."""
    count = _first(section)
    n = int(count) if count.isdigit() else -1
    if n < 0 or count_tokens(section) != 1 + n * width:
        _records_checked(section, max(n, 0), width, what, line, src, integers=True)  # raises
    return n


def _records_checked(section: bytes, n: int, width: int, what: str, line: int, src: str,
                     integers: bool) -> np.ndarray:
    """The table, token by token, or the error naming the line of what is wrong."""
    values = section.split()
    have = len(values) - 1
    if have < n * width:
        raise MeshError(src, f"truncated Medit file: section '{what}' on line {line} declares "
                        f"{n} records of {width} numbers but holds {have} numbers")
    if have > n * width:
        extra = line_of_token(section, 1 + n * width, line)
        raise MeshError(src, f"unparsable Medit file: {have - n * width} numbers after the {n} "
                        f"records of section '{what}' (line {line}), from line {extra} (a "
                        "wrong count, or an unknown keyword)")

    def where(i: int) -> str:
        return f" on line {line_of_token(section, 1 + i, line)}"

    numbers = ints if integers else floats
    return numbers(values[1:], src, f"Medit {what}", where).reshape(n, width)


def _check_indices(cells: np.ndarray, n_points: int, what: str, line: int, src: str) -> None:
    """Vertex numbers run from 1 to the number of vertices; name the first that does not."""
    if cells.size == 0:
        return
    bad = np.flatnonzero((cells < 0) | (cells >= n_points))
    if bad.size:
        row = int(bad[0]) // cells.shape[1]
        raise MeshError(src, f"Medit {what} record {row + 1} (section on line {line}) uses "
                        f"vertex {int(cells.flat[bad[0]]) + 1}, but vertices are numbered 1 to "
                        f"{n_points}")

"""Gmsh ``.msh`` reader: versions 2.2, 4.0 and 4.1 (ASCII and binary) through meshio, the old
MSH 1.0 (``$NOD`` ... ``$ELM``, ASCII) by our own small reader.

Declared node and element counts are checked against the file size first (as for the own
parsers); meshio then reads the file, with its printing kept off the terminal, without the
sections a surface does not need (node and element data; MSH 4's entities, whose physical tags
meshio cannot combine when only some entities have one). The nodes are the file's nodes in file
order; the surface elements (triangles, quadrangles, their second-order forms) are the faces;
points, lines and volume elements are ignored with a warning, and a volume mesh without surface
elements is refused (docs/SPEC.md §4). An ASCII file may have its lines end in CR alone.
"""
from __future__ import annotations

import re

import numpy as np

from ..core.errors import MeshError
from ._cells import from_blocks, library_reason, meshio_blocks
from ._parsing import (
    HEADER_SCAN,
    Parsed,
    check_size,
    cr_line_ends,
    file_with,
    floats,
    ints,
    line_of_token,
    quiet_library,
    with_lf,
)

_UNNEEDED = (rb"(?s)(?:^|(?<=\n))\$({})[ \t]*\r?\n"
             rb".*?\$End\1[ \t]*(?:\r?\n|$)")
_DATA_SECTION = re.compile(_UNNEEDED.replace(b"{}", b"NodeData|ElementData|ElementNodeData"))
_V4_SECTION = re.compile(_UNNEEDED.replace(b"{}", b"NodeData|ElementData|ElementNodeData|"
                                                  b"Entities|PartitionedEntities"))
#: Gmsh element type numbers (MSH 1.0 and 2.2) -> meshio cell type names (``_cells``).
_TYPES = {1: "line", 2: "triangle", 3: "quad", 4: "tetra", 5: "hexahedron", 6: "wedge",
          7: "pyramid", 8: "line3", 9: "triangle6", 10: "quad9", 11: "tetra10",
          12: "hexahedron27", 13: "wedge18", 14: "pyramid14", 15: "vertex", 16: "quad8",
          17: "hexahedron20", 18: "wedge15", 19: "pyramid13"}


def parse(data: bytes, src: str, ext: str) -> Parsed:
    head = data[:HEADER_SCAN]
    if head.lstrip().startswith(b"$NOD"):
        return _msh1(with_lf(data), src)
    m = re.search(rb"\$MeshFormat\s+(\S+)\s+(\S+)", head)
    if m is None:
        raise MeshError(src, "unparsable Gmsh file: no $MeshFormat section")
    version = m.group(1).decode("latin-1")
    if not version.startswith(("2", "4")):
        raise MeshError(src, f"Gmsh format version {version[:10]!r} is not supported (2.2, 4.0 "
                        "and 4.1 are)")
    binary = m.group(2) == b"1"
    if cr_line_ends(head):
        if binary:
            raise MeshError(src, "a binary Gmsh file whose lines end in CR alone (classic Mac "
                            "OS line ends): its binary data cannot be told from them; write it "
                            "again, in ASCII or with LF line ends")
        data = with_lf(data)
    need = 0
    nodes = re.search(rb"\$Nodes\s+(\d+)(?:\s+(\d+))?", data)
    elems = re.search(rb"\$Elements\s+(\d+)(?:\s+(\d+))?", data)
    v4 = version.startswith("4")
    declared = []
    for found, per in ((nodes, 8), (elems, 4)):
        count = None
        if found is not None:
            count = int(found.group(2) if v4 and found.group(2) else found.group(1))
            need += per * count
        declared.append(count)
    if declared[0] == 0:
        raise MeshError(src, "the mesh has no vertices (the Gmsh file declares 0 nodes)")
    check_size(src, " and ".join(f"{n} {what}" for n, what in zip(declared, ("nodes", "elements"))
                                 if n is not None) or "Gmsh sections", need, len(data))
    import meshio

    failure = None
    # the post-processing sections (fields on nodes and elements) are not needed, and meshio
    # refuses files whose field sizes it does not expect: read the mesh without them. Nor are
    # MSH 4's entities (physical groups): meshio fails on a file where some entities have a
    # physical tag and others not ("Incompatible cell data 'gmsh:physical'"), a valid file
    unneeded = _V4_SECTION if v4 else _DATA_SECTION
    left_out = sorted({m.group(1).decode() for m in unneeded.finditer(data)})
    stripped = unneeded.sub(b"", data) if left_out else None
    with quiet_library("meshio") as messages, \
            file_with(data if stripped is None else stripped, src, ".msh") as target:
        try:
            mesh = meshio.read(target, file_format="gmsh")
        except (Exception, SystemExit) as err:  # noqa: BLE001 (meshio may even call sys.exit)
            failure = err
    if failure is not None:
        reason = library_reason(failure, messages, target)
        raise MeshError(src, f"unparsable Gmsh file (meshio: {reason})")
    info = {"reader": "meshio", "gmsh_version": version,
            "gmsh_data_sections_skipped": any(n.endswith("Data") for n in left_out),
            "gmsh_sections_skipped": left_out,
            "gmsh_encoding": "binary" if binary else "ascii"}
    parsed = from_blocks(mesh.points, meshio_blocks(mesh), src, "gmsh", "Gmsh file", info)
    parsed.warnings.extend(f"meshio: {m}" for m in messages)
    return parsed


# --------------------------------------------------------------------------------------------
# MSH 1.0 (our own: meshio does not read it)
# --------------------------------------------------------------------------------------------

def _msh1(data: bytes, src: str) -> Parsed:
    """An MSH 1.0 file: ``$NOD`` (count, then ``number x y z`` per node) and ``$ELM`` (count,
    then ``number type physical elementary n-nodes node...`` per element). Node numbers are
    labels, not positions: the vertices are the nodes in file order."""
    nod = _msh1_section(data, b"NOD", src)
    elm = _msh1_section(data, b"ELM", src)
    (n_nodes, nod_body, nod_line), (n_elems, elm_body, elm_line) = nod, elm
    if n_nodes == 0:
        raise MeshError(src, "the mesh has no vertices (the Gmsh file declares 0 nodes)")
    check_size(src, f"{n_nodes} nodes and {n_elems} elements", 2 * (4 * n_nodes + 6 * n_elems),
               len(nod_body) + len(elm_body))
    tokens = nod_body.split()
    if len(tokens) != 4 * n_nodes:
        raise MeshError(src, f"unparsable Gmsh file: $NOD (line {nod_line}) declares {n_nodes} "
                        f"nodes of 4 numbers but holds {len(tokens)} numbers")
    table = floats(tokens, src, "Gmsh node", lambda i: f" on line "
                   f"{line_of_token(nod_body, i, nod_line + 1)}").reshape(n_nodes, 4)
    labels = table[:, 0].astype(np.int64)
    points = table[:, 1:]
    values = ints(elm_body.split(), src, "Gmsh element", lambda i: f" on line "
                  f"{line_of_token(elm_body, i, elm_line + 1)}")
    blocks = _msh1_elements(values, n_elems, src, elm_line)
    index = _label_index(labels, src)
    info = {"reader": "own", "gmsh_version": "1.0", "gmsh_encoding": "ascii"}
    return from_blocks(points, [(t, index(c, t)) for t, c in blocks], src, "gmsh",
                       "Gmsh file", info)


def _msh1_section(data: bytes, name: bytes, src: str) -> tuple[int, bytes, int]:
    """(declared count, the records, line of the count) of section ``$name ... $ENDname``."""
    m = re.search(rb"(?m)^[ \t]*\$" + name + rb"[ \t]*\r?\n[ \t]*(\S+)[^\n]*\n", data)
    if m is None:
        raise MeshError(src, f"unparsable Gmsh 1.0 file: no ${name.decode()} section with a "
                        "count")
    if not m.group(1).isdigit():
        raise MeshError(src, f"unparsable Gmsh 1.0 file: ${name.decode()} is followed by "
                        f"{m.group(1)[:20]!r}, not a count")
    end = data.find(b"$END" + name, m.end())
    if end < 0:
        raise MeshError(src, f"truncated Gmsh file: no $END{name.decode()} after "
                        f"${name.decode()}")
    return int(m.group(1)), data[m.end():end], data.count(b"\n", 0, m.start()) + 2


def _msh1_elements(values: np.ndarray, n: int, src: str, line: int) -> list:
    """``[(cell type, (k, nodes) node labels)]`` in file order from the ``$ELM`` numbers."""
    if n and values.size >= 5 and values.size == n * (5 + values[4]) and \
            (values.reshape(n, -1)[:, 4] == values[4]).all():
        rows = values.reshape(n, -1)  # one kind of element (the usual case): no walk
        starts, ks = np.arange(n) * rows.shape[1], np.full(n, values[4])
    else:
        starts, ks, pos = np.zeros(n, np.int64), np.zeros(n, np.int64), 0
        for i in range(n):  # elements of different sizes: walk them
            if pos + 5 > values.size or pos + 5 + values[pos + 4] > values.size:
                raise MeshError(src, f"truncated Gmsh file: $ELM (line {line}) declares {n} "
                                f"elements, the file ends in element {i + 1}")
            starts[i], ks[i] = pos, values[pos + 4]
            pos += 5 + int(values[pos + 4])
        if pos != values.size:
            raise MeshError(src, f"unparsable Gmsh file: {values.size - pos} numbers after the "
                            f"{n} elements of $ELM (line {line})")
    types = values[starts + 1] if n else np.zeros(0, np.int64)
    blocks = []
    cut = np.flatnonzero(np.diff(types) != 0) + 1 if n else []
    for run in np.split(np.arange(n), cut):  # runs of one type, in file order
        if run.size == 0:
            continue
        t, k = int(types[run[0]]), ks[run]
        name = _TYPES.get(t, f"Gmsh element type {t}")
        if (k == k[0]).all():
            cells = values[starts[run, None] + 5 + np.arange(int(k[0]))]
        else:
            cells = [values[s + 5:s + 5 + int(c)] for s, c in zip(starts[run], k)]
        blocks.append((name, cells))
    return blocks


def _label_index(labels: np.ndarray, src: str):
    """``index(cells, what)``: node labels to vertex rows (names a label that is no node)."""
    order = np.argsort(labels, kind="stable")
    ordered = labels[order]
    if ordered.size > 1 and (ordered[1:] == ordered[:-1]).any():
        dup = int(ordered[1:][ordered[1:] == ordered[:-1]][0])
        raise MeshError(src, f"Gmsh node number {dup} is given to two nodes")

    def index(cells, what: str):
        if isinstance(cells, list):
            return [index(c, what) for c in cells]
        at = np.clip(np.searchsorted(ordered, cells), 0, ordered.size - 1)
        missing = ordered[at] != cells
        if missing.any():
            raise MeshError(src, f"a Gmsh {what} element uses node {int(cells[missing][0])}, "
                            "which the $NOD section does not define")
        return order[at]

    return index

"""Gmsh ``.msh`` reader (versions 2.2, 4.0 and 4.1, ASCII and binary) through meshio.

Declared node and element counts are checked against the file size first (as for the own
parsers); meshio then reads the file, with its printing kept off the terminal. The nodes are the
file's nodes in file order; the surface elements (triangles, quadrangles, their second-order
forms) are the faces; points, lines and volume elements are ignored with a warning, and a volume
mesh without surface elements is refused (docs/SPEC.md §4).
"""
from __future__ import annotations

import re

from ..core.errors import MeshError
from ._cells import from_blocks, library_reason, meshio_blocks
from ._parsing import HEADER_SCAN, Parsed, check_size, file_with, quiet_library

_DATA_SECTION = re.compile(rb"(?s)(?:^|(?<=\n))\$(NodeData|ElementData|ElementNodeData)[ \t]*\r?\n"
                           rb".*?\$End\1[ \t]*(?:\r?\n|$)")


def parse(data: bytes, src: str, ext: str) -> Parsed:
    head = data[:HEADER_SCAN]
    m = re.search(rb"\$MeshFormat\s+(\S+)\s+(\S+)", head)
    if m is None:
        raise MeshError(src, "unparsable Gmsh file: no $MeshFormat section")
    version = m.group(1).decode("latin-1")
    if not version.startswith(("2", "4")):
        raise MeshError(src, f"Gmsh format version {version[:10]!r} is not supported (2.2, 4.0 "
                        "and 4.1 are)")
    binary = m.group(2) == b"1"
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
    # refuses files whose field sizes it does not expect: read the mesh without them
    stripped = _DATA_SECTION.sub(b"", data) if _DATA_SECTION.search(data) else None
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
            "gmsh_data_sections_skipped": stripped is not None,
            "gmsh_encoding": "binary" if binary else "ascii"}
    parsed = from_blocks(mesh.points, meshio_blocks(mesh), src, "gmsh", "Gmsh file", info)
    parsed.warnings.extend(f"meshio: {m}" for m in messages)
    return parsed

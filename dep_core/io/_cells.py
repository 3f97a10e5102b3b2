"""Cell blocks (as meshio and VTK hand them over) to the readers' :class:`Parsed` record: the
surface cells become polygons, everything else is counted and named.

The rules (docs/SPEC.md §4), shared by the VTK and Gmsh readers:

* points are the file's points, in file order (none merged: a point no surface cell uses is an
  unreferenced vertex, with the usual warning);
* surface cells are triangles, quads, pixels (a quad with VTK's corner order), polygons and
  triangle strips, and their second-order forms (``triangle6``, ``quad8``, ...), read by their
  corners (the mid-side nodes are left unreferenced, with a warning);
* volume cells (tetrahedra, hexahedra, ...) and lower-dimensional ones (vertices, lines) are not
  a surface: they are ignored with one warning; a file with volume cells only is refused with a
  reason that says so (extract its boundary surface first).
"""
from __future__ import annotations

import numpy as np

from ..core.errors import MeshError
from ._parsing import Parsed

#: Surface cell types: the number of corners read (None: as many as the cell has).
SURFACE = {
    "triangle": 3, "quad": 4, "polygon": None, "pixel": 4, "triangle_strip": None,
    "triangle6": 3, "triangle7": 3, "quad8": 4, "quad9": 4,
}
SECOND_ORDER = {"triangle6", "triangle7", "quad8", "quad9"}
VOLUME_PREFIXES = ("tetra", "hexahedron", "wedge", "pyramid", "penta_prism", "hexa_prism",
                   "polyhedron", "voxel")
LOWER = ("vertex", "line", "polyline", "poly_vertex")


def kind_of(cell_type: str) -> str:
    """'surface', 'volume', 'lower' or 'other' for a meshio cell-type name."""
    if cell_type in SURFACE:
        return "surface"
    if cell_type.startswith(VOLUME_PREFIXES):
        return "volume"
    if cell_type.startswith(LOWER):
        return "lower"
    return "other"


def from_blocks(points, blocks, src: str, fmt: str, what: str,
                info: dict | None = None) -> Parsed:
    """``blocks``: ``[(cell_type, cells)]`` in file order, with ``cells`` an ``(n, k)`` array, a
    list of index sequences, or a ``(flat indices, sizes)`` pair (cells of varying length)."""
    with np.errstate(all="ignore"):  # NaN and overflow are refused by the caller, not printed
        points = np.asarray(points, dtype=np.float64)
    if points.ndim != 2 or points.shape[1] not in (2, 3):
        raise MeshError(src, f"{what}: points of shape {points.shape}, expected (N, 3)")
    if points.shape[1] == 2:  # a planar mesh: z = 0
        points = np.concatenate([points, np.zeros((points.shape[0], 1))], axis=1)
    corners, sizes, skipped, second = [], [], {}, 0
    for cell_type, cells in blocks:
        kind = kind_of(cell_type)
        flat, ks = _flat(cells, SURFACE.get(cell_type))
        if ks.size == 0:
            continue
        if kind != "surface":
            skipped[cell_type] = skipped.get(cell_type, 0) + int(ks.size)
            continue
        if cell_type == "triangle_strip":
            tri = strip_triangles(flat, ks, src)
            flat, ks = tri.ravel(), np.full(tri.shape[0], 3, np.int64)
        elif cell_type == "pixel":  # VTK pixel corners 0 1 3 2 go round as 0 1 2 3
            flat = flat.reshape(-1, 4)[:, [0, 1, 3, 2]].ravel()
        corners.append(flat)
        sizes.append(ks)
        if cell_type in SECOND_ORDER:
            second += int(ks.size)
    warnings = []
    volume = {t: n for t, n in skipped.items() if kind_of(t) == "volume"}
    if not corners:
        if volume:
            listed = ", ".join(f"{n} {t}" for t, n in volume.items())
            raise MeshError(src, f"a volume mesh ({listed} cells) with no surface cells: DEP "
                            "needs a surface mesh (extract its boundary first)")
        if skipped:
            listed = ", ".join(f"{n} {t}" for t, n in skipped.items())
            raise MeshError(src, f"the mesh has no faces, only {listed} cells; DEP needs a "
                            "triangle mesh")
        raise MeshError(src, "the mesh has no faces (a point cloud); DEP needs a triangle mesh")
    if skipped:
        warnings.append(not_surface_warning(skipped))
    if second:
        warnings.append(f"{second} second-order surface cells read by their corners (mid-side "
                        "nodes left out)")
    return Parsed(points, np.concatenate(corners), np.concatenate(sizes), fmt, warnings,
                  info or {})


def not_surface_warning(counts: dict[str, int]) -> str:
    """The one warning of every reader for the cells it leaves out because they are not surface
    cells (volume cells, lines, points), with their number by kind.

    >>> not_surface_warning({"tetra": 24013, "line": 12})
    '24025 cells that are not surface cells ignored (24013 tetra, 12 line)'
    >>> not_surface_warning({"hexahedron": 1})
    '1 cell that is not a surface cell ignored (1 hexahedron)'
    """
    total = sum(counts.values())
    listed = ", ".join(f"{n} {kind}" for kind, n in counts.items())
    what = "cell that is not a surface cell" if total == 1 else "cells that are not surface cells"
    return f"{total} {what} ignored ({listed})"


def _flat(cells, corners_read) -> tuple[np.ndarray, np.ndarray]:
    """(flat indices, corners per cell) of one block, keeping the first ``corners_read``
    corners of each cell when given (second-order cells)."""
    if isinstance(cells, tuple):
        flat, ks = (np.asarray(x, np.int64) for x in cells)
        return flat, ks
    if isinstance(cells, np.ndarray) and cells.ndim == 2:
        k = cells.shape[1] if corners_read is None else min(corners_read, cells.shape[1])
        return (np.asarray(cells[:, :k], np.int64).ravel(),
                np.full(cells.shape[0], k, np.int64))
    rows = [np.asarray(c, np.int64).ravel() for c in cells]
    if corners_read is not None:
        rows = [r[:corners_read] for r in rows]
    flat = np.concatenate(rows) if rows else np.zeros(0, np.int64)
    return flat, np.array([r.size for r in rows], np.int64)


def strip_triangles(items: np.ndarray, sizes: np.ndarray, src: str) -> np.ndarray:
    """Decode triangle strips: ``(M, 3)`` triangles from index lists where -1 restarts a strip.

    Strip ``(a, b, c, d, e)`` gives ``(a, b, c), (c, b, d), (c, d, e)``: every second triangle is
    flipped so that all keep the strip's orientation (the convention of OpenGL and VTK).
    Triangles with a repeated index (used to join strips) are kept, as any zero-area face.
    """
    items = np.asarray(items, np.int64)
    sizes = np.asarray(sizes, np.int64)
    if items.size and items.min() < -1:
        raise MeshError(src, f"triangle strip index {int(items.min())} (only -1, a restart, "
                        "may be negative)")
    # one stream with a -1 between strips: then every maximal run of indices >= 0 is a strip
    ends = np.cumsum(sizes)
    flat = np.insert(items, ends[:-1], -1) if sizes.size > 1 else items
    n = flat.size
    if n < 3:
        return np.zeros((0, 3), np.int64)
    ok = flat >= 0
    start = np.flatnonzero(ok[:-2] & ok[1:-1] & ok[2:])  # first corner of each triangle
    # position of each triangle inside its run, for the alternating orientation
    run_start = np.where(np.concatenate([[True], ~ok[:-1]]) & ok, np.arange(n), 0)
    run_start = np.maximum.accumulate(run_start)
    odd = (start - run_start[start]) % 2 == 1
    a, b, c = flat[start], flat[start + 1], flat[start + 2]
    return np.stack([np.where(odd, b, a), np.where(odd, a, b), c], axis=1)


def meshio_blocks(mesh) -> list:
    """``[(cell_type, cells)]`` of a meshio Mesh."""
    return [(block.type, block.data) for block in mesh.cells]


def library_reason(err: BaseException, messages: list[str], src: str | None = None) -> str:
    """A one-line reason from a library's exception (or, if it has no text, what it printed);
    the file's own path, which the message already starts with, is left out."""
    text = "" if isinstance(err, SystemExit) else " ".join(str(err).split())
    if isinstance(err, KeyError) and text:
        text = f"missing key {text}"
    if not text:
        text = next((m for m in messages if m), "")
    if not text:  # a bare assertion or the like: say where the library gave up
        import traceback

        frames = traceback.extract_tb(err.__traceback__)
        where = frames[-1] if frames else None
        text = type(err).__name__ + (f" in {where.name} ({where.filename.rsplit('/', 1)[-1]}:"
                                     f"{where.lineno})" if where else "")
    if src:
        text = text.replace(f"file {src}", "the file").replace(src, "the file")
    if text.startswith(("Error: ", "Warning: ")):  # meshio's rich-printed prefix
        text = text.split(": ", 1)[1]
    return text[:200]

"""The VTK side of :mod:`dep_core.io.vtk`, run in a child process of its own.

``python -c ... FILE FORMAT OUT.npz LIMIT``: caps the process's address space at LIMIT bytes,
reads FILE with VTK's reader for FORMAT ('vtk' legacy, 'vtu', 'vtp'), and writes the points and
the cell blocks (name, flat indices, cell sizes; in VTK's cell order) to OUT.npz. The last line
of stdout is ``@@{"error": ...}`` on failure. VTK's own printing stays in this process's
captured output.
"""
from __future__ import annotations

import json
import re
import sys

import numpy as np

#: VTK cell type ids -> the cell-type names of ``_cells`` (meshio's names).
VTK_CELL_TYPES = {
    1: "vertex", 2: "poly_vertex", 3: "line", 4: "polyline", 5: "triangle",
    6: "triangle_strip", 7: "polygon", 8: "pixel", 9: "quad", 10: "tetra", 11: "voxel",
    12: "hexahedron", 13: "wedge", 14: "pyramid", 15: "penta_prism", 16: "hexa_prism",
    21: "line3", 22: "triangle6", 23: "quad8", 24: "tetra10", 25: "hexahedron20",
    26: "wedge15", 27: "pyramid13", 28: "quad9", 29: "hexahedron27", 34: "triangle7",
    35: "line4", 42: "polyhedron",
}


#: Corners read of the surface cells that have more nodes than corners.
CORNERS = {"triangle6": 3, "triangle7": 3, "quad8": 4, "quad9": 4}


def main(argv) -> int:
    src, fmt, out, limit = argv[0], argv[1], argv[2], int(argv[3])
    try:
        import resource

        resource.setrlimit(resource.RLIMIT_AS, (limit, limit))
    except (ImportError, ValueError, OSError):  # not on every platform
        pass
    try:
        points, blocks = read(src, fmt)
    except MemoryError:
        return _fail("out of memory: the file declares more data than it holds?")
    except Exception as err:  # noqa: BLE001 (reported to the parent as one line)
        return _fail(" ".join(str(err).split()) or type(err).__name__)
    arrays = {"points": points, "names": np.array([b[0] for b in blocks], dtype=str)}
    for i, (_name, (flat, sizes)) in enumerate(blocks):
        arrays[f"flat{i}"] = flat
        arrays[f"sizes{i}"] = sizes
    np.savez(out, **arrays)
    return 0


def _fail(text: str) -> int:
    sys.stdout.write("@@" + json.dumps({"error": text[:300]}) + "\n")
    sys.stdout.flush()
    return 3


def read(src: str, fmt: str):
    from vtkmodules.vtkCommonCore import vtkCommand, vtkLogger, vtkObject
    from vtkmodules.vtkCommonDataModel import vtkUnstructuredGrid
    from vtkmodules.vtkIOLegacy import vtkDataSetReader
    from vtkmodules.vtkIOXML import vtkXMLPolyDataReader, vtkXMLUnstructuredGridReader

    vtkLogger.SetStderrVerbosity(vtkLogger.VERBOSITY_OFF)
    vtkObject.GlobalWarningDisplayOff()
    if fmt == "vtp":
        reader = vtkXMLPolyDataReader()
    elif fmt == "vtu":
        reader = vtkXMLUnstructuredGridReader()
    else:
        reader = vtkDataSetReader()
        reader.ReadAllScalarsOff()
        reader.ReadAllVectorsOff()
    errors: list[str] = []

    def on_error(obj, event, *args):  # an observer keeps VTK from printing the message
        errors.append(str(args[0]) if args else event)

    for event in (vtkCommand.ErrorEvent, vtkCommand.WarningEvent):
        reader.AddObserver(event, on_error)
    reader.SetFileName(src)
    reader.Update()
    out = reader.GetOutput()
    if errors or out is None or (out.GetNumberOfPoints() == 0 and out.GetNumberOfCells() == 0):
        raise RuntimeError(next((_vtk_text(e) for e in errors if e), "") or "no data")
    if hasattr(out, "GetPolys"):
        blocks = _poly_blocks(out)
    else:
        if not isinstance(out, vtkUnstructuredGrid):  # a structured dataset: as unstructured
            from vtkmodules.vtkFiltersCore import vtkAppendFilter

            append = vtkAppendFilter()
            append.AddInputData(out)
            append.Update()
            out = append.GetOutput()
        blocks = _grid_blocks(out)
    points = _np(out.GetPoints().GetData()) if out.GetPoints() is not None else np.zeros((0, 3))
    return points, blocks


def _vtk_at_least(major: int, minor: int) -> bool:
    from vtkmodules.vtkCommonCore import vtkVersion

    return (vtkVersion.GetVTKMajorVersion(), vtkVersion.GetVTKMinorVersion()) >= (major, minor)


def _vtk_text(message: str) -> str:
    """VTK's error text without its object and source-line preamble."""
    text = " ".join(message.split())
    return re.sub(r"^.*?\): ", "", text) if "): " in text else text


def _np(array) -> np.ndarray:
    from vtkmodules.util.numpy_support import vtk_to_numpy

    return np.array(vtk_to_numpy(array))


def _ragged(cell_array) -> tuple[np.ndarray, np.ndarray]:
    """(flat connectivity, cell sizes) of a vtkCellArray."""
    offsets = _np(cell_array.GetOffsetsArray()).astype(np.int64)
    conn = _np(cell_array.GetConnectivityArray()).astype(np.int64)
    return conn, np.diff(offsets)


def _poly_blocks(poly) -> list:
    """A vtkPolyData's cells, as ``(name, (flat, sizes))`` blocks: vertices, lines, polygons,
    strips (VTK's cell order)."""
    blocks = []
    for getter, name in ((poly.GetVerts, "vertex"), (poly.GetLines, "line")):
        n = getter().GetNumberOfCells()
        if n:
            blocks.append((name, (np.zeros(0, np.int64), np.zeros(n, np.int64))))
    for getter, name in ((poly.GetPolys, "polygon"), (poly.GetStrips, "triangle_strip")):
        conn, sizes = _ragged(getter())
        if sizes.size:
            blocks.append((name, (conn, sizes)))
    return blocks


def _grid_blocks(grid) -> list:
    """A vtkUnstructuredGrid's cells as ``_cells`` blocks, one per run of equal cell types
    (file order kept)."""
    if grid.GetNumberOfCells() == 0:
        return []
    cell_types = grid.GetCellTypes() if _vtk_at_least(9, 6) else grid.GetCellTypesArray()
    types = _np(cell_types).astype(np.int64)
    conn, sizes = _ragged(grid.GetCells())
    starts = np.cumsum(sizes) - sizes
    blocks, start = [], 0
    cut = np.flatnonzero(np.diff(types)) + 1
    for end in list(cut) + [types.size]:
        name = VTK_CELL_TYPES.get(int(types[start]), f"vtk-type-{int(types[start])}")
        ks = sizes[start:end]
        flat = conn[starts[start]:starts[end - 1] + ks[-1]]
        if name in CORNERS:  # second order: the corners
            keep = np.minimum(ks, CORNERS[name])
            first = np.repeat(starts[start:end] - starts[start], keep)
            within = np.arange(int(keep.sum())) - np.repeat(np.cumsum(keep) - keep, keep)
            flat = flat[first + within]
            ks = keep
        blocks.append((name, (flat, ks)))
        start = end
    return blocks

"""The VTK family: legacy ``.vtk`` (ASCII and binary), XML ``.vtu`` (UnstructuredGrid) and
``.vtp`` (PolyData), read by well-kept libraries, not by a parser of ours.

* meshio reads unstructured grids (legacy ``DATASET UNSTRUCTURED_GRID`` and the other legacy
  datasets it knows, and ``.vtu``);
* VTK itself (the ``vtk`` package, which the viewer's extra brings through pyvista, or
  ``pip install "dep-viewer[vtk]"``) reads PolyData (legacy ``DATASET POLYDATA`` and ``.vtp``),
  which meshio does not, and gets a second try at a file meshio cannot read (triangle strips in
  an unstructured grid, for instance). Without it such files are refused with a reason that
  says what to install.

Declared counts of legacy files are checked against the file size first. Points are the file's
points in file order; surface cells (triangles, quads, pixels, polygons, triangle strips and
their second-order forms) are the faces; other cells are ignored with a warning, and a volume
mesh without surface cells is refused (``_cells``, docs/SPEC.md §4). The libraries' printing is
kept off the terminal.
"""
from __future__ import annotations

import re

import numpy as np

from ..core.errors import MeshError
from ._cells import SURFACE, from_blocks, library_reason, meshio_blocks
from ._parsing import HEADER_SCAN, Parsed, check_size, quiet_library, ranges

#: The VTK XML file types read here, and their format names.
XML_TYPES = {"UnstructuredGrid": "vtu", "PolyData": "vtp"}
_XML_TYPE = re.compile(rb"<VTKFile\b[^>]*?\btype\s*=\s*[\"'](\w+)[\"']")
_VTK_MISSING = ("is read through VTK (the vtk package), which is not installed: "
                'pip install "dep-viewer[vtk]" (the viewer\'s extra "dep-viewer[gui]" has it too)')

#: VTK cell type ids -> the cell-type names of ``_cells`` (meshio's names).
VTK_CELL_TYPES = {
    1: "vertex", 2: "poly_vertex", 3: "line", 4: "polyline", 5: "triangle",
    6: "triangle_strip", 7: "polygon", 8: "pixel", 9: "quad", 10: "tetra", 11: "voxel",
    12: "hexahedron", 13: "wedge", 14: "pyramid", 15: "penta_prism", 16: "hexa_prism",
    21: "line3", 22: "triangle6", 23: "quad8", 24: "tetra10", 25: "hexahedron20",
    26: "wedge15", 27: "pyramid13", 28: "quad9", 29: "hexahedron27", 34: "triangle7",
    35: "line4", 42: "polyhedron",
}


def xml_format(head: bytes) -> str | None:
    """'vtu' or 'vtp' for a VTK XML file of a type read here, else None."""
    m = _XML_TYPE.search(head[:65536])
    return XML_TYPES.get(m.group(1).decode("latin-1")) if m else None


def xml_refusal(head: bytes) -> str | None:
    """The reason a VTK XML file of another type (ImageData, StructuredGrid, ...) is refused."""
    m = _XML_TYPE.search(head[:65536]) if head.lstrip().startswith(b"<") else None
    if m is None or m.group(1).decode("latin-1") in XML_TYPES:
        return None
    kind = m.group(1).decode("latin-1")
    return (f"VTK XML {kind} files are not read here: only UnstructuredGrid (.vtu) and PolyData "
            "(.vtp) hold surface meshes")


def parse(data: bytes, src: str, ext: str) -> Parsed:
    head = data[:HEADER_SCAN].lstrip()
    if head.startswith(b"# vtk DataFile Version"):
        return _legacy(data, src)
    fmt = xml_format(head)
    if fmt == "vtp":
        return _with_vtk(src, "vtp", "VTK XML PolyData (.vtp)")
    return _with_meshio(src, "vtu", "vtu", "VTK XML UnstructuredGrid (.vtu)")


# --------------------------------------------------------------------------------------------
# legacy files
# --------------------------------------------------------------------------------------------

_SECTION = re.compile(rb"(?m)^[ \t]*(POINTS|CELLS|POLYGONS|TRIANGLE_STRIPS|LINES|VERTICES|"
                      rb"CELL_TYPES)[ \t]+(\d+)(?:[ \t]+(\d+))?")


def _legacy(data: bytes, src: str) -> Parsed:
    lines = data[:4096].split(b"\n", 4)
    if len(lines) < 4:
        raise MeshError(src, "truncated VTK file: the header ends before its DATASET line")
    version = lines[0].strip()[len(b"# vtk DataFile Version"):].strip().decode("latin-1")
    encoding = lines[2].strip().upper()
    if encoding not in (b"ASCII", b"BINARY"):
        raise MeshError(src, "unparsable VTK header on line 3: expected ASCII or BINARY, got "
                        f"{lines[2].strip()[:40]!r}")
    m = re.search(rb"(?m)^[ \t]*DATASET[ \t]+(\w+)", data[:HEADER_SCAN])
    if m is None:
        if re.search(rb"(?m)^[ \t]*FIELD\b", data[:HEADER_SCAN]):
            raise MeshError(src, "a VTK file with field data only (no DATASET): not a mesh")
        raise MeshError(src, "unparsable VTK file: no DATASET line")
    dataset = m.group(1).decode("latin-1").upper()
    _check_legacy_size(data, src, binary=encoding == b"BINARY", v5=version.startswith("5"))
    if dataset == "POLYDATA":
        return _with_vtk(src, "vtk", "VTK PolyData", vtk_version=version)
    if dataset in ("STRUCTURED_POINTS", "RECTILINEAR_GRID"):
        raise MeshError(src, f"a VTK {dataset} dataset (an image or volume grid), not a surface "
                        "mesh")
    return _with_meshio(src, "vtk", "vtk", f"VTK {dataset}", vtk_version=version)


def _check_legacy_size(data: bytes, src: str, binary: bool, v5: bool) -> None:
    """Every declared section must fit: at least 2 bytes per ASCII value, 4 per binary one."""
    per = 4 if binary else 2
    need = 0
    for kw, a, b in _SECTION.findall(data):
        a = int(a)
        b = int(b) if b else 0
        if kw == b"POINTS":
            need += 3 * a * per
        elif kw == b"CELL_TYPES":
            need += a * per
        elif v5 and kw != b"CELL_TYPES":  # offsets and connectivity arrays
            need += (a + b) * per
        else:  # n cells, size = n + total corners
            need += b * per
    check_size(src, "VTK section sizes", need, len(data))


# --------------------------------------------------------------------------------------------
# the readers
# --------------------------------------------------------------------------------------------

def _with_meshio(src: str, fmt: str, meshio_format: str, what: str, **info) -> Parsed:
    import meshio

    failure = None
    with quiet_library("meshio") as messages:
        try:
            mesh = meshio.read(src, file_format=meshio_format)
        except (Exception, SystemExit) as err:  # noqa: BLE001 (meshio may even call sys.exit)
            failure = err
    if failure is not None:
        if _vtk_available():  # what meshio cannot read (triangle strips, ...), VTK may
            try:
                parsed = _with_vtk(src, fmt, what, **info)
            except MeshError:
                pass
            else:
                parsed.info["meshio_failed"] = library_reason(failure, messages)
                return parsed
        raise MeshError(src, f"unparsable {what} file (meshio: "
                        f"{library_reason(failure, messages)})")
    parsed = from_blocks(mesh.points, meshio_blocks(mesh), src, fmt, f"{what} file",
                         {"reader": "meshio", **info})
    parsed.warnings.extend(f"meshio: {m}" for m in messages)
    return parsed


def _vtk_available() -> bool:
    import importlib.util

    try:
        return importlib.util.find_spec("vtkmodules") is not None
    except (ImportError, ValueError):
        return False


def _with_vtk(src: str, fmt: str, what: str, **info) -> Parsed:
    try:
        from vtkmodules.vtkCommonCore import vtkCommand, vtkObject
        from vtkmodules.vtkIOLegacy import vtkDataSetReader
        from vtkmodules.vtkIOXML import vtkXMLPolyDataReader, vtkXMLUnstructuredGridReader
    except ImportError:
        raise MeshError(src, f"{what} {_VTK_MISSING}") from None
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
    shown = vtkObject.GetGlobalWarningDisplay()
    vtkObject.GlobalWarningDisplayOff()
    try:
        with quiet_library() as messages:
            reader.Update()
    finally:
        vtkObject.SetGlobalWarningDisplay(shown)
    out = reader.GetOutput()
    if errors or out is None or out.GetNumberOfPoints() == 0 and out.GetNumberOfCells() == 0:
        said = next((_vtk_text(e) for e in errors if e), "") or next(
            (m for m in messages if m), "no data")
        raise MeshError(src, f"unparsable {what} file (VTK: {said[:200]})")
    points = _np(out.GetPoints().GetData()) if out.GetPoints() is not None else np.zeros((0, 3))
    blocks = _poly_blocks(out) if hasattr(out, "GetPolys") else _grid_blocks(out)
    return from_blocks(points, blocks, src, fmt, f"{what} file", {"reader": "vtk", **info})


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
    """A vtkPolyData's cells, as ``_cells`` blocks: polygons, then strips (VTK's cell order);
    vertices and lines counted."""
    blocks = []
    for getter, name in ((poly.GetVerts, "vertex"), (poly.GetLines, "line")):
        n = getter().GetNumberOfCells()
        if n:
            blocks.append((name, np.zeros((n, 0), np.int64)))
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
    types = _np(grid.GetCellTypesArray()).astype(np.int64)
    conn, sizes = _ragged(grid.GetCells())
    starts = np.cumsum(sizes) - sizes
    blocks, start = [], 0
    cut = np.flatnonzero(np.diff(types)) + 1
    for end in list(cut) + [types.size]:
        name = VTK_CELL_TYPES.get(int(types[start]), f"vtk-type-{int(types[start])}")
        ks = sizes[start:end]
        flat = conn[starts[start]:starts[end - 1] + ks[-1]]
        if name in SURFACE and SURFACE[name] is not None:  # second order: the corners
            keep = np.minimum(ks, SURFACE[name])
            flat = flat[ranges(starts[start:end] - starts[start], keep)]
            ks = keep
        blocks.append((name, (flat, ks)))
        start = end
    return blocks

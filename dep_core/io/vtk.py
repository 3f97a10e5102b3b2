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
    head = data[:4096]
    lines = head.split(b"\n", 2)
    if len(lines) < 3:
        raise MeshError(src, "truncated VTK file: the header ends before its DATASET line")
    version = lines[0].strip()[len(b"# vtk DataFile Version"):].strip().decode("latin-1")
    enc = re.search(rb"(?m)^[ \t]*(ASCII|BINARY)[ \t]*\r?$", lines[2], re.I)
    if enc is None:
        raise MeshError(src, "unparsable VTK header: no ASCII or BINARY line after the title")
    binary = enc.group(1).upper() == b"BINARY"
    m = re.search(rb"(?m)^[ \t]*DATASET[ \t]+(\w+)", data[:HEADER_SCAN])
    if m is None:
        if re.search(rb"(?m)^[ \t]*FIELD\b", data[:HEADER_SCAN]):
            raise MeshError(src, "a VTK file with field data only (no DATASET): not a mesh")
        raise MeshError(src, "unparsable VTK file: no DATASET line")
    dataset = m.group(1).decode("latin-1").upper()
    _check_legacy_size(data, src, binary=binary, v5=version.startswith("5"))
    info = {"vtk_version": version, "vtk_dataset": dataset}
    if dataset == "POLYDATA":
        return _with_vtk(src, "vtk", "VTK PolyData", **info)
    if dataset in ("STRUCTURED_POINTS", "STRUCTURED_GRID", "RECTILINEAR_GRID"):
        _check_grid(data, src, dataset)
    declared = re.search(rb"(?m)^[ \t]*CELL_TYPES[ \t]+(\d+)", data)
    cells = int(declared.group(1)) if declared else None
    return _with_meshio(src, "vtk", "vtk", f"VTK {dataset}", cells, **info)


def _check_grid(data: bytes, src: str, dataset: str) -> None:
    """A structured grid's points are implicit (dimensions, origin, spacing): a 3D grid is a
    volume, and a grid must not declare far more points than the file could describe."""
    m = re.search(rb"(?m)^[ \t]*DIMENSIONS[ \t]+(\d+)[ \t]+(\d+)[ \t]+(\d+)", data[:HEADER_SCAN])
    if m is None:
        raise MeshError(src, f"unparsable VTK {dataset} file: no DIMENSIONS line")
    dims = [int(x) for x in m.groups()]
    if min(dims) > 1:
        raise MeshError(src, f"a 3D VTK {dataset} grid ({dims[0]} x {dims[1]} x {dims[2]} "
                        "points): a volume, not a surface mesh")
    n = dims[0] * dims[1] * dims[2]
    if n > max(10 ** 6, 10 * len(data)):
        raise MeshError(src, f"the VTK {dataset} grid declares {n} points, far more than a "
                        f"{len(data)}-byte file describes (corrupt header?)")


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
        elif v5:  # offsets and connectivity arrays
            need += (a + b) * per
        else:  # n cells, size = n + total corners
            need += b * per
    check_size(src, "VTK section sizes", need, len(data))


def _xml_cells(src: str) -> int | None:
    """The number of cells a .vtu declares (the sum over its pieces), from its first MiB."""
    try:
        with open(src, "rb") as fh:
            head = fh.read(HEADER_SCAN)
    except OSError:
        return None
    found = re.findall(rb"<Piece\b[^>]*?\bNumberOfCells\s*=\s*[\"'](\d+)[\"']", head)
    return sum(int(x) for x in found) if found else None


# --------------------------------------------------------------------------------------------
# the readers
# --------------------------------------------------------------------------------------------

class _Unreadable(Exception):
    """The library could not read the file (as opposed to: read it, and it is no surface)."""


def _with_meshio(src: str, fmt: str, meshio_format: str, what: str,
                 declared_cells: int | None = None, **info) -> Parsed:
    import meshio

    if fmt == "vtu" and declared_cells is None:
        declared_cells = _xml_cells(src)
    failure = None
    with quiet_library("meshio") as messages:
        try:
            mesh = meshio.read(src, file_format=meshio_format)
        except (Exception, SystemExit) as err:  # noqa: BLE001 (meshio may even call sys.exit)
            failure = library_reason(err, messages)
    if failure is None and declared_cells is not None:
        got = sum(len(b.data) for b in mesh.cells)
        if got < declared_cells:  # meshio skips the cell types it does not know
            failure = (f"it read {got} of the {declared_cells} cells; the others are of a type "
                       "meshio does not read")
    if failure is not None:
        if _vtk_available():  # what meshio cannot read (triangle strips, ...), VTK reads
            try:
                points, blocks = _vtk_read(src, fmt, what)
            except _Unreadable:
                pass
            else:
                return from_blocks(points, blocks, src, fmt, f"{what} file",
                                   {"reader": "vtk", "meshio_failed": failure, **info})
        elif declared_cells is not None and "does not read" in failure:
            raise MeshError(src, f"{what}: meshio {failure}; VTK reads them but {_VTK_MISSING}")
        raise MeshError(src, f"unparsable {what} file (meshio: {failure})")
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
        points, blocks = _vtk_read(src, fmt, what)
    except _Unreadable as err:
        raise MeshError(src, str(err)) from None
    return from_blocks(points, blocks, src, fmt, f"{what} file", {"reader": "vtk", **info})


def _vtk_read(src: str, fmt: str, what: str):
    """(points, cell blocks) read by VTK; raises _Unreadable with the one-line reason."""
    try:
        from vtkmodules.vtkCommonCore import vtkCommand, vtkObject
        from vtkmodules.vtkIOLegacy import vtkDataSetReader
        from vtkmodules.vtkIOXML import vtkXMLPolyDataReader, vtkXMLUnstructuredGridReader
    except ImportError:
        raise _Unreadable(f"{what} {_VTK_MISSING}") from None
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
        raise _Unreadable(f"unparsable {what} file (VTK: {said[:200]})")
    if hasattr(out, "GetPolys"):
        blocks = _poly_blocks(out)
    else:
        from vtkmodules.vtkCommonDataModel import vtkUnstructuredGrid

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
        if name in SURFACE and SURFACE[name] is not None:  # second order: the corners
            keep = np.minimum(ks, SURFACE[name])
            flat = flat[ranges(starts[start:end] - starts[start], keep)]
            ks = keep
        blocks.append((name, (flat, ks)))
        start = end
    return blocks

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

import os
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
    quiet_library,
    with_lf,
)

#: The VTK XML file types read here, and their format names.
XML_TYPES = {"UnstructuredGrid": "vtu", "PolyData": "vtp"}
_XML_TYPE = re.compile(rb"<VTKFile\b[^>]*?\btype\s*=\s*[\"'](\w+)[\"']")
_VTK_MISSING = ("is read through VTK (the vtk package), which is not installed: "
                'pip install "dep-viewer[vtk]" (the viewer\'s extra "dep-viewer[gui]" has it too)')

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
    legacy = head.startswith(b"# vtk DataFile Version")
    fmt = "vtk" if legacy else xml_format(head)
    if legacy:
        data = _cr_lines(data, src)
        _legacy_checks(data, src)  # sizes first, before any library reads a byte
    with file_with(data, src, "." + fmt) as path:
        try:
            if legacy:
                return _legacy(data, path)
            if fmt == "vtp":
                return _with_vtk(path, "vtp", "VTK XML PolyData (.vtp)")
            return _with_meshio(path, "vtu", "vtu", "VTK XML UnstructuredGrid (.vtu)")
        except MeshError as err:  # name the file the user gave, not a temporary copy
            if path == src:
                raise
            raise MeshError(src, err.problem.replace(path, "the file")) from None


# --------------------------------------------------------------------------------------------
# legacy files
# --------------------------------------------------------------------------------------------

_SECTION = re.compile(rb"(?m)^[ \t]*(POINTS|CELLS|POLYGONS|TRIANGLE_STRIPS|LINES|VERTICES|"
                      rb"CELL_TYPES|POINT_DATA|CELL_DATA|SCALARS|VECTORS|NORMALS|TENSORS|"
                      rb"TEXTURE_COORDINATES|COLOR_SCALARS|LOOKUP_TABLE|FIELD)\b[ \t]*([^\n]*)")
_NUMBER = re.compile(rb"^\d+$")


def _cr_lines(data: bytes, src: str) -> bytes:
    """A legacy file whose lines end in CR alone, with LF line ends (libraries split on LF);
    a binary one is refused: its data bytes cannot be told from line ends."""
    if not cr_line_ends(data):
        return data
    if re.search(rb"(?m)^[ \t]*BINARY[ \t]*$", with_lf(data[:4096]), re.IGNORECASE):
        raise MeshError(src, "a binary VTK file whose lines end in CR alone (classic Mac OS "
                        "line ends): its binary data cannot be told from them; write it again, "
                        "in ASCII or with LF line ends")
    return with_lf(data)


def _legacy_checks(data: bytes, src: str) -> None:
    """The header checks of a legacy file (raise MeshError naming ``src``)."""
    _legacy_header(data, src, check=True)


def _legacy(data: bytes, src: str) -> Parsed:
    version, dataset = _legacy_header(data, src, check=False)
    info = {"vtk_version": version, "vtk_dataset": dataset}
    if dataset == "POLYDATA":
        return _with_vtk(src, "vtk", "VTK PolyData", **info)
    declared = re.search(rb"(?m)^[ \t]*CELL_TYPES[ \t]+(\d+)", data)
    cells = int(declared.group(1)) if declared else None
    return _with_meshio(src, "vtk", "vtk", f"VTK {dataset}", cells, **info)


def _legacy_header(data: bytes, src: str, check: bool) -> tuple[str, str]:
    head = data[:4096]
    lines = head.split(b"\n", 2)
    if len(lines) < 3:
        raise MeshError(src, "truncated VTK file: the header ends before its DATASET line")
    version = lines[0].strip()[len(b"# vtk DataFile Version"):].strip().decode("latin-1")
    enc = re.search(rb"(?m)^[ \t]*(ASCII|BINARY)[ \t]*\r?$", lines[2], re.IGNORECASE)
    if enc is None:
        raise MeshError(src, "unparsable VTK header: no ASCII or BINARY line after the title")
    binary = enc.group(1).upper() == b"BINARY"
    m = re.search(rb"(?m)^[ \t]*DATASET[ \t]+(\w+)", data[:HEADER_SCAN])
    if m is None:
        if re.search(rb"(?m)^[ \t]*FIELD\b", data[:HEADER_SCAN]):
            raise MeshError(src, "a VTK file with field data only (no DATASET): not a mesh")
        raise MeshError(src, "unparsable VTK file: no DATASET line")
    dataset = m.group(1).decode("latin-1").upper()
    if check:
        _check_legacy_size(data, src, binary=binary, v5=version.startswith("5"))
        if dataset in ("STRUCTURED_POINTS", "STRUCTURED_GRID", "RECTILINEAR_GRID"):
            _check_grid(data, src, dataset)
    return version, dataset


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


#: Bytes a value of each legacy VTK data type takes in a binary file, at least (``long`` and
#: ``vtkIdType`` may be 4 or 8: 4 bounds both; ``bit`` values are packed 8 a byte).
_BINARY_SIZE = {b"bit": 1 / 8, b"unsigned_char": 1, b"char": 1, b"short": 2,
                b"unsigned_short": 2, b"int": 4, b"unsigned_int": 4, b"long": 4,
                b"unsigned_long": 4, b"vtkidtype": 4, b"float": 4, b"double": 8,
                b"vtktypeint8": 1, b"vtktypeuint8": 1, b"vtktypeint16": 2, b"vtktypeuint16": 2,
                b"vtktypeint32": 4, b"vtktypeuint32": 4, b"vtktypeint64": 8,
                b"vtktypeuint64": 8, b"vtktypefloat32": 4, b"vtktypefloat64": 8}


def _check_legacy_size(data: bytes, src: str, binary: bool, v5: bool) -> None:
    """Every declared section must fit in the file before anything reads it: at least 2 bytes
    per ASCII value; in a binary file the size of the section's data type (1 for
    ``unsigned_char``, 8 for ``double``; cell lists are 4-byte integers, colour scalars and
    lookup tables bytes). Point and cell data sizes follow from POINT_DATA / CELL_DATA n."""
    need, values, n_data = 0.0, 0, 0

    def ints(rest: bytes) -> list[int]:
        return [int(t) for t in rest.split() if _NUMBER.match(t)]

    def size(word: bytes | None, default: float = 4) -> float:
        """Bytes a value of the type ``word`` takes (ASCII: 2, a digit and a separator)."""
        if not binary:
            return 2
        return _BINARY_SIZE.get(word.lower(), 1) if word else default

    def add(count: int, word: bytes | None) -> None:
        nonlocal need, values
        need += count * size(word)
        values += count

    for kw, rest in _SECTION.findall(data):
        words = rest.split()
        nums = ints(rest)
        typed = words[1] if len(words) > 1 else None  # the data type after a name or count
        if kw == b"POINTS" and nums:
            add(3 * nums[0], typed)
        elif kw in (b"CELLS", b"POLYGONS", b"TRIANGLE_STRIPS", b"LINES", b"VERTICES") and nums:
            add(sum(nums[:2]) if v5 else nums[-1] if len(nums) > 1 else nums[0], None)
        elif kw == b"CELL_TYPES" and nums:
            add(nums[0], None)
        elif kw in (b"POINT_DATA", b"CELL_DATA") and nums:
            n_data = nums[0]
        elif kw in (b"VECTORS", b"NORMALS"):
            add(3 * n_data, typed)
        elif kw == b"TENSORS":
            add(9 * n_data, typed)
        elif kw == b"SCALARS":
            comps = int(words[2]) if len(words) > 2 and _NUMBER.match(words[2]) else 1
            add(comps * n_data, typed)
        elif kw == b"TEXTURE_COORDINATES":
            dim = int(words[1]) if len(words) > 1 and _NUMBER.match(words[1]) else 1
            add(dim * n_data, words[2] if len(words) > 2 else None)
        elif kw == b"COLOR_SCALARS":  # binary: unsigned char values
            dim = int(words[1]) if len(words) > 1 and _NUMBER.match(words[1]) else 1
            add(dim * n_data, b"unsigned_char")
        elif kw == b"LOOKUP_TABLE" and len(nums) and len(words) > 1 and words[0] != b"default":
            add(4 * nums[-1], b"unsigned_char")  # rgba per entry
    check_size(src, f"VTK sections of {values} values in all", int(need), len(data))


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
    error = None
    with quiet_library("meshio") as messages:
        try:
            mesh = meshio.read(src, file_format=meshio_format)
        except (Exception, SystemExit) as err:  # noqa: BLE001 (meshio may even call sys.exit)
            error = err
    failure = None if error is None else library_reason(error, messages, src)  # (messages: now)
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
    """(points, cell blocks) read by VTK in a child process; raises _Unreadable with the reason.

    VTK is C++: a corrupt file can make it allocate without bound or crash, which would take the
    viewer or the command line down with it. So it reads in a process of its own
    (:mod:`dep_core.io._vtk_child`) with its address space capped, a time limit, and its
    printing captured; only the arrays come back.
    """
    import json
    import subprocess
    import sys
    import tempfile

    if not _vtk_available():
        raise _Unreadable(f"{what} {_VTK_MISSING}")
    size = os.path.getsize(src)
    limit = (3 << 30) + 64 * size  # bytes of address space for the child
    timeout = 120 + size / 2e6
    package_root = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
    code = ("import sys; sys.path.insert(0, sys.argv[1]); "
            "from dep_core.io._vtk_child import main; sys.exit(main(sys.argv[2:]))")
    with tempfile.TemporaryDirectory() as tmp:
        out = os.path.join(tmp, "arrays.npz")
        try:
            run = subprocess.run([sys.executable, "-c", code, package_root, src, fmt, out,
                                  str(limit)], capture_output=True, timeout=timeout,
                                 stdin=subprocess.DEVNULL)
        except subprocess.TimeoutExpired:
            raise _Unreadable(f"unparsable {what} file (VTK did not finish in "
                              f"{timeout:.0f} s)") from None
        if run.returncode != 0 or not os.path.isfile(out):
            said = ""
            for line in reversed(run.stdout.decode("utf-8", "replace").splitlines()):
                if line.startswith("@@"):
                    said = json.loads(line[2:]).get("error", "")
                    break
            if not said:
                said = ("the reader crashed" if run.returncode < 0 else
                        "the reader failed (out of memory?)")
            raise _Unreadable(f"unparsable {what} file (VTK: {said[:200]})")
        with np.load(out, allow_pickle=False) as arrays:
            points = arrays["points"]
            names = [str(n) for n in arrays["names"]]
            blocks = [(name, (arrays[f"flat{i}"], arrays[f"sizes{i}"]))
                      for i, name in enumerate(names)]
    return points, blocks

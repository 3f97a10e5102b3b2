"""Reading triangle meshes from files: OFF, OBJ, PLY (ascii and binary), STL (ascii and binary),
Medit ``.mesh`` and Gmsh MSH 1.0 with this package's own parsers; glTF 2.0 (``.gltf``, ``.glb``)
through trimesh; the VTK family (legacy ``.vtk``, XML ``.vtu`` and ``.vtp``) through meshio or
VTK; Gmsh ``.msh`` 2.2 and 4 through meshio.

The rules (docs/SPEC.md §4):

* The format comes from the file's **content** (magic bytes, header); the extension is only a
  hint, used to word error messages. A file whose extension disagrees with its content is read
  as what it is, with a warning.
* Counts that a header declares are checked against the file size **before** anything of that
  size is allocated: a 100-byte OFF that declares 10^10 vertices is rejected at once.
* Polygons are fan-triangulated (with a warning); STL, a triangle soup, has its exactly
  coincident corners welded (first appearance order). Otherwise the rows of the mesh are the
  file's vertices in file order.
* Every problem with the file becomes a :class:`~dep_core.core.errors.MeshError` naming the file and
  the problem (and the line, in a text file, where there is one); problems DEP tolerates become
  strings in :attr:`Mesh.warnings`.
* Text with a byte-order mark (UTF-8, UTF-16, UTF-32) is read as the text it encodes.
* Line ends may be LF, CRLF or CR alone in every text format; cells that are not surface cells
  are left out with one warning for all readers; coordinates beyond float32's range are kept
  with a warning (:func:`float32_range_warnings`).
* The formats read through other libraries (glTF, VTK, Gmsh) give the same kind of
  :class:`Parsed` record as the own parsers, so the same validation, warnings and welding policy
  apply to all; the libraries' printing and logging are kept off the terminal.

Why our own parsers and not libigl's readers for the four formats: on this project's hostile
corpus libigl's readers return silently wrong data for a truncated OFF (the missing index is
filled in), turn OBJ index ``0`` into ``-1``, reject valid OBJ corners such as ``3//1``, and try a
huge allocation on garbage. The parsers here are vectorised with numpy (a 160K-vertex OFF loads in
about half a second) and check every count. libigl's Medit reader, used before, knew only
triangles and tetrahedra in 3-D; Medit is read by our own parser too.
"""
from __future__ import annotations

import os
import re
import stat
import struct
from pathlib import Path

import numpy as np

from ..core.errors import MeshError
from ..core.mesh import Mesh, mesh_from_arrays
from . import gltf, gmsh, medit, obj, off, ply, stl, vtk
from ._parsing import HEADER_SCAN, Parsed, looks_binary, transcode
from .formats import SHORT_NAMES, SUPPORTED_FORMATS

__all__ = ["detect_format", "load_mesh", "parse_mesh"]

#: The reader module of each format: ``parse(data, src, ext) -> Parsed``.
_READERS = {"off": off, "obj": obj, "ply": ply, "stl": stl, "medit": medit, "gltf": gltf,
            "vtk": vtk, "vtu": vtk, "vtp": vtk, "gmsh": gmsh}
_EXT_TO_FORMAT = {e: f for f, exts in SUPPORTED_FORMATS.items() for e in exts}


# --------------------------------------------------------------------------------------------
# public entry point
# --------------------------------------------------------------------------------------------

def load_mesh(path: str | os.PathLike) -> Mesh:
    """Read a triangle mesh file and validate it.

    Parameters
    ----------
    path : str or os.PathLike
        An OFF, OBJ, PLY (ascii or binary), STL (ascii or binary), Medit ``.mesh``, glTF 2.0
        (``.gltf``, ``.glb``), VTK (legacy ``.vtk``, ``.vtu``, ``.vtp``) or Gmsh ``.msh`` file
        (:data:`SUPPORTED_FORMATS`). The format is detected from the content; the extension is
        only a hint.

    Returns
    -------
    Mesh
        Vertices in file order (STL: welded corners in first-appearance order), triangles
        (polygons fan-triangulated). ``mesh.warnings`` lists what was tolerated (wrong
        extension, polygons, duplicate / unreferenced vertices, zero-area faces, several
        components, non-manifold edges, boundaries); ``mesh.source_info`` says what the loader
        did.

    Raises
    ------
    MeshError
        For any file that cannot be used: missing, a directory, unreadable, empty, unknown
        format, garbage, truncated, counts larger than the file, NaN/inf coordinates, face
        indices out of range, no faces (a point cloud). No other exception escapes for a bad
        file.

    Examples
    --------
    >>> import tempfile, os
    >>> d = tempfile.mkdtemp()
    >>> p = os.path.join(d, "tri.off")
    >>> _ = open(p, "w").write("OFF\\n3 1 0\\n0 0 0\\n1 0 0\\n0 1 0\\n3 0 1 2\\n")
    >>> m = load_mesh(p)
    >>> m.n_vertices, m.n_faces, m.source_info["format"]
    (3, 1, 'off')
    """
    src = os.fspath(path) if isinstance(path, os.PathLike) else str(path)
    return parse_mesh(_read_file(src), src)


def parse_mesh(data: bytes, name: str) -> Mesh:
    """A mesh from the bytes of a mesh file, validated as :func:`load_mesh` does.

    ``name`` stands for the file in messages and :attr:`Mesh.name`; its extension is the
    format hint. This is how a process that cannot see the file (a ``dep batch`` worker on
    another machine) reads what the client sent it.

    Examples
    --------
    >>> m = parse_mesh(b"OFF\\n3 1 0\\n0 0 0\\n1 0 0\\n0 1 0\\n3 0 1 2\\n", "tri.off")
    >>> m.name, m.n_faces
    ('tri.off', 1)
    """
    src = str(name)
    try:
        if not data.strip():
            raise MeshError(src, "the file is empty")
        ext = Path(src).suffix.lower()
        encoding = None
        if not _is_binary_stl(data):
            data, encoding = transcode(data, src)
        fmt = detect_format(data)
        if fmt is None:
            raise MeshError(src, _unknown_format_message(data, ext))
        parsed = _READERS[fmt].parse(data, src, ext)
        if encoding not in (None, "utf-8"):
            parsed.info["encoding"] = encoding
        return _build_mesh(parsed, src, ext)
    except MeshError:
        raise
    except MemoryError:
        raise MeshError(src, "the file is too large to load into memory") from None
    except RecursionError:
        raise MeshError(src, "unparsable content (nested too deeply)") from None
    except Exception as err:  # a parser bug or a corner we did not foresee: still the file's fault
        raise MeshError(src, f"unparsable content ({type(err).__name__}: {err})") from err


def detect_format(data: bytes) -> str | None:
    """The format of a mesh file from its first bytes: a key of :data:`SUPPORTED_FORMATS`
    ('off', 'obj', 'ply', 'stl', 'medit', 'gltf', 'vtk', 'vtu', 'vtp', 'gmsh') or None.

    A binary STL is recognised by its size (84 + 50 × the declared triangle count, exactly),
    so a binary STL whose 80-byte header starts with ``solid`` is still binary. Text behind a
    byte-order mark (UTF-8, UTF-16, UTF-32) is looked at as the text it encodes.

    Examples
    --------
    >>> detect_format(b"OFF\\n3 1 0\\n")
    'off'
    >>> detect_format(b"ply\\nformat ascii 1.0\\n")
    'ply'
    >>> detect_format(b"hello") is None
    True
    """
    if _is_binary_stl(data):
        return "stl"
    head = data[:HEADER_SCAN]
    try:
        head = transcode(head, "")[0]
    except MeshError:  # a UTF-16 head cut inside a character: look at what decodes
        head = transcode(head[:len(head) // 4 * 4], "")[0]
    head = head.lstrip()
    if re.match(rb"ply[ \t]*[\r\n]", head):  # LF, CRLF or CR alone
        return "ply"
    if head.startswith(b"glTF") or (head.startswith(b"{") and b'"asset"' in head):
        return "gltf"
    if head.startswith(b"# vtk DataFile Version"):
        return "vtk"
    if head.startswith((b"$MeshFormat", b"$Comments", b"$NOD")):  # $NOD: MSH 1.0
        return "gmsh"
    if head.startswith(b"<"):
        return vtk.xml_format(head)
    if looks_binary(head[:4096]):
        return None
    words = []  # the first word of the first lines that are not comments
    for line in head[:65536].splitlines():
        line = line.split(b"#", 1)[0].strip()
        if line:
            words.append(line.split(None, 1)[0])
            if len(words) > 8:
                break
    word = words[0] if words else b""
    if off.KEYWORD.fullmatch(word):
        return "off"
    if word == b"MeshVersionFormatted":
        return "medit"
    if word == b"solid":
        return "stl"
    if word in obj.KEYWORDS:
        return "obj"
    # a stray line of free text before the OBJ records (an old exporter's credits)
    if any(w in (b"v", b"f", b"vn", b"vt") for w in words[1:]) and \
            sum(w not in obj.KEYWORDS for w in words) <= 2:
        return "obj"
    return None


# --------------------------------------------------------------------------------------------
# file access, sniffing, the final Mesh
# --------------------------------------------------------------------------------------------

def _read_file(src: str) -> bytes:
    """The file's bytes, or a MeshError saying why not (never blocks on a FIFO or a device)."""
    try:
        st = os.stat(src)
    except FileNotFoundError:
        raise MeshError(src, "no such file") from None
    except PermissionError:
        raise MeshError(src, "permission denied") from None
    except (OSError, ValueError) as err:
        raise MeshError(src, f"cannot access the file ({err})") from None
    if stat.S_ISDIR(st.st_mode):
        raise MeshError(src, "is a directory, not a mesh file")
    if not stat.S_ISREG(st.st_mode):
        raise MeshError(src, "not a regular file")
    try:
        with open(src, "rb") as fh:
            data = fh.read()
    except PermissionError:
        raise MeshError(src, "permission denied") from None
    except OSError as err:
        raise MeshError(src, f"cannot read the file ({err.strerror or err})") from None
    return data


def _is_binary_stl(data: bytes) -> bool:
    return len(data) >= 84 and len(data) == 84 + 50 * struct.unpack_from("<I", data, 80)[0]


def _names() -> str:
    names = [SHORT_NAMES[f] for f in SUPPORTED_FORMATS]
    return ", ".join(names[:-1]) + " or " + names[-1]


def _unknown_format_message(data: bytes, ext: str) -> str:
    hint = _EXT_TO_FORMAT.get(ext)
    xml = vtk.xml_refusal(data[:HEADER_SCAN])
    if xml:
        return xml
    if hint == "stl" and len(data) >= 84:
        (n,) = struct.unpack_from("<I", data, 80)
        return (f"not a valid STL: as binary STL the header declares {n} triangles "
                f"({84 + 50 * n} bytes) but the file has {len(data)} bytes (truncated or corrupt)")
    what = "binary data" if looks_binary(data[:4096]) else "text"
    if what == "text":
        lines = [ln.strip() for ln in data[:HEADER_SCAN].splitlines() if ln.strip()]
        if lines and all(ln.startswith(b"#") for ln in lines) and len(data) <= HEADER_SCAN:
            return "the file holds only comments (no vertices, no faces)"
        if hint == "obj" and lines and lines[0].split()[0] in (b"P", b"L"):
            return ("an MNI (BIC) surface .obj, not a Wavefront OBJ: this format is not read "
                    "here")
    start = data[:24]
    if hint:
        return (f"unparsable content: the extension says {SHORT_NAMES[hint]} but the file ({what}, "
                f"starting {start!r}) is not a valid file of any format read here "
                f"({_names()})")
    return f"unknown format: the content ({what}, starting {start!r}) is not {_names()}"


def _build_mesh(p: Parsed, src: str, ext: str) -> Mesh:
    warnings = []
    expected = SUPPORTED_FORMATS.get(p.format, ())
    if ext not in expected:
        said = f"the extension '{ext}'" if ext else "the file has no extension; its content"
        name = SHORT_NAMES[p.format]
        if ext:
            warnings.append(f"{said} does not match the content, which is {name}; read as "
                            f"{name}")
        else:
            warnings.append(f"{said} is {name}")
    warnings.extend(p.warnings)
    faces, tri_warnings, n_poly = _triangulate(p.corners, p.sizes)
    warnings.extend(tri_warnings)
    mesh = mesh_from_arrays(p.vertices, faces, name=src)
    warnings.extend(float32_range_warnings(mesh))
    mesh.warnings[:0] = warnings
    mesh.source_info.update({"format": p.format, "polygons_triangulated": n_poly, **p.info})
    return mesh


_F32 = np.finfo(np.float32)
_F32_MAX, _F32_TINY = float(_F32.max), float(_F32.tiny)


def float32_range_warnings(mesh: Mesh) -> list[str]:
    """What float32 copies of the mesh would lose: geodesic distances are float32 by default
    (docs/SPEC.md §1), the viewer's and the exports' coordinates are float32 too. A distance is
    at most the sum of the edge lengths, so a sum beyond float32's largest number (3.4e38) may
    make a distance inf, which reads as "no path" (another component); edges shorter than its
    smallest normal number (1.2e-38) lose the distances' precision.

    >>> import numpy as np
    >>> from dep_core.core.mesh import mesh_from_arrays
    >>> float32_range_warnings(mesh_from_arrays(np.eye(3), [[0, 1, 2]]))
    []
    >>> len(float32_range_warnings(mesh_from_arrays(1e38 * np.eye(3), [[0, 1, 2]])))
    1
    """
    out = []
    lengths = mesh.edge_lengths
    total = float(lengths.sum())
    big = float(np.abs(mesh.vertices).max())
    if big > _F32_MAX:
        out.append(f"coordinates up to {big:.3g} in magnitude, beyond float32's largest number "
                   f"({_F32_MAX:.3g}): the float32 copies the viewer shows and the "
                   "exports write become inf; rescale the mesh")
    if total > _F32_MAX:
        out.append(f"the edges add up to {total:.3g}, beyond float32's largest number "
                   f"({_F32_MAX:.3g}): geodesic distances in float32 (the default) may "
                   "overflow to inf, which reads as 'no path'; rescale the mesh or compute in "
                   "float64")
    short = lengths[lengths > 0]
    if short.size and float(short.min()) < _F32_TINY:
        out.append(f"edges as short as {float(short.min()):.3g}, below float32's smallest "
                   f"normal number ({_F32_TINY:.3g}): geodesic distances in float32 "
                   "(the default) lose their precision; rescale the mesh or compute in float64")
    return out


def _triangulate(corners: np.ndarray, sizes: np.ndarray) -> tuple[np.ndarray, list[str], int]:
    """Fan-triangulate polygons given as a flat corner list; keeps the file's face order.

    Polygon ``(a, b, c, d, ...)`` becomes ``(a, b, c), (a, c, d), ...``. Polygons with fewer than
    three corners are dropped (with a warning).
    """
    warnings = []
    corners = np.asarray(corners, dtype=np.int64)
    sizes = np.asarray(sizes, dtype=np.int64)
    starts = np.cumsum(sizes) - sizes
    small = sizes < 3
    if small.any():
        warnings.append(f"{int(small.sum())} faces with fewer than 3 vertices ignored")
        starts, sizes = starts[~small], sizes[~small]
    if sizes.size and (sizes == 3).all():
        idx = starts[:, None] + np.arange(3)
        return corners[idx], warnings, 0
    ntri = sizes - 2
    first = np.repeat(starts, ntri)
    # j = 1..k-2 within each polygon
    j = np.arange(int(ntri.sum())) - np.repeat(np.cumsum(ntri) - ntri, ntri) + 1
    faces = np.stack([corners[first], corners[first + j], corners[first + j + 1]], axis=1)
    n_poly = int((sizes > 3).sum())
    if n_poly:
        warnings.append(f"{n_poly} polygons with more than 3 vertices triangulated (fan) into "
                        f"{int(ntri[sizes > 3].sum())} triangles")
    return faces.reshape(-1, 3), warnings, n_poly

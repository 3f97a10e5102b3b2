"""Writing descriptors, matches and scalar maps to disk (docs/SPEC.md §5), atomically.

Every writer goes through :mod:`dep_core.io.atomic`: the data goes to a hidden temporary file in the
destination folder, is flushed to disk (``fsync``) and then renamed over the destination with
:func:`os.replace`, so a reader sees either the old file or the complete new one, never a part.
Any failure (including Ctrl-C) removes the temporary file. Operating-system errors become
:class:`ExportError`, whose message names the file and the problem.

Beside each output ``OUT.<ext>`` a provenance file is written: the output path **with its
extension replaced by** ``.json`` (``out.csv`` -> ``out.json``, ``run/a.npz`` -> ``run/a.json``).
The data file and its JSON are staged together and committed one after the other.

Formats (from the extension of the output path):

``.csv``
    header ``vertex,x,y,z,<columns>``; one row per vertex, vertex 0-based, every float with
    17 significant digits (``%.17g``, which round-trips float64 exactly); nothing else.
``.npz``
    loadable with ``allow_pickle=False``: ``values`` (N, D) float64, ``vertices`` (N, 3),
    ``faces`` (M, 3), ``columns`` (unicode), ``scales`` (distance-based kinds only), ``spec``
    (0-d unicode: the JSON of the parameters) and ``meta`` (0-d unicode: the JSON written beside).
``.ply``
    binary little-endian; vertex ``x, y, z`` and one float64 property per descriptor column
    (names sanitised for PLY: ``dep_0.01`` -> ``dep_0p01``), faces as ``vertex_indices``.
"""
from __future__ import annotations

import datetime as _dt
import json
import os
import re
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import IO, Any

import numpy as np

from ..core.errors import MeshError, ParameterError
from .atomic import PathLike, write_group

#: Output formats of :func:`export_descriptors`, by extension.
FORMATS = (".csv", ".npz", ".ply")

#: Rows formatted per block when writing CSV: bounds memory on big meshes and keeps each
#: stretch of GIL-holding formatting short (a few ms), so a GUI thread stays responsive.
_CSV_BLOCK = 4096


# --------------------------------------------------------------------------- helpers

def sidecar_path(path: PathLike) -> Path:
    """The provenance JSON written beside an output: its extension replaced by ``.json``.

    Examples
    --------
    >>> str(sidecar_path("run/out.csv"))
    'run/out.json'
    """
    p = Path(path)
    return p.with_suffix(".json")


def _jsonable(obj: Any) -> Any:
    """``json.dumps`` fallback for numpy scalars/arrays, paths, tuples and sets."""
    if isinstance(obj, np.generic):
        return obj.item()
    if isinstance(obj, np.ndarray):
        return obj.tolist()
    if isinstance(obj, (os.PathLike,)):
        return os.fspath(obj)
    if isinstance(obj, (set, frozenset)):
        return sorted(obj)
    raise TypeError(f"{type(obj).__name__} is not JSON serialisable")


def _json_bytes(doc: dict) -> bytes:
    return (json.dumps(doc, indent=2, default=_jsonable) + "\n").encode("utf-8")


def _check_name(name: str, what: str, path: Path) -> str:
    name = str(name)
    if not name or any(ch in name for ch in ',"\r\n'):
        raise ParameterError(f"{path}: {what} {name!r} cannot be a CSV column name "
                             "(empty, or has a comma, quote or line break)")
    return name


def _output_format(path: Path, allowed: Sequence[str]) -> str:
    ext = path.suffix.lower()
    if ext not in allowed:
        raise ParameterError(f"{path}: unsupported output format {ext or '(no extension)'!r}; "
                             f"use one of {', '.join(allowed)}")
    return ext


def _per_vertex(values, n: int, path: Path, what: str) -> np.ndarray:
    v = np.asarray(values, dtype=np.float64)
    if v.ndim == 1:
        v = v[:, None]
    if v.ndim != 2 or v.shape[0] != n:
        raise ParameterError(f"{path}: {what} has shape {np.shape(values)}, expected one row "
                             f"per vertex ({n} rows)")
    return v


def _now() -> str:
    return _dt.datetime.now(_dt.timezone.utc).isoformat(timespec="seconds")


def _mesh_meta(mesh) -> dict:
    return {"name": mesh.name, "hash": mesh.content_hash(), "vertices": mesh.n_vertices,
            "faces": mesh.n_faces}


def _version() -> str:
    from .._version import __version__

    return __version__


# --------------------------------------------------------------------------- CSV

def _csv_writer(header: Sequence[str], columns: Sequence[np.ndarray], int_first: bool = True
                ) -> Callable[[IO], None]:
    """A ``write_fn`` for a CSV with a 0-based integer first column and ``%.17g`` floats.

    Why this way: per-float ``%`` formatting is the whole cost (``%.17g`` is needed for exact
    float64 round trips). One ``%`` operation per block of rows, on a format string repeated
    for every row, is ~1.7x faster than ``np.savetxt`` and ~2x faster than ``np.char.mod``.
    """
    data = np.column_stack([np.asarray(c, dtype=np.float64) for c in columns])
    n, k = data.shape
    first = "%d" if int_first else "%.17g"
    row_fmt = ",".join([first] + ["%.17g"] * (k - 1)) + "\n"

    def write(fh: IO) -> None:
        fh.write(",".join(header) + "\n")
        for start in range(0, n, _CSV_BLOCK):
            block = data[start:start + _CSV_BLOCK]
            # '%d' of a float64 index is exact below 2**53 vertices
            fh.write((row_fmt * block.shape[0]) % tuple(block.ravel().tolist()))

    return write


def _vertex_table(mesh, values: np.ndarray) -> list[np.ndarray]:
    idx = np.arange(mesh.n_vertices, dtype=np.float64)
    v = mesh.vertices
    return [idx, v[:, 0], v[:, 1], v[:, 2], values]


# --------------------------------------------------------------------------- PLY

def ply_property_names(columns: Sequence[str]) -> list[str]:
    """Column names made safe as PLY property names, unique and distinct from ``x, y, z``.

    ``.`` becomes ``p``, ``-`` becomes ``m``, ``+`` is dropped and any other character outside
    ``[A-Za-z0-9_]`` becomes ``_``.

    Examples
    --------
    >>> ply_property_names(["dep_0.01", "dep_1e-05", "x"])
    ['dep_0p01', 'dep_1em05', 'x_1']
    """
    out: list[str] = []
    taken = {"x", "y", "z"}
    for col in columns:
        s = str(col).replace(".", "p").replace("-", "m").replace("+", "")
        s = re.sub(r"[^A-Za-z0-9_]", "_", s) or "c"
        base, i = s, 1
        while s in taken:
            s = f"{base}_{i}"
            i += 1
        taken.add(s)
        out.append(s)
    return out


def _ply_writer(mesh, values: np.ndarray, columns: Sequence[str]) -> Callable[[IO], None]:
    names = ply_property_names(columns)
    vdtype = np.dtype([(c, "<f8") for c in ["x", "y", "z"] + names])
    vert = np.empty(mesh.n_vertices, dtype=vdtype)
    vert["x"], vert["y"], vert["z"] = mesh.vertices.T
    for j, nm in enumerate(names):
        vert[nm] = values[:, j]
    fdtype = np.dtype([("n", "u1"), ("idx", "<i4", (3,))])
    face = np.empty(mesh.n_faces, dtype=fdtype)
    face["n"] = 3
    face["idx"] = mesh.faces
    lines = ["ply", "format binary_little_endian 1.0",
             f"comment dep_core {_version()}",
             # the original column names, in order, for readers that want them back
             "comment columns " + " ".join(str(c).replace(" ", "_") for c in columns),
             f"element vertex {mesh.n_vertices}"]
    lines += [f"property double {c}" for c in ["x", "y", "z"] + names]
    lines += [f"element face {mesh.n_faces}", "property list uchar int vertex_indices",
              "end_header"]
    header = ("\n".join(lines) + "\n").encode("ascii", errors="replace")

    def write(fh: IO) -> None:
        fh.write(header)
        fh.write(vert.tobytes())
        fh.write(face.tobytes())

    return write


# --------------------------------------------------------------------------- NPZ

def _npz_writer(arrays: dict) -> Callable[[IO], None]:
    def write(fh: IO) -> None:
        np.savez(fh, **arrays)

    return write


# --------------------------------------------------------------------------- public writers

def descriptor_metadata(path: PathLike, mesh, result, extra: dict | None = None) -> dict:
    """The provenance document written beside a descriptor file (see :func:`export_descriptors`)."""
    path = Path(path)
    spec = result.spec
    return {
        "file": path.name,
        "format": path.suffix.lower().lstrip("."),
        "dep_core_version": _version(),
        "created": _now(),
        "descriptor": spec.kind,
        "parameters": spec.to_dict(),
        "columns": list(result.columns),
        "mesh": _mesh_meta(mesh),
        "proxy_size": result.proxy_size,
        **_path_meta(result),
        "from_cache": bool(getattr(result, "from_cache", False)),
        "timings": dict(result.timings or {}),
        "extra": dict(extra or {}),
    }


def _path_meta(result) -> dict:
    """docs/SPEC.md §5: the path, δ* and which columns are at full resolution."""
    exact = getattr(result, "exact_columns", None)
    cols = list(result.columns)
    if exact is None or len(exact) != len(cols):
        exact = [getattr(result, "proxy_size", None) is None] * len(cols)
    return {"path": getattr(result, "path", "dense"),
            "delta_star": getattr(result, "delta_star", None),
            "exact_columns": [c for c, e in zip(cols, exact) if e],
            "proxied_columns": [c for c, e in zip(cols, exact) if not e]}


def export_descriptors(path: PathLike, mesh, result, extra: dict | None = None) -> list[Path]:
    """Write a descriptor to ``.csv``, ``.npz`` or ``.ply`` with its provenance JSON beside it.

    Parameters
    ----------
    path : str or Path
        The output; its extension picks the format (docs/SPEC.md §5). The JSON goes to the same
        path with the extension replaced by ``.json`` (``out.csv`` -> ``out.json``).
    mesh : Mesh
        The mesh the descriptor belongs to (its rows are the mesh's vertices).
    result : DescriptorResult
        ``values`` (N, D), ``columns``, ``spec``, ``timings``, ``proxy_size``.
    extra : dict, optional
        JSON-serialisable additions, stored under the JSON's ``"extra"`` key (e.g. the command
        line).

    Returns
    -------
    list of Path
        ``[output, json]``.

    Raises
    ------
    ParameterError
        Unknown extension (the message lists ``.csv, .npz, .ply``), values not one row per
        vertex, columns not matching the values, a column name that CSV cannot hold.
    ExportError
        The files cannot be written; then neither file is left behind (nor a temporary file).

    The JSON holds ``file``, ``format``, ``dep_core_version``, ``created`` (UTC, ISO 8601),
    ``descriptor``, ``parameters`` (``spec.to_dict()``), ``columns``, ``mesh`` (``name``, ``hash``,
    ``vertices``, ``faces``), ``proxy_size`` (``null`` on the exact path), ``path``
    (``dense``, ``sparse``, ``hybrid`` or ``proxy``), ``delta_star`` (the largest scale
    computed exactly on the sparse path, else ``null``), ``exact_columns`` and
    ``proxied_columns`` (column names), ``from_cache``,
    ``timings`` (seconds) and ``extra``.

    Examples
    --------
    >>> import numpy as np, tempfile, os
    >>> from dep_core.core.mesh import mesh_from_arrays
    >>> from dep_core.core.descriptors import DescriptorResult, DescriptorSpec
    >>> mesh = mesh_from_arrays(np.eye(3), [[0, 1, 2]])
    >>> res = DescriptorResult(np.ones((3, 1)), ["dep_1"], DescriptorSpec(scales=(1.0,)), {})
    >>> out = os.path.join(tempfile.mkdtemp(), "a.csv")
    >>> [p.name for p in export_descriptors(out, mesh, res)]
    ['a.csv', 'a.json']
    >>> open(out).readline()
    'vertex,x,y,z,dep_1\\n'
    """
    path = Path(path)
    ext = _output_format(path, FORMATS)
    values = _per_vertex(result.values, mesh.n_vertices, path, "the descriptor")
    columns = [str(c) for c in result.columns]
    if len(columns) != values.shape[1]:
        raise ParameterError(f"{path}: {len(columns)} column names for {values.shape[1]} "
                             "descriptor columns")
    meta = descriptor_metadata(path, mesh, result, extra)
    if ext == ".csv":
        for c in columns:
            _check_name(c, "column", path)
        writer = _csv_writer(["vertex", "x", "y", "z"] + columns, _vertex_table(mesh, values))
    elif ext == ".npz":
        arrays = {"values": values, "vertices": mesh.vertices, "faces": mesh.faces,
                  "columns": np.array(columns, dtype=str),
                  "spec": np.array(json.dumps(meta["parameters"], default=_jsonable)),
                  "meta": np.array(json.dumps(meta, default=_jsonable))}
        if result.spec.needs_geodesics:
            arrays["scales"] = np.asarray(result.spec.scales, dtype=np.float64)
        arrays["exact_columns"] = np.array([c in meta["exact_columns"] for c in columns])
        writer = _npz_writer(arrays)
    else:
        writer = _ply_writer(mesh, values, columns)
    doc = _json_bytes(meta)
    return write_group([(path, writer, "w" if ext == ".csv" else "wb"),
                         (sidecar_path(path), lambda fh: fh.write(doc), "wb")])


def _check_csv_target(path: Path) -> None:
    if path.suffix.lower() == ".json":
        raise ParameterError(f"{path}: the output cannot be a .json file (that name is for "
                             "the provenance written beside it); use .csv")


def export_matches(path: PathLike, source, target, distance, extra: dict | None = None
                   ) -> list[Path]:
    """Write a correspondence as CSV ``source,target,distance`` plus its JSON beside it.

    Parameters
    ----------
    path : str or Path
        The CSV (any extension but ``.json``; ``.csv`` is expected). JSON: extension -> ``.json``.
    source, target : (K,) int arrays
        0-based vertex indices: a row per source vertex and its match on the target.
    distance : (K,) float array
        Descriptor-space distance of each match, written with ``%.17g``.
    extra : dict, optional
        Stored under ``"extra"`` in the JSON (e.g. the two meshes, method, normalisation).

    Returns
    -------
    list of Path
        ``[csv, json]``.

    Examples
    --------
    >>> import tempfile, os
    >>> out = os.path.join(tempfile.mkdtemp(), "m.csv")
    >>> _ = export_matches(out, [0, 1], [1, 0], [0.5, 0.25])
    >>> print(open(out).read(), end="")
    source,target,distance
    0,1,0.5
    1,0,0.25
    """
    path = Path(path)
    _check_csv_target(path)
    src = np.asarray(source)
    tgt = np.asarray(target)
    dist = np.asarray(distance, dtype=np.float64)
    if not (src.ndim == tgt.ndim == dist.ndim == 1 and src.shape == tgt.shape == dist.shape):
        raise ParameterError(f"{path}: source, target and distance must be 1-D arrays of one "
                             f"length, got {src.shape}, {tgt.shape}, {dist.shape}")
    for name, a in (("source", src), ("target", tgt)):
        if a.size and (not np.issubdtype(a.dtype, np.integer) or a.min() < 0):
            raise ParameterError(f"{path}: {name} indices must be non-negative integers")
    src_f = src.astype(np.float64)
    tgt_f = tgt.astype(np.float64)
    row_fmt = "%d,%d,%.17g\n"

    def write(fh: IO) -> None:
        fh.write("source,target,distance\n")
        for start in range(0, src.size, _CSV_BLOCK):
            sl = slice(start, start + _CSV_BLOCK)
            block = np.column_stack([src_f[sl], tgt_f[sl], dist[sl]])
            fh.write((row_fmt * block.shape[0]) % tuple(block.ravel().tolist()))

    meta = {"file": path.name, "format": "csv", "dep_core_version": _version(),
            "created": _now(), "rows": int(src.size), "columns": ["source", "target", "distance"],
            "extra": dict(extra or {})}
    doc = _json_bytes(meta)
    return write_group([(path, write, "w"), (sidecar_path(path), lambda fh: fh.write(doc), "wb")])


def export_scalar_map(path: PathLike, mesh, values, name: str, extra: dict | None = None
                      ) -> list[Path]:
    """Write one per-vertex scalar (e.g. a dissimilarity map) as CSV ``vertex,x,y,z,<name>``.

    Same CSV rules as :func:`export_descriptors` (0-based vertex, ``%.17g``); a JSON beside it
    records the mesh and ``extra``.

    Returns
    -------
    list of Path
        ``[csv, json]``.

    Examples
    --------
    >>> import numpy as np, tempfile, os
    >>> from dep_core.core.mesh import mesh_from_arrays
    >>> mesh = mesh_from_arrays(np.eye(3), [[0, 1, 2]])
    >>> out = os.path.join(tempfile.mkdtemp(), "map.csv")
    >>> _ = export_scalar_map(out, mesh, [0.0, 1.5, 2.0], "dissimilarity")
    >>> open(out).read().splitlines()[:2]
    ['vertex,x,y,z,dissimilarity', '0,1,0,0,0']
    """
    path = Path(path)
    _check_csv_target(path)
    name = _check_name(name, "name", path)
    v = _per_vertex(values, mesh.n_vertices, path, name)
    if v.shape[1] != 1:
        raise ParameterError(f"{path}: {name} must be one value per vertex, got {v.shape[1]}")
    writer = _csv_writer(["vertex", "x", "y", "z", name], _vertex_table(mesh, v))
    meta = {"file": path.name, "format": "csv", "dep_core_version": _version(),
            "created": _now(), "columns": [name], "mesh": _mesh_meta(mesh),
            "extra": dict(extra or {})}
    doc = _json_bytes(meta)
    return write_group([(path, writer, "w"), (sidecar_path(path), lambda fh: fh.write(doc), "wb")])


# --------------------------------------------------------------------------- reading back

def _read_sidecar(path: Path) -> dict:
    """The JSON beside ``path`` if it exists, parses and describes this very file; else {}."""
    side = sidecar_path(path)
    try:
        doc = json.loads(side.read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return {}
    if not isinstance(doc, dict) or doc.get("file") not in (None, path.name):
        return {}
    return doc


def read_descriptor_file(path: PathLike) -> tuple[np.ndarray, list[str], dict]:
    """Read back a ``.npz`` or ``.csv`` descriptor file written by :func:`export_descriptors`.

    ``dep match`` accepts such files in place of meshes.

    Parameters
    ----------
    path : str or Path

    Returns
    -------
    values : (N, D) float64 array
    columns : list of str
    meta : dict
        The provenance (from the NPZ's ``meta``, or for CSV the JSON beside the file when it
        describes this file; possibly empty), plus ``"vertices"`` (N, 3) float64 and, for NPZ,
        ``"faces"`` (M, 3) int64 arrays, so a caller can rebuild the mesh.

    Raises
    ------
    MeshError
        The file is missing, unreadable, or not a descriptor file (message: file and problem).

    Examples
    --------
    >>> import numpy as np, tempfile, os
    >>> from dep_core.core.mesh import mesh_from_arrays
    >>> from dep_core.core.descriptors import DescriptorResult, DescriptorSpec
    >>> mesh = mesh_from_arrays(np.eye(3), [[0, 1, 2]])
    >>> res = DescriptorResult(np.ones((3, 1)), ["dep_1"], DescriptorSpec(scales=(1.0,)), {})
    >>> out = os.path.join(tempfile.mkdtemp(), "a.npz")
    >>> _ = export_descriptors(out, mesh, res)
    >>> values, columns, meta = read_descriptor_file(out)
    >>> values.shape, columns, meta["mesh"]["vertices"]
    ((3, 1), ['dep_1'], 3)
    """
    path = Path(path)
    if not path.is_file():
        raise MeshError(str(path), "no such file" if not path.exists() else "not a file")
    ext = path.suffix.lower()
    try:
        with open(path, "rb") as fh:
            magic = fh.read(6)
    except OSError as err:
        raise MeshError(str(path), f"cannot read: {err.strerror or err}") from None
    if magic.startswith(b"PK") or ext == ".npz":
        return _read_npz(path)
    if ext == ".csv" or magic.startswith(b"vertex"):
        return _read_csv(path)
    raise MeshError(str(path), "not a descriptor file (expected .npz or .csv written by "
                               "dep compute)")


def _read_npz(path: Path) -> tuple[np.ndarray, list[str], dict]:
    src = str(path)
    try:
        with np.load(path, allow_pickle=False) as z:
            missing = [k for k in ("values", "columns") if k not in z.files]
            if missing:
                raise MeshError(src, f"not a descriptor file: no {', '.join(missing)} array")
            values = np.asarray(z["values"], dtype=np.float64)
            columns = [str(c) for c in z["columns"].tolist()]
            meta: dict = {}
            if "meta" in z.files:
                meta = json.loads(str(z["meta"]))
            elif "spec" in z.files:
                meta = {"parameters": json.loads(str(z["spec"]))}
            for k in ("vertices", "faces"):
                if k in z.files:
                    meta[k] = np.asarray(z[k], dtype=np.float64 if k == "vertices" else np.int64)
    except MeshError:
        raise
    except Exception as err:  # noqa: BLE001 (OSError, BadZipFile, zlib or JSON errors of a damaged file)
        raise MeshError(src, f"unreadable descriptor file: {err}") from None
    if values.ndim != 2 or len(columns) != values.shape[1]:
        raise MeshError(src, f"values of shape {values.shape} do not match {len(columns)} columns")
    if "vertices" in meta and meta["vertices"].shape != (values.shape[0], 3):
        raise MeshError(src, "vertices do not match the descriptor rows")
    return values, columns, meta


def _read_csv(path: Path) -> tuple[np.ndarray, list[str], dict]:
    src = str(path)
    try:
        with open(path, encoding="utf-8") as fh:
            header = fh.readline().rstrip("\r\n").split(",")
            if header[:4] != ["vertex", "x", "y", "z"] or len(header) < 5:
                raise MeshError(src, "not a descriptor CSV: the header must start with "
                                     "vertex,x,y,z and have at least one descriptor column")
            table = np.loadtxt(fh, delimiter=",", dtype=np.float64, ndmin=2)
    except MeshError:
        raise
    except (OSError, ValueError, UnicodeDecodeError) as err:
        raise MeshError(src, f"unreadable descriptor CSV: {err}") from None
    if table.shape[0] == 0:
        raise MeshError(src, "the descriptor CSV has no rows")
    if table.shape[1] != len(header):
        raise MeshError(src, f"rows have {table.shape[1]} fields, the header {len(header)}")
    if not np.array_equal(table[:, 0], np.arange(table.shape[0])):
        raise MeshError(src, "the vertex column must be 0, 1, 2, ... in order")
    meta = _read_sidecar(path)
    meta["vertices"] = np.ascontiguousarray(table[:, 1:4])
    return np.ascontiguousarray(table[:, 4:]), header[4:], meta

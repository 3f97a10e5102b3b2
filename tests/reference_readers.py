"""What other readers make of a mesh file: vertex and triangle counts from trimesh, meshio,
pyvista (VTK) and libigl, for the real-world corpus (tests/test_corpus.py,
bench/corpus_table.py).

Each ``*_counts(path)`` returns ``(vertices, triangles, positions)`` when the library reads the
file as a surface (at least one face), ``None`` when it reads it but finds no surface (points,
lines, volume cells only), and raises when it cannot read it. ``positions`` is the number of
distinct positions (as float32) of the vertices the faces use: it does not change when a reader
splits vertices at texture seams. Counts are taken the way ``load_mesh`` counts (docs/SPEC.md
§4):

* vertices are the file's vertices as the library stores them, nothing merged (trimesh with
  ``process=False``, for OBJ ``maintain_order=True``; trimesh and VTK still split an OBJ or PLY
  vertex wherever its texture coordinate or normal changes, libigl and meshio do not); for a
  triangle soup (STL) the number of distinct corners, which is what welding exactly coincident
  corners leaves;
* faces after triangulation: a k-gon is k - 2 triangles, a strip of k indices k - 2 (with -1
  restarts in PLY), second-order cells count as their linear form, volume, line and vertex cells
  not at all.
"""
from __future__ import annotations

import contextlib
import io
import logging
import warnings
from pathlib import Path

import numpy as np

#: The extensions each reference library reads (lower case).
TRIMESH_EXT = {".off", ".obj", ".ply", ".stl", ".glb", ".gltf"}
MESHIO_EXT = {".off", ".obj", ".ply", ".stl", ".vtk", ".vtu", ".msh", ".mesh"}
PYVISTA_EXT = {".ply", ".stl", ".obj", ".vtk", ".vtu", ".vtp", ".glb", ".gltf"}
LIBIGL_EXT = {".off", ".obj", ".ply", ".stl", ".mesh", ".msh"}

#: Triangles per cell of each meshio cell type that is a surface cell.
_SURFACE_TRIANGLES = {"triangle": 1, "quad": 2, "triangle6": 1, "triangle7": 1, "quad8": 2,
                      "quad9": 2, "pixel": 2}
#: VTK cell type ids of surface cells -> triangles (None: k - 2).
_VTK_SURFACE = {5: 1, 6: None, 7: None, 8: 2, 9: 2, 22: 1, 23: 2, 28: 2, 34: 1}


@contextlib.contextmanager
def quiet():
    """No library chatter on the test's terminal."""
    out = io.StringIO()
    loggers = [logging.getLogger(n) for n in ("trimesh", "meshio")]
    levels = [lg.level for lg in loggers]
    for lg in loggers:
        lg.setLevel(logging.CRITICAL)
    try:
        with warnings.catch_warnings(), contextlib.redirect_stdout(out), \
                contextlib.redirect_stderr(out):
            warnings.simplefilter("ignore")
            yield
    finally:
        for lg, level in zip(loggers, levels):
            lg.setLevel(level)


def _distinct(rows: np.ndarray) -> int:
    rows = np.asarray(rows, np.float64) + 0.0  # -0.0 == 0.0, as the STL weld
    return int(np.unique(rows, axis=0).shape[0]) if rows.size else 0


def positions(vertices, faces) -> int:
    """Distinct float32 positions of the vertices that faces use."""
    v = np.asarray(vertices, np.float64)
    used = np.unique(np.asarray(faces, np.int64).ravel())
    used = used[(used >= 0) & (used < len(v))]
    return _distinct(v[used].astype(np.float32))


def trimesh_counts(path: Path):
    import trimesh

    ext = path.suffix.lower()
    kwargs = {"process": False, "skip_materials": True}
    if ext == ".obj":
        kwargs["maintain_order"] = True
    with quiet():
        scene = trimesh.load_scene(str(path), **kwargs)
    vs, fs, offset, raw = [], [], 0, []
    for node in scene.graph.nodes_geometry:
        transform, name = scene.graph[node]
        g = scene.geometry[name]
        if isinstance(g, trimesh.Trimesh) and len(g.faces):
            raw.append(np.any(g.vertices))
            vs.append(trimesh.transform_points(np.asarray(g.vertices, np.float64), transform))
            fs.append(np.asarray(g.faces) + offset)
            offset += len(g.vertices)
    if not fs:
        return None
    v, f = np.concatenate(vs), np.concatenate(fs)
    if not any(raw):  # trimesh's placeholder zeros for geometry it could not decode
        raise RuntimeError("all vertices are 0 (placeholder for undecoded data)")
    nv = _distinct(v) if ext == ".stl" else len(v)
    return nv, len(f), positions(v, f)


def meshio_counts(path: Path):
    import meshio

    with quiet():
        try:
            mesh = meshio.read(str(path))
        except SystemExit as err:  # meshio exits on cells it cannot handle
            raise RuntimeError("meshio exited") from err
    nf, used = 0, []
    for block in mesh.cells:
        if block.type in _SURFACE_TRIANGLES:
            nf += _SURFACE_TRIANGLES[block.type] * len(block.data)
        elif block.type == "polygon":
            data = block.data
            nf += int(sum(len(c) - 2 for c in data)) if not hasattr(data, "shape") else \
                int(data.shape[0] * (data.shape[1] - 2))
        else:
            continue
        used.extend(np.asarray(c).ravel() for c in block.data)
    if nf == 0:
        return None
    nv = len(mesh.points)
    if path.suffix.lower() == ".stl":
        nv = _distinct(mesh.points)
    return nv, nf, positions(mesh.points, np.concatenate(used))


def pyvista_counts(path: Path):
    import pyvista as pv

    with quiet():
        mesh = pv.read(str(path))
    if isinstance(mesh, pv.MultiBlock):
        mesh = mesh.combine()
    if not isinstance(mesh, (pv.PolyData, pv.UnstructuredGrid)):
        mesh = mesh.cast_to_unstructured_grid()
    from vtkmodules.util.numpy_support import vtk_to_numpy

    nf, used = 0, []
    if isinstance(mesh, pv.PolyData):
        for cells in (mesh.GetPolys(), mesh.GetStrips()):
            sizes = np.diff(vtk_to_numpy(cells.GetOffsetsArray()))
            nf += int(np.maximum(sizes - 2, 0).sum())
            used.append(vtk_to_numpy(cells.GetConnectivityArray()))
    else:
        types = np.asarray(mesh.celltypes)
        offsets = np.asarray(mesh.offset)
        conn = vtk_to_numpy(mesh.GetCells().GetConnectivityArray())
        for i, (t, k) in enumerate(zip(types.tolist(), np.diff(offsets).tolist())):
            if t in _VTK_SURFACE:
                nf += _VTK_SURFACE[t] if _VTK_SURFACE[t] is not None else max(k - 2, 0)
                used.append(conn[offsets[i]:offsets[i + 1]])
    if nf == 0:
        return None
    nv = mesh.n_points
    if path.suffix.lower() == ".stl":
        nv = _distinct(mesh.points)
    return nv, nf, positions(mesh.points, np.concatenate(used))


def libigl_counts(path: Path):
    import igl

    ext = path.suffix.lower()
    if ext == ".mesh":
        v, _t, f = igl.readMESH(str(path))
    elif ext == ".msh":
        v, f, *_ = igl.readMSH(str(path))
    else:
        v, f = igl.read_triangle_mesh(str(path))
    v, f = np.asarray(v), np.asarray(f)
    if f.size == 0 or f.ndim != 2 or f.shape[1] != 3:
        return None
    nv = v.shape[0]
    if ext == ".stl":  # libigl welds STL corners itself: count the distinct positions it kept
        nv = _distinct(v)
    return nv, int(f.shape[0]), positions(v, f)


READERS = {"trimesh": (trimesh_counts, TRIMESH_EXT), "meshio": (meshio_counts, MESHIO_EXT),
           "pyvista": (pyvista_counts, PYVISTA_EXT), "libigl": (libigl_counts, LIBIGL_EXT)}


def references(path: Path, readers=("trimesh", "meshio", "pyvista", "libigl")) -> dict:
    """``{reader: (nv, nf) | None | "error: ..."}`` for the readers that know the extension."""
    out = {}
    for name in readers:
        fn, exts = READERS[name]
        if path.suffix.lower() not in exts:
            continue
        try:
            out[name] = fn(path)
        except Exception as err:  # noqa: BLE001 (any failure of a reference is just recorded)
            out[name] = "error: " + (" ".join(str(err).split()) or type(err).__name__)[:120]
    return out


def surface_counts(refs: dict) -> set:
    """The distinct (nv, nf) pairs of the references that read the file as a surface."""
    return {tuple(v[:2]) for v in refs.values() if isinstance(v, tuple)}


def surface_geometry(refs: dict) -> set:
    """The distinct (positions, nf) pairs of the references that read the file as a surface."""
    return {(v[2], v[1]) for v in refs.values() if isinstance(v, tuple)}


# --------------------------------------------------------------------------------------------
# a reader in a process of its own: a native reader that crashes (VTK's OBJ reader does, on
# some files) takes only that process down
# --------------------------------------------------------------------------------------------

def ours(path: Path):
    """``(nv, nf, positions, format)`` from load_mesh, or the reason of its MeshError."""
    import dep_core

    try:
        m = dep_core.load_mesh(path)
    except dep_core.MeshError as err:
        text = str(err)
        return text[len(str(path)) + 2:] if text.startswith(str(path) + ": ") else text
    return m.n_vertices, m.n_faces, positions(m.vertices, m.faces), m.source_info["format"]


class Worker:
    """A child process that answers ``reader(path)`` calls, restarted after a crash."""

    def __init__(self, reader: str):
        self.reader = reader
        self.proc = None

    def _start(self):
        import subprocess
        import sys

        self.proc = subprocess.Popen(
            [sys.executable, "-u", __file__, "--serve", self.reader], stdin=subprocess.PIPE,
            stdout=subprocess.PIPE, stderr=subprocess.DEVNULL, text=True,
            cwd=str(Path(__file__).parent))

    def __call__(self, path: Path, timeout: float = 300):
        import json

        if self.proc is None or self.proc.poll() is not None:
            self._start()
        self.proc.stdin.write(str(path) + "\n")
        self.proc.stdin.flush()
        line = self.proc.stdout.readline()
        while line and not line.startswith("@@"):  # a native library's stray output
            line = self.proc.stdout.readline()
        if not line:
            code = self.proc.wait()
            self.proc = None
            return f"error: the reader crashed (exit status {code})"
        value = json.loads(line[2:])
        return tuple(value) if isinstance(value, list) else value

    def close(self):
        if self.proc is not None and self.proc.poll() is None:
            self.proc.stdin.close()
            self.proc.wait(timeout=30)


def _serve(reader: str) -> None:
    import json
    import os
    import sys

    fn = ours if reader == "ours" else READERS[reader][0]
    answers = os.fdopen(os.dup(1), "w")  # libigl prints on fd 1: send that to /dev/null
    null = os.open(os.devnull, os.O_WRONLY)
    os.dup2(null, 1)
    sys.stdout = open(os.devnull, "w")  # noqa: SIM115
    for line in sys.stdin:
        path = Path(line.rstrip("\n"))
        try:
            value = fn(path)
        except Exception as err:  # noqa: BLE001 (any failure of a reference is just recorded)
            value = "error: " + (" ".join(str(err).split()) or type(err).__name__)[:120]
        answers.write("@@" + json.dumps(value) + "\n")
        answers.flush()


if __name__ == "__main__":
    import sys

    if len(sys.argv) == 3 and sys.argv[1] == "--serve":
        _serve(sys.argv[2])

"""The triangle mesh type, its validation and the geometry DEP needs.

A :class:`Mesh` holds vertices ``(N, 3) float64`` and triangles ``(M, 3) int64``; derived
quantities (barycentric cell areas, the undirected edge graph, connected components,
diagnostics) are computed once, on first use. Loading files lives in :mod:`dep_core.mesh_io`.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from functools import cached_property
from typing import Optional

import numpy as np
import scipy.sparse as sp
from scipy.sparse.csgraph import connected_components

from .errors import MeshError


@dataclass(eq=False)
class Mesh:
    """A validated triangle mesh.

    Build one with :func:`mesh_from_arrays` (validates) or :func:`dep_core.load_mesh`.

    Attributes
    ----------
    vertices : (N, 3) float64 array
    faces : (M, 3) int64 array of 0-based vertex indices
    name : str
        The file it came from, or a label; used in messages.
    warnings : list of str
        Problems found and tolerated (duplicate vertices, boundaries, ...).
    """

    vertices: np.ndarray
    faces: np.ndarray
    name: str = "<arrays>"
    warnings: list[str] = field(default_factory=list)

    @property
    def n_vertices(self) -> int:
        return int(self.vertices.shape[0])

    @property
    def n_faces(self) -> int:
        return int(self.faces.shape[0])

    @cached_property
    def face_areas(self) -> np.ndarray:
        """(M,) triangle areas."""
        v = self.vertices
        f = self.faces
        cross = np.cross(v[f[:, 1]] - v[f[:, 0]], v[f[:, 2]] - v[f[:, 0]])
        return 0.5 * np.linalg.norm(cross, axis=1)

    @cached_property
    def areas(self) -> np.ndarray:
        """(N,) barycentric cell areas Omega_i: a third of the areas of the triangles at i.

        0 for a vertex in no triangle. Equal to libigl's barycentric mass matrix diagonal.
        """
        third = np.repeat(self.face_areas / 3.0, 3)
        return np.bincount(self.faces.ravel(), weights=third, minlength=self.n_vertices)

    @cached_property
    def total_area(self) -> float:
        return float(self.face_areas.sum())

    @cached_property
    def edges(self) -> np.ndarray:
        """(E, 2) unique undirected edges ``i < j``, sorted."""
        f = self.faces
        e = np.concatenate([f[:, [0, 1]], f[:, [1, 2]], f[:, [2, 0]]])
        e.sort(axis=1)
        e = e[e[:, 0] != e[:, 1]]  # degenerate faces can repeat a vertex
        return np.unique(e, axis=0)

    @cached_property
    def edge_lengths(self) -> np.ndarray:
        """(E,) Euclidean lengths of :attr:`edges`."""
        e = self.edges
        return np.linalg.norm(self.vertices[e[:, 0]] - self.vertices[e[:, 1]], axis=1)

    @cached_property
    def edge_graph(self) -> sp.csr_matrix:
        """Symmetric (N, N) CSR adjacency weighted by edge length (the Dijkstra graph)."""
        e = self.edges
        w = self.edge_lengths
        n = self.n_vertices
        g = sp.coo_matrix(
            (np.concatenate([w, w]), (np.concatenate([e[:, 0], e[:, 1]]),
                                      np.concatenate([e[:, 1], e[:, 0]]))),
            shape=(n, n),
        ).tocsr()
        g.sort_indices()
        return g

    @cached_property
    def component_labels(self) -> np.ndarray:
        """(N,) connected-component label of every vertex (on the edge graph)."""
        _, labels = connected_components(self.edge_graph, directed=False)
        return labels

    @property
    def n_components(self) -> int:
        return int(self.component_labels.max()) + 1 if self.n_vertices else 0

    def bounding_box_diagonal(self) -> float:
        return float(np.linalg.norm(self.vertices.max(0) - self.vertices.min(0)))

    def content_hash(self) -> str:
        """A hex digest of the vertex and face arrays (the cache key of the geometry)."""
        import hashlib

        h = hashlib.blake2b(digest_size=16)
        h.update(np.ascontiguousarray(self.vertices, dtype="<f8").tobytes())
        h.update(np.ascontiguousarray(self.faces, dtype="<i8").tobytes())
        return h.hexdigest()

    def summary(self) -> dict:
        """Counts and diagnostics, JSON-serialisable (``dep info``, the viewer's status)."""
        return {
            "name": self.name,
            "vertices": self.n_vertices,
            "faces": self.n_faces,
            "edges": int(self.edges.shape[0]),
            "components": self.n_components,
            "area": self.total_area,
            "bounding_box_diagonal": self.bounding_box_diagonal(),
            "warnings": list(self.warnings),
        }


def mesh_from_arrays(vertices, faces, name: Optional[str] = None) -> Mesh:
    """Validate arrays and build a :class:`Mesh`.

    Parameters
    ----------
    vertices : array_like, (N, 3)
    faces : array_like, (M, 3) integer, 0-based
    name : str, optional
        Used in messages (the file name when called by the loader).

    Raises
    ------
    MeshError
        Wrong shapes, NaN/inf coordinates, indices out of range, no vertices or no faces.

    Examples
    --------
    >>> import numpy as np
    >>> m = mesh_from_arrays(np.eye(3), [[0, 1, 2]])
    >>> round(float(m.areas.sum()), 6)
    0.866025
    """
    src = name or "<arrays>"
    v = np.asarray(vertices)
    f = np.asarray(faces)
    if v.ndim != 2 or v.shape[1] != 3:
        raise MeshError(src, f"vertices must be an (N, 3) array, got shape {v.shape}")
    if v.shape[0] == 0:
        raise MeshError(src, "the mesh has no vertices")
    if not np.issubdtype(v.dtype, np.number):
        raise MeshError(src, f"vertex coordinates must be numbers, got {v.dtype}")
    v = np.ascontiguousarray(v, dtype=np.float64)
    if not np.isfinite(v).all():
        bad = int((~np.isfinite(v).all(axis=1)).sum())
        raise MeshError(src, f"{bad} vertices have NaN or infinite coordinates")
    if f.size == 0:
        raise MeshError(src, "the mesh has no faces (a point cloud); DEP needs a triangle mesh")
    if f.ndim != 2 or f.shape[1] != 3:
        raise MeshError(src, f"faces must be an (M, 3) array of triangles, got shape {f.shape}")
    if not np.issubdtype(f.dtype, np.integer):
        if not np.issubdtype(f.dtype, np.floating) or not np.all(np.mod(f, 1) == 0):
            raise MeshError(src, "face indices must be integers")
    f = np.ascontiguousarray(f, dtype=np.int64)
    lo, hi = int(f.min()), int(f.max())
    if lo < 0 or hi >= v.shape[0]:
        raise MeshError(
            src, f"face index out of range: indices span [{lo}, {hi}] but there are "
            f"{v.shape[0]} vertices")
    mesh = Mesh(v, f, name=src)
    mesh.warnings.extend(diagnose(mesh))
    return mesh


def diagnose(mesh: Mesh) -> list[str]:
    """Problems DEP tolerates but a user should know about (one sentence each)."""
    out: list[str] = []
    n = mesh.n_vertices
    referenced = np.zeros(n, dtype=bool)
    referenced[mesh.faces.ravel()] = True
    if (~referenced).any():
        out.append(f"{int((~referenced).sum())} unreferenced vertices (area 0, no relation to "
                   "the rest)")
    zero = mesh.face_areas <= 1e-14 * max(mesh.bounding_box_diagonal(), 1e-300) ** 2
    if zero.any():
        out.append(f"{int(zero.sum())} zero-area faces")
    if mesh.n_components > 1:
        out.append(f"{mesh.n_components} connected components: pairs in different components "
                   "have no relation")
    return out

"""The triangle mesh type, its validation and the geometry DEP needs.

A :class:`Mesh` holds vertices ``(N, 3) float64`` and triangles ``(M, 3) int64``; derived
quantities (barycentric cell areas, the undirected edge graph, connected components,
diagnostics) are computed once, on first use. Loading files lives in :mod:`dep_core.io.meshes`.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from functools import cached_property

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
    source_info : dict
        What the loader did (``format``, ``polygons_triangulated``, ``stl_corners``, ...);
        empty for meshes built from arrays.
    """

    vertices: np.ndarray
    faces: np.ndarray
    name: str = "<arrays>"
    warnings: list[str] = field(default_factory=list)
    source_info: dict = field(default_factory=dict)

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
    def _edge_table(self) -> tuple[np.ndarray, np.ndarray]:
        """Unique undirected edges (sorted) and how many face sides use each."""
        f = self.faces
        e = np.concatenate([f[:, [0, 1]], f[:, [1, 2]], f[:, [2, 0]]])
        e.sort(axis=1)
        e = e[e[:, 0] != e[:, 1]]  # degenerate faces can repeat a vertex
        # One int64 key per edge: sorting keys = lexicographic sort of (i, j), and much
        # faster than np.unique(axis=0).
        n = max(self.n_vertices, 1)
        keys, counts = np.unique(e[:, 0] * n + e[:, 1], return_counts=True)
        edges = np.stack([keys // n, keys % n], axis=1).astype(np.int64)
        return edges, counts.astype(np.int64)

    @cached_property
    def edges(self) -> np.ndarray:
        """(E, 2) unique undirected edges ``i < j``, sorted."""
        return self._edge_table[0]

    @cached_property
    def edge_face_counts(self) -> np.ndarray:
        """(E,) number of triangle sides on each of :attr:`edges` (1 boundary, 2 manifold)."""
        return self._edge_table[1]

    @cached_property
    def boundary_edges(self) -> np.ndarray:
        """(B, 2) edges used by exactly one triangle (the rim of an open or partial shape)."""
        return self.edges[self.edge_face_counts == 1]

    @cached_property
    def n_boundary_loops(self) -> int:
        """Connected pieces of the boundary: one per hole for a manifold boundary.

        Two holes touching at a single vertex count as one piece.
        """
        b = self.boundary_edges
        if b.shape[0] == 0:
            return 0
        verts, inv = np.unique(b.ravel(), return_inverse=True)
        inv = inv.reshape(-1, 2)
        k = verts.shape[0]
        g = sp.coo_matrix((np.ones(inv.shape[0]), (inv[:, 0], inv[:, 1])), shape=(k, k))
        return int(connected_components(g, directed=False)[0])

    @cached_property
    def n_non_manifold_edges(self) -> int:
        """Edges shared by more than two triangles."""
        return int((self.edge_face_counts > 2).sum())

    @cached_property
    def n_unreferenced_vertices(self) -> int:
        """Vertices in no triangle (area 0)."""
        referenced = np.zeros(self.n_vertices, dtype=bool)
        referenced[self.faces.ravel()] = True
        return int((~referenced).sum())

    @cached_property
    def n_duplicate_vertices(self) -> int:
        """Vertices with exactly the coordinates of an earlier vertex (kept, not merged)."""
        return self.n_vertices - int(unique_rows(self.vertices)[0].shape[0])

    @cached_property
    def n_zero_area_faces(self) -> int:
        """Triangles whose area is below 1e-14 times the squared bounding-box diagonal."""
        tol = 1e-14 * max(self.bounding_box_diagonal(), 1e-300) ** 2
        return int((self.face_areas <= tol).sum())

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
            "boundary_edges": int(self.boundary_edges.shape[0]),
            "boundary_loops": self.n_boundary_loops,
            "non_manifold_edges": self.n_non_manifold_edges,
            "duplicate_vertices": self.n_duplicate_vertices,
            "unreferenced_vertices": self.n_unreferenced_vertices,
            "zero_area_faces": self.n_zero_area_faces,
            "format": self.source_info.get("format"),
            "polygons_triangulated": int(self.source_info.get("polygons_triangulated", 0)),
            "warnings": list(self.warnings),
        }


def unique_rows(points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Exactly equal rows of an (N, 3) array, grouped in first-appearance order.

    ``-0.0`` equals ``0.0``. Returns ``first`` (K,), the index of the first occurrence of each
    distinct row, increasing, and ``inverse`` (N,), the group of every row, so that
    ``points[first][inverse] == points``. A lexicographic sort: much faster than
    ``np.unique(axis=0)``.

    Examples
    --------
    >>> first, inverse = unique_rows(np.array([[1., 0, 0], [0, 0, 0], [1, 0, 0]]))
    >>> first.tolist(), inverse.tolist()
    ([0, 1], [0, 1, 0])
    """
    p = np.asarray(points, dtype=np.float64) + 0.0  # -0.0 -> 0.0
    n = p.shape[0]
    if n == 0:
        return np.zeros(0, np.int64), np.zeros(0, np.int64)
    order = np.lexsort(p.T[::-1])  # stable: equal rows keep their file order
    s = p[order]
    new_group = np.ones(n, dtype=bool)
    new_group[1:] = (s[1:] != s[:-1]).any(axis=1)
    group_sorted = np.cumsum(new_group) - 1
    firsts = order[new_group]              # first occurrence of each group (stable sort)
    rank = np.argsort(np.argsort(firsts))  # groups renumbered by first appearance
    inverse = np.empty(n, np.int64)
    inverse[order] = rank[group_sorted]
    return np.sort(firsts).astype(np.int64), inverse


def mesh_from_arrays(vertices, faces, name: str | None = None) -> Mesh:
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
        Wrong shapes, NaN/inf coordinates, coordinates above 1e150 in magnitude (their areas
        overflow), indices out of range, no vertices or no faces.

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
    big = float(np.abs(v).max())
    if big > 1e150:  # squared lengths (areas, edge norms) would overflow to inf
        raise MeshError(src, f"coordinates up to {big:.3g} in magnitude are too large (areas "
                        "would overflow); rescale the mesh")
    if f.size == 0:
        raise MeshError(src, "the mesh has no faces (a point cloud); DEP needs a triangle mesh")
    if f.ndim != 2 or f.shape[1] != 3:
        raise MeshError(src, f"faces must be an (M, 3) array of triangles, got shape {f.shape}")
    if not np.issubdtype(f.dtype, np.integer) and (
            not np.issubdtype(f.dtype, np.floating) or not np.all(np.mod(f, 1) == 0)):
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
    """Problems DEP tolerates but a user should know about (one sentence each).

    Duplicate vertices, unreferenced vertices, zero-area faces, several connected components,
    non-manifold edges and boundaries. The mesh is not changed.

    Examples
    --------
    >>> import numpy as np
    >>> m = Mesh(np.array([[0., 0, 0], [1, 0, 0], [0, 1, 0]]), np.array([[0, 1, 2]]))
    >>> diagnose(m)
    ['3 boundary edges in 1 boundary loop (an open or partial shape)']
    """
    out: list[str] = []
    dup = mesh.n_duplicate_vertices
    if dup:
        out.append(f"{dup} duplicate vertices (same coordinates as an earlier vertex; kept as "
                   "separate vertices, not connected to it)")
    unref = mesh.n_unreferenced_vertices
    if unref:
        out.append(f"{unref} unreferenced vertices (area 0, no relation to the rest)")
    zero = mesh.n_zero_area_faces
    if zero:
        out.append(f"{zero} zero-area faces")
    if mesh.n_components > 1:
        out.append(f"{mesh.n_components} connected components: pairs in different components "
                   "have no relation")
    nm = mesh.n_non_manifold_edges
    if nm:
        out.append(f"{nm} non-manifold edges (shared by more than two faces)")
    nb = int(mesh.boundary_edges.shape[0])
    if nb:
        loops = mesh.n_boundary_loops
        out.append(f"{nb} boundary edges in {loops} boundary loop{'s' if loops != 1 else ''} "
                   "(an open or partial shape)")
    return out


def icosphere(level: int = 2, radius: float = 1.0) -> tuple[np.ndarray, np.ndarray]:
    """A unit icosahedron subdivided ``level`` times and projected to the sphere.

    ``10 * 4**level + 2`` vertices; closed, genus 0, outward-oriented. Deterministic: for
    warm-ups, examples, benchmarks' generated meshes.

    Examples
    --------
    >>> V, F = icosphere(2)
    >>> V.shape, F.shape
    ((162, 3), (320, 3))
    """
    t = (1.0 + 5.0 ** 0.5) / 2.0
    v = np.array([[-1, t, 0], [1, t, 0], [-1, -t, 0], [1, -t, 0], [0, -1, t], [0, 1, t],
                  [0, -1, -t], [0, 1, -t], [t, 0, -1], [t, 0, 1], [-t, 0, -1], [-t, 0, 1]],
                 dtype=np.float64)
    f = np.array([[0, 11, 5], [0, 5, 1], [0, 1, 7], [0, 7, 10], [0, 10, 11], [1, 5, 9],
                  [5, 11, 4], [11, 10, 2], [10, 7, 6], [7, 1, 8], [3, 9, 4], [3, 4, 2],
                  [3, 2, 6], [3, 6, 8], [3, 8, 9], [4, 9, 5], [2, 4, 11], [6, 2, 10],
                  [8, 6, 7], [9, 8, 1]], dtype=np.int64)
    v /= np.linalg.norm(v, axis=1, keepdims=True)
    for _ in range(int(level)):
        e = np.sort(np.concatenate([f[:, [0, 1]], f[:, [1, 2]], f[:, [2, 0]]]), axis=1)
        edges, inv = np.unique(e, axis=0, return_inverse=True)
        mid = len(v) + inv.reshape(3, -1).T  # the new vertex on edges 01, 12, 20 of each face
        m = v[edges[:, 0]] + v[edges[:, 1]]
        v = np.vstack([v, m / np.linalg.norm(m, axis=1, keepdims=True)])  # onto the sphere
        a, b, c = f.T
        ab, bc, ca = mid.T
        f = np.concatenate([np.stack(x, 1) for x in
                            ((a, ab, ca), (b, bc, ab), (c, ca, bc), (ab, bc, ca))])
    return radius * v, f

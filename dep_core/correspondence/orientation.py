"""Orientation of a point map, measured: is A's left still left on B? (docs/SPEC.md §5.4).

Intrinsic descriptors (DEP, HKS, WKS) cannot tell a shape from its mirror image, so a map between
two near-symmetric bodies may send A's left arm to B's right one. Such a flip reverses
orientation: a triangle of A carried through the map turns its normal inside out on B. This
module measures that:

* :func:`face_orientation`: per triangle of A, +1 when its image keeps the sign of
  ``(e1 × e2) · n`` against B's normals there, −1 when it turns over, 0 when it collapses;
* :func:`orientation_consistency`: the area-weighted share of A's triangles that keep it, in
  [0, 1] (about 1 for a good map, about 0 for its mirror image, in between for a mirrored limb).

:mod:`dep_core.correspondence.candidates` uses it to decide among candidate maps.
"""
from __future__ import annotations

import numpy as np

from ..core.mesh import Mesh


def vertex_normals(mesh: Mesh) -> np.ndarray:
    """Area-weighted vertex normals (N, 3), unit length (0 for a vertex in no face)."""
    V, F = mesh.vertices, mesh.faces
    cr = np.cross(V[F[:, 1]] - V[F[:, 0]], V[F[:, 2]] - V[F[:, 0]])
    n = np.zeros_like(V)
    for i in range(3):
        np.add.at(n, F[:, i], cr)
    norm = np.linalg.norm(n, axis=1)
    return n / np.where(norm > 0, norm, 1.0)[:, None]


def face_orientation(mesh_a: Mesh, mesh_b: Mesh, target_idx: np.ndarray,
                     normals_b: np.ndarray | None = None) -> np.ndarray:
    """Per triangle of A: +1 if its image on B keeps its orientation, −1 if it is turned over,
    0 if it collapses (two corners on one vertex of B).

    The image of triangle (i, j, k) is the triangle (T i, T j, T k) of B's vertices; its normal
    ``(e1 × e2)`` is compared with B's vertex normals at the three images.

    Examples
    --------
    >>> import numpy as np, dep_core
    >>> m = dep_core.mesh_from_arrays(*dep_core.icosphere(1))
    >>> float(face_orientation(m, m, np.arange(m.n_vertices)).min())
    1.0
    """
    t = np.asarray(target_idx)[mesh_a.faces]
    P = mesh_b.vertices[t]
    cr = np.cross(P[:, 1] - P[:, 0], P[:, 2] - P[:, 0])
    nb = vertex_normals(mesh_b) if normals_b is None else normals_b
    side = np.einsum("fd,fd->f", cr, nb[t].sum(axis=1))
    return np.where(np.linalg.norm(cr, axis=1) > 0, np.sign(side), 0.0)


def orientation_consistency(mesh_a: Mesh, mesh_b: Mesh, target_idx: np.ndarray) -> float:
    """Area-weighted share of A's triangles whose image on B keeps its orientation, in [0, 1].

    Collapsed triangles (:func:`face_orientation` 0) are left out of both counts; with none
    left the answer is 0.5 (nothing known).

    Examples
    --------
    >>> import numpy as np, dep_core
    >>> V, F = dep_core.icosphere(2)
    >>> m = dep_core.mesh_from_arrays(V, F)
    >>> mirror = dep_core.mesh_from_arrays(V * [-1, 1, 1], F[:, ::-1])   # outward normals
    >>> orientation_consistency(m, m, np.arange(m.n_vertices))
    1.0
    >>> orientation_consistency(m, mirror, np.arange(m.n_vertices))     # its mirror image
    0.0
    """
    s = face_orientation(mesh_a, mesh_b, target_idx)
    w = mesh_a.face_areas * (s != 0)
    total = w.sum()
    return float((w * (s > 0)).sum() / total) if total > 0 else 0.5

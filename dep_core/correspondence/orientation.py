"""Orientation of a point map, measured: is A's left still left on B? (docs/SPEC.md §5.4).

Intrinsic descriptors (DEP, HKS, WKS) cannot tell a shape from its mirror image, so a map between
two near-symmetric bodies may send A's left arm to B's right one. Such a flip reverses
orientation: a triangle of A carried through the map turns its normal inside out on B. This
module measures that, per triangle and per vertex, and undoes a flipped region through B's own
left-right symmetry (a self-map of B, :func:`dep_core.correspondence.fmaps.symmetry_map`):

* :func:`face_orientation`: per triangle of A, +1 when its image keeps the sign of
  ``(e1 × e2) · n`` against B's normals there, −1 when it turns over, 0 when it collapses;
* :func:`orientation_consistency`: the area-weighted share of A's triangles that keep it, in
  [0, 1] (about 1 for a good map, about 0 for its mirror image, in between for a mirrored limb);
* :func:`flipped_vertices`: the region of A whose image is turned over, the per-vertex signs
  smoothed on A's spectral basis (a mirrored limb is a large, smooth region; noise is not);
* :func:`unflip`: the map with that region sent through B's symmetry.

:func:`dep_core.correspondence.fmaps.fmap_match` uses them to decide among candidate maps.
"""
from __future__ import annotations

import numpy as np

from ..core.mesh import Mesh

#: The per-vertex orientation sign is smoothed on this many of A's eigenfunctions before the
#: flipped region is read from it (a limb, not a triangle).
SMOOTH_K = 20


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
    >>> face_orientation(m, m, np.arange(m.n_vertices)).min()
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


def vertex_orientation(mesh_a: Mesh, face_sign: np.ndarray) -> np.ndarray:
    """Per vertex of A, the area-weighted mean of its triangles' signs, in [−1, 1]."""
    F = mesh_a.faces
    w = mesh_a.face_areas
    num = np.zeros(mesh_a.n_vertices)
    den = np.zeros(mesh_a.n_vertices)
    for i in range(3):
        np.add.at(num, F[:, i], w * face_sign)
        np.add.at(den, F[:, i], w)
    return num / np.where(den > 0, den, 1.0)


def flipped_vertices(basis_a, mesh_b: Mesh, target_idx: np.ndarray,
                     k_smooth: int = SMOOTH_K) -> np.ndarray:
    """The vertices of A in a region whose image on B is turned over (bool, (N_A,)).

    The per-vertex signs (:func:`vertex_orientation`) are projected on A's first ``k_smooth``
    eigenfunctions (``basis_a``, a :class:`~dep_core.correspondence.fmaps.Basis`) and read
    back: a mirrored limb stays negative, isolated folds of a good map are averaged away.
    """
    mesh_a = basis_a.mesh
    s = vertex_orientation(mesh_a, face_orientation(mesh_a, mesh_b, target_idx))
    k = min(k_smooth, basis_a.k)
    smooth = basis_a.evecs[:, :k] @ basis_a.project(s, k)
    return smooth < 0


def unflip(target_idx: np.ndarray, region: np.ndarray, symmetry_b: np.ndarray) -> np.ndarray:
    """The map with the vertices of ``region`` sent on through B's symmetry ``symmetry_b``
    (a self-map of B that swaps its left and right).

    Examples
    --------
    >>> unflip(np.array([0, 1, 2]), np.array([False, True, True]), np.array([2, 1, 0]))
    array([0, 1, 0])
    """
    out = np.array(target_idx, copy=True)
    out[region] = np.asarray(symmetry_b)[out[region]]
    return out

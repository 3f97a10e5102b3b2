"""The surface a view draws, without Qt: a mesh as a VTK PolyData, a coarser display mesh for a
software OpenGL, and whether a surface is closed and faces outward (its back faces then never
show). :class:`app.mesh_view.MeshView` draws them."""
from __future__ import annotations

import numpy as np
import pyvista as pv
from vtkmodules.vtkFiltersCore import vtkQuadricClustering

#: The display mesh's size, in triangles (about; vertex clustering).
DISPLAY_FACES = 30_000


def _faces_for_vtk(faces: np.ndarray) -> np.ndarray:
    f = np.asarray(faces, dtype=np.int64)
    return np.hstack([np.full((f.shape[0], 1), 3, dtype=np.int64), f]).ravel()


def polydata(vertices: np.ndarray, faces: np.ndarray) -> pv.PolyData:
    """A PolyData with point normals computed once, without splitting.

    No splitting and no pyvista ``smooth_shading``: the rendered points stay the mesh's vertices
    in file order (smooth_shading may reorder or duplicate them).
    """
    poly = pv.PolyData(np.asarray(vertices, dtype=np.float64), _faces_for_vtk(faces))
    poly.compute_normals(cell_normals=False, point_normals=True, split_vertices=False,
                         consistent_normals=False, auto_orient_normals=False, inplace=True)
    return poly


def display_proxy(vertices: np.ndarray, faces: np.ndarray, n_faces: int = DISPLAY_FACES
                  ) -> tuple[np.ndarray, np.ndarray]:
    """A coarser copy of a surface for drawing only: (points (K, 3), triangles (T, 3)).

    Vertex clustering (``vtkQuadricClustering``: one vertex per occupied grid cell, placed by
    the cell's quadric error) on a cubic grid whose spacing gives about ``n_faces`` triangles
    for the surface's area: ~0.15 s for 327K triangles, where quadric decimation takes ~4 s.

    Examples
    --------
    >>> import dep_core
    >>> V, F = dep_core.icosphere(5)
    >>> P, T = display_proxy(V, F, 2000)
    >>> 1000 < len(T) < 4000 and bool(T.max() < len(P))
    True
    """
    V = np.asarray(vertices, dtype=np.float64)
    F = np.asarray(faces, dtype=np.int64)
    e1, e2 = V[F[:, 1]] - V[F[:, 0]], V[F[:, 2]] - V[F[:, 0]]
    area = 0.5 * float(np.linalg.norm(np.cross(e1, e2), axis=1).sum())
    lo, hi = V.min(0), V.max(0)
    full = pv.PolyData(V, _faces_for_vtk(F))
    # a surface crossing a cell of side h carries ~h^2 of area; one vertex per cell, two
    # triangles per vertex
    h = max(np.sqrt(area / max(n_faces / 2, 1)), 1e-12)
    for _ in range(3):
        q = vtkQuadricClustering()
        q.SetInputData(full)
        q.AutoAdjustNumberOfDivisionsOff()
        divs = [int(min(max(np.ceil((hi[a] - lo[a]) / h), 1), 2048)) for a in range(3)]
        q.SetNumberOfDivisions(*divs)
        q.Update()
        out = pv.wrap(q.GetOutput())
        n = out.n_cells
        if 0.6 * n_faces <= n <= 1.5 * n_faces or n == 0:
            break
        h *= np.sqrt(n / n_faces)
    tri = np.asarray(out.faces).reshape(-1, 4)[:, 1:] if n else np.zeros((0, 3), np.int64)
    return np.asarray(out.points, dtype=np.float64), tri.astype(np.int64)


def closed_outward(faces: np.ndarray, vertices: np.ndarray) -> bool:
    """Whether a triangle mesh is closed, consistently oriented and faces outward.

    Then no back face is ever visible, and culling them halves a software GL's work.

    Examples
    --------
    >>> import dep_core
    >>> V, F = dep_core.icosphere(1)
    >>> closed_outward(F, V), closed_outward(F[:, ::-1], V)
    (True, False)
    """
    F = np.asarray(faces, dtype=np.int64)
    if len(F) == 0:
        return False
    n = int(F.max()) + 1
    half = np.concatenate([F[:, [0, 1]], F[:, [1, 2]], F[:, [2, 0]]])
    key = half[:, 0] * n + half[:, 1]
    rev = half[:, 1] * n + half[:, 0]
    key_sorted = np.sort(key)
    if np.any(key_sorted[1:] == key_sorted[:-1]):  # a directed edge twice: not oriented
        return False
    pos = np.searchsorted(key_sorted, rev)
    pos[pos >= len(key_sorted)] = 0
    if not np.all(key_sorted[pos] == rev):  # an edge without its twin: a boundary
        return False
    V = np.asarray(vertices, dtype=np.float64)
    c = V.mean(0)
    a, b, d = V[F[:, 0]] - c, V[F[:, 1]] - c, V[F[:, 2]] - c
    return float(np.einsum("ij,ij->i", a, np.cross(b, d)).sum()) > 0.0  # signed volume


__all__ = ["DISPLAY_FACES", "closed_outward", "display_proxy", "polydata"]

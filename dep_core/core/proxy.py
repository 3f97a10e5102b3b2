"""The large-mesh path: DEP on a well-spread proxy of about K vertices, carried to every vertex.

An exact DEP needs all N x N geodesic distances, which stops fitting in memory somewhere past
50K vertices (docs/SPEC.md §5: 4 GiB by default). Above the budget the descriptor is computed on a
*proxy*, a coarser triangle mesh of the same surface, and interpolated back:

1. :func:`build_proxy` decimates each connected component on its own (libigl's
   ``igl.decimate``: shortest edge first, midpoint placement, which evens out the edge lengths
   and so spreads the vertices well), with a vertex quota proportional to the component's area.
   Components already under their quota are kept whole; isolated vertices are kept as they
   are. A component libigl cannot decimate (non-manifold) falls back to vertex clustering.
   Degenerate (zero-area or repeated-index) triangles are dropped, so the proxy is a valid mesh
   for Dijkstra and the barycentric areas.
2. :func:`transfer_weights` finds, for every original vertex, the closest point on the proxy
   triangles of its own component (``igl.point_mesh_squared_distance``) and its barycentric
   coordinates there; where those are not finite (a degenerate triangle) or the component has
   no proxy triangle, the nearest proxy vertex of the component is used instead.
3. :func:`carry` applies those weights to any per-vertex array of the proxy.

DEP is invariant to a global scale of the areas (r = c / ρ(A)) and uses distances divided by the
diameter, so the proxy's values are directly comparable with the exact ones; the finest scales
lose most (a ball of radius δ·diam must contain several proxy vertices to be resolved): see
``docs/hostile_input.md`` for measured errors.
"""
from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np

from .errors import MemoryBudgetError, ParameterError
from .mesh import Mesh, mesh_from_arrays
from .progress import CancelCheck, ProgressCallback, Reporter

#: Proxy size used when the exact path does not fit and no ``--proxy K`` was given.
DEFAULT_PROXY_SIZE = 8000
#: Smallest proxy worth computing on (below it, the budget is the problem, not the mesh).
MIN_PROXY_SIZE = 100
#: A component is never decimated below this many vertices.
_MIN_COMPONENT = 12


@dataclass
class Proxy:
    """A proxy mesh and how to carry its per-vertex values to the original vertices.

    Attributes
    ----------
    mesh : Mesh
        The proxy (``mesh.n_vertices`` is the proxy size).
    target : int
        The K asked for.
    corners : (N, 3) int64
        For each original vertex, three proxy vertex indices...
    weights : (N, 3) float64
        ...and their non-negative weights summing to 1.
    closest : (N, 3) float64
        The point on the proxy where each original vertex was interpolated.
    seconds : float
        Time taken to build it.
    """

    mesh: Mesh
    target: int
    corners: np.ndarray
    weights: np.ndarray
    closest: np.ndarray
    seconds: float = 0.0

    @property
    def size(self) -> int:
        return self.mesh.n_vertices

    def carry(self, values: np.ndarray) -> np.ndarray:
        """Per-vertex ``values`` of the proxy (P,) or (P, D) -> the original vertices."""
        return carry(self, values)


def choose_proxy(n_vertices: int, *, distance_based: bool = True, float64: bool = False,
                 exact: bool = False, proxy: int | None = None,
                 budget: int | None = None) -> int | None:
    """The proxy size to use, or ``None`` for the exact path (docs/SPEC.md §5).

    ``proxy`` (``--proxy K``) forces a proxy of K vertices (``None`` if K >= N: the proxy would be
    the mesh itself); ``exact`` (``--exact``) forces the exact path and raises
    :class:`MemoryBudgetError` when it does not fit. Otherwise a distance-based descriptor whose
    exact path fits the budget is exact; one that does not gets ``DEFAULT_PROXY_SIZE`` vertices, or
    fewer if even that would not fit (never under ``MIN_PROXY_SIZE``). HKS/WKS (sparse work)
    are always exact unless a proxy is asked for.

    Examples
    --------
    >>> choose_proxy(5000) is None
    True
    >>> choose_proxy(200_000)
    8000
    >>> choose_proxy(5000, proxy=1000)
    1000
    """
    from .geodesics import check_budget, estimate_bytes, format_size, memory_budget

    if exact and proxy:
        raise ParameterError("the exact path and a proxy exclude each other")
    n = int(n_vertices)
    if proxy:
        return int(proxy) if int(proxy) < n else None
    if exact or not distance_based:
        if exact and distance_based:
            check_budget(n, float64, budget)
        return None
    budget = memory_budget() if budget is None else budget
    if estimate_bytes(n, float64) <= budget:
        return None
    k = min(DEFAULT_PROXY_SIZE, n - 1)
    while k > MIN_PROXY_SIZE and estimate_bytes(k, float64) > budget:
        k = int(k * 0.9)
    if estimate_bytes(k, float64) > budget:
        raise MemoryBudgetError(
            f"{n} vertices: not even a proxy of {MIN_PROXY_SIZE} vertices fits the memory "
            f"budget of {format_size(budget)} (set DEP_MEMORY_BUDGET, e.g. 8G)")
    return k


def build_proxy(mesh: Mesh, k: int = DEFAULT_PROXY_SIZE, *,
                progress: ProgressCallback | None = None,
                cancel: CancelCheck | None = None) -> Proxy:
    """A well-spread proxy of about ``k`` vertices of ``mesh`` with its interpolation weights.

    Parameters
    ----------
    mesh : Mesh
    k : int
        Target vertex count (>= 4). With ``k >= mesh.n_vertices`` the proxy is the mesh itself.
    progress, cancel : callables, optional
        As everywhere in ``dep_core`` (:class:`dep_core.Cancelled` on cancel).

    Returns
    -------
    Proxy

    Examples
    --------
    >>> import numpy as np, dep_core
    >>> from dep_core.core.proxy import build_proxy
    >>> V, F = dep_core.icosphere(4)
    >>> px = build_proxy(dep_core.mesh_from_arrays(V, F), 500)
    >>> px.size, px.weights.shape, bool(np.allclose(px.weights.sum(1), 1))
    (500, (2562, 3), True)
    """
    k = int(k)
    if k < 4:
        raise ParameterError(f"{mesh.name}: a proxy needs at least 4 vertices, got {k}")
    t0 = time.perf_counter()
    rep = Reporter(progress, cancel)
    n = mesh.n_vertices
    if k >= n:
        idx = np.arange(n, dtype=np.int64)
        corners = np.stack([idx, idx, idx], axis=1)
        weights = np.zeros((n, 3))
        weights[:, 0] = 1.0
        rep(1.0, "proxy: the mesh itself")
        return Proxy(mesh, k, corners, weights, mesh.vertices.copy())
    rep(0.0, f"proxy: decimating to about {k} vertices")
    V, F, labels = _decimate(mesh, k, rep.sub(0.0, 0.7))
    pmesh = mesh_from_arrays(V, F, name=f"{mesh.name} (proxy of {len(V)})")
    rep(0.7, "proxy: interpolation weights")
    corners, weights, closest = transfer_weights(mesh, pmesh, labels, rep.sub(0.7, 1.0))
    rep(1.0, "proxy ready")
    return Proxy(pmesh, k, corners, weights, closest, time.perf_counter() - t0)


def carry(px: Proxy, values: np.ndarray) -> np.ndarray:
    """Interpolate per-vertex ``values`` of the proxy to the original vertices.

    Examples
    --------
    >>> import numpy as np
    >>> px = Proxy(None, 2, np.array([[0, 1, 1]]), np.array([[0.25, 0.75, 0.0]]), None)
    >>> carry(px, np.array([4.0, 8.0])).tolist()
    [7.0]
    """
    vals = np.asarray(values, dtype=np.float64)
    if vals.ndim == 1:
        return np.einsum("nk,nk->n", vals[px.corners], px.weights)
    return np.einsum("nkd,nk->nd", vals[px.corners], px.weights)


# ----------------------------------------------------------------------------- decimation

def _component_faces(mesh: Mesh) -> tuple[np.ndarray, int]:
    labels = np.asarray(mesh.component_labels, dtype=np.int64)
    return labels, int(labels.max()) + 1 if len(labels) else 0


def _decimate(mesh: Mesh, k: int, rep: Reporter) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(V, F, vertex component labels) of the proxy, component by component."""
    labels, n_comp = _component_faces(mesh)
    V, F = mesh.vertices, mesh.faces
    face_comp = labels[F[:, 0]] if len(F) else np.zeros(0, np.int64)
    tri_area = _triangle_areas(V, F)
    comp_area = np.bincount(face_comp, weights=tri_area, minlength=n_comp)
    comp_nv = np.bincount(labels, minlength=n_comp)
    isolated = comp_area <= 0
    # isolated vertices and faceless components cost one proxy vertex each, off the budget
    budget = max(k - int(comp_nv[isolated].sum()), 4)
    total = comp_area.sum() or 1.0
    out_v, out_f, out_l = [], [], []
    offset = 0
    order = np.argsort(labels, kind="stable")
    starts = np.searchsorted(labels[order], np.arange(n_comp + 1))
    f_order = np.argsort(face_comp, kind="stable")
    f_starts = np.searchsorted(face_comp[f_order], np.arange(n_comp + 1))
    for c in range(n_comp):
        rep(c / max(n_comp, 1), "proxy: decimating")
        verts = order[starts[c]:starts[c + 1]]
        faces = F[f_order[f_starts[c]:f_starts[c + 1]]]
        if isolated[c]:
            Vc, Fc = V[verts], np.zeros((0, 3), np.int64)
        else:
            quota = max(_MIN_COMPONENT, round(budget * comp_area[c] / total))
            Vc, Fc = _decimate_component(V, faces, verts, quota)
        out_v.append(Vc)
        out_f.append(Fc + offset)
        out_l.append(np.full(len(Vc), c, np.int64))
        offset += len(Vc)
    return np.vstack(out_v), np.vstack(out_f).astype(np.int64), np.concatenate(out_l)


def _decimate_component(V: np.ndarray, faces: np.ndarray, verts: np.ndarray, quota: int
                        ) -> tuple[np.ndarray, np.ndarray]:
    """One component (its ``verts``, global ``faces``) decimated to about ``quota`` vertices."""
    local = np.full(len(V), -1, np.int64)
    local[verts] = np.arange(len(verts))
    Vc, Fc = V[verts], local[faces]
    if len(verts) <= quota:
        return Vc, Fc
    import igl

    F32 = np.ascontiguousarray(Fc, dtype=np.int32)
    ok = bool(igl.is_edge_manifold(F32)) if len(Fc) else False
    if ok:
        # faces for `quota` vertices at the component's Euler characteristic: exact for a closed
        # component (F = 2 (V - chi)), close for one with boundary
        e = np.sort(np.concatenate([Fc[:, [0, 1]], Fc[:, [1, 2]], Fc[:, [2, 0]]]), axis=1)
        chi = len(verts) - len(np.unique(e[:, 0] * len(verts) + e[:, 1])) + len(Fc)
        m = max(4, round((quota - chi) * len(Fc) / max(len(verts) - chi, 1)))
        try:
            U, G, _J, _I = igl.decimate(Vc, F32, m)
            U, G = np.asarray(U, np.float64), np.asarray(G, np.int64)
            G = _clean_faces(U, G)
            if len(G) and len(U) >= 4:
                return _drop_unreferenced(U, G)
        except Exception:  # noqa: BLE001, S110 — libigl refused: cluster instead (below)
            pass
    return _cluster(Vc, Fc, quota)


def _cluster(V: np.ndarray, F: np.ndarray, quota: int) -> tuple[np.ndarray, np.ndarray]:
    """Vertex clustering on a grid sized for about ``quota`` occupied cells (any input)."""
    lo, hi = V.min(0), V.max(0)
    extent = float(np.max(hi - lo)) or 1.0
    area = float(_triangle_areas(V, F).sum()) or extent ** 2
    h = np.sqrt(area / quota)  # a surface of area A crosses about A / h^2 cells of side h
    for _ in range(8):
        cell = np.floor((V - lo) / h).astype(np.int64)
        _, rep_of = np.unique(cell, axis=0, return_inverse=True)
        rep_of = rep_of.reshape(-1)
        n_rep = int(rep_of.max()) + 1
        if n_rep <= 1.3 * quota or n_rep <= 4:
            break
        h *= np.sqrt(n_rep / quota)
    U = np.zeros((n_rep, 3))
    np.add.at(U, rep_of, V)
    U /= np.bincount(rep_of, minlength=n_rep)[:, None]
    G = _clean_faces(U, rep_of[F])
    if len(G):
        G = np.unique(np.sort(G, axis=1), axis=0)
    return _drop_unreferenced(U, G) if len(G) else (V, F)


def _triangle_areas(V: np.ndarray, F: np.ndarray) -> np.ndarray:
    if len(F) == 0:
        return np.zeros(0)
    return 0.5 * np.linalg.norm(np.cross(V[F[:, 1]] - V[F[:, 0]], V[F[:, 2]] - V[F[:, 0]]),
                                axis=1)


def _clean_faces(V: np.ndarray, F: np.ndarray) -> np.ndarray:
    """Drop triangles with a repeated index or (numerically) zero area."""
    if len(F) == 0:
        return F.reshape(0, 3)
    F = F[(F[:, 0] != F[:, 1]) & (F[:, 1] != F[:, 2]) & (F[:, 0] != F[:, 2])]
    a = _triangle_areas(V, F)
    scale = float(np.median(a)) if len(a) else 0.0
    return F[a > 1e-12 * scale]


def _drop_unreferenced(V: np.ndarray, F: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    used = np.zeros(len(V), bool)
    used[F.reshape(-1)] = True
    new = np.cumsum(used) - 1
    return V[used], new[F]


# ----------------------------------------------------------------------------- interpolation

def transfer_weights(mesh: Mesh, proxy: Mesh, proxy_labels: np.ndarray | None = None,
                     rep: Reporter | None = None
                     ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(corners, weights, closest points) carrying ``proxy`` values to ``mesh``'s vertices.

    Each vertex of ``mesh`` is projected onto the closest triangle of the proxy part of its own
    connected component (``proxy_labels`` gives that part; ``None``: one part); its value is the
    barycentric interpolation there. Nearest proxy vertex where that is undefined.

    Examples
    --------
    >>> import numpy as np, dep_core
    >>> V, F = dep_core.icosphere(2)
    >>> m = dep_core.mesh_from_arrays(V, F)
    >>> c, w, p = transfer_weights(m, m)
    >>> bool(np.allclose(p, V)), bool(np.allclose(w.max(1), 1))
    (True, True)
    """
    import igl
    from scipy.spatial import cKDTree

    rep = rep or Reporter()
    labels = np.asarray(mesh.component_labels, np.int64)
    plabels = np.zeros(proxy.n_vertices, np.int64) if proxy_labels is None else proxy_labels
    if proxy_labels is None:
        labels = np.zeros(mesh.n_vertices, np.int64)
    n = mesh.n_vertices
    corners = np.zeros((n, 3), np.int64)
    weights = np.zeros((n, 3))
    closest = mesh.vertices.copy()
    PV, PF = proxy.vertices, proxy.faces
    pface_lab = plabels[PF[:, 0]] if len(PF) else np.zeros(0, np.int64)
    comps = np.unique(labels)
    for t, c in enumerate(comps):
        if t % 16 == 0:
            rep(t / len(comps), "proxy: interpolation weights")
        q = np.flatnonzero(labels == c)
        pv = np.flatnonzero(plabels == c)
        if len(pv) == 0:  # cannot happen for proxies from build_proxy; be safe anyway
            pv = np.arange(proxy.n_vertices)
        pf = PF[pface_lab == c]
        P = mesh.vertices[q]
        good = np.zeros(len(q), bool)
        if len(pf):
            _d, fid, C = igl.point_mesh_squared_distance(P, PV, pf)
            tri = pf[np.asarray(fid, np.int64)]
            C = np.asarray(C)
            L = igl.barycentric_coordinates(C, PV[tri[:, 0]], PV[tri[:, 1]], PV[tri[:, 2]])
            L = np.asarray(L)
            L = np.clip(L, 0.0, None)  # the closest point is on the triangle: only roundoff < 0
            s = L.sum(1, keepdims=True)
            good = np.isfinite(L).all(1) & (s[:, 0] > 0.5)
            corners[q[good]] = tri[good]
            weights[q[good]] = L[good] / s[good]
            closest[q[good]] = C[good]
        bad = ~good
        if bad.any():
            _dd, j = cKDTree(PV[pv]).query(P[bad])
            nv = pv[np.asarray(j, np.int64)]
            corners[q[bad]] = nv[:, None]
            weights[q[bad]] = (1.0, 0.0, 0.0)
            closest[q[bad]] = PV[nv]
    rep(1.0, "proxy: interpolation weights")
    return corners, weights, closest

"""All-pairs geodesic distances on a mesh.

``dijkstra`` (the paper's choice, the default): shortest paths on the undirected edge graph
weighted by edge lengths. ``heat``: the heat method of Crane et al. 2013 (potpourri3d),
symmetrised. ``exact``: the exact polyhedral geodesics of Surazhsky et al. 2005 (libigl).

Every method returns the raw (not normalised) distances as a dense ``(N, N)`` array, float32 by
default, ``inf`` between vertices of different connected components. Work proceeds in chunks of
sources, so progress is reported and a cancel request is honoured within a fraction of a second.
"""
from __future__ import annotations

import os

import numpy as np

from .errors import MemoryBudgetError, ParameterError
from .mesh import Mesh
from .progress import CancelCheck, ProgressCallback, Reporter

METHODS = ("dijkstra", "heat", "exact")
DEFAULT_BUDGET = 4 * 1024**3


def parse_size(text: str) -> int:
    """'8G', '512M', '1.5g', '1000000' -> bytes."""
    t = str(text).strip().upper().removesuffix("B").removesuffix("I")
    mult = {"K": 1024, "M": 1024**2, "G": 1024**3, "T": 1024**4}
    try:
        if t and t[-1] in mult:
            return int(float(t[:-1]) * mult[t[-1]])
        return int(float(t))
    except ValueError:
        raise ParameterError(f"cannot read a memory size from {text!r} (use e.g. 8G or 512M)"
                             ) from None


def memory_budget() -> int:
    """Bytes allowed for N x N work: ``DEP_MEMORY_BUDGET`` or 4 GiB."""
    env = os.environ.get("DEP_MEMORY_BUDGET")
    return parse_size(env) if env else DEFAULT_BUDGET


def estimate_bytes(n_vertices: int, float64: bool = False) -> int:
    """Peak bytes of the exact path: the distance matrix plus the solver's sparse part."""
    item = 8 if float64 else 4
    return int(n_vertices) ** 2 * item * 3 // 2


def check_budget(n_vertices: int, float64: bool = False, budget: int | None = None) -> None:
    """Raise :class:`MemoryBudgetError` if the exact N x N path does not fit the budget."""
    budget = memory_budget() if budget is None else budget
    need = estimate_bytes(n_vertices, float64)
    if need > budget:
        raise MemoryBudgetError(
            f"{n_vertices} vertices need about {format_size(need)} for the all-pairs "
            f"distances, over the memory budget of {format_size(budget)} "
            "(set DEP_MEMORY_BUDGET, e.g. 8G, to allow more)")


def format_size(n: int) -> str:
    """'3.2 GiB', '512 MiB', '900 KiB'."""
    for unit, size in (("GiB", 1024**3), ("MiB", 1024**2)):
        if n >= size:
            return f"{n / size:.1f} {unit}"
    return f"{n / 1024:.0f} KiB"


def geodesic_distances(mesh: Mesh, method: str = "dijkstra", *, float64: bool = False,
                       jobs: int | None = None, progress: ProgressCallback | None = None,
                       cancel: CancelCheck | None = None,
                       budget: int | None = None, return_diameter: bool = False):
    """All-pairs geodesic distances.

    Parameters
    ----------
    mesh : Mesh
    method : {'dijkstra', 'heat', 'exact'}
    float64 : bool
        Return float64 instead of float32.
    jobs : int, optional
        Threads (default: all cores).
    progress, cancel : callables, optional
        ``progress(fraction, stage)``; ``cancel() -> bool`` stops with :class:`Cancelled`.
    budget : int, optional
        Memory budget in bytes (default :func:`memory_budget`).
    return_diameter : bool
        Also return the largest finite distance (free for Dijkstra: found on the way).

    Returns
    -------
    (N, N) ndarray, symmetric, zero diagonal, ``inf`` across components; with
    ``return_diameter`` a tuple ``(distances, diameter)``.

    Examples
    --------
    >>> import numpy as np, dep_core
    >>> m = dep_core.mesh_from_arrays([[0, 0, 0], [1, 0, 0], [0, 1, 0]], [[0, 1, 2]])
    >>> round(float(geodesic_distances(m)[1, 2]), 4)
    1.4142
    """
    if method not in METHODS:
        raise ParameterError(f"unknown geodesic method {method!r}; choose one of {METHODS}")
    check_budget(mesh.n_vertices, float64, budget)
    rep = Reporter(progress, cancel)
    dtype = np.float64 if float64 else np.float32
    if method == "dijkstra":
        from ._dijkstra import all_pairs_dijkstra

        g, diam = all_pairs_dijkstra(mesh.edge_graph, dtype=dtype, jobs=jobs, report=rep)
    else:
        g = _heat(mesh, dtype, rep) if method == "heat" else _exact(mesh, dtype, rep)
        diam = None
    if not return_diameter:
        return g
    if diam is None:
        from .dep import finite_diameter

        diam = finite_diameter(g)
    return g, float(diam)


def geodesic_rows(mesh: Mesh, sources, *, jobs: int | None = None) -> np.ndarray:
    """Dijkstra distances from ``sources`` to every vertex, ``(len(sources), N)`` float32.

    Exactly the rows of ``geodesic_distances(mesh)`` (the same search, the same rounding),
    without the N x N matrix; different components are ``inf`` apart.

    Examples
    --------
    >>> import dep_core
    >>> m = dep_core.mesh_from_arrays(*dep_core.icosphere(1))
    >>> full = dep_core.geodesic_distances(m)
    >>> bool((geodesic_rows(m, [3, 0]) == full[[3, 0]]).all())
    True
    """
    from ._dijkstra import all_pairs_dijkstra

    src = np.asarray(sources, dtype=np.int64).ravel()
    if src.size and (src.min() < 0 or src.max() >= mesh.n_vertices):
        raise ParameterError(f"{mesh.name}: source vertices must lie in [0, {mesh.n_vertices})")
    rows, _ = all_pairs_dijkstra(mesh.edge_graph, dtype=np.float32, jobs=jobs, sources=src)
    return rows


def exact_distances(mesh: Mesh, method: str = "dijkstra", jobs: int | None = None):
    """``(rows, cols) -> float64 array``: those entries of ``geodesic_distances(mesh, method)``
    before their rounding to float32 (for :func:`dep_core.core.dep.dep_descriptor`'s
    ``exact_distances``), or None where they cannot be recomputed on their own (heat, exact).

    Examples
    --------
    >>> import numpy as np, dep_core
    >>> m = dep_core.mesh_from_arrays([[0, 0, 0], [1, 0, 0], [0, 1, 0]], [[0, 1, 2]])
    >>> d = exact_distances(m)(np.array([1, 2]), np.array([2, 0]))
    >>> bool((d.astype(np.float32) == geodesic_distances(m)[[1, 2], [2, 0]]).all())
    True
    """
    if method != "dijkstra":
        return None
    from ._dijkstra import dijkstra_pairs

    graph = mesh.edge_graph
    return lambda rows, cols: dijkstra_pairs(graph, rows, cols, jobs)


def _symmetrise_inplace(g: np.ndarray) -> None:
    n = g.shape[0]
    step = 512
    for s in range(0, n, step):
        blk = g[s:s + step, :]
        # average each block with its transpose counterpart
        other = g[:, s:s + step].T.copy()
        blk += other
        blk *= 0.5
        g[:, s:s + step] = blk.T
    np.fill_diagonal(g, 0.0)


def _mask_components(mesh: Mesh, g: np.ndarray) -> None:
    labels = mesh.component_labels
    if labels.max() == 0:
        return
    for i0 in range(0, g.shape[0], 512):
        rows = labels[i0:i0 + 512]
        g[i0:i0 + 512][rows[:, None] != labels[None, :]] = np.inf


def _heat(mesh: Mesh, dtype, rep: Reporter) -> np.ndarray:
    import potpourri3d as pp3d

    n = mesh.n_vertices
    solver = pp3d.MeshHeatMethodDistanceSolver(mesh.vertices, mesh.faces)
    g = np.empty((n, n), dtype=dtype)
    for i in range(n):
        if i % 64 == 0:
            rep(i / n, "heat geodesics")
        g[i] = solver.compute_distance(i)
    rep(1.0, "heat geodesics")
    np.maximum(g, 0.0, out=g)
    _symmetrise_inplace(g)
    _mask_components(mesh, g)
    return g


def _exact(mesh: Mesh, dtype, rep: Reporter) -> np.ndarray:
    import igl

    n = mesh.n_vertices
    g = np.empty((n, n), dtype=dtype)
    v, f = mesh.vertices, mesh.faces
    empty = np.array([], dtype=np.int64)
    for i in range(n):
        rep(i / n, "exact geodesics")
        g[i] = igl.exact_geodesic(v, f, np.array([i], dtype=np.int64), empty,
                                  np.arange(n, dtype=np.int64), empty)
    rep(1.0, "exact geodesics")
    _symmetrise_inplace(g)
    _mask_components(mesh, g)
    return g

"""The exact mesh diameter (the largest finite Dijkstra distance) without all pairs.

Bounding eccentricities (Takes & Kosters 2011, "Determining the diameter of small world
networks"): a single-source run from v gives its eccentricity e(v) and, for every w of its
component, bounds max(d(v, w), e(v) − d(v, w)) ≤ e(w) ≤ e(v) + d(v, w). The diameter is the
largest eccentricity, so a vertex whose upper bound is at most the largest eccentricity found
so far can never raise it and drops out; once none is left, that eccentricity is the diameter
— the same float64 value as the all-pairs maximum, since each eccentricity is the maximum of a
row the all-pairs run would compute the same way. Runs go two at a time (one per core): the
candidate with the largest upper bound and the one with the smallest lower bound, the paper's
alternation. Each component starts with the upper bound "the total length of its edges", so
small components are ruled out without a run.

Surfaces with many near-equal eccentricities (a round sphere) need many runs; human shapes
and scans need about ten to a few tens (tests/test_diameter.py).
"""
from __future__ import annotations

import numpy as np
import scipy.sparse as sp
from scipy.sparse.csgraph import connected_components

from .errors import ParameterError
from .progress import CancelCheck, ProgressCallback, Reporter

#: relative widening of the upper bounds: float64 sums along different paths round
#: differently, so e(v) + d(v, w) is widened by far more than any path's rounding
_SLACK = 1e-9


def graph_arrays(graph: sp.csr_matrix) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(indptr int64, indices int64, weights float64) of a CSR graph, for the kernels."""
    g = sp.csr_matrix(graph)
    return g.indptr.astype(np.int64), g.indices.astype(np.int64), g.data.astype(np.float64)


def exact_diameter(graph: sp.csr_matrix, *, jobs: int | None = None,
                   progress: ProgressCallback | None = None,
                   cancel: CancelCheck | None = None,
                   return_sweeps: bool = False, max_sweeps: int | None = None):
    """The largest finite shortest-path length of a symmetric non-negative CSR graph.

    Equal (in float64) to the maximum of :func:`dep_core.core._dijkstra.all_pairs_dijkstra`'s
    rows, found with a few single-source runs.

    Parameters
    ----------
    graph : (N, N) sparse matrix
        Symmetric edge lengths (a mesh's ``edge_graph``).
    jobs : int, optional
        Runs at a time (default: all cores).
    progress, cancel : callables, optional
        As everywhere in ``dep_core``.
    return_sweeps : bool
        Also return the number of single-source runs made.
    max_sweeps : int, optional
        Give up after this many runs (a surface close to a round sphere may need thousands)
        and return None.

    Examples
    --------
    >>> import dep_core
    >>> from dep_core.core.geodesics import geodesic_distances
    >>> m = dep_core.mesh_from_arrays(*dep_core.icosphere(1))
    >>> d = exact_diameter(m.edge_graph)
    >>> d == float(geodesic_distances(m, float64=True).max())
    True
    """
    import numba

    from ._balls import full_rows
    from ._dijkstra import default_jobs

    rep = Reporter(progress, cancel)
    indptr, indices, weights = graph_arrays(graph)
    n = len(indptr) - 1
    jobs = default_jobs() if jobs is None else max(1, int(jobs))
    upper = _component_lengths(graph)
    lower = np.zeros(n)
    best = 0.0
    cand = upper > 0.0
    sweeps = 0
    old = numba.get_num_threads()
    numba.set_num_threads(min(jobs, numba.config.NUMBA_NUM_THREADS))
    try:
        while cand.any():
            if max_sweeps is not None and sweeps >= max_sweeps:
                return (None, sweeps) if return_sweeps else None
            rep(1.0 - cand.mean(), "diameter")
            src = _pick(cand, upper, lower, max(2, jobs))
            rows = np.empty((len(src), n))
            full_rows(indptr, indices, weights, src, rows)
            sweeps += len(src)
            for v, d in zip(src, rows):
                reach = np.isfinite(d)
                dr = d[reach]
                e = float(dr.max())
                best = max(best, e)
                lower[reach] = np.maximum(lower[reach], np.maximum(dr, e - dr))
                upper[reach] = np.minimum(upper[reach], (e + dr) * (1.0 + _SLACK))
                cand[v] = False
            cand &= upper > best
    finally:
        numba.set_num_threads(old)
    rep(1.0, "diameter")
    if not best > 0.0:
        raise ParameterError("the mesh has no edge of positive length (diameter 0)")
    return (best, sweeps) if return_sweeps else best


def _component_lengths(graph: sp.csr_matrix) -> np.ndarray:
    """Per vertex, the total edge length of its component (widened): no path is longer."""
    g = sp.csr_matrix(graph)
    _, labels = connected_components(g, directed=False)
    rows = np.repeat(np.arange(g.shape[0]), np.diff(g.indptr))
    total = np.bincount(labels[rows], weights=g.data, minlength=labels.max() + 1) / 2.0
    return total[labels] * (1.0 + _SLACK)


def _pick(cand: np.ndarray, upper: np.ndarray, lower: np.ndarray, k: int) -> np.ndarray:
    """Up to ``k`` distinct candidates, alternately the largest upper and smallest lower bound
    (the latter among vertices a run has reached, so that components nobody needs are not
    opened for it)."""
    hi = np.where(cand, upper, -np.inf)
    lo = np.where(cand & (lower > 0.0), lower, np.inf)
    out = []
    for t in range(min(k, int(cand.sum()))):
        v = int(np.argmin(lo))
        if t % 2 == 0 or lo[v] == np.inf:
            v = int(np.argmax(hi))
        out.append(v)
        hi[v], lo[v] = -np.inf, np.inf
    return np.asarray(out, dtype=np.int64)

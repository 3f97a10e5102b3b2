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

from collections.abc import Sequence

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
                   return_sweeps: bool = False, max_sweeps: int | None = None,
                   give_up: Sequence[tuple[int, float]] = ()):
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
    give_up : sequence of (int, float)
        Checkpoints ``(k, f)``: also give up (None) when after k runs more than the fraction
        f of the vertices are still candidates (bounds that hardly prune: a near-round
        surface).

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
    b = _Bounds(graph)
    old = numba.get_num_threads()
    numba.set_num_threads(min(jobs, numba.config.NUMBA_NUM_THREADS))
    try:
        while b.cand.any():
            if ((max_sweeps is not None and b.sweeps >= max_sweeps)
                    or any(b.sweeps >= k and b.cand.mean() > f for k, f in give_up)):
                return (None, b.sweeps) if return_sweeps else None
            rep(1.0 - b.cand.mean(), "diameter")
            src = b.picks(max(2, jobs))
            rows = np.empty((len(src), n))
            full_rows(indptr, indices, weights, src, rows)
            for v, d in zip(src, rows):
                b.add(int(v), d)
            b.prune()
    finally:
        numba.set_num_threads(old)
    rep(1.0, "diameter")
    if not b.best > 0.0:
        raise ParameterError("the mesh has no edge of positive length (diameter 0)")
    return (b.best, b.sweeps) if return_sweeps else b.best


class _Bounds:
    """The bounds of every vertex's eccentricity e(w) (its row maximum) and the candidates.

    Two upper bounds, each widened by _SLACK per use of a triangle inequality (float64 sums
    along different paths round differently; the widening is far larger, so a pruned vertex's
    row maximum is strictly below the best):

    * Takes–Kosters: e(w) <= e(v) + d(v, w) for every swept v;
    * iFUB's centre (Crescenzi et al. 2013), once a centre u is swept: the farthest vertex from
      w is swept (at most S(w), the largest distance from a swept vertex to w), pruned (its own
      bound is below the best) or a candidate x, with d(w, x) <= d(u, w) + R, R the largest
      d(u, x) over the candidates; runs alternate with the candidate farthest from u, which
      shrinks R. This is what rules out round, closed surfaces, where every e(w) is similar.
    """

    def __init__(self, graph):
        self.upper = _component_lengths(graph)
        n = len(self.upper)
        self.lower = np.zeros(n)
        self.far = np.zeros(n)  # S(w)
        self.cand = self.upper > 0.0
        self.best, self.best_reach = 0.0, None
        self.sweeps = 0
        self.centre, self.du = None, None

    def add(self, v: int, d: np.ndarray) -> None:
        reach = np.isfinite(d)
        dr = d[reach]
        e = float(dr.max())
        if e > self.best:
            self.best, self.best_reach = e, reach
        self.lower[reach] = np.maximum(self.lower[reach], np.maximum(dr, e - dr))
        self.upper[reach] = np.minimum(self.upper[reach], (e + dr) * (1.0 + _SLACK))
        self.far[reach] = np.maximum(self.far[reach], dr)
        self.cand[v] = False
        self.sweeps += 1
        if v == self.centre:
            self.du = d

    def prune(self) -> None:
        bound = self.upper
        if self.du is not None:
            inside = self.cand & np.isfinite(self.du)
            if inside.any():
                reach = float(self.du[inside].max())
                w = (1.0 + _SLACK)
                centre = np.maximum(self.far * w, (reach + self.du) * w * w)
                bound = np.minimum(bound, centre)
        self.cand &= bound > self.best

    def picks(self, k: int) -> np.ndarray:
        """Up to ``k`` distinct candidates: the centre when due, then alternately the largest
        upper bound and (with a centre) the farthest from it, (without) the smallest lower
        bound among vertices a run has reached (so that components nobody needs are not
        opened for it)."""
        out: list[int] = []
        if self.centre is None and self.sweeps >= 4 and self.best_reach is not None:
            s = np.where(self.best_reach, self.far, np.inf)
            self.centre = int(np.argmin(s))
            out.append(self.centre)  # swept even if pruned: its row is what is needed
        hi = np.where(self.cand, self.upper, -np.inf)
        if self.du is not None:
            lo = np.where(self.cand & np.isfinite(self.du), -self.du, np.inf)
        else:
            lo = np.where(self.cand & (self.lower > 0.0), self.lower, np.inf)
        for v in out:
            hi[v], lo[v] = -np.inf, np.inf
        t = 0
        while len(out) < k and np.isfinite(hi).any():
            v = int(np.argmin(lo))
            if t % 2 == 0 or lo[v] == np.inf:
                v = int(np.argmax(hi))
            out.append(v)
            hi[v], lo[v] = -np.inf, np.inf
            t += 1
        return np.asarray(out, dtype=np.int64)


def _component_lengths(graph: sp.csr_matrix) -> np.ndarray:
    """Per vertex, the total edge length of its component (widened): no path is longer."""
    g = sp.csr_matrix(graph)
    _, labels = connected_components(g, directed=False)
    rows = np.repeat(np.arange(g.shape[0]), np.diff(g.indptr))
    total = np.bincount(labels[rows], weights=g.data, minlength=labels.max() + 1) / 2.0
    return total[labels] * (1.0 + _SLACK)

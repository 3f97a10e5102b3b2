"""The sparse exact path: DEP at small scales from truncated Dijkstra balls, without N x N work.

At scale δ the relation D_δ(i, j) = 1 − Ĝ(i, j) vanishes outside the geodesic ball Ĝ ≤ δ, so
the scales up to some δ* need only the balls of radius δ*·diam around every vertex
(docs/SPEC.md §5, "three paths"):

1. the exact diameter from a few single-source runs (:func:`dep_core.core.diameter.exact_diameter`);
2. :func:`build_balls`: one truncated Dijkstra run per vertex (numba, all cores, in chunks of
   sources so progress and cancel are checked every ~0.25 s), kept as rows of CSR blocks
   whose entries are in distance order, so each scale's pairs are a prefix of the row;
3. :func:`dep_sparse`: the dense path's own lockstep Lanczos solver (:func:`dep.solve_groups`)
   with products over those rows (:func:`dep_core.core._balls.ball_product`).

The balls are the float64 ones of the dense reference (the pair at exactly δ·diam included,
docs/SPEC.md §1); relation weights are stored in float32 (float64 with ``float64=True``), the
products summed in float64. :func:`sample_balls` estimates the ball sizes (and so the memory
and time of the path) from a few hundred runs before anything large is allocated.
"""
from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np

from . import dep as _dep
from .progress import CancelCheck, ProgressCallback, Reporter

#: bytes per stored pair: an int32 column and a float32 (float64) relation weight
PAIR_BYTES = {False: 8, True: 12}
#: vertices sampled to estimate the ball sizes
SAMPLE_SOURCES = 256
#: Lanczos steps budgeted per scale for the memory estimate (the solver's cap, +1)
_BASIS_ROWS = _dep.MAX_STEPS + 1


@dataclass
class _Block:
    rows: np.ndarray      # (m,) int64: the vertex of each row
    indptr: np.ndarray    # (m + 1,) int64
    ends: np.ndarray      # (m, Q) int32: the length of each row's prefix within scale q
    cols: np.ndarray      # (nnz,) int32
    wts: np.ndarray       # (nnz,) float32 or float64: 1 − G / diam


@dataclass
class Balls:
    """The geodesic balls of every vertex up to the largest of ``scales`` (ascending, distinct).

    Attributes
    ----------
    scales : (Q,) float64
        The distinct δ, ascending.
    diameter : float
        The normalising diameter.
    blocks : list
        CSR row blocks (every vertex's row in exactly one; one block once built).
    seconds : float
        Time taken to build them.
    """

    n: int
    scales: np.ndarray
    diameter: float
    blocks: list = field(default_factory=list)
    seconds: float = 0.0

    @property
    def nnz(self) -> int:
        return int(sum(len(b.cols) for b in self.blocks))

    @property
    def nbytes(self) -> int:
        return int(sum(b.rows.nbytes + b.indptr.nbytes + b.ends.nbytes + b.cols.nbytes
                       + b.wts.nbytes for b in self.blocks))


def _threads(jobs):
    from ._dijkstra import default_jobs

    return default_jobs() if jobs is None else max(1, int(jobs))


def build_balls(graph, scales, diameter: float, *, float64: bool = False,
                jobs: int | None = None, progress: ProgressCallback | None = None,
                cancel: CancelCheck | None = None, chunk_seconds: float = 0.25) -> Balls:
    """The balls of radius max(scales)·diameter of every vertex of the edge ``graph``.

    Examples
    --------
    >>> import dep_core
    >>> m = dep_core.mesh_from_arrays(*dep_core.icosphere(2))
    >>> b = build_balls(m.edge_graph, [0.1, 0.2], 3.2)
    >>> b.n, int(b.blocks[0].ends[0, 0]) >= 1
    (162, True)
    """
    import numba

    from ._balls import ball_chunk
    from .diameter import graph_arrays

    t0 = time.perf_counter()
    rep = Reporter(progress, cancel)
    uniq = np.unique(np.asarray(scales, dtype=np.float64))
    thr = np.ascontiguousarray(_dep.ball_threshold(uniq, diameter), dtype=np.float64)
    indptr, indices, weights = graph_arrays(graph)
    n = len(indptr) - 1
    jobs = _threads(jobs)
    wdtype = np.float64 if float64 else np.float32
    balls = Balls(n, uniq, float(diameter))
    pending = np.arange(n, dtype=np.int64)
    est, chunk = 16.0, max(8 * jobs, 64)
    old = numba.get_num_threads()
    numba.set_num_threads(min(jobs, numba.config.NUMBA_NUM_THREADS))
    try:
        rep(0.0, "geodesic balls")
        done_total = 0
        while len(pending):
            src, pending = pending[:chunk], pending[chunk:]
            parts = min(jobs, len(src))
            cap = max(n, int(1.3 * est * -(-len(src) // parts)) + 1024)
            cols = np.empty(parts * cap, dtype=np.int32)
            wts = np.empty(parts * cap, dtype=wdtype)
            ends = np.zeros((len(src), len(thr)), dtype=np.int32)
            used = np.zeros(parts, dtype=np.int64)
            done = np.zeros(parts, dtype=np.int64)
            t1 = time.perf_counter()
            ball_chunk(indptr, indices, weights, src, thr, 1.0 / diameter, parts, cap,
                       cols, wts, ends, used, done)
            dt = time.perf_counter() - t1
            block, rest = _gather(src, parts, cap, cols, wts, ends, used, done)
            balls.blocks.append(block)
            pending = np.concatenate([pending, rest]) if len(rest) else pending
            done_total += len(block.rows)
            est = max(1.0, len(block.cols) / max(len(block.rows), 1))
            rep(done_total / n, "geodesic balls")
            rate = len(block.rows) / max(dt, 1e-6)
            chunk = int(min(max(8 * jobs, rate * chunk_seconds), 16384))
    finally:
        numba.set_num_threads(old)
    balls.blocks = [_merge(balls.blocks)]
    balls.seconds = time.perf_counter() - t0
    return balls


def _merge(blocks: list) -> _Block:
    """One block from many, each freed as it is copied (the peak: the total plus one block):
    a product is then one kernel call, not one per block (each a thread barrier)."""
    nnz = sum(len(b.cols) for b in blocks)
    cols = np.empty(nnz, dtype=np.int32)
    wts = np.empty(nnz, dtype=blocks[0].wts.dtype)
    rows = np.concatenate([b.rows for b in blocks])
    ends = np.concatenate([b.ends for b in blocks])
    at = 0
    while blocks:
        b = blocks.pop(0)
        cols[at:at + len(b.cols)] = b.cols
        wts[at:at + len(b.cols)] = b.wts
        at += len(b.cols)
        del b
    indptr = np.zeros(len(rows) + 1, dtype=np.int64)
    np.cumsum(ends[:, -1], out=indptr[1:])
    return _Block(rows, indptr, ends, cols, wts)


def _gather(src, parts, cap, cols, wts, ends, used, done):
    """The rows the parts wrote as one compact block, and the sources left to do."""
    m = len(src)
    keep = np.zeros(m, dtype=bool)
    for p in range(parts):
        lo = (m * p) // parts
        keep[lo:lo + int(done[p])] = True
    pieces = [slice(p * cap, p * cap + int(used[p])) for p in range(parts)]
    e = np.ascontiguousarray(ends[keep])
    indptr = np.zeros(len(e) + 1, dtype=np.int64)
    np.cumsum(e[:, -1], out=indptr[1:])
    block = _Block(src[keep].copy(), indptr, e,
                   np.concatenate([cols[s] for s in pieces]),
                   np.concatenate([wts[s] for s in pieces]))
    return block, src[~keep]


class BallProduct:
    """x (W, N) -> D_δ x for the scales of ``balls`` (as dep's products: ``width`` and
    ``__call__(x, active)``, ``active`` ascending)."""

    def __init__(self, balls: Balls):
        self.balls = balls
        self.width = len(balls.scales)

    def __call__(self, x, active):
        from ._balls import ball_product

        xt = np.ascontiguousarray(np.asarray(x, dtype=np.float64).T)  # (N, W)
        yt = np.empty((self.balls.n, len(active)))
        for b in self.balls.blocks:
            ball_product(b.rows, b.indptr, np.ascontiguousarray(b.ends[:, active]), b.cols,
                         b.wts, xt, yt)
        return np.ascontiguousarray(yt.T)


def dep_sparse(balls: Balls, areas, scales, c: float = _dep.DEFAULT_C, f0=None, *,
               float64: bool = False, jobs: int | None = None,
               progress: ProgressCallback | None = None, cancel: CancelCheck | None = None,
               on_column=None) -> np.ndarray:
    """DEP (N, Q) at ``scales`` (each one of ``balls.scales``) from the balls alone.

    Equal to :func:`dep_core.core.dep.dep_descriptor` on the same mesh to its own accuracy
    (1e-6 relative; 1e-8 with ``float64``), for any ``f0``.

    Examples
    --------
    >>> import numpy as np, dep_core
    >>> from dep_core.core.dep import dep_reference
    >>> from dep_core.core.geodesics import geodesic_distances
    >>> m = dep_core.mesh_from_arrays(*dep_core.icosphere(2))
    >>> g = geodesic_distances(m, float64=True)
    >>> b = build_balls(m.edge_graph, [0.1, 0.3], float(g.max()))
    >>> v = dep_sparse(b, m.areas, [0.3, 0.1])
    >>> bool(np.allclose(v, dep_reference(g, m.areas, [0.3, 0.1]), rtol=1e-6))
    True
    """
    import numba

    scales = _dep.validate_scales(scales)
    c = _dep.validate_c(c)
    w = np.asarray(areas, dtype=np.float64)
    f = np.ones(balls.n) if f0 is None else np.asarray(f0, dtype=np.float64)
    missing = sorted(set(scales) - set(balls.scales.tolist()))
    if missing:
        raise ValueError(f"scales {missing} are not among the balls' {balls.scales.tolist()}")
    rep = Reporter(progress, cancel)
    groups = [(np.arange(len(balls.scales)), BallProduct(balls), 1.0)]
    old = numba.get_num_threads()
    numba.set_num_threads(min(_threads(jobs), numba.config.NUMBA_NUM_THREADS))
    try:
        return _dep.solve_groups(groups, balls.scales, scales, w, f, c, float64,
                                 f0 is not None and not np.all(f == 1.0), rep, on_column)
    finally:
        numba.set_num_threads(old)


# --- estimates before anything large is allocated ---------------------------------------------

@dataclass
class BallSample:
    """Mean ball sizes at each of ``scales`` (ascending) from a few sampled vertices, and the
    seconds one ball run of the largest fitting scale took (one thread)."""

    n: int
    scales: np.ndarray
    mean_counts: np.ndarray
    capped: np.ndarray       # (Q,) bool: some sampled ball stopped at the cap before δ
    seconds_per_ball: float


def sample_balls(graph, scales, diameter: float, *, max_count: int | None = None,
                 sources: int = SAMPLE_SOURCES, jobs: int | None = None,
                 seed: int = 0) -> BallSample:
    """Ball sizes at ``scales`` around ``sources`` random vertices, each run stopped after
    ``max_count`` vertices (default: all).

    Examples
    --------
    >>> import dep_core
    >>> m = dep_core.mesh_from_arrays(*dep_core.icosphere(2))
    >>> s = sample_balls(m.edge_graph, [0.05, 1.0], 4.0)
    >>> float(s.mean_counts[-1])
    162.0
    """
    import numba

    from ._balls import sample_counts
    from .diameter import graph_arrays

    uniq = np.unique(np.asarray(scales, dtype=np.float64))
    thr = np.ascontiguousarray(_dep.ball_threshold(uniq, diameter), dtype=np.float64)
    indptr, indices, weights = graph_arrays(graph)
    n = len(indptr) - 1
    cap = n if max_count is None else max(1, min(int(max_count), n))
    rng = np.random.default_rng(seed)
    src = np.sort(rng.choice(n, size=min(sources, n), replace=False)).astype(np.int64)
    counts = np.zeros((len(src), len(uniq)), dtype=np.int64)
    jobs = _threads(jobs)
    old = numba.get_num_threads()
    numba.set_num_threads(min(jobs, numba.config.NUMBA_NUM_THREADS))
    try:
        t0 = time.perf_counter()
        sample_counts(indptr, indices, weights, src, thr, cap, counts)
        dt = time.perf_counter() - t0
    finally:
        numba.set_num_threads(old)
    capped = (counts >= cap).any(axis=0) & (cap < n)
    return BallSample(n, uniq, counts.mean(axis=0), capped,
                      dt * min(jobs, len(src)) / max(len(src), 1))


def sparse_bytes(n: int, mean_count: float, n_scales: int, float64: bool = False) -> int:
    """Peak bytes of the sparse path: the stored pairs and the Lanczos bases of its scales."""
    pairs = n * mean_count * PAIR_BYTES[bool(float64)]
    basis = (n_scales + 1) * _BASIS_ROWS * n * 8
    return int(pairs + basis + 64 * n)

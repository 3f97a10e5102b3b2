"""Multi-source Dijkstra on a CSR graph, compiled with numba and run on all cores.

One single-source run per row, a 4-ary heap with lazy deletion, float64 accumulation, rows
written straight into the (N, N) output (float32 by default). Sources are handed out in chunks
so progress and cancellation are checked every few hundred milliseconds; the kernel releases
the GIL, so a GUI thread keeps running while it works.
"""
from __future__ import annotations

import os
import time

import numba
import numpy as np
import scipy.sparse as sp
from numba import njit, prange

from .progress import Reporter

# The heap: 4-ary, with each entry's distance and vertex side by side in one float64 array
# (entry i at [2i], [2i + 1]; vertex ids are exact in float64 below 2**53). Against a binary
# heap with two arrays: half the levels, one cache line per entry, 1.34x faster on FAUST
# (6890 vertices, one thread), with bit-identical distances (tests/test_geodesics.py).

@njit(cache=True, nogil=True, inline="always")
def _push(h, size, d, v):
    i = size
    while i > 0:
        p = (i - 1) >> 2
        if h[2 * p] <= d:
            break
        h[2 * i] = h[2 * p]
        h[2 * i + 1] = h[2 * p + 1]
        i = p
    h[2 * i] = d
    h[2 * i + 1] = v
    return size + 1


@njit(cache=True, nogil=True, inline="always")
def _pop(h, size):
    """Remove the root; return the new size (the root was read by the caller)."""
    size -= 1
    d = h[2 * size]
    v = h[2 * size + 1]
    i = 0
    while True:
        c = 4 * i + 1
        if c >= size:
            break
        best = c
        best_d = h[2 * c]
        for k in range(c + 1, min(c + 4, size)):
            if h[2 * k] < best_d:
                best_d = h[2 * k]
                best = k
        if best_d >= d:
            break
        h[2 * i] = best_d
        h[2 * i + 1] = h[2 * best + 1]
        i = best
    h[2 * i] = d
    h[2 * i + 1] = v
    return size


@njit(cache=True, nogil=True)
def _sssp(indptr, indices, weights, src, dist, h):
    dist[:] = np.inf
    dist[src] = 0.0
    size = _push(h, 0, 0.0, src)
    while size > 0:
        d = h[0]
        u = int(h[1])
        size = _pop(h, size)
        if d > dist[u]:
            continue        # a stale entry (lazy deletion)
        for k in range(indptr[u], indptr[u + 1]):
            v = indices[k]
            nd = d + weights[k]
            if nd < dist[v]:
                dist[v] = nd
                size = _push(h, size, nd, v)


@njit(cache=True, nogil=True, parallel=True)
def _rows(indptr, indices, weights, sources, out, out_offset, n_parts, row_max):
    n = indptr.shape[0] - 1
    m = sources.shape[0]
    cap = indices.shape[0] + 1      # at most one push per relaxed edge, plus the source
    for p in prange(n_parts):
        lo = (m * p) // n_parts
        hi = (m * (p + 1)) // n_parts
        dist = np.empty(n, dtype=np.float64)
        h = np.empty(2 * cap, dtype=np.float64)
        for s in range(lo, hi):
            _sssp(indptr, indices, weights, sources[s], dist, h)
            row = out[out_offset + s]
            best = 0.0
            for j in range(n):
                d = dist[j]
                row[j] = d
                if d > best and d < np.inf:
                    best = d
            row_max[out_offset + s] = best


def default_jobs() -> int:
    return max(1, len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity")
               else (os.cpu_count() or 1))


def all_pairs_dijkstra(graph: sp.csr_matrix, *, dtype=np.float32, jobs: int | None = None,
                       report: Reporter | None = None, chunk_seconds: float = 0.25,
                       sources: np.ndarray | None = None) -> tuple[np.ndarray, float]:
    """All-pairs shortest path lengths of a symmetric non-negative CSR graph, and the largest
    finite one (the diameter, found on the way so no second pass over the matrix is needed).

    ``sources``: only the rows of these vertices, ``(len(sources), N)`` — bit for bit the rows
    of the full matrix (the same float64 search, rounded to ``dtype`` the same way)."""
    report = report or Reporter()
    g = sp.csr_matrix(graph)
    n = g.shape[0]
    indptr = g.indptr.astype(np.int64)
    indices = g.indices.astype(np.int64)
    weights = g.data.astype(np.float64)
    jobs = default_jobs() if jobs is None else max(1, int(jobs))
    sources = np.arange(n, dtype=np.int64) if sources is None else \
        np.asarray(sources, dtype=np.int64)
    m = sources.shape[0]
    out = np.empty((m, n), dtype=dtype)
    row_max = np.zeros(m, dtype=np.float64)
    old_threads = numba.get_num_threads()
    numba.set_num_threads(min(jobs, numba.config.NUMBA_NUM_THREADS))
    try:
        start = 0
        chunk = max(jobs, 8)
        report(0.0, "geodesics")
        while start < m:
            stop = min(m, start + chunk)
            t0 = time.perf_counter()
            _rows(indptr, indices, weights, sources[start:stop], out, start,
                  min(jobs, stop - start), row_max)
            dt = time.perf_counter() - t0
            start = stop
            report(start / m, "geodesics")
            # grow/shrink chunks so each takes about chunk_seconds
            rate = (stop - (stop - chunk)) / max(dt, 1e-6)
            chunk = int(min(max(jobs, rate * chunk_seconds), 4096))
    finally:
        numba.set_num_threads(old_threads)
    return out, float(row_max.max()) if m else 0.0



@njit(cache=True, nogil=True)
def _sssp_until(indptr, indices, weights, src, dist, h, want, n_want):
    """_sssp, stopped once the ``n_want`` vertices with ``want`` set are settled (their
    distances are then final and equal to a full run's: the same pops in the same order)."""
    dist[:] = np.inf
    dist[src] = 0.0
    size = _push(h, 0, 0.0, src)
    while size > 0 and n_want > 0:
        d = h[0]
        u = int(h[1])
        size = _pop(h, size)
        if d > dist[u]:
            continue
        if want[u]:
            want[u] = False
            n_want -= 1
            if n_want == 0:
                break
        for k in range(indptr[u], indptr[u + 1]):
            v = indices[k]
            nd = d + weights[k]
            if nd < dist[v]:
                dist[v] = nd
                size = _push(h, size, nd, v)


@njit(cache=True, nogil=True, parallel=True)
def _pairs(indptr, indices, weights, sources, starts, targets, out, n_parts):
    """out[k] = distance from sources[s] to targets[k], k in starts[s]:starts[s + 1]."""
    n = indptr.shape[0] - 1
    m = sources.shape[0]
    cap = indices.shape[0] + 1
    for p in prange(n_parts):
        lo = (m * p) // n_parts
        hi = (m * (p + 1)) // n_parts
        dist = np.empty(n, dtype=np.float64)
        h = np.empty(2 * cap, dtype=np.float64)
        want = np.zeros(n, dtype=np.bool_)
        for s in range(lo, hi):
            n_want = 0
            for k in range(starts[s], starts[s + 1]):
                t = targets[k]
                if not want[t]:
                    want[t] = True
                    n_want += 1
            _sssp_until(indptr, indices, weights, sources[s], dist, h, want, n_want)
            for k in range(starts[s], starts[s + 1]):
                out[k] = dist[targets[k]]
                want[targets[k]] = False  # unreachable targets stay set: clear them


def dijkstra_pairs(graph: sp.csr_matrix, rows: np.ndarray, cols: np.ndarray,
                   jobs: int | None = None) -> np.ndarray:
    """Entries ``(rows[k], cols[k])`` of :func:`all_pairs_dijkstra`'s matrix in float64 (its
    float32 matrix is exactly them rounded to nearest), each source's run stopped as soon as
    its targets are settled."""
    g = sp.csr_matrix(graph)
    rows = np.asarray(rows, dtype=np.int64)
    cols = np.asarray(cols, dtype=np.int64)
    out = np.empty(len(rows), dtype=np.float64)
    if len(rows) == 0:
        return out
    order = np.argsort(rows, kind="stable")
    sources, first = np.unique(rows[order], return_index=True)
    starts = np.append(first, len(rows)).astype(np.int64)
    jobs = default_jobs() if jobs is None else max(1, int(jobs))
    res = np.empty(len(rows), dtype=np.float64)
    _pairs(g.indptr.astype(np.int64), g.indices.astype(np.int64), g.data.astype(np.float64),
           sources, starts, np.ascontiguousarray(cols[order]), res,
           min(jobs, len(sources)))
    out[order] = res
    return out

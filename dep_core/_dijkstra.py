"""Multi-source Dijkstra on a CSR graph, compiled with numba and run on all cores.

One single-source run per row, binary heap with lazy deletion, float64 accumulation, rows
written straight into the (N, N) output (float32 by default). Sources are handed out in chunks
so progress and cancellation are checked every few hundred milliseconds; the kernel releases
the GIL, so a GUI thread keeps running while it works.
"""
from __future__ import annotations

import os
import time
from typing import Optional

import numba
import numpy as np
import scipy.sparse as sp
from numba import njit, prange

from .progress import Reporter


@njit(cache=True, nogil=True, inline="always")
def _push(hd, hv, size, d, v):
    i = size
    while i > 0:
        p = (i - 1) >> 1
        if hd[p] <= d:
            break
        hd[i] = hd[p]
        hv[i] = hv[p]
        i = p
    hd[i] = d
    hv[i] = v
    return size + 1


@njit(cache=True, nogil=True, inline="always")
def _pop(hd, hv, size):
    """Remove the root; return the new size (the root was read by the caller)."""
    size -= 1
    d = hd[size]
    v = hv[size]
    i = 0
    while True:
        c = 2 * i + 1
        if c >= size:
            break
        if c + 1 < size and hd[c + 1] < hd[c]:
            c += 1
        if hd[c] >= d:
            break
        hd[i] = hd[c]
        hv[i] = hv[c]
        i = c
    hd[i] = d
    hv[i] = v
    return size


@njit(cache=True, nogil=True)
def _sssp(indptr, indices, weights, src, dist, hd, hv):
    dist[:] = np.inf
    dist[src] = 0.0
    size = _push(hd, hv, 0, 0.0, src)
    while size > 0:
        d = hd[0]
        u = hv[0]
        size = _pop(hd, hv, size)
        if d > dist[u]:
            continue
        for k in range(indptr[u], indptr[u + 1]):
            v = indices[k]
            nd = d + weights[k]
            if nd < dist[v]:
                dist[v] = nd
                size = _push(hd, hv, size, nd, v)


@njit(cache=True, nogil=True, parallel=True)
def _rows(indptr, indices, weights, sources, out, out_offset, n_parts, row_max):
    n = indptr.shape[0] - 1
    m = sources.shape[0]
    cap = indices.shape[0] + 1
    for p in prange(n_parts):
        lo = (m * p) // n_parts
        hi = (m * (p + 1)) // n_parts
        dist = np.empty(n, dtype=np.float64)
        hd = np.empty(cap, dtype=np.float64)
        hv = np.empty(cap, dtype=np.int64)
        for s in range(lo, hi):
            _sssp(indptr, indices, weights, sources[s], dist, hd, hv)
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


def all_pairs_dijkstra(graph: sp.csr_matrix, *, dtype=np.float32, jobs: Optional[int] = None,
                       report: Optional[Reporter] = None,
                       chunk_seconds: float = 0.25) -> tuple[np.ndarray, float]:
    """All-pairs shortest path lengths of a symmetric non-negative CSR graph, and the largest
    finite one (the diameter, found on the way so no second pass over the matrix is needed)."""
    report = report or Reporter()
    g = sp.csr_matrix(graph)
    n = g.shape[0]
    indptr = g.indptr.astype(np.int64)
    indices = g.indices.astype(np.int64)
    weights = g.data.astype(np.float64)
    jobs = default_jobs() if jobs is None else max(1, int(jobs))
    out = np.empty((n, n), dtype=dtype)
    sources = np.arange(n, dtype=np.int64)
    row_max = np.zeros(n, dtype=np.float64)
    old_threads = numba.get_num_threads()
    numba.set_num_threads(min(jobs, numba.config.NUMBA_NUM_THREADS))
    try:
        start = 0
        chunk = max(jobs, 8)
        report(0.0, "geodesics")
        while start < n:
            stop = min(n, start + chunk)
            t0 = time.perf_counter()
            _rows(indptr, indices, weights, sources[start:stop], out, start,
                  min(jobs, stop - start), row_max)
            dt = time.perf_counter() - t0
            start = stop
            report(start / n, "geodesics")
            # grow/shrink chunks so each takes about chunk_seconds
            rate = (stop - (stop - chunk)) / max(dt, 1e-6)
            chunk = int(min(max(jobs, rate * chunk_seconds), 4096))
    finally:
        numba.set_num_threads(old_threads)
    return out, float(row_max.max()) if n else 0.0

"""Multi-source Dijkstra on a CSR graph, compiled with numba and run on all cores.

Full rows (all pairs, :func:`all_pairs_dijkstra`) come from a bucket queue
(:func:`_sssp_buckets`, Δ-stepping); the entries of a few pairs, whose runs stop once their
targets are settled, from an indexed 4-ary heap with decrease-key (:func:`_sssp`, also the
fallback of full rows where buckets cannot be sized); the sparse path's geodesic balls have
their own kernel (:mod:`dep_core.core._balls`), whose heap needs no reset of all N entries per
run. All keep float64 accumulation; rows are written straight into the (N, N) output (float32
by default). Sources are handed out in chunks so progress and cancellation are checked every
few hundred milliseconds; the kernels release the GIL, so a GUI thread keeps running while
they work.

Every distance is min over the neighbours u of fl(d(u) + w(u, v)), whichever exact priority
queue orders the pops (or, for the buckets, whatever order, as long as a vertex improved after
its visit is visited again), so the distances are bit for bit those of the earlier lazy heap
(tests/test_geodesics.py checks them against scipy's and the heap's).
"""
from __future__ import annotations

import os
import time

import numba
import numpy as np
import scipy.sparse as sp
from numba import njit, prange

from .progress import Reporter

# The heap: 4-ary, keys (float64) and vertices (int32) in two arrays, each vertex's slot in
# ``pos`` (-1: never pushed), so a shorter path moves the vertex up instead of pushing a
# second entry. Against the lazy-deletion heap with (key, vertex) pairs side by side that it
# replaced: no stale entries to pop, a heap no larger than the wavefront, the row maximum free
# (the last key popped) and int32 CSR indices: 0.79-0.84x the time per source on FAUST (one
# thread, interleaved medians; README "Geodesics"). An 8-ary heap and a reverse Cuthill-McKee
# vertex order measured within the noise of it there, so neither is used.


@njit(cache=True, nogil=True, inline="always")
def _sift_up(hk, hv, pos, i, d, v):
    """Place key d of vertex v at slot i or above."""
    while i > 0:
        p = (i - 1) >> 2
        pk = hk[p]
        if pk <= d:
            break
        hk[i] = pk
        pv = hv[p]
        hv[i] = pv
        pos[pv] = i
        i = p
    hk[i] = d
    hv[i] = v
    pos[v] = i


@njit(cache=True, nogil=True, inline="always")
def _sift_down(hk, hv, pos, size, d, v):
    """Place key d of vertex v (the old last entry) from the root down."""
    i = 0
    while True:
        c = 4 * i + 1
        if c >= size:
            break
        best = c
        bd = hk[c]
        for k in range(c + 1, min(c + 4, size)):
            if hk[k] < bd:
                bd = hk[k]
                best = k
        if bd >= d:
            break
        hk[i] = bd
        bv = hv[best]
        hv[i] = bv
        pos[bv] = i
        i = best
    hk[i] = d
    hv[i] = v
    pos[v] = i


@njit(cache=True, nogil=True)
def _sssp(indptr, indices, weights, src, dist, hk, hv, pos, order, radius, want, n_want):
    """Dijkstra from ``src``: settled vertices in ``order`` (returns their count and the last,
    largest, distance); ``dist`` holds their final distances (and tentative ones of vertices
    reached but not settled). Stops before settling a vertex farther than ``radius``, and once
    the ``n_want`` vertices flagged in ``want`` (if n_want > 0; cleared as settled) are."""
    n = dist.shape[0]
    for j in range(n):
        dist[j] = np.inf
        pos[j] = -1
    dist[src] = 0.0
    size = 1
    hk[0] = 0.0
    hv[0] = src
    pos[src] = 0
    cnt = 0
    last = 0.0
    stop_on_targets = n_want > 0
    while size > 0:
        d = hk[0]
        if d > radius:
            break
        u = hv[0]
        order[cnt] = u
        cnt += 1
        last = d
        size -= 1
        if size > 0:
            _sift_down(hk, hv, pos, size, hk[size], hv[size])
        if stop_on_targets and want[u]:
            want[u] = False
            n_want -= 1
            if n_want == 0:
                break
        for k in range(indptr[u], indptr[u + 1]):
            v = indices[k]
            nd = d + weights[k]
            if nd < dist[v]:  # never true for a settled v: weights are >= 0
                dist[v] = nd
                p = pos[v]
                if p < 0:
                    _sift_up(hk, hv, pos, size, nd, v)
                    size += 1
                else:
                    _sift_up(hk, hv, pos, p, nd, v)
    return cnt, last


@njit(cache=True, nogil=True)
def _workspace(n):
    return (np.empty(n, dtype=np.float64), np.empty(n, dtype=np.float64),
            np.empty(n, dtype=np.int32), np.empty(n, dtype=np.int32),
            np.empty(n, dtype=np.int32), np.zeros(n, dtype=np.bool_))


# Full rows use buckets instead (Δ-stepping, Meyer & Sanders 2003): vertex u is in bucket
# floor(d(u) / Δ), each bucket a doubly linked list in a ring of ``mask + 1`` slots (enough for
# the longest edge), and the lowest non-empty bucket is emptied in any order. A vertex improved
# after it left the bucket goes back in (label correcting), so the order only changes how often
# that happens, never a result: every distance is still the minimum over the neighbours of
# fl(d(u) + w(u, v)), bit for bit the heap's. With Δ the 5th percentile of the edge lengths,
# under 1 % of the vertices leave a bucket twice (FAUST, TOSCA) and a push or a move is a few
# stores instead of a sift: about 0.7x the heap's CPU time for FAUST's all pairs (one thread,
# interleaved; README "Geodesics"). Runs stopped at their targets keep the heap: they stop by
# the order in which vertices settle.

#: Δ is this percentile of the positive edge lengths (fewer re-visits below, emptier buckets
#: above: 2-10 measured alike on FAUST, 0 (the shortest edge) 1.25x slower)
BUCKET_PERCENTILE = 5
#: ring slots at most (a longer edge than this many Δ widens Δ)
MAX_SLOTS = 2**20
#: rows from which all_pairs_dijkstra uses the buckets
BUCKET_ROWS = 64


@njit(cache=True, nogil=True)
def _sssp_buckets(indptr, indices, weights, src, dist, slot_of, nxt, prv, head, inv_width,
                  mask):
    """Dijkstra from ``src`` by buckets of width 1 / inv_width: ``dist`` holds the final
    distances on return (it must be all inf on entry). ``slot_of`` (each vertex's ring slot,
    -1: in no bucket) and ``head`` (each slot's first vertex, -1: empty) must be all -1 on
    entry and are left so."""
    dist[src] = 0.0
    head[0] = src
    nxt[src] = -1
    prv[src] = -1
    slot_of[src] = 0
    count = 1  # vertices in buckets
    cur = 0  # the lowest bucket that may be non-empty
    while count > 0:
        slot = cur & mask
        u = head[slot]
        if u < 0:
            cur += 1
            continue
        # take the whole list off the bucket and visit it: an improvement of one of its
        # vertices keeps it in this bucket (it is below its old distance and not below d(u)),
        # so it stays in the list; a vertex visited already goes into the bucket's new list
        head[slot] = -1
        while u >= 0:
            nu = nxt[u]
            slot_of[u] = -1
            count -= 1
            d = dist[u]
            for k in range(indptr[u], indptr[u + 1]):
                v = indices[k]
                nd = d + weights[k]
                if nd < dist[v]:
                    dist[v] = nd
                    ns = np.int64(nd * inv_width) & mask  # its bucket: >= cur, in the ring
                    os_ = slot_of[v]
                    if os_ == ns:
                        continue
                    if os_ >= 0:  # unlink v from its old bucket
                        p = prv[v]
                        q = nxt[v]
                        if p >= 0:
                            nxt[p] = q
                        else:
                            head[os_] = q
                        if q >= 0:
                            prv[q] = p
                    else:
                        count += 1
                    h = head[ns]
                    nxt[v] = h
                    prv[v] = -1
                    if h >= 0:
                        prv[h] = v
                    head[ns] = v
                    slot_of[v] = ns
            u = nu


@njit(cache=True, nogil=True, parallel=True)
def _rows(indptr, indices, weights, sources, out, out_offset, n_parts, row_max, inv_width,
          mask):
    """out[out_offset + s] = the distances from sources[s] (by buckets if inv_width > 0, else
    by the heap); row_max the largest finite one of each row."""
    n = indptr.shape[0] - 1
    m = sources.shape[0]
    for p in prange(n_parts):
        lo = (m * p) // n_parts
        hi = (m * (p + 1)) // n_parts
        dist, hk, hv, pos, order, want = _workspace(n)
        slot_of = np.full(n, -1, dtype=np.int32)
        head = np.full(mask + 1, -1, dtype=np.int32)
        for j in range(n):
            dist[j] = np.inf
        for s in range(lo, hi):
            if inv_width > 0.0:
                _sssp_buckets(indptr, indices, weights, sources[s], dist, slot_of, hv, pos,
                              head, inv_width, mask)
            else:
                _sssp(indptr, indices, weights, sources[s], dist, hk, hv, pos, order, np.inf,
                      want, 0)
            row = out[out_offset + s]
            top = 0.0
            for j in range(n):
                x = dist[j]
                row[j] = x
                if x > top and x < np.inf:
                    top = x
                dist[j] = np.inf
            row_max[out_offset + s] = top


def bucket_width(weights: np.ndarray, n: int) -> tuple[float, int]:
    """(1 / Δ, ring mask) for :func:`_sssp_buckets` on these edge lengths, or (0, 0) where the
    heap must do (no positive finite length, or a bucket number that could overflow)."""
    w = weights[np.isfinite(weights) & (weights > 0)]
    if w.size == 0:
        return 0.0, 0
    top = float(w.max())
    width = max(float(np.percentile(w, BUCKET_PERCENTILE)), top / (MAX_SLOTS - 4))
    if top * n / width >= 2.0**62:  # a path's length in buckets must fit an int64
        return 0.0, 0
    slots = 1 << int(np.ceil(np.log2(top / width + 4)))
    return 1.0 / width, slots - 1


def _csr32(graph):
    """int32 CSR arrays (int64 above 2**31 entries) and float64 weights of a graph."""
    g = sp.csr_matrix(graph)
    itype = np.int32 if g.nnz < 2**31 - 1 else np.int64
    return (g.indptr.astype(itype), g.indices.astype(itype),
            g.data.astype(np.float64), g.shape[0])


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
    indptr, indices, weights, n = _csr32(graph)
    jobs = default_jobs() if jobs is None else max(1, int(jobs))
    sources = np.arange(n, dtype=np.int64) if sources is None else \
        np.asarray(sources, dtype=np.int64)
    m = sources.shape[0]
    out = np.empty((m, n), dtype=dtype)
    row_max = np.zeros(m, dtype=np.float64)
    # a few rows (a viewer's pick) keep the heap: sizing the buckets costs a percentile of
    # every edge length, more than it saves on them
    inv_width, mask = bucket_width(weights, n) if m >= BUCKET_ROWS else (0.0, 0)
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
                  min(jobs, stop - start), row_max, inv_width, mask)
            dt = time.perf_counter() - t0
            start = stop
            report(start / m, "geodesics")
            # grow/shrink chunks so each takes about chunk_seconds
            rate = (stop - (stop - chunk)) / max(dt, 1e-6)
            chunk = int(min(max(jobs, rate * chunk_seconds), 4096))
    finally:
        numba.set_num_threads(old_threads)
    return out, float(row_max.max()) if m else 0.0



@njit(cache=True, nogil=True, parallel=True)
def _pairs(indptr, indices, weights, sources, starts, targets, out, n_parts):
    """out[k] = distance from sources[s] to targets[k], k in starts[s]:starts[s + 1]."""
    n = indptr.shape[0] - 1
    m = sources.shape[0]
    for p in prange(n_parts):
        lo = (m * p) // n_parts
        hi = (m * (p + 1)) // n_parts
        dist, hk, hv, pos, order, want = _workspace(n)
        for s in range(lo, hi):
            n_want = 0
            for k in range(starts[s], starts[s + 1]):
                t = targets[k]
                if not want[t]:
                    want[t] = True
                    n_want += 1
            _sssp(indptr, indices, weights, sources[s], dist, hk, hv, pos, order, np.inf,
                  want, n_want)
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
    indptr, indices, weights, _ = _csr32(g)
    _pairs(indptr, indices, weights, sources, starts, np.ascontiguousarray(cols[order]), res,
           min(jobs, len(sources)))
    out[order] = res
    return out

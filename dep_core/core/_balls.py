"""Numba kernels of the sparse exact path: truncated Dijkstra balls and products over them.

A *ball* is the set of vertices within a raw distance T of a source, found by a Dijkstra run
that never pushes a tentative distance above T. Its vertices come out in settling order, so a
row of balls is sorted by distance and the pairs of a smaller scale are a prefix of it: the
same prefix layout as the dense path's compact copy of its small scales (``_dep_kernels``'s
``prefix_product``), with no sort at all. The distances are the float64 values of the full
run (a vertex's distance is the minimum over its relaxations, all of which lie within T), so
the ball test G ≤ T is the float64 one of the dense reference, pairs at the threshold
included.
"""
from __future__ import annotations

import numpy as np
from numba import njit, prange

_FAST = {"reassoc", "contract", "nsz", "arcp"}

# A 4-ary heap with lazy deletion, each entry's distance and vertex side by side in one
# float64 array (entry i at [2i], [2i + 1]). The balls keep their own heap and search: a
# truncated run must touch (and reset) only what it reaches, O(ball) per source; the shared
# single-source kernel of _dijkstra resets all N entries per run, O(N²) over every vertex.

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
def _ball(indptr, indices, weights, src, radius, max_count, dist, h, verts, dvals):
    """Dijkstra from ``src`` settling only vertices within ``radius`` (inclusive), at most
    ``max_count`` of them, into ``verts``/``dvals`` in settling (distance) order. ``dist``
    must be all ``inf`` on entry and is left so. Returns the number settled."""
    dist[src] = 0.0
    size = _push(h, 0, 0.0, src)
    count = 0
    while size > 0:
        d = h[0]
        u = int(h[1])
        size = _pop(h, size)
        if d > dist[u]:
            continue  # a stale entry (lazy deletion)
        verts[count] = u
        dvals[count] = d
        count += 1
        if count >= max_count:
            break
        for k in range(indptr[u], indptr[u + 1]):
            v = indices[k]
            nd = d + weights[k]
            if nd <= radius and nd < dist[v]:
                dist[v] = nd
                size = _push(h, size, nd, v)
    for a in range(count):  # reset only what was touched: O(ball), not O(N)
        dist[verts[a]] = np.inf
    for a in range(size):
        dist[int(h[2 * a + 1])] = np.inf
    return count


@njit(cache=True, nogil=True, parallel=True)
def full_rows(indptr, indices, weights, sources, out):
    """out[s] = float64 distances from sources[s] to every vertex (``inf``: unreachable)."""
    n = indptr.shape[0] - 1
    m = sources.shape[0]
    cap = indices.shape[0] + 1
    for s in prange(m):
        dist = np.full(n, np.inf)
        h = np.empty(2 * cap, dtype=np.float64)
        verts = np.empty(n, dtype=np.int64)
        dvals = np.empty(n, dtype=np.float64)
        c = _ball(indptr, indices, weights, sources[s], np.inf, n, dist, h, verts, dvals)
        row = out[s]
        row[:] = np.inf
        for a in range(c):
            row[verts[a]] = dvals[a]


@njit(cache=True, nogil=True, parallel=True)
def sample_counts(indptr, indices, weights, sources, thr, max_count, counts):
    """counts[s, q] = the number of vertices within thr[q] of sources[s] (thr ascending),
    each search stopped after ``max_count`` vertices (a count of ``max_count`` means "at
    least")."""
    n = indptr.shape[0] - 1
    nq = thr.shape[0]
    cap = indices.shape[0] + 1
    for s in prange(sources.shape[0]):
        dist = np.full(n, np.inf)
        h = np.empty(2 * cap, dtype=np.float64)
        verts = np.empty(n, dtype=np.int64)
        dvals = np.empty(n, dtype=np.float64)
        c = _ball(indptr, indices, weights, sources[s], thr[nq - 1], max_count, dist, h,
                  verts, dvals)
        k = 0
        for q in range(nq):
            while k < c and dvals[k] <= thr[q]:
                k += 1
            counts[s, q] = k


@njit(cache=True, nogil=True, parallel=True)
def ball_chunk(indptr, indices, weights, sources, thr, inv_diam, n_parts, part_cap,
               cols, wts, ends, used, done):
    """The balls of ``sources`` (radius thr[-1]) as rows of relation weights 1 − G / diam.

    Part p of the sources (``n_parts`` contiguous parts, one per thread's share) writes its
    rows one after the other into ``cols``/``wts`` from ``p * part_cap`` on and stops at the
    first row that would not fit; ``done[p]`` rows were written, ``used[p]`` entries.
    ``ends[s, q]`` = the length of row s's prefix within thr[q]. ``part_cap`` >= N makes
    every part write at least one row."""
    n = indptr.shape[0] - 1
    m = sources.shape[0]
    nq = thr.shape[0]
    cap = indices.shape[0] + 1
    radius = thr[nq - 1]
    for p in prange(n_parts):
        lo = (m * p) // n_parts
        hi = (m * (p + 1)) // n_parts
        dist = np.full(n, np.inf)
        h = np.empty(2 * cap, dtype=np.float64)
        verts = np.empty(n, dtype=np.int64)
        dvals = np.empty(n, dtype=np.float64)
        base = p * part_cap
        u = 0
        d = 0
        for s in range(lo, hi):
            c = _ball(indptr, indices, weights, sources[s], radius, n, dist, h, verts, dvals)
            if u + c > part_cap:
                break
            for a in range(c):
                cols[base + u + a] = verts[a]
                wts[base + u + a] = 1.0 - dvals[a] * inv_diam
            k = 0
            for q in range(nq):
                while k < c and dvals[k] <= thr[q]:
                    k += 1
                ends[s, q] = k
            u += c
            d += 1
        used[p] = u
        done[p] = d


@njit(cache=True, nogil=True, parallel=True, boundscheck=False, fastmath=_FAST)
def ball_product(rows, indptr, ends, cols, wts, x, y):
    """y[rows[a], q] = Σ_{k < ends[a, q]} wts[k] x[cols[k], q] over row a's entries (from
    indptr[a]); ``x`` and ``y`` are (N, W), ``ends[a]`` ascending in q.

    One pass over the entries serves every scale: an entry of the shell between scales s − 1
    and s adds to the scales s… (the x values of one vertex are side by side)."""
    m = rows.shape[0]
    nq = x.shape[1]
    for a in prange(m):
        lo = indptr[a]
        acc = np.zeros(nq)
        k = lo
        for s in range(nq):
            e = lo + ends[a, s]
            while k < e:
                w = wts[k]
                xr = x[cols[k]]
                for q in range(s, nq):
                    acc[q] += w * xr[q]
                k += 1
        yr = y[rows[a]]
        for q in range(nq):
            yr[q] = acc[q]

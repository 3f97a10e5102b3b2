"""Numba kernels: the hot loops of the geodesics and the multi-scale DEP solver.

Compiled on first use and cached on disk (``cache=True``), so the compile is paid once per
install. Every kernel is ``nogil``: a long kernel never blocks the viewer's GUI thread.
"""
from __future__ import annotations

import numpy as np
from numba import njit, prange


@njit(cache=True, nogil=True, parallel=True)
def finite_max(a):
    """Largest finite entry of a 2-D array (0 if none)."""
    n = a.shape[0]
    best = np.zeros(n, dtype=np.float64)
    for i in prange(n):
        m = 0.0
        row = a[i]
        for j in range(row.shape[0]):
            x = row[j]
            if x > m and x < np.inf:
                m = x
        best[i] = m
    return best.max() if n else 0.0


# --- the multi-scale masked product (dense scales) ------------------------------------------
#
# Y[i, q] = sum_j [G[i, j] <= thr[q]] * (1 - G[i, j] * inv_diam) * X[j, q]
#
# for every scale q of a group at once: one pass over the distance matrix feeds every scale.
# The inner loop over q has a fixed width (LANES) and no branch per entry (the mask is a
# select), so LLVM vectorises it; rows are shared among threads with prange.

LANES = 8


@njit(cache=True, nogil=True, parallel=True, fastmath=False, boundscheck=False)
def masked_multiscale_product(g, inv_diam, thr, x, y):
    """y (N, W) = masked products for W = x.shape[1] (a multiple of LANES) scales."""
    n = g.shape[0]
    width = x.shape[1]
    for i in prange(n):
        row = g[i]
        for q0 in range(0, width, LANES):
            acc = np.zeros(LANES, dtype=np.float64)
            t = thr[q0:q0 + LANES]
            for j in range(n):
                gij = row[j]
                w = 1.0 - gij * inv_diam
                xj = x[j, q0:q0 + LANES]
                for q in range(LANES):
                    acc[q] += (w if gij <= t[q] else 0.0) * xj[q]
            for q in range(LANES):
                y[i, q0 + q] = acc[q]


# --- dense masked product, scale-major layout -----------------------------------------------
#
# Y[q, i] = sum_j [G[i, j] <= thr[q]] * (1 - G[i, j] / diam) * X[q, j]
#
# One row of G (a few tens of KB) stays in L1 while every scale of the group sweeps it; the
# reduction over j has no branch (the mask is a select) and may be reassociated, so LLVM
# vectorises it (AVX2/AVX-512). Infinite distances (other components) fail the mask and add 0.
# This ran ~4x faster than the lane-inner layout above and ~10x faster than a per-entry branch.

_FAST = {"reassoc", "contract", "nsz", "arcp"}


@njit(cache=True, nogil=True, parallel=True, boundscheck=False, fastmath=_FAST)
def masked_product_f32(g, inv_diam, thr, x, y):
    n = g.shape[0]
    width = x.shape[0]
    idf = np.float32(inv_diam)
    zero = np.float32(0.0)
    for i in prange(n):
        row = g[i]
        wrow = np.empty(n, dtype=np.float32)
        for j in range(n):
            wrow[j] = np.float32(1.0) - row[j] * idf
        for q in range(width):
            t = np.float32(thr[q])
            xq = x[q]
            s = zero
            for j in range(n):
                s += (wrow[j] if row[j] <= t else zero) * xq[j]
            y[q, i] = s


@njit(cache=True, nogil=True, parallel=True, boundscheck=False, fastmath=_FAST)
def masked_product_f64(g, inv_diam, thr, x, y):
    n = g.shape[0]
    width = x.shape[0]
    for i in prange(n):
        row = g[i]
        wrow = np.empty(n, dtype=np.float64)
        for j in range(n):
            wrow[j] = 1.0 - row[j] * inv_diam
        for q in range(width):
            t = thr[q]
            xq = x[q]
            s = 0.0
            for j in range(n):
                s += (wrow[j] if row[j] <= t else 0.0) * xq[j]
            y[q, i] = s


# --- sparse part for the small scales -------------------------------------------------------
#
# For the scales whose balls hold a small fraction of the pairs, keep only the pairs within the
# largest of them, each row grouped by scale shell (a counting sort, no comparison sort): the
# pairs of scale q are then a prefix of the row, ``indptr[i] : ends[q, i]``, and no mask is
# needed at all.


@njit(cache=True, nogil=True, inline="always")
def _bucket(x, thr):
    """Index of the first (ascending) threshold >= x: the smallest scale whose ball holds x."""
    lo = 0
    hi = thr.shape[0]
    while lo < hi:
        mid = (lo + hi) >> 1
        if thr[mid] < x:
            lo = mid + 1
        else:
            hi = mid
    return lo


@njit(cache=True, nogil=True, parallel=True)
def count_buckets(g, thr_scales):
    """counts[i, q] = number of j with thr[q-1] < G[i, j] <= thr[q] (thr ascending)."""
    n = g.shape[0]
    nq = thr_scales.shape[0]
    top = thr_scales[nq - 1]
    counts = np.zeros((n, nq), dtype=np.int64)
    for i in prange(n):
        row = g[i]
        for j in range(n):
            x = row[j]
            if x <= top:
                counts[i, _bucket(x, thr_scales)] += 1
    return counts


@njit(cache=True, nogil=True, parallel=True)
def fill_buckets(g, thr_scales, inv_diam, starts, cols, weights):
    """Place the pairs of row i bucket by bucket from ``starts[i, q]`` on (a counting sort):
    the pairs of scale q are then the prefix ``starts[i, 0] : starts[i, q + 1]`` of the row."""
    n = g.shape[0]
    nq = thr_scales.shape[0]
    top = thr_scales[nq - 1]
    for i in prange(n):
        row = g[i]
        nxt = starts[i].copy()
        for j in range(n):
            x = row[j]
            if x <= top:
                b = _bucket(x, thr_scales)
                k = nxt[b]
                cols[k] = j
                weights[k] = 1.0 - x * inv_diam
                nxt[b] = k + 1


@njit(cache=True, nogil=True, parallel=True, boundscheck=False, fastmath=_FAST)
def prefix_product(indptr, ends, cols, weights, x, y):
    """Y[q, i] = sum over the first pairs of row i (up to ends[q, i]) of w * X[q, col]."""
    n = indptr.shape[0] - 1
    nq = x.shape[0]
    for i in prange(n):
        lo = indptr[i]
        for q in range(nq):
            xq = x[q]
            s = 0.0
            for k in range(lo, ends[q, i]):
                s += weights[k] * xq[cols[k]]
            y[q, i] = s


@njit(cache=True, nogil=True, parallel=True)
def sample_fractions(g, rows, thr_abs):
    """Fraction of the entries of the sampled rows within each absolute threshold."""
    n = g.shape[1]
    m = rows.shape[0]
    nq = thr_abs.shape[0]
    counts = np.zeros((m, nq), dtype=np.int64)
    for a in prange(m):
        row = g[rows[a]]
        for j in range(n):
            x = row[j]
            for q in range(nq):
                if x <= thr_abs[q]:
                    counts[a, q] += 1
    out = np.empty(nq, dtype=np.float64)
    for q in range(nq):
        out[q] = counts[:, q].sum() / (m * n)
    return out


@njit(cache=True, nogil=True, parallel=True)
def masked_sums(g, inv_diam, thr, x, y_rel, y_dist, y_mass):
    """For every row i and scale q, over the j with G[i, j] <= thr[q] (float64 sums):
    y_rel = Σ (1 − ĝ) x_j,  y_dist = Σ ĝ x_j,  y_mass = Σ x_j   (the ablations of §7.5)."""
    n = g.shape[0]
    nq = thr.shape[0]
    for i in prange(n):
        row = g[i]
        for q in range(nq):
            t = thr[q]
            a = 0.0
            b = 0.0
            m = 0.0
            for j in range(n):
                gij = row[j]
                if gij <= t:
                    gh = gij * inv_diam
                    a += (1.0 - gh) * x[j]
                    b += gh * x[j]
                    m += x[j]
            y_rel[q, i] = a
            y_dist[q, i] = b
            y_mass[q, i] = m

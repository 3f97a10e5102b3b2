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


@njit(cache=True, nogil=True, parallel=True)
def finite_row_max(a):
    """Largest finite entry of each row of a 2-D array (0 if none)."""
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
    return best


# --- dense masked product, scale-major layout -----------------------------------------------
#
# Y[q, i] = sum_j [G[i, j] <= thr[q]] * (1 - G[i, j] / diam) * X[q, j]
#
# One row of G (a few tens of KB) stays in L1 while every scale of the group sweeps it; the
# reduction over j has no branch (the mask is a select) and may be reassociated, so LLVM
# vectorises it (AVX2/AVX-512). Infinite distances (other components) fail the mask and add 0.
# This ran ~4x faster than a lane-inner layout (scales innermost, Y[i, :] += w * X[j, :]).

_FAST = {"reassoc", "contract", "nsz", "arcp"}


@njit(cache=True, nogil=True, parallel=True, boundscheck=False, fastmath=_FAST)
def masked_product(g, inv_diam, thr, x, y):
    """Y[q, i] for a group of dense scales; ``g``, ``inv_diam`` (shape (1,)), ``thr`` and ``x``
    share one dtype (float32 by default, float64 for the 1e-8 mode) and set the arithmetic.

    Four rows at a time: each scale's x (for ~90 scales, more than a core's L2) is then read
    once per four rows, which made a DEP100 pass 1.6x faster than one row at a time.
    """
    n = g.shape[0]
    width = x.shape[0]
    idf = inv_diam[0]
    one = idf - idf + 1
    zero = idf - idf
    for b in prange((n + 3) // 4):
        i0 = 4 * b
        if i0 + 4 <= n:
            r0 = g[i0]
            r1 = g[i0 + 1]
            r2 = g[i0 + 2]
            r3 = g[i0 + 3]
            w0 = np.empty(n, dtype=x.dtype)
            w1 = np.empty(n, dtype=x.dtype)
            w2 = np.empty(n, dtype=x.dtype)
            w3 = np.empty(n, dtype=x.dtype)
            for j in range(n):
                w0[j] = one - r0[j] * idf
                w1[j] = one - r1[j] * idf
                w2[j] = one - r2[j] * idf
                w3[j] = one - r3[j] * idf
            for q in range(width):
                t = thr[q]
                xq = x[q]
                s0 = zero
                s1 = zero
                s2 = zero
                s3 = zero
                for j in range(n):
                    xj = xq[j]
                    s0 += (w0[j] if r0[j] <= t else zero) * xj
                    s1 += (w1[j] if r1[j] <= t else zero) * xj
                    s2 += (w2[j] if r2[j] <= t else zero) * xj
                    s3 += (w3[j] if r3[j] <= t else zero) * xj
                y[q, i0] = s0
                y[q, i0 + 1] = s1
                y[q, i0 + 2] = s2
                y[q, i0 + 3] = s3
        else:  # the last n % 4 rows
            for i in range(i0, n):
                row = g[i]
                for q in range(width):
                    t = thr[q]
                    xq = x[q]
                    s = zero
                    for j in range(n):
                        s += ((one - row[j] * idf) if row[j] <= t else zero) * xq[j]
                    y[q, i] = s


#: columns per float32 partial sum in masked_product_blocked
SUM_BLOCK = 512


@njit(cache=True, nogil=True, parallel=True, boundscheck=False, fastmath=_FAST)
def masked_product_blocked(g, inv_diam, thr, x, y, block_min, fill):
    """:func:`masked_product` for float32 ``g``, ``inv_diam``, ``thr`` and ``x``, with the sum
    over j split in blocks of SUM_BLOCK columns: float32 products and partial sums within a
    block (vectorised as before), float64 across blocks.

    A float32 sum over a whole row carried n/8 terms per lane; this caps it at 64 (FAUST, DEP16
    and DEP100: the largest error against the float64 reference fell from 5e-8 to 1e-8) at
    the cost of one horizontal add per block, within the run-to-run noise. (Float64 lanes
    throughout reach 6e-9 but took 25-85% longer on DEP100.)

    The blocks are the outer loop and the scales the inner one: each block of the four rows
    (their distances and weights, 16 KiB) is read from L1 by every scale rather than streamed
    from L2 once per scale. The same sums in the same order, so the same bits as scales
    outer, in 0.7x the time on FAUST with 88 scales (CPU time, interleaved).

    ``block_min`` ((n // 4, n // SUM_BLOCK + 1), g's dtype): the smallest distance of each
    block of four rows x SUM_BLOCK columns, found on the call with ``fill`` (the blocks are in
    L1 then) and used on every call: a block whose four rows are all farther than the scale's
    threshold is skipped. Its partial sums would be +0.0 (the masked products are +0.0 times
    finite x: +0.0 or -0.0, and +0.0 + -0.0 = +0.0), and adding +0.0 leaves every sum as it
    was, so the result is bit for bit the full loop's.
    """
    n = g.shape[0]
    width = x.shape[0]
    idf = inv_diam[0]
    one = idf - idf + 1
    zero = idf - idf
    nb = n // SUM_BLOCK
    for b in prange((n + 3) // 4):
        i0 = 4 * b
        if i0 + 4 <= n:
            r0 = g[i0]
            r1 = g[i0 + 1]
            r2 = g[i0 + 2]
            r3 = g[i0 + 3]
            w0 = np.empty(n, dtype=x.dtype)
            w1 = np.empty(n, dtype=x.dtype)
            w2 = np.empty(n, dtype=x.dtype)
            w3 = np.empty(n, dtype=x.dtype)
            for j in range(n):
                w0[j] = one - r0[j] * idf
                w1[j] = one - r1[j] * idf
                w2[j] = one - r2[j] * idf
                w3[j] = one - r3[j] * idf
            acc = np.zeros((width, 4))  # the float64 sums across blocks, per scale and row
            for blk in range(nb + 1):  # blocks outer: the four rows' block stays in L1
                j0 = blk * SUM_BLOCK
                m = SUM_BLOCK if blk < nb else n - j0  # a constant trip count but the last
                if fill:
                    low = r0[j0] if m > 0 else np.inf
                    for j in range(j0, j0 + m):
                        low = min(low, r0[j], r1[j], r2[j], r3[j])
                    block_min[b, blk] = low
                bmin = block_min[b, blk]
                for q in range(width):
                    t = thr[q]
                    if bmin > t:  # no pair of the block in the ball: it would add +0.0
                        continue
                    xq = x[q]
                    p0 = zero
                    p1 = zero
                    p2 = zero
                    p3 = zero
                    for jj in range(m):
                        j = j0 + jj
                        xj = xq[j]
                        p0 += (w0[j] if r0[j] <= t else zero) * xj
                        p1 += (w1[j] if r1[j] <= t else zero) * xj
                        p2 += (w2[j] if r2[j] <= t else zero) * xj
                        p3 += (w3[j] if r3[j] <= t else zero) * xj
                    acc[q, 0] += np.float64(p0)
                    acc[q, 1] += np.float64(p1)
                    acc[q, 2] += np.float64(p2)
                    acc[q, 3] += np.float64(p3)
            for q in range(width):
                y[q, i0] = acc[q, 0]
                y[q, i0 + 1] = acc[q, 1]
                y[q, i0 + 2] = acc[q, 2]
                y[q, i0 + 3] = acc[q, 3]
        else:  # the last n % 4 rows: float64 sums of float32 products
            for i in range(i0, n):
                row = g[i]
                for q in range(width):
                    t = thr[q]
                    xq = x[q]
                    s = 0.0
                    for j in range(n):
                        s += np.float64(((one - row[j] * idf) if row[j] <= t else zero) * xq[j])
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
def count_buckets(g, thr_scales, ties, other_thr32, per_step, step):
    """counts[i, q] = number of j with thr[q-1] < G[i, j] <= thr[q] (thr ascending).

    If ``ties`` has n entries, also ties[i] = the number of entries of row i equal to one of
    ``thr_scales`` (float32 values here) or of the sorted float32 ``other_thr32`` (see
    :func:`_row_ties` for ``per_step``, ``step``): the tie search rides on this pass."""
    n = g.shape[0]
    nq = thr_scales.shape[0]
    top = thr_scales[nq - 1]
    find = ties.shape[0] == n
    counts = np.zeros((n, nq), dtype=np.int64)
    for i in prange(n):
        row = g[i]
        t = 0
        for j in range(n):
            x = row[j]
            if x <= top:
                b = _bucket(x, thr_scales)
                counts[i, b] += 1
                if find and x == thr_scales[b]:
                    t += 1
        if find:
            if other_thr32.shape[0] > 0:
                t += _row_ties(row, other_thr32, per_step, step)
            ties[i] = t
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


# --- float32 distances at exactly a threshold ------------------------------------------------
#
# The float32 path tests G32 <= T32 with T32 = the float32 nearest to the float64 threshold T.
# Rounding is monotone, so this keeps every pair with G64 <= T and drops every pair with
# G32 > T32; it can only be wrong for a pair with G32 == T32 exactly (G64 in T32's rounding
# interval, on either side of T). Those "tie" entries are few (FAUST, DEP100: 190 of 47 M) but
# a wrong one can move a whole column (through rho), so dep.py settles them from float64
# values. Finding them rides on count_buckets' pass over G (or takes one of its own), kept
# about as cheap as reading G: the sparse scales' ties come with the bucket search; a few
# other thresholds are compared with directly (the row is in L1 by then); many, when they lie
# on a grid k * diam / L, are filtered with a branch-free float32 test (an entry within
# 2.5e-7, relative, of a grid point; 8 lanes wide), then the few candidate rows checked.

#: up to this many distinct thresholds (or if they lie on no grid), compare every entry with
#: each of them; above, with a grid, the grid filter
DIRECT_TIES = 6


@njit(cache=True, nogil=True, inline="always")
def _is_threshold(x, thr32):
    """True iff the float32 ``x`` equals one of the sorted float32 thresholds."""
    k = _bucket(x, thr32)
    return k < thr32.shape[0] and thr32[k] == x


@njit(cache=True, nogil=True, boundscheck=False, fastmath={"reassoc", "contract"})
def _row_ties(row, thr32, per_step, step):
    """The number of entries of ``row`` equal to one of the sorted float32 thresholds.

    With more than DIRECT_TIES thresholds and ``step`` > 0, each threshold must be the float32
    of a float64 within 1e-12 (relative) of a multiple k * step of a grid (k <= 2000;
    ``per_step`` = 1 / step): entries farther than 2.5e-7 from the grid are not searched."""
    nt = thr32.shape[0]
    m = row.shape[0]
    one = np.float32(1.0)
    zero = np.float32(0.0)
    # float32 counts (exact below 2^24; reassociable, so the loops vectorise 8 lanes wide,
    # where numba's integer sums widen to int64); contraction only sharpens the filter
    c = zero
    if nt <= DIRECT_TIES or step <= 0.0:
        for q in range(nt):
            t = thr32[q]
            for j in range(m):
                c += one if row[j] == t else zero
        return int(c)
    lo = thr32[0]
    hi = thr32[nt - 1]
    ps = np.float32(per_step)
    st = np.float32(step)
    half = np.float32(0.5)
    tol = np.float32(2.5e-7)  # > 3 * 2^-24: T32's distance to the grid plus float32 rounding
    for j in range(m):  # the grid filter, branch-free (vectorised)
        x = row[j]
        d = abs(x - np.floor(x * ps + half) * st)
        c += one if (d <= x * tol) & (x >= lo) & (x <= hi) else zero
    if c == zero:
        return 0
    k = 0  # a few rows: the exact test of the candidates
    for j in range(m):
        x = row[j]
        if (x >= lo and x <= hi and abs(x - np.floor(x * ps + half) * st) <= x * tol
                and _is_threshold(x, thr32)):
            k += 1
    return k


@njit(cache=True, nogil=True, parallel=True, boundscheck=False)
def threshold_tie_counts(g, thr32, per_step, step):
    """Per row, the number of entries equal to one of the sorted float32 thresholds
    (:func:`_row_ties`); for when no :func:`count_buckets` pass is made."""
    n = g.shape[0]
    counts = np.zeros(n, dtype=np.int64)
    for i in prange(n):
        counts[i] = _row_ties(g[i], thr32, per_step, step)
    return counts


@njit(cache=True, nogil=True, parallel=True, boundscheck=False, fastmath={"contract"})
def threshold_ties(g, rows, offsets, thr32, per_step, step, cols):
    """The columns j of the entries of ``rows`` equal to a threshold, row a's at
    ``cols[offsets[a]:offsets[a + 1]]`` (offsets from the tie counts). ``per_step``, ``step``:
    a grid of all the thresholds as in :func:`_row_ties` (``step`` = 0: none)."""
    lo = thr32[0]
    hi = thr32[thr32.shape[0] - 1]
    ps = np.float32(per_step)
    st = np.float32(step)
    half = np.float32(0.5)
    tol = np.float32(2.5e-7)
    for a in prange(rows.shape[0]):
        row = g[rows[a]]
        k = offsets[a]
        for j in range(row.shape[0]):
            x = row[j]
            if x >= lo and x <= hi:
                if step > 0.0 and abs(x - np.floor(x * ps + half) * st) > x * tol:
                    continue
                if _is_threshold(x, thr32):
                    cols[k] = j
                    k += 1


@njit(cache=True, nogil=True, parallel=True)
def _sample_counts(g, rows, thr_abs):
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
    return counts


def sample_fractions(g, rows, thr_abs):
    """Fraction of the entries of the sampled rows within each absolute threshold.

    The sums over the rows are numpy's: inside the kernel each scale's sum became a parallel
    region of its own, about 9 ms apiece on two threads (0.14 s for 16 scales, any N)."""
    counts = _sample_counts(g, rows, thr_abs)
    return counts.sum(axis=0) / (rows.shape[0] * g.shape[1])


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

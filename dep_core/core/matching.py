"""Matching in descriptor space: dissimilarity maps, normalisation, nearest neighbours.

docs/SPEC.md §3: stored and exported descriptors are always raw. For matching, the DEP family is
compared raw (its values are comparable across shapes) and HKS/WKS are z-scored per column with
statistics pooled over both shapes; ``--normalize none|zscore|minmax`` overrides.
"""
from __future__ import annotations

import numpy as np

from .errors import ParameterError
from .threads import one_blas_thread

NORMALIZATIONS = ("none", "zscore", "minmax")

_DEFAULTS = {"dep": "none", "onestep": "none", "agd": "none", "d": "none",
             "hks": "zscore", "wks": "zscore"}

#: A pooled column whose spread is below this share of its magnitude counts as constant.
_CONSTANT_RTOL = 1e-12


def _as_matrix(x, what: str) -> np.ndarray:
    a = np.asarray(x, dtype=np.float64)
    if a.ndim == 1:
        a = a[:, None]
    if a.ndim != 2:
        raise ParameterError(f"{what} must be an (N, D) array, got shape {a.shape}")
    if a.shape[0] == 0:
        raise ParameterError(f"{what} has no rows")
    if not np.isfinite(a).all():
        raise ParameterError(f"{what} has NaN or infinite values")
    return a


def _same_width(a: np.ndarray, b: np.ndarray, what_a: str, what_b: str) -> None:
    if a.shape[1] != b.shape[1]:
        raise ParameterError(f"{what_a} has {a.shape[1]} dimensions but {what_b} has "
                             f"{b.shape[1]}; descriptors must be computed the same way")


def default_normalization(kind: str) -> str:
    """The matching normalisation of a descriptor kind (docs/SPEC.md §3).

    Examples
    --------
    >>> default_normalization("dep"), default_normalization("wks")
    ('none', 'zscore')
    """
    try:
        return _DEFAULTS[kind]
    except KeyError:
        raise ParameterError(f"unknown descriptor {kind!r}; choose one of "
                             f"{tuple(_DEFAULTS)}") from None


def normalize_descriptors(desc_a, desc_b, method: str = "zscore"
                          ) -> tuple[np.ndarray, np.ndarray]:
    """Normalise two shapes' descriptors per column with statistics pooled over both.

    Parameters
    ----------
    desc_a : (Na, D) array
    desc_b : (Nb, D) array
    method : {'zscore', 'minmax', 'none'}
        'zscore': subtract the pooled mean, divide by the pooled standard deviation (ddof 0);
        'minmax': map the pooled [min, max] to [0, 1]; 'none': unchanged (float64 copies).
        A column that is constant over both shapes becomes 0 (never NaN).

    Returns
    -------
    (a, b) : float64 arrays of the input shapes

    Examples
    --------
    >>> a, b = normalize_descriptors([[0.0, 5.0], [2.0, 5.0]], [[4.0, 5.0]], "zscore")
    >>> np.round(np.vstack([a, b]), 4).tolist()
    [[-1.2247, 0.0], [0.0, 0.0], [1.2247, 0.0]]
    """
    if method not in NORMALIZATIONS:
        raise ParameterError(f"unknown normalisation {method!r}; choose one of "
                             f"{NORMALIZATIONS}")
    a = _as_matrix(desc_a, "the first descriptor").copy()
    b = _as_matrix(desc_b, "the second descriptor").copy()
    _same_width(a, b, "the first descriptor", "the second descriptor")
    if method == "none":
        return a, b
    pooled = np.vstack([a, b])
    lo, hi = pooled.min(axis=0), pooled.max(axis=0)
    magnitude = np.maximum(np.abs(lo), np.abs(hi))
    # A constant column (up to rounding) carries no information; dividing by its spread would
    # blow rounding noise up to O(1), so it is set to 0 instead.
    constant = (hi - lo) <= _CONSTANT_RTOL * magnitude
    if method == "zscore":
        shift = pooled.mean(axis=0)
        scale = pooled.std(axis=0)
    else:
        shift = lo
        scale = hi - lo
    scale = np.where(constant, 1.0, scale)
    for x in (a, b):
        x -= shift
        x /= scale
        x[:, constant] = 0.0
    return a, b


def dissimilarity(query, target) -> np.ndarray:
    """Euclidean distance from one descriptor to every row of another shape's, ``(N,)``.

    Parameters
    ----------
    query : (D,) array
        The descriptor of one vertex.
    target : (N, D) array

    Examples
    --------
    >>> dissimilarity([0.0, 0.0], [[3.0, 4.0], [0.0, 1.0]]).tolist()
    [5.0, 1.0]
    """
    q = np.asarray(query, dtype=np.float64).ravel()
    t = _as_matrix(target, "the target descriptor")
    if q.size != t.shape[1]:
        raise ParameterError(f"the query has {q.size} dimensions but the target descriptor "
                             f"has {t.shape[1]}")
    if not np.isfinite(q).all():
        raise ParameterError("the query descriptor has NaN or infinite values")
    diff = t - q
    return np.sqrt(np.einsum("ij,ij->i", diff, diff))


#: Up to this many dimensions the KD-tree is the fastest exact search; above, blocked products.
KDTREE_MAX_DIM = 24


#: Rows of the source per float32 product: 128 x 12,500 floats (6 MB) stay in the cache for
#: the argmin and runner-up passes that follow the product; 1024-row blocks (51 MB) did not, and
#: the search took 1.4x the CPU time on 12,508-vertex cats at 30-110 dimensions (measured).
NN_BLOCK = 128


def nearest_neighbours(desc_a, desc_b, k: int = 1, jobs: int = -1, block: int = NN_BLOCK
                       ) -> tuple[np.ndarray, np.ndarray]:
    """For every row of ``desc_a``, its exact nearest row(s) of ``desc_b`` (Euclidean).

    The project's one nearest-neighbour search: ``dep match``, the viewer, the evaluation and
    the functional maps' point-map conversions all call it.

    Up to :data:`KDTREE_MAX_DIM` dimensions (and for ``k > 1``) a KD-tree on ``desc_b``. Above,
    blocked float32 matrix products on centred data pick the candidates, and every row whose
    best float32 distance is not clearly ahead of the runner-up (within a bound on float32
    rounding) is decided again in float64 among its candidates, the lower index winning an
    exact tie: exact up to genuine ties, and 3-6x faster than the KD-tree at 100 dimensions.

    Parameters
    ----------
    desc_a : (Na, D) array
    desc_b : (Nb, D) array
    k : int
        Neighbours per row (clipped to Nb).
    jobs : int
        Worker threads of the KD-tree query or of the products' blocks (-1: all cores).
    block : int
        Rows of ``desc_a`` per matrix product (bounds the memory to ``block x Nb`` floats; the
        result does not depend on it).

    Returns
    -------
    indices : (Na,) int64, or (Na, k) for k > 1
        Nearest neighbours, closest first.
    distances : (Na,) float64, or (Na, k)
        Their Euclidean distances, computed in float64.

    Examples
    --------
    >>> idx, dist = nearest_neighbours([[0.0], [9.0]], [[10.0], [1.0]])
    >>> idx.tolist(), dist.tolist()
    ([1, 0], [1.0, 1.0])
    >>> rng = np.random.default_rng(0)
    >>> a, b = rng.normal(size=(50, 40)), rng.normal(size=(60, 40))
    >>> ref = np.argmin(((a[:, None] - b[None]) ** 2).sum(-1), axis=1)
    >>> bool((nearest_neighbours(a, b)[0] == ref).all())
    True
    """
    a = _as_matrix(desc_a, "the source descriptor")
    b = _as_matrix(desc_b, "the target descriptor")
    _same_width(a, b, "the source descriptor", "the target descriptor")
    if int(k) != k or k < 1:
        raise ParameterError(f"k must be an integer >= 1, got {k!r}")
    workers = -1 if jobs is None else int(jobs)
    if workers == 0 or workers < -1:
        raise ParameterError(f"jobs must be -1 (all cores) or >= 1, got {jobs!r}")
    if k == 1 and a.shape[1] > KDTREE_MAX_DIM:
        idx = _nearest_by_products(a, b, int(block), workers)
        diff = a - b[idx]
        return idx, np.sqrt(np.einsum("ij,ij->i", diff, diff))
    from scipy.spatial import cKDTree

    tree = cKDTree(b)
    # A list of ranks keeps the (Na, k) shape even when k is clipped down to 1.
    ranks = 1 if k == 1 else list(range(1, min(int(k), b.shape[0]) + 1))
    dist, idx = tree.query(a, k=ranks, workers=workers)
    return np.asarray(idx, dtype=np.int64), np.asarray(dist, dtype=np.float64)


def _nearest_by_products(a: np.ndarray, b: np.ndarray, block: int, workers: int = -1
                         ) -> np.ndarray:
    """Exact nearest row of ``b`` for every row of ``a`` by float32 products, float64 checks.

    The blocks are shared among ``workers`` threads (-1: all cores), each product on one BLAS
    thread: with BLAS's own threads, small products busy-wait for each other, and on a loaded
    2-core machine the search took 1.6x the CPU time (measured at 12,508 vertices). Each row's
    answer depends only on its block, so the threads change nothing in the result.
    """
    import os
    from concurrent.futures import ThreadPoolExecutor


    centre = b.mean(axis=0)
    a0, b0 = a - centre, b - centre
    b32 = b0.astype(np.float32)
    bn = np.einsum("ij,ij->i", b32, b32)
    # [-2a, 1] . [b, ||b||^2] = ||b||^2 - 2 a.b in one product: no pass adding ||b||^2
    a32 = np.hstack([-2.0 * a0, np.ones((a0.shape[0], 1))]).astype(np.float32)
    b32t = np.ascontiguousarray(np.hstack([b32, bn[:, None]]).T)
    an = np.einsum("ij,ij->i", a0, a0)
    bmax = float(np.sqrt(np.einsum("ij,ij->i", b0, b0).max()))
    eps = float(np.finfo(np.float32).eps)
    dim = a.shape[1] + 1                    # terms of each product
    out = np.empty(a.shape[0], dtype=np.int64)
    block = max(1, block)

    def one_block(start: int) -> None:
        rows = slice(start, start + block)
        d = a32[rows] @ b32t
        best = d.argmin(axis=1)
        r = np.arange(d.shape[0])
        dmin = d[r, best]
        # |computed - exact| of ||b||^2 - 2 a.b: rounding errors of a dot product grow like
        # sqrt(dim) eps (|a||b| + |b|^2) in practice (measured on FAUST HKS/DEP100: 10x and 5x
        # below this tolerance); any column that close to the best could be the true nearest
        tol = 8.0 * np.sqrt(dim) * eps * (np.sqrt(an[rows]) * bmax + bmax * bmax) + 1e-30
        d[r, best] = np.inf                 # the runner-up decides whether a row is clear
        amb = np.flatnonzero(d.min(axis=1) <= dmin + tol)
        out[rows] = best
        if amb.size:
            d[amb, best[amb]] = dmin[amb]
            rr, cc = np.nonzero(d[amb] <= (dmin[amb] + tol[amb])[:, None])
            diff = b0[cc] - a0[start + amb[rr]]
            dd = np.einsum("ij,ij->i", diff, diff)
            order = np.lexsort((cc, dd, rr))          # by row, then distance, then index
            first = order[np.r_[True, rr[order][1:] != rr[order][:-1]]]
            out[start + amb[rr[first]]] = cc[first]

    starts = range(0, a.shape[0], block)
    threads = min(len(starts), (os.cpu_count() or 1) if workers == -1 else workers)
    with one_blas_thread():
        if threads > 1:
            with ThreadPoolExecutor(threads) as pool:
                list(pool.map(one_block, starts))
        else:
            for start in starts:
                one_block(start)
    return out

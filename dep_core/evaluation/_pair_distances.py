"""The evaluation's one compiled loop: descriptor-space distances of chosen pairs.

Each row's distances are summed by one thread in a fixed order, so the AUC's distances are the
same bits whatever the thread count or the process (the sequential run, a Dask worker): a
matrix product's sums would depend on how BLAS splits the work between its threads.
"""
from __future__ import annotations

import numpy as np
from numba import njit, prange


@njit(cache=True, nogil=True, parallel=True)
def _pair_distances(xa, xb, cols, out):
    n_rows, n_cols = cols.shape
    dim = xa.shape[1]
    for i in prange(n_rows):
        for j in range(n_cols):
            y = cols[i, j]
            acc = 0.0
            for k in range(dim):
                t = xa[i, k] - xb[y, k]
                acc += t * t
            out[i, j] = np.sqrt(acc)


def pair_distances(xa: np.ndarray, xb: np.ndarray, cols: np.ndarray) -> np.ndarray:
    """``out[i, j] = ||xa[i] - xb[cols[i, j]]||`` (float64, summed in order over the columns).

    Examples
    --------
    >>> pair_distances(np.array([[0.0, 0.0]]), np.array([[3.0, 4.0], [1.0, 0.0]]),
    ...                np.array([[0, 1, 0]])).tolist()
    [[5.0, 1.0, 5.0]]
    """
    xa = np.ascontiguousarray(xa, dtype=np.float64)
    xb = np.ascontiguousarray(xb, dtype=np.float64)
    cols = np.ascontiguousarray(cols, dtype=np.int64)
    out = np.empty(cols.shape, dtype=np.float64)
    _pair_distances(xa, xb, cols, out)
    return out

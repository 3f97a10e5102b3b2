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

"""The BLAS thread limit the numerical kernels share.

Several stages run many small BLAS / LAPACK calls (ARPACK's, L-BFGS-B's, small least squares)
or run their own threads over BLAS calls (the exact nearest-neighbour search): there, BLAS's
own threads only contend on a small shared machine, and a dense ``eigh`` sums in another
order on another thread count. Each caller says why it wants one thread; this is how.
"""
from __future__ import annotations

from contextlib import AbstractContextManager


def one_blas_thread() -> AbstractContextManager:
    """A context in which BLAS and LAPACK run on one thread (``threadpoolctl``).

    Examples
    --------
    >>> import numpy as np
    >>> with one_blas_thread():
    ...     float(np.ones((2, 2)) @ np.ones(2) @ np.ones(2))
    4.0
    """
    from threadpoolctl import threadpool_limits

    return threadpool_limits(limits=1, user_api="blas")

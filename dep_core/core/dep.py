"""The Discrete Time Evolution Process (Melzi et al. 2018, Sections 3 and 5, Algorithm 1).

Definitions (docs/SPEC.md §1). With normalised geodesics Ĝ = G / diam (diam = the largest finite
distance) and barycentric areas Ω:

* relation at scale δ:  D_δ(i, j) = 1 − Ĝ(i, j) if Ĝ(i, j) ≤ δ, else 0   (D_δ(i, i) = 1)
* process operator:     A_δ = D_δ Ω
* regularisation:       r_δ = c / ρ(A_δ),  ρ = spectral radius
* score:                v_δ solves (I − r_δ A_δ) v = f0;   DEP(i) = [v_δ1(i), …, v_δQ(i)]

This module holds the dense float64 *reference* (:func:`dep_reference`: a dense eigenvalue and a
dense solve per scale, used by the tests), the fast solver used everywhere else
(:func:`dep_descriptor`), the ablations of Section 7.5 and the score operator Š = (I − rA)⁻¹.
"""
from __future__ import annotations

from collections.abc import Callable, Sequence

import numpy as np
import scipy.sparse.linalg as spla

from ._lanczos import MAX_STEPS  # noqa: F401 (a default of the solver, kept here)
from ._lanczos import lanczos_group as _lanczos_group
from ._perron import CERTIFY_TOL
from .errors import ParameterError

#: The 16 scales under Fig. 3 of the paper (DEP16).
PAPER_SCALES: tuple[float, ...] = (
    1 / 100, 1 / 50, 1 / 40, 3 / 100, 1 / 25, 1 / 20, 7 / 100, 3 / 40,
    2 / 25, 9 / 100, 1 / 10, 3 / 20, 7 / 20, 11 / 20, 8 / 10, 1.0,
)

#: The regularisation c of r = c / ρ(D Ω) (paper Section 5; docs/SPEC.md §1.6).
DEFAULT_C = 0.1


def uniform_scales(q: int) -> tuple[float, ...]:
    """δ_k = k / Q for k = 1…Q (``--num-scales Q``; Q = 100 gives DEP100)."""
    if int(q) != q or q < 1:
        raise ParameterError(f"the number of scales must be a positive integer, got {q!r}")
    q = int(q)
    return tuple(k / q for k in range(1, q + 1))


def chosen_scales(scales: Sequence[float] | None = None,
                  num_scales: int | None = None) -> tuple[float, ...]:
    """The scales δ a user chose: δ_k = k/Q for ``num_scales`` Q (> 0), else ``scales``, else
    the paper's 16 (docs/SPEC.md §5: ``dep compute --num-scales Q`` / ``--scales``; the
    viewer's parameters follow the same rule). Checking them is :class:`DescriptorSpec`'s.

    Examples
    --------
    >>> chosen_scales(num_scales=4)
    (0.25, 0.5, 0.75, 1.0)
    >>> chosen_scales((0.5, 0.1))
    (0.5, 0.1)
    >>> chosen_scales() == PAPER_SCALES and chosen_scales((), 0) == PAPER_SCALES
    True
    """
    if num_scales:
        return uniform_scales(num_scales)
    if scales:
        return tuple(float(s) for s in scales)
    return PAPER_SCALES


def validate_scales(scales: Sequence[float]) -> tuple[float, ...]:
    """Check that every δ lies in (0, 1]; keep the caller's order."""
    out = tuple(float(s) for s in scales)
    if not out:
        raise ParameterError("at least one scale is needed")
    for s in out:
        if not (0.0 < s <= 1.0):
            raise ParameterError(f"scales must lie in (0, 1], got {s!r}")
    return out


def validate_c(c: float) -> float:
    c = float(c)
    if not (0.0 < c < 1.0):
        raise ParameterError(f"c must lie in (0, 1), got {c!r}")
    return c


def finite_diameter(distances: np.ndarray) -> float:
    """The largest finite entry of a distance matrix (the mesh diameter of docs/SPEC.md §1)."""
    from ._dep_kernels import finite_max

    d = float(finite_max(distances))
    if not d > 0.0:
        raise ParameterError("the distance matrix has no positive finite entry (diameter 0)")
    return d


def _check_inputs(distances, areas, f0):
    g = np.asarray(distances)
    if g.ndim != 2 or g.shape[0] != g.shape[1]:
        raise ParameterError(f"distances must be a square matrix, got shape {g.shape}")
    n = g.shape[0]
    w = np.asarray(areas, dtype=np.float64)
    if w.shape != (n,):
        raise ParameterError(f"areas must have shape ({n},), got {w.shape}")
    if (w < 0).any() or not np.isfinite(w).all():
        raise ParameterError("areas must be finite and non-negative")
    if f0 is None:
        f = np.ones(n)
    else:
        f = np.asarray(f0, dtype=np.float64)
        if f.shape != (n,):
            raise ParameterError(f"f0 must have shape ({n},), got {f.shape}")
        if not np.isfinite(f).all():
            raise ParameterError("f0 must be finite")
    return g, w, f


#: Ĝ ≤ δ is tested as G ≤ δ·diam·(1 + BALL_SLACK·eps64): a pair at exactly δ (a regular
#: grid has many) is inside whatever the float64 rounding of G / diam, in every code path
#: alike. The float32 path compares its float32 distances with this threshold rounded to
#: float32, so it differs from the float64 reference only for pairs within an ulp of it.
BALL_SLACK = 4


def ball_threshold(delta, diameter: float, dtype=np.float64):
    """The raw-distance threshold of the ball Ĝ ≤ δ (inclusive, robust to rounding).

    ``dtype`` is accepted for the callers' symmetry; the slack is always float64's, so a
    float32 path does not widen the ball beyond rounding."""
    return np.asarray(delta, dtype=np.float64) * diameter * (
        1.0 + BALL_SLACK * np.finfo(np.float64).eps)


def relation_matrix(normalized: np.ndarray, delta: float) -> np.ndarray:
    """Dense D_δ from normalised distances Ĝ (float64; reference and small meshes only)."""
    g = np.asarray(normalized, dtype=np.float64)
    d = np.where(g <= ball_threshold(delta, 1.0), 1.0 - g, 0.0)
    np.fill_diagonal(d, 1.0)
    return d


def solve_relation_dense(relation: np.ndarray, areas: np.ndarray, c: float,
                         f0: np.ndarray) -> np.ndarray:
    """v = (I − r D Ω)⁻¹ f0 with r = c / ρ(D Ω), all dense float64 (the reference solver)."""
    sq = np.sqrt(areas)
    s = sq[:, None] * relation * sq[None, :]
    s = 0.5 * (s + s.T)
    rho = float(np.linalg.eigvalsh(s)[-1])
    if not rho > 0.0:
        return f0.copy()
    r = c / rho
    a = relation * areas[None, :]
    return np.linalg.solve(np.eye(len(areas)) - r * a, f0)


def dep_reference(distances, areas, scales: Sequence[float] = PAPER_SCALES,
                  c: float = DEFAULT_C, f0=None) -> np.ndarray:
    """Dense float64 DEP, literally Algorithm 1 (an eigenvalue and a solve per scale).

    O(N³) per scale: for tests and small meshes only.
    """
    g, w, f = _check_inputs(distances, areas, f0)
    scales = validate_scales(scales)
    c = validate_c(c)
    g = np.asarray(g, dtype=np.float64)
    diam = finite_diameter(g)
    gn = g / diam
    out = np.empty((g.shape[0], len(scales)))
    for q, delta in enumerate(scales):
        rel = np.where(g <= ball_threshold(delta, diam), 1.0 - gn, 0.0)
        np.fill_diagonal(rel, 1.0)
        out[:, q] = solve_relation_dense(rel, w, c, f)
    return out


# --- the fast solver ------------------------------------------------------------------------
#
# Each scale is solved on the symmetric form S_δ = Ω^½ D_δ Ω^½ (same spectrum as A_δ = D_δ Ω).
# A Lanczos run started from b = Ω^½ e gives ρ (its largest Ritz value) and, in the same Krylov
# space, w = (I − r S_δ)⁻¹ b; then v = e + r D_δ Ω^½ w without ever dividing by Ω, so zero-area
# vertices stay finite. With ρ(rA) = c the system is very well conditioned: the dense (large δ)
# scales converge in a handful of steps. Scales are solved in lockstep so that one pass over the
# distance matrix feeds them all (dense scales) or one pass over a distance-sorted sparse copy
# (the small scales, whose balls hold few pairs and whose ρ needs more steps).

#: a scale whose ball holds at most this fraction of the pairs is solved on the sparse copy
SPARSE_FRACTION = 0.12


class _Exclusions:
    """Pairs (i, j) that a group's float32 ball test keeps at scale k but that lie outside the
    float64 ball (see :class:`_TieSearch`): their terms are taken back out of each product.
    ``weight`` is the relation value the product kernel used for the pair."""

    def __init__(self, k, i, j, weight, width):
        self.k, self.i, self.j, self.weight = k, i, j, weight
        self.width = width

    def apply(self, y, x, active):
        """y[a] -= weight * x[a, j] at row i, for the pairs of the active scales (y, x in the
        order of ``active``)."""
        pos = np.full(self.width, -1, dtype=np.int64)
        pos[active] = np.arange(len(active))
        a = pos[self.k]
        sel = a >= 0
        a = a[sel]
        np.subtract.at(y, (a, self.i[sel]),
                       self.weight[sel] * x[a, self.j[sel]].astype(np.float64))


class _DenseProduct:
    """x (W, N) -> D_δ x for a group of dense scales, one pass over G."""

    def __init__(self, g, inv_diam, thr_abs, float64, exclude=None, blocked=False):
        from . import _dep_kernels

        self.g = g
        self.dtype = np.float64 if float64 else np.float32
        assert g.dtype == self.dtype
        self.inv_diam = np.array([inv_diam], dtype=self.dtype)
        self.thr = np.asarray(thr_abs, dtype=self.dtype)
        # float32 DEP: float64 sums across blocks of columns (the score operator keeps the
        # plain float32 sums), through self._blocked, chosen per call: a bound method kept on
        # self would be a reference cycle, and G would outlive the product until a GC pass
        self._f = _dep_kernels.masked_product
        if blocked and not float64:
            n = g.shape[0]
            self._block_min = np.empty((n // 4, n // _dep_kernels.SUM_BLOCK + 1), dtype=g.dtype)
            self._filled = False
            self._f = None
        self.width = len(self.thr)
        self.exclude = None
        if exclude is not None and len(exclude[0]):
            k, i, j = exclude  # the kernel's weight: 1 − G·(1/diam) in the matrix's dtype
            wgt = (self.dtype(1) - g[i, j] * self.inv_diam[0]).astype(np.float64)
            self.exclude = _Exclusions(k, i, j, wgt, self.width)

    def _blocked(self, g, inv_diam, thr, x, y):
        from . import _dep_kernels

        _dep_kernels.masked_product_blocked(g, inv_diam, thr, x, y, self._block_min,
                                            not self._filled)
        self._filled = True

    def __call__(self, x, active):
        thr = np.ascontiguousarray(self.thr[active])
        xx = np.ascontiguousarray(x, dtype=self.dtype)
        y = np.empty((len(thr), self.g.shape[0]), dtype=np.float64)
        (self._f or self._blocked)(self.g, self.inv_diam, thr, xx, y)
        if self.exclude is not None:
            self.exclude.apply(y, xx, active)
        return y


class _SparseProduct:
    """x (W, N) -> D_δ x for the small scales, on a copy of the near pairs grouped by shell."""

    def __init__(self, g, inv_diam, thr_abs, tie_search=None):
        from . import _dep_kernels

        thr_abs = np.ascontiguousarray(thr_abs, dtype=np.float64)  # ascending
        # (N, Q): pairs per scale shell; on the way, the tie counts of _tie_search's rows
        ties, other, per_step, step = tie_search or (np.zeros(0, dtype=np.int64),
                                                     np.zeros(0, dtype=np.float32), 0.0, 0.0)
        counts = _dep_kernels.count_buckets(g, thr_abs, ties, other, per_step, step)
        n = g.shape[0]
        row_len = counts.sum(axis=1)
        self.indptr = np.zeros(n + 1, dtype=np.int64)
        np.cumsum(row_len, out=self.indptr[1:])
        starts = self.indptr[:-1, None] + np.cumsum(counts, axis=1) - counts
        self.ends = np.ascontiguousarray((starts + counts).T)  # (Q, N): prefix end per scale
        nnz = int(self.indptr[-1])
        self.cols = np.empty(nnz, dtype=np.int32)
        self.weights = np.empty(nnz, dtype=np.float64)
        _dep_kernels.fill_buckets(g, thr_abs, inv_diam, np.ascontiguousarray(starts), self.cols,
                              self.weights)
        self._f = _dep_kernels.prefix_product
        self.width = len(thr_abs)
        self.exclude = None
        self._g, self._inv_diam = g, inv_diam

    def exclude_pairs(self, exclude):
        """Take the pairs (k, i, j) back out of scale k's products."""
        k, i, j = exclude
        if len(k):
            wgt = 1.0 - self._g[i, j].astype(np.float64) * self._inv_diam  # fill_buckets'
            self.exclude = _Exclusions(k, i, j, wgt, self.width)

    def __call__(self, x, active):
        ends = np.ascontiguousarray(self.ends[active])
        y = np.empty((len(active), len(self.indptr) - 1), dtype=np.float64)
        xx = np.ascontiguousarray(x)
        self._f(self.indptr, ends, self.cols, self.weights, xx, y)
        if self.exclude is not None:
            self.exclude.apply(y, xx, active)
        return y


#: scales on a grid k / L with L up to this use the fast tie filter (see _dep_kernels)
_GRID_MAX = 2000
#: float64 distances are asked for this many rows' ties at a time (cancel is checked between)
_EXACT_ROWS = 512


def _grid_step(scales) -> int:
    """The smallest L <= _GRID_MAX with every δ = k / L (to 1e-12), or 0 if there is none."""
    s = np.asarray(scales, dtype=np.float64)
    lv = np.arange(1, _GRID_MAX + 1, dtype=np.float64)[:, None]
    k = np.rint(s[None, :] * lv)
    ok = np.all((k >= 1) & (np.abs(s[None, :] * lv - k) <= 1e-12 * k), axis=1)
    return int(np.argmax(ok)) + 1 if ok.any() else 0


class _TieSearch:
    """Where the float32 ball test G32 <= T32 may be wrong, and the pairs it keeps wrongly.

    T32 is the float32 nearest to the float64 threshold T. Rounding is monotone, so the test
    is exact except for an entry with G32 == T32, whose float64 distance may lie on either side
    of T (a rare pair; but at a small scale, where the leading eigenvector is concentrated, one
    such pair can move ρ and with it the whole column by more than 1e-6). Those entries are
    counted per row in one pass over G (count_buckets' if there are sparse scales, else one of
    their own), listed, and settled by their float64 values ``exact_distances(i, j)``; a value
    that does not round to the float32 entry is not its original and is ignored.
    """

    def __init__(self, g, uniq, thr_abs, diam, sparse):
        self.g, self.uniq, self.thr_abs, self.diam = g, uniq, thr_abs, diam
        self.thr32 = thr_abs.astype(np.float32)
        self.counts = np.zeros(g.shape[0], dtype=np.int64)
        dense = ~sparse
        self.other = np.unique(self.thr32[dense])  # the sparse ones come with the buckets
        big = _grid_step(uniq[dense]) if dense.any() else 0
        self.per_step, self.step = (big / diam, diam / big) if big else (0.0, 0.0)

    def bucket_args(self):
        """count_buckets' arguments to fill ``counts`` on its pass."""
        return self.counts, self.other, self.per_step, self.step

    def count_alone(self):
        from . import _dep_kernels

        self.counts[:] = _dep_kernels.threshold_tie_counts(self.g, self.other, self.per_step,
                                                       self.step)

    def exclusions(self, exact_distances, rep):
        """(q, i, j): the pairs kept at scale q (an index into uniq) that lie outside it."""
        from . import _dep_kernels

        g, counts, thr32 = self.g, self.counts, self.thr32
        empty = (np.zeros(0, dtype=np.int64),) * 3
        rows = np.flatnonzero(counts)
        if rows.size == 0:
            return empty
        offsets = np.zeros(rows.size + 1, dtype=np.int64)
        np.cumsum(counts[rows], out=offsets[1:])
        cols = np.empty(int(offsets[-1]), dtype=np.int64)
        big = _grid_step(self.uniq)
        per_step, step = (big / self.diam, self.diam / big) if big else (0.0, 0.0)
        _dep_kernels.threshold_ties(g, rows, offsets, np.unique(thr32), per_step, step, cols)
        ii = np.repeat(rows, counts[rows])
        x = g[ii, cols]
        exact = np.empty(len(ii), dtype=np.float64)
        for a in range(0, rows.size, _EXACT_ROWS):  # chunks: responsive to cancel
            rep.check()
            k0, k1 = offsets[a], offsets[min(a + _EXACT_ROWS, rows.size)]
            exact[k0:k1] = exact_distances(ii[k0:k1], cols[k0:k1])
        own = exact.astype(np.float32) == x
        lo = np.searchsorted(thr32, x, side="left")  # the scales whose T32 is x: lo..hi-1
        hi = np.searchsorted(thr32, x, side="right")
        out = [], [], []
        for q in range(len(self.uniq)):  # usually one scale per entry
            sel = own & (lo <= q) & (q < hi) & (exact > self.thr_abs[q])
            for part, v in zip(out, (np.full(int(sel.sum()), q), ii[sel], cols[sel])):
                part.append(v)
        return tuple(np.concatenate(p).astype(np.int64) for p in out)


def _exact_diameter(g, exact_distances):
    """The float64 diameter from float32 distances and their float64 values: the largest
    finite float64 distance is among the entries at the float32 maximum (rounding is
    monotone)."""
    from . import _dep_kernels

    row_max = _dep_kernels.finite_row_max(g)
    top = float(row_max.max()) if row_max.size else 0.0
    if not top > 0.0:
        raise ParameterError("the distance matrix has no positive finite entry (diameter 0)")
    rows = np.flatnonzero(row_max == top)
    a, j = np.nonzero(g[rows] == np.float32(top))
    i = rows[a]
    exact = np.asarray(exact_distances(i, j), dtype=np.float64)
    if not (exact.astype(np.float32) == np.float32(top)).all():
        return top
    return float(exact.max())


def solve_groups(groups, uniq, scales, w, f, c, float64, generic_f0, rep, on_column):
    """The DEP columns (N, Q) from groups ``(idx, product, cost)`` of the distinct scales
    ``uniq`` (``idx`` into it; ``product(x, active)`` gives D_δ x for the group's scales, as
    :class:`_DenseProduct`), each group solved in lockstep by :func:`_lanczos_group`.
    ``cost`` shares out the progress range; ``generic_f0``: ``f`` is not all ones."""
    columns_of = {float(s): [q for q, t in enumerate(scales) if t == s] for s in uniq}
    out = np.empty((len(w), len(scales)))
    tol_rho, tol_solve = (1e-13, 1e-13) if float64 else (1e-7, 1e-9)
    sqrt_w = np.sqrt(w)
    b_rho = sqrt_w.copy()  # Ω^½ e: a positive start, whatever f0 is
    total = sum(cost for _, _, cost in groups)
    start = 0.0
    for idx, product, cost in groups:
        sub = rep.sub(start / total, (start + cost) / total)
        start += cost
        r_of = np.zeros(len(idx))

        def finish(k, r, image, idx=idx, r_of=r_of):
            r_of[k] = r
            if generic_f0:
                return
            v = f + r * image
            for q in columns_of[float(uniq[idx[k]])]:
                out[:, q] = v
                if on_column is not None:
                    on_column(q, v)

        _lanczos_group(product, sqrt_w, b_rho, c, None, tol_rho, tol_solve,
                       sub.sub(0.0, 0.5 if generic_f0 else 1.0), finish,
                       tol_cert=CERTIFY_TOL[float64])
        if generic_f0:
            def finish_f0(k, r, image, idx=idx):
                v = f + r * image
                for q in columns_of[float(uniq[idx[k]])]:
                    out[:, q] = v
                    if on_column is not None:
                        on_column(q, v)

            _lanczos_group(product, sqrt_w, sqrt_w * f, c, r_of, tol_rho, tol_solve,
                           sub.sub(0.5, 1.0), finish_f0)
    return out


def dep_descriptor(distances, areas, scales: Sequence[float] = PAPER_SCALES,
                   c: float = DEFAULT_C, f0=None, *, diameter: float | None = None,
                   float64: bool | None = None, jobs: int | None = None,
                   progress=None, cancel=None,
                   on_column: Callable[[int, np.ndarray], None] | None = None,
                   exact_distances: Callable[[np.ndarray, np.ndarray], np.ndarray] | None = None) -> np.ndarray:
    """The DEP descriptor of every vertex at every scale (Algorithm 1), fast.

    Parameters
    ----------
    distances : (N, N) array
        Raw geodesic distances (float32 or float64), ``inf`` between components. Any other
        symmetric non-negative distance-like relation works too (Section 7.5: diffusion
        distances, distances between another descriptor's values).
    areas : (N,) array
        Barycentric cell areas Ω.
    scales : sequence of float
        δ values in (0, 1] (any order; columns follow it).
    c : float
        r_δ = c / ρ(A_δ), c in (0, 1).
    f0 : (N,) array, optional
        Initial state (default all ones, the paper's e).
    diameter : float, optional
        Normalising diameter (default: the largest finite distance).
    float64 : bool, optional
        Products in float64 (default: float64 iff ``distances`` is float64). Reaches 1e-8 of
        :func:`dep_reference`; float32 reaches 1e-6.
    jobs : int, optional
        Threads for the products (default: all cores).
    progress, cancel : callables, optional
        ``progress(fraction, stage)``; ``cancel()`` True raises :class:`Cancelled`.
    on_column : callable, optional
        ``on_column(q, values)`` as soon as column q is final.
    exact_distances : callable, optional
        For float32 ``distances`` rounded from float64 ones: ``exact_distances(i, j)``
        returns the float64 entries (i[k], j[k]) (:func:`dep_core.geodesics.exact_distances`
        recomputes them for Dijkstra). The float32 path then asks for the few entries whose
        float32 value is a ball threshold's, so that its balls are exactly the float64 ones,
        and (without ``diameter``) for those at the float32 maximum, for the float64
        diameter. Float64 ``distances`` in the float32 mode are their own. Without it a pair
        within a float32 rounding of δ·diam may fall on the wrong side of the ball.

    Returns
    -------
    (N, Q) float64 array; column q is v_δq.

    Examples
    --------
    >>> import numpy as np
    >>> g = np.array([[0., 1., 2.], [1., 0., 1.], [2., 1., 0.]])
    >>> v = dep_descriptor(g, np.ones(3), scales=[0.5, 1.0])
    >>> bool(np.allclose(v, dep_reference(g, np.ones(3), scales=[0.5, 1.0])))
    True
    """
    import numba

    from .progress import Reporter

    g, w, f = _check_inputs(distances, areas, f0)
    scales = validate_scales(scales)
    c = validate_c(c)
    if float64 is None:
        float64 = g.dtype == np.float64
    if diameter is None and g.dtype == np.float64:
        diameter = finite_diameter(g)  # before any rounding to float32
    if not float64 and g.dtype == np.float64 and exact_distances is None:
        g_in = g
        exact_distances = lambda i, j: g_in[i, j]  # noqa: E731 (its own float64 original)
    if float64 and g.dtype != np.float64:
        g = g.astype(np.float64)
    if not float64 and g.dtype != np.float32:
        g = g.astype(np.float32)
    g = np.ascontiguousarray(g)
    n = g.shape[0]
    rep = Reporter(progress, cancel)
    if float64:
        exact_distances = None  # float64 balls are exact already
    if diameter is not None:
        diam = float(diameter)
    elif exact_distances is not None:
        diam = _exact_diameter(g, exact_distances)
    else:
        diam = finite_diameter(g)
    inv_diam = 1.0 / diam
    uniq = np.unique(np.asarray(scales))
    # thresholds on raw distances; the tiny relative slack keeps a pair at exactly δ·diam
    # (inclusive) in, whatever the rounding of G / diam. The float32 path tests G32 <= T32,
    # T32 = the float32 nearest to T, in the dense and the sparse part alike.
    thr_abs = ball_threshold(uniq, diam, g.dtype)
    thr_use = thr_abs if float64 else thr_abs.astype(np.float32).astype(np.float64)
    rows = np.linspace(0, n - 1, min(n, 256)).astype(np.int64)
    from . import _dep_kernels

    old_threads = numba.get_num_threads()
    if jobs is not None:
        numba.set_num_threads(max(1, min(int(jobs), numba.config.NUMBA_NUM_THREADS)))
    try:
        frac = _dep_kernels.sample_fractions(g, rows, thr_abs)
        sparse = frac <= SPARSE_FRACTION
        search = (_TieSearch(g, uniq, thr_abs, diam, sparse)
                  if exact_distances is not None else None)
        groups = []
        if sparse.any():
            idx = np.flatnonzero(sparse)
            groups.append((idx, _SparseProduct(g, inv_diam, thr_use[idx],
                                               search and search.bucket_args()),
                           float(frac[idx].sum())))
        elif search is not None:
            search.count_alone()
        ties = search.exclusions(exact_distances, rep) if search is not None else None

        def excluded(idx):  # the tie pairs of the scales idx, scale numbered within idx
            local = np.full(len(uniq), -1, dtype=np.int64)
            local[idx] = np.arange(len(idx))
            k = local[ties[0]]
            sel = k >= 0
            return k[sel], ties[1][sel], ties[2][sel]

        if ties is not None and sparse.any():
            groups[0][1].exclude_pairs(excluded(groups[0][0]))
        if (~sparse).any():
            idx = np.flatnonzero(~sparse)
            groups.append((idx, _DenseProduct(g, inv_diam, thr_use[idx], float64,
                                              None if ties is None else excluded(idx),
                                              blocked=True),
                           float(len(idx))))
        out = solve_groups(groups, uniq, scales, w, f, c, float64,
                           f0 is not None and not np.all(f == 1.0), rep, on_column)
    finally:
        numba.set_num_threads(old_threads)
    return out


# --- ablations of Section 7.5 (docs/SPEC.md §1) -------------------------------------------------

def _masked_sums(distances, areas, scales, x_of_w, progress=None, diameter=None):
    from . import _dep_kernels
    from .progress import Reporter

    g, w, _ = _check_inputs(distances, areas, None)
    scales = validate_scales(scales)
    diam = float(diameter) if diameter is not None else finite_diameter(g)
    g = np.ascontiguousarray(g)
    thr = ball_threshold(scales, diam, g.dtype)
    n = g.shape[0]
    ys = [np.empty((len(scales), n)) for _ in range(3)]
    x = np.ascontiguousarray(x_of_w(w), dtype=np.float64)
    Reporter(progress)(0.0, "ablation")
    _dep_kernels.masked_sums(g, 1.0 / diam, thr, x, *ys)
    Reporter(progress)(1.0, "ablation")
    return [y.T.copy() for y in ys]


def one_step(distances, areas, scales: Sequence[float] = PAPER_SCALES, progress=None,
             diameter=None):
    """1-step score A_δ e = D_δ Ω e per scale: (N, Q)."""
    return _masked_sums(distances, areas, scales, lambda w: w, progress, diameter)[0]


def raw_d(distances, areas, scales: Sequence[float] = PAPER_SCALES, progress=None,
          diameter=None):
    """D_δ e per scale (no areas): (N, Q). ``areas`` is only checked for shape."""
    return _masked_sums(distances, areas, scales, lambda w: np.ones_like(w), progress,
                        diameter)[0]


def agd(distances, areas, scales: Sequence[float] = PAPER_SCALES, progress=None,
        diameter=None):
    """Average geodesic distance in the ball: Σ Ω_j Ĝ(i,j) / Σ Ω_j over Ĝ(i,j) ≤ δ: (N, Q)."""
    _, dist, mass = _masked_sums(distances, areas, scales, lambda w: w, progress, diameter)
    with np.errstate(invalid="ignore", divide="ignore"):
        out = np.where(mass > 0, dist / np.where(mass > 0, mass, 1.0), 0.0)
    return out


# --- the score operator Š = (I − r A)⁻¹ (Eq. 13/14), never formed ---------------------------

class ScoreOperator(spla.LinearOperator):
    """Š_δ = (I − r_δ A_δ)⁻¹ as a :class:`scipy.sparse.linalg.LinearOperator`.

    ``Š @ f`` solves (I − r A) v = f through the symmetric form (conjugate gradients on
    I − r S, whose eigenvalues lie in [1 − c, 1 + c]), so a product costs a few passes over the
    distance matrix. Functional maps use it as a commutativity operator (paper Section 7.2).
    """

    def __init__(self, distances, areas, delta: float = 1.0, c: float = DEFAULT_C,
                 tol: float = 1e-10):
        g, w, _ = _check_inputs(distances, areas, None)
        validate_scales([delta])
        self.c = validate_c(c)
        float64 = g.dtype == np.float64
        # float32 distances are used as they are: astype would copy the N x N matrix (0.7 s and
        # 0.6 GB at 12,500 vertices) for the same values
        self.g = np.ascontiguousarray(g if float64 else g.astype(np.float32, copy=False))
        diam = finite_diameter(self.g)
        thr = np.atleast_1d(ball_threshold(delta, diam, self.g.dtype))
        self._product = _DenseProduct(self.g, 1.0 / diam, thr, float64)
        self.sqrt_w = np.sqrt(w)
        self.tol = tol
        self.delta = float(delta)
        self.rho = self._spectral_radius()
        self.r = self.c / self.rho if self.rho > 0 else 0.0
        n = g.shape[0]
        super().__init__(dtype=np.float64, shape=(n, n))

    def _spectral_radius(self) -> float:
        rho = [0.0]

        def keep(k, r, image):
            rho[0] = self.c / r if r > 0 else 0.0

        from .progress import Reporter

        _lanczos_group(self._product, self.sqrt_w, self.sqrt_w.copy(), self.c, None,
                       1e-12, 1e-12, Reporter(), keep,
                       tol_cert=CERTIFY_TOL[self.g.dtype == np.float64])
        return rho[0]

    def _d(self, x):  # D_δ x for a block x (W, N)
        return self._product(x, np.zeros(x.shape[0], dtype=np.int64))

    def _matmat(self, f):
        # v = f + r D Ω^½ w with (I − r S) w = Ω^½ f: no division by Ω
        f = np.asarray(f, dtype=np.float64).reshape(self.shape[0], -1).T  # (W, N)
        w = _cg_symmetric(self, f * self.sqrt_w)
        return (f + self.r * self._d(w * self.sqrt_w)).T

    def _matvec(self, f):
        return self._matmat(np.asarray(f).reshape(-1, 1))[:, 0]

    def _adjoint(self):
        return _ScoreAdjoint(self)


class _ScoreAdjoint(spla.LinearOperator):
    """Šᵀ = (I − r Ω D)⁻¹ = Ω Š Ω⁻¹ … computed as Ω^½-symmetric solves without dividing."""

    def __init__(self, op: ScoreOperator):
        self.op = op
        super().__init__(dtype=np.float64, shape=op.shape)

    def _matmat(self, f):
        # (I − r Ω D) u = f  ⇔  u = f + r Ω D u; with u = f + Ω^½ z: (I − r S) z = r Ω^½ D f
        op = self.op
        f = np.asarray(f, dtype=np.float64).reshape(op.shape[0], -1).T
        s = op.sqrt_w
        rhs = op.r * s * op._d(f)
        z = _cg_symmetric(op, rhs)
        return (f + s * z).T


def _cg_symmetric(op: ScoreOperator, b: np.ndarray) -> np.ndarray:
    """Solve (I − r S) x = b for a block b (W, N) by conjugate gradients."""
    s = op.sqrt_w
    x = np.zeros_like(b)
    res = b.copy()
    p = res.copy()
    rr = np.einsum("wn,wn->w", res, res)
    stop = (op.tol ** 2) * np.maximum(rr, 1e-300)
    for _ in range(200):
        if np.all(rr <= stop):
            break
        ap = p - op.r * s * op._d(p * s)
        alpha = rr / np.maximum(np.einsum("wn,wn->w", p, ap), 1e-300)
        x += alpha[:, None] * p
        res -= alpha[:, None] * ap
        rr_new = np.einsum("wn,wn->w", res, res)
        p = res + (rr_new / np.maximum(rr, 1e-300))[:, None] * p
        rr = rr_new
    return x



def score_operator(distances, areas, delta: float = 1.0, c: float = DEFAULT_C) -> ScoreOperator:
    """Š_δ = (I − r_δ A_δ)⁻¹ as a LinearOperator (see :class:`ScoreOperator`).

    Examples
    --------
    >>> import numpy as np
    >>> g = np.array([[0., 1., 2.], [1., 0., 1.], [2., 1., 0.]])
    >>> op = score_operator(g, np.ones(3))
    >>> bool(np.allclose(op @ np.ones(3), dep_reference(g, np.ones(3), scales=[1.0])[:, 0]))
    True
    """
    return ScoreOperator(distances, areas, delta, c)


def dep_from_relation(relation, areas, c: float = DEFAULT_C, f0=None) -> np.ndarray:
    """One DEP score for a generic relation matrix D (Section 5: "any positive two-variable
    function"; e.g. the HKS-derived D_f of Section 6): v = (I − r D Ω)⁻¹ f0, r = c / ρ(D Ω).

    ``relation`` is a dense (N, N) array (no thresholding, no normalisation: it is used as
    given), or a callable ``relation(i, j) -> values`` evaluated on broadcast index arrays
    (``i`` of shape (B, 1), ``j`` of shape (1, N)), e.g. ``lambda i, j: np.exp(-d[i, j])``.
    ρ is the spectral radius (largest ``|λ|``), found from the symmetric form when D is symmetric.

    Examples
    --------
    >>> import numpy as np
    >>> p = np.array([0.0, 1.0, 3.0])
    >>> v = dep_from_relation(lambda i, j: 1.0 / (1.0 + abs(p[i] - p[j])), np.ones(3))
    >>> bool((v > 1).all())
    True
    """
    if callable(relation):
        n = len(np.asarray(areas))
        cols = np.arange(n)[None, :]
        d = np.empty((n, n))
        for lo in range(0, n, 1024):
            rows = np.arange(lo, min(n, lo + 1024))[:, None]
            d[lo:lo + 1024] = np.broadcast_to(relation(rows, cols), (rows.shape[0], n))
    else:
        d = np.asarray(relation, dtype=np.float64)
    n = d.shape[0]
    if d.shape != (n, n):
        raise ParameterError(f"relation must be a square matrix, got shape {d.shape}")
    _, w, f = _check_inputs(d, areas, f0)
    c = validate_c(c)
    if not np.isfinite(d).all():
        raise ParameterError("relation must be finite")
    sq = np.sqrt(w)
    if np.allclose(d, d.T, rtol=1e-10, atol=1e-12 * max(np.abs(d).max(), 1e-300)):
        s = sq[:, None] * d * sq[None, :]
        ev = np.linalg.eigvalsh(0.5 * (s + s.T))
        rho = float(np.abs(ev).max())
    else:
        rho = float(np.abs(np.linalg.eigvals(d * w[None, :])).max())
    if rho == 0.0:
        return f.copy()
    r = c / rho
    return np.linalg.solve(np.eye(n) - r * (d * w[None, :]), f)

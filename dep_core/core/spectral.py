"""Spectral baselines: the Laplace–Beltrami eigenpairs, HKS, WKS and spectral relations.

Definitions (docs/SPEC.md §2). The cotangent stiffness ``L`` (positive semi-definite) and the
barycentric mass ``M = diag(Ω)`` are built for the mesh with its area first scaled to 1, and the
generalised problem ``L φ = λ M φ`` is solved for the ``K`` smallest eigenpairs (shift-invert
Lanczos), with ``Φᵀ M Φ = I``.

* HKS (Sun et al. 2009): times log-spaced in ``[4 ln10 / λ_K, 4 ln10 / λ_2]`` (λ_2 = the first
  nonzero eigenvalue), ``HKS_t(x) = Σ_k e^{−tλ_k} φ_k(x)² / Σ_k e^{−tλ_k}``.
* WKS (Aubry et al. 2011): over the nonzero eigenvalues, ``ℓ_k = log λ_k``,
  ``σ = 7 (ℓ_max − ℓ_min) / n``, energies linearly spaced in ``[ℓ_min + 2σ, ℓ_max − 2σ]``,
  ``WKS_e(x) = Σ_k g_k(e) φ_k(x)² / Σ_k g_k(e)`` with ``g_k(e) = exp(−(e − ℓ_k)² / (2σ²))``.

These match pyFM's ``auto_HKS`` / ``auto_WKS`` (``scaled=True``), the community's usual
implementation, with two deliberate differences: pyFM takes λ_2 as the *second* eigenvalue, which
is zero on a mesh with several components (we take the first nonzero one), and pyFM uses ``|λ|``
(we use λ; a tiny negative round-off zero is never put in a logarithm). Aubry's original WKS code
differs more (σ = 6 × the energy step, energies in ``[log λ_2, log λ_max / 1.02]``, the zero
eigenvalue kept in the sums with ``log 1e-6``); docs/SPEC.md §2 follows pyFM, so do we.

Note: for fewer than 28 WKS dimensions, ``4σ`` exceeds the log-eigenvalue range, so "trimming
2σ at each end" gives a *decreasing* energy list (as in pyFM); we keep the formula literally.

The relations (:func:`diffusion_distances`, :func:`hks_relation`, :func:`descriptor_distances`)
are the generic relation functions of the paper's Sections 6 and 7.5, dense ``(N, N)`` float64.
"""
from __future__ import annotations

import warnings

import numpy as np
import scipy.linalg as sla
import scipy.sparse as sp
import scipy.sparse.linalg as spla

from .errors import MeshError, ParameterError
from .mesh import Mesh
from .threads import one_blas_thread

#: Relative size below which an eigenvalue counts as zero (eigenvalues scale with 1 / area, so
#: the threshold is relative to the largest computed one).
ZERO_EIGENVALUE_RTOL = 1e-8

#: The shift of the shift-invert solve, for unit area (scaled by 1 / area otherwise): just below
#: the zero eigenvalues, so that L − σM is positive definite and the smallest λ converge first.
SHIFT = -1e-8

#: Meshes this small (or requests for this large a share of the spectrum) use a dense solver.
DENSE_MAX_VERTICES = 100

SOLVERS = ("auto", "sparse", "dense")


# ---------------------------------------------------------------------------------------------
# Laplacian and eigenpairs
# ---------------------------------------------------------------------------------------------

def _degenerate_faces(mesh: Mesh) -> np.ndarray:
    """Faces whose area is zero to rounding (their cotangents are infinite)."""
    # Same criterion as the mesh diagnostics, so the warning and this treatment agree.
    scale = max(mesh.bounding_box_diagonal(), 1e-300) ** 2
    return mesh.face_areas <= 1e-14 * scale


def laplacian(mesh: Mesh, normalize_area: bool = True) -> tuple[sp.csc_matrix, sp.csc_matrix]:
    """Cotangent stiffness ``L`` (positive semi-definite) and barycentric mass ``M``.

    Parameters
    ----------
    mesh : Mesh
    normalize_area : bool
        Scale the mesh to total area 1 first (docs/SPEC.md §2). The cotangent weights are scale
        invariant, so only ``M`` changes: ``M = diag(Ω) / area``.

    Returns
    -------
    L : (N, N) scipy.sparse.csc_matrix
        ``−igl.cotmatrix``: rows sum to 0, ``xᵀ L x ≥ 0``. Zero-area faces are left out (their
        cotangents are infinite), so a vertex in no other face gets an empty row.
    M : (N, N) scipy.sparse.csc_matrix
        Diagonal of barycentric cell areas Ω (0 for a vertex in no triangle).

    Raises
    ------
    MeshError
        Every face has zero area.

    Examples
    --------
    >>> import numpy as np, dep_core
    >>> m = dep_core.mesh_from_arrays(np.eye(3), [[0, 1, 2]])
    >>> L, M = laplacian(m)
    >>> round(float(M.sum()), 12), bool(abs(L.sum(axis=1)).max() < 1e-12)
    (1.0, True)
    """
    import igl  # libigl is heavy to import: only the spectral path pays for it

    bad = _degenerate_faces(mesh)
    faces = mesh.faces[~bad]
    if faces.shape[0] == 0:
        raise MeshError(mesh.name, "every face has zero area; no Laplacian can be built")
    n = mesh.n_vertices
    stiffness = -igl.cotmatrix(mesh.vertices, faces)
    L = sp.csc_matrix(stiffness, shape=(n, n))
    if not np.isfinite(L.data).all():
        raise MeshError(mesh.name, "the cotangent Laplacian has non-finite entries "
                                   "(near-degenerate triangles)")
    return L, sp.diags(_mass(mesh, normalize_area), format="csc")


def _mass(mesh: Mesh, normalize_area: bool) -> np.ndarray:
    """Barycentric areas from the faces the Laplacian uses (= ``mesh.areas`` without
    zero-area faces), so a vertex with mass always has a Laplacian row."""
    bad = _degenerate_faces(mesh)
    if not bad.any():
        areas = mesh.areas
    else:
        third = np.repeat(mesh.face_areas[~bad] / 3.0, 3)
        areas = np.bincount(mesh.faces[~bad].ravel(), weights=third,
                            minlength=mesh.n_vertices)
    return areas / areas.sum() if normalize_area else areas


def eigenpairs(mesh: Mesh, k: int = 100, normalize_area: bool = True,
               solver: str = "auto") -> tuple[np.ndarray, np.ndarray]:
    """The ``k`` smallest eigenpairs of ``L φ = λ M φ`` (Laplace–Beltrami spectrum).

    Parameters
    ----------
    mesh : Mesh
    k : int
        Number of eigenpairs (at least 2). Clipped, with a warning, to one less than the number
        of vertices that lie in a triangle.
    normalize_area : bool
        Scale the mesh to unit area first (docs/SPEC.md §2).
    solver : {'auto', 'sparse', 'dense'}
        'sparse' is shift-invert Lanczos (``scipy.sparse.linalg.eigsh``, σ just below 0);
        'dense' is ``scipy.linalg.eigh`` (small meshes); 'auto' picks dense only for tiny meshes
        or when ``k`` is more than half the spectrum.

    Returns
    -------
    evals : (k,) float64, ascending
        One (numerical) zero per connected component first.
    evecs : (N, k) float64
        M-orthonormal (``evecs.T @ M @ evecs = I``); rows of vertices in no triangle are 0.
        Signs are fixed so that each column's largest-magnitude entry is positive.

    Raises
    ------
    ParameterError
        ``k < 2``, an unknown solver, or a mesh with too few vertices.

    Examples
    --------
    >>> import numpy as np, dep_core
    >>> m = dep_core.mesh_from_arrays([[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1]],
    ...                               [[0, 2, 1], [0, 1, 3], [0, 3, 2], [1, 2, 3]])
    >>> evals, evecs = eigenpairs(m, k=3)
    >>> evals.shape, evecs.shape, bool(abs(evals[0]) < 1e-9)
    ((3,), (4, 3), True)
    """
    if int(k) != k or k < 2:
        raise ParameterError(f"{mesh.name}: the number of eigenpairs must be an integer >= 2, "
                             f"got {k!r}")
    if solver not in SOLVERS:
        raise ParameterError(f"unknown eigensolver {solver!r}; choose one of {SOLVERS}")
    L, M = laplacian(mesh, normalize_area)
    mass = M.diagonal()
    # Vertices with no area (in no triangle) have empty rows in L and M: the pencil is singular
    # there. Solve on the others; those vertices get φ = 0 (no heat, no wave, no relation).
    active = np.flatnonzero(mass > 0)
    n_act = active.size
    if n_act < 3:
        raise ParameterError(f"{mesh.name}: {n_act} vertices lie in a triangle of nonzero "
                             "area; the spectrum needs at least 3")
    k = int(k)
    if k > n_act - 1:
        warnings.warn(f"{mesh.name}: {k} eigenpairs requested but the mesh has only {n_act} "
                      f"usable vertices; using k = {n_act - 1}", stacklevel=2)
        k = n_act - 1
    La = L[active][:, active].tocsc()
    Ma = M[active][:, active].tocsc()
    if solver == "auto":
        solver = "dense" if (n_act <= DENSE_MAX_VERTICES or 2 * k >= n_act) else "sparse"

    # One BLAS thread, for two reasons: ARPACK's many small BLAS calls run 5-10x slower with
    # two threads on a shared 2-core machine (measured on a 6890-vertex FAUST mesh), and
    # LAPACK's dense eigh sums in another order on another thread count, so HKS/WKS would
    # differ in the last bits between processes (a dep batch worker, the CLI, the viewer)
    with one_blas_thread():
        if solver == "dense":
            evals, vecs = _dense_eigh(La, Ma, k)
        else:
            evals, vecs = _sparse_eigsh(La, Ma, k, SHIFT / float(mass.sum()))
    evecs = np.zeros((mesh.n_vertices, k))
    evecs[active] = vecs
    return evals, evecs


def _dense_eigh(L: sp.spmatrix, M: sp.spmatrix, k: int):
    evals, vecs = sla.eigh(L.toarray(), M.toarray(), subset_by_index=[0, k - 1])
    return evals, _fix_signs(vecs)


def _sparse_eigsh(L: sp.csc_matrix, M: sp.csc_matrix, k: int, sigma: float):
    n = L.shape[0]
    lu = spla.splu((L - sigma * M).tocsc())
    opinv = spla.LinearOperator((n, n), matvec=lu.solve, dtype=np.float64)
    # A fixed start vector makes runs reproducible; it must not be constant, since the
    # constant is an exact eigenvector and the Krylov space would collapse onto it.
    v0 = np.random.default_rng(0).uniform(0.5, 1.5, n)
    _, vecs = spla.eigsh(L, k=k, M=M, sigma=sigma, which="LM", v0=v0, OPinv=opinv)
    evals, vecs = _rayleigh_ritz(L, M, vecs)
    # Lanczos from one start vector can miss a copy of a repeated eigenvalue (symmetric
    # meshes: an icosphere's l = 3 eigenspace splits 3 + 4 and one of the 4 was skipped,
    # returning an l = 4 eigenvalue instead). Look in the M-orthogonal complement of what was
    # found for anything below the largest found eigenvalue, and swap it in.
    for _ in range(_MAX_REPAIR_ROUNDS):
        # A loose tolerance suffices to detect a miss (a third of the cost); what is missed is
        # then recomputed to full accuracy.
        extra_vals, _ = _smallest_in_complement(lu, M, vecs, sigma, v0, tol=1e-6)
        if not np.any(extra_vals < evals[-1] * (1.0 - 1e-6)):
            break
        extra_vals, extra_vecs = _smallest_in_complement(lu, M, vecs, sigma, v0, tol=0.0)
        missed = extra_vals < evals[-1] * (1.0 - 1e-9)
        if not missed.any():
            break
        vecs = np.hstack([vecs, extra_vecs[:, missed]])
        evals, vecs = _rayleigh_ritz(L, M, vecs)
        evals, vecs = evals[:k], vecs[:, :k]
    return evals, _fix_signs(vecs)


#: Rounds of the missed-eigenvalue check (one almost always suffices; each costs ~0.1 s at 7k).
_MAX_REPAIR_ROUNDS = 4


def _rayleigh_ritz(L, M, vecs):
    """Eigenpairs of the pencil projected on span(vecs): exact M-orthonormality, ascending
    order, and clean bases inside clusters of (near-)equal eigenvalues such as the zeros of
    several components."""
    a = vecs.T @ (L @ vecs)
    b = vecs.T @ (M @ vecs)
    evals, y = sla.eigh(0.5 * (a + a.T), 0.5 * (b + b.T))
    return evals, vecs @ y


def _smallest_in_complement(lu, M, vecs, sigma, v0, tol=0.0):
    """A few smallest eigenpairs of ``L φ = λ M φ`` M-orthogonal to ``vecs``.

    With M diagonal (zero-mass vertices were removed), the pencil is the symmetric
    ``S = M^-½ L M^-½``; shift-invert on S with the found directions projected out is a
    symmetric operator whose largest eigenvalues 1 / (λ − σ) are the smallest λ left.
    """
    n, k = vecs.shape
    m = min(6, n - k - 1)
    if m < 1:
        return np.empty(0), np.empty((n, 0))
    d = np.sqrt(M.diagonal())
    psi = vecs * d[:, None]  # orthonormal in the standard inner product

    def project(x):
        return x - psi @ (psi.T @ x)

    def matvec(x):
        x = project(np.ravel(x))
        return project(d * lu.solve(d * x))

    op = spla.LinearOperator((n, n), matvec=matvec, dtype=np.float64)
    nu, w = spla.eigsh(op, k=m, which="LA", v0=project(v0), tol=tol)
    keep = nu > 0
    lam = sigma + 1.0 / nu[keep]
    order = np.argsort(lam)
    return lam[order], (w[:, keep] / d[:, None])[:, order]


def _fix_signs(vecs: np.ndarray) -> np.ndarray:
    idx = np.abs(vecs).argmax(axis=0)
    signs = np.sign(vecs[idx, np.arange(vecs.shape[1])])
    signs[signs == 0] = 1.0
    return vecs * signs


def _spectrum(mesh: Mesh, k: int, normalize_area: bool, evals, evecs):
    """Eigenpairs given by the caller (first ``k`` used) or computed."""
    if evals is None or evecs is None:
        if (evals is None) != (evecs is None):
            raise ParameterError("give both evals and evecs, or neither")
        return eigenpairs(mesh, k, normalize_area)
    evals = np.asarray(evals, dtype=np.float64).ravel()
    evecs = np.asarray(evecs, dtype=np.float64)
    if evecs.ndim != 2 or evecs.shape != (mesh.n_vertices, evals.size):
        raise ParameterError(f"{mesh.name}: evecs must be ({mesh.n_vertices}, {evals.size}) "
                             f"for {evals.size} eigenvalues, got shape {evecs.shape}")
    if np.any(np.diff(evals) < 0):
        raise ParameterError("evals must be in ascending order")
    k = min(int(k), evals.size)
    return evals[:k], evecs[:, :k]


def nonzero_eigenvalues(evals: np.ndarray) -> np.ndarray:
    """Boolean mask of the eigenvalues that are not numerically zero.

    Relative to the largest one (:data:`ZERO_EIGENVALUE_RTOL`), since λ scales with 1 / area.

    Examples
    --------
    >>> nonzero_eigenvalues(np.array([-1e-13, 2e-12, 4.3, 5.6, 1000.0])).tolist()
    [False, False, True, True, True]
    """
    evals = np.asarray(evals, dtype=np.float64)
    return evals > ZERO_EIGENVALUE_RTOL * max(float(np.abs(evals).max()), 1e-300)


def _first_nonzero(evals: np.ndarray, what: str) -> np.ndarray:
    nz = evals[nonzero_eigenvalues(evals)]
    if nz.size == 0:
        raise ParameterError(f"{what} needs a nonzero eigenvalue: all {evals.size} computed "
                             "eigenvalues are zero (one per connected component); raise k")
    return nz


# ---------------------------------------------------------------------------------------------
# HKS and WKS
# ---------------------------------------------------------------------------------------------

def hks_times(evals: np.ndarray, n: int = 100) -> np.ndarray:
    """The ``n`` HKS times, log-spaced in ``[4 ln10 / λ_K, 4 ln10 / λ_2]`` (docs/SPEC.md §2).

    λ_2 is the first nonzero eigenvalue, λ_K the largest.

    Examples
    --------
    >>> t = hks_times(np.array([0.0, 4.0, 9.0, 16.0]), n=3)
    >>> bool(np.isclose(t[0], 4 * np.log(10) / 16) and np.isclose(t[-1], 4 * np.log(10) / 4))
    True
    """
    _check_dim(n)
    nz = _first_nonzero(np.asarray(evals, dtype=np.float64), "HKS")
    c = 4.0 * np.log(10.0)
    return np.geomspace(c / nz.max(), c / nz.min(), int(n))


def wks_energies(evals: np.ndarray, n: int = 100) -> tuple[np.ndarray, float]:
    """The ``n`` WKS energies and σ (docs/SPEC.md §2).

    ``σ = 7 (ℓ_max − ℓ_min) / n`` with ``ℓ = log λ`` over the nonzero eigenvalues; energies
    linearly spaced from ``ℓ_min + 2σ`` to ``ℓ_max − 2σ`` (decreasing when ``n < 28``).

    Examples
    --------
    >>> e, sigma = wks_energies(np.array([0.0, 1.0, np.e ** 10]), n=100)
    >>> round(sigma, 12), round(float(e[0]), 12), round(float(e[-1]), 12)
    (0.7, 1.4, 8.6)
    """
    _check_dim(n)
    nz = _first_nonzero(np.asarray(evals, dtype=np.float64), "WKS")
    logs = np.log(nz)
    lo, hi = float(logs.min()), float(logs.max())
    if not hi > lo:
        raise ParameterError("WKS needs at least two distinct nonzero eigenvalues; raise k")
    sigma = 7.0 * (hi - lo) / int(n)
    return np.linspace(lo + 2 * sigma, hi - 2 * sigma, int(n)), sigma


def _check_dim(n) -> None:
    if int(n) != n or n < 1:
        raise ParameterError(f"the descriptor dimension must be an integer >= 1, got {n!r}")


def _normalised_signature(log_weights: np.ndarray, evecs: np.ndarray) -> np.ndarray:
    """``Σ_k w_jk φ_k(x)² / Σ_k w_jk`` for weights given by their logarithms, ``(n, K)``.

    Subtracting each row's largest log-weight first changes no ratio but keeps the weights
    from underflowing to 0/0 for extreme times or energies.
    """

    w = np.exp(log_weights - log_weights.max(axis=1, keepdims=True))
    w /= w.sum(axis=1, keepdims=True)
    # One BLAS thread, as for the eigenpairs: OpenBLAS splits a product's sums differently on
    # two threads than on one (seen on an AMD EPYC), and a dep batch or dep evaluate worker
    # runs one thread, so its HKS/WKS would differ in the last bits from the CLI's
    with one_blas_thread():
        return np.square(evecs) @ w.T


def hks(mesh: Mesh, n: int = 100, k: int = 100, normalize_area: bool = True,
        evals: np.ndarray | None = None, evecs: np.ndarray | None = None) -> np.ndarray:
    """Heat Kernel Signature, ``(N, n)`` float64 (docs/SPEC.md §2).

    Parameters
    ----------
    mesh : Mesh
    n : int
        Number of times (dimensions).
    k : int
        Eigenpairs used (K).
    normalize_area : bool
        Scale the mesh to unit area first.
    evals, evecs : arrays, optional
        Precomputed :func:`eigenpairs` (the first ``k`` are used); computed if omitted.

    Returns
    -------
    (N, n) array
        Column j is ``Σ_k e^{−t_j λ_k} φ_k(x)² / Σ_k e^{−t_j λ_k}`` at ``t_j = hks_times(evals,
        n)[j]``; the sums include the zero eigenvalues.

    Examples
    --------
    >>> import numpy as np, dep_core
    >>> m = dep_core.mesh_from_arrays([[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1]],
    ...                               [[0, 2, 1], [0, 1, 3], [0, 3, 2], [1, 2, 3]])
    >>> hks(m, n=5, k=3).shape
    (4, 5)
    """
    evals, evecs = _spectrum(mesh, k, normalize_area, evals, evecs)
    t = hks_times(evals, n)
    return _normalised_signature(-np.outer(t, evals), evecs)


def wks(mesh: Mesh, n: int = 100, k: int = 100, normalize_area: bool = True,
        evals: np.ndarray | None = None, evecs: np.ndarray | None = None) -> np.ndarray:
    """Wave Kernel Signature, ``(N, n)`` float64 (docs/SPEC.md §2).

    Parameters
    ----------
    mesh : Mesh
    n : int
        Number of energies (dimensions).
    k : int
        Eigenpairs used (K); the zero eigenvalues among them are left out.
    normalize_area : bool
        Scale the mesh to unit area first.
    evals, evecs : arrays, optional
        Precomputed :func:`eigenpairs` (the first ``k`` are used); computed if omitted.

    Returns
    -------
    (N, n) array
        Column j is ``Σ_k g_k φ_k(x)² / Σ_k g_k`` with ``g_k = exp(−(e_j − log λ_k)² / (2σ²))``
        over the nonzero λ_k, ``(e, σ) = wks_energies(evals, n)``.

    Examples
    --------
    >>> import numpy as np, dep_core
    >>> m = dep_core.mesh_from_arrays([[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1]],
    ...                               [[0, 2, 1], [0, 1, 3], [0, 3, 2], [1, 2, 3]])
    >>> wks(m, n=5, k=3).shape
    (4, 5)
    """
    evals, evecs = _spectrum(mesh, k, normalize_area, evals, evecs)
    energies, sigma = wks_energies(evals, n)
    keep = nonzero_eigenvalues(evals)
    logs = np.log(evals[keep])
    log_w = -np.square(energies[:, None] - logs[None, :]) / (2.0 * sigma ** 2)
    return _normalised_signature(log_w, evecs[:, keep])


# ---------------------------------------------------------------------------------------------
# Relations (generic-relation mode of DEP, paper Sections 5.3, 6 and 7.5)
# ---------------------------------------------------------------------------------------------

def _check_nn_budget(n: int) -> None:
    from .geodesics import check_budget  # the project's one memory budget (docs/SPEC.md §5)

    check_budget(n, float64=True)


def descriptor_distances(desc: np.ndarray, exact: bool = False,
                         block: int = 1024) -> np.ndarray:
    """Euclidean distances between the rows of a descriptor matrix, ``(N, N)`` float64.

    Parameters
    ----------
    desc : (N, D) array
    exact : bool
        Use ``scipy.spatial.distance.cdist`` (no cancellation; about 10× slower). The default
        blocked Gram formula ``|x|² + |y|² − 2 x·y`` on column-centred values is exact up to
        about ``1e-8`` of the largest distance, which is what a relation normalised by its
        maximum needs.
    block : int
        Rows per block of the Gram formula (bounds the temporaries).

    Returns
    -------
    (N, N) array, symmetric, zero diagonal.

    Examples
    --------
    >>> descriptor_distances(np.array([[0.0, 0.0], [3.0, 4.0]])).tolist()
    [[0.0, 5.0], [5.0, 0.0]]
    """
    x = np.asarray(desc, dtype=np.float64)
    if x.ndim == 1:
        x = x[:, None]
    if x.ndim != 2:
        raise ParameterError(f"a descriptor must be an (N, D) array, got shape {x.shape}")
    if not np.isfinite(x).all():
        raise ParameterError("the descriptor has NaN or infinite values")
    n = x.shape[0]
    _check_nn_budget(n)
    if exact:
        from scipy.spatial.distance import cdist

        return cdist(x, x)
    x = x - x.mean(axis=0)  # centring shrinks |x|², hence the cancellation error
    sq = np.einsum("ij,ij->i", x, x)
    out = np.empty((n, n))
    starts = range(0, n, block)
    # Upper block triangle only, mirrored: half the products, exact symmetry, and no N x N
    # temporary (the output is the only large array).
    for s in starts:
        rows = slice(s, min(s + block, n))
        for t in starts:
            if t < s:
                continue
            cols = slice(t, min(t + block, n))
            d2 = x[rows] @ x[cols].T
            d2 *= -2.0
            d2 += sq[rows, None]
            d2 += sq[None, cols]
            np.maximum(d2, 0.0, out=d2)
            np.sqrt(d2, out=d2)
            if s == t:
                d2 = 0.5 * (d2 + d2.T)
                np.fill_diagonal(d2, 0.0)
            out[rows, cols] = d2
            out[cols, rows] = d2.T
    return out


def diffusion_distances(mesh: Mesh, t: float, k: int = 100, normalize_area: bool = True,
                        evals: np.ndarray | None = None,
                        evecs: np.ndarray | None = None) -> np.ndarray:
    """Diffusion distance at time ``t`` (Coifman and Lafon 2006), ``(N, N)`` float64.

    ``d_t(x, y)² = Σ_k e^{−2tλ_k} (φ_k(x) − φ_k(y))²`` over the first ``k`` eigenpairs.

    Parameters
    ----------
    mesh : Mesh
    t : float
        Diffusion time (> 0), in the unit-area frame when ``normalize_area``.
    k, normalize_area, evals, evecs
        As in :func:`hks`.

    Returns
    -------
    (N, N) array
        ``d_t`` (not squared), symmetric, zero diagonal. Raw: DEP's relation mode normalises it
        by its largest value like the geodesic distance (paper Section 7.5, DEPdiff).

    Examples
    --------
    >>> import numpy as np, dep_core
    >>> m = dep_core.mesh_from_arrays([[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1]],
    ...                               [[0, 2, 1], [0, 1, 3], [0, 3, 2], [1, 2, 3]])
    >>> diffusion_distances(m, t=0.01, k=3).shape
    (4, 4)
    """
    t = _check_time(t)
    evals, evecs = _spectrum(mesh, k, normalize_area, evals, evecs)
    return descriptor_distances(evecs * np.exp(-t * evals)[None, :])


def _check_time(t) -> float:
    t = float(t)
    if not (np.isfinite(t) and t > 0):
        raise ParameterError(f"the diffusion time must be a positive number, got {t!r}")
    return t


def hks_relation(mesh: Mesh, t: float, k: int = 100, normalize_area: bool = True,
                 scaled: bool = False, evals: np.ndarray | None = None,
                 evecs: np.ndarray | None = None) -> np.ndarray:
    """The relation ``D_f`` of the paper's Section 6, with ``D_f Ω e = HKS_t``, ``(N, N)``.

    ``D_f(x, y) = d²(x, y) / Ω_M + (2 − H(t)) / Ω_M²`` where ``d²(x, y) = Σ_k e^{−tλ_k}
    (φ_k(x) − φ_k(y))²`` (Sun et al.'s diffusion distance, i.e. :func:`diffusion_distances` at
    time ``t / 2``), ``H(t) = Σ_k e^{−tλ_k}`` the heat trace and ``Ω_M`` the total area. (The
    paper's constant ``1 / (Ω_V N)`` is ``1 / Ω_M`` for uniform cells; ``Ω_M`` is what makes
    the identity exact.) It holds exactly for the truncated spectrum, with ``HKS_t(x) =
    Σ_k e^{−tλ_k} φ_k(x)²`` and Ω the mass diagonal of :func:`laplacian` (``mesh.areas``, divided
    by ``mesh.total_area`` when ``normalize_area``), as long as the ``k`` eigenpairs include
    every zero eigenvalue. Entries may be negative (the constant is, for small t).

    Parameters
    ----------
    mesh : Mesh
    t : float
        HKS time (> 0), in the unit-area frame when ``normalize_area``.
    k, normalize_area, evals, evecs
        As in :func:`hks`.
    scaled : bool
        Divide by ``H(t)``, so that ``D_f Ω e`` is the heat-trace-normalised HKS of
        :func:`hks` (docs/SPEC.md §2) at time ``t``.

    Returns
    -------
    (N, N) array, symmetric.

    Examples
    --------
    >>> import numpy as np, dep_core
    >>> m = dep_core.mesh_from_arrays([[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1]],
    ...                               [[0, 2, 1], [0, 1, 3], [0, 3, 2], [1, 2, 3]])
    >>> evals, evecs = eigenpairs(m, k=3)
    >>> df = hks_relation(m, 0.05, evals=evals, evecs=evecs)
    >>> heat = (evecs ** 2) @ np.exp(-0.05 * evals)
    >>> bool(np.allclose(df @ (m.areas / m.total_area), heat))
    True
    """
    t = _check_time(t)
    evals, evecs = _spectrum(mesh, k, normalize_area, evals, evecs)
    total = 1.0 if normalize_area else float(_mass(mesh, False).sum())
    heat = np.exp(-t * evals)
    trace = float(heat.sum())
    d = descriptor_distances(evecs * np.sqrt(heat)[None, :])
    d *= d
    d /= total
    d += (2.0 - trace) / total ** 2
    if scaled:
        d /= trace
    return d

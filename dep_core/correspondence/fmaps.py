"""Dense correspondence with functional maps driven by DEP (paper Section 7.2).

A functional map ``C`` (``k_B x k_A``) carries functions on A, written in A's Laplace–Beltrami
basis ``Φ_A`` (unit area, ``Φᵀ M Φ = I``), to functions on B: ``f_B ≈ Φ_B C Φ_A⁺ f_A`` with
``Φ⁺ = Φᵀ M``. It is the minimiser of a sum of quadratic terms (each normalised to a mean
curvature of 1, then weighted):

* descriptor preservation ``‖C F_A − F_B‖²``, ``F = Φ⁺ d`` (Ovsjanikov et al. 2012);
* descriptor commutativity ``Σ_d ‖C D_A − D_B C‖²``, ``D = Φ⁺ diag(d) Φ`` (Nogneng &
  Ovsjanikov 2017: preserving products with the descriptors);
* commutativity with an operator: the Laplacian (``'lbo'``, a mask on ``C_ij`` from the
  eigenvalues: the resolvent form of Ren et al. 2019 by default), the DEP score operator
  ``Š = (I − r A_δ)⁻¹`` (``'dep'``, Eq. 13/14, δ = 1, c = 0.1; reduced as ``Φ⁺ Š Φ = Φᵀ M (Š Φ)``
  by k linear solves, never formed densely), the geodesic-distance operator
  ``f ↦ ∫ G(·, y) f(y) dy`` (``'dis'``, ``Φᵀ M G M Φ`` with G in units of sqrt(area), Aflalo et al.
  2016), or sums (``'lbo+dep'``, ``'lbo+dis'``: the paper's Fig. 11);
* orientation preservation (Ren et al. 2018): for each descriptor f, commutativity with the
  operator ``g ↦ ⟨n, ∇f × ∇g⟩``; intrinsic descriptors cannot tell left from right, this term
  can (its sign flips under a mirror image).

Every term is a quadratic form in ``vec(C)``; its Hessian is assembled once (Kronecker
structure, one BLAS product per term) and the energy is minimised with scipy's L-BFGS-B on the
free entries (the first column is fixed: constants map to constants).

Point-to-point conversion (:func:`fmap_to_p2p`): vertex x of A goes to the vertex y of B whose
transported embedding ``Φ_B[y] C`` is nearest to ``Φ_A[x]`` (the pull-back relation
``Φ_B C ≈ Π_{B→A} Φ_A`` read from A's side). Conversely :func:`fmap_from_p2p` builds
``C = (Φ_A⁺ Φ_B[T])ᵀ`` from a map T: A → B; both together are ZoomOut (Melzi et al. 2019):
alternate them at growing k.

Map size and flips: intrinsic terms leave a near-symmetric body's left-right flip almost as
cheap as the truth, and the orientation term alone does not always win (on FAUST inter pairs a
limb sometimes comes out mirrored). :func:`fmap_match` therefore solves the map at a few sizes
(30, 40, 50 by default), refines each by ZoomOut, and decides the orientation
(:mod:`dep_core.correspondence.candidates`): every candidate's orientation consistency and
distortion are measured, each is repaired, and among the consistent candidates with a
competitive distortion the one that best preserves the descriptors wins (docs/SPEC.md §5.4).

Descriptors enter as functions: each column is z-scored with statistics pooled over both
shapes (the same affine map on both, so ``d_B = d_A ∘ T`` still holds), which puts the
columns of every kind (raw DEP, HKS, WKS) on one scale; docs/SPEC.md §3's matching defaults are for
nearest neighbours in descriptor space and are not used here.

See :func:`fmap_match` for the whole pipeline (the function ``dep match --method fmap`` calls).
"""
from __future__ import annotations

import time
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np
import scipy.optimize as sopt

from ..core.errors import ParameterError
from ..core.matching import normalize_descriptors
from ..core.mesh import Mesh
from ..core.progress import Reporter
from ..core.threads import one_blas_thread
from .candidates import Candidate
from .landmarks import pin
from .options import CorrespondenceOptions
from .orientation import orientation_consistency, vertex_normals  # noqa: F401 (public here)
from .refine import fmap_from_p2p, fmap_to_p2p, icp_refine, zoomout_refine  # noqa: F401 (public here)

#: The default options (the pipeline's defaults: docs/results/fmaps).
_DEFAULTS = CorrespondenceOptions()
#: With several map sizes, each is refined by ZoomOut up to this size before one is chosen.
K_SELECT = 60
#: The Laplacian commutativity mask (:func:`lbo_mask`): Ren et al. 2019's resolvent form.
LBO_MASK = "resolvent"


# ------------------------------------------------------------------------------------------------
# bases and reduced operators
# ------------------------------------------------------------------------------------------------

@dataclass
class Basis:
    """A unit-area Laplace–Beltrami basis of one mesh, with the operators reduced onto it.

    Attributes
    ----------
    mesh : Mesh
    evals : (k,) eigenvalues (unit area), ascending
    evecs : (N, k) M-orthonormal eigenfunctions
    mass : (N,) barycentric areas scaled to total 1
    scale : float, sqrt of the mesh's area (lengths are divided by it)
    operators : dict
        The explicit operator cache: ``(part, delta, c) -> (k_ops, k_ops)`` reductions of the
        'dep' / 'dis' operators, written by :func:`reduce_operators` (:meth:`keep_operator`) and
        read by every functional map on this basis; a reduction of size k serves every map size
        up to k (its top-left block).
    """

    mesh: Mesh
    evals: np.ndarray
    evecs: np.ndarray
    mass: np.ndarray
    scale: float
    operators: dict = field(default_factory=dict, repr=False)
    _faces: tuple | None = field(default=None, repr=False)

    @property
    def k(self) -> int:
        return self.evals.size

    def keep_operator(self, part: str, matrix: np.ndarray, delta: float = 1.0,
                      c: float = 0.1) -> None:
        """Keep the reduced operator ``part`` ('dep' with its δ and c, or 'dis')."""
        self.operators[_operator_key(part, delta, c)] = matrix

    def kept_operator(self, part: str, delta: float = 1.0, c: float = 0.1
                      ) -> np.ndarray | None:
        """The reduced 'dep' or 'dis' operator kept by :func:`reduce_operators`, ``(k, k)``,
        or None."""
        return self.operators.get(_operator_key(part, delta, c))

    def project(self, f: np.ndarray, k: int | None = None) -> np.ndarray:
        """Coefficients ``Φ⁺ f = Φᵀ M f`` of functions ``f`` (N,) or (N, p) on the first k."""
        k = self.k if k is None else k
        f = np.asarray(f, dtype=np.float64)
        return self.evecs[:, :k].T @ (self.mass[:, None] * f if f.ndim == 2 else self.mass * f)


def _operator_key(part: str, delta: float, c: float) -> tuple:
    # the distance operator has no δ or c: one key whatever they are
    return (part, float(delta), float(c)) if part == "dep" else (part,)


def basis(mesh: Mesh, k: int = 120) -> Basis:
    """Unit-area Laplace–Beltrami basis (:func:`dep_core.core.spectral.eigenpairs`).

    Examples
    --------
    >>> import dep_core
    >>> from dep_core.correspondence.fmaps import basis
    >>> m = dep_core.mesh_from_arrays([[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1]],
    ...                               [[0, 2, 1], [0, 1, 3], [0, 3, 2], [1, 2, 3]])
    >>> b = basis(m, 3)
    >>> bool(abs(b.mass.sum() - 1) < 1e-12), b.evecs.shape
    (True, (4, 3))
    """
    from ..core.spectral import _mass, eigenpairs

    evals, evecs = eigenpairs(mesh, k)
    mass = _mass(mesh, True)
    return Basis(mesh, evals, evecs, mass, float(np.sqrt(mesh.total_area)))


def descriptor_operators(b: Basis, desc: np.ndarray, k: int) -> np.ndarray:
    """Multiplicative operators ``Φ⁺ diag(d) Φ``, ``(p, k, k)``, one per descriptor column."""
    phi = b.evecs[:, :k]
    # (p, N) @ (N, k²): one BLAS product for all descriptors
    pairs = ((b.mass[:, None] * phi)[:, :, None] * phi[:, None, :]).reshape(phi.shape[0], -1)
    return (np.asarray(desc, float).T @ pairs).reshape(-1, k, k)


def score_operator_reduced(b: Basis, distances: np.ndarray, k: int, delta: float = 1.0,
                           c: float = 0.1, op=None) -> np.ndarray:
    """``Φ⁺ Š Φ = Φᵀ M (Š Φ)``, ``(k, k)``: k solves with :func:`dep_core.core.dep.score_operator`.

    ``op`` may be a prebuilt score operator of the same mesh (its δ and c are then used).
    Š is self-adjoint for the area inner product, so the result is symmetrised (rounding only).
    """
    if op is None:
        from ..core.dep import score_operator

        op = score_operator(distances, b.mesh.areas, delta, c)
    s_phi = op @ b.evecs[:, :k]          # one block solve for the k columns
    red = b.evecs[:, :k].T @ (b.mass[:, None] * s_phi)
    return 0.5 * (red + red.T)


def distance_operator_reduced(b: Basis, distances: np.ndarray, k: int) -> np.ndarray:
    """``Φᵀ M G M Φ``, ``(k, k)``, with G in units of sqrt(area) (the integral operator of G)."""
    wphi = b.mass[:, None] * b.evecs[:, :k]
    g = np.asarray(distances)
    gw = np.empty((g.shape[0], k))
    for s in range(0, g.shape[0], 2048):  # rows in chunks: no float64 copy of G
        block = np.asarray(g[s:s + 2048], dtype=np.float64)
        block[~np.isfinite(block)] = 0.0  # another component: no relation
        gw[s:s + 2048] = block @ wphi
    red = wphi.T @ gw / b.scale
    return 0.5 * (red + red.T)


def _face_gradients(b: Basis) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Unit-area face normals (F, 3), face areas (F,), and the per-face gradient operator as
    the three corner gradients ``∇φ_v = n × e_v / 2A`` (F, 3, 3) (corner, xyz)."""
    if b._faces is None:
        V = b.mesh.vertices / b.scale
        F = b.mesh.faces
        x0, x1, x2 = V[F[:, 0]], V[F[:, 1]], V[F[:, 2]]
        cr = np.cross(x1 - x0, x2 - x0)
        dbl = np.linalg.norm(cr, axis=1)
        good = dbl > 1e-300
        n = np.zeros_like(cr)
        n[good] = cr[good] / dbl[good, None]
        inv = np.where(good, 1.0 / np.where(good, dbl, 1.0), 0.0)
        corner = np.stack([np.cross(n, x2 - x1), np.cross(n, x0 - x2), np.cross(n, x1 - x0)],
                          axis=1) * inv[:, None, None]
        b._faces = (n, 0.5 * dbl, corner)
    return b._faces


def gradient(b: Basis, f: np.ndarray) -> np.ndarray:
    """Per-face gradient of vertex functions, (F, 3) for f (N,) or (F, 3, p) for (N, p)."""
    _, _, corner = _face_gradients(b)
    vals = np.asarray(f, dtype=np.float64)[b.mesh.faces]   # (F, 3[, p])
    if vals.ndim == 2:
        return np.einsum("fc,fcd->fd", vals, corner)
    return np.matmul(corner.transpose(0, 2, 1), vals)      # (F, xyz, p)


def _cross_n(n: np.ndarray, v: np.ndarray) -> np.ndarray:
    """n × v for normals (F, 3) and fields (F, 3, c)."""
    n0, n1, n2 = (n[:, i, None] for i in range(3))
    return np.stack([n1 * v[:, 2] - n2 * v[:, 1], n2 * v[:, 0] - n0 * v[:, 2],
                     n0 * v[:, 1] - n1 * v[:, 0]], axis=1)


def orientation_operators(b: Basis, desc: np.ndarray, k: int, chunk: int = 32) -> np.ndarray:
    """Reduced orientation operators ``Φ⁺ O_f Φ`` (p, k, k), ``O_f g = ⟨n, ∇f × ∇g⟩``.

    Discretised per face (constant gradients) with lumped test functions:
    ``(Φ⁺ O_f Φ)_ij = Σ_faces (A/3) (Σ_corners φ_i) ⟨n × ∇f, ∇φ_j⟩`` (unit-area geometry);
    ``⟨n, ∇f × ∇g⟩ = ⟨n × ∇f, ∇g⟩``.
    """
    n, area, _ = _face_gradients(b)
    phi = b.evecs[:, :k]
    grad_phi = gradient(b, phi)                              # (F, 3, k)
    test_t = (phi[b.mesh.faces].sum(axis=1) * (area / 3.0)[:, None]).T   # (k, F)
    n_f = n.shape[0]
    out = np.empty((desc.shape[1], k, k))
    for s in range(0, desc.shape[1], chunk):
        rot = _cross_n(n, gradient(b, desc[:, s:s + chunk]))          # (F, 3, c)
        c = rot.shape[2]
        val = np.matmul(rot.transpose(0, 2, 1), grad_phi)              # (F, c, k)
        red = test_t @ val.reshape(n_f, c * k)                         # (k, c·k), one GEMM
        out[s:s + c] = red.reshape(k, c, k).transpose(1, 0, 2)
    return out


# ------------------------------------------------------------------------------------------------
# the quadratic energy
# ------------------------------------------------------------------------------------------------

def _hess_descr(F_a: np.ndarray, F_b: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """‖C F_a − F_b‖²: Hessian I ⊗ F_a F_aᵀ and linear term vec(F_b F_aᵀ) (row-major vec)."""
    H = np.kron(np.eye(F_b.shape[0]), F_a @ F_a.T)
    return H, (F_b @ F_a.T).ravel()


def _hess_comm(X: np.ndarray, Y: np.ndarray) -> np.ndarray:
    """Σ_i ‖C X_i − Y_i C‖² for X (p, ka, ka), Y (p, kb, kb): its Hessian (kb·ka square).

    With the row-major vec, vec(C X) = (I ⊗ Xᵀ) x and vec(Y C) = (Y ⊗ I) x, so the Hessian is
    I ⊗ Σ X Xᵀ + Σ YᵀY ⊗ I − Σ (Y ⊗ X + Yᵀ ⊗ Xᵀ).
    """
    p, ka, _ = X.shape
    kb = Y.shape[1]
    xx = np.einsum("pij,pkj->ik", X, X)
    yy = np.einsum("pji,pjk->ik", Y, Y)
    # Σ_p Y_p ⊗ X_p as one BLAS product: (kb², p) @ (p, ka²), then (a, b, c, d) -> (a, c, b, d)
    cross = (Y.reshape(p, -1).T @ X.reshape(p, -1)).reshape(kb, kb, ka, ka)
    cross = cross.transpose(0, 2, 1, 3).reshape(kb * ka, kb * ka)
    H = np.kron(np.eye(kb), xx) + np.kron(yy, np.eye(ka)) - cross - cross.T
    return H


def lbo_mask(evals_a: np.ndarray, evals_b: np.ndarray, kind: str = "resolvent",
             gamma: float = 0.5) -> np.ndarray:
    """Laplacian commutativity weights on C_ij, (kb, ka): ``(λ_B,i − λ_A,j)²`` ('squared') or its
    bounded resolvent form (Ren et al. 2019), both spectra scaled by the same maximum."""
    scale = max(np.abs(evals_a).max(), np.abs(evals_b).max(), 1e-300)
    la, lb = np.abs(evals_a) / scale, np.abs(evals_b) / scale
    if kind == "squared":
        return np.square(lb[:, None] - la[None, :])
    ga, gb = la ** gamma, lb ** gamma
    re = ga / (ga ** 2 + 1), gb / (gb ** 2 + 1)
    im = 1 / (ga ** 2 + 1), 1 / (gb ** 2 + 1)
    return np.square(re[1][:, None] - re[0][None, :]) + np.square(im[1][:, None] - im[0][None, :])


def _normalised(H: np.ndarray, b: np.ndarray | None = None):
    """A term scaled to mean Hessian diagonal 1 (so weights compare terms, not their units)."""
    tau = float(np.trace(H)) / H.shape[0] if H.ndim == 2 else float(H.mean())
    tau = tau if tau > 0 else 1.0
    return (H / tau, None if b is None else b / tau)


@dataclass
class FmapProblem:
    """Everything the energy needs, in reduced form (built by :func:`fmap_problem`)."""

    ka: int
    kb: int
    H: np.ndarray
    lin: np.ndarray
    first_col: np.ndarray
    terms: dict


def reduce_operators(b: Basis, distances: np.ndarray, k: int, parts: Sequence[str] = ("dep",
                     "dis"), delta: float = 1.0, c: float = 0.1, score_op=None) -> None:
    """Reduce the 'dep' and/or 'dis' operators of one mesh to its basis (size k) and keep them
    on ``b`` (:attr:`Basis.operators`), so that functional maps use them without the N x N
    distances.

    A reduction at size k serves every map size up to k (its top-left block). This is how an
    evaluation over many pairs keeps one small ``(k, k)`` matrix per shape instead of its
    geodesic matrix. ``score_op``: a prebuilt score operator of the mesh (its δ and c are used).

    Examples
    --------
    >>> import dep_core
    >>> from dep_core.correspondence.fmaps import basis, reduce_operators
    >>> m = dep_core.mesh_from_arrays(*dep_core.icosphere(2))
    >>> b = basis(m, 20)
    >>> reduce_operators(b, dep_core.geodesic_distances(m), 20)
    >>> b.kept_operator("dep").shape, b.kept_operator("dis").shape
    ((20, 20), (20, 20))
    """
    for part in parts:
        if part == "dep":
            red = score_operator_reduced(b, distances, k, delta, c, score_op)
        elif part == "dis":
            red = distance_operator_reduced(b, distances, k)
        else:
            raise ParameterError(f"{part!r} is not a reduced operator; choose 'dep' or 'dis'")
        b.keep_operator(part, red, delta, c)


def basis_with_operators(mesh: Mesh, options: CorrespondenceOptions = _DEFAULTS, *,
                         k: int | None = None, k_ops: int | None = None,
                         parts: Sequence[str] | None = None,
                         distances: np.ndarray | None = None,
                         progress=None, cancel=None) -> Basis:
    """A basis with the 'dep' / 'dis' operators reduced onto it, computing the geodesic
    distances if they are not given and dropping them afterwards.

    What :func:`fmap_match` needs for ``operator='lbo+dep'`` without keeping an N x N matrix:
    pass the result in ``bases=`` and leave the distances out. The sizes and operators default
    to what ``options`` need (:attr:`~CorrespondenceOptions.basis_size`,
    :attr:`~CorrespondenceOptions.operator_size`, :attr:`~CorrespondenceOptions.operator_parts`);
    δ, c and how geodesics are computed are the options'. ``progress(fraction, stage)``
    and ``cancel()`` as in :func:`dep_core.compute_descriptor` (cancelling raises
    :class:`dep_core.core.errors.Cancelled`).
    """
    from ..core.geodesics import geodesic_distances

    o = options
    k = o.basis_size if k is None else k
    k_ops = o.operator_size if k_ops is None else k_ops
    parts = o.operator_parts if parts is None else tuple(parts)
    rep = Reporter(progress, cancel)
    if distances is None and parts:
        g = geodesic_distances(mesh, o.geodesic, float64=o.float64, jobs=o.jobs,
                               progress=rep.sub(0.0, 0.7), cancel=cancel)
    else:
        g = distances
    rep(0.7, "basis")
    b = basis(mesh, k)
    rep(0.85, "DEP operator")
    reduce_operators(b, g, min(k_ops, k), parts, o.delta, o.c)
    rep(1.0, "DEP operator")
    return b


def _kept(b: Basis, part: str, k: int, delta: float, c: float) -> np.ndarray:
    """The kept reduction of ``part`` on ``b``, its top-left k x k block."""
    hit = b.kept_operator(part, delta, c)
    if hit is None or hit.shape[0] < k:
        raise ParameterError(
            f"{b.mesh.name}: the {part!r} operator needs the geodesic distances of both "
            f"meshes (distances_a, distances_b) or a reduction of size >= {k} "
            "(fmaps.reduce_operators)")
    return hit[:k, :k]


@dataclass
class ReducedDescriptors:
    """One mesh's descriptors reduced onto its basis at size k (:func:`reduce_descriptors`):
    what :func:`fmap_problem` needs of them, once for every map size up to k.

    Every reduction's row and column i belong to eigenfunction i alone, so the reduction at a
    smaller size is the top-left block (:meth:`block`): several map sizes share one.
    """

    k: int
    coefficients: np.ndarray               # (k, p)  Φ⁺ d
    products: np.ndarray | None            # (p, k, k)  Φ⁺ diag(d) Φ
    orientation: np.ndarray | None         # (p, k, k)  Φ⁺ O_d Φ

    def block(self, k: int) -> ReducedDescriptors:
        """The reductions at size ``k`` <= :attr:`k` (views, no copies)."""
        if k > self.k:
            raise ParameterError(f"descriptors reduced at size {self.k}, not {k}")
        return ReducedDescriptors(
            k, self.coefficients[:k],
            None if self.products is None else self.products[:, :k, :k],
            None if self.orientation is None else self.orientation[:, :k, :k])


def reduce_descriptors(b: Basis, desc: np.ndarray, k: int,
                       options: CorrespondenceOptions = _DEFAULTS) -> ReducedDescriptors:
    """The descriptors' coefficients and, when ``options`` weigh them, their product and
    orientation operators at size ``k`` (:func:`descriptor_operators`,
    :func:`orientation_operators`): reduce once at the largest map size and pass the result
    to every :func:`fmap_problem` (the orientation operators' gradients, per face and
    descriptor, are most of a map's assembly at 12,500 vertices)."""
    k = min(int(k), b.k)
    desc = np.asarray(desc, dtype=np.float64)
    return ReducedDescriptors(
        k, b.project(desc, k),
        descriptor_operators(b, desc, k) if options.w_dcomm > 0 else None,
        orientation_operators(b, desc, k)
        if options.orientation != "none" and options.w_orient > 0 else None)


def fmap_problem(basis_a: Basis, basis_b: Basis, desc_a: np.ndarray, desc_b: np.ndarray,
                 options: CorrespondenceOptions, k: int | tuple[int, int] | None = None, *,
                 reduced: tuple[ReducedDescriptors, ReducedDescriptors] | None = None
                 ) -> FmapProblem:
    """Assemble the quadratic energy of C (k_B x k_A) for descriptors already normalised.

    ``options`` give the terms and weights (their operator must be concrete, not 'auto':
    :meth:`CorrespondenceOptions.resolved`); the 'dep' / 'dis' operators are read from the
    bases' kept reductions (:func:`reduce_operators`). ``k``: the map size (or (k_A, k_B)),
    by default the options' first. ``reduced``: both meshes' descriptors already reduced at
    this size or larger (:func:`reduce_descriptors`, same options), instead of reducing
    ``desc_a`` / ``desc_b`` here.
    """
    o = options
    if o.operator == "auto":
        raise ParameterError("fmap_problem needs a concrete operator; resolve 'auto' first "
                             "(CorrespondenceOptions.resolved)")
    k = o.k[0] if k is None else k
    ka, kb = (k, k) if np.isscalar(k) else k
    ka, kb = min(int(ka), basis_a.k), min(int(kb), basis_b.k)
    if reduced is None:
        reduced = (reduce_descriptors(basis_a, desc_a, ka, o),
                   reduce_descriptors(basis_b, desc_b, kb, o))
    ra, rb = reduced[0].block(ka), reduced[1].block(kb)
    F_a, F_b = ra.coefficients, rb.coefficients
    terms = {}
    H_d, lin = _normalised(*_hess_descr(F_a, F_b))
    H = o.w_descr * H_d
    lin = o.w_descr * lin
    terms["descr"] = o.w_descr
    if o.w_dcomm > 0:
        H += o.w_dcomm * _normalised(_hess_comm(ra.products, rb.products))[0]
        terms["dcomm"] = o.w_dcomm
    parts = o.operator.split("+")
    if "lbo" in parts and o.w_lap > 0:
        mask = lbo_mask(basis_a.evals[:ka], basis_b.evals[:kb], LBO_MASK)
        H[np.diag_indices_from(H)] += o.w_lap * (mask / max(mask.mean(), 1e-300)).ravel()
        terms["lbo"] = o.w_lap
    for part in (p for p in parts if p in ("dep", "dis")):
        oa = _kept(basis_a, part, ka, o.delta, o.c)
        ob = _kept(basis_b, part, kb, o.delta, o.c)
        H += o.w_op * _normalised(_hess_comm(oa[None], ob[None]))[0]
        terms[part] = o.w_op
    if o.orientation != "none" and o.w_orient > 0:
        wa, wb = ra.orientation, rb.orientation
        if o.orientation == "reversing":
            wb = -wb
        H += o.w_orient * _normalised(_hess_comm(wa, wb))[0]
        terms["orient"] = o.w_orient
    # constants map to constants: C[:, 0] = ±e_0 (the sign of both first eigenvectors)
    first = np.zeros(kb)
    first[0] = np.sign(basis_a.evecs[:, 0].sum() * basis_b.evecs[:, 0].sum()) or 1.0
    return FmapProblem(ka, kb, H, lin, first, terms)


def solve_fmap(problem: FmapProblem, x0: np.ndarray | None = None,
               maxiter: int = 2000) -> np.ndarray:
    """Minimise ``½ xᵀHx − linᵀx`` over C with the first column fixed (scipy L-BFGS-B)."""
    ka, kb = problem.ka, problem.kb
    free = np.ones((kb, ka), dtype=bool)
    free[:, 0] = False
    fi = np.flatnonzero(free.ravel())
    fixed = np.zeros(kb * ka)
    fixed[np.arange(kb) * ka] = problem.first_col
    Hff = problem.H[np.ix_(fi, fi)]
    lin_f = problem.lin[fi] - problem.H[fi] @ fixed
    # Jacobi scaling (x = y / sqrt(diag H)): the same minimiser, far fewer L-BFGS iterations
    d = np.sqrt(np.maximum(np.diag(Hff), 1e-12 * max(np.diag(Hff).max(), 1e-300)))
    Hs = np.ascontiguousarray(Hff / d[:, None] / d[None, :])
    ls = lin_f / d

    def fun(y):
        hy = Hs @ y
        return 0.5 * y @ hy - ls @ y, hy - ls

    start = np.zeros(fi.size) if x0 is None else np.asarray(x0, float).ravel()[fi] * d

    # small matrix-vector products: one BLAS thread is 20x faster on a shared 2-core machine
    with one_blas_thread():
        res = sopt.minimize(fun, start, jac=True, method="L-BFGS-B",
                            options=dict(maxiter=maxiter, ftol=1e-14, gtol=1e-9))
    problem.terms["lbfgs_iterations"] = int(res.nit)
    y = res.x / d
    x = fixed.copy()
    x[fi] = y
    return x.reshape(kb, ka)


def functional_map(basis_a: Basis, basis_b: Basis, desc_a, desc_b,
                   options: CorrespondenceOptions, k: int | None = None) -> np.ndarray:
    """The functional map C (k_B x k_A) from descriptor and operator constraints.

    As :func:`fmap_problem` (a concrete operator); descriptors are used as given (see
    :func:`fmap_match` for the pooled normalisation).
    """
    return solve_fmap(fmap_problem(basis_a, basis_b, np.asarray(desc_a, float),
                                   np.asarray(desc_b, float), options, k))


# ------------------------------------------------------------------------------------------------
# point-to-point maps (the conversions and refinements: :mod:`.refine`)
# ------------------------------------------------------------------------------------------------

def orientation_score(mesh_a: Mesh, mesh_b: Mesh, target_idx: np.ndarray) -> float:
    """How orientation-preserving a point map A → B is, in [−1, 1]: ``2 c − 1`` for the
    :func:`~dep_core.correspondence.orientation.orientation_consistency` c (about +1 for a
    good orientation-preserving map, about −1 for its left-right flip)."""
    return 2.0 * orientation_consistency(mesh_a, mesh_b, target_idx) - 1.0


# ------------------------------------------------------------------------------------------------
# the pipeline
# ------------------------------------------------------------------------------------------------

def _prepare_descriptors(desc_a, desc_b, max_descriptors: int):
    a, b = normalize_descriptors(desc_a, desc_b, "zscore")
    keep = np.flatnonzero(np.abs(a).sum(0) + np.abs(b).sum(0) > 0)  # drop constant columns
    if max_descriptors and keep.size > max_descriptors:
        keep = keep[np.unique(np.linspace(0, keep.size - 1, max_descriptors).round()
                              .astype(int))]
    return a[:, keep], b[:, keep]


def _with_landmarks(mesh_a: Mesh, mesh_b: Mesh, da, db, landmarks, distances_a, distances_b):
    """The descriptors with the landmarks' functions appended (pooled z-scores, scaled by
    :data:`dep_core.correspondence.landmarks.WEIGHT`), after the column selection."""
    from .landmarks import WEIGHT, landmark_functions

    fa = landmark_functions(mesh_a, landmarks[:, 0], distances_a)
    fb = landmark_functions(mesh_b, landmarks[:, 1], distances_b)
    fa, fb = normalize_descriptors(fa, fb, "zscore")
    return np.hstack([da, WEIGHT * fa]), np.hstack([db, WEIGHT * fb])


def _solve_and_refine(ba, bb, da, db, options: CorrespondenceOptions, k: int, k_final: int,
                      t: dict, report, landmarks: np.ndarray | None = None, reduced=None):
    """One candidate: the map of size k, then spectral ICP and/or ZoomOut to k_final (every
    point map keeping the landmarks); ``reduced``: the descriptors reduced for every size
    (:func:`reduce_descriptors`)."""
    o = options
    t0 = time.perf_counter()
    prob = fmap_problem(ba, bb, da, db, o, k, reduced=reduced)
    t["assemble"] = t.get("assemble", 0.0) + time.perf_counter() - t0
    t0 = time.perf_counter()
    C = solve_fmap(prob)
    t["solve"] = t.get("solve", 0.0) + time.perf_counter() - t0
    t0 = time.perf_counter()
    if o.icp:
        C, tgt, dist = icp_refine(C, ba, bb, landmarks=landmarks)
    report(0.2, f"functional map k = {k}")
    if o.zoomout and k_final > min(C.shape):
        C, tgt, dist = zoomout_refine(C, ba, bb, k_final, o.zoomout_step,
                                      report=report.sub(0.2, 1.0), landmarks=landmarks)
    elif not o.icp:
        tgt, dist = fmap_to_p2p(C, ba, bb)
        pin(tgt, landmarks)
    t["refine"] = t.get("refine", 0.0) + time.perf_counter() - t0
    return C, tgt, dist, prob


#: Shares of :func:`fmap_match`'s progress range, about those of its time on two 12,500-vertex
#: shapes (``dep match --method fmap``, measured): the bases and the DEP operator's
#: reductions, the descriptor terms, the sizes' maps and their ZoomOut to :data:`K_SELECT`, the
#: orientation decision, the final ZoomOut.
PROGRESS_SHARES = {"bases": 0.25, "terms": 0.1, "sizes": 0.25, "decide": 0.2, "final": 0.2}


def _progress_ranges(bases: bool, decide: bool, final: bool) -> dict[str, tuple[float, float]]:
    """Each stage's (start, end) in [0, 1]: the :data:`PROGRESS_SHARES` of the stages that run
    (``bases``: computed here; ``decide``; ``final``: a ZoomOut after the choice), scaled to
    fill the range (a stage that does not run gets an empty range at its place).

    >>> r = _progress_ranges(False, True, True)
    >>> r["bases"], r["terms"][0], r["final"][1]
    ((0.0, 0.0), 0.0, 1.0)
    """
    run = {"bases": bases, "terms": True, "sizes": True, "decide": decide, "final": final}
    total = sum(PROGRESS_SHARES[k] for k in run if run[k])
    out, at = {}, 0.0
    for k in PROGRESS_SHARES:
        width = PROGRESS_SHARES[k] / total if run[k] else 0.0
        out[k] = (at, min(at + width, 1.0))
        at += width
    return out


def fmap_match(mesh_a: Mesh, mesh_b: Mesh, desc_a, desc_b,
               options: CorrespondenceOptions = _DEFAULTS, *,
               distances_a: np.ndarray | None = None,
               distances_b: np.ndarray | None = None,
               bases: tuple[Basis, Basis] | None = None,
               info: dict | None = None, progress=None, cancel=None
               ) -> tuple[np.ndarray, np.ndarray]:
    """Dense map A → B by a functional map from descriptors (the whole pipeline).

    Parameters
    ----------
    mesh_a, mesh_b : Mesh
    desc_a, desc_b : (N_A, D), (N_B, D) raw descriptors (any kinds, the same columns on both),
        e.g. WKS and DEP16 side by side. Pooled z-scoring is applied here.
    options : CorrespondenceOptions
        Every parameter of the pipeline (map sizes, ZoomOut, operator, orientation, weights).
        Several sizes k: each is solved and refined by ZoomOut (steps of ``zoomout_step``) up
        to :data:`K_SELECT` (60); with the 'preserving' orientation the orientation is then
        decided (:func:`dep_core.correspondence.candidates.decide`), otherwise (or with
        ``decide_orientation=False``) the map with the best :func:`orientation_score` is kept
        (the largest for 'preserving', the smallest for 'reversing', the smallest embedding
        distance for 'none'); the map kept is refined on to k_final in steps of
        ``final_step``.
        ``operator='auto'`` here: 'lbo+dep' when both meshes' distances (or bases carrying the
        reduced DEP operator) are given, 'lbo' otherwise (:func:`dep_core.correspondence.pipeline.compute_correspondence` decides
        from the memory budget instead).
    distances_a, distances_b : (N, N) geodesic distances
        Needed by the 'dep' and 'dis' operators (:func:`dep_core.geodesic_distances`), unless
        ``bases`` carry their reductions (:func:`basis_with_operators`).
    bases : (Basis, Basis), optional
        Precomputed bases of at least k_final functions.
    info : dict, optional
        Filled with timings and the final functional map ``info['C']``.
    progress, cancel : callables, optional
        ``progress(fraction, stage)`` and ``cancel() -> bool`` as in
        :func:`dep_core.compute_descriptor`; a cancel raises :class:`dep_core.core.errors.Cancelled`
        between steps.

    Returns
    -------
    target_idx : (N_A,) int64, the vertex of B matched to each vertex of A
    distance : (N_A,) float64, the distance in the final spectral embedding

    Examples
    --------
    >>> import numpy as np, dep_core
    >>> from dep_core.correspondence.fmaps import fmap_match
    >>> m = dep_core.load_mesh("resources/demo_a.ply")                      # doctest: +SKIP
    >>> d = dep_core.compute_descriptor(m, dep_core.DescriptorSpec("wks")).values  # doctest: +SKIP
    >>> opts = dep_core.CorrespondenceOptions(operator="lbo")
    >>> tgt, dist = fmap_match(m, m, d, d, opts)                           # doctest: +SKIP
    >>> bool((tgt == np.arange(m.n_vertices)).mean() > 0.99)                # doctest: +SKIP
    True
    """
    t = {}
    t0 = time.perf_counter()
    desc_a = np.asarray(desc_a, dtype=np.float64)
    desc_b = np.asarray(desc_b, dtype=np.float64)
    for mesh, d, what in ((mesh_a, desc_a, "A"), (mesh_b, desc_b, "B")):
        if d.ndim != 2 or d.shape[0] != mesh.n_vertices:
            raise ParameterError(f"{mesh.name}: descriptor {what} has shape {d.shape}, expected "
                                 f"({mesh.n_vertices}, D)")
    if desc_a.shape[1] != desc_b.shape[1]:
        raise ParameterError(f"{mesh_a.name} / {mesh_b.name}: descriptors differ in width "
                             f"({desc_a.shape[1]} vs {desc_b.shape[1]})")
    o = options
    if o.n_keep:
        cols = np.unique(np.linspace(0, desc_a.shape[1] - 1, o.n_keep).round().astype(int))
        desc_a, desc_b = desc_a[:, cols], desc_b[:, cols]
    da, db = _prepare_descriptors(desc_a, desc_b, o.max_descriptors)
    ks = list(o.k)
    k_final, zoomout, orientation = o.k_final, o.zoomout, o.orientation
    rep = Reporter(progress, cancel)
    given = distances_a is not None and distances_b is not None
    decide = orientation == "preserving" and o.decide_orientation and len(ks) > 1
    # several sizes: each is refined to k_select only, the best one then to k_final
    k_sel = min(k_final, max(max(ks), K_SELECT)) if len(ks) > 1 else k_final
    span = _progress_ranges(bases is None or given, decide, zoomout and k_final > k_sel)
    if bases is None:
        rep(0.0, "bases")
        bases = (basis(mesh_a, o.basis_size), basis(mesh_b, o.basis_size))
    ba, bb = bases
    # 'auto': what the inputs allow (the memory policy is the pipeline's, which passes it resolved)
    o = o.resolved(given or all(b.kept_operator("dep", o.delta, o.c) is not None
                                for b in bases))
    operator = o.operator
    parts = [p for p in operator.split("+") if p in ("dep", "dis")]
    if given and parts:   # the operators from these distances, kept on the bases
        rep(0.3 * span["bases"][1], "DEP operator")   # after the bases: 0.3 of the time
        for b, g in ((ba, distances_a), (bb, distances_b)):
            reduce_operators(b, g, min(o.operator_size, b.k), parts, o.delta, o.c)
    t["basis"] = time.perf_counter() - t0
    lm = None
    if o.landmarks:
        from .landmarks import check_landmarks

        lm = check_landmarks(o.landmarks, mesh_a.n_vertices, mesh_b.n_vertices)
        da, db = _with_landmarks(mesh_a, mesh_b, da, db, lm, distances_a, distances_b)
    rep(span["terms"][0], "descriptor terms")
    cands, tried = [], []
    t0 = time.perf_counter()
    # once, at the largest size: every size's terms are its top-left blocks
    reduced = (reduce_descriptors(ba, da, max(ks), o), reduce_descriptors(bb, db, max(ks), o))
    t["assemble"] = time.perf_counter() - t0
    lo, hi = span["sizes"]
    rep(lo, "functional map")
    for i, size in enumerate(ks):
        C, tgt, dist, prob = _solve_and_refine(
            ba, bb, da, db, o, size, k_sel, t,
            report=rep.sub(lo + i * (hi - lo) / len(ks), lo + (i + 1) * (hi - lo) / len(ks)),
            landmarks=lm, reduced=reduced)
        cands.append(Candidate(f"k={size}", size, C, tgt, dist))
        if len(ks) == 1:
            break
        if not decide:
            if orientation == "none":
                quality = -float(dist.mean())
            else:
                sign = 1.0 if orientation == "preserving" else -1.0
                quality = sign * orientation_score(mesh_a, mesh_b, tgt)
            tried.append((size, quality))
            cands[-1].consistency = quality
    if decide:
        t0 = time.perf_counter()
        from .candidates import REPAIR_SUBSAMPLE
        from .candidates import decide as decide_orientation

        def refine(point_map, k):
            return zoomout_refine(fmap_from_p2p(point_map, ba, bb, k, k), ba, bb, k_sel,
                                  o.zoomout_step, subsample=REPAIR_SUBSAMPLE, landmarks=lm)

        best = decide_orientation(cands, ba, bb, refine, da, db, distances_a, distances_b, lm,
                                  rep.sub(*span["decide"]))
        t["decide"] = time.perf_counter() - t0
        tried = [(c.k, c.consistency) for c in cands]
    else:
        best = max(cands, key=lambda c: c.consistency) if len(cands) > 1 else cands[0]
    C, tgt, dist = best.C, best.target, best.distance
    if zoomout and k_final > min(C.shape):
        t0 = time.perf_counter()
        C, tgt, dist = zoomout_refine(C, ba, bb, k_final, o.final_step,
                                      report=rep.sub(*span["final"]),
                                      landmarks=lm, start=tgt)
        t["refine"] = t.get("refine", 0.0) + time.perf_counter() - t0
    rep(1.0, "done")
    if info is not None:
        decision = {"chosen": best.name, "consistency": orientation_consistency(mesh_a, mesh_b,
                                                                                 tgt),
                    "candidates": [c.summary() for c in cands]} if decide else {}
        info.update(timings=t, C=C, terms=prob.terms, candidates=tried, operator=operator,
                    orientation=decision)
    return tgt, dist

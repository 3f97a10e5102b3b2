"""Point maps from functional maps and back, and the refinements that alternate them.

:func:`fmap_to_p2p` reads a functional map C (``k_B x k_A``) as a point map A → B: vertex x
goes to the vertex y of B whose transported embedding ``Φ_B[y] C`` is nearest to ``Φ_A[x]``
(the pull-back relation ``Φ_B C ≈ Π_{B→A} Φ_A`` read from A's side). :func:`fmap_from_p2p`
is its converse; ZoomOut (:func:`zoomout_refine`, Melzi et al. 2019) alternates them at growing
size, spectral ICP (:func:`icp_refine`, Ovsjanikov et al. 2012) at fixed size.
:mod:`dep_core.correspondence.fmaps` builds and solves the maps and re-exports these.

The bases are :class:`dep_core.correspondence.fmaps.Basis` objects (``evecs``, ``k``,
``project``: the :class:`Basis` protocol here); this module does not import fmaps, which
imports it.
"""
from __future__ import annotations

from typing import Protocol

import numpy as np

from ..core.matching import nearest_neighbours
from ..core.threads import one_blas_thread
from .landmarks import pin


class Basis(Protocol):
    """What the conversions need of a basis: :class:`dep_core.correspondence.fmaps.Basis`
    (named by its role here, since fmaps imports this module)."""

    evecs: np.ndarray

    @property
    def k(self) -> int: ...

    def project(self, f: np.ndarray, k: int | None = None) -> np.ndarray: ...


def fmap_to_p2p(C: np.ndarray, basis_a: Basis, basis_b: Basis
                ) -> tuple[np.ndarray, np.ndarray]:
    """Point map A → B of a functional map C (k_B x k_A): for each vertex x of A, the vertex y
    of B whose transported embedding ``Φ_B[y] C`` is nearest to ``Φ_A[x]``.

    ``Φ_B C ≈ Π Φ_A`` is the pull-back relation of C (row y of ``Φ_B C`` is the A-embedding of
    the point y comes from); reading it from A's side gives a map A → B (pyFM's default
    conversion). Transporting A's embeddings instead (``Φ_A[x] Cᵀ`` against ``Φ_B``) assumes
    an orthogonal C and is markedly worse for fitted maps, which shrink (measured on FAUST).

    Returns ``(target_idx (N_A,), distance (N_A,))``, the distance in A's spectral embedding.
    Exact for a map T built by :func:`fmap_from_p2p` with full bases and equal vertex areas
    (e.g. a permuted copy).
    """
    kb, ka = C.shape
    return nearest_neighbours(basis_a.evecs[:, :ka], basis_b.evecs[:, :kb] @ C)


def fmap_from_p2p(target_idx: np.ndarray, basis_a: Basis, basis_b: Basis, ka: int,
                  kb: int) -> np.ndarray:
    """C (k_B x k_A) of a point map T: A → B, ``C = (Φ_A⁺ Φ_B[T])ᵀ``: the adjoint of the
    pull-back ``f ↦ f ∘ T``, so that :func:`fmap_to_p2p` inverts it."""
    return basis_a.project(basis_b.evecs[np.asarray(target_idx), :kb], ka).T


def zoomout_refine(C: np.ndarray, basis_a: Basis, basis_b: Basis, k_final: int, step: int = 5,
                   subsample: int | None = None, seed: int = 0, report=None,
                   landmarks: np.ndarray | None = None, start: np.ndarray | None = None
                   ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """ZoomOut (Melzi et al. 2019): p2p ↔ C at sizes growing by ``step`` up to ``k_final``.

    ``subsample``: the intermediate steps use this many source vertices (a fixed random
    sample), C from them by least squares (``Φ_B[T(S)] C ≈ Φ_A[S]``, the relation
    :func:`fmap_to_p2p` reads); the last conversion is over every vertex.

    ``report``: a :class:`dep_core.core.progress.Reporter` told each step (and checked for cancel).
    ``landmarks``: (L, 2) pairs ``a -> b`` every point map of the refinement keeps
    (:func:`dep_core.correspondence.landmarks.pin`). ``start``: the point map of C itself
    (:func:`fmap_to_p2p`, landmarks pinned), if the caller has it (one conversion fewer;
    without subsampling only).

    Returns ``(C, target_idx, distance)`` at the final size.
    """
    kb, ka = C.shape
    k_final = min(k_final, basis_a.k, basis_b.k)
    n_a = basis_a.evecs.shape[0]
    k0 = min(ka, kb)

    def step_done(k):
        if report is not None:
            report((k - k0) / max(k_final - k0, 1), f"ZoomOut k = {k}")

    if subsample is None or subsample >= n_a:
        if start is None:
            tgt, dist = fmap_to_p2p(C, basis_a, basis_b)
            pin(tgt, landmarks)
        else:
            tgt, dist = np.asarray(start), None
        k = min(ka, kb)
        while k < k_final:
            step_done(k)
            k = min(k + step, k_final)
            C = fmap_from_p2p(tgt, basis_a, basis_b, k, k)
            tgt, dist = fmap_to_p2p(C, basis_a, basis_b)
            pin(tgt, landmarks)
        if dist is None:   # started from ``start`` and no step: the distances of C's own map
            tgt, dist = fmap_to_p2p(C, basis_a, basis_b)
            pin(tgt, landmarks)
        return C, tgt, dist

    S = np.sort(np.random.default_rng(seed).choice(n_a, int(subsample), replace=False))
    phi_a, phi_b = basis_a.evecs, basis_b.evecs
    tgt_s, _ = nearest_neighbours(phi_a[S, :ka], phi_b[:, :kb] @ C)
    k = min(ka, kb)
    # small least-squares problems: one BLAS thread (threads only contend on a shared machine)
    with one_blas_thread():
        while k < k_final:
            step_done(k)
            k = min(k + step, k_final)
            C = np.linalg.lstsq(phi_b[tgt_s, :k], phi_a[S, :k], rcond=None)[0]  # (k_B, k_A)
            tgt_s, _ = nearest_neighbours(phi_a[S, :k], phi_b[:, :k] @ C)
        C = np.linalg.lstsq(phi_b[tgt_s, :k], phi_a[S, :k], rcond=None)[0]
    tgt, dist = fmap_to_p2p(C, basis_a, basis_b)
    return C, pin(tgt, landmarks), dist


def icp_refine(C: np.ndarray, basis_a: Basis, basis_b: Basis, iters: int = 10,
               landmarks: np.ndarray | None = None
               ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Spectral ICP (Ovsjanikov et al. 2012) at fixed size: p2p, then the nearest orthogonal
    C (Procrustes through an SVD) of ``fmap_from_p2p``; returns ``(C, target_idx, distance)``.
    ``landmarks`` as in :func:`zoomout_refine`."""
    kb, ka = C.shape
    tgt, dist = fmap_to_p2p(C, basis_a, basis_b)
    pin(tgt, landmarks)
    for _ in range(iters):
        u, _, vt = np.linalg.svd(fmap_from_p2p(tgt, basis_a, basis_b, ka, kb),
                                 full_matrices=False)
        C = u @ vt
        new, dist = fmap_to_p2p(C, basis_a, basis_b)
        pin(new, landmarks)
        if np.array_equal(new, tgt):
            break
        tgt = new
    return C, tgt, dist

"""The one entry point for a dense correspondence A → B, where the operator policy lives.

``dep match --method fmap`` and the viewer's Tools ▸ Compute correspondence both call
:func:`compute_correspondence`. The policy, decided here and nowhere else: with
``operator='auto'``, the DEP score operator joins the Laplacian ('lbo+dep') when both meshes fit
the exact N x N path (the memory budget of docs/SPEC.md §5, ``exact``, ``proxy``), and the
Laplacian is used alone ('lbo') when either would need a proxy. Geodesic distances the caller
already has (the command line computes them once for the DEP descriptor) are used as given;
otherwise each mesh's distances are computed, reduced onto its spectral basis and dropped, so no
N x N matrix outlives its mesh's turn.
"""
from __future__ import annotations

import time
from dataclasses import dataclass, field, replace

import numpy as np

from ..core.errors import DepError
from ..core.mesh import Mesh
from ..core.progress import CancelCheck, ProgressCallback, Reporter
from ..core.proxy import choose_proxy
from . import fmaps
from .options import CorrespondenceOptions

#: The defaults (a frozen dataclass: one shared instance is safe).
_DEFAULT_OPTIONS = CorrespondenceOptions()

#: Descriptors ``dep match --method fmap`` computes when none is named: WKS100 and DEP16 side
#: by side (the combination measured in docs/results/fmaps).
DEFAULT_DESCRIPTORS = ("wks", "dep")


@dataclass(frozen=True)
class Correspondence:
    """A dense map A → B and how it was made.

    Attributes
    ----------
    target : (N_A,) int64
        The vertex of B matched to each vertex of A.
    distance : (N_A,) float64
        Each match's distance in the final spectral embedding (the ``distance`` column of the
        ``dep match --method fmap`` CSV; smaller is a tighter match).
    operator : str
        The commutativity operator used ('lbo+dep' or 'lbo' under 'auto').
    fmap : (k_B, k_A) float64
        The final functional map C.
    options : CorrespondenceOptions
    timings : dict
        Seconds per stage (bases, operators, assemble, solve, refine, decide).
    seconds : float
        The whole computation's wall time.
    orientation : dict
        The orientation decision (:func:`dep_core.correspondence.fmaps.fmap_match`): the
        candidate that won (``chosen``), the final map's ``consistency`` (area share of A's
        triangles whose image keeps its orientation) and every ``candidates`` entry's name,
        size, consistency and distortion.
    """

    target: np.ndarray
    distance: np.ndarray
    operator: str
    fmap: np.ndarray
    options: CorrespondenceOptions
    timings: dict = field(default_factory=dict)
    seconds: float = 0.0
    orientation: dict = field(default_factory=dict)

    def errors(self, mesh_b: Mesh, truth: np.ndarray,
               symmetric: np.ndarray | None = None) -> np.ndarray:
        """Geodesic error on B of every match, per vertex of A (NaN where ``truth`` < 0).

        ``truth`` is A's ground-truth lookup into B (-1: no ground truth), as
        :func:`dep_core.correspondence_lookup` makes it; ``symmetric`` the same for the
        left-right symmetric ground truth, if any (the error is then the smaller of the two);
        errors are in units of sqrt(area of B) (docs/SPEC.md §8).
        """
        from .ground_truth import geodesic_error

        truth = np.asarray(truth, dtype=np.int64)
        err = np.full(self.target.shape[0], np.nan)
        have = np.flatnonzero(truth >= 0)
        if symmetric is not None:
            symmetric = np.asarray(symmetric, dtype=np.int64)
            have = have[symmetric[have] >= 0]
        if have.size:
            err[have] = geodesic_error(mesh_b, self.target[have], truth[have],
                                       None if symmetric is None else symmetric[have])
        return err


def fits_exact_path(mesh: Mesh, options: CorrespondenceOptions = _DEFAULT_OPTIONS) -> bool:
    """Whether ``mesh``'s N x N geodesics fit the exact path under ``options`` (no proxy).

    Examples
    --------
    >>> import dep_core
    >>> m = dep_core.mesh_from_arrays(*dep_core.icosphere(1))
    >>> fits_exact_path(m), fits_exact_path(m, CorrespondenceOptions(proxy=10))
    (True, False)
    """
    try:
        return choose_proxy(mesh.n_vertices, float64=options.float64, exact=options.exact,
                            proxy=options.proxy) is None
    except DepError:  # not even the exact path the user forced fits
        return False


def choose_operator(mesh_a: Mesh, mesh_b: Mesh,
                    options: CorrespondenceOptions = _DEFAULT_OPTIONS) -> str:
    """The commutativity operator :func:`compute_correspondence` will use (the policy)."""
    if options.operator != "auto":
        return options.operator
    return options.resolved(fits_exact_path(mesh_a, options)
                            and fits_exact_path(mesh_b, options)).operator


def correspondence_basis(mesh: Mesh, options: CorrespondenceOptions = _DEFAULT_OPTIONS, *,
                         distances: np.ndarray | None = None,
                         progress: ProgressCallback | None = None,
                         cancel: CancelCheck | None = None) -> fmaps.Basis:
    """What :func:`compute_correspondence` needs of one mesh besides its descriptors: its
    Laplace–Beltrami basis with, when the mesh fits the exact path, the 'dep' / 'dis'
    operators of ``options`` reduced onto it.

    ``distances``: the mesh's geodesic distances (those of ``options.geodesic`` and
    ``options.float64``) if the caller has them, e.g. from its DEP descriptor
    (``compute_descriptor(..., on_distances=...)``); otherwise they are computed (when an
    operator needs them) and dropped. Keep the small result instead of the N x N matrix and
    pass two in ``compute_correspondence(..., bases=...)``.

    Examples
    --------
    >>> import dep_core
    >>> m = dep_core.mesh_from_arrays(*dep_core.icosphere(2))
    >>> b = dep_core.correspondence_basis(m, dep_core.CorrespondenceOptions(k=10, k_final=20))
    >>> b.evecs.shape, b.kept_operator("dep").shape
    ((162, 20), (10, 10))
    """
    parts = options.operator_parts if fits_exact_path(mesh, options) else ()
    return fmaps.basis_with_operators(mesh, options, parts=parts, distances=distances,
                                      progress=progress, cancel=cancel)


def _serves(b: fmaps.Basis | None, mesh: Mesh, options: CorrespondenceOptions,
            parts: tuple[str, ...]) -> bool:
    """Whether a basis given to :func:`compute_correspondence` is this mesh's and has what
    ``options`` need (the basis size, the operators' reductions at their size)."""
    if b is None or (b.mesh is not mesh and b.mesh.content_hash() != mesh.content_hash()):
        return False
    if b.k < min(options.basis_size, mesh.n_vertices - 1):
        return False
    for part in parts:
        kept = b.kept_operator(part, options.delta, options.c)
        if kept is None or kept.shape[0] < min(options.operator_size, b.k):
            return False
    return True


def compute_correspondence(mesh_a: Mesh, mesh_b: Mesh, desc_a, desc_b,
                           options: CorrespondenceOptions = _DEFAULT_OPTIONS, *,
                           distances: tuple[np.ndarray, np.ndarray] | None = None,
                           bases: tuple[fmaps.Basis | None, fmaps.Basis | None] | None = None,
                           progress: ProgressCallback | None = None,
                           cancel: CancelCheck | None = None) -> Correspondence:
    """A dense map A → B by a functional map from descriptors (the whole pipeline).

    Parameters
    ----------
    mesh_a, mesh_b : Mesh
    desc_a, desc_b : (N_A, D), (N_B, D) raw descriptors (any kinds, the same columns on both),
        e.g. WKS and DEP16 side by side; pooled z-scoring is applied inside.
    options : CorrespondenceOptions
    distances : (G_A, G_B), optional
        Both meshes' geodesic distances, if the caller already has them; used by the 'dep' and
        'dis' operators instead of computing them again.
    bases : (Basis or None, Basis or None), optional
        Either mesh's :func:`correspondence_basis` for these options, if the caller made it
        earlier (the viewer, from its DEP descriptor's distances): used as it is, so neither
        that mesh's spectrum nor its operators (nor its geodesics) are computed again; one
        that does not fit (another mesh, too small, an operator missing) is ignored. With
        ``distances`` given, plain bases (:func:`dep_core.correspondence.fmaps.basis`, e.g.
        the spectrum the caller's WKS came from) serve as well: the operators are reduced
        onto them from the distances.
    progress, cancel : callables, optional
        ``progress(fraction, stage)`` and ``cancel() -> bool`` as in
        :func:`dep_core.compute_descriptor`; a cancel raises :class:`dep_core.Cancelled`
        between steps.

    Returns
    -------
    Correspondence

    Examples
    --------
    >>> import numpy as np, dep_core
    >>> m = dep_core.mesh_from_arrays(*dep_core.icosphere(2))
    >>> d = dep_core.compute_descriptor(m, dep_core.DescriptorSpec("wks", dim=20, eigs=40)).values
    >>> opts = dep_core.CorrespondenceOptions(k=10, k_final=20)
    >>> res = dep_core.compute_correspondence(m, m, d, d, opts)
    >>> res.operator, res.target.shape == (m.n_vertices,)
    ('lbo+dep', True)
    """
    t0 = time.perf_counter()
    rep = Reporter(progress, cancel)
    concrete = replace(options, operator=choose_operator(mesh_a, mesh_b, options))
    parts = concrete.operator_parts
    ga, gb = distances if distances is not None else (None, None)
    meshes = (mesh_a, mesh_b)
    # with the distances given, fmap_match reduces the operators onto the bases itself
    given = [b if _serves(b, m, concrete, () if distances is not None else parts) else None
             for b, m in zip(bases or (None, None), meshes)]
    share = 0.0  # of the progress range taken by the operators' geodesics
    timings: dict = {}
    if distances is not None and not all(given):
        given = [None, None]   # the distances given make both (fmap_match)
    elif distances is None and (any(given) or parts):
        # each missing basis built here, its geodesics (if an operator needs them) dropped
        t1 = time.perf_counter()
        todo = [i for i in range(2) if given[i] is None]
        share = (0.5 if parts else 0.1) * len(todo) / 2
        for n, i in enumerate(todo):
            part, slot = rep.sub(share * n / len(todo), share * (n + 1) / len(todo)), "AB"[i]
            given[i] = fmaps.basis_with_operators(
                meshes[i], concrete, parts=parts,
                progress=lambda f, stage, part=part, slot=slot: part(f, f"{slot}: {stage}"),
                cancel=cancel)
        timings["operators"] = time.perf_counter() - t1
    bases = tuple(given) if all(given) else None
    info: dict = {}
    target, distance = fmaps.fmap_match(mesh_a, mesh_b, desc_a, desc_b, concrete,
                                        distances_a=ga, distances_b=gb, bases=bases, info=info,
                                        progress=rep.sub(share, 1.0), cancel=cancel)
    timings.update(info.get("timings", {}))
    return Correspondence(np.asarray(target, dtype=np.int64),
                          np.asarray(distance, dtype=np.float64), concrete.operator, info["C"],
                          options, timings, time.perf_counter() - t0,
                          info.get("orientation", {}))

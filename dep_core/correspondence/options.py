"""The options of a dense correspondence, in one frozen dataclass.

:class:`CorrespondenceOptions` is to :func:`~dep_core.correspondence.pipeline.compute_correspondence`
what :class:`~dep_core.core.descriptors.DescriptorSpec` is to descriptors: every parameter of the
functional-map pipeline, validated once, hashable, written into provenance as a dict.
"""
from __future__ import annotations

from dataclasses import asdict, dataclass, replace

from ..core.errors import ParameterError

#: Commutativity operators (docs/SPEC.md §5: ``dep match --method fmap``), plus ``'auto'``.
OPERATORS = ("none", "lbo", "dep", "dis", "lbo+dep", "lbo+dis")
#: What ``'auto'`` becomes when both meshes fit the exact N x N path.
DEFAULT_OPERATOR = "lbo+dep"
ORIENTATIONS = ("preserving", "reversing", "none")


@dataclass(frozen=True)
class CorrespondenceOptions:
    """How a dense map A → B is computed from two shapes' descriptors.

    The defaults were chosen on FAUST_5k_BCICP inter-subject pairs (docs/results/fmaps).

    Parameters
    ----------
    k : int or tuple of int
        Sizes of the optimised map; several: each is solved and refined, the most
        orientation-consistent point map wins (:func:`dep_core.correspondence.fmaps.fmap_match`).
    k_final, zoomout_step, zoomout : ZoomOut refinement from k to k_final (on by default).
    final_step : int
        With several sizes, the step of the ZoomOut that refines the chosen map to k_final
        (``zoomout_step`` is that of the candidates' ZoomOuts, which decide the orientation:
        a coarser step there changes which candidate wins; after the choice, steps of 10 are
        as accurate as steps of 5 on the tuning pairs at half the nearest-neighbour searches).
    icp : bool
        Spectral ICP at size k before ZoomOut (off by default).
    operator : {'auto', 'lbo', 'dep', 'dis', 'lbo+dep', 'lbo+dis', 'none'}
        Commutativity operator(s); 'dep' is the DEP score operator Š with (delta, c), 'dis' the
        geodesic-distance operator. 'auto' (default): 'lbo+dep' when both meshes fit the exact
        N x N path (the memory budget, ``exact``, ``proxy``), 'lbo' otherwise.
    orientation : {'preserving', 'reversing', 'none'}
        Ren et al.'s orientation term; 'reversing' expects B to be a mirror image of A.
    w_descr, w_dcomm, w_lap, w_op, w_orient : float
        Weights of the normalised terms (descriptors, descriptor commutativity, Laplacian, the
        'dep'/'dis' operator, orientation).
    delta, c : float
        Scale and regularisation of the DEP operator.
    max_descriptors : int
        At most this many descriptor columns (evenly spaced) enter the operators.
    n_keep : int, optional
        Keep only n evenly spaced columns of each descriptor first (the paper's Fig. 9 uses 6).
    geodesic, float64, jobs :
        How the operator's geodesic distances are computed when they are needed and not given
        (as for descriptors: ``dep compute --geodesic/--float64/--jobs``).
    exact, proxy :
        The descriptor path's choices (``--exact``, ``--proxy K``): a mesh "fits the exact
        path" when no proxy would be used for it.
    landmarks : tuple of (a, b)
        Known pairs (0-based vertex a of A goes to vertex b of B): functions to preserve and
        hard constraints of every point map (:mod:`dep_core.correspondence.landmarks`).
    decide_orientation : bool
        With the 'preserving' orientation and several sizes, decide the orientation: measure
        each size's map and its repairs (consistency, anchor distortion, descriptor residual)
        and keep the one :func:`dep_core.correspondence.candidates.choose` picks (False: the
        size whose map keeps the orientation best, as before).

    Examples
    --------
    >>> CorrespondenceOptions(k=30).k
    (30,)
    >>> CorrespondenceOptions(operator="xyz")
    Traceback (most recent call last):
    ...
    dep_core.core.errors.ParameterError: unknown operator 'xyz'; choose one of ('auto', 'none', 'lbo', 'dep', 'dis', 'lbo+dep', 'lbo+dis')
    """

    k: int | tuple[int, ...] = (30, 40, 50)
    k_final: int = 150
    zoomout_step: int = 5
    final_step: int = 10
    zoomout: bool = True
    icp: bool = False
    operator: str = "auto"
    orientation: str = "preserving"
    w_descr: float = 1.0
    w_dcomm: float = 1.0
    w_lap: float = 0.1
    w_op: float = 0.1
    w_orient: float = 1.0
    delta: float = 1.0
    c: float = 0.1
    max_descriptors: int = 64
    n_keep: int | None = None
    geodesic: str = "dijkstra"
    float64: bool = False
    jobs: int | None = None
    exact: bool = False
    proxy: int | None = None
    landmarks: tuple[tuple[int, int], ...] = ()
    decide_orientation: bool = True

    def __post_init__(self):
        ks = (self.k,) if isinstance(self.k, (int, float)) else tuple(self.k)
        if not ks or any(int(x) != x or x < 1 for x in ks):
            raise ParameterError(f"map sizes k must be positive integers, got {self.k!r}")
        object.__setattr__(self, "k", tuple(int(x) for x in ks))
        for name in ("k_final", "zoomout_step", "final_step"):
            if int(getattr(self, name)) < 1:
                raise ParameterError(f"{name} must be >= 1, got {getattr(self, name)!r}")
        if self.operator not in ("auto",) + OPERATORS:
            raise ParameterError(f"unknown operator {self.operator!r}; choose one of "
                                 f"{('auto',) + OPERATORS}")
        if self.orientation not in ORIENTATIONS:
            raise ParameterError(f"unknown orientation {self.orientation!r}; choose one of "
                                 f"{ORIENTATIONS}")
        if not 0.0 < float(self.c) < 1.0:
            raise ParameterError(f"c must be in (0, 1), got {self.c!r}")
        if not 0.0 < float(self.delta) <= 1.0:
            raise ParameterError(f"delta must be in (0, 1], got {self.delta!r}")
        try:
            pairs = tuple((int(a), int(b)) for a, b in self.landmarks)
        except (TypeError, ValueError):
            raise ParameterError(f"landmarks must be pairs (a, b) of vertex indices, got "
                                 f"{self.landmarks!r}") from None
        if any(a < 0 or b < 0 for a, b in pairs):
            raise ParameterError(f"landmark vertex indices are 0-based, got {self.landmarks!r}")
        object.__setattr__(self, "landmarks", pairs)
        if self.exact and self.proxy:
            raise ParameterError("exact and proxy exclude each other")

    @property
    def basis_size(self) -> int:
        """How many eigenfunctions each shape's basis needs: the largest map size, or k_final
        when ZoomOut refines to it.

        >>> CorrespondenceOptions().basis_size, CorrespondenceOptions(zoomout=False).basis_size
        (150, 50)
        """
        return max(max(self.k), self.k_final if self.zoomout else 0)

    @property
    def operator_size(self) -> int:
        """The size the 'dep' / 'dis' operators are reduced to: the largest map size (every
        smaller map uses the top-left block)."""
        return max(self.k)

    @property
    def operator_parts(self) -> tuple[str, ...]:
        """The operators that need geodesic distances ('dep', 'dis'); for 'auto', those of
        :data:`DEFAULT_OPERATOR` (what 'auto' becomes at most).

        >>> CorrespondenceOptions().operator_parts, CorrespondenceOptions(operator="lbo").operator_parts
        (('dep',), ())
        """
        name = DEFAULT_OPERATOR if self.operator == "auto" else self.operator
        return tuple(p for p in name.split("+") if p in ("dep", "dis"))

    def resolved(self, operators_available: bool) -> CorrespondenceOptions:
        """These options with ``operator='auto'`` made concrete (the one place it is):
        :data:`DEFAULT_OPERATOR` when the 'dep' operator can be had for both shapes (their
        geodesics fit, or are given), 'lbo' otherwise.

        >>> CorrespondenceOptions().resolved(True).operator, CorrespondenceOptions().resolved(False).operator
        ('lbo+dep', 'lbo')
        """
        if self.operator != "auto":
            return self
        return replace(self, operator=DEFAULT_OPERATOR if operators_available else "lbo")

    def to_dict(self) -> dict:
        """The options as plain JSON values (provenance)."""
        d = asdict(self)
        d["k"] = list(self.k)
        d["landmarks"] = [list(p) for p in self.landmarks]
        return d

"""What is evaluated: the constants and variants of docs/SPEC.md §8, in one place.

The AUC sample (§8.5: 1000 sources, 200 negatives, seeds 0 and 1), the τ grid of the
geodesic-error curves (§8.6), the raw descriptors computed per shape and the variants compared
(§8.4), the FAUST subsets of ``--quick``, the sweep and the geodesic-method experiment (§8.8),
and the variants of the functional-map evaluation (§8.9). Nothing here computes anything.
"""
from __future__ import annotations

from dataclasses import dataclass, replace
from typing import TYPE_CHECKING

from ..correspondence.options import CorrespondenceOptions

if TYPE_CHECKING:     # the command line reads these constants to parse: no numpy then
    import numpy as np

# ---------------------------------------------------------------------------------------------
# the AUC sample and the curves (docs/SPEC.md §8.5, §8.6)
# ---------------------------------------------------------------------------------------------

N_SOURCES = 1000
N_NEGATIVES = 200
SOURCE_SEED = 0
NEGATIVE_SEED = 1
#: τ grid of the cumulative geodesic-error curves: from, to, points
#: (:data:`dep_core.evaluation.metrics.TAUS` is the array).
TAUS_GRID = (0.0, 0.25, 101)
#: Negatives per source kept for the pooled-threshold ROC diagnostic (first of the 200).
GLOBAL_NEGATIVES = 10

# ---------------------------------------------------------------------------------------------
# descriptors and variants (docs/SPEC.md §8.4)
# ---------------------------------------------------------------------------------------------

#: Raw descriptors computed per shape: name -> DescriptorSpec keyword arguments.
RAW = {
    "dep16": {"kind": "dep"},
    "dep100": {"kind": "dep", "scales": "uniform100"},
    "hks": {"kind": "hks", "dim": 100, "eigs": 100},
    "wks": {"kind": "wks", "dim": 100, "eigs": 100},
    "onestep": {"kind": "onestep"},
    "agd": {"kind": "agd"},
    "d": {"kind": "d"},
}
#: The raw descriptors of every dataset, and the ablations (only on ``--ablations-on``).
BASE_RAW = ("dep16", "dep100", "hks", "wks")
ABLATIONS = ("onestep", "agd", "d")


def raw_spec(raw: str, geodesic: str = "dijkstra"):
    """The :class:`~dep_core.core.descriptors.DescriptorSpec` of a raw descriptor of :data:`RAW`.

    Examples
    --------
    >>> s = raw_spec("dep100", "heat")
    >>> s.kind, len(s.scales), s.geodesic
    ('dep', 100, 'heat')
    """
    from ..core.dep import uniform_scales
    from ..core.descriptors import DescriptorSpec

    kw = dict(RAW[raw])
    if kw.pop("scales", None) == "uniform100":
        kw["scales"] = uniform_scales(100)
    if kw["kind"] not in ("hks", "wks"):
        kw["geodesic"] = geodesic
    return DescriptorSpec(**kw)


@dataclass(frozen=True)
class Variant:
    """How a pair is compared: which raw blocks, how normalised, area-scaled or not.

    ``blocks`` of more than one descriptor are z-scored per column with pooled statistics and
    each block divided by sqrt(its width), so every block weighs the same in the distance
    (``weighted=False``: plain concatenation of the z-scored columns).
    """

    name: str
    blocks: tuple[str, ...]
    normalization: str | None = None   # None: docs/SPEC.md §3 default of the kind
    unscaled: bool = False                # HKS/WKS on the mesh as given (area not 1)
    weighted: bool = True
    curves: bool = True                   # also geodesic-error curves (needs NN matching)


MAIN_VARIANTS = (
    Variant("DEP16", ("dep16",)),
    Variant("DEP100", ("dep100",)),
    Variant("HKS100", ("hks",)),
    Variant("WKS100", ("wks",)),
    Variant("HKS100 unscaled", ("hks",), unscaled=True, curves=False),
    Variant("WKS100 unscaled", ("wks",), unscaled=True, curves=False),
    Variant("1-step16", ("onestep",)),
    Variant("AGD16", ("agd",)),
    Variant("D16", ("d",)),
    Variant("DEP16+WKS100", ("dep16", "wks")),
    Variant("DEP16+HKS100+WKS100", ("dep16", "hks", "wks")),
)
MAIN_NAMES = tuple(v.name for v in MAIN_VARIANTS)
#: The variant of the geodesic-method experiment.
EXPERIMENT_VARIANT = MAIN_VARIANTS[0]


def sweep_variants() -> tuple[Variant, ...]:
    """The normalisation sweep: none/zscore/minmax for each single descriptor, and the
    combined descriptors without block weighting.

    Examples
    --------
    >>> [v.name for v in sweep_variants()][:3]
    ['DEP16 [none]', 'DEP16 [zscore]', 'DEP16 [minmax]']
    """
    out = []
    for v in MAIN_VARIANTS:
        if len(v.blocks) == 1:
            for norm in ("none", "zscore", "minmax"):
                out.append(Variant(f"{v.name} [{norm}]", v.blocks, norm, v.unscaled))
        else:
            out.append(Variant(f"{v.name} [unweighted]", v.blocks, "zscore", weighted=False))
    return tuple(out)


# ---------------------------------------------------------------------------------------------
# subsets (docs/SPEC.md §8.8)
# ---------------------------------------------------------------------------------------------

#: FAUST_orig shapes of ``--quick``: 1 intra and 2 inter pairs.
QUICK_FAUST = ("tr_reg_000", "tr_reg_001", "tr_reg_080")
#: FAUST_orig shapes of the normalisation sweep (2 subjects x 2 poses, plus subject 9): 3 intra
#: and 12 inter pairs.
SWEEP_FAUST = ("tr_reg_000", "tr_reg_005", "tr_reg_080", "tr_reg_085", "tr_reg_090",
               "tr_reg_095")
#: FAUST_orig shapes of the geodesic-method experiment (6 pairs).
EXPERIMENT_FAUST = ("tr_reg_000", "tr_reg_001", "tr_reg_080", "tr_reg_081")
#: Geodesic methods compared by the experiment (the errors always use Dijkstra).
EXPERIMENT_METHODS = ("dijkstra", "heat")

# ---------------------------------------------------------------------------------------------
# the functional-map evaluation (docs/SPEC.md §8.9)
# ---------------------------------------------------------------------------------------------

#: The paper's 6 columns of a 100-scale descriptor: scales 1, 20, 40, 60, 80 and 100.
PAPER_COLUMNS = (0, 19, 39, 59, 79, 99)
#: Rows of the map evaluation: dataset key, optional FAUST group.
MAP_ROWS = ("faust5k:intra", "faust5k:inter", "tosca", "catlion")
MAP_DATASETS = ("faust5k", "tosca", "catlion")
#: The paper's "whole FAUST" test: 10% intra- and 90% inter-subject pairs (Section 7.2).
PAPER_MIX = {"faust5k:intra": 0.1, "faust5k:inter": 0.9}
#: The figures' maps (k = 30) use the first functions of a basis of this many, as the published
#: tables were made: a larger solve's first functions differ in their last bits, and the
#: ill-conditioned maps of Fig. 11 (DEP alone) follow them. The pipeline's basis is its own
#: options' size (:attr:`MapVariant.basis_size`).
FIGURE_BASIS_SIZE = 110
#: Reductions of Š / the distance operator to this size serve every map size used here.
OPERATOR_SIZE = 50


@dataclass(frozen=True)
class MapVariant:
    """One way of computing a map: descriptor blocks and the map's options.

    ``blocks`` are raw descriptor names of :data:`RAW`; ``columns`` the columns kept of each
    (None: all of them).

    Examples
    --------
    >>> import numpy as np
    >>> raw = {"hks": np.tile(np.arange(100.0), (2, 1)), "wks": np.ones((2, 3))}
    >>> MapVariant("v", "fig9", ("hks", "wks"), None).descriptors(raw).shape
    (2, 103)
    """

    name: str
    figure: str                       # 'fig9', 'fig11' or 'pipeline'
    blocks: tuple[str, ...]
    columns: tuple[int, ...] | None
    options: CorrespondenceOptions = CorrespondenceOptions()  # noqa: RUF009 (frozen)

    @property
    def basis_size(self) -> int:
        """The size of the basis this variant's maps are computed on.

        >>> FIG9_VARIANTS[0].basis_size, PIPELINE_VARIANT.basis_size
        (110, 150)
        """
        if self.figure == "pipeline":
            return self.options.basis_size
        return max(FIGURE_BASIS_SIZE, self.options.basis_size)

    def descriptors(self, raw: dict) -> np.ndarray:
        import numpy as np

        cols = None if self.columns is None else np.asarray(self.columns)
        return np.hstack([raw[b] if cols is None else raw[b][:, cols] for b in self.blocks])


#: The paper's figures: one 30 x 30 map, spectral ICP, no ZoomOut, no orientation term.
FIGURE_OPTIONS = CorrespondenceOptions(k=30, zoomout=False, icp=True, orientation="none")

FIG9_VARIANTS = tuple(
    MapVariant(f"fig9 {label}", "fig9", (raw,), PAPER_COLUMNS,
               replace(FIGURE_OPTIONS, operator="lbo", w_dcomm=1.0))
    for label, raw in (("HKS", "hks"), ("WKS", "wks"), ("DEP", "dep100")))
FIG11_VARIANTS = tuple(
    MapVariant(f"fig11 {op.upper()}", "fig11", ("hks", "wks"), None,
               replace(FIGURE_OPTIONS, operator=op, w_dcomm=0.0))
    for op in ("lbo", "dep", "lbo+dep", "lbo+dis"))
PIPELINE_VARIANT = MapVariant("pipeline", "pipeline", ("wks", "dep16"), None,
                              CorrespondenceOptions(operator="lbo+dep"))
MAP_VARIANTS = FIG9_VARIANTS + FIG11_VARIANTS + (PIPELINE_VARIANT,)

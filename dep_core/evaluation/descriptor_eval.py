"""The paper's matching evaluation (Section 7.1, Table 2, Figs. 7, 8, 21) on real data.

Everything follows docs/SPEC.md §8:

* **Pairs** — FAUST_orig_6890: all 435 unordered pairs of its 30 shapes, ``tr_reg_i -> tr_reg_j``
  for ``i < j`` (intra = same subject ``index // 10``, inter = the rest); FAUST_5k_BCICP and
  TOSCA_Isometric_5k_BCICP: the pairs of ``test_pairs.txt`` whose two shapes are present, in the
  listed direction; cat_lion_pyFM: lion -> cat through ``lion2cat``; SHREC16_cuts_sample_DPFM:
  partial -> full through the ``.map``.
* **AUC** — sources: 1000 vertices drawn with ``numpy.random.default_rng(0).choice(..., replace=
  False)`` from the sorted distinct source vertices that have ground truth (all of them, in that
  order, if there are fewer); for each source 200 target vertices drawn with ``default_rng(1)
  .integers(0, N_B, (n_sources, 200))`` (uniform, with replacement). AUC = P(d(x, gt(x)) <
  d(x, y)) pooled over all (source, y) of all pairs, **ties counted as 1/2**; d is the Euclidean
  distance between (normalised, docs/SPEC.md §3) descriptors. The ROC curve drawn is the per-source
  ROC averaged vertically (its area is exactly this AUC).
* **Geodesic error** — of the nearest neighbour in descriptor space of every ground-truth source
  point: Dijkstra on the target's edge graph / sqrt(target area), the minimum over the true and
  the symmetric point where ``.sym.vts`` exists; curves for τ in [0, 0.25]; means over the
  ground-truth points.

Descriptors are computed once per shape through :func:`dep_core.compute_descriptor` and a
:class:`dep_core.DescriptorCache`; a shape's geodesics are computed once and serve its DEP-family
descriptors and, when it is a target, the geodesic errors.

``dep evaluate --all --out docs/results`` regenerates ``docs/results``; ``--quick`` is a subset.
"""
from __future__ import annotations

import argparse
import json
import math
import os
import sys
import time
from collections import defaultdict
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..core.errors import DepError, ParameterError
from ..core.matching import nearest_neighbours

# ---------------------------------------------------------------------------------------------
# protocol constants (docs/SPEC.md §8)
# ---------------------------------------------------------------------------------------------

N_SOURCES = 1000
N_NEGATIVES = 200
SOURCE_SEED = 0
NEGATIVE_SEED = 1
#: τ grid of the cumulative geodesic-error curves.
TAUS = np.linspace(0.0, 0.25, 101)
#: Negatives per source kept for the pooled-threshold ROC diagnostic (first of the 200).
GLOBAL_NEGATIVES = 10

#: The paper's Table 2 (AUC of ROC curves), the columns we can compare.
PAPER_TABLE2 = {
    "FAUST": {"HKS100": 0.8387, "WKS100": 0.8736, "DEP100": 0.9577},
    "FAUST intra": {"HKS100": 0.9258, "WKS100": 0.9176, "DEP100": 0.9635},
    "FAUST extra": {"HKS100": 0.8300, "WKS100": 0.8692, "DEP100": 0.9572},
    "MEAN (6 rows)": {"HKS100": 0.8132, "WKS100": 0.8645, "DEP100": 0.9385},
}

# ---------------------------------------------------------------------------------------------
# descriptors and variants
# ---------------------------------------------------------------------------------------------

#: Raw descriptors computed per shape: name -> DescriptorSpec keyword arguments.
RAW = {
    "dep16": dict(kind="dep"),
    "dep100": dict(kind="dep", scales="uniform100"),
    "hks": dict(kind="hks", dim=100, eigs=100),
    "wks": dict(kind="wks", dim=100, eigs=100),
    "onestep": dict(kind="onestep"),
    "agd": dict(kind="agd"),
    "d": dict(kind="d"),
}
ABLATIONS = ("onestep", "agd", "d")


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


def sweep_variants() -> tuple[Variant, ...]:
    """The normalisation sweep: none/zscore/minmax for each single descriptor, and the
    combined descriptors without block weighting."""
    out = []
    for v in MAIN_VARIANTS:
        if len(v.blocks) == 1:
            for norm in ("none", "zscore", "minmax"):
                out.append(Variant(f"{v.name} [{norm}]", v.blocks, norm, v.unscaled))
        else:
            out.append(Variant(f"{v.name} [unweighted]", v.blocks, "zscore", weighted=False))
    return tuple(out)


def _spec(raw: str, geodesic: str = "dijkstra"):
    from ..core.dep import uniform_scales
    from ..core.descriptors import DescriptorSpec

    kw = dict(RAW[raw])
    if kw.pop("scales", None) == "uniform100":
        kw["scales"] = uniform_scales(100)
    if kw["kind"] not in ("hks", "wks"):
        kw["geodesic"] = geodesic
    return DescriptorSpec(**kw)


def pair_features(variant: Variant, raw_a: dict, raw_b: dict, area_a: float = 1.0,
                  area_b: float = 1.0) -> tuple[np.ndarray, np.ndarray]:
    """The two shapes' descriptors as compared for ``variant`` (normalised, concatenated).

    Parameters
    ----------
    variant : Variant
    raw_a, raw_b : dict
        Raw descriptor arrays by name (``'dep16'``, ``'hks'``, ...), as stored in the cache.
    area_a, area_b : float
        Mesh areas; an ``unscaled`` variant divides the (unit-area) HKS/WKS by them, which is
        exactly HKS/WKS computed on the mesh as given (the eigenvalues scale by 1/area, the
        times and energies follow them, and φ² scales by 1/area).

    Examples
    --------
    >>> a = {"dep16": np.ones((3, 16))}; b = {"dep16": np.full((2, 16), 2.0)}
    >>> fa, fb = pair_features(Variant("DEP16", ("dep16",)), a, b)
    >>> float(np.linalg.norm(fa[0] - fb[0]))        # raw: sqrt(16)
    4.0
    """
    from ..core.matching import default_normalization, normalize_descriptors

    kind_of = {"dep16": "dep", "dep100": "dep", "onestep": "onestep", "agd": "agd", "d": "d",
               "hks": "hks", "wks": "wks"}
    pa, pb = [], []
    for block in variant.blocks:
        xa, xb = raw_a[block], raw_b[block]
        if variant.unscaled and block in ("hks", "wks"):
            xa, xb = xa / area_a, xb / area_b
        if len(variant.blocks) > 1:
            xa, xb = normalize_descriptors(xa, xb, variant.normalization or "zscore")
            if variant.weighted:
                w = 1.0 / math.sqrt(xa.shape[1])
                xa, xb = xa * w, xb * w
        else:
            norm = variant.normalization or default_normalization(kind_of[block])
            xa, xb = normalize_descriptors(xa, xb, norm)
        pa.append(xa)
        pb.append(xb)
    return np.hstack(pa), np.hstack(pb)


# ---------------------------------------------------------------------------------------------
# datasets and pairs
# ---------------------------------------------------------------------------------------------

@dataclass(frozen=True)
class Pair:
    """One source -> target pair with the files of its ground truth.

    ``gt`` is ``('identity',)``, ``('vts', a.vts, b.vts, b.sym.vts or None)`` or
    ``('map', file)``.
    """

    dataset: str
    source: str
    target: str
    gt: tuple
    group: str | None = None   # 'intra' / 'inter' for FAUST


@dataclass
class Dataset:
    key: str
    title: str
    shapes: dict            # name -> mesh path
    pairs: list
    ablations: bool = True

    def groups(self) -> list[str]:
        """Result rows: the dataset, then its intra/inter split if it has one."""
        out = [self.key]
        for g in ("intra", "inter"):
            if any(p.group == g for p in self.pairs):
                out.append(f"{self.key}:{g}")
        return out


DATASETS = ("faust", "faust5k", "tosca", "catlion", "shrec16")
TITLES = {"faust": "FAUST_orig_6890", "faust5k": "FAUST_5k_BCICP",
          "tosca": "TOSCA_Isometric_5k_BCICP", "catlion": "cat_lion_pyFM",
          "shrec16": "SHREC16_cuts_sample_DPFM"}
ROW_TITLES = {"faust": "FAUST_orig (all pairs)", "faust:intra": "FAUST_orig intra",
              "faust:inter": "FAUST_orig inter (paper: extra)", "faust5k": "FAUST_5k",
              "faust5k:intra": "FAUST_5k intra", "faust5k:inter": "FAUST_5k inter",
              "tosca": "TOSCA_Isometric_5k", "catlion": "cat-lion (non-isometric)",
              "shrec16": "SHREC'16 cuts (partial)"}


def _need(path: Path) -> Path:
    if not path.exists():
        raise DepError(f"{path}: not found (is --data the folder of the datasets?)")
    return path


def _faust_index(name: str) -> int:
    return int(name.rsplit("_", 1)[1])


def faust_orig(root, only: Sequence[str] | None = None) -> Dataset:
    """FAUST_orig_6890: every unordered pair ``i < j`` of the shapes present, identity GT.

    Examples
    --------
    >>> ds = faust_orig("/work/shared/data/FAUST_orig_6890")          # doctest: +SKIP
    >>> len(ds.pairs), sum(p.group == "intra" for p in ds.pairs)     # doctest: +SKIP
    (435, 135)
    """
    root = _need(Path(root))
    names = sorted(p.stem for p in root.glob("tr_reg_*.off"))
    if only is not None:
        names = [n for n in names if n in set(only)]
    if not names:
        raise DepError(f"{root}: no tr_reg_*.off meshes")
    pairs = []
    for i, a in enumerate(names):
        for b in names[i + 1:]:
            group = "intra" if _faust_index(a) // 10 == _faust_index(b) // 10 else "inter"
            pairs.append(Pair("faust", a, b, ("identity",), group))
    return Dataset("faust", TITLES["faust"], {n: root / f"{n}.off" for n in names}, pairs)


def read_test_pairs(path) -> list[tuple[str, str]]:
    """The ``(A, B)`` rows of a BCICP ``test_pairs.txt`` (whitespace-separated, blanks skipped).

    Examples
    --------
    >>> import tempfile, os
    >>> p = os.path.join(tempfile.mkdtemp(), "test_pairs.txt")
    >>> _ = open(p, "w").write("cat0\\tcat1\\n\\ncat0 cat2\\n")
    >>> read_test_pairs(p)
    [('cat0', 'cat1'), ('cat0', 'cat2')]
    """
    out = []
    with open(_need(Path(path)), encoding="utf-8") as fh:
        for line_no, line in enumerate(fh, 1):
            parts = line.split()
            if not parts:
                continue
            if len(parts) != 2:
                raise DepError(f"{path}: line {line_no}: expected two shape names")
            out.append((parts[0], parts[1]))
    return out


def bcicp(root, key: str, limit: int | None = None) -> Dataset:
    """A BCICP dataset (FAUST_5k, TOSCA_Isometric_5k): the test pairs whose shapes are present,
    ground truth ``A.vts`` <-> ``B.vts`` with ``B.sym.vts`` as the symmetric one."""
    root = _need(Path(root))
    vtx = root / "vtx_5k"
    corres = vtx / "corres"
    present = {p.stem for p in vtx.glob("*.off")}
    pairs = []
    for a, b in read_test_pairs(root / "test_pairs.txt"):
        if a not in present or b not in present:
            continue
        sym = corres / f"{b}.sym.vts"
        gt = ("vts", str(corres / f"{a}.vts"), str(corres / f"{b}.vts"),
              str(sym) if sym.exists() else None)
        group = None
        if key == "faust5k":
            group = "intra" if _faust_index(a) // 10 == _faust_index(b) // 10 else "inter"
        pairs.append(Pair(key, a, b, gt, group))
    if limit is not None:
        pairs = pairs[:limit]
    names = sorted({p.source for p in pairs} | {p.target for p in pairs})
    return Dataset(key, TITLES[key], {n: vtx / f"{n}.off" for n in names}, pairs)


def cat_lion(root) -> Dataset:
    """cat_lion_pyFM: lion -> cat through ``lion2cat`` (0-based, one line per lion vertex)."""
    root = _need(Path(root))
    _need(root / "lion2cat")
    pairs = [Pair("catlion", "lion-00", "cat-00", ("map", str(root / "lion2cat")))]
    return Dataset("catlion", TITLES["catlion"],
                   {"lion-00": root / "lion-00.off", "cat-00": root / "cat-00.off"}, pairs)


def shrec16(root) -> Dataset:
    """SHREC16_cuts_sample_DPFM: every ``maps/<partial>_<full>.map`` (0-based, -1 = none)."""
    root = _need(Path(root))
    shapes, pairs = {}, []
    for m in sorted((root / "maps").glob("*.map")):
        partial, full = m.stem.split("_", 1)
        shapes[partial] = root / "shapes" / f"{partial}.off"
        shapes[full] = root / "shapes" / f"{full}.off"
        pairs.append(Pair("shrec16", partial, full, ("map", str(m))))
    if not pairs:
        raise DepError(f"{root}/maps: no .map files")
    return Dataset("shrec16", TITLES["shrec16"], shapes, pairs)


QUICK_FAUST = ("tr_reg_000", "tr_reg_001", "tr_reg_080")
#: FAUST_orig shapes of the normalisation sweep / geodesic-method experiment (2 subjects x 2
#: poses, plus subject 9): 3 intra and 12 inter pairs.
SWEEP_FAUST = ("tr_reg_000", "tr_reg_005", "tr_reg_080", "tr_reg_085", "tr_reg_090",
               "tr_reg_095")
EXPERIMENT_FAUST = ("tr_reg_000", "tr_reg_001", "tr_reg_080", "tr_reg_081")


def load_datasets(data_dir, keys: Sequence[str] = DATASETS, quick: bool = False,
                  ablations_on: Sequence[str] = ("faust", "catlion", "shrec16")) -> list[Dataset]:
    """The datasets of docs/SPEC.md §8 found under ``data_dir`` (``quick``: a few pairs each)."""
    data = Path(data_dir)
    out = []
    for key in keys:
        if key == "faust":
            ds = faust_orig(data / TITLES[key], QUICK_FAUST if quick else None)
        elif key in ("faust5k", "tosca"):
            ds = bcicp(data / TITLES[key], key, 1 if quick else None)
        elif key == "catlion":
            ds = cat_lion(data / TITLES[key])
        elif key == "shrec16":
            if quick:       # its 10000-vertex full shape alone takes a minute cold
                continue
            ds = shrec16(data / TITLES[key])
        else:
            raise ParameterError(f"unknown dataset {key!r}; choose from {DATASETS}")
        ds.ablations = key in ablations_on
        out.append(ds)
    return out


def sweep_pairs(datasets: Sequence[Dataset]) -> set:
    """The fixed subset of pairs for the normalisation sweep."""
    out = set()
    for ds in datasets:
        if ds.key == "faust":
            sel = [p for p in ds.pairs if p.source in SWEEP_FAUST and p.target in SWEEP_FAUST]
        elif ds.key == "faust5k":
            sel = ds.pairs[:5]
        elif ds.key == "tosca":
            sel = ds.pairs[::max(1, len(ds.pairs) // 6)][:6]
        else:
            sel = ds.pairs
        out.update(sel)
    return out


# ---------------------------------------------------------------------------------------------
# ground truth, sampling, AUC, nearest neighbours
# ---------------------------------------------------------------------------------------------

@dataclass
class GroundTruth:
    """K ground-truth points: ``src[k]`` on A corresponds to ``tgt[k]`` (and ``sym[k]``) on B."""

    src: np.ndarray
    tgt: np.ndarray
    sym: np.ndarray | None = None


def pair_ground_truth(pair: Pair, n_a: int, n_b: int) -> GroundTruth:
    """Read a pair's ground truth (checked against the vertex counts)."""
    from ..correspondence.ground_truth import load_correspondence, load_symmetric

    kind = pair.gt[0]
    if kind == "identity":
        return GroundTruth(*load_correspondence(None, None, "identity", n_a=n_a, n_b=n_b))
    if kind == "vts":
        _, fa, fb, fsym = pair.gt
        src, tgt = load_correspondence(fa, fb, "vts", n_a=n_a, n_b=n_b)
        sym = None
        if fsym is not None:
            s_src, sym = load_symmetric(fa, fsym, n_a=n_a, n_b=n_b)
            if not np.array_equal(s_src, src):
                raise DepError(f"{fsym}: does not follow the lines of {fa}")
        return GroundTruth(src, tgt, sym)
    src, tgt = load_correspondence(pair.gt[1], None, "map", n_a=n_a, n_b=n_b)
    return GroundTruth(src, tgt)


def sample_auc(src_with_gt, n_target: int, n_sources: int = N_SOURCES,
               n_negatives: int = N_NEGATIVES) -> tuple[np.ndarray, np.ndarray]:
    """The AUC sample of docs/SPEC.md §8: sources and, per source, random target vertices.

    Parameters
    ----------
    src_with_gt : int array
        Source vertices that have ground truth (repeats allowed; the sorted distinct ones are
        drawn from).
    n_target : int
        Vertices of the target mesh.

    Returns
    -------
    sources : (S,) int64
        ``default_rng(0).choice(distinct, n_sources, replace=False)``, or all distinct ones
        (sorted) if there are at most ``n_sources``.
    negatives : (S, n_negatives) int64
        ``default_rng(1).integers(0, n_target, (S, n_negatives))``.

    Examples
    --------
    >>> s, y = sample_auc(np.arange(5000), 4000)
    >>> s.shape, y.shape, s[:3].tolist() == np.random.default_rng(0).choice(
    ...     np.arange(5000), 1000, replace=False)[:3].tolist()
    ((1000,), (1000, 200), True)
    """
    cand = np.unique(np.asarray(src_with_gt, dtype=np.int64))
    if cand.size > n_sources:
        sources = np.random.default_rng(SOURCE_SEED).choice(cand, n_sources, replace=False)
    else:
        sources = cand
    negatives = np.random.default_rng(NEGATIVE_SEED).integers(0, int(n_target),
                                                             (sources.size, n_negatives))
    return sources.astype(np.int64), negatives.astype(np.int64)


def auc_wins(fa: np.ndarray, fb: np.ndarray, sources, positives, negatives
             ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Per source: twice the number of negatives farther than the true match, plus the ties.

    ``wins2[x] = 2 #{y : d(x, gt(x)) < d(x, y)} + #{y : d(x, gt(x)) = d(x, y)}``, so the
    source's AUC is ``wins2 / (2 n_negatives)`` (ties count 1/2).

    Returns
    -------
    wins2 : (S,) int64
    d_pos : (S,) float64, d(x, gt(x))
    d_neg : (S, n_negatives) float64, d(x, y)

    Examples
    --------
    >>> fa = np.array([[0.0], [1.0]]); fb = np.array([[0.0], [1.0], [3.0]])
    >>> w, _, _ = auc_wins(fa, fb, [0, 1], [0, 1], np.array([[2, 1], [1, 0]]))
    >>> w.tolist()          # source 1: a tie with its own match (1/2) and a win
    [4, 3]
    """
    s = np.asarray(sources, dtype=np.int64)
    neg = np.asarray(negatives, dtype=np.int64)
    # one (S, N_B) distance table from a matrix product on centred data (the gather of
    # (S, 200, D) differences is 10x slower); d(x, gt(x)) and d(x, y) are read from the same
    # table, so a negative that is the true match itself ties exactly
    centre = fb.mean(axis=0)
    xa = fa[s] - centre
    xb = fb - centre
    dots = xa @ xb.T                                  # (S, N_B); only 201 per row are used
    na = np.einsum("ij,ij->i", xa, xa)
    nb = np.einsum("ij,ij->i", xb, xb)
    rows = np.arange(s.size)
    pos = np.asarray(positives, dtype=np.int64)
    d_pos = np.sqrt(np.maximum(na + nb[pos] - 2.0 * dots[rows, pos], 0.0))
    d_neg = np.sqrt(np.maximum(na[:, None] + nb[neg] - 2.0 * dots[rows[:, None], neg], 0.0))
    wins2 = 2 * (d_pos[:, None] < d_neg).sum(1) + (d_pos[:, None] == d_neg).sum(1)
    return wins2.astype(np.int64), d_pos, d_neg


def error_curve(errors: np.ndarray, taus: np.ndarray = TAUS) -> np.ndarray:
    """Fraction of the errors that are <= τ, for every τ (``inf`` never counts).

    Examples
    --------
    >>> error_curve(np.array([0.0, 0.1, np.inf]), np.array([0.0, 0.05, 0.2])).tolist()
    [0.3333333333333333, 0.3333333333333333, 0.6666666666666666]
    """
    e = np.sort(np.asarray(errors, dtype=np.float64))
    if e.size == 0:
        return np.zeros(len(taus))
    return np.searchsorted(e, taus, side="right") / e.size


def auc_from_wins(wins2_hist: np.ndarray) -> float:
    """AUC from the histogram of ``wins2`` (index k = 0..2M counts the sources with wins2 = k).

    Examples
    --------
    >>> auc_from_wins(np.array([0, 0, 1]))     # one source beating its only negative
    1.0
    """
    h = np.asarray(wins2_hist, dtype=np.float64)
    total = h.sum()
    if total == 0:
        return float("nan")
    k = np.arange(h.size)
    return float((h * k).sum() / (total * (h.size - 1)))


def roc_curve(wins2_hist: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The per-source ROC averaged vertically: (false-positive rate, true-positive rate).

    A source whose true match beats a share ``w`` of its negatives is detected from a
    false-positive rate of ``1 - w`` on; the curve is the fraction of sources detected at each
    rate, so its area is :func:`auc_from_wins`.
    """
    h = np.asarray(wins2_hist, dtype=np.float64)
    m2 = h.size - 1
    fpr = 1.0 - np.arange(m2, -1, -1) / m2          # k = m2 .. 0
    tpr = np.cumsum(h[::-1]) / max(h.sum(), 1.0)
    return np.concatenate([[0.0], fpr]), np.concatenate([[0.0], tpr])


def pooled_threshold_auc(d_pos: np.ndarray, d_neg: np.ndarray) -> float:
    """AUC with ONE threshold for all pairs (positives vs negatives pooled), ties 1/2.

    A diagnostic: a global threshold also penalises descriptors whose distance scale varies
    between pairs, which the per-source AUC of docs/SPEC.md §8 does not.

    Examples
    --------
    >>> pooled_threshold_auc(np.array([0.0, 1.0]), np.array([1.0, 2.0]))
    0.875
    """
    neg = np.sort(np.asarray(d_neg, dtype=np.float64).ravel())
    pos = np.asarray(d_pos, dtype=np.float64).ravel()
    if neg.size == 0 or pos.size == 0:
        return float("nan")
    lo = np.searchsorted(neg, pos, side="left")
    hi = np.searchsorted(neg, pos, side="right")
    wins = (neg.size - hi) + 0.5 * (hi - lo)
    return float(wins.sum() / (pos.size * neg.size))


# ---------------------------------------------------------------------------------------------
# accumulating results
# ---------------------------------------------------------------------------------------------

@dataclass
class Stats:
    """Pooled results of one (row, variant)."""

    n_pairs: int = 0
    wins_hist: np.ndarray = field(default_factory=lambda: np.zeros(2 * N_NEGATIVES + 1))
    curve_counts: np.ndarray = field(default_factory=lambda: np.zeros(len(TAUS)))
    err_sum: float = 0.0
    n_points: int = 0
    n_inf: int = 0
    d_pos: list = field(default_factory=list)
    d_neg: list = field(default_factory=list)

    def add_auc(self, wins2, d_pos, d_neg) -> None:
        self.n_pairs += 1
        self.wins_hist += np.bincount(wins2, minlength=self.wins_hist.size)
        self.d_pos.append(d_pos.astype(np.float32))
        self.d_neg.append(d_neg[:, :GLOBAL_NEGATIVES].astype(np.float32))

    def add_errors(self, err: np.ndarray) -> None:
        finite = np.isfinite(err)
        self.curve_counts += error_curve(err) * err.size
        self.err_sum += float(err[finite].sum())
        self.n_points += int(err.size)
        self.n_inf += int((~finite).sum())

    def summary(self) -> dict:
        out = {"pairs": self.n_pairs, "auc": auc_from_wins(self.wins_hist)}
        if self.d_pos:
            out["auc_pooled_threshold"] = pooled_threshold_auc(np.concatenate(self.d_pos),
                                                               np.concatenate(self.d_neg))
        if self.n_points:
            out["mean_error"] = self.err_sum / max(self.n_points - self.n_inf, 1)
            out["points"] = self.n_points
            out["unreachable"] = self.n_inf
            curve = self.curve_counts / self.n_points
            out["curve"] = curve.tolist()
            out["frac_le_0.05"] = float(np.interp(0.05, TAUS, curve))
            out["frac_le_0.10"] = float(np.interp(0.10, TAUS, curve))
        return out


class Timer:
    """Wall time per stage, summed."""

    def __init__(self):
        self.seconds: dict[str, float] = defaultdict(float)
        self.counts: dict[str, int] = defaultdict(int)

    def add(self, stage: str, seconds: float, count: int = 1) -> None:
        self.seconds[stage] += seconds
        self.counts[stage] += count

    def __call__(self, stage: str):
        timer = self

        class _Ctx:
            def __enter__(self):
                self.t0 = time.perf_counter()

            def __exit__(self, *exc):
                timer.add(stage, time.perf_counter() - self.t0)

        return _Ctx()


# ---------------------------------------------------------------------------------------------
# descriptors of one shape
# ---------------------------------------------------------------------------------------------

class _GeodesicMemo:
    """A cache front that keeps the geodesics of the current shape in memory.

    :func:`compute_descriptor` with ``cache_geodesics=True`` asks its cache for the shape's
    N x N distances (and their exact diameter) before computing them; this front answers from
    memory, so the DEP-family descriptors of one shape share one geodesic computation (and get
    exactly the diameter ``dep compute`` uses), and the matrix is then reused for the geodesic
    errors. Descriptors go to the real cache (or nowhere).
    """

    def __init__(self, inner):
        self.inner = inner
        self.arrays: dict = {}

    def get(self, key):
        return None if self.inner is None else self.inner.get(key)

    def put(self, key, values):
        if self.inner is not None:
            self.inner.put(key, values)

    def get_array(self, kind, key, mmap=False):
        if kind in ("geodesics", "diameter"):
            return self.arrays.get((kind, json.dumps(key, sort_keys=True)))
        return None if self.inner is None else self.inner.get_array(kind, key, mmap)

    def put_array(self, kind, key, array):
        if kind in ("geodesics", "diameter"):
            self.arrays[(kind, json.dumps(key, sort_keys=True))] = array
        elif self.inner is not None:
            self.inner.put_array(kind, key, array)

    def geodesics(self) -> np.ndarray | None:
        for (kind, _), arr in self.arrays.items():
            if kind == "geodesics":
                return arr
        return None


def shape_descriptors(mesh, names: Iterable[str], cache=None, jobs: int | None = None,
                      timer: Timer | None = None, geodesic: str = "dijkstra"
                      ) -> tuple[dict, np.ndarray | None]:
    """Raw descriptors of one mesh by name (:data:`RAW`), computed once, from the cache if there.

    The DEP-family ones share one geodesic computation; HKS and WKS share one eigensolve
    (the same call :func:`compute_descriptor` makes, so the values — and the cache entries they
    are stored under — are identical to ``dep compute``'s).

    Returns
    -------
    values : dict name -> (N, D) float64
    geodesics : (N, N) array or None
        The all-pairs distances if they had to be computed (for the geodesic errors).
    """
    from ..core import spectral
    from ..core.descriptors import cache_key, compute_descriptor

    timer = timer or Timer()
    memo = _GeodesicMemo(cache)
    values: dict = {}
    spectral_missing = []
    for name in names:
        spec = _spec(name, geodesic)
        if spec.kind in ("hks", "wks"):
            hit = None if cache is None else cache.get(cache_key(mesh, spec))
            if hit is not None and hit.shape == (mesh.n_vertices, spec.dim):
                values[name] = hit
            else:
                spectral_missing.append((name, spec))
            continue
        t0 = time.perf_counter()
        res = compute_descriptor(mesh, spec, cache=memo, cache_geodesics=True, jobs=jobs)
        values[name] = res.values
        if not res.from_cache:
            timer.add("geodesics (descriptors)", res.timings.get("geodesics", 0.0))
            timer.add(f"descriptor {name}", res.timings.get("descriptor", 0.0))
        else:
            timer.add("cache reads", time.perf_counter() - t0)
    if spectral_missing:
        spec0 = spectral_missing[0][1]
        t0 = time.perf_counter()
        evals, evecs = spectral.eigenpairs(mesh, spec0.eigs)
        timer.add("eigenpairs (HKS/WKS)", time.perf_counter() - t0)
        for name, spec in spectral_missing:
            t0 = time.perf_counter()
            fn = spectral.hks if spec.kind == "hks" else spectral.wks
            values[name] = fn(mesh, n=spec.dim, k=spec.eigs, evals=evals, evecs=evecs)
            timer.add(f"descriptor {name}", time.perf_counter() - t0)
            if cache is not None:
                cache.put(cache_key(mesh, spec), values[name])
    return values, memo.geodesics()


# ---------------------------------------------------------------------------------------------
# the driver
# ---------------------------------------------------------------------------------------------

Log = Callable[[str], None]


class Evaluation:
    """Runs the protocol over datasets and pools the results.

    Parameters
    ----------
    datasets : list of Dataset
    cache : DescriptorCache or None
    variants : Variants evaluated on every pair (default :data:`MAIN_VARIANTS`).
    sweep : set of Pair
        Pairs on which the normalisation sweep variants are evaluated too.
    """

    def __init__(self, datasets: Sequence[Dataset], cache=None, jobs: int | None = None,
                 variants: Sequence[Variant] = MAIN_VARIANTS, sweep: set | None = None,
                 log: Log | None = None):
        self.datasets = list(datasets)
        self.cache = cache
        self.jobs = jobs
        self.variants = list(variants)
        self.sweep = set() if sweep is None else set(sweep)
        self.log = log or (lambda msg: None)
        self.timer = Timer()
        self.stats: dict = defaultdict(Stats)          # (row, variant name) -> Stats
        self.sweep_stats: dict = defaultdict(Stats)    # (dataset, variant name) -> Stats
        self.pair_rows: list = []                      # per-pair AUC / mean error

    # -- one dataset -------------------------------------------------------------------------

    def run(self) -> Evaluation:
        for ds in self.datasets:
            self._run_dataset(ds)
        return self

    def _names(self, ds: Dataset) -> list[str]:
        names = ["dep16", "dep100", "hks", "wks"]
        return names + list(ABLATIONS) if ds.ablations else names

    def _variants(self, ds: Dataset, pool: Sequence[Variant]) -> list[Variant]:
        have = set(self._names(ds))
        return [v for v in pool if set(v.blocks) <= have]

    def _run_dataset(self, ds: Dataset) -> None:
        from ..io.meshes import load_mesh

        t_start = time.perf_counter()
        order = _process_order(ds)
        pending_as_source = defaultdict(int)
        for p in ds.pairs:
            pending_as_source[p.source] += 1
        by_target = defaultdict(list)
        for p in ds.pairs:
            by_target[p.target].append(p)
        loaded: dict = {}    # name -> (mesh, descriptors)
        names = self._names(ds)
        self.log(f"{ds.title}: {len(ds.shapes)} shapes, {len(ds.pairs)} pairs")

        def ensure(name):
            if name not in loaded:
                with self.timer("load meshes"):
                    mesh = load_mesh(str(ds.shapes[name]))
                desc, geo = shape_descriptors(mesh, names, self.cache, self.jobs, self.timer)
                loaded[name] = (mesh, desc)
                return geo
            return None

        for done, name in enumerate(order, 1):
            geo = ensure(name)
            targets_here = by_target.get(name, [])
            if targets_here:
                mesh_b, desc_b = loaded[name]
                for pair in targets_here:
                    if pair.source not in loaded:   # a cycle in the listed directions
                        ensure(pair.source)
                    self._evaluate_pair(ds, pair, loaded[pair.source], (mesh_b, desc_b), geo)
                    pending_as_source[pair.source] -= 1
                    if pending_as_source[pair.source] == 0 and pair.source != name:
                        loaded.pop(pair.source, None)
            if pending_as_source[name] == 0:
                loaded.pop(name, None)
            del geo
            if done % 10 == 0 or done == len(order):
                self.log(f"  {ds.title}: {done}/{len(order)} shapes "
                         f"({time.perf_counter() - t_start:.0f} s)")
        self.timer.add(f"dataset {ds.key}", time.perf_counter() - t_start)

    # -- one pair ----------------------------------------------------------------------------

    def _evaluate_pair(self, ds, pair, a, b, geo_b) -> None:
        from ..correspondence.ground_truth import TruthDistances, correspondence_lookup

        mesh_a, desc_a = a
        mesh_b, desc_b = b
        gt = pair_ground_truth(pair, mesh_a.n_vertices, mesh_b.n_vertices)
        lut = correspondence_lookup(gt.src, gt.tgt, mesh_a.n_vertices)
        sources, negatives = sample_auc(gt.src, mesh_b.n_vertices)
        positives = lut[sources]
        uniq_src, inv_src = np.unique(gt.src, return_inverse=True)
        with self.timer("geodesics (errors)"):
            td = TruthDistances(mesh_b, gt.tgt, gt.sym, distances=geo_b)
        rows = [ds.key] + ([f"{ds.key}:{pair.group}"] if pair.group else [])
        variants = [(v, self.stats, rows) for v in self._variants(ds, self.variants)]
        if pair in self.sweep:
            variants += [(v, self.sweep_stats, [ds.key])
                         for v in self._variants(ds, sweep_variants())]
        record = {"dataset": ds.key, "source": pair.source, "target": pair.target,
                  "group": pair.group}
        for v, store, keys in variants:
            with self.timer("normalise"):
                fa, fb = pair_features(v, desc_a, desc_b, mesh_a.total_area,
                                       mesh_b.total_area)
            with self.timer("AUC"):
                wins2, d_pos, d_neg = auc_wins(fa, fb, sources, positives, negatives)
            err = None
            if v.curves:
                with self.timer("matching (nearest neighbours)"):
                    nn = nearest_neighbours(fa[uniq_src], fb)[0][inv_src]
                with self.timer("geodesic errors"):
                    err = td.errors(nn)
            for key in keys:
                st = store[(key, v.name)]
                st.add_auc(wins2, d_pos, d_neg)
                if err is not None:
                    st.add_errors(err)
            if store is self.stats:
                record[v.name] = {"auc": float(wins2.mean() / (2 * N_NEGATIVES))}
                if err is not None:
                    record[v.name]["mean_error"] = float(err[np.isfinite(err)].mean())
        self.pair_rows.append(record)

    # -- results -----------------------------------------------------------------------------

    def results(self) -> dict:
        rows = []
        for ds in self.datasets:
            rows += ds.groups()
        table = {r: {v.name: self.stats[(r, v.name)].summary() for v in self.variants
                     if (r, v.name) in self.stats} for r in rows}
        sweep = defaultdict(dict)
        for (ds, name), st in self.sweep_stats.items():
            sweep[ds][name] = st.summary()
        return {"rows": rows, "table": table, "sweep": dict(sweep),
                "timings": dict(self.timer.seconds), "pairs": self.pair_rows,
                "protocol": {"n_sources": N_SOURCES, "n_negatives": N_NEGATIVES,
                             "source_seed": SOURCE_SEED, "negative_seed": NEGATIVE_SEED,
                             "taus": TAUS.tolist(), "ties": "1/2"}}


def _process_order(ds: Dataset) -> list[str]:
    """Shapes in an order where every pair's source comes before its target (Kahn), so each
    target's geodesics serve its descriptors and its pairs' errors; cycles are broken by name."""
    names = sorted(ds.shapes)
    indeg = {n: 0 for n in names}
    succ = defaultdict(set)
    for p in ds.pairs:
        if p.target not in succ[p.source] and p.source != p.target:
            succ[p.source].add(p.target)
            indeg[p.target] += 1
    order, ready, seen = [], sorted(n for n in names if indeg[n] == 0), set()
    while len(order) < len(names):
        if not ready:  # a cycle: take the first remaining shape
            ready = [next(n for n in names if n not in seen)]
        n = ready.pop(0)
        if n in seen:
            continue
        seen.add(n)
        order.append(n)
        for m in sorted(succ[n]):
            indeg[m] -= 1
            if indeg[m] == 0 and m not in seen:
                ready.append(m)
        ready.sort()
    return order


# ---------------------------------------------------------------------------------------------
# the geodesic-method experiment
# ---------------------------------------------------------------------------------------------

def geodesic_method_experiment(data_dir, cache=None, jobs=None, log: Log | None = None,
                               methods: Sequence[str] = ("dijkstra", "heat")) -> dict:
    """DEP16 with Dijkstra vs heat-method geodesics on 4 FAUST_orig shapes (6 pairs): AUC and
    mean geodesic error (the errors themselves are always measured with Dijkstra)."""
    from ..correspondence.ground_truth import TruthDistances
    from ..io.meshes import load_mesh

    log = log or (lambda m: None)
    ds = faust_orig(Path(data_dir) / TITLES["faust"], EXPERIMENT_FAUST)
    meshes = {n: load_mesh(str(p)) for n, p in ds.shapes.items()}
    out = {}
    for method in methods:
        t0 = time.perf_counter()
        desc = {n: shape_descriptors(m, ["dep16"], cache, jobs, geodesic=method)[0]
                for n, m in meshes.items()}
        secs = time.perf_counter() - t0
        st = Stats()
        for p in ds.pairs:
            a, b = meshes[p.source], meshes[p.target]
            fa, fb = pair_features(Variant("DEP16", ("dep16",)), desc[p.source], desc[p.target])
            gt = pair_ground_truth(p, a.n_vertices, b.n_vertices)
            s, y = sample_auc(gt.src, b.n_vertices)
            st.add_auc(*auc_wins(fa, fb, s, gt.tgt[s], y))
            st.add_errors(TruthDistances(b, gt.tgt).errors(nearest_neighbours(fa[gt.src], fb)[0]))
        res = st.summary()
        res.pop("curve", None)
        res["descriptor_seconds"] = secs
        out[method] = res
        log(f"geodesic experiment: {method}: AUC {res['auc']:.4f}, "
            f"mean error {res['mean_error']:.4f}")
    return out


# ---------------------------------------------------------------------------------------------
# writing the results
# ---------------------------------------------------------------------------------------------

def _fmt(x, digits=4) -> str:
    return "—" if x is None or (isinstance(x, float) and math.isnan(x)) else f"{x:.{digits}f}"


def markdown_tables(res: dict) -> str:
    """The Table-2-style tables (AUC, pooled-threshold AUC, mean geodesic error) as markdown."""
    rows, table = res["rows"], res["table"]
    names = [n for n in MAIN_NAMES if any(n in table[r] for r in rows)]
    main_rows = [r for r in rows if ":" not in r]
    out = []

    def one(metric: str, title: str, digits: int = 4, mean: bool = True) -> None:
        out.append(f"### {title}\n")
        out.append("| dataset | pairs | " + " | ".join(names) + " |")
        out.append("|---|---:|" + "---:|" * len(names))
        for r in rows:
            cells = [ROW_TITLES.get(r, r), str(next(iter(table[r].values()))["pairs"])]
            cells += [_fmt(table[r].get(n, {}).get(metric), digits) for n in names]
            out.append("| " + " | ".join(cells) + " |")
        if mean:
            cells = [f"MEAN ({len(main_rows)} datasets)", ""]
            for n in names:
                vals = [table[r][n][metric] for r in main_rows
                        if metric in table[r].get(n, {})]
                cells.append(_fmt(float(np.mean(vals)), digits) if len(vals) == len(main_rows)
                             else "—")
            out.append("| " + " | ".join(cells) + " |")
        out.append("")

    one("auc", "AUC (docs/SPEC.md §8: per-source ranking, ties 1/2)")
    one("mean_error", "Mean geodesic error of nearest-neighbour matches (units of sqrt(area))")
    one("frac_le_0.05", "Share of nearest-neighbour matches with geodesic error <= 0.05")
    one("auc_pooled_threshold", "Diagnostic: AUC with one distance threshold for all pairs "
        f"(positives vs the first {GLOBAL_NEGATIVES} negatives of each source)")
    return "\n".join(out)


def paper_comparison(res: dict) -> str:
    """Our AUC beside the paper's Table 2 on the comparable rows."""
    t = res["table"]
    link = {"FAUST": "faust", "FAUST intra": "faust:intra", "FAUST extra": "faust:inter"}
    cols = ("HKS100", "WKS100", "DEP100")
    out = ["| row | " + " | ".join(f"{c} paper | {c} ours" for c in cols)
           + " | DEP16 ours | HKS100 unscaled ours | WKS100 unscaled ours |",
           "|---|" + "---:|" * (2 * len(cols) + 3)]
    for row, key in link.items():
        if key not in t:
            continue
        cells = [row]
        for c in cols:
            cells += [_fmt(PAPER_TABLE2[row][c]), _fmt(t[key].get(c, {}).get("auc"))]
        cells += [_fmt(t[key].get(n, {}).get("auc"))
                  for n in ("DEP16", "HKS100 unscaled", "WKS100 unscaled")]
        out.append("| " + " | ".join(cells) + " |")
    return "\n".join(out) + "\n"


def sweep_table(res: dict) -> str:
    sweep = res.get("sweep") or {}
    if not sweep:
        return ""
    keys = list(sweep)
    names = []
    for k in keys:
        for n in sweep[k]:
            if n not in names:
                names.append(n)
    out = ["| variant | " + " | ".join(f"{TITLES.get(k, k)} AUC | err" for k in keys) + " |",
           "|---|" + "---:|---:|" * len(keys)]
    for n in names:
        cells = [n]
        for k in keys:
            s = sweep[k].get(n, {})
            cells += [_fmt(s.get("auc")), _fmt(s.get("mean_error"), 3)]
        out.append("| " + " | ".join(cells) + " |")
    pairs = ", ".join(f"{TITLES.get(k, k)}: {next(iter(sweep[k].values()))['pairs']}"
                      for k in keys)
    return f"Pairs: {pairs}.\n\n" + "\n".join(out) + "\n"


def timing_table(res: dict) -> str:
    t = res["timings"]
    out = ["| stage | seconds |", "|---|---:|"]
    for k in sorted(t, key=lambda k: (not k.startswith("dataset"), k)):
        out.append(f"| {k} | {t[k]:.1f} |")
    return "\n".join(out) + "\n"


def save_figure(fig, out_dir: Path, name: str) -> str:
    """Lay out, write ``out_dir/name`` (PNG, 110 dpi) and close a matplotlib figure; its name."""
    import matplotlib.pyplot as plt

    fig.tight_layout()
    fig.savefig(Path(out_dir) / name, dpi=110)
    plt.close(fig)
    return name


def plot_curves(res: dict, out_dir: Path) -> list[str]:
    """One ROC and one geodesic-error PNG per result row (matplotlib, Agg)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    files = []
    styles = {"DEP16": ("C0", "-"), "DEP100": ("C1", "-"), "HKS100": ("C2", "-"),
              "WKS100": ("C3", "-"), "HKS100 unscaled": ("C2", ":"),
              "WKS100 unscaled": ("C3", ":"), "1-step16": ("C4", "--"),
              "AGD16": ("C5", "--"), "D16": ("C7", "--"), "DEP16+WKS100": ("C8", "-."),
              "DEP16+HKS100+WKS100": ("C9", "-.")}
    for row in res["rows"]:
        entries = res["table"][row]
        title = ROW_TITLES.get(row, row)
        fig, ax = plt.subplots(figsize=(6.4, 4.8))
        for name, s in entries.items():
            if "wins_hist" not in s:
                continue
            fpr, tpr = roc_curve(np.asarray(s["wins_hist"]))
            c, ls = styles.get(name, (None, "-"))
            ax.plot(fpr, tpr, color=c, ls=ls, lw=1.4, label=f"{name} ({s['auc']:.3f})")
        ax.plot([0, 1], [0, 1], color="0.8", lw=0.8)
        ax.set(xlabel="false-positive rate", ylabel="true-positive rate",
               title=f"ROC, {title} ({next(iter(entries.values()))['pairs']} pairs)",
               xlim=(0, 1), ylim=(0, 1))
        ax.legend(fontsize=7, loc="lower right")
        files.append(save_figure(fig, out_dir, f"roc_{row.replace(':', '_')}.png"))
        if not any("curve" in s for s in entries.values()):
            continue
        fig, ax = plt.subplots(figsize=(6.4, 4.8))
        for name_v, s in entries.items():
            if "curve" not in s:
                continue
            c, ls = styles.get(name_v, (None, "-"))
            ax.plot(TAUS, s["curve"], color=c, ls=ls, lw=1.4,
                    label=f"{name_v} (mean {s['mean_error']:.3f})")
        ax.set(xlabel="geodesic error τ (units of sqrt(area))",
               ylabel="share of matches with error ≤ τ", xlim=(0, 0.25), ylim=(0, 1),
               title=f"Nearest-neighbour matches, {title}")
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7, loc="lower right")
        files.append(save_figure(fig, out_dir, f"geoerr_{row.replace(':', '_')}.png"))
    return files


def write_results(res: dict, out_dir, command: str, wall: float, plots: bool = True) -> Path:
    """``results.json``, ``results.md`` and the PNGs into ``out_dir``."""
    from ..io.atomic import atomic_open

    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    pngs = plot_curves(res, out) if plots else []
    # the histograms are kept in the JSON so the plots can be redrawn without a rerun
    with atomic_open(out / "results.json", "w") as fh:
        json.dump({**res, "command": command, "wall_seconds": wall}, fh, indent=1,
                  default=lambda o: o.tolist() if isinstance(o, np.ndarray) else str(o))
    md = ["# Evaluation results (generated)\n",
          f"Command: `{command}`  \nWall time: {wall:.0f} s ({wall / 60:.1f} min)\n",
          "## Our AUC beside the paper's Table 2\n", paper_comparison(res),
          "## All datasets\n", markdown_tables(res)]
    if res.get("sweep"):
        md += ["## Normalisation sweep (fixed subset of pairs)\n", sweep_table(res)]
    if res.get("geodesic_experiment"):
        md += ["## Geodesic method (DEP16, 4 FAUST_orig shapes, 6 pairs)\n",
               "| geodesics | AUC | mean error | descriptor seconds |", "|---|---:|---:|---:|"]
        for m, s in res["geodesic_experiment"].items():
            md.append(f"| {m} | {_fmt(s['auc'])} | {_fmt(s['mean_error'], 4)} | "
                      f"{s['descriptor_seconds']:.0f} |")
        md.append("")
    md += ["## Time per stage\n", timing_table(res)]
    if pngs:
        md += ["## Plots\n"] + [f"![{p}]({p})" for p in pngs]
    with atomic_open(out / "results.md", "w") as fh:
        fh.write("\n".join(md) + "\n")
    return out / "results.md"


def _summaries_with_hist(ev: Evaluation) -> dict:
    res = ev.results()
    for r in res["rows"]:
        for name in list(res["table"][r]):
            res["table"][r][name]["wins_hist"] = ev.stats[(r, name)].wins_hist.tolist()
    return res


# ---------------------------------------------------------------------------------------------
# command line
# ---------------------------------------------------------------------------------------------

def _default_data() -> str:
    env = os.environ.get("DEP_DATA_DIR")
    if env:
        return env
    here = Path(__file__).resolve().parents[1]
    return str(here.parent / "shared" / "data")


def add_parser(subparsers) -> argparse.ArgumentParser:
    """Add ``dep evaluate`` to an argparse subparsers object; returns the new parser."""
    p = subparsers.add_parser(
        "evaluate", help="the paper's matching evaluation (AUC, geodesic-error curves)",
        description="Reproduce the matching evaluation of Melzi et al. 2018 (Section 7.1, "
                    "Table 2) by the protocol of docs/SPEC.md §8, writing tables and plots.")
    mode = p.add_mutually_exclusive_group()
    mode.add_argument("--all", action="store_true",
                      help="every pair of every dataset, the normalisation sweep and the "
                      "geodesic-method experiment (default)")
    mode.add_argument("--quick", action="store_true",
                      help="a few pairs of each dataset (a few minutes)")
    p.add_argument("--maps", action="store_true",
                   help="the functional-map evaluation instead (paper Figs. 9 and 11 and our "
                   "fmap pipeline on FAUST_5k intra/inter, TOSCA, cat/lion): writes "
                   "OUT/fmaps/maps.md, maps.json, fig9.png, fig11.png")
    p.add_argument("--data", default=_default_data(), metavar="DIR",
                   help="folder holding FAUST_orig_6890/ etc. (default: $DEP_DATA_DIR or "
                   "../shared/data beside the project)")
    p.add_argument("--out", default="docs/results", metavar="DIR",
                   help="where results.md, results.json and the PNGs go (docs/results)")
    p.add_argument("--datasets", default=",".join(DATASETS), metavar="LIST",
                   help=f"comma-separated subset of {','.join(DATASETS)}")
    p.add_argument("--ablations-on", default="faust,catlion,shrec16", metavar="LIST",
                   help="datasets on which 1-step16, AGD16 and D16 are computed "
                   "(default: faust,catlion,shrec16; 'all' for every one)")
    p.add_argument("--no-sweep", action="store_true", help="skip the normalisation sweep")
    p.add_argument("--no-experiment", action="store_true",
                   help="skip the geodesic-method experiment")
    p.add_argument("--no-plots", action="store_true", help="write no PNGs")
    p.add_argument("--jobs", type=int, default=None, help="threads (default: all cores)")
    p.add_argument("--no-cache", action="store_true", help="neither read nor write the cache")
    p.add_argument("--cache-max", default="4G", metavar="SIZE",
                   help="size cap of the descriptor cache during the run (default 4G: the "
                   "full run stores about 2.3 GB of descriptors)")
    return p


def run_context(args, prefix: str) -> tuple[Path, Log, object]:
    """The data folder (checked), a stderr logger and the cache (or None) of a run."""
    from ..io.cache import DescriptorCache, default_directory

    data = Path(args.data)
    if not data.is_dir():
        raise DepError(f"{data}: no such folder (give the datasets' folder with --data)")

    def log(msg):
        print(f"{prefix}: {msg}", file=sys.stderr, flush=True)

    cache = None if args.no_cache else DescriptorCache(default_directory(), args.cache_max)
    return data, log, cache


def run(args) -> int:
    """``dep evaluate``: returns the exit status (errors raise DepError, which the CLI turns
    into status 2)."""
    if getattr(args, "maps", False):
        from .map_eval import run as run_maps

        return run_maps(args)
    t0 = time.perf_counter()
    keys = [k.strip() for k in args.datasets.split(",") if k.strip()]
    for k in keys:
        if k not in DATASETS:
            raise ParameterError(f"--datasets: unknown dataset {k!r}; choose from "
                                 f"{','.join(DATASETS)}")
    abl = DATASETS if args.ablations_on.strip() == "all" else \
        tuple(k.strip() for k in args.ablations_on.split(","))
    quick = bool(args.quick)
    data, log, cache = run_context(args, "dep evaluate")
    datasets = load_datasets(data, keys, quick, abl)
    sweep = set() if (args.no_sweep or quick) else sweep_pairs(datasets)
    ev = Evaluation(datasets, cache, args.jobs, sweep=sweep, log=log).run()
    res = _summaries_with_hist(ev)
    if not (quick or args.no_experiment or "faust" not in keys):
        t1 = time.perf_counter()
        res["geodesic_experiment"] = geodesic_method_experiment(data, cache, args.jobs, log)
        res["timings"]["geodesic-method experiment"] = time.perf_counter() - t1
    wall = time.perf_counter() - t0
    command = "dep evaluate " + " ".join(getattr(args, "argv", None) or _argv_of(args))
    path = write_results(res, args.out, command, wall, plots=not args.no_plots)
    log(f"done in {wall:.0f} s: {path}")
    return 0


def _argv_of(args) -> list[str]:
    out = ["--quick" if args.quick else "--all", "--out", str(args.out)]
    if args.datasets != ",".join(DATASETS):
        out += ["--datasets", args.datasets]
    for flag in ("no_sweep", "no_experiment", "no_plots", "no_cache"):
        if getattr(args, flag):
            out.append("--" + flag.replace("_", "-"))
    return out


def main(argv: Sequence[str] | None = None) -> int:
    """Stand-alone entry point (``python -m dep_core.evaluation.descriptor_eval``) until the CLI wires it in."""
    parser = argparse.ArgumentParser(prog="dep")
    sub = parser.add_subparsers(dest="command")
    add_parser(sub)
    args = parser.parse_args(["evaluate", *(sys.argv[1:] if argv is None else argv)])
    try:
        return run(args)
    except DepError as err:
        print(f"dep: {err}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())

"""The descriptor evaluation (paper Section 7.1, Table 2, Figs. 7, 8, 21): ``dep evaluate``.

For every pair of every dataset (:mod:`~dep_core.evaluation.datasets`) and every variant
(:mod:`~dep_core.evaluation.protocol`), the two shapes' descriptors are compared as
:func:`pair_features` says and scored by :mod:`~dep_core.evaluation.metrics`: the AUC of
docs/SPEC.md §8.5 and the geodesic error of the nearest neighbour in descriptor space of every
ground-truth source point (§8.6: Dijkstra on the target's edge graph / sqrt(target area), the
minimum over the true and the symmetric point where ``.sym.vts`` exists).

Descriptors are computed once per shape (:func:`~dep_core.evaluation.shapes.shape_descriptors`)
through the descriptor cache; shapes are visited in an order where a target comes after its
sources, so its geodesics serve its DEP-family descriptors and then its pairs' errors.
"""
from __future__ import annotations

import math
import time
from collections import Counter, defaultdict
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..core.matching import nearest_neighbours
from .datasets import (
    TITLES,
    Dataset,
    GroundTruth,
    Pair,
    faust_orig,
    pair_ground_truth,
    process_order,
)
from .metrics import TAUS, Stats, auc_wins, finite_mean, sample_auc
from .protocol import (
    ABLATIONS,
    BASE_RAW,
    EXPERIMENT_FAUST,
    EXPERIMENT_METHODS,
    EXPERIMENT_VARIANT,
    GLOBAL_NEGATIVES,
    MAIN_VARIANTS,
    N_NEGATIVES,
    N_SOURCES,
    NEGATIVE_SEED,
    RAW,
    SOURCE_SEED,
    Variant,
    sweep_variants,
)
from .shapes import shape_descriptors
from .timing import Log, Timer, quiet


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
            norm = variant.normalization or default_normalization(RAW[block]["kind"])
            xa, xb = normalize_descriptors(xa, xb, norm)
        pa.append(xa)
        pb.append(xb)
    return np.hstack(pa), np.hstack(pb)


@dataclass
class PairSample:
    """What every variant of one pair is scored against: the AUC sample of docs/SPEC.md §8.5
    and the geodesic distances from the true targets (§8.6)."""

    sources: np.ndarray      # (S,) source vertices of the AUC
    negatives: np.ndarray    # (S, 200) random target vertices
    positives: np.ndarray    # (S,) their true matches
    gt_sources: np.ndarray   # the distinct ground-truth source vertices ...
    gt_inverse: np.ndarray   # ... and, per ground-truth point, its index among them
    truth: object            # TruthDistances


def pair_sample(pair: Pair, mesh_a, mesh_b, geo_b, timer: Timer,
                gt: GroundTruth | None = None) -> PairSample:
    """Read the pair's ground truth (unless given) and draw its AUC sample."""
    from ..correspondence.ground_truth import TruthDistances, correspondence_lookup

    gt = gt if gt is not None else pair_ground_truth(pair, mesh_a.n_vertices, mesh_b.n_vertices)
    lut = correspondence_lookup(gt.src, gt.tgt, mesh_a.n_vertices)
    sources, negatives = sample_auc(gt.src, mesh_b.n_vertices)
    uniq_src, inv_src = np.unique(gt.src, return_inverse=True)
    with timer("geodesics (errors)"):
        truth = TruthDistances(mesh_b, gt.tgt, gt.sym, distances=geo_b)
    return PairSample(sources, negatives, lut[sources], uniq_src, inv_src, truth)


@dataclass(frozen=True)
class Entry:
    """One variant to score on a pair, and the table rows its result counts in."""

    variant: Variant
    sweep: bool                   # a normalisation-sweep variant (results kept apart)
    rows: tuple[str, ...]


@dataclass
class Score:
    """A variant's result on one pair: what :class:`Stats` pools (AUC wins, the distances the
    pooled-threshold AUC needs) and the geodesic errors (None without curves)."""

    wins2: np.ndarray
    d_pos: np.ndarray
    d_neg: np.ndarray             # the first GLOBAL_NEGATIVES columns only
    errors: np.ndarray | None


def score_variant(v: Variant, a, b, sample: PairSample, timer: Timer) -> Score:
    """Score one variant on one pair; ``a``, ``b`` are (mesh, raw descriptors)."""
    (mesh_a, desc_a), (mesh_b, desc_b) = a, b
    with timer("normalise"):
        fa, fb = pair_features(v, desc_a, desc_b, mesh_a.total_area, mesh_b.total_area)
    with timer("AUC"):
        wins2, d_pos, d_neg = auc_wins(fa, fb, sample.sources, sample.positives,
                                       sample.negatives)
    err = None
    if v.curves:
        with timer("matching (nearest neighbours)"):
            nn = nearest_neighbours(fa[sample.gt_sources], fb)[0][sample.gt_inverse]
        with timer("geodesic errors"):
            err = sample.truth.errors(nn)
    return Score(wins2, d_pos, d_neg[:, :GLOBAL_NEGATIVES], err)


def score_pair(entries, a, b, sample: PairSample, timer: Timer) -> list[Score]:
    """Every entry's :class:`Score` on one pair (the work of a pair, wherever it runs)."""
    return [score_variant(e.variant, a, b, sample, timer) for e in entries]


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
        self.log = log or quiet
        self.timer = Timer()
        self.stats: dict = defaultdict(Stats)          # (row, variant name) -> Stats
        self.sweep_stats: dict = defaultdict(Stats)    # (dataset, variant name) -> Stats
        self.pair_rows: list = []                      # per-pair AUC / mean error

    def run(self) -> Evaluation:
        for ds in self.datasets:
            self._run_dataset(ds)
        return self

    # -- one dataset -------------------------------------------------------------------------

    def _names(self, ds: Dataset) -> list[str]:
        return list(BASE_RAW) + list(ABLATIONS) if ds.ablations else list(BASE_RAW)

    def _variants(self, ds: Dataset, pool: Sequence[Variant]) -> list[Variant]:
        have = set(self._names(ds))
        return [v for v in pool if set(v.blocks) <= have]

    def _load(self, ds: Dataset, name: str, loaded: dict):
        """Load shape ``name`` and its descriptors into ``loaded`` unless there; its geodesics
        if they were computed."""
        from ..io.meshes import load_mesh

        if name in loaded:
            return None
        with self.timer("load meshes"):
            mesh = load_mesh(str(ds.shapes[name]))
        desc, geo = shape_descriptors(mesh, self._names(ds), self.cache, self.jobs, self.timer)
        loaded[name] = (mesh, desc)
        return geo

    def _run_dataset(self, ds: Dataset) -> None:
        t_start = time.perf_counter()
        order = process_order(ds)
        pending_as_source = Counter(p.source for p in ds.pairs)
        by_target = defaultdict(list)
        for p in ds.pairs:
            by_target[p.target].append(p)
        loaded: dict = {}    # name -> (mesh, descriptors), dropped after its last pair
        self.log(f"{ds.title}: {len(ds.shapes)} shapes, {len(ds.pairs)} pairs")
        for done, name in enumerate(order, 1):
            geo = self._load(ds, name, loaded)
            for pair in by_target.get(name, []):
                self._load(ds, pair.source, loaded)     # a cycle in the listed directions
                self._evaluate_pair(ds, pair, loaded[pair.source], loaded[name], geo)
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

    def entries(self, ds: Dataset, pair: Pair) -> list[Entry]:
        """The variants scored on ``pair`` and the rows each counts in."""
        rows = (ds.key,) + ((f"{ds.key}:{pair.group}",) if pair.group else ())
        out = [Entry(v, False, rows) for v in self._variants(ds, self.variants)]
        if pair in self.sweep:
            out += [Entry(v, True, (ds.key,)) for v in self._variants(ds, sweep_variants())]
        return out

    def _evaluate_pair(self, ds, pair, a, b, geo_b) -> None:
        sample = pair_sample(pair, a[0], b[0], geo_b, self.timer)
        entries = self.entries(ds, pair)
        self.record(ds, pair, entries, score_pair(entries, a, b, sample, self.timer))

    def record(self, ds: Dataset, pair: Pair, entries: Sequence[Entry],
               scores: Sequence[Score]) -> None:
        """Pool one pair's scores (in the order pairs are recorded: the same order in every
        run, so that the pooled sums are the same too)."""
        record = {"dataset": ds.key, "source": pair.source, "target": pair.target,
                  "group": pair.group}
        for e, s in zip(entries, scores):
            store = self.sweep_stats if e.sweep else self.stats
            for key in e.rows:
                st = store[(key, e.variant.name)]
                st.add_auc(s.wins2, s.d_pos, s.d_neg)
                if s.errors is not None:
                    st.add_errors(s.errors)
            if not e.sweep:
                record[e.variant.name] = {"auc": float(s.wins2.mean() / (2 * N_NEGATIVES))}
                if s.errors is not None:
                    record[e.variant.name]["mean_error"] = finite_mean(s.errors)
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

    def results_with_histograms(self) -> dict:
        """:meth:`results` with every entry's ``wins_hist`` (so the ROC can be redrawn)."""
        res = self.results()
        for r in res["rows"]:
            for name in list(res["table"][r]):
                res["table"][r][name]["wins_hist"] = self.stats[(r, name)].wins_hist.tolist()
        return res


# ---------------------------------------------------------------------------------------------
# the geodesic-method experiment (docs/SPEC.md §8.8)
# ---------------------------------------------------------------------------------------------

def geodesic_method_experiment(data_dir, cache=None, jobs=None, log: Log | None = None,
                               methods: Sequence[str] = EXPERIMENT_METHODS) -> dict:
    """DEP16 with Dijkstra vs heat-method geodesics on 4 FAUST_orig shapes (6 pairs): AUC and
    mean geodesic error (the errors themselves are always measured with Dijkstra)."""
    from ..io.meshes import load_mesh

    log = log or quiet
    ds = faust_orig(Path(data_dir) / TITLES["faust"], EXPERIMENT_FAUST)
    meshes = {n: load_mesh(str(p)) for n, p in ds.shapes.items()}
    out = {}
    for method in methods:
        res = out[method] = _experiment_method(ds, meshes, method, cache, jobs)
        log(f"geodesic experiment: {method}: AUC {res['auc']:.4f}, "
            f"mean error {res['mean_error']:.4f}")
    return out


def _experiment_method(ds: Dataset, meshes: dict, method: str, cache, jobs) -> dict:
    from ..correspondence.ground_truth import TruthDistances

    t0 = time.perf_counter()
    desc = {n: shape_descriptors(m, ["dep16"], cache, jobs, geodesic=method)[0]
            for n, m in meshes.items()}
    secs = time.perf_counter() - t0
    st = Stats()
    for p in ds.pairs:
        a, b = meshes[p.source], meshes[p.target]
        fa, fb = pair_features(EXPERIMENT_VARIANT, desc[p.source], desc[p.target])
        gt = pair_ground_truth(p, a.n_vertices, b.n_vertices)
        s, y = sample_auc(gt.src, b.n_vertices)
        st.add_auc(*auc_wins(fa, fb, s, gt.tgt[s], y))
        st.add_errors(TruthDistances(b, gt.tgt).errors(nearest_neighbours(fa[gt.src], fb)[0]))
    res = st.summary()
    res.pop("curve", None)
    res["descriptor_seconds"] = secs
    return res

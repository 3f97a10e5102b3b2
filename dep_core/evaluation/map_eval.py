"""The functional-map evaluation (paper Section 7.2, Figs. 9 and 11): ``dep evaluate --maps``.

Every test pair of FAUST_5k_BCICP (intra- and inter-subject rows), TOSCA_Isometric_5k_BCICP
and cat/lion (lion -> cat) is matched by :func:`dep_core.correspondence.fmaps.fmap_match` in the
three groups of variants of :mod:`~dep_core.evaluation.protocol` (docs/SPEC.md §8.9), and each is
scored with §8.6's geodesic error (Dijkstra on the target's edge graph / sqrt(target area), with
and without the symmetric ground truth):

* **Fig. 9, descriptor constraints**: HKS100, WKS100 or DEP100, 6 columns each (the paper's
  first, last and multiples of 20: scales 1, 20, 40, 60, 80, 100), preserved with products
  (descriptor commutativity, Nogneng & Ovsjanikov 2017), Laplacian commutativity;
* **Fig. 11, commutativity constraints**: the standard functional constraint (descriptor
  preservation only) with HKS100 + WKS100, and the operator LBO, DEP (the score operator Š,
  δ = 1, c = 0.1), LBO+DEP or LBO+DIS (the geodesic-distance operator);
* **our pipeline**: ``fmap_match``'s defaults (WKS100 + DEP16, LBO+DEP, the orientation term,
  sizes 30/40/50, ZoomOut to 150), whose weights were chosen on the 11 FAUST inter pairs: the
  other rows are out of sample for it.

Both figures follow the paper's set-up otherwise: a 30 x 30 map, spectral ICP as the
post-processing step, no orientation term, the symmetric ground truth accepted (its curves).

Cost: each shape is prepared once (descriptors from the cache, the figures' 110-function basis
and the pipeline's 150-function one, each with its reduced Š and distance operators,
``fmaps.reduce_operators``), after which a pair needs no
N x N matrix but the target's geodesics for its errors; shapes are visited in an order where a
target comes after its sources (its geodesics are computed once, for both purposes).
"""
from __future__ import annotations

import time
from collections import defaultdict
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from .datasets import Dataset, GroundTruth, Pair, pair_ground_truth, process_order
from .metrics import TAUS, MapStats, finite_mean, weighted_rows
from .protocol import MAP_ROWS, MAP_VARIANTS, OPERATOR_SIZE, PAPER_MIX, MapVariant
from .shapes import shape_descriptors
from .timing import Log, Timer, quiet

#: The row of the paper's whole-FAUST test (:func:`with_paper_mix`).
MIX_ROW = "faust5k:mix"


@dataclass
class ShapeData:
    """What the maps of one shape need, without its N x N geodesics."""

    mesh: object
    raw: dict
    bases: dict      # basis size -> Basis with the reduced operators (MapVariant.basis_size)


def prepare_shape(mesh, variants: Sequence[MapVariant], cache=None, jobs: int | None = None,
                  timer: Timer | None = None) -> tuple[ShapeData, np.ndarray]:
    """Descriptors, basis and reduced operators of one shape; returns them and its geodesics."""
    from ..core.geodesics import geodesic_distances
    from ..correspondence import fmaps

    timer = timer or Timer()
    names = sorted({b for v in variants for b in v.blocks})
    raw, g = shape_descriptors(mesh, names, cache, jobs, timer)
    if g is None:
        with timer("geodesics (operators, errors)"):
            g = geodesic_distances(mesh, jobs=jobs)
    bases = {}
    with timer("bases and reduced operators (Š, distance)"):
        for size in sorted({v.basis_size for v in variants}):
            parts = sorted({p for v in variants if v.basis_size == size
                            for p in v.options.operator.split("+") if p in ("dep", "dis")})
            bases[size] = fmaps.basis_with_operators(mesh, k=size, k_ops=OPERATOR_SIZE,
                                                     parts=parts, distances=g)
    return ShapeData(mesh, raw, bases), g


@dataclass
class TruthPair:
    """The ground-truth source points of a pair and its errors' distance tables (plain and,
    when the target has a ``.sym.vts``, with the symmetric truth accepted)."""

    src: np.ndarray
    plain: object              # TruthDistances
    sym: object | None         # TruthDistances or None

    def errors(self, target: np.ndarray) -> tuple[np.ndarray, np.ndarray | None]:
        pred = target[self.src]
        return self.plain.errors(pred), None if self.sym is None else self.sym.errors(pred)


def truth_pair(pair: Pair, a: ShapeData, b: ShapeData, g_b: np.ndarray,
               gt: GroundTruth | None = None) -> TruthPair:
    from ..correspondence.ground_truth import TruthDistances

    gt = gt if gt is not None else pair_ground_truth(pair, a.mesh.n_vertices,
                                                     b.mesh.n_vertices)
    plain = TruthDistances(b.mesh, gt.tgt, distances=g_b)
    sym = None if gt.sym is None else TruthDistances(b.mesh, gt.tgt, gt.sym, distances=g_b)
    return TruthPair(gt.src, plain, sym)


@dataclass
class MapScore:
    """One variant's map on one pair: its errors (plain, and with the symmetric truth) and the
    seconds it took."""

    plain: np.ndarray
    sym: np.ndarray | None
    seconds: float


def map_pair(variants: Sequence[MapVariant], a: ShapeData, b: ShapeData,
             truth: TruthPair) -> list[MapScore]:
    """Every variant's map A → B and its errors (the work of a pair, wherever it runs)."""
    from ..correspondence.fmaps import fmap_match

    out = []
    for v in variants:
        t0 = time.perf_counter()
        tgt, _ = fmap_match(a.mesh, b.mesh, v.descriptors(a.raw), v.descriptors(b.raw),
                            v.options, bases=(a.bases[v.basis_size], b.bases[v.basis_size]))
        secs = time.perf_counter() - t0
        plain, sym = truth.errors(tgt)
        out.append(MapScore(plain, sym, secs))
    return out


class MapEvaluation:
    """Runs every variant on every pair of the datasets (see the module docstring)."""

    def __init__(self, datasets: Sequence[Dataset], cache=None, jobs: int | None = None,
                 variants: Sequence[MapVariant] = MAP_VARIANTS, log: Log | None = None):
        self.datasets = list(datasets)
        self.cache, self.jobs = cache, jobs
        self.variants = list(variants)
        self.log = log or quiet
        self.timer = Timer()
        self.stats: dict = defaultdict(MapStats)
        self.done = 0
        self.total = sum(len(ds.pairs) for ds in self.datasets)

    def run(self) -> MapEvaluation:
        for ds in self.datasets:
            self._run_dataset(ds)
        return self

    def _prepare(self, ds: Dataset, name: str) -> tuple[ShapeData, np.ndarray]:
        from ..io.meshes import load_mesh

        t0 = time.perf_counter()
        mesh = load_mesh(str(ds.shapes[name]))
        out = prepare_shape(mesh, self.variants, self.cache, self.jobs, self.timer)
        self.log(f"{ds.key}: {name} ready ({time.perf_counter() - t0:.1f} s)")
        return out

    def _run_dataset(self, ds: Dataset) -> None:
        from ..core.geodesics import geodesic_distances

        by_target = defaultdict(list)
        for p in ds.pairs:
            by_target[p.target].append(p)
        shapes: dict[str, ShapeData] = {}
        pending = list(ds.pairs)
        for name in process_order(ds):
            shapes[name], g = self._prepare(ds, name)
            for p in by_target[name]:
                if p.source in shapes:
                    self._run_pair(p, shapes[p.source], shapes[name], g)
                    pending.remove(p)
            del g
        for p in pending:   # sources that came after their target (cycles in the pair graph)
            with self.timer("geodesics (operators, errors)"):
                g = geodesic_distances(shapes[p.target].mesh, jobs=self.jobs)
            self._run_pair(p, shapes[p.source], shapes[p.target], g)

    def _run_pair(self, pair: Pair, a: ShapeData, b: ShapeData, g_b: np.ndarray) -> None:
        self.record(pair, map_pair(self.variants, a, b, truth_pair(pair, a, b, g_b)))

    def record(self, pair: Pair, scores: Sequence[MapScore]) -> None:
        """Pool one pair's scores (every run records the pairs in the same order)."""
        label = f"{pair.source}-{pair.target}"
        line = []
        for v, s in zip(self.variants, scores):
            self.timer.add(f"maps: {v.figure}", s.seconds)
            self.stats[(pair.row, v.name)].add(label, s.plain, s.sym, s.seconds)
            shown = s.plain if s.sym is None else s.sym
            line.append(f"{v.name.split(' ', 1)[-1]} {finite_mean(shown):.3f}")
        self.done += 1
        self.log(f"[{self.done}/{self.total}] {pair.row} {label}: " + ", ".join(line))

    def order(self, ds: Dataset) -> list[Pair]:
        """The pairs of ``ds`` in the order :meth:`run` records them."""
        by_target = defaultdict(list)
        for p in ds.pairs:
            by_target[p.target].append(p)
        seen, out = set(), []
        for name in process_order(ds):
            seen.add(name)
            out += [p for p in by_target[name] if p.source in seen]
        done = set(out)
        return out + [p for p in ds.pairs if p not in done]

    def results(self) -> dict:
        rows = [r for r in MAP_ROWS if any(k[0] == r for k in self.stats)]
        table = {r: {v.name: self.stats[(r, v.name)].summary() for v in self.variants
                     if (r, v.name) in self.stats} for r in rows}
        return with_paper_mix({
            "rows": rows, "table": table, "taus": TAUS.tolist(),
            "variants": {v.name: {"figure": v.figure, "blocks": list(v.blocks),
                                  "columns": None if v.columns is None else list(v.columns),
                                  "options": v.options.to_dict()} for v in self.variants},
            "timings": dict(self.timer.seconds)})


def with_paper_mix(res: dict) -> dict:
    """Add the row ``faust5k:mix``: the paper's whole-FAUST test, whose pairs are 10% intra- and
    90% inter-subject — here the curves and means of the two rows weighted 0.1 / 0.9 (what 10
    random pairs drawn in that mix give in expectation). Nothing is added without both rows."""
    if not all(r in res["table"] for r in PAPER_MIX) or MIX_ROW in res["table"]:
        return res
    mix = weighted_rows({r: res["table"][r] for r in PAPER_MIX}, PAPER_MIX)
    res["table"][MIX_ROW] = {n: mix[n] for n in res["variants"] if n in mix}
    res["rows"] = [MIX_ROW] + [r for r in res["rows"] if r != MIX_ROW]
    return res

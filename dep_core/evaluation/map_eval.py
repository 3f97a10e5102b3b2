"""The functional-map evaluation (paper Section 7.2, Figs. 9 and 11): ``dep evaluate --maps``.

Every test pair of FAUST_5k_BCICP (intra- and inter-subject rows), TOSCA_Isometric_5k_BCICP
and cat/lion (lion -> cat) is matched by :func:`dep_core.correspondence.fmaps.fmap_match` in three groups of
variants, and each is scored with docs/SPEC.md §8's geodesic error (Dijkstra on the target's edge
graph / sqrt(target area), with and without the symmetric ground truth):

* **Fig. 9, descriptor constraints**: HKS100, WKS100 or DEP100, 6 columns each (the paper's
  first, last and multiples of 20: scales 1, 20, 40, 60, 80, 100), preserved with products
  (descriptor commutativity, Nogneng & Ovsjanikov 2017), Laplacian commutativity;
* **Fig. 11, commutativity constraints**: the standard functional constraint (descriptor
  preservation only) with HKS100 + WKS100, and the operator LBO, DEP (the score operator Š,
  δ = 1, c = 0.1), LBO+DEP or LBO+DIS (the geodesic-distance operator);
* **our pipeline**: ``fmap_match``'s defaults (WKS100 + DEP16, LBO+DEP, the orientation term,
  sizes 30/40/50, ZoomOut to 110), whose weights were chosen on the 11 FAUST inter pairs: the
  other rows are out of sample for it.

Both figures follow the paper's set-up otherwise: a 30 x 30 map, spectral ICP as the
post-processing step, no orientation term, the symmetric ground truth accepted (its curves).

Cost: each shape is prepared once (descriptors from the cache, a 110-function basis, the
reduced Š and distance operators, ``fmaps.reduce_operators``), after which a pair needs no
N x N matrix but the target's geodesics for its errors; shapes are visited in an order where a
target comes after its sources (its geodesics are computed once, for both purposes).
"""
from __future__ import annotations

import json
import time
from collections import defaultdict
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np

from ..core.errors import ParameterError
from ..correspondence.options import CorrespondenceOptions
from .descriptor_eval import (
    TAUS,
    TITLES,
    Dataset,
    Timer,
    _process_order,
    bcicp,
    cat_lion,
    error_curve,
    pair_ground_truth,
    save_figure,
    shape_descriptors,
)

#: The paper's 6 columns of a 100-scale descriptor: scales 1, 20, 40, 60, 80 and 100.
PAPER_COLUMNS = (0, 19, 39, 59, 79, 99)

#: Rows of the map evaluation: dataset key, optional FAUST group.
MAP_ROWS = ("faust5k:intra", "faust5k:inter", "tosca", "catlion")
MAP_DATASETS = ("faust5k", "tosca", "catlion")
#: The paper's "whole FAUST" test: 10% intra- and 90% inter-subject pairs (Section 7.2).
PAPER_MIX = {"faust5k:intra": 0.1, "faust5k:inter": 0.9}
ROW_TITLES = {"faust5k:mix": "FAUST 10% intra + 90% inter", "faust5k:intra": "FAUST intra",
              "faust5k:inter": "FAUST inter",
              "tosca": "TOSCA isometric", "catlion": "cat/lion"}

#: A basis this large serves the figures (k = 30) and the pipeline's ZoomOut (110).
BASIS_SIZE = 110
#: Reductions of Š / the distance operator to this size serve every map size used here.
OPERATOR_SIZE = 50


@dataclass(frozen=True)
class MapVariant:
    """One way of computing a map: descriptor blocks and the map's options.

    ``blocks`` are raw descriptor names of :data:`dep_core.evaluation.descriptor_eval.RAW`; ``columns`` the
    columns kept of each (None: all of them).
    """

    name: str
    figure: str                       # 'fig9', 'fig11' or 'pipeline'
    blocks: tuple[str, ...]
    columns: tuple[int, ...] | None
    options: CorrespondenceOptions = CorrespondenceOptions()

    def descriptors(self, raw: dict) -> np.ndarray:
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

Log = Callable[[str], None]


# ---------------------------------------------------------------------------------------------
# pairs
# ---------------------------------------------------------------------------------------------

def map_datasets(data_dir, keys: Sequence[str] = MAP_DATASETS, quick: bool = False
                 ) -> list[Dataset]:
    """The datasets of the map evaluation (``quick``: 2 pairs per row, TOSCA of 2 classes)."""
    data = Path(data_dir)
    out = []
    for key in keys:
        if key == "faust5k":
            ds = bcicp(data / TITLES[key], key)
            if quick:
                ds.pairs = ([p for p in ds.pairs if p.group == "intra"][:2]
                            + [p for p in ds.pairs if p.group == "inter"][:2])
        elif key == "tosca":
            ds = bcicp(data / TITLES[key], key)
            if quick:
                ds.pairs = [ds.pairs[0], ds.pairs[len(ds.pairs) // 2]]
        elif key == "catlion":
            ds = cat_lion(data / TITLES[key])
        else:
            raise ParameterError(f"--datasets: {key!r} is not in the map evaluation; choose "
                                 f"from {','.join(MAP_DATASETS)}")
        used = {p.source for p in ds.pairs} | {p.target for p in ds.pairs}
        ds.shapes = {n: path for n, path in ds.shapes.items() if n in used}
        out.append(ds)
    return out


def row_of(pair) -> str:
    return f"{pair.dataset}:{pair.group}" if pair.group else pair.dataset


# ---------------------------------------------------------------------------------------------
# per shape
# ---------------------------------------------------------------------------------------------

@dataclass
class ShapeData:
    """What the maps of one shape need, without its N x N geodesics."""

    mesh: object
    raw: dict
    basis: object


def prepare_shape(mesh, variants: Sequence[MapVariant], cache=None, jobs: int | None = None,
                  timer: Timer | None = None) -> tuple[ShapeData, np.ndarray]:
    """Descriptors, basis and reduced operators of one shape; returns them and its geodesics."""
    from ..correspondence import fmaps
    from ..core.geodesics import geodesic_distances

    timer = timer or Timer()
    names = sorted({b for v in variants for b in v.blocks})
    raw, g = shape_descriptors(mesh, names, cache, jobs, timer)
    if g is None:
        with timer("geodesics (operators, errors)"):
            g = geodesic_distances(mesh, jobs=jobs)
    parts = sorted({p for v in variants for p in v.options.operator.split("+")
                    if p in ("dep", "dis")})
    with timer("bases and reduced operators (Š, distance)"):
        basis = fmaps.basis_with_operators(mesh, BASIS_SIZE, OPERATOR_SIZE, parts, distances=g)
    return ShapeData(mesh, raw, basis), g


# ---------------------------------------------------------------------------------------------
# statistics
# ---------------------------------------------------------------------------------------------

@dataclass
class MapStats:
    """Errors of one variant over the pairs of one row, pooled over ground-truth points."""

    counts_plain: np.ndarray = field(default_factory=lambda: np.zeros(TAUS.size))
    counts_sym: np.ndarray = field(default_factory=lambda: np.zeros(TAUS.size))
    points: int = 0
    sum_plain: float = 0.0
    sum_sym: float = 0.0
    unreached: int = 0
    has_sym: bool = True
    pairs: list = field(default_factory=list)      # (label, mean plain, mean sym, seconds)

    def add(self, label: str, plain: np.ndarray, sym: np.ndarray | None, seconds: float):
        sym_ = plain if sym is None else sym
        self.has_sym &= sym is not None
        self.counts_plain += error_curve(plain) * plain.size
        self.counts_sym += error_curve(sym_) * plain.size
        self.points += plain.size
        finite = np.isfinite(plain)
        self.unreached += int((~finite).sum())
        self.sum_plain += float(plain[finite].sum())
        self.sum_sym += float(sym_[np.isfinite(sym_)].sum())
        self.pairs.append((label, float(plain[finite].mean()),
                           float(sym_[np.isfinite(sym_)].mean()), seconds))

    def summary(self) -> dict:
        n = max(self.points - self.unreached, 1)
        return {"pairs": len(self.pairs), "points": self.points,
                "mean_error_plain": self.sum_plain / n,
                "mean_error_sym": self.sum_sym / n if self.has_sym else None,
                "curve_plain": (self.counts_plain / max(self.points, 1)).tolist(),
                "curve_sym": (self.counts_sym / max(self.points, 1)).tolist()
                if self.has_sym else None,
                "unreached": self.unreached,
                "seconds_median": float(np.median([p[3] for p in self.pairs])),
                "per_pair": self.pairs}


# ---------------------------------------------------------------------------------------------
# the driver
# ---------------------------------------------------------------------------------------------

class MapEvaluation:
    """Runs every variant on every pair of the datasets (see the module docstring)."""

    def __init__(self, datasets: Sequence[Dataset], cache=None, jobs: int | None = None,
                 variants: Sequence[MapVariant] = MAP_VARIANTS, log: Log | None = None):
        self.datasets = list(datasets)
        self.cache, self.jobs = cache, jobs
        self.variants = list(variants)
        self.log = log or (lambda m: None)
        self.timer = Timer()
        self.stats: dict = defaultdict(MapStats)
        self.done = 0
        self.total = sum(len(ds.pairs) for ds in self.datasets)

    def run(self) -> MapEvaluation:
        for ds in self.datasets:
            self._run_dataset(ds)
        return self

    def _run_dataset(self, ds: Dataset) -> None:
        from ..core.geodesics import geodesic_distances
        from ..io.meshes import load_mesh

        by_target = defaultdict(list)
        for p in ds.pairs:
            by_target[p.target].append(p)
        shapes: dict[str, ShapeData] = {}
        pending = list(ds.pairs)
        for name in _process_order(ds):
            t0 = time.perf_counter()
            mesh = load_mesh(str(ds.shapes[name]))
            shapes[name], g = prepare_shape(mesh, self.variants, self.cache, self.jobs,
                                            self.timer)
            self.log(f"{ds.key}: {name} ready ({time.perf_counter() - t0:.1f} s)")
            for p in by_target[name]:
                if p.source in shapes:
                    self._run_pair(p, shapes[p.source], shapes[name], g)
                    pending.remove(p)
            del g
        for p in pending:   # sources that came after their target (cycles in the pair graph)
            with self.timer("geodesics (operators, errors)"):
                g = geodesic_distances(shapes[p.target].mesh, jobs=self.jobs)
            self._run_pair(p, shapes[p.source], shapes[p.target], g)

    def _run_pair(self, pair, a: ShapeData, b: ShapeData, g_b: np.ndarray) -> None:
        from ..correspondence.ground_truth import TruthDistances
        from ..correspondence.fmaps import fmap_match

        gt = pair_ground_truth(pair, a.mesh.n_vertices, b.mesh.n_vertices)
        plain_d = TruthDistances(b.mesh, gt.tgt, distances=g_b)
        sym_d = None if gt.sym is None else TruthDistances(b.mesh, gt.tgt, gt.sym,
                                                           distances=g_b)
        label = f"{pair.source}-{pair.target}"
        line = []
        for v in self.variants:
            t0 = time.perf_counter()
            tgt, _ = fmap_match(a.mesh, b.mesh, v.descriptors(a.raw), v.descriptors(b.raw),
                                v.options, bases=(a.basis, b.basis))
            secs = time.perf_counter() - t0
            self.timer.add(f"maps: {v.figure}", secs)
            pred = tgt[gt.src]
            plain = plain_d.errors(pred)
            sym = None if sym_d is None else sym_d.errors(pred)
            self.stats[(row_of(pair), v.name)].add(label, plain, sym, secs)
            shown = plain if sym is None else sym
            line.append(f"{v.name.split(' ', 1)[-1]} {np.mean(shown[np.isfinite(shown)]):.3f}")
        self.done += 1
        self.log(f"[{self.done}/{self.total}] {row_of(pair)} {label}: " + ", ".join(line))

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
    if not all(r in res["table"] for r in PAPER_MIX) or "faust5k:mix" in res["table"]:
        return res
    rows = {r: res["table"][r] for r in PAPER_MIX}
    mix = {}
    for name in set.intersection(*(set(t) for t in rows.values())):
        parts = [(w, rows[r][name]) for r, w in PAPER_MIX.items()]

        def weighted(key, parts=parts):
            if any(s[key] is None for _, s in parts):
                return None
            vals = [np.asarray(s[key], dtype=float) for _, s in parts]
            out = sum(w * v for (w, _), v in zip(parts, vals))
            return out.tolist() if out.ndim else float(out)

        mix[name] = {"pairs": sum(s["pairs"] for _, s in parts),
                     "points": sum(s["points"] for _, s in parts),
                     "weights": dict(PAPER_MIX),
                     **{k: weighted(k) for k in ("mean_error_plain", "mean_error_sym",
                                                 "curve_plain", "curve_sym")},
                     "unreached": sum(s["unreached"] for _, s in parts),
                     "seconds_median": None, "per_pair": []}
    order = [n for n in res["variants"] if n in mix]
    res["table"]["faust5k:mix"] = {n: mix[n] for n in order}
    res["rows"] = ["faust5k:mix"] + [r for r in res["rows"] if r != "faust5k:mix"]
    return res


# ---------------------------------------------------------------------------------------------
# output
# ---------------------------------------------------------------------------------------------

def _pairs(n: int) -> str:
    return f"{n} pair" if n == 1 else f"{n} pairs"


def _headline(s: dict) -> float:
    return s["mean_error_sym"] if s["mean_error_sym"] is not None else s["mean_error_plain"]


def _mean_cell(s: dict | None) -> str:
    if s is None:
        return "–"
    if s["mean_error_sym"] is None:
        return f"{s['mean_error_plain']:.4f} (no sym. GT)"
    return f"{s['mean_error_sym']:.4f} / {s['mean_error_plain']:.4f}"


def markdown_tables(res: dict) -> str:
    rows = res["rows"]
    lines = []
    for figure, title in (("fig9", "Fig. 9: descriptor constraints (6 columns, LBO, ICP)"),
                          ("fig11", "Fig. 11: commutativity operators (HKS + WKS, ICP)"),
                          ("pipeline", "Our pipeline (`fmap_match` defaults)")):
        names = [n for n, v in res["variants"].items() if v["figure"] == figure]
        if not names:
            continue
        lines += [f"### {title}\n",
                  ("Mean geodesic error / sqrt(area), symmetric GT accepted / not accepted "
                   "(pairs in brackets).\n"),
                  "| variant | " + " | ".join(
                      f"{ROW_TITLES.get(r, r)} ({next(iter(res['table'][r].values()))['pairs']})"
                      for r in rows) + " |",
                  "|---|" + "---:|" * len(rows)]
        for n in names:
            cells = [_mean_cell(res["table"][r].get(n)) for r in rows]
            best = [min((_headline(res["table"][r][m]), m) for m in names
                        if m in res["table"][r])[1] for r in rows]
            cells = [f"**{c}**" if b == n else c for c, b in zip(cells, best)]
            lines.append(f"| {n.split(' ', 1)[-1] if figure != 'pipeline' else n} | "
                         + " | ".join(cells) + " |")
        lines.append("")
    return "\n".join(lines)


def plot_figures(res: dict, out_dir: Path) -> list[str]:
    """``fig9.png`` and ``fig11.png``: one panel per row, the paper's curves (sym. GT where
    there is one), our pipeline dashed for reference."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    files = []
    rows = res["rows"]
    taus = np.asarray(res["taus"])
    for figure, title in (("fig9", "descriptor constraints (6 columns each), LBO, ICP"),
                          ("fig11", "commutativity operators, HKS + WKS, ICP")):
        names = [n for n, v in res["variants"].items() if v["figure"] == figure]
        if not names:
            continue
        fig, axes = plt.subplots(1, len(rows), figsize=(4.0 * len(rows), 3.7), squeeze=False)
        for ax, r in zip(axes[0], rows):
            entries = res["table"][r]
            for i, n in enumerate(names + ["pipeline"]):
                s = entries.get(n)
                if s is None:
                    continue
                curve = s["curve_sym"] if s["curve_sym"] is not None else s["curve_plain"]
                style = ({"color": "0.45", "ls": "--", "lw": 1.0} if n == "pipeline"
                         else {"color": f"C{i}", "lw": 1.5})
                ax.plot(taus, curve, label=f"{n.split(' ', 1)[-1]} ({_headline(s):.3f})",
                        **style)
            some = next(iter(entries.values()))
            sym = " (sym. GT)" if some["curve_sym"] is not None else ""
            ax.set(title=f"{ROW_TITLES.get(r, r)}, {_pairs(some['pairs'])}{sym}",
                   xlabel="geodesic error / sqrt(area)", xlim=(0, taus[-1]), ylim=(0, 1))
            ax.grid(alpha=0.3)
            ax.legend(fontsize=7, loc="lower right")
        axes[0][0].set_ylabel("share of points with error ≤ r")
        fig.suptitle(f"Functional maps: {title}", fontsize=10)
        files.append(save_figure(fig, out_dir, f"{figure}.png"))
    return files


def write_map_results(res: dict, out_dir, command: str, wall: float,
                      plots: bool = True) -> Path:
    """``maps.json``, ``maps.md`` and ``fig9.png`` / ``fig11.png`` into ``out_dir``."""
    from ..io.atomic import atomic_open

    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    pngs = plot_figures(res, out) if plots else []
    with atomic_open(out / "maps.json", "w") as fh:
        json.dump({**res, "command": command, "wall_seconds": wall}, fh, indent=1)
    md = ["# Functional-map evaluation (generated)\n",
          f"Command: `{command}`  \nWall time: {wall:.0f} s ({wall / 60:.1f} min)\n",
          markdown_tables(res), "### Time per stage\n", "| stage | seconds |", "|---|---:|"]
    md += [f"| {k} | {v:.0f} |" for k, v in sorted(res["timings"].items(), key=lambda x: -x[1])]
    md.append("")
    if pngs:
        md += ["### Plots\n"] + [f"![{p}]({p})" for p in pngs]
    with atomic_open(out / "maps.md", "w") as fh:
        fh.write("\n".join(md) + "\n")
    return out / "maps.md"


def run(args) -> int:
    """``dep evaluate --maps``: returns the exit status (errors raise DepError)."""
    from .descriptor_eval import DATASETS, run_context

    t0 = time.perf_counter()
    keys = [k.strip() for k in args.datasets.split(",") if k.strip()]
    if args.datasets == ",".join(DATASETS):     # the descriptor evaluation's default list
        keys = list(MAP_DATASETS)
    data, log, cache = run_context(args, "dep evaluate --maps")
    datasets = map_datasets(data, keys, bool(args.quick))
    ev = MapEvaluation(datasets, cache, args.jobs, log=log).run()
    res = ev.results()
    wall = time.perf_counter() - t0
    argv = ["--maps"] + (["--quick"] if args.quick else []) + ["--out", str(args.out)]
    if keys != list(MAP_DATASETS):
        argv += ["--datasets", ",".join(keys)]
    path = write_map_results(res, Path(args.out) / "fmaps", "dep evaluate " + " ".join(argv),
                             wall, plots=not args.no_plots)
    log(f"done in {wall:.0f} s: {path}")
    return 0

"""Functional maps (issue 5): quality on FAUST_5k_BCICP inter-subject pairs, the pyFM peer side by
side, the paper's Fig. 9 / Fig. 11 experiments, and the pipeline's speed.

Usage (from the repository root, venv active)::

    python bench/bench_fmaps.py quality            # ours on the 11 FAUST inter pairs (table row)
    python bench/bench_fmaps.py peer               # pyFM (pip install pyfmaps) on the same pairs
    python bench/bench_fmaps.py table              # both + docs/results/fmaps/comparison.md
    python bench/bench_fmaps.py speed              # pipeline time on two ~5000-vertex meshes
    python bench/bench_fmaps.py compare            # before / after the orientation decision
                                                   # and pyFM, held-out FAUST pairs (issue 19)

The paper's Figs. 9 and 11 over every test pair are ``dep evaluate --maps``
(dep_core/evaluation/map_eval.py).

Data are read from ``--data DIR``, else ``$DEP_DATA_DIR``, else ``../shared/data`` beside the
repository (bench/datadir.py); nothing of it is written out
except error statistics. Ground truth (FAUST_5k_BCICP SOURCE.md): ``A.vts`` line k and ``B.vts``
line k are the same point, 1-based; ``*.sym.vts`` is the left-right symmetric ground truth.
The error is docs/SPEC.md §8's: Dijkstra distance on the target's edge graph / sqrt(target area),
the mean over the ground-truth points.
"""
from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from datadir import add_data_argument, data_dir

import dep_core
from dep_core.correspondence.ground_truth import geodesic_error
from dep_core.evaluation.metrics import is_map_flipped

DATA = data_dir()   # main() sets it from --data
OUT = ROOT / "docs" / "results" / "fmaps"
TAUS = np.linspace(0.0, 0.25, 101)


# ------------------------------------------------------------------------------------------------
# datasets
# ------------------------------------------------------------------------------------------------

def _subject(name: str) -> int:
    return int(name.rsplit("_", 1)[1]) // 10


def _bcicp_pairs(folder: str) -> list[tuple[str, str]]:
    root = DATA / folder
    have = {p.stem for p in (root / "vtx_5k").glob("*.off")}
    pairs = []
    for line in (root / "test_pairs.txt").read_text().split("\n"):
        parts = line.split()
        if len(parts) == 2 and parts[0] in have and parts[1] in have:
            pairs.append((parts[0], parts[1]))
    return pairs


def faust_pairs(kind: str) -> list[tuple[str, str]]:
    """FAUST_5k_BCICP test pairs present here; kind 'inter' | 'intra'."""
    pairs = _bcicp_pairs("FAUST_5k_BCICP")
    inter = [p for p in pairs if _subject(p[0]) != _subject(p[1])]
    return inter if kind == "inter" else [p for p in pairs if p not in inter]


#: Held out from every tuning of the pipeline (issue 19): 10 FAUST_5k inter-subject pairs that
#: are not among the test pairs, drawn with this seed (:func:`faust_heldout_pairs`).
HELDOUT_SEED = 19


def faust_heldout_pairs(n: int = 10) -> list[tuple[str, str]]:
    """``n`` inter-subject pairs of the FAUST_5k shapes here that are not test pairs (drawn with
    :data:`HELDOUT_SEED`, sorted): the pairs the orientation decision was never tuned on."""
    root = DATA / "FAUST_5k_BCICP"
    names = sorted(p.stem for p in (root / "vtx_5k").glob("*.off"))
    test = set(_bcicp_pairs("FAUST_5k_BCICP"))
    pool = [(a, b) for a in names for b in names
            if _subject(a) != _subject(b) and a < b and (a, b) not in test and (b, a) not in test]
    pick = np.random.default_rng(HELDOUT_SEED).choice(len(pool), n, replace=False)
    return sorted(pool[i] for i in pick)


def _vts(folder: str, name: str, sym: bool = False) -> np.ndarray:
    path = DATA / folder / "vtx_5k" / "corres" / f"{name}{'.sym' if sym else ''}.vts"
    return np.loadtxt(path, dtype=np.int64).ravel() - 1  # 1-based on disk


class Pair:
    """Source, target, ground truth (src_idx, tgt_idx, sym_idx or None) of one test pair."""

    def __init__(self, label, path_a, path_b, src, tgt, sym):
        self.label, self.path_a, self.path_b = label, str(path_a), str(path_b)
        self.src, self.tgt, self.sym = src, tgt, sym
        self._meshes = None
        self._geodesics = None
        self.chosen = {}   # method label -> the orientation decision's winner (compare)

    def meshes(self):
        if self._meshes is None:
            self._meshes = dep_core.load_mesh(self.path_a), dep_core.load_mesh(self.path_b)
        return self._meshes

    def geodesics(self):
        """Both meshes' all-pairs geodesics, computed once per pair (compare runs several
        methods on one pair); :meth:`drop` frees them."""
        if self._geodesics is None:
            mesh_a, mesh_b = self.meshes()
            self._geodesics = (dep_core.geodesic_distances(mesh_a),
                               dep_core.geodesic_distances(mesh_b))
        return self._geodesics

    def drop(self):
        self._meshes = self._geodesics = None


def bcicp_pair(folder: str, a: str, b: str) -> Pair:
    src = _vts(folder, a)
    tgt = _vts(folder, b)
    sym_path = DATA / folder / "vtx_5k" / "corres" / f"{b}.sym.vts"
    sym = _vts(folder, b, sym=True) if sym_path.exists() else None
    root = DATA / folder / "vtx_5k"
    return Pair(f"{a}-{b}", root / f"{a}.off", root / f"{b}.off", src, tgt, sym)


def cat_lion_pair() -> Pair:
    root = DATA / "cat_lion_pyFM"
    tgt = np.loadtxt(root / "lion2cat", dtype=np.int64).ravel()
    src = np.arange(tgt.size)
    return Pair("lion-cat", root / "lion-00.off", root / "cat-00.off", src, tgt, None)


def shrec16_partial_pair() -> Pair:
    """SHREC'16 cuts: the partial cat (5110 vertices) -> the full cat (10000); a 0-based .map of
    one full-cat vertex per partial vertex (-1: no match), no symmetric ground truth."""
    root = DATA / "SHREC16_cuts_sample_DPFM"
    tgt = np.loadtxt(root / "maps" / "cuts-cat1_cuts-cat.map", dtype=np.int64).ravel()
    src = np.flatnonzero(tgt >= 0)
    return Pair("cuts-cat1-cuts-cat", root / "shapes" / "cuts-cat1.off",
                root / "shapes" / "cuts-cat.off", src, tgt[src], None)


def dataset(name: str, n_pairs: int | None = None) -> list[Pair]:
    if name in ("faust_inter", "faust_intra"):
        pairs = [bcicp_pair("FAUST_5k_BCICP", a, b) for a, b in faust_pairs(name[6:])]
    elif name == "faust_heldout":
        pairs = [bcicp_pair("FAUST_5k_BCICP", a, b) for a, b in faust_heldout_pairs()]
    elif name == "shrec16_partial":
        pairs = [shrec16_partial_pair()]
    elif name == "tosca":
        pairs = [bcicp_pair("TOSCA_Isometric_5k_BCICP", a, b)
                 for a, b in _bcicp_pairs("TOSCA_Isometric_5k_BCICP")]
        if n_pairs:  # one pair per class first, so a small run still spans the classes
            seen, first, rest = set(), [], []
            for p in pairs:
                cls = p.label.rstrip("-0123456789").split("-")[0].rstrip("0123456789")
                (rest if cls in seen else first).append(p)
                seen.add(cls)
            pairs = first + rest
    elif name == "cat_lion":
        pairs = [cat_lion_pair()]
    else:
        raise SystemExit(f"unknown dataset {name!r}")
    return pairs[:n_pairs] if n_pairs else pairs


def errors_of(pair: Pair, target_idx: np.ndarray) -> tuple[np.ndarray, np.ndarray | None]:
    """Per ground-truth point errors without and (if available) with the symmetric GT."""
    _, mesh_b = pair.meshes()
    pred = np.asarray(target_idx)[pair.src]
    plain = geodesic_error(mesh_b, pred, pair.tgt)
    sym = geodesic_error(mesh_b, pred, pair.tgt, pair.sym) if pair.sym is not None else None
    return plain, sym


def curve(err: np.ndarray) -> np.ndarray:
    return (err[:, None] <= TAUS[None, :]).mean(axis=0)


# ------------------------------------------------------------------------------------------------
# methods
# ------------------------------------------------------------------------------------------------

_CACHE = None


def _cache():
    global _CACHE
    if _CACHE is None:
        _CACHE = dep_core.default_cache()
    return _CACHE


def descriptors(mesh, kind: str, distances=None):
    """Descriptor of one mesh (cached on disk): 'dep' (DEP16), 'dep100', 'hks' or 'wks'
    (100 dimensions)."""
    if kind == "dep":
        spec = dep_core.DescriptorSpec(kind="dep")
    elif kind == "dep100":
        spec = dep_core.DescriptorSpec(kind="dep", scales=dep_core.uniform_scales(100))
    else:
        spec = dep_core.DescriptorSpec(kind=kind)
    return dep_core.compute_descriptor(mesh, spec, cache=_cache(), distances=distances).values


def run_ours(pair: Pair, descriptor="wks+dep", info: dict | None = None, **options):
    """Our pipeline; returns (target_idx, seconds after descriptors and geodesics); ``info``
    is filled by fmap_match (the orientation decision, timings)."""
    from dep_core.correspondence import fmaps

    mesh_a, mesh_b = pair.meshes()
    need_g = options.get("operator", "auto") not in ("lbo", "none") or "dep" in descriptor
    g_a, g_b = pair.geodesics() if need_g else (None, None)
    parts_a, parts_b = [], []
    for kind in descriptor.split("+"):
        parts_a.append(descriptors(mesh_a, kind, distances=g_a))
        parts_b.append(descriptors(mesh_b, kind, distances=g_b))
    da, db = np.hstack(parts_a), np.hstack(parts_b)
    t0 = time.perf_counter()
    tgt, _ = fmaps.fmap_match(mesh_a, mesh_b, da, db, dep_core.CorrespondenceOptions(**options),
                              distances_a=g_a, distances_b=g_b, info=info)
    return tgt, time.perf_counter() - t0


def run_peer(pair: Pair, orient: bool = True):
    """pyFM's own pipeline (README quickstart): WKS, its orientation term, ZoomOut 30 -> 110."""
    from pyFM.functional import FunctionalMapping
    from pyFM.mesh import TriMesh

    # FunctionalMapping(mesh1, mesh2).get_p2p() maps mesh2 -> mesh1, so mesh1 = target (B)
    m1 = TriMesh.load(pair.path_b, area_normalize=True, center=True)
    m2 = TriMesh.load(pair.path_a, area_normalize=True, center=True)
    t0 = time.perf_counter()
    model = FunctionalMapping(m1, m2)
    model.preprocess(descr_type="WKS", subsample_step=2)
    model.fit(K=30, w_descr=1e0, w_lap=1e-1, w_dcomm=1e0, w_orient=1e0 if orient else 0.0)
    fm = model.zoomout_refine(nit=16, step=5)
    p2p = model.get_p2p(fm)
    return np.asarray(p2p), time.perf_counter() - t0


# ------------------------------------------------------------------------------------------------
# commands
# ------------------------------------------------------------------------------------------------

def evaluate(pairs, fn, label, verbose=True):
    rows, plain_all, sym_all, secs = [], [], [], []
    for pair in pairs:
        tgt, dt = fn(pair)
        plain, sym = errors_of(pair, tgt)
        plain_all.append(plain)
        if sym is not None:
            sym_all.append(sym)
        secs.append(dt)
        rows.append((pair.label, float(plain.mean()),
                     float(sym.mean()) if sym is not None else float("nan"), dt))
        if verbose:
            flip = " FLIPPED" if is_map_flipped(rows[-1][1], sym_mean(rows[-1])) else ""
            print(f"  {label:28s} {pair.label:24s} plain {rows[-1][1]:.4f}  sym {rows[-1][2]:.4f}"
                  f"  {dt:5.1f} s{flip}", flush=True)
    plain = np.concatenate(plain_all)
    sym = np.concatenate(sym_all) if sym_all else None
    return {"label": label, "rows": rows, "mean_plain": float(np.mean([r[1] for r in rows])),
            "mean_sym": float(np.mean([r[2] for r in rows])) if sym_all else float("nan"),
            "flipped": flips(rows),
            "curve_plain": curve(plain).tolist(),
            "curve_sym": curve(sym).tolist() if sym is not None else None,
            "seconds": float(np.median(secs))}


def sym_mean(row) -> float | None:
    """A result row's mean error with the symmetric GT, None where there is none."""
    return None if not np.isfinite(row[2]) else row[2]


def flips(rows) -> int | None:
    """How many of the rows' maps are left-right flips (None: no symmetric GT to tell)."""
    marks = [is_map_flipped(r[1], sym_mean(r)) for r in rows]
    return None if any(m is None for m in marks) else sum(marks)


def _save(name: str, result) -> None:
    OUT.mkdir(parents=True, exist_ok=True)
    (OUT / f"{name}.json").write_text(json.dumps(result, indent=1))



def cmd_quality(args):
    pairs = dataset(args.dataset, args.pairs)
    opts = json.loads(args.options) if args.options else {}
    res = evaluate(pairs, lambda p: run_ours(p, args.descriptor, **opts), "ours")
    res["options"], res["descriptor"] = opts, args.descriptor
    print(f"ours ({args.descriptor}, {opts}): mean plain {res['mean_plain']:.4f}  "
          f"sym {res['mean_sym']:.4f}  flipped {res['flipped']}  "
          f"median {res['seconds']:.1f} s/pair")
    if not args.no_save:
        _save(f"{args.dataset}_ours", res)
    return res


def cmd_peer(args):
    pairs = dataset(args.dataset, args.pairs)
    out = {}
    for orient in ((True,) if args.orient_only else (True, False)):
        label = "pyFM WKS+orient+ZoomOut" if orient else "pyFM WKS+ZoomOut (no orient)"
        res = evaluate(pairs, lambda p, o=orient: run_peer(p, o), label)
        print(f"{label}: mean plain {res['mean_plain']:.4f}  sym {res['mean_sym']:.4f}  "
              f"flipped {res['flipped']}")
        out["orient" if orient else "no_orient"] = res
        if not args.no_save:
            _save(f"{args.dataset}_peer_" + ("orient" if orient else "no_orient"), res)
    return out


MAP_ROWS = {"faust_inter": "faust5k:inter", "faust_intra": "faust5k:intra", "tosca": "tosca",
            "cat_lion": "catlion"}


def _ours_from_maps(dataset: str):
    """Our pipeline's per-pair results from `dep evaluate --maps` (maps.json: the same
    fmap_match defaults on the same meshes), in this script's result format."""
    path = OUT / "maps.json"
    if not path.exists():
        return None
    s = json.loads(path.read_text())["table"].get(MAP_ROWS[dataset], {}).get("pipeline")
    if s is None:
        return None
    rows = [(label, plain, sym, secs) for label, plain, sym, secs in s["per_pair"]]
    return {"rows": rows, "mean_plain": float(np.mean([r[1] for r in rows])),
            "mean_sym": float(np.mean([r[2] for r in rows])),
            "seconds": s["seconds_median"]}


def cmd_table(args):
    """Markdown table from the saved JSON results of `quality` and `peer` (ours falls back to
    `dep evaluate --maps`'s pipeline row); comparison.md, or comparison_<dataset>.md."""
    rows = []
    stem = args.dataset
    for name, label in ((f"{stem}_ours", "ours: fmap_match defaults"),
                        (f"{stem}_peer_orient", "pyFM: WKS + orientation + ZoomOut"),
                        (f"{stem}_peer_no_orient", "pyFM: WKS + ZoomOut, no orientation")):
        path = OUT / f"{name}.json"
        r = json.loads(path.read_text()) if path.exists() else None
        if r is None and name.endswith("_ours"):
            r = _ours_from_maps(stem)
        if r is not None:
            rows.append((label, r))
    # only the pairs every method was run on (a peer run may cover a subset, --pairs N)
    by_label = [{row[0]: row for row in r["rows"]} for _, r in rows]
    common = [row[0] for row in rows[0][1]["rows"] if all(row[0] in d for d in by_label)] \
        if rows else []
    lines = [f"{len(common)} pairs that every method below was run on.", "",
             "| method | mean error, sym. GT accepted | mean error, no sym. | flipped | s/pair |",
             "|---|---|---|---|---|"]
    for (label, r), d in zip(rows, by_label):
        plain = np.mean([d[k][1] for k in common])
        sym = np.mean([d[k][2] for k in common])
        f = flips([d[k] for k in common])
        lines.append(f"| {label} | {sym:.4f} | {plain:.4f} | {'–' if f is None else f} "
                     f"| {r['seconds']:.1f} |")
    if rows:
        lines += ["", "Per pair (plain / sym):", "",
                  "| pair | " + " | ".join(label for label, _ in rows) + " |",
                  "|---|" + "---|" * len(rows)]
        for k in common:
            cells = [f"{d[k][1]:.3f} / {d[k][2]:.3f}" for d in by_label]
            lines.append(f"| {k} | " + " | ".join(cells) + " |")
    text = "\n".join(lines) + "\n"
    OUT.mkdir(parents=True, exist_ok=True)
    name = "comparison.md" if stem == "faust_inter" else f"comparison_{stem}.md"
    (OUT / name).write_text(text)
    print(text)


def _peer_available() -> bool:
    try:
        import pyFM  # noqa: F401
    except ImportError:
        return False
    return True


def _ours_decided(label: str):
    """Ours with the orientation decision; the winner is kept on the pair (the table says it)."""
    def run(pair):
        info: dict = {}
        out = run_ours(pair, info=info)
        pair.chosen[label] = info.get("orientation", {}).get("chosen", "")
        return out
    return run


def _flip_mark(row) -> str:
    return " (flip)" if is_map_flipped(row[1], sym_mean(row)) else ""


#: The pipeline as it was before issue 19: no orientation decision (the most consistent size's
#: map), refined by ZoomOut to 110 in steps of 5.
BEFORE_19 = {"decide_orientation": False, "k_final": 110, "final_step": 5}


def cmd_compare(args):
    """Ours before issue 19 (:data:`BEFORE_19`), ours now, and pyFM (its orientation term),
    on the same pairs, interleaved pair by pair so that machine load falls on all three alike;
    a table with both errors and the flips."""
    pairs = dataset(args.dataset, args.pairs)
    after = "ours: orientation decided"
    methods = [("ours, before (no orientation decision, ZoomOut to 110)",
                lambda p: run_ours(p, **BEFORE_19)),
               (after, _ours_decided(after))]
    if args.no_peer:
        pass
    elif _peer_available():
        methods.append(("pyFM 1.3.1: WKS + orientation + ZoomOut", lambda p: run_peer(p, True)))
    else:
        print("pyFM is not installed (pip install pyfmaps): compared without it", flush=True)
    results = {label: [] for label, _ in methods}
    for pair in pairs:
        for label, fn in methods:
            results[label].append(evaluate([pair], fn, label)["rows"][0])
        pair.drop()   # the geodesics of one pair at a time
    lines = [f"{args.dataset}: {len(pairs)} pairs", "",
             "| method | mean error, sym. GT accepted | mean error, no sym. | flipped | s/pair |",
             "|---|---|---|---|---|"]
    for label, rows in results.items():
        f = flips(rows)
        sym = np.mean([r[2] for r in rows])
        lines.append(f"| {label} | {f'{sym:.4f}' if np.isfinite(sym) else '–'} | "
                     f"{np.mean([r[1] for r in rows]):.4f} | {'–' if f is None else f} | "
                     f"{np.median([r[3] for r in rows]):.1f} |")
    lines += ["", "Per pair, plain / sym. (the winner of the decision in brackets):", "",
              "| pair | " + " | ".join(results) + " |", "|---|" + "---|" * len(results)]
    for i, pair in enumerate(pairs):
        cells = []
        for label, rows in results.items():
            won = f" [{pair.chosen[label]}]" if pair.chosen.get(label) else ""
            sym = f"{rows[i][2]:.3f}" if np.isfinite(rows[i][2]) else "–"
            cells.append(f"{rows[i][1]:.3f} / {sym}{_flip_mark(rows[i])}{won}")
        lines.append(f"| {pair.label} | " + " | ".join(cells) + " |")
    text = "\n".join(lines) + "\n"
    print(text)
    if not args.no_save:
        OUT.mkdir(parents=True, exist_ok=True)
        (OUT / f"orientation_{args.dataset}.md").write_text(text)
        _save(f"orientation_{args.dataset}", results)


def cmd_speed(args):
    """The correspondence pipeline on two ~5000-vertex FAUST_5k meshes, after descriptors and
    geodesics, each run beside one scipy all-pairs Dijkstra (the baseline, docs/SPEC.md §9)."""
    from scipy.sparse.csgraph import dijkstra

    pair = dataset("faust_inter", 1)[0]
    mesh_a, mesh_b = pair.meshes()
    g_a, g_b = dep_core.geodesic_distances(mesh_a), dep_core.geodesic_distances(mesh_b)
    da = np.hstack([descriptors(mesh_a, k, distances=g_a) for k in ("wks", "dep")])
    db = np.hstack([descriptors(mesh_b, k, distances=g_b) for k in ("wks", "dep")])
    times, bases = [], []
    for _ in range(args.runs):
        t0 = time.perf_counter()
        dep_core.compute_correspondence(mesh_a, mesh_b, da, db, distances=(g_a, g_b))
        times.append(time.perf_counter() - t0)
        t0 = time.perf_counter()
        dijkstra(mesh_b.edge_graph, directed=False)
        bases.append(time.perf_counter() - t0)
    base = float(np.median(bases))
    med = float(np.median(times))
    print(f"compute_correspondence {mesh_a.n_vertices} -> {mesh_b.n_vertices} vertices: median {med:.2f} s "
          f"over {args.runs} runs (all: {', '.join(f'{t:.2f}' for t in times)}); "
          f"one scipy all-pairs Dijkstra: {base:.2f} s; ratio {med / base:.2f}")


def main(argv=None):
    global DATA
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    add_data_argument(ap)
    sub = ap.add_subparsers(dest="cmd", required=True)
    for name in ("quality", "peer"):
        p = sub.add_parser(name)
        p.add_argument("--pairs", type=int, default=None, help="only the first N pairs")
        p.add_argument("--no-save", action="store_true")
        p.add_argument("--dataset", default="faust_inter",
                       choices=("faust_inter", "faust_intra", "tosca", "cat_lion"),
                       help="faust_inter: the issue's 11 pairs (the defaults were chosen on "
                       "them); the others are held out")
        if name == "peer":
            p.add_argument("--orient-only", action="store_true",
                           help="only pyFM's best configuration (with its orientation term)")
        if name == "quality":
            p.add_argument("--descriptor", default="wks+dep")
            p.add_argument("--options", default="", help="JSON dict of fmap_match options")
    p = sub.add_parser("compare", help="ours before / after the orientation decision and pyFM")
    p.add_argument("--dataset", default="faust_heldout",
                   choices=("faust_heldout", "faust_inter", "faust_intra", "tosca",
                            "shrec16_partial", "cat_lion"))
    p.add_argument("--pairs", type=int, default=None, help="only the first N pairs")
    p.add_argument("--no-peer", action="store_true", help="without pyFM")
    p.add_argument("--no-save", action="store_true")
    p = sub.add_parser("table")
    p.add_argument("--dataset", default="faust_inter", choices=tuple(MAP_ROWS))
    p = sub.add_parser("speed")
    p.add_argument("--runs", type=int, default=3)
    args = ap.parse_args(argv)
    DATA = data_dir(args.data)
    {"quality": cmd_quality, "peer": cmd_peer, "table": cmd_table, "speed": cmd_speed,
     "compare": cmd_compare}[args.cmd](args)


if __name__ == "__main__":
    main()

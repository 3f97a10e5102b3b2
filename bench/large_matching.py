"""FAUST matching on subdivided meshes: the hybrid against the proxy and the originals (issue 18).

    python bench/large_matching.py [--data DIR] [--times 1,2] [--shapes 000,001,...]
                                   [--modes hybrid,proxy[,exact]] [--work /tmp/large-auc]
                                   [--json OUT]

For every FAUST registration of ``--shapes`` (``tr_reg_XXX`` of ``FAUST_orig_6890``; same
template, identity ground truth) DEP16 is computed by ``dep compute`` (NPZ, a fresh process,
a cold descriptor cache, GNU time) in these settings:

* **original**: the 6,890-vertex registration (the dense path: every scale exact);
* **hybrid** ``xT``: the registration midpoint-subdivided T times (``bench/make_large.py``:
  27,554 vertices for T = 1, 110,210 for T = 2; vertex i < 6890 stays vertex i, the surface
  is the same), the default path (δ ≤ δ* exact at full resolution, the rest on the proxy);
* **proxy** ``xT``: the same mesh with ``--exact-up-to 0`` (every scale on the 8000-vertex
  proxy, the path of before).
* **exact** ``x1`` (``--modes ...,exact``): the dense path at full resolution (``--exact``,
  an 8G budget: ~4.2 GiB at 27,554 vertices; out of reach at 110K), the ceiling.

Each output is kept under ``--work`` (``meshes/``, ``npz/``, with a ``.run.json`` of its time
and peak memory) and reused by later runs, so every mesh is computed once per setting.

**The evaluation uses the 6,890 original vertices only**, as sources and as targets, in every
setting: the same correspondence problem with the same ground truth (identity), the same AUC
sample and the same geodesic metric (Dijkstra on the original target's edge graph /
sqrt(area); midpoint subdivision keeps the surface and its area), so the three settings differ
only by the descriptor values at those vertices. Matching is the project's: the DEP16 variant of
``dep evaluate`` (``pair_features``: raw DEP), the AUC of docs/SPEC.md §8.5
(``sample_auc`` / ``auc_wins``: 1000 sources, 200 negatives, ties 1/2, pooled over the pairs of
a row) and the nearest-neighbour geodesic errors of §8.6 (``nearest_neighbours``,
``TruthDistances``; mean error, the share within 0.05 and 0.10, and the area under the error
curve over τ in [0, 0.25] divided by 0.25). Rows: the intra-subject pairs, the inter-subject
pairs, all. "Gap closed" is (hybrid − proxy) / (original − proxy) of the pooled AUC.
"""
from __future__ import annotations

import argparse
import itertools
import json
import os
import shutil
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "bench"))
#: FAUST registrations: same template, subjects 0 and 8 (tr_reg_(10 s + p): subject s, pose p).
DEFAULT_SHAPES = ("000", "001", "002", "080", "081", "082")
N_ORIGINAL = 6890
#: dep compute options of each setting on the subdivided meshes; "exact" (the dense path at
#: full resolution, every scale exact: ~4.2 GiB at 27.5K vertices, out of reach at 110K) is
#: the ceiling the hybrid is measured against, asked for with --modes.
MODES = {"hybrid": [], "proxy": ["--exact-up-to", "0"], "exact": ["--exact"]}
#: the memory budget of the "exact" setting (27,554 vertices need ~4.2 GiB)
EXACT_BUDGET = "8G"
DEFAULT_MODES = ("hybrid", "proxy")
EXACT_MAX_TIMES = 1
GAP_METRICS = (("auc", "AUC"), ("mean_error", "mean error"), ("frac_le_0.05", "share <= 0.05"),
               ("curve_area", "curve area"))


def subject(shape: str) -> int:
    return int(shape) // 10


def shape_pairs(shapes) -> list[tuple[str, str]]:
    """Every unordered pair of the shapes (intra- and inter-subject)."""
    return list(itertools.combinations(shapes, 2))


def mesh_file(data: Path, work: Path, shape: str, times: int) -> Path:
    """The registration (times 0) or its T-times subdivision, written once under ``work``."""
    src = data / "FAUST_orig_6890" / f"tr_reg_{shape}.off"
    if times == 0:
        return src
    out = work / "meshes" / f"tr_reg_{shape}_x{times}.ply"
    if not out.exists():
        from make_large import midpoint_subdivide, write_ply

        import dep_core

        m = dep_core.load_mesh(src)
        V, F = midpoint_subdivide(m.vertices, m.faces, times)
        assert np.array_equal(V[:N_ORIGINAL], m.vertices)  # vertex i < 6890 stays i
        out.parent.mkdir(parents=True, exist_ok=True)
        tmp = out.with_suffix(".tmp.ply")
        write_ply(tmp, V, F)
        tmp.replace(out)
    return out


def descriptor(data: Path, work: Path, shape: str, times: int, mode: str) -> tuple[np.ndarray,
                                                                                     dict]:
    """DEP16 values (N, 16) of one shape in one setting, computed once by ``dep compute``."""
    from large_hybrid import npz_values, run_compute

    import dep_core

    tag = "original" if times == 0 else f"x{times}.{mode}"
    out = work / "npz" / f"tr_reg_{shape}.{tag}.npz"
    info_path = out.with_suffix(".run.json")
    if not (out.exists() and info_path.exists()):
        out.parent.mkdir(parents=True, exist_ok=True)
        mesh = mesh_file(data, work, shape, times)
        # a cache folder of its own, so runs of other settings may go on at the same time
        cache = work / "cache" / out.stem
        info = run_compute(mesh, out, [] if times == 0 else MODES[mode], cache=cache,
                           budget=EXACT_BUDGET if mode == "exact" else None)
        shutil.rmtree(cache, ignore_errors=True)  # the NPZ is what is kept
        info.pop("stderr", None)
        info_path.write_text(json.dumps(info, default=str))
        print(f"  tr_reg_{shape} {tag}: path {info['path']}, δ* {info['delta_star']}, wall "
              f"{info['wall_s']:.1f} s, CPU {info['cpu_s']:.1f} s, peak "
              f"{info['peak_bytes'] / 2**30:.2f} GiB ({info['load_after']})", flush=True)
    info = json.loads(info_path.read_text())
    values = npz_values(out, [f"dep_{s:g}" for s in dep_core.PAPER_SCALES])
    return values, info


class Row:
    """Pooled AUC and geodesic errors of one (setting, group of pairs)."""

    def __init__(self):
        from dep_core.evaluation.metrics import Stats

        self.stats = Stats()

    def add(self, fa: np.ndarray, fb: np.ndarray, truth) -> float:
        """Add one pair; returns its own AUC."""
        from dep_core.core.matching import nearest_neighbours
        from dep_core.evaluation.metrics import auc_wins, sample_auc

        sources, negatives = sample_auc(np.arange(len(fa)), len(fb))
        wins2, d_pos, d_neg = auc_wins(fa, fb, sources, sources, negatives)
        self.stats.add_auc(wins2, d_pos, d_neg)
        self.stats.add_errors(truth.errors(nearest_neighbours(fa, fb)[0]))
        return float(wins2.sum() / (2.0 * wins2.size * negatives.shape[1]))

    def summary(self) -> dict:
        s = self.stats.summary()
        if "curve" in s:  # a group without pairs (e.g. no intra-subject pair) has none
            s["curve_area"] = float(np.mean(s.pop("curve")))  # area / 0.25 of the τ grid
        return s


def evaluate(data: Path, work: Path, shapes, times_list, modes=DEFAULT_MODES) -> dict:
    """Per setting and group: the pooled AUC and the geodesic errors on the original vertices."""
    import dep_core
    from dep_core.correspondence.ground_truth import TruthDistances
    from dep_core.evaluation.descriptor_eval import pair_features
    from dep_core.evaluation.protocol import MAIN_VARIANTS

    variant = MAIN_VARIANTS[0]  # DEP16, as `dep evaluate` normalises it
    settings = [("original", 0, "")] + [(f"x{t} {m}", t, m) for t in times_list for m in modes
                                        if m != "exact" or t <= EXACT_MAX_TIMES]
    desc = {}
    runs = {}
    for label, t, mode in settings:
        print(f"\n== {label}", flush=True)
        for s in shapes:
            v, info = descriptor(data, work, s, t, mode)
            desc[label, s] = v[:N_ORIGINAL]
            runs[f"{label} tr_reg_{s}"] = info
    truths = {}
    per_pair: dict = {}
    rows = {(label, g): Row() for label, *_ in settings for g in ("intra", "inter", "all")}
    for a, b in shape_pairs(shapes):
        if b not in truths:
            mesh_b = dep_core.load_mesh(mesh_file(data, work, b, 0))
            truths[b] = TruthDistances(mesh_b, np.arange(N_ORIGINAL))
        group = "intra" if subject(a) == subject(b) else "inter"
        for label, *_ in settings:
            fa, fb = pair_features(variant, {"dep16": desc[label, a]}, {"dep16": desc[label, b]})
            rows[label, group].add(fa, fb, truths[b])
            per_pair[f"{label} | tr_reg_{a} -> tr_reg_{b}"] = rows[label, "all"].add(
                fa, fb, truths[b])
    table = {f"{label} | {g}": r.summary() for (label, g), r in rows.items()}
    return {"table": table, "pairs": per_pair, "runs": runs,
            "settings": [s[0] for s in settings]}


def print_results(res: dict, shapes) -> None:
    pairs = shape_pairs(shapes)
    n_intra = sum(subject(a) == subject(b) for a, b in pairs)
    print(f"\nFAUST DEP16 matching on the {N_ORIGINAL} original vertices, shapes "
          f"{', '.join(shapes)}: {n_intra} intra-subject and {len(pairs) - n_intra} "
          "inter-subject pairs (docs/SPEC.md §8.5 AUC, §8.6 nearest-neighbour errors)")
    print(f"{'setting':<12} {'AUC intra':>9} {'AUC inter':>9} {'AUC all':>8} {'mean err':>8} "
          f"{'<=0.05':>7} {'<=0.10':>7} {'curve':>6}  mesh time (median wall, CPU)")
    runs = res["runs"]
    for label in res["settings"]:
        t = res["table"]
        w = [v for k, v in runs.items() if k.startswith(label + " ")]
        a = t[f"{label} | all"]
        print(f"{label:<12} {t[f'{label} | intra']['auc']:9.4f} "  # nan: no such pair
              f"{t[f'{label} | inter']['auc']:9.4f} {a['auc']:8.4f} {a['mean_error']:8.4f} "
              f"{a['frac_le_0.05']:7.3f} {a['frac_le_0.10']:7.3f} {a['curve_area']:6.3f}  "
              f"{np.median([x['wall_s'] for x in w]):.0f} s, "
              f"{np.median([x['cpu_s'] for x in w]):.0f} s")
    t = res["table"]
    for sub in sorted({lb.split()[0] for lb in res["settings"] if lb != "original"}):
        for ceiling in ("original", f"{sub} exact"):
            need = (f"{sub} hybrid", f"{sub} proxy", ceiling)
            if not all(f"{x} | all" in t for x in need):
                continue
            parts = []
            for key, name in GAP_METRICS:
                hy, px, top = (t[f"{x} | all"][key] for x in need)
                gap = (hy - px) / (top - px) if top != px else float("nan")
                parts.append(f"{name} {100 * gap:.0f} %")
            print(f"{sub}: share of the gap from the proxy to '{ceiling}' the hybrid closes "
                  f"(over 100 %: better than it): " + ", ".join(parts))
    print("per pair AUC: " + "; ".join(f"{k} {v:.4f}" for k, v in res["pairs"].items()))


def main(argv=None) -> int:
    from datadir import add_data_argument, data_dir

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    add_data_argument(ap)
    ap.add_argument("--times", default="1", help="subdivisions, comma-separated (1: 27,554 "
                    "vertices, 2: 110,210)")
    ap.add_argument("--shapes", default=",".join(DEFAULT_SHAPES),
                    help="FAUST registration numbers (tr_reg_XXX), comma-separated")
    ap.add_argument("--work", type=Path, default=Path("/tmp/large-auc"),
                    help="meshes and dep compute outputs, reused when present")
    ap.add_argument("--modes", default=",".join(DEFAULT_MODES),
                    help=f"settings on the subdivided meshes, of {', '.join(MODES)} "
                    f"(exact: the dense path, only up to --times {EXACT_MAX_TIMES})")
    ap.add_argument("--json", default=None)
    args = ap.parse_args(argv)
    modes = [m for m in args.modes.split(",") if m]
    if set(modes) - set(MODES):
        ap.error(f"--modes: unknown {sorted(set(modes) - set(MODES))}")
    shapes = [s.strip().zfill(3) for s in args.shapes.split(",") if s.strip()]
    times = [int(t) for t in args.times.split(",") if t.strip()]
    print(f"load average {', '.join(f'{x:.2f}' for x in os.getloadavg())}", flush=True)
    res = evaluate(data_dir(args.data), args.work, shapes, times, modes)
    print_results(res, shapes)
    if args.json:
        Path(args.json).write_text(json.dumps(res, indent=2, default=str))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

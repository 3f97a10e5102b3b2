"""How far proxy DEP is from exact DEP, and what it does to matching (issue 6).

    python bench/proxy_accuracy.py [--data DIR] [--json OUT.json]

The data folder: ``--data DIR``, else ``$DEP_DATA_DIR``, else ../shared/data beside the
repository (bench/datadir.py).

1. *Error where exact still fits*: FAUST ``tr_reg_000`` subdivided once (midpoint, libigl
   ``upsample``: 27,554 vertices; exact needs 4.2 GiB, run with an 8 GiB budget) and the
   163,842-vertex benchmark sphere's level-6 sibling is out of reach, so also the bumpy
   icosphere of level 5 (10,242 vertices). DEP16 exact vs on proxies of 2000, 4000 and 8000
   vertices: per scale, the relative error |p - e| / e (median, 90th, 99th percentile, max),
   the error relative to the column's spread over the surface (median |p - e| / std(e)) and the
   correlation of p with e.
2. *Matching*: AUC (docs/SPEC.md §8, ``dep_core.evaluation.metrics.sample_auc`` / ``auc_wins``: 1000
   sources, 200 negatives, ties 1/2) on FAUST_orig_6890 pairs (000 -> 001 same subject, 000 -> 080 another
   subject; identity ground truth), raw DEP16, exact vs both shapes on 2000-vertex proxies.

The research data is read, never copied. Prints tables; ``--json`` keeps the numbers.
"""
from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "bench"))

from datadir import add_data_argument, data_dir


def error_table(exact: np.ndarray, prox: np.ndarray, scales) -> list[dict]:
    rows = []
    for q, s in enumerate(scales):
        e, p = exact[:, q], prox[:, q]
        rel = np.abs(p - e) / np.abs(e)
        sd = float(e.std()) or 1.0
        rows.append({"scale": s, "median": float(np.median(rel)),
                     "p90": float(np.percentile(rel, 90)), "p99": float(np.percentile(rel, 99)),
                     "max": float(rel.max()), "median_over_std": float(np.median(np.abs(p - e))
                                                                      / sd),
                     "corr": float(np.corrcoef(p, e)[0, 1])})
    return rows


def print_table(title: str, rows: list[dict]) -> None:
    print(f"\n{title}")
    print(f"{'scale':>6} {'median':>8} {'p90':>8} {'p99':>8} {'max':>8} {'med/std':>8} "
          f"{'corr':>6}")
    for r in rows:
        print(f"{r['scale']:>6g} {r['median']:>8.2%} {r['p90']:>8.2%} {r['p99']:>8.2%} "
              f"{r['max']:>8.2%} {r['median_over_std']:>8.2f} {r['corr']:>6.3f}")


def study_errors(mesh, ks, label: str) -> dict:
    import dep_core

    t0 = time.perf_counter()
    exact = dep_core.compute_descriptor(mesh)
    te = time.perf_counter() - t0
    out = {"mesh": label, "vertices": mesh.n_vertices, "exact_s": te, "proxies": {}}
    print(f"\n{label}: {mesh.n_vertices} vertices, exact DEP16 in {te:.1f} s")
    for k in ks:
        t0 = time.perf_counter()
        res = dep_core.compute_descriptor(mesh, proxy=k)
        tp = time.perf_counter() - t0
        rows = error_table(exact.values, res.values, exact.spec.scales)
        print_table(f"{label}, proxy of {res.proxy_size} vertices ({tp:.1f} s)", rows)
        out["proxies"][k] = {"size": res.proxy_size, "seconds": tp, "rows": rows}
    return out


def auc(fa: np.ndarray, fb: np.ndarray) -> float:
    from dep_core.evaluation.metrics import auc_wins, sample_auc

    n = len(fa)
    sources, negatives = sample_auc(np.arange(n), len(fb))
    wins2, _dp, _dn = auc_wins(fa, fb, sources, sources, negatives)
    return float(wins2.sum() / (2.0 * wins2.size * negatives.shape[1]))


def study_auc(data: Path, pairs, k: int) -> list[dict]:
    import dep_core

    rows = []
    cache: dict = {}

    def desc(name, proxy):
        if (name, proxy) not in cache:
            m = dep_core.load_mesh(data / "FAUST_orig_6890" / f"{name}.off")
            cache[(name, proxy)] = dep_core.compute_descriptor(m, proxy=proxy)
        return cache[(name, proxy)]

    print(f"\nFAUST_orig_6890 AUC (docs/SPEC.md §8), raw DEP16: exact vs proxy of {k}")
    for a, b in pairs:
        ea, eb = desc(a, None), desc(b, None)
        pa, pb = desc(a, k), desc(b, k)
        r = {"pair": f"{a}->{b}", "exact": auc(ea.values, eb.values),
             "proxy": auc(pa.values, pb.values), "proxy_sizes": [pa.proxy_size, pb.proxy_size]}
        rows.append(r)
        print(f"  {r['pair']}: exact {r['exact']:.4f}, proxy {r['proxy']:.4f} "
              f"(proxies {pa.proxy_size}, {pb.proxy_size})")
    return rows


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    add_data_argument(ap)
    ap.add_argument("--json", default=None)
    ap.add_argument("--skip-faust-fine", action="store_true")
    ap.add_argument("--skip-sphere", action="store_true")
    args = ap.parse_args(argv)
    args.data = data_dir(args.data)
    import os

    os.environ.setdefault("DEP_MEMORY_BUDGET", "8G")
    import igl
    from make_large import bumpy_icosphere

    import dep_core

    result: dict = {}
    if not args.skip_sphere:
        V, F = bumpy_icosphere(5)
        result["sphere"] = study_errors(dep_core.mesh_from_arrays(V, F, name="bumpy5"),
                                        (2000, 4000, 8000), "bumpy icosphere level 5")
    result["auc"] = study_auc(args.data, [("tr_reg_000", "tr_reg_001"),
                                          ("tr_reg_000", "tr_reg_080")], 2000)
    if not args.skip_faust_fine:
        m = dep_core.load_mesh(args.data / "FAUST_orig_6890" / "tr_reg_000.off")
        U, G = igl.upsample(m.vertices, m.faces)
        fine = dep_core.mesh_from_arrays(np.asarray(U), np.asarray(G, np.int64),
                                         name="tr_reg_000 x4")
        result["faust_fine"] = study_errors(fine, (2000, 8000), "FAUST tr_reg_000 subdivided")
    if args.json:
        Path(args.json).write_text(json.dumps(result, indent=2))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

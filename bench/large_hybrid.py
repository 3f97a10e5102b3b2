"""The hybrid path's targets (issue 18), run by ``bench/bench_large.py --hybrid``.

    python bench/bench_large.py --hybrid [--data DIR] [--scan igea.ply] [--runs 1] [--json OUT]
    python bench/large_hybrid.py --only scan --scan igea.ply --scan-exact-up-to 0.02 \
        --reference-up-to 0.02
    python bench/large_hybrid.py --sparse-vs-dense [--data DIR]

* FAUST ``tr_reg_000`` midpoint-subdivided once (27,554 vertices) and twice (110,210; vertex
  i < 6890 stays i), and optionally a real scan (``--scan``, e.g. the 134,345-vertex igea bust
  of a public test-model collection; never committed): ``dep compute`` DEP16 with the default
  path (the hybrid) in a fresh process under GNU time (wall, peak resident memory, user + system
  CPU) with the load average before and after; goals: every δ <= 0.05 (27.5K), 0.03 (110K),
  0.02 (scan) exact, <= 30 / 90 / 90 s, <= 4 GiB;
* accuracy of the exact columns against a float64 sparse reference (balls with float64
  weights, products and Lanczos in float64): the share of entries within 1e-6 relative;
* the issue's table: per δ, correlation and median error / value range against that
  reference, for the new default and for the proxy path of before (``--exact-up-to 0``);
* ``--sparse-vs-dense``: meshes of 5-20K vertices forced through the sparse path against the
  dense path (DEP at δ <= 0.1): the share of entries within 1e-6 relative.
"""
from __future__ import annotations

import argparse
import json
import os
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "bench"))
TABLE_SCALES = (0.01, 0.02, 0.025, 0.03, 0.04, 0.05)
GIB = 1024**3


def load() -> str:
    return "load average " + ", ".join(f"{x:.2f}" for x in os.getloadavg())


def run_compute(mesh: Path, out: Path, extra: list[str], cache: Path | None = None,
                budget: str | None = None) -> dict:
    """One cold-cache ``dep compute`` under GNU time: wall, peak, CPU, the JSON, load.

    ``cache``: its descriptor cache folder, emptied first (default ``out.parent / "cache"``;
    runs at the same time need their own). ``budget``: a ``DEP_MEMORY_BUDGET`` (default:
    none, the 4 GiB a user has)."""
    cache = cache if cache is not None else out.parent / "cache"
    shutil.rmtree(cache, ignore_errors=True)
    env = dict(os.environ, DEP_CACHE_DIR=str(cache))
    env.pop("DEP_MEMORY_BUDGET", None)
    if budget is not None:
        env["DEP_MEMORY_BUDGET"] = budget
    tfile = out.with_suffix(".time")
    cmd = ["/usr/bin/time", "-f", "%M %U %S", "-o", str(tfile), sys.executable, "-m",
           "dep_core", "compute", str(mesh), "-o", str(out)] + extra
    before = load()
    t0 = time.perf_counter()
    r = subprocess.run(cmd, env=env, capture_output=True, text=True, cwd=ROOT)
    wall = time.perf_counter() - t0
    if r.returncode != 0:
        raise SystemExit(f"dep compute failed ({r.returncode}):\n{r.stderr}")
    peak, user, system = tfile.read_text().split()[-3:]
    meta = json.loads(out.with_suffix(".json").read_text())
    return {"wall_s": wall, "peak_bytes": int(peak) * 1024, "cpu_s": float(user) + float(system),
            "load_before": before, "load_after": load(), "stderr": r.stderr.strip(),
            "path": meta.get("path"), "delta_star": meta.get("delta_star"),
            "exact_columns": meta.get("exact_columns"), "proxy_size": meta.get("proxy_size"),
            "timings": meta.get("timings")}


def float64_reference(mesh, scales) -> np.ndarray:
    """DEP at ``scales`` from float64 balls, products and Lanczos (the sparse reference)."""
    from dep_core.core.diameter import exact_diameter
    from dep_core.core.sparse import build_balls, dep_sparse

    diam = exact_diameter(mesh.edge_graph)
    balls = build_balls(mesh.edge_graph, scales, diam, float64=True)
    return dep_sparse(balls, mesh.areas, scales, float64=True)


def agreement(values: np.ndarray, ref: np.ndarray) -> dict:
    rel = np.abs(values / ref - 1.0)
    return {"within_1e-6": float((rel <= 1e-6).mean()), "max_rel": float(rel.max())}


def error_table(values: np.ndarray, ref: np.ndarray, scales) -> list[dict]:
    """Per scale: correlation and median |error| / the column's value range."""
    rows = []
    for q, s in enumerate(scales):
        a, b = values[:, q], ref[:, q]
        span = float(b.max() - b.min()) or 1.0
        rows.append({"delta": s, "corr": float(np.corrcoef(a, b)[0, 1]),
                     "median_err_of_range": float(np.median(np.abs(a - b)) / span)})
    return rows


def print_table(title: str, rows: list[dict]) -> None:
    print(f"  {title}")
    print("    δ      " + " ".join(f"{r['delta']:>7g}" for r in rows))
    print("    corr   " + " ".join(f"{r['corr']:7.3f}" for r in rows))
    print("    med/rng" + " ".join(f"{100 * r['median_err_of_range']:6.2f}%" for r in rows))


def npz_values(path: Path, columns: list[str]) -> np.ndarray:
    with np.load(path, allow_pickle=False) as z:
        names = [str(c) for c in z["columns"]]
        return z["values"][:, [names.index(c) for c in columns]]


def one_target(name: str, mesh_path: Path, goal_delta: float, goal_s: float, tmp: Path,
               runs: int, reference: bool = True, extra: list[str] | None = None,
               reference_up_to: float | None = None) -> dict:
    """One mesh's targets; ``extra``: more ``dep compute`` options (e.g. ``--exact-up-to``),
    ``reference_up_to``: the float64 reference (and the table) only on the exact scales up to
    it (the reference's balls grow with δ: a large δ* makes it slow and big)."""
    import dep_core

    print(f"\n== {name}: {mesh_path.name} {' '.join(extra or [])}", flush=True)
    out = tmp / f"{name}.npz"
    results = [run_compute(mesh_path, out, list(extra or [])) for _ in range(runs)]
    r = results[0]
    wall = float(np.median([x["wall_s"] for x in results]))
    cpu = float(np.median([x["cpu_s"] for x in results]))
    peak = max(x["peak_bytes"] for x in results)
    goal_cols = [f"dep_{s:g}" for s in dep_core.PAPER_SCALES if s <= goal_delta]
    ok_cols = set(goal_cols) <= set(r["exact_columns"] or [])
    print(f"  path {r['path']}, δ* = {r['delta_star']}, proxy {r['proxy_size']}; "
          f"wall {wall:.1f} s (goal <= {goal_s:.0f}: {'ok' if wall <= goal_s else 'MISSED'}), "
          f"CPU {cpu:.1f} s (both cores; /2 = {cpu / 2:.1f} s), peak {peak / GIB:.2f} GiB "
          f"(goal <= 4: {'ok' if peak <= 4 * GIB else 'MISSED'}); every δ <= {goal_delta:g} "
          f"exact: {'ok' if ok_cols else 'MISSED'}; {r['load_before']} -> {r['load_after']}")
    print("  stages: " + ", ".join(f"{k} {v:.1f}" for k, v in (r["timings"] or {}).items()
                                   if isinstance(v, float) and not k.endswith("bytes")),
          flush=True)
    mesh = dep_core.load_mesh(mesh_path)
    exact_scales = [s for s in dep_core.PAPER_SCALES if f"dep_{s:g}" in r["exact_columns"]
                    and (reference_up_to is None or s <= reference_up_to)]
    table = [s for s in TABLE_SCALES if s in exact_scales]
    got = npz_values(out, [f"dep_{s:g}" for s in exact_scales])
    acc = None
    if reference:
        t0 = time.perf_counter()
        ref = float64_reference(mesh, exact_scales)
        print(f"  float64 sparse reference: {time.perf_counter() - t0:.1f} s ({load()})",
              flush=True)
        acc = agreement(got, ref)
        print(f"  exact columns vs float64 reference: {100 * acc['within_1e-6']:.3f} % within "
              f"1e-6 relative (goal 99.9 %), max {acc['max_rel']:.2e}")
    else:  # the exact columns themselves stand for the reference in the table
        ref = got
        print("  (no float64 reference: the table compares with the exact columns)")
    cols = [f"dep_{s:g}" for s in table]
    proxy_out = tmp / f"{name}.proxy.npz"
    p = run_compute(mesh_path, proxy_out, ["--exact-up-to", "0"])
    qi = [exact_scales.index(s) for s in table]
    new_rows = error_table(npz_values(out, cols), ref[:, qi], table)
    old_rows = error_table(npz_values(proxy_out, cols), ref[:, qi], table)
    print_table("new default (hybrid) vs float64 reference", new_rows)
    print_table(f"proxy of before ({p['proxy_size']} vertices) vs float64 reference", old_rows)
    return {"name": name, "vertices": mesh.n_vertices, "runs": results, "wall_s": wall,
            "cpu_s": cpu, "peak_bytes": peak, "goal_columns_exact": ok_cols,
            "accuracy": acc, "table_new": new_rows, "table_proxy": old_rows,
            "proxy_run": p}


def hybrid_targets(data: Path, scan: Path | None, runs: int, only=None,
                   reference: bool = True, scan_extra: list[str] | None = None,
                   reference_up_to: float | None = None) -> list[dict]:
    from make_large import midpoint_subdivide, write_ply

    import dep_core

    src = dep_core.load_mesh(data / "FAUST_orig_6890" / "tr_reg_000.off")
    out = []
    with tempfile.TemporaryDirectory(prefix="bench_hybrid_") as tmp:
        tmp = Path(tmp)
        targets = []
        for times, goal_delta, goal_s in ((1, 0.05, 30.0), (2, 0.03, 90.0)):
            name = f"faust_{(27554, 110210)[times - 1]}"
            if only and name not in only:
                continue
            V, F = midpoint_subdivide(src.vertices, src.faces, times)
            path = tmp / f"faust_x{times}.ply"
            write_ply(path, V, F)
            targets.append((name, path, goal_delta, goal_s, []))
        if scan is not None and not (only and "scan" not in only):
            targets.append(("scan", scan, 0.02, 90.0, list(scan_extra or [])))
        for name, path, goal_delta, goal_s, extra in targets:
            out.append(one_target(name, path, goal_delta, goal_s, tmp, runs, reference, extra,
                                  reference_up_to))
    return out


def sparse_vs_dense(data: Path) -> list[dict]:
    """Meshes of 5-20K vertices through the sparse path against the dense path."""
    import dep_core

    scales = tuple(s for s in dep_core.PAPER_SCALES if s <= 0.1)
    spec = dep_core.DescriptorSpec(scales=scales)
    files = [data / "FAUST_orig_6890" / "tr_reg_000.off",
             data / "TOSCA_simplified_10k_AdjointFmaps"]
    meshes = [dep_core.load_mesh(files[0])]
    tosca = sorted(files[1].glob("*.off")) if files[1].is_dir() else []
    big = [p for p in tosca if dep_core.load_mesh(p).n_vertices >= 9000][:1]
    meshes += [dep_core.load_mesh(p) for p in big]
    rows = []
    for m in meshes:
        t0 = time.perf_counter()
        dense = dep_core.compute_descriptor(m, spec).values
        t1 = time.perf_counter()
        sparse = dep_core.compute_descriptor(m, spec, exact_up_to=0.1)
        t2 = time.perf_counter()
        acc = agreement(sparse.values, dense)
        print(f"{m.name}: {m.n_vertices} vertices, path {sparse.path}: "
              f"{100 * acc['within_1e-6']:.3f} % within 1e-6 of the dense path, max "
              f"{acc['max_rel']:.2e}; dense {t1 - t0:.1f} s, sparse {t2 - t1:.1f} s ({load()})",
              flush=True)
        rows.append({"mesh": m.name, "vertices": m.n_vertices, **acc,
                     "dense_s": t1 - t0, "sparse_s": t2 - t1})
    return rows


def main(argv=None) -> int:
    from datadir import add_data_argument, data_dir

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    add_data_argument(ap)
    ap.add_argument("--scan", type=Path, default=None, help="a real scan to add (not committed)")
    ap.add_argument("--runs", type=int, default=1)
    ap.add_argument("--sparse-vs-dense", action="store_true")
    ap.add_argument("--only", default=None, help="comma-separated target names "
                    "(faust_27554, faust_110210, scan)")
    ap.add_argument("--no-reference", action="store_true",
                    help="skip the float64 sparse reference (slow on 100K+ vertices)")
    ap.add_argument("--reference-up-to", type=float, default=None, metavar="DELTA",
                    help="the float64 reference only on the exact scales <= DELTA")
    ap.add_argument("--scan-exact-up-to", type=float, default=None, metavar="DELTA",
                    help="run the scan's dep compute with --exact-up-to DELTA")
    ap.add_argument("--json", default=None)
    args = ap.parse_args(argv)
    scan_extra = ([] if args.scan_exact_up_to is None
                  else ["--exact-up-to", f"{args.scan_exact_up_to:g}"])
    data = data_dir(args.data)
    summary = ({"sparse_vs_dense": sparse_vs_dense(data)} if args.sparse_vs_dense else
               {"targets": hybrid_targets(data, args.scan, args.runs,
                                          args.only.split(",") if args.only else None,
                                          not args.no_reference, scan_extra,
                                          args.reference_up_to)})
    if args.json:
        Path(args.json).write_text(json.dumps(summary, indent=2, default=str))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

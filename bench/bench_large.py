"""Benchmark of the large-mesh paths: `dep compute` DEP16 on 163,842 vertices (issue 6) and
the hybrid's targets on subdivided FAUST meshes and a real scan (issue 18, ``--hybrid``).

    python bench/bench_large.py [--level 7] [--runs 3] [--out csv|npz] [--viewer] [--json OUT]
    python bench/bench_large.py --hybrid [--data DIR] [--scan SCAN.ply] [--runs 1] [--json OUT]

``--hybrid`` runs ``bench/large_hybrid.py`` (see there: times, peak memory, accuracy against a
float64 sparse reference, the correlation / median-error table against the proxy of before).

The mesh is generated (``bench/make_large.py``: a bumpy icosphere of subdivision level 7, a
stand-in for a scan) into a temporary folder, never committed. Its exact path needs about
150 GiB, far over the 4 GiB default budget, so ``dep compute`` takes the proxy path by itself
(one warning line, ``proxy_size`` in the JSON). Measured, in one run on the same machine:

  * ``dep compute large.ply -o out.csv`` end to end in a fresh process (start-up, imports, load,
    proxy, geodesics and DEP16 on the proxy, interpolation, CSV) with a cold descriptor cache,
    under GNU ``time -f %M`` (peak resident memory; the work runs in threads of one process);
    targets: <= 90 s and <= 4 GB;
  * baseline (docs/SPEC.md §9): one ``scipy.sparse.csgraph.dijkstra`` call over all sources of the
    proxy's edge graph (the floor of any exact method on the proxy, one core), in-process;
  * with ``--viewer``: ``bench/bench_viewer.py --mesh large.ply --no-gaps`` under ``xvfb-run``
    (load + first render, median click latency; targets 10 s and 100 ms).

Prints medians of ``--runs`` runs. A warm-up run on a small mesh compiles the numba kernels first
(cached on disk, paid once per install).
"""
from __future__ import annotations

import argparse
import json
import os
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "bench"))
TIME_GOAL, MEMORY_GOAL = 90.0, 4.0e9


def dep_command() -> list[str]:
    return [sys.executable, "-m", "dep_core"]


def run_compute(mesh: Path, out: Path, cache: Path, extra: list[str]) -> dict:
    """One cold-cache `dep compute` under GNU time: wall s, peak bytes, stderr, JSON."""
    env = dict(os.environ, DEP_CACHE_DIR=str(cache))
    env.pop("DEP_MEMORY_BUDGET", None)  # the default 4 GiB budget, as a user has it
    shutil.rmtree(cache, ignore_errors=True)
    tfile = out.with_suffix(".time")
    cmd = ["/usr/bin/time", "-f", "%M %U %S", "-o", str(tfile)] + dep_command() + \
        ["compute", str(mesh), "-o", str(out)] + extra
    t0 = time.perf_counter()
    r = subprocess.run(cmd, env=env, capture_output=True, text=True, cwd=ROOT)
    wall = time.perf_counter() - t0
    if r.returncode != 0:
        raise SystemExit(f"dep compute failed ({r.returncode}):\n{r.stderr}")
    peak, user, system = tfile.read_text().split()[-3:]
    meta = json.loads(out.with_suffix(".json").read_text())
    return {"wall_s": wall, "peak_bytes": int(peak) * 1024, "stderr": r.stderr.strip(),
            "cpu_s": float(user) + float(system), "load": os.getloadavg(),
            "path": meta.get("path"),
            "proxy_size": meta.get("proxy_size"), "timings": meta.get("timings")}


def dijkstra_baseline(mesh_path: Path, k: int) -> tuple[float, int]:
    """Seconds of one all-sources scipy Dijkstra on the edge graph of the k-vertex proxy."""
    import numpy as np
    from scipy.sparse.csgraph import dijkstra

    from dep_core import load_mesh
    from dep_core.core.proxy import build_proxy

    px = build_proxy(load_mesh(mesh_path), k)
    g = px.mesh.edge_graph
    t0 = time.perf_counter()
    d = dijkstra(g, directed=False)
    dt = time.perf_counter() - t0
    assert np.isfinite(d).all()
    return dt, px.size


def run_viewer(mesh: Path, clicks: int) -> dict | None:
    xvfb = shutil.which("xvfb-run")
    if xvfb is None:
        print("viewer: xvfb-run not found, skipped")
        return None
    with tempfile.TemporaryDirectory() as tmp:
        js = Path(tmp) / "viewer.json"
        cmd = [xvfb, "-a", "-s", "-screen 0 1600x900x24", sys.executable,
               str(ROOT / "bench" / "bench_viewer.py"), "--mesh", str(mesh), "--runs", "1",
               "--clicks", str(clicks), "--no-gaps", "--json", str(js)]
        r = subprocess.run(cmd, capture_output=True, text=True, cwd=ROOT)
        print(r.stdout)
        if r.returncode != 0 or not js.exists():
            print(f"viewer benchmark failed ({r.returncode}):\n{r.stderr[-3000:]}")
            return None
        return json.loads(js.read_text())


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--level", type=int, default=7, help="icosphere subdivisions (7: 163,842)")
    ap.add_argument("--runs", type=int, default=3)
    ap.add_argument("--out", choices=("csv", "npz"), default="csv")
    ap.add_argument("--viewer", action="store_true", help="also run bench_viewer.py on it")
    ap.add_argument("--clicks", type=int, default=20)
    ap.add_argument("--json", default=None, help="write the summary here")
    ap.add_argument("--hybrid", action="store_true",
                    help="the hybrid path's targets instead (bench/large_hybrid.py)")
    ap.add_argument("--scan", default=None, help="with --hybrid: a real scan to add")
    ap.add_argument("--data", default=None, metavar="DIR",
                    help="with --hybrid: the research data folder (docs/DATASETS.md)")
    args = ap.parse_args(argv)
    if args.hybrid:
        import large_hybrid

        return large_hybrid.main((["--data", args.data] if args.data else [])
                                 + (["--scan", args.scan] if args.scan else [])
                                 + ["--runs", str(args.runs)]
                                 + (["--json", args.json] if args.json else []))

    from make_large import bumpy_icosphere, write_ply

    summary: dict = {}
    with tempfile.TemporaryDirectory(prefix="bench_large_") as tmp:
        tmp = Path(tmp)
        mesh = tmp / "large.ply"
        V, F = bumpy_icosphere(args.level)
        write_ply(mesh, V, F)
        print(f"mesh: bumpy icosphere level {args.level}: {len(V)} vertices, {len(F)} triangles")
        small = tmp / "small.ply"
        write_ply(small, *bumpy_icosphere(3))
        run_compute(small, tmp / "warm.npz", tmp / "cache", [])  # numba compile, paid once

        runs = []
        for i in range(args.runs):
            r = run_compute(mesh, tmp / f"out.{args.out}", tmp / "cache", [])
            runs.append(r)
            print(f"run {i + 1}: {r['wall_s']:.1f} s (CPU {r['cpu_s']:.1f} s, load average "
                  f"{r['load'][0]:.1f}), peak {r['peak_bytes'] / 1e9:.2f} GB, path {r['path']}, "
                  f"proxy {r['proxy_size']} vertices; stages "
                  + ", ".join(f"{k} {v:.1f} s" for k, v in (r["timings"] or {}).items()
                              if isinstance(v, (int, float))))
        warn = [ln for ln in runs[0]["stderr"].splitlines() if "warning" in ln]
        print(f"stderr warning lines: {len(warn)}: {warn[0] if warn else ''}")
        wall = statistics.median(r["wall_s"] for r in runs)
        peak = statistics.median(r["peak_bytes"] for r in runs)
        base, k = dijkstra_baseline(mesh, runs[0]["proxy_size"] or 8000)
        print(f"\ndep compute DEP16, {len(V)} vertices (median of {len(runs)}): {wall:.1f} s "
              f"(goal <= {TIME_GOAL:.0f} s: {'ok' if wall <= TIME_GOAL else 'MISSED'}), "
              f"peak {peak / 1e9:.2f} GB (goal <= 4 GB: "
              f"{'ok' if peak <= MEMORY_GOAL else 'MISSED'})")
        print(f"baseline: one scipy dijkstra over all {k} sources of the proxy: {base:.2f} s; "
              f"ratio dep compute / baseline = {wall / base:.1f}")
        summary = {"vertices": len(V), "runs": runs, "wall_s_median": wall,
                   "peak_bytes_median": peak, "baseline_dijkstra_proxy_s": base,
                   "proxy_size": k, "warning_lines": len(warn)}
        if args.viewer:
            summary["viewer"] = run_viewer(mesh, args.clicks)
    if args.json:
        Path(args.json).write_text(json.dumps(summary, indent=2, default=str))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

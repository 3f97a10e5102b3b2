"""Benchmark of `dep compute` against one plain scipy Dijkstra call (docs/SPEC.md §9, issue 2).

    python bench/bench_compute.py [MESH] [--data DIR] [--runs 3] [--other TREE]

MESH defaults to FAUST_orig_6890/tr_reg_000.off in the data folder (``--data DIR``, else
``$DEP_DATA_DIR``, else ../shared/data beside the repository: bench/datadir.py).

Measures, in one run on the same machine:
  * baseline: one ``scipy.sparse.csgraph.dijkstra`` call over all sources of the mesh's edge
    graph (in-process, import and graph building excluded: the floor of an exact all-pairs
    method on one core);
  * ``dep compute MESH -o out.csv`` end to end (a fresh process: start-up, imports, load,
    geodesics, DEP16, CSV), with a cold descriptor cache (a new empty DEP_CACHE_DIR each run);
  * the same with ``--num-scales 100`` (DEP100);
  * peak memory of each command with GNU time (``%M``; the work runs in threads of one process,
    so that is the whole footprint), against one N x N float32 matrix.
Prints medians of ``--runs`` runs and the ratios, and the CPU time (user + sys) of each command
beside its wall time. A warm-up run compiles the numba kernels once (their compile is cached on
disk and paid once per install).

``--other TREE`` also runs both commands from another checkout (``PYTHONPATH=TREE``, e.g. the old
code: ``git worktree add /tmp/old main``), interleaved run by run with this tree's, and prints
its medians and the new/old ratios: on a shared machine load changes then hit both alike.
"""
from __future__ import annotations

import argparse
import os
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from datadir import FAUST_MESH, add_data_argument, data_dir


def dijkstra_baseline(mesh_path: Path) -> tuple[float, int]:
    import numpy as np
    from scipy.sparse.csgraph import dijkstra

    from dep_core import load_mesh

    mesh = load_mesh(mesh_path)
    graph = mesh.edge_graph
    t0 = time.perf_counter()
    dijkstra(graph, directed=False, indices=np.arange(mesh.n_vertices))
    return time.perf_counter() - t0, mesh.n_vertices


def timed_command(args: list[str], env: dict, cwd: Path) -> tuple[float, int, float]:
    """Wall seconds, peak RSS (KiB) and CPU seconds (user + sys) of a command, via GNU time.
    ``cwd``: a folder without the package (``python -m`` looks there before PYTHONPATH)."""
    gnu_time = shutil.which("time") or "/usr/bin/time"
    with tempfile.NamedTemporaryFile("r", suffix=".time") as tf:
        t0 = time.perf_counter()
        proc = subprocess.run([gnu_time, "-f", "%M %U %S", "-o", tf.name, *args], env=env,
                              cwd=cwd, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE,
                              text=True)
        wall = time.perf_counter() - t0
        if proc.returncode != 0:
            sys.exit(f"command failed ({proc.returncode}): {' '.join(args)}\n{proc.stderr}")
        peak, user, system = tf.read().strip().splitlines()[-1].split()
    return wall, int(peak), float(user) + float(system)


def dep_command(mesh: Path, out: Path, extra: list[str]) -> list[str]:
    return [sys.executable, "-m", "dep_core", "compute", str(mesh), "-o", str(out), *extra]


def tree_env(env: dict, tree: Path | None) -> dict:
    """``env`` with the code of ``tree`` first on the path (None: this checkout)."""
    out = dict(env)
    root = tree or Path(__file__).resolve().parents[1]
    out["PYTHONPATH"] = os.pathsep.join([str(root)] + ([env["PYTHONPATH"]]
                                                      if env.get("PYTHONPATH") else []))
    return out


def check_tree(env: dict, cwd: Path, tree: Path | None) -> None:
    """Exit unless ``python -m dep_core`` under ``env`` runs the code of ``tree``."""
    root = (tree or Path(__file__).resolve().parents[1]).resolve()
    got = subprocess.run([sys.executable, "-c", "import dep_core; print(dep_core.__file__)"],
                         env=env, cwd=cwd, capture_output=True, text=True).stdout.strip()
    if not got or Path(got).resolve().parent.parent != root:
        sys.exit(f"dep_core comes from {got or 'nowhere'}, not from {root}")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("mesh", nargs="?", default=None,
                    help="the mesh (default: FAUST_orig_6890/tr_reg_000.off in the data folder)")
    add_data_argument(ap)
    ap.add_argument("--runs", type=int, default=3)
    ap.add_argument("--other", type=Path, default=None, metavar="TREE",
                    help="also time the checkout TREE (e.g. the old code), interleaved")
    args = ap.parse_args()
    mesh = Path(args.mesh or data_dir(args.data) / FAUST_MESH).resolve()
    if not mesh.exists():
        sys.exit(f"{mesh}: not found (give MESH, or the data folder with --data or "
                 "DEP_DATA_DIR: docs/DATASETS.md)")
    if args.other is not None and not (args.other / "dep_core").is_dir():
        sys.exit(f"{args.other}: not a checkout (no dep_core folder)")
    trees = {"": None} if args.other is None else {"": None, "other ": args.other.resolve()}
    work = Path(tempfile.mkdtemp(prefix="dep-bench-"))
    try:
        rows: dict[str, list[tuple[float, int, float]]] = {"baseline": []}
        for tag, tree in trees.items():
            env = tree_env(os.environ, tree)
            check_tree(env, work, tree)
            env["DEP_CACHE_DIR"] = str(work / f"warm{len(tag)}")
            timed_command(dep_command(mesh, work / "warm.csv", []), env, work)  # JIT warm-up
            rows.update({f"{tag}dep16": [], f"{tag}dep100": []})
        n = 0
        for r in range(args.runs):  # interleave, so load changes hit all alike
            base, n = dijkstra_baseline(mesh)
            rows["baseline"].append((base, 0, base))
            for tag, tree in trees.items():
                env = tree_env(os.environ, tree)
                for name, extra in (("dep16", []), ("dep100", ["--num-scales", "100"])):
                    env["DEP_CACHE_DIR"] = str(work / f"cache-{tag}{name}-{r}")  # cold cache
                    rows[tag + name].append(timed_command(
                        dep_command(mesh, work / f"{name}.csv", extra), env, work))
        report(rows, trees, mesh, n, args.runs)
    finally:
        shutil.rmtree(work, ignore_errors=True)


def report(rows, trees, mesh: Path, n: int, runs: int) -> None:
    nn_f32 = n * n * 4
    base = statistics.median(t for t, _, _ in rows["baseline"])
    print(f"mesh: {mesh.name} ({n} vertices); {runs} runs; medians"
          f"; load average at the end {os.getloadavg()[0]:.2f}")
    print(f"  scipy dijkstra, all sources (baseline): {base:7.2f} s")
    for tag, tree in trees.items():
        if tree is not None:
            print(f"  other tree: {tree}")
        for name, limit_t in (("dep16", 1.0), ("dep100", 1.5)):
            got = rows[tag + name]
            t = statistics.median(x for x, _, _ in got)
            cpu = statistics.median(c for _, _, c in got)
            m = statistics.median(p for _, p, _ in got) * 1024
            print(f"  {tag}dep compute {name:<6}: {t:7.2f} s = {t / base:4.2f} x baseline "
                  f"(target <= {limit_t}); CPU {cpu:6.2f} s; peak {m / 2**20:6.0f} MiB = "
                  f"{m / nn_f32:4.2f} x N^2 float32 (target <= 3)")
    if len(trees) > 1:
        for name in ("dep16", "dep100"):
            ratios = [a[0] / b[0] for a, b in zip(rows[name], rows["other " + name])]
            cpu = [a[2] / b[2] for a, b in zip(rows[name], rows["other " + name])]
            print(f"  this / other, {name}: wall {statistics.median(ratios):.3f}, "
                  f"CPU {statistics.median(cpu):.3f} (medians of the run-by-run ratios)")
    print("  all runs (s): " + "; ".join(
        f"{k} " + ", ".join(f"{t:.2f}" for t, _, _ in v) for k, v in rows.items()))


if __name__ == "__main__":
    main()

"""Accuracy and speed of the float32 DEP path (issue 10, item 7), for one code tree or two.

    python bench/dep_numerics.py accuracy [--data ../shared/data] [--ref-dir DIR] [--json OUT]
    python bench/dep_numerics.py stage   --trees OLD,NEW [--runs 5] [--data ...]
    python bench/dep_numerics.py compute --trees OLD,NEW [--runs 3] [--data ...]

``accuracy``: the default (float32) output of ``compute_descriptor`` against a dense float64
reference, DEP16 and DEP100: the 99.9th and 99.99th percentiles and the maximum of the relative
error, on FAUST ``tr_reg_000`` (6890 vertices, read from ``--data``) and on generated irregular
meshes (~1200 vertices: the graded strips of tests/test_dep.py, a sphere of random points
denser toward one pole, a randomly decimated icosphere, a noisy torus). The dense reference is
:func:`dep_core.core.dep.dep_reference` with its dense eigenvalue replaced by ARPACK at machine
precision on the same dense matrix (``eigsh(tol=0)``; ``numpy.linalg.eigvalsh`` takes an hour
at 6890 vertices for DEP100), then the same dense ``solve``; the script checks the two on the
first generated mesh. ``--ref-dir`` keeps references between runs (the FAUST ones take ~12
min). The dep_core measured is the one on ``PYTHONPATH``: run it once per tree to compare.

``stage``: the DEP stage alone, i.e. ``compute_descriptor(mesh, spec, distances=G,
diameter=d)`` on FAUST's precomputed float32 Dijkstra matrix (what ``dep compute`` does after
its geodesics), DEP16 and DEP100, in fresh processes, the trees of ``--trees`` alternating
(the order flipping every round), each process timing 3 calls after a warm-up call. Medians
of the wall time and of the process's CPU time (steadier when others share the cores).

``compute``: ``bench/bench_compute.py``'s measurement (``dep compute`` end to end as a fresh
process with a cold descriptor cache, and one scipy Dijkstra call as the baseline), with the
trees interleaved in the same run. Medians of ``--runs``.

Each tree is a checkout of this project (``git worktree add /tmp/wt-base <commit>``); the
research data is read, never copied.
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

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
DEFAULT_DATA = ROOT / ".." / "shared" / "data"
FAUST = Path("FAUST_orig_6890") / "tr_reg_000.off"


# --- generated irregular meshes ---------------------------------------------------------------

def _meshgen():
    sys.path.insert(0, str(ROOT / "tests"))
    import meshgen

    return meshgen


def graded_strip(seed):
    """tests/test_dep.py's: a 40 x 30 vertex strip whose cells shrink toward one end (x^2.5:
    cell areas over ~300x), bent and jittered."""
    V, F = _meshgen().grid(39, 29, 3.0, 1.0)
    V[:, 0] = 3.0 * (V[:, 0] / 3.0) ** 2.5
    V[:, 2] = 0.4 * np.sin(2 * V[:, 0]) * V[:, 1]
    return V + 0.003 * np.random.default_rng(seed).standard_normal(V.shape), F


def _hull(P):
    from scipy.spatial import ConvexHull

    F = ConvexHull(P).simplices.astype(np.int64)
    n = np.cross(P[F[:, 1]] - P[F[:, 0]], P[F[:, 2]] - P[F[:, 0]])
    flip = (n * P[F].mean(1)).sum(1) < 0
    F[flip] = F[flip][:, ::-1]
    return F


def pole_sphere(seed, n=1199):
    """n random points on the sphere, denser toward +z (cell areas over ~6000x), their hull,
    bumped and stretched 1 : 0.6 : 2.5."""
    rng = np.random.default_rng(seed)
    P = rng.standard_normal((12 * n, 3))
    P /= np.linalg.norm(P, axis=1, keepdims=True)
    P = P[rng.random(len(P)) < np.exp(3.0 * (P[:, 2] - 1))][:n]
    r = 1 + 0.15 * np.sin(3 * P[:, 0] + 1) * np.cos(2 * P[:, 1] + 0.5)
    return P * r[:, None] * [1.0, 0.6, 2.5], _hull(P)


def decimated_sphere(seed, n=1199):
    """A random n of the 2562 vertices of a level-4 icosphere, re-triangulated, bumped and
    stretched 2 : 1 : 0.7."""
    P, _ = _meshgen().icosphere(4)
    P = P[np.sort(np.random.default_rng(seed).choice(len(P), n, replace=False))]
    r = 1 + 0.2 * np.sin(4 * P[:, 2]) * np.cos(3 * P[:, 0])
    return P * r[:, None] * [2.0, 1.0, 0.7], _hull(P)


def noisy_torus(seed):
    """A 40 x 30 torus, stretched 1 : 0.5 : 1.5, every vertex moved by N(0, 0.02)."""
    V, F = _meshgen().torus(40, 30, R=1.0, r=0.35)
    return V * [1.0, 0.5, 1.5] + 0.02 * np.random.default_rng(seed).standard_normal(V.shape), F


GENERATED = [("graded strip, seed 3", graded_strip, 3),
             ("graded strip, seed 11", graded_strip, 11),
             ("pole-dense sphere, seed 0", pole_sphere, 0),
             ("decimated sphere, seed 0", decimated_sphere, 0),
             ("noisy torus, seed 2", noisy_torus, 2)]


# --- the reference ----------------------------------------------------------------------------

def reference(g64, areas, scales, c=0.1, eigen="arpack"):
    """dep_reference's Algorithm 1 (dense D, dense solve), ρ by ARPACK at machine precision on
    the dense symmetric form (``eigen='dense'``: numpy's eigvalsh, as dep_reference)."""
    import scipy.linalg as sla
    from scipy.sparse.linalg import eigsh

    from dep_core.core import dep as D

    g = np.asarray(g64, dtype=np.float64)
    diam = D.finite_diameter(g)
    n = g.shape[0]
    sq = np.sqrt(areas)
    gn = g / diam
    out = np.empty((n, len(scales)))
    for q, delta in enumerate(scales):
        rel = np.where(g <= D.ball_threshold(delta, diam), 1.0 - gn, 0.0)
        np.fill_diagonal(rel, 1.0)
        s = rel * sq[None, :]
        s *= sq[:, None]
        if eigen == "dense":
            rho = float(np.linalg.eigvalsh(0.5 * (s + s.T))[-1])
        else:
            rho = float(eigsh(s, k=1, which="LA", tol=0, v0=sq.copy())[0][0])
        del s
        rel *= (-c / rho) * areas[None, :]
        rel[np.diag_indices(n)] += 1.0
        out[:, q] = sla.solve(rel, np.ones(n), overwrite_a=True, check_finite=False)
    return out


def cached_reference(ref_dir, name, g64, areas, scales):
    path = None
    if ref_dir is not None:
        tag = "".join(ch if ch.isalnum() else "_" for ch in name)
        path = Path(ref_dir) / f"{tag}-{len(scales)}.npy"
        if path.exists():
            return np.load(path)
    ref = reference(g64, areas, scales)
    if path is not None:
        path.parent.mkdir(parents=True, exist_ok=True)
        np.save(path, ref)
    return ref


def stats(values, ref) -> dict:
    e = np.abs(values - ref) / np.abs(ref)
    return {"p99.9": float(np.quantile(e, 0.999)), "p99.99": float(np.quantile(e, 0.9999)),
            "max": float(e.max()), "over_1e-6": int((e > 1e-6).sum()), "entries": int(e.size)}


def accuracy(args) -> None:
    import dep_core
    from dep_core.core import dep as D
    from dep_core.core.geodesics import geodesic_distances
    from dep_core.core.mesh import mesh_from_arrays

    print(f"dep_core from {Path(dep_core.__file__).parent}")
    meshes = [(name, lambda f=f, s=s, n=name: mesh_from_arrays(*f(s), n))
              for name, f, s in GENERATED]
    faust = Path(args.data) / FAUST
    if faust.exists():
        meshes.insert(0, ("FAUST tr_reg_000", lambda: dep_core.load_mesh(faust)))
    else:
        print(f"{faust}: not found, FAUST skipped")
    out = {"dep_core": str(Path(dep_core.__file__).parent), "meshes": {}}
    checked = False
    for name, make in meshes:
        mesh = make()
        g64 = geodesic_distances(mesh, float64=True)
        if not checked and mesh.n_vertices < 2000:  # the ARPACK reference against numpy's
            a = reference(g64, mesh.areas, D.PAPER_SCALES, eigen="dense")
            b = reference(g64, mesh.areas, D.PAPER_SCALES)
            print(f"reference check on {name}: ARPACK vs eigvalsh, max relative difference "
                  f"{float(np.max(np.abs(a - b) / a)):.1e}")
            checked = True
        row = {"vertices": mesh.n_vertices}
        for label, scales in (("DEP16", D.PAPER_SCALES), ("DEP100", D.uniform_scales(100))):
            ref = cached_reference(args.ref_dir, name, g64, mesh.areas, scales)
            spec = dep_core.DescriptorSpec(scales=tuple(scales))
            values = dep_core.compute_descriptor(mesh, spec).values  # the default path
            row[label] = stats(values, ref)
            s = row[label]
            print(f"{name:28s} {mesh.n_vertices:5d} v  {label:6s}  p99.9 {s['p99.9']:.2e}  "
                  f"p99.99 {s['p99.99']:.2e}  max {s['max']:.2e}  "
                  f"> 1e-6: {s['over_1e-6']} of {s['entries']}", flush=True)
        out["meshes"][name] = row
    if args.json:
        Path(args.json).write_text(json.dumps(out, indent=1))


# --- timing, several trees interleaved ----------------------------------------------------------

def _env(tree: Path, cache_dir: Path) -> dict:
    env = dict(os.environ)
    env["PYTHONPATH"] = str(tree)
    env["DEP_CACHE_DIR"] = str(cache_dir)
    return env


def _stage_child(args) -> None:
    import dep_core
    from dep_core.core.dep import PAPER_SCALES, uniform_scales

    mesh = dep_core.load_mesh(args.mesh)
    g = np.load(args.matrix)
    diam = float(np.load(args.diameter)[0])
    scales = PAPER_SCALES if args.scales == 16 else uniform_scales(100)
    spec = dep_core.DescriptorSpec(scales=tuple(scales))
    times, cpu = [], []
    for k in range(args.calls + 1):  # the first call loads the compiled kernels
        t0, c0 = time.perf_counter(), time.process_time()
        dep_core.compute_descriptor(mesh, spec, distances=g, diameter=diam)
        if k:
            times.append(time.perf_counter() - t0)
            cpu.append(time.process_time() - c0)
    print(json.dumps({"times": times, "cpu": cpu,
                      "dep_core": str(Path(dep_core.__file__).parent)}))


def _trees(text: str) -> list[Path]:
    trees = [Path(t).resolve() for t in text.split(",")]
    for t in trees:
        if not (t / "dep_core" / "__init__.py").exists():
            sys.exit(f"{t}: not a checkout of this project")
    return trees


def _order(trees, r):
    return trees if r % 2 == 0 else trees[::-1]


def _load() -> str:
    return " ".join(f"{x:.2f}" for x in os.getloadavg())


def stage(args) -> None:
    trees = _trees(args.trees)
    mesh_path = Path(args.data) / FAUST
    work = Path(tempfile.mkdtemp(prefix="dep-stage-"))
    try:
        _stage_runs(args, trees, mesh_path, work)
    finally:
        shutil.rmtree(work, ignore_errors=True)


def _stage_runs(args, trees, mesh_path, work) -> None:
    from dep_core import load_mesh
    from dep_core.core.geodesics import geodesic_distances

    g, diam = geodesic_distances(load_mesh(mesh_path), return_diameter=True)
    np.save(work / "g.npy", g)
    np.save(work / "d.npy", np.array([diam]))
    del g
    print(f"DEP stage on {mesh_path.name}, trees {[str(t) for t in trees]}; load {_load()}")
    times: dict = {(t, q): [] for t in trees for q in (16, 100)}
    cpu: dict = {(t, q): [] for t in trees for q in (16, 100)}
    for r in range(args.runs):
        for q in (16, 100):
            for t in _order(trees, r):
                cmd = [sys.executable, str(Path(__file__).resolve()), "_stage", "--mesh",
                       str(mesh_path), "--matrix", str(work / "g.npy"), "--diameter",
                       str(work / "d.npy"), "--scales", str(q), "--calls", str(args.calls)]
                res = subprocess.run(cmd, env=_env(t, work / "cache"), capture_output=True,
                                     text=True, check=True)
                rec = json.loads(res.stdout.strip().splitlines()[-1])
                assert Path(rec["dep_core"]) == t / "dep_core", rec
                times[(t, q)] += rec["times"]
                cpu[(t, q)] += rec["cpu"]
        print(f"  round {r + 1}: " + "; ".join(
            f"{t.name} DEP{q} {statistics.median(times[(t, q)]):.3f} s" for q in (16, 100)
            for t in trees), flush=True)
    print(f"medians over {args.runs} x {args.calls} calls (load at the end {_load()}); "
          "wall, and CPU seconds of the process (all threads: steadier on a shared machine):")
    for q in (16, 100):
        for label, d in (("wall", times), ("CPU", cpu)):
            med = [statistics.median(d[(t, q)]) for t in trees]
            print(f"  DEP{q} {label}: " + ", ".join(f"{t} {m:.3f} s" for t, m in zip(trees, med))
                  + (f"; ratio {med[-1] / med[0]:.3f}" if len(trees) == 2 else ""))
            print("    all: " + " | ".join(", ".join(f"{x:.3f}" for x in d[(t, q)])
                                          for t in trees))


def compute(args) -> None:
    sys.path.insert(0, str(ROOT / "bench"))
    import bench_compute as bc

    trees = _trees(args.trees)
    mesh = (Path(args.data) / FAUST).resolve()
    work = Path(tempfile.mkdtemp(prefix="dep-compute-"))
    try:
        _compute_runs(args, bc, trees, mesh, work)
    finally:
        shutil.rmtree(work, ignore_errors=True)


def _compute_runs(args, bc, trees, mesh, work) -> None:
    print(f"dep compute on {mesh.name}, trees {[str(t) for t in trees]}; load {_load()}")
    for t in trees:  # compile (or load) each tree's kernels once
        bc.timed_command(bc.dep_command(mesh, work / "warm.csv", []), _env(t, work / "warm"))
    rows: dict = {"baseline": []}
    rows.update({(t, k): [] for t in trees for k in ("dep16", "dep100")})
    for r in range(args.runs):
        base, _ = bc.dijkstra_baseline(mesh)
        rows["baseline"].append(base)
        for name, extra in (("dep16", []), ("dep100", ["--num-scales", "100"])):
            for t in _order(trees, r):
                env = _env(t, work / f"cache-{t.name}-{name}-{r}")  # cold cache
                wall, _peak = bc.timed_command(bc.dep_command(mesh, work / f"{name}.csv", extra),
                                               env)
                rows[(t, name)].append(wall)
        print(f"  round {r + 1}: baseline {base:.2f} s; " + "; ".join(
            f"{t.name} {k} {rows[(t, k)][-1]:.2f} s" for k in ("dep16", "dep100")
            for t in trees), flush=True)
    base = statistics.median(rows["baseline"])
    print(f"medians of {args.runs} (load at the end {_load()}): baseline {base:.2f} s")
    for k in ("dep16", "dep100"):
        med = [statistics.median(rows[(t, k)]) for t in trees]
        print(f"  {k}: " + ", ".join(f"{t} {m:.2f} s ({m / base:.2f} x baseline)"
                                      for t, m in zip(trees, med))
              + (f"; ratio {med[-1] / med[0]:.3f}" if len(trees) == 2 else ""))
        print("    all: " + " | ".join(", ".join(f"{x:.2f}" for x in rows[(t, k)])
                                      for t in trees))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    sub = ap.add_subparsers(dest="cmd", required=True)
    a = sub.add_parser("accuracy")
    a.add_argument("--data", default=str(DEFAULT_DATA))
    a.add_argument("--ref-dir", default=None, help="keep the references here between runs")
    a.add_argument("--json", default=None)
    for name in ("stage", "compute"):
        p = sub.add_parser(name)
        p.add_argument("--trees", required=True, help="comma-separated checkouts, e.g. OLD,NEW")
        p.add_argument("--runs", type=int, default=5 if name == "stage" else 3)
        p.add_argument("--data", default=str(DEFAULT_DATA))
        if name == "stage":
            p.add_argument("--calls", type=int, default=3)
    c = sub.add_parser("_stage")  # a child of `stage`
    for opt in ("--mesh", "--matrix", "--diameter"):
        c.add_argument(opt, required=True)
    c.add_argument("--scales", type=int, choices=(16, 100), required=True)
    c.add_argument("--calls", type=int, default=3)
    args = ap.parse_args()
    {"accuracy": accuracy, "stage": stage, "compute": compute, "_stage": _stage_child}[
        args.cmd](args)


if __name__ == "__main__":
    main()

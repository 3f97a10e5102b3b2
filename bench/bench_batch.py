"""Benchmark of `dep batch` on Dask against a shell loop of `dep compute` (docs/SPEC.md §9-10).

    python bench/bench_batch.py [--data DIR] [--runs 3] [--tiny 120] [--evaluate quick|all]

Measures, in one run on the same machine (data: ``--data`` or ``DEP_DATA_DIR``, default
``../shared/data`` beside the project):

* the 30 shapes of FAUST_orig_6890 (6890 vertices each), DEP16: ``dep batch FOLDER -o OUT``
  (a local cluster started and stopped by the command) against the shell loop
  ``for f in FOLDER/*.off; do dep compute $f -o OUT/$f.csv; done``, interleaved, medians of
  ``--runs``, a cold descriptor cache for every run (target: batch <= 0.8 x the loop);
  the peak memory of the whole process tree (sampled: the workers each hold their own share);
* the engine's own cost: the local cluster's start and stop, and the per-task overhead, from
  ``--tiny`` meshes whose computation takes milliseconds: (wall - start/stop) x workers / tasks
  minus the tasks' own compute seconds (manifest.csv);
* a projection, from these measured figures, of FAUST-100 (100 such shapes) and a 10,000-mesh
  dataset of the same size on 8, 32 and 128 single-core workers;
* with ``--evaluate``: ``dep evaluate --quick`` (or ``--all``) with ``--workers 2`` against the
  sequential run, and whether their tables are identical.
"""
from __future__ import annotations

import argparse
import csv
import json
import math
import os
import shutil
import statistics
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
DEFAULT_DATA = ROOT.parent / "shared" / "data"


def dep(*args: str) -> list[str]:
    return [sys.executable, "-m", "dep_core", *args]


class TreePeak:
    """Peak of the summed RSS of a process and all its descendants, sampled every 0.1 s."""

    def __init__(self, pid: int):
        import psutil

        self.root = psutil.Process(pid)
        self.peak = 0
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, daemon=True)
        self._thread.start()

    def _run(self) -> None:
        import psutil

        while not self._stop.is_set():
            try:
                procs = [self.root] + self.root.children(recursive=True)
                total = 0
                for p in procs:
                    try:
                        total += p.memory_info().rss
                    except psutil.Error:
                        pass
                self.peak = max(self.peak, total)
            except psutil.Error:
                return
            time.sleep(0.1)

    def stop(self) -> int:
        self._stop.set()
        self._thread.join()
        return self.peak


def run(cmd: list[str], env: dict, measure: bool = False) -> tuple[float, int]:
    t0 = time.perf_counter()
    proc = subprocess.Popen(cmd, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE,
                            text=True)
    peak = TreePeak(proc.pid) if measure else None
    _, err = proc.communicate()
    wall = time.perf_counter() - t0
    top = peak.stop() if peak else 0
    if proc.returncode != 0:
        sys.exit(f"failed ({proc.returncode}): {' '.join(cmd)}\n{err}")
    return wall, top


def shell_loop(files: list[Path], out: Path, env: dict) -> tuple[float, int]:
    out.mkdir(parents=True, exist_ok=True)
    t0 = time.perf_counter()
    peak = 0
    for f in files:
        _, p = run(dep("compute", str(f), "-o", str(out / f"{f.stem}.csv")), env, True)
        peak = max(peak, p)
    return time.perf_counter() - t0, peak


def manifest_seconds(folder: Path) -> list[float]:
    with open(folder / "manifest.csv", newline="") as fh:
        return [float(r["seconds"]) for r in csv.DictReader(fh) if r["status"] == "ok"]


def cluster_start_stop(workers: int) -> float:
    from dep_core.batch.engine import Engine

    t0 = time.perf_counter()
    with Engine(workers=workers):
        pass
    return time.perf_counter() - t0


def tiny_meshes(folder: Path, n: int) -> None:

    import dep_core
    from dep_core.core.mesh import icosphere

    folder.mkdir(parents=True, exist_ok=True)
    v, f = icosphere(1)
    for i in range(n):
        w = v * (1.0 + 0.01 * i)
        lines = [f"OFF\n{len(w)} {len(f)} 0\n"]
        lines += [f"{x:.17g} {y:.17g} {z:.17g}\n" for x, y, z in w]
        lines += [f"3 {a} {b} {c}\n" for a, b, c in f]
        (folder / f"t{i:04d}.off").write_text("".join(lines))
    assert dep_core.load_mesh(folder / "t0000.off").n_vertices == len(v)


def project(n_meshes: int, workers: int, task: float, overhead: float, start: float) -> float:
    """Wall time of n tasks of ``task`` s each on ``workers`` single-core workers."""
    return start + math.ceil(n_meshes / workers) * (task + overhead)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--data", default=os.environ.get("DEP_DATA_DIR", str(DEFAULT_DATA)))
    ap.add_argument("--runs", type=int, default=3)
    ap.add_argument("--tiny", type=int, default=120)
    ap.add_argument("--evaluate", choices=("quick", "all"))
    ap.add_argument("--evaluate-only", action="store_true",
                    help="skip the batch measurements: only the --evaluate comparison")
    args = ap.parse_args()
    if args.evaluate_only and not args.evaluate:
        ap.error("--evaluate-only needs --evaluate quick|all")
    folder = Path(args.data) / "FAUST_orig_6890"
    files = sorted(folder.glob("tr_reg_*.off"))
    if len(files) != 30:
        sys.exit(f"{folder}: expected the 30 FAUST shapes, found {len(files)} "
                 "(docs/DATASETS.md)")
    work = Path(tempfile.mkdtemp(prefix="dep-bench-batch-"))
    env = dict(os.environ)
    env["PYTHONPATH"] = str(ROOT) + os.pathsep + env.get("PYTHONPATH", "")
    try:
        if args.evaluate_only:
            evaluate(args, env, work)
            return
        env["DEP_CACHE_DIR"] = str(work / "warm")
        run(dep("compute", str(files[0]), "-o", str(work / "warm.csv")), env)   # JIT warm-up
        loops, batches = [], []
        for r in range(args.runs):                      # interleaved: load hits both alike
            env["DEP_CACHE_DIR"] = str(work / f"cache-loop-{r}")
            loops.append(shell_loop(files, work / f"loop-{r}", env))
            env["DEP_CACHE_DIR"] = str(work / f"cache-batch-{r}")
            out = work / f"batch-{r}"
            batches.append(run(dep("batch", str(folder), "-o", str(out)), env, True))
            print(f"run {r + 1}: loop {loops[-1][0]:.1f} s, batch {batches[-1][0]:.1f} s",
                  flush=True)
        task_seconds = manifest_seconds(work / "batch-0")
        from dep_core.batch.engine import local_layout

        lay = local_layout()
        start = statistics.median(cluster_start_stop(lay.workers) for _ in range(3))
        tiny = work / "tiny"
        tiny_meshes(tiny, args.tiny)
        env["DEP_CACHE_DIR"] = str(work / "cache-tiny")
        t_tiny, _ = run(dep("batch", str(tiny), "-o", str(work / "tiny-out"), "--no-cache"),
                        env)
        tiny_compute = statistics.mean(manifest_seconds(work / "tiny-out"))
        overhead = max(0.0, (t_tiny - start) * lay.workers / args.tiny - tiny_compute)

        loop_t = statistics.median(t for t, _ in loops)
        batch_t = statistics.median(t for t, _ in batches)
        task = statistics.median(task_seconds)
        print(f"\nFAUST_orig_6890, 30 shapes x 6890 vertices, DEP16; {args.runs} runs, medians")
        print(f"  shell loop of dep compute : {loop_t:7.1f} s  (peak {max(p for _, p in loops) / 2**20:.0f} MiB)")
        print(f"  dep batch ({lay.workers} workers x {lay.threads} thread): {batch_t:7.1f} s  = "
              f"{batch_t / loop_t:.2f} x the loop (target <= 0.8); peak of the process tree "
              f"{statistics.median(p for _, p in batches) / 2**20:.0f} MiB")
        print(f"  all runs (s): loop {', '.join(f'{t:.1f}' for t, _ in loops)}; "
              f"batch {', '.join(f'{t:.1f}' for t, _ in batches)}")
        print(f"  one task on one worker thread: median {task:.2f} s")
        print(f"engine: local cluster start + stop {start:.2f} s; per-task overhead "
              f"{overhead * 1000:.0f} ms ({args.tiny} tiny tasks in {t_tiny:.1f} s, "
              f"{tiny_compute * 1000:.0f} ms compute each)")
        print("projection (single-core workers, tasks of the measured FAUST size; start-up "
              "and overhead as measured):")
        for n in (100, 10_000):
            cells = ", ".join(f"{w} workers {project(n, w, task, overhead, start):8.0f} s"
                              for w in (8, 32, 128))
            print(f"  {n:>6} meshes: {cells}")
        if args.evaluate:
            evaluate(args, env, work)
    finally:
        shutil.rmtree(work, ignore_errors=True)


def evaluate(args, env: dict, work: Path) -> None:
    flag = f"--{args.evaluate}"
    env["DEP_CACHE_DIR"] = str(work / "cache-eval-seq")
    t_seq, _ = run(dep("evaluate", flag, "--data", args.data, "--out", str(work / "eval-seq")),
                   env)
    env["DEP_CACHE_DIR"] = str(work / "cache-eval-par")
    t_par, _ = run(dep("evaluate", flag, "--data", args.data, "--out", str(work / "eval-par"),
                       "--workers", "2"), env)
    seq = json.loads((work / "eval-seq" / "results.json").read_text())
    par = json.loads((work / "eval-par" / "results.json").read_text())
    from dep_core.evaluation.report import without_run_details

    same = without_run_details(seq) == without_run_details(par)
    tables = [_tables_of(work / d / "results.md") for d in ("eval-seq", "eval-par")]
    print(f"dep evaluate {flag}: sequential {t_seq:.0f} s, --workers 2 {t_par:.0f} s "
          f"({t_par / t_seq:.2f} x); results.json identical but for timings: {same}; "
          f"results.md tables identical: {tables[0] == tables[1]}")


def _tables_of(md: Path) -> str:
    """results.md's tables of results: from the comparison with the paper up to the geodesic
    experiment (its last column is seconds) or the time per stage."""
    text = md.read_text().split("## Our AUC", 1)[1]
    return text.split("## Geodesic method")[0].split("## Time per stage")[0]


if __name__ == "__main__":
    main()

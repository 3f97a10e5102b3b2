"""``dep evaluate --workers N | --scheduler ADDRESS``: the evaluation on the Dask engine.

The same work as the sequential run, cut into tasks (docs/SPEC.md §10): one per shape (its
descriptors; for the maps also its basis and reduced operators) and one per target shape (its
geodesics, then every pair that ends on it, scored against its sources' descriptors). The
client loads the meshes and the ground truth (the workers need no access to the data folder)
and records the pairs' scores in the sequential run's order, so the pooled sums, and the tables,
are identical to that run's.
"""
from __future__ import annotations

import time
from collections import defaultdict
from collections.abc import Sequence

from .datasets import Dataset, pair_ground_truth, process_order
from .timing import Timer


class EngineRun:
    """Submit the evaluation's tasks to a :class:`dep_core.batch.engine.Engine`."""

    def __init__(self, engine, cache_max: str | None, use_cache: bool,
                 jobs: int | None = None):
        self.engine = engine
        self.client = engine.client
        self.cache = (use_cache, cache_max)
        self.jobs = jobs or engine.threads_per_task

    def submit(self, fn, *args, key: str):
        return self.client.submit(fn, *args, key=f"{key}-{time.monotonic_ns()}", pure=False,
                                  retries=self.engine.retries)


def _worker_cache(cache: tuple):
    use, cache_max = cache
    if not use:
        return None
    from ..io.cache import DescriptorCache, default_directory

    return DescriptorCache(default_directory(), cache_max)


def _load_meshes(ds: Dataset, timer: Timer) -> dict:
    from ..io.meshes import load_mesh

    with timer("load meshes"):
        return {name: load_mesh(str(path)) for name, path in ds.shapes.items()}


# ------------------------------------------------------------------------------ descriptors

def descriptors_task(mesh, names: list[str], cache: tuple, jobs):
    """A worker: one shape's raw descriptors (the sequential run's ``shape_descriptors``)."""
    from .shapes import shape_descriptors

    desc, _ = shape_descriptors(mesh, names, _worker_cache(cache), jobs, Timer())
    return desc


def descriptor_target_task(mesh_b, desc_b, work: list, jobs) -> list:
    """A worker: every pair ending on one target. ``work`` holds, per pair, (entries, source
    mesh, source descriptors, ground truth); returns each pair's scores."""
    from ..core.geodesics import geodesic_distances
    from .descriptor_eval import pair_sample, score_pair

    timer = Timer()
    rows = max(len(set(gt.tgt.tolist()) | set(() if gt.sym is None else gt.sym.tolist()))
               for *_, gt in work)
    # the target's all-pairs matrix once for all its pairs when they need most of its rows,
    # as the sequential run has it; the rows alone otherwise (the same values either way)
    geo = geodesic_distances(mesh_b, jobs=jobs) if rows > 0.5 * mesh_b.n_vertices else None
    out = []
    for entries, mesh_a, desc_a, gt in work:
        sample = pair_sample(None, mesh_a, mesh_b, geo, timer, gt=gt)
        out.append(score_pair(entries, (mesh_a, desc_a), (mesh_b, desc_b), sample, timer))
    return out


def run_descriptor_evaluation(evaluation, run: EngineRun) -> None:
    """Fill ``evaluation`` (a :class:`~dep_core.evaluation.descriptor_eval.Evaluation`) as its
    ``run()`` would, with the work on the engine."""
    for ds in evaluation.datasets:
        t0 = time.perf_counter()
        evaluation.log(f"{ds.title}: {len(ds.shapes)} shapes, {len(ds.pairs)} pairs "
                       f"on {run.engine.describe()}")
        names = evaluation._names(ds)

        def shape(mesh, names=names):
            return descriptors_task, mesh, names, run.cache, run.jobs

        def target(mesh_b, desc_b, pairs, ds=ds):
            work = [(evaluation.entries(ds, p), mesh_a, desc_a, gt)
                    for p, mesh_a, desc_a, gt in pairs]
            return descriptor_target_task, mesh_b, desc_b, work, run.jobs

        results = _on_engine(ds, run, evaluation.timer, shape, target)
        by_target = _by_target(ds)
        for name in process_order(ds):          # the sequential run's order of recording
            for p in by_target.get(name, []):
                evaluation.record(ds, p, evaluation.entries(ds, p), results[p])
        evaluation.timer.add(f"dataset {ds.key}", time.perf_counter() - t0)
        evaluation.log(f"  {ds.title}: done ({time.perf_counter() - t0:.0f} s)")


def _by_target(ds: Dataset) -> dict:
    out = defaultdict(list)
    for p in ds.pairs:
        out[p.target].append(p)
    return out


def _on_engine(ds: Dataset, run: EngineRun, timer: Timer, shape, target) -> dict:
    """One dataset's tasks: ``shape(mesh)`` gives a shape task's function and arguments,
    ``target(mesh_b, shape_b, pairs)`` a target task's, where ``pairs`` holds (pair, source
    mesh, source shape result, ground truth) and the task returns one result per pair.
    Returns the results by pair; the futures are released."""
    meshes = _load_meshes(ds, timer)
    shapes = {n: run.submit(*shape(m), key=f"eval-shape-{ds.key}-{n}")
              for n, m in meshes.items()}
    futures = {}
    for name, pairs in _by_target(ds).items():
        work = [(p, meshes[p.source], shapes[p.source],
                 pair_ground_truth(p, meshes[p.source].n_vertices, meshes[name].n_vertices))
                for p in pairs]
        futures[name] = (pairs, run.submit(*target(meshes[name], shapes[name], work),
                                           key=f"eval-target-{ds.key}-{name}"))
    results = {}
    for pairs, fut in futures.values():
        results.update(zip(pairs, fut.result()))
    for fut in list(shapes.values()) + [f for _, f in futures.values()]:
        fut.release()
    return results


# ------------------------------------------------------------------------------ maps

def shape_task(mesh, variants: Sequence, cache: tuple, jobs):
    """A worker: one shape's descriptors, basis and reduced operators (no N x N matrix)."""
    from .map_eval import prepare_shape

    data, _ = prepare_shape(mesh, variants, _worker_cache(cache), jobs, Timer())
    return data


def map_target_task(b, work: list, variants: Sequence, jobs) -> list:
    """A worker: the maps of every pair ending on one target and their errors."""
    from ..core.geodesics import geodesic_distances
    from .map_eval import map_pair, truth_pair

    g_b = geodesic_distances(b.mesh, jobs=jobs)
    return [map_pair(variants, a, b, truth_pair(pair, a, b, g_b, gt))
            for pair, _mesh_a, a, gt in work]


def run_map_evaluation(evaluation, run: EngineRun) -> None:
    """Fill ``evaluation`` (a :class:`~dep_core.evaluation.map_eval.MapEvaluation`) as its
    ``run()`` would, with the work on the engine."""
    variants = evaluation.variants
    for ds in evaluation.datasets:
        results = _on_engine(
            ds, run, evaluation.timer,
            shape=lambda mesh: (shape_task, mesh, variants, run.cache, run.jobs),
            target=lambda _mesh_b, b, pairs: (map_target_task, b, pairs, variants, run.jobs))
        for p in evaluation.order(ds):
            evaluation.record(p, results[p])

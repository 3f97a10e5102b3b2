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
    from .descriptors import pair_sample, score_pair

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
    """Fill ``evaluation`` (a :class:`~dep_core.evaluation.descriptors.Evaluation`) as its
    ``run()`` would, with the work on the engine."""
    for ds in evaluation.datasets:
        t0 = time.perf_counter()
        evaluation.log(f"{ds.title}: {len(ds.shapes)} shapes, {len(ds.pairs)} pairs "
                       f"on {run.engine.describe()}")
        meshes = _load_meshes(ds, evaluation.timer)
        names = evaluation._names(ds)
        desc = {n: run.submit(descriptors_task, m, names, run.cache, run.jobs,
                              key=f"eval-desc-{ds.key}-{n}") for n, m in meshes.items()}
        by_target = defaultdict(list)
        for p in ds.pairs:
            by_target[p.target].append(p)
        scored = {}
        for target, pairs in by_target.items():
            work = [(evaluation.entries(ds, p), meshes[p.source], desc[p.source],
                     pair_ground_truth(p, meshes[p.source].n_vertices,
                                       meshes[target].n_vertices)) for p in pairs]
            scored[target] = run.submit(descriptor_target_task, meshes[target], desc[target],
                                        work, run.jobs, key=f"eval-pairs-{ds.key}-{target}")
        results = {}
        for target, fut in scored.items():
            for p, scores in zip(by_target[target], fut.result()):
                results[p] = scores
        for name in process_order(ds):          # the sequential run's order of recording
            for p in by_target.get(name, []):
                evaluation.record(ds, p, evaluation.entries(ds, p), results[p])
        for fut in list(desc.values()) + list(scored.values()):
            fut.release()
        evaluation.timer.add(f"dataset {ds.key}", time.perf_counter() - t0)
        evaluation.log(f"  {ds.title}: done ({time.perf_counter() - t0:.0f} s)")


# ------------------------------------------------------------------------------ maps

def shape_task(mesh, variants: Sequence, cache: tuple, jobs):
    """A worker: one shape's descriptors, basis and reduced operators (no N x N matrix)."""
    from .maps import prepare_shape

    data, _ = prepare_shape(mesh, variants, _worker_cache(cache), jobs, Timer())
    return data


def map_target_task(b, work: list, variants: Sequence, jobs) -> list:
    """A worker: the maps of every pair ending on one target and their errors."""
    from ..core.geodesics import geodesic_distances
    from .maps import map_pair, truth_pair

    g_b = geodesic_distances(b.mesh, jobs=jobs)
    return [map_pair(variants, a, b, truth_pair(pair, a, b, g_b, gt))
            for pair, a, gt in work]


def run_map_evaluation(evaluation, run: EngineRun) -> None:
    """Fill ``evaluation`` (a :class:`~dep_core.evaluation.maps.MapEvaluation`) as its
    ``run()`` would, with the work on the engine."""
    for ds in evaluation.datasets:
        meshes = _load_meshes(ds, evaluation.timer)
        shapes = {n: run.submit(shape_task, m, evaluation.variants, run.cache, run.jobs,
                                key=f"eval-shape-{ds.key}-{n}") for n, m in meshes.items()}
        by_target = defaultdict(list)
        for p in ds.pairs:
            by_target[p.target].append(p)
        scored = {}
        for target, pairs in by_target.items():
            work = [(p, shapes[p.source], pair_ground_truth(p, meshes[p.source].n_vertices,
                                                            meshes[target].n_vertices))
                    for p in pairs]
            scored[target] = run.submit(map_target_task, shapes[target], work,
                                        evaluation.variants, run.jobs,
                                        key=f"eval-maps-{ds.key}-{target}")
        results = {}
        for target, fut in scored.items():
            for p, scores in zip(by_target[target], fut.result()):
                results[p] = scores
        for p in evaluation.order(ds):
            evaluation.record(p, results[p])
        for fut in list(shapes.values()) + list(scored.values()):
            fut.release()

"""What a worker does for one mesh: every requested descriptor of it, from the file's bytes.

The client sends a :class:`MeshTask` (the file's bytes, its name for messages, the specs) and
gets a :class:`MeshOutcome` back: the mesh's arrays and one
:class:`~dep_core.core.descriptors.DescriptorResult` per kind, or the one-line reason it could
not be done. A bad file is an outcome, not an exception, so the engine does not retry it; only a
lost worker makes a task run again.
"""
from __future__ import annotations

import os
import socket
import sys
import time
import traceback
from dataclasses import dataclass, field

import numpy as np

from ..core.descriptors import DescriptorResult, DescriptorSpec, compute_descriptor
from ..core.errors import DepError
from ..core.geodesics import geodesic_distances
from ..core.proxy import build_proxy, choose_proxy
from ..io.meshes import parse_mesh


@dataclass(frozen=True)
class MeshTask:
    """One mesh and what to compute on it (``dep compute`` options, docs/SPEC.md §5)."""

    name: str                          # the input path as the user gave it (messages, JSON)
    data: bytes                        # the file's content (workers cannot see the path)
    specs: tuple[DescriptorSpec, ...]
    exact: bool = False
    proxy: int | None = None
    jobs: int | None = None         # threads per task; None: the worker's share of its cores
    use_cache: bool = True
    cache_geodesics: bool = False


@dataclass
class MeshOutcome:
    """A task's result: the mesh's arrays and a result per kind, or ``error``."""

    name: str
    vertices: np.ndarray | None = None
    faces: np.ndarray | None = None
    warnings: list[str] = field(default_factory=list)
    source_info: dict = field(default_factory=dict)
    results: dict[str, DescriptorResult] = field(default_factory=dict)
    seconds: dict[str, float] = field(default_factory=dict)   # per kind, the shared work in
    error: str | None = None                                # the first kind that used it
    worker: str = ""


def run_mesh_task(task: MeshTask) -> MeshOutcome:
    """Compute every spec of ``task`` (the function the engine runs on a worker).

    Examples
    --------
    >>> off = b"OFF\\n4 4 0\\n0 0 0\\n1 0 0\\n0 1 0\\n0 0 1\\n3 0 2 1\\n3 0 1 3\\n3 0 3 2\\n3 1 2 3\\n"
    >>> out = run_mesh_task(MeshTask("tet.off", off, (DescriptorSpec(scales=(0.5, 1.0)),),
    ...                              use_cache=False))
    >>> out.error, out.results["dep"].values.shape
    (None, (4, 2))
    >>> run_mesh_task(MeshTask("bad.off", b"OFF\\n9 9 0\\n", ())).error
    'bad.off: ...'
    """
    outcome = MeshOutcome(task.name, worker=_worker_label())
    try:
        mesh = parse_mesh(task.data, task.name)
        outcome.vertices, outcome.faces = mesh.vertices, mesh.faces
        outcome.warnings, outcome.source_info = list(mesh.warnings), dict(mesh.source_info)
        _compute_all(mesh, task, outcome)
    except DepError as err:
        outcome.error = str(err)
    except MemoryError:
        outcome.error = f"{task.name}: out of memory"
    except Exception as err:  # noqa: BLE001 (a bug: its row fails with the reason, the trace goes to the log)
        traceback.print_exc(file=sys.stderr)
        outcome.error = f"{task.name}: {type(err).__name__}: {err}"
    if outcome.error is not None:
        outcome.results.clear()
    return outcome


def _compute_all(mesh, task: MeshTask, outcome: MeshOutcome) -> None:
    from ..io.cache import default_cache

    jobs = task.jobs or _threads_per_task()
    cache = default_cache() if task.use_cache else None
    distance_specs = [s for s in task.specs if s.needs_geodesics]
    k = choose_proxy(mesh.n_vertices, distance_based=bool(distance_specs),
                     float64=any(s.float64 for s in distance_specs), exact=task.exact,
                     proxy=task.proxy)
    proxies: list = []  # built once, on first need: the hybrid may need none
    shared: dict = {}  # (geodesic, float64) -> (distances, diameter): the DEP family shares them
    for spec in task.specs:
        t0 = time.perf_counter()
        kwargs: dict = {"jobs": jobs, "cache": cache, "cache_geodesics": task.cache_geodesics}
        plan = _hybrid_plan(mesh, spec, task, cache, jobs) if k is not None else None
        if plan is not None:
            kwargs["plan"] = plan
        elif k is not None:
            if not proxies:
                proxies.append(build_proxy(mesh, k))
            kwargs["proxy"] = proxies[0]
        elif spec.needs_geodesics and not _cached(cache, mesh, spec):
            key = (spec.geodesic, spec.float64)
            if key not in shared:
                shared[key] = geodesic_distances(mesh, spec.geodesic, float64=spec.float64,
                                                 jobs=jobs, return_diameter=True)
            kwargs["distances"], kwargs["diameter"] = shared[key]
        outcome.results[spec.kind] = compute_descriptor(mesh, spec, **kwargs)
        outcome.seconds[spec.kind] = time.perf_counter() - t0


def _hybrid_plan(mesh, spec: DescriptorSpec, task: MeshTask, cache, jobs: int):
    """The plan of ``dep compute`` for a mesh over the budget when it is not the plain proxy
    (DEP's small scales exact on the sparse path, docs/SPEC.md §5.11), else None: the proxy,
    shared by every kind of the task. ``--proxy K`` keeps every scale on the proxy."""
    if task.proxy is not None:
        return None
    from ..core.descriptors import cached_plan

    plan = cached_plan(mesh, spec, cache, jobs=jobs)
    return plan if plan.path in ("sparse", "hybrid") else None


def _cached(cache, mesh, spec) -> bool:
    """Whether ``spec`` is in the cache already (then its geodesics are not needed)."""
    if cache is None:
        return False
    from ..core.descriptors import cache_key

    return cache.get(cache_key(mesh, spec)) is not None


def _threads_per_task() -> int:
    """This worker process's share of the machine's cores (one task per worker thread)."""
    try:
        from distributed import get_worker

        per_task = get_worker().state.nthreads
    except (ImportError, ValueError):   # not inside a Dask worker
        per_task = 1
    return max(1, (os.cpu_count() or 1) // max(1, per_task))


def _worker_label() -> str:
    try:
        from distributed import get_worker

        return str(get_worker().address)
    except (ImportError, ValueError):
        return f"{socket.gethostname()}:{os.getpid()}"

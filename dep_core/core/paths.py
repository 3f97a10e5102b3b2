"""Which of the three exact-or-not paths computes a distance descriptor, and the two new ones.

docs/SPEC.md §5 ("three paths"):

* **dense**: all N x N distances, every scale exact (:mod:`dep_core.core.dep`); whenever that
  fits the memory budget, unless the sparse path is measured to be faster;
* **sparse**: DEP exact at full resolution from truncated Dijkstra balls
  (:mod:`dep_core.core.sparse`), for requests whose scales are all small: chosen under the
  budget when its estimated time is under :data:`SPARSE_SPEEDUP` times the dense one;
* **hybrid**: over the budget, DEP at the scales δ ≤ δ* exact on the sparse path (δ* the
  largest requested scale whose balls fit the budget, estimated from sampled balls before
  anything large is allocated) and the larger scales on the proxy (:mod:`dep_core.core.proxy`);
  δ* = 0 is the proxy path of before. The ablations and the heat/exact geodesics have no
  sparse path: over the budget they take the proxy.

:func:`plan_path` decides; :func:`sparse_descriptor` runs the sparse and hybrid paths.
"""
from __future__ import annotations

import time
from dataclasses import dataclass, field, replace

import numpy as np

from .errors import MemoryBudgetError, ParameterError
from .progress import Reporter

#: the sparse path is taken under the budget when its estimate is below this share of the
#: dense path's (estimates are rough: a clear win only)
SPARSE_SPEEDUP = 0.5
#: under the budget the sparse path is considered only from this many vertices and when every
#: requested δ is at most SPARSE_MAX_DELTA (else the dense path is surely faster)
SPARSE_MIN_VERTICES = 3000
SPARSE_MAX_DELTA = 0.2
#: δ* is at most the largest scale whose mean ball sizes, summed over the exact scales, stay
#: within this many pairs per vertex (the work of one Lanczos product per vertex: the time of
#: the exact part grows with it while the proxy is within 0.4 % at the larger scales). With
#: the memory budget it makes δ* = 0.05 on a 27.5K-vertex human, 0.03 on a 110K one.
MAX_PAIRS_PER_VERTEX = 4500
#: the sparse path's cost model, calibrated on the benchmark machine (bench/bench_large.py
#: --hybrid: half the CPU seconds of the 27.5K and 110K runs; deterministic, so that the path
#: never depends on the machine's load): Lanczos products per scale, seconds per stored pair
#: and product (both cores), seconds per settled vertex of a Dijkstra run (one core),
#: single-source runs of the diameter
SPARSE_STEPS = 60
SECONDS_PER_PAIR_STEP = 1.2e-9
SECONDS_PER_SETTLED = 1.5e-7
DIAMETER_SWEEPS = 60
#: the automatic plan gives up the sparse part (the proxy path as before) when the exact
#: diameter is not found within this many single-source runs, or when at a checkpoint (k runs,
#: share f) more than the share f of the vertices are still candidates: a near-round sphere
#: keeps 96 % after 40 runs; the FAUST human 2 % after 20; a closed 134K-vertex bust 38 % after
#: 40, 2 % after 200, done after ~540
MAX_PLAN_SWEEPS = 1000
PLAN_GIVE_UP = ((40, 0.6), (200, 0.1))


@dataclass
class PathPlan:
    """The path of one descriptor computation and its estimates.

    Attributes
    ----------
    path : {'dense', 'sparse', 'hybrid', 'proxy'}
    proxy_size : int or None
        K of the proxy part (hybrid, proxy).
    delta_star : float or None
        The largest scale on the sparse part (sparse, hybrid; 0.0 on a proxy path that
        considered it).
    diameter : float or None
        The exact diameter, when the plan needed it.
    exact : tuple of bool
        Per requested column: computed at full resolution.
    seconds, bytes : dict
        Estimates per part (``dense``, ``sparse``, ``proxy``).
    """

    path: str
    proxy_size: int | None = None
    delta_star: float | None = None
    diameter: float | None = None
    exact: tuple = ()
    seconds: dict = field(default_factory=dict)
    bytes: dict = field(default_factory=dict)
    plan_seconds: float = 0.0


def estimate_seconds(n_vertices: int, spec=None) -> float:
    """A rough wall-time estimate on a 2-core machine (for the "about N s" notice).

    Calibrated on this project's benchmark machine: all-pairs Dijkstra ~0.7e-7 s per pair,
    DEP ~0.2e-7 s per pair per 16 scales; HKS/WKS ~0.3 ms per vertex. ``spec``: a
    DescriptorSpec (default: DEP16).

    Examples
    --------
    >>> round(estimate_seconds(10_000), 1)
    9.0
    """
    n = float(n_vertices)
    if spec is not None and not spec.needs_geodesics:
        return 3e-4 * n
    geodesic, q = ("dijkstra", 16) if spec is None else (spec.geodesic, len(spec.scales))
    geo = {"dijkstra": 0.7e-7, "heat": 4e-7, "exact": 2e-5}[geodesic] * n * n
    return geo + 0.2e-7 * n * n * max(1.0, q / 16.0)


#: Rough costs of the proxy path beyond the descriptor on K vertices, per original vertex, on
#: the benchmark machine (bench/bench_large.py, 163,842 vertices: decimation 2.8 s,
#: interpolation 0.05 s, peak 0.58 GB of which 0.38 GB the proxy's N x N work).
PROXY_SECONDS_PER_VERTEX = 1.8e-5
PROXY_BYTES_PER_VERTEX = 1024


def sparse_capable(spec) -> bool:
    """DEP on Dijkstra geodesics: the kinds and geodesics the sparse path computes."""
    return spec.kind == "dep" and spec.geodesic == "dijkstra"


def plan_path(mesh, spec, *, exact: bool = False, proxy=None, exact_up_to: float | None = None,
              budget: int | None = None, jobs: int | None = None, progress=None,
              cancel=None) -> PathPlan:
    """The path ``compute_descriptor(mesh, spec, proxy=...)`` takes (docs/SPEC.md §5).

    ``exact``: the dense path (raises :class:`MemoryBudgetError` over the budget). ``proxy``:
    ``K`` for the proxy (all scales on it unless ``exact_up_to`` is given), ``'auto'``/None
    for the automatic choice. ``exact_up_to``: δ*, forced (0: the proxy for every scale).

    Examples
    --------
    >>> import dep_core
    >>> m = dep_core.mesh_from_arrays(*dep_core.icosphere(2))
    >>> plan_path(m, dep_core.DescriptorSpec()).path
    'dense'
    """
    from .geodesics import estimate_bytes, memory_budget
    from .proxy import DEFAULT_PROXY_SIZE, choose_proxy

    t0 = time.perf_counter()
    budget = memory_budget() if budget is None else budget
    n = mesh.n_vertices
    cols = len(spec.scales) if spec.needs_geodesics else 1
    dense = PathPlan("dense", exact=(True,) * cols,
                     seconds={"dense": estimate_seconds(n, spec)},
                     bytes={"dense": estimate_bytes(n, spec.float64) if spec.needs_geodesics
                            else 0})
    k_given = proxy if isinstance(proxy, int) and not isinstance(proxy, bool) else None
    if exact_up_to is not None:
        if exact:
            raise ParameterError("--exact and --exact-up-to exclude each other")
        if not sparse_capable(spec):
            raise ParameterError("--exact-up-to needs DEP on Dijkstra geodesics (the sparse "
                                 f"path), not {spec.kind} on {spec.geodesic}")
        k = k_given or min(DEFAULT_PROXY_SIZE, n)
        plan = _sparse_plan(mesh, spec, float(exact_up_to), k, budget, jobs, progress,
                            cancel, forced=True)
    elif exact or k_given is not None or not spec.needs_geodesics:
        k = choose_proxy(n, distance_based=spec.needs_geodesics, float64=spec.float64,
                         exact=exact, proxy=k_given, budget=budget)
        plan = dense if k is None else _proxy_plan(n, spec, k, cols)
    else:
        k = choose_proxy(n, distance_based=True, float64=spec.float64, budget=budget)
        if not sparse_capable(spec):
            plan = dense if k is None else _proxy_plan(n, spec, k, cols)
        elif k is not None:
            plan = _sparse_plan(mesh, spec, None, k, budget, jobs, progress, cancel)
        elif n >= SPARSE_MIN_VERTICES and max(spec.scales) <= SPARSE_MAX_DELTA:
            plan = _sparse_plan(mesh, spec, None, None, budget, jobs, progress, cancel)
            fast = (plan.path == "sparse" and sum(plan.seconds.values())
                    < SPARSE_SPEEDUP * dense.seconds["dense"])
            plan = plan if fast else dense
        else:
            plan = dense
    plan.plan_seconds = time.perf_counter() - t0
    return plan


def _proxy_plan(n, spec, k, cols) -> PathPlan:
    from .geodesics import estimate_bytes

    need = estimate_bytes(k, spec.float64) if spec.needs_geodesics else 0
    return PathPlan("proxy", proxy_size=k, exact=(False,) * cols, delta_star=0.0,
                    seconds={"proxy": estimate_seconds(k, spec) + PROXY_SECONDS_PER_VERTEX * n},
                    bytes={"proxy": int(need + PROXY_BYTES_PER_VERTEX * n)})


def _sparse_plan(mesh, spec, delta_star, k, budget, jobs, progress, cancel, forced=False):
    """δ* (given, or the largest scale whose balls fit ``budget``) and the estimates; the
    larger scales on a proxy of ``k`` (None: none may be left, the plan is 'sparse' or
    nothing)."""
    from .diameter import exact_diameter
    from .sparse import PAIR_BYTES, sample_balls, sparse_bytes

    n = mesh.n_vertices
    uniq = np.unique(np.asarray(spec.scales, dtype=np.float64))
    cand = uniq if delta_star is None else uniq[uniq <= delta_star]
    rep = Reporter(progress, cancel)
    diam = exact_diameter(mesh.edge_graph, jobs=jobs, progress=rep.sub(0.0, 0.7),
                          cancel=cancel, max_sweeps=None if forced else MAX_PLAN_SWEEPS,
                          give_up=() if forced else PLAN_GIVE_UP)
    if diam is None:  # too round to bound quickly: the proxy (or dense) path
        return _proxy_plan(n, spec, k, len(spec.scales)) if k is not None else PathPlan("dense")
    fit = np.zeros(len(cand), dtype=bool)
    sample = None
    if len(cand):
        per_row = budget / (n * PAIR_BYTES[spec.float64])
        cap = None if forced else min(int(2 * per_row), 8 * MAX_PAIRS_PER_VERTEX) + 1
        sample = sample_balls(mesh.edge_graph, cand, diam, max_count=cap, jobs=jobs)
        need = np.array([sparse_bytes(n, sample.mean_counts[q], q + 1, spec.float64)
                         for q in range(len(cand))])
        work = np.cumsum(sample.mean_counts)
        fit = ~sample.capped & (need <= budget) & (forced | (work <= MAX_PAIRS_PER_VERTEX))
        if forced and not fit.all():
            from .geodesics import format_size

            raise MemoryBudgetError(
                f"{mesh.name}: the geodesic balls up to δ = {cand[-1]:g} need about "
                f"{format_size(int(need[-1]))}, over the memory budget of "
                f"{format_size(budget)} (lower --exact-up-to or set DEP_MEMORY_BUDGET)")
        # the scales up to the first that does not fit
        top = int(np.argmin(fit)) if not fit.all() else len(cand)
        fit[top:] = False
    rep(1.0, "planned")
    exact_set = set(cand[fit].tolist())
    exact = tuple(s in exact_set for s in spec.scales)
    if not any(exact):
        if k is None:
            return PathPlan("dense")  # nothing fits: the caller keeps the dense path
        plan = _proxy_plan(n, spec, k, len(spec.scales))
        plan.diameter = diam
        return plan
    q = int(np.flatnonzero(fit)[-1])
    counts = sample.mean_counts[: q + 1]
    seconds = {"sparse": (DIAMETER_SWEEPS + float(counts[-1])) * n * SECONDS_PER_SETTLED
               / _cores(jobs) + SPARSE_STEPS * n * float(counts.sum()) * SECONDS_PER_PAIR_STEP}
    nbytes = {"sparse": sparse_bytes(n, counts[-1], q + 1, spec.float64)}
    rest = [s for s, e in zip(spec.scales, exact) if not e]
    if rest and k is not None:
        sub = _proxy_plan(n, replace(spec, scales=tuple(rest)), k, len(rest))
        seconds.update(sub.seconds)
        nbytes.update(sub.bytes)
    path = "hybrid" if rest else "sparse"
    if rest and k is None:
        return PathPlan("dense")
    return PathPlan(path, proxy_size=k if rest else None, delta_star=float(cand[q]),
                    diameter=diam, exact=exact, seconds=seconds, bytes=nbytes)


def _cores(jobs) -> int:
    from ._dijkstra import default_jobs

    return default_jobs() if jobs is None else max(1, int(jobs))


def sparse_descriptor(mesh, spec, plan: PathPlan, compute_descriptor, *, jobs=None, rep=None,
                      on_column=None, cancel=None):
    """(values (N, Q), timings, proxy size or None, exact (Q,) bool) on the sparse or hybrid
    path of ``plan`` (a proxy as large as the mesh is the mesh: its columns are exact too).
    ``compute_descriptor``: :func:`dep_core.core.descriptors.compute_descriptor`, for the
    larger scales on the proxy."""
    from .sparse import build_balls, dep_sparse

    rep = rep or Reporter()
    timings: dict[str, float] = {"plan": plan.plan_seconds}
    n = mesh.n_vertices
    values = np.empty((n, len(spec.scales)))
    proxy_size = None
    exact_q = [q for q, e in enumerate(plan.exact) if e]
    rest_q = [q for q, e in enumerate(plan.exact) if not e]
    scales = [spec.scales[q] for q in exact_q]
    share = 1.0 if not rest_q else 0.8
    part = rep.sub(0.0, share)
    t0 = time.perf_counter()
    balls = build_balls(mesh.edge_graph, scales, plan.diameter, float64=spec.float64,
                        jobs=jobs, progress=part.sub(0.0, 0.4), cancel=cancel)
    timings["balls"] = time.perf_counter() - t0
    timings["balls_bytes"] = balls.nbytes
    t0 = time.perf_counter()

    def exact_column(q, v):
        values[:, exact_q[q]] = v
        if on_column is not None:
            on_column(exact_q[q], v)

    dep_sparse(balls, mesh.areas, scales, spec.c, float64=spec.float64, jobs=jobs,
               progress=part.sub(0.4, 1.0), cancel=cancel, on_column=exact_column)
    timings["sparse_dep"] = time.perf_counter() - t0
    del balls
    if rest_q:
        t0 = time.perf_counter()
        rest = replace(spec, scales=tuple(spec.scales[q] for q in rest_q))

        def rest_column(q, v):
            if on_column is not None:
                on_column(rest_q[q], v)

        sub = compute_descriptor(mesh, rest, jobs=jobs, cache=None, proxy=plan.proxy_size,
                                 progress=rep.sub(share, 1.0), cancel=cancel,
                                 on_column=rest_column)
        values[:, rest_q] = sub.values
        proxy_size = sub.proxy_size
        timings.update({f"proxy_{k}": v for k, v in sub.timings.items()})
        timings["proxy_part"] = time.perf_counter() - t0
    exact = np.asarray(plan.exact, dtype=bool) | (proxy_size is None)
    return values, timings, proxy_size, exact

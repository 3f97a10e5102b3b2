"""The raw descriptors of one shape, each computed once (docs/SPEC.md §8.4).

The descriptors named in :data:`~dep_core.evaluation.protocol.RAW` are read from the cache when
they are there. The missing distance-based ones (DEP and its ablations) share one geodesic
computation, handed to :func:`~dep_core.core.descriptors.compute_descriptor` as ``distances``
and ``diameter`` (the same call ``dep compute`` makes, so the values and the cache entries they
are stored under are the same); the matrix is returned so that, when the shape is a target, it
also serves the geodesic errors. HKS and WKS share one eigensolve.
"""
from __future__ import annotations

import time
from collections.abc import Iterable

import numpy as np

from .protocol import raw_spec
from .timing import Timer


def cached_values(cache, mesh, spec) -> np.ndarray | None:
    """The cached values of ``spec`` on ``mesh`` (None if absent or of the wrong shape), looked
    up as :func:`~dep_core.core.descriptors.compute_descriptor` does."""
    from ..core.descriptors import cache_key

    if cache is None:
        return None
    hit = cache.get(cache_key(mesh, spec))
    if hit is not None and hit.shape == (mesh.n_vertices, len(spec.column_names())):
        return hit
    return None


def shape_descriptors(mesh, names: Iterable[str], cache=None, jobs: int | None = None,
                      timer: Timer | None = None, geodesic: str = "dijkstra"
                      ) -> tuple[dict, np.ndarray | None]:
    """Raw descriptors of one mesh by name, computed once, from the cache if there.

    Parameters
    ----------
    mesh : Mesh
    names : raw descriptor names (:data:`~dep_core.evaluation.protocol.RAW`)
    cache : DescriptorCache or None
    jobs : int, optional
    timer : Timer, optional
        Receives the time of each stage.
    geodesic : {'dijkstra', 'heat', 'exact'}
        The geodesics of the distance-based descriptors.

    Returns
    -------
    values : dict name -> (N, D) float64
    geodesics : (N, N) array or None
        The all-pairs distances if they had to be computed (for the geodesic errors).
    """
    timer = timer or Timer()
    values: dict = {}
    distance_missing, spectral_missing = [], []
    for name in names:
        spec = raw_spec(name, geodesic)
        t0 = time.perf_counter()
        hit = cached_values(cache, mesh, spec)
        if hit is not None:
            values[name] = hit
            timer.add("cache reads", time.perf_counter() - t0)
        elif spec.needs_geodesics:
            distance_missing.append((name, spec))
        else:
            spectral_missing.append((name, spec))
    geodesics = None
    if distance_missing:
        geodesics = _distance_descriptors(mesh, distance_missing, values, cache, jobs, timer)
    if spectral_missing:
        _spectral_descriptors(mesh, spectral_missing, values, cache, timer)
    return {name: values[name] for name in names}, geodesics


def _distance_descriptors(mesh, missing, values, cache, jobs, timer) -> np.ndarray:
    """Compute the geodesics once and every missing distance-based descriptor from them (the
    specs of :data:`~dep_core.evaluation.protocol.RAW` share the method and the precision)."""
    from ..core.descriptors import compute_descriptor
    from ..core.geodesics import geodesic_distances

    spec0 = missing[0][1]
    t0 = time.perf_counter()
    distances, diameter = geodesic_distances(mesh, spec0.geodesic, float64=spec0.float64,
                                             jobs=jobs, return_diameter=True)
    timer.add("geodesics (descriptors)", time.perf_counter() - t0)
    for name, spec in missing:
        res = compute_descriptor(mesh, spec, distances=distances, diameter=diameter, jobs=jobs,
                                 cache=cache)
        values[name] = res.values
        timer.add(f"descriptor {name}", res.timings.get("descriptor", 0.0))
    return distances


def _spectral_descriptors(mesh, missing, values, cache, timer) -> None:
    """HKS / WKS from one eigensolve (the one :func:`compute_descriptor` would make)."""
    from ..core import spectral
    from ..core.descriptors import cache_key

    spec0 = missing[0][1]
    t0 = time.perf_counter()
    evals, evecs = spectral.eigenpairs(mesh, spec0.eigs)
    timer.add("eigenpairs (HKS/WKS)", time.perf_counter() - t0)
    for name, spec in missing:
        t0 = time.perf_counter()
        fn = spectral.hks if spec.kind == "hks" else spectral.wks
        values[name] = fn(mesh, n=spec.dim, k=spec.eigs, evals=evals, evecs=evecs)
        timer.add(f"descriptor {name}", time.perf_counter() - t0)
        if cache is not None:
            cache.put(cache_key(mesh, spec), values[name])

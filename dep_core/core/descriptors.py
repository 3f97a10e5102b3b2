"""One entry point for every per-vertex descriptor: DEP, its ablations, HKS and WKS.

:func:`compute_descriptor` is the function the command line and the viewer both call, so their
outputs agree. A :class:`DescriptorSpec` names the descriptor and all its parameters; it is also
the cache key and the provenance written next to exported files.
"""
from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import asdict, dataclass, field
from typing import TYPE_CHECKING

import numpy as np

from . import dep as _dep
from .errors import ParameterError
from .mesh import Mesh
from .paths import estimate_seconds as estimate_seconds  # dep_core.estimate_seconds (the .pyi)
from .progress import CancelCheck, ProgressCallback, Reporter

if TYPE_CHECKING:
    from .paths import PathPlan
    from .proxy import Proxy

#: DEP and its ablations (need geodesics) and the spectral baselines.
DISTANCE_KINDS = ("dep", "onestep", "agd", "d")
SPECTRAL_KINDS = ("hks", "wks")
KINDS = DISTANCE_KINDS + SPECTRAL_KINDS


@dataclass(frozen=True)
class DescriptorSpec:
    """What to compute. Defaults are the paper's DEP16 (docs/SPEC.md §1).

    Parameters
    ----------
    kind : {'dep', 'onestep', 'agd', 'd', 'hks', 'wks'}
    scales : sequence of float
        δ values in (0, 1] for the distance-based kinds.
    c : float
        Regularisation, r = c / ρ(A), in (0, 1).
    geodesic : {'dijkstra', 'heat', 'exact'}
    dim : int
        Number of HKS/WKS dimensions.
    eigs : int
        Laplace–Beltrami eigenpairs for HKS/WKS.
    float64 : bool
        Distances and solver in float64 (reaches 1e-8 of the dense reference).
    """

    kind: str = "dep"
    scales: tuple[float, ...] = _dep.PAPER_SCALES
    c: float = _dep.DEFAULT_C
    geodesic: str = "dijkstra"
    dim: int = 100
    eigs: int = 100
    float64: bool = False

    def __post_init__(self):
        if self.kind not in KINDS:
            raise ParameterError(f"unknown descriptor {self.kind!r}; choose one of {KINDS}")
        object.__setattr__(self, "scales", _dep.validate_scales(self.scales))
        object.__setattr__(self, "c", _dep.validate_c(self.c))
        from .geodesics import METHODS

        if self.geodesic not in METHODS:
            raise ParameterError(f"unknown geodesic method {self.geodesic!r}; "
                                 f"choose one of {METHODS}")
        if int(self.dim) < 1 or int(self.eigs) < 2:
            raise ParameterError("dim must be >= 1 and eigs >= 2")
        object.__setattr__(self, "dim", int(self.dim))
        object.__setattr__(self, "eigs", int(self.eigs))

    @property
    def needs_geodesics(self) -> bool:
        return self.kind in DISTANCE_KINDS

    def column_names(self) -> list[str]:
        """CSV column names of the descriptor dimensions (docs/SPEC.md §5)."""
        if self.kind in SPECTRAL_KINDS:
            return [f"{self.kind}_{i}" for i in range(self.dim)]
        return [f"{self.kind}_{s:g}" for s in self.scales]

    def to_dict(self) -> dict:
        """The parameters that matter for this kind (JSON provenance and cache key)."""
        d = asdict(self)
        d["scales"] = list(self.scales)
        if self.kind in SPECTRAL_KINDS:
            for k in ("scales", "c", "geodesic"):
                d.pop(k)
        else:
            d.pop("dim")
            d.pop("eigs")
            if self.kind != "dep":
                d.pop("c")
        return d


@dataclass
class DescriptorResult:
    """Values ``(N, D)`` float64 with their column names and how they were made.

    ``scales`` is the scale of each column, ``(D,)``: δ for the DEP family (``spec.scales``),
    the time ``t_j`` for HKS and the energy ``e_j`` (in log λ) for WKS (docs/SPEC.md §2, on
    the mesh scaled to unit area); ``None`` when it is not known (a spectral descriptor served
    by a cache entry written before the scales were stored).

    ``path`` is how the values were computed (docs/SPEC.md §5: ``'dense'``, ``'sparse'``,
    ``'hybrid'`` or ``'proxy'``); ``exact_columns`` ``(D,)`` bool says which columns are at
    full resolution (the others interpolated from a proxy of ``proxy_size`` vertices);
    ``delta_star`` the largest scale computed exactly on the sparse path (None: not used).
    """

    values: np.ndarray
    columns: list[str]
    spec: DescriptorSpec
    timings: dict[str, float] = field(default_factory=dict)
    from_cache: bool = False
    proxy_size: int | None = None
    scales: np.ndarray | None = None
    path: str = "dense"
    exact_columns: np.ndarray | None = None
    delta_star: float | None = None

    def __post_init__(self):
        if self.exact_columns is None:
            exact = self.proxy_size is None
            self.exact_columns = np.full(len(self.columns), exact, dtype=bool)
            if not exact and self.path == "dense":
                self.path = "proxy"
        self.exact_columns = np.asarray(self.exact_columns, dtype=bool)


ColumnCallback = Callable[[int, np.ndarray], None]
#: ``on_distances(distances, diameter)``: the N x N geodesic distances a descriptor was computed
#: from, for a caller that reuses them before they are dropped.
DistancesCallback = Callable[[np.ndarray, float | None], None]


def compute_descriptor(mesh: Mesh, spec: DescriptorSpec = DescriptorSpec(), *,
                       distances: np.ndarray | None = None,
                       diameter: float | None = None,
                       jobs: int | None = None,
                       cache=None,
                       cache_geodesics: bool = False,
                       progress: ProgressCallback | None = None,
                       cancel: CancelCheck | None = None,
                       on_column: ColumnCallback | None = None,
                       on_distances: DistancesCallback | None = None,
                       proxy: int | str | Proxy | None = None,
                       exact_up_to: float | None = None,
                       plan: PathPlan | None = None,
                       spectrum: tuple[np.ndarray, np.ndarray] | None = None
                       ) -> DescriptorResult:
    """Compute a descriptor for every vertex of ``mesh``.

    Parameters
    ----------
    mesh : Mesh
    spec : DescriptorSpec
    distances : (N, N) array, optional
        Precomputed raw geodesic distances (skips the geodesic stage), those of
        ``spec.geodesic`` (float32 DEP recomputes in float64, by Dijkstra, the few entries that
        equal a ball threshold in float32, and uses those that round to the given ones).
    diameter : float, optional
        Their largest finite entry in float64, as ``geodesic_distances(...,
        return_diameter=True)`` gives it (else taken from ``distances`` in their precision).
    jobs : int, optional
        Worker threads (default: all cores).
    cache : DescriptorCache or None
        Where to look up and store results; ``None`` disables caching.
    cache_geodesics : bool
        Also keep the N x N distances in ``cache`` (off by default: they are large), so other
        distance-based descriptors of the same mesh skip the geodesic stage.
    progress : callable, optional
        ``progress(fraction, stage)``.
    cancel : callable, optional
        ``cancel() -> bool``; True stops the work with :class:`dep_core.Cancelled`.
    on_column : callable, optional
        ``on_column(q, values)`` as soon as column ``q`` is final (scale by scale).
    on_distances : callable, optional
        ``on_distances(distances, diameter)`` once the mesh's full N x N geodesic distances
        are in hand (computed, read from the cache or given; not on the sparse, hybrid or proxy
        paths, nor for a cached descriptor), so that a caller can reuse them, e.g. for the DEP
        operator of a functional map (:func:`dep_core.correspondence_basis`), without
        computing them again.
    proxy : int, 'auto', Proxy or None
        ``None`` (default): the exact path. ``K``: compute on a proxy of about K vertices and
        interpolate to every vertex (the exact path if K >= N). ``'auto'``: the exact path if its
        N x N work fits the memory budget, a proxy otherwise (docs/SPEC.md §5,
        :func:`dep_core.core.proxy.choose_proxy`). A :class:`dep_core.core.proxy.Proxy` built from this
        mesh is used as it is. ``result.proxy_size`` is the proxy's vertex count (None: exact).
        With ``'auto'`` DEP over the budget takes the hybrid path (the scales whose geodesic
        balls fit the budget exact, the others on the proxy) and, under it, the sparse path
        when that is measured to be faster (docs/SPEC.md §5; :func:`dep_core.core.paths.plan_path`).
    exact_up_to : float, optional
        δ*: the scales δ <= δ* exact on the sparse path, the others on a proxy (of ``proxy``
        vertices if an int, else the default size); 0 puts every scale on the proxy.
    plan : PathPlan, optional
        A plan from :func:`dep_core.core.paths.plan_path` for this mesh and spec (then
        ``proxy`` only supplies a prebuilt Proxy for a proxy plan).
    spectrum : (evals, evecs), optional
        HKS / WKS: at least ``spec.eigs`` unit-area eigenpairs of this mesh
        (:func:`dep_core.core.spectral.eigenpairs`, e.g. a functional map's basis), whose first
        ``spec.eigs`` are used instead of solving for them. The result is neither read from nor
        written to ``cache``: its last bits are those of that spectrum (a larger solve's first
        pairs differ from a smaller one's by rounding), not of the spec alone.

    Returns
    -------
    DescriptorResult

    Examples
    --------
    >>> import dep_core
    >>> mesh = dep_core.load_mesh("resources/demo_a.ply")          # doctest: +SKIP
    >>> res = dep_core.compute_descriptor(mesh)                    # doctest: +SKIP
    >>> res.values.shape, res.columns[0]                           # doctest: +SKIP
    ((2562, 16), 'dep_0.01')
    """
    rep = Reporter(progress, cancel)
    if plan is None and distances is None and (proxy == "auto" or exact_up_to is not None):
        plan = cached_plan(mesh, spec, cache, proxy=None if isinstance(proxy, str) else proxy,
                           exact_up_to=exact_up_to, jobs=jobs, progress=rep.sub(0.0, 0.02),
                           cancel=cancel)
    if plan is not None:
        if plan.path in ("sparse", "hybrid"):
            return _sparse_result(mesh, spec, plan, jobs, cache, rep, cancel, on_column)
        from .proxy import Proxy

        if not (plan.path == "proxy" and isinstance(proxy, Proxy)):
            proxy = plan.proxy_size if plan.path == "proxy" else None
    k, built = _resolve_proxy(mesh, spec, proxy)
    if k is not None:
        if distances is not None:
            raise ParameterError(f"{mesh.name}: precomputed distances and a proxy exclude "
                                 "each other")
        return _proxy_descriptor(mesh, spec, k, built, jobs, cache, rep, cancel, on_column)
    if spectrum is not None:
        if spec.needs_geodesics:
            raise ParameterError(f"{mesh.name}: a spectrum serves HKS and WKS only, not "
                                 f"{spec.kind.upper()}")
        cache = None   # the bits belong to the given spectrum (see the docstring)
    key = None
    if cache is not None:
        key = cache_key(mesh, spec)
        hit = cache.get(key)
        if hit is not None and hit.shape == (mesh.n_vertices, len(spec.column_names())):
            rep(1.0, "cached")
            if on_column is not None:
                for q in range(hit.shape[1]):
                    on_column(q, hit[:, q])
            return DescriptorResult(hit, spec.column_names(), spec, {}, from_cache=True,
                                    scales=_cached_scales(spec, cache, key))
    timings: dict[str, float] = {}
    if spec.needs_geodesics:
        if distances is None and cache is not None and cache_geodesics:
            distances, diameter = _cached_geodesics(mesh, spec, cache, jobs, rep.sub(0.0, 0.6),
                                                    timings)
        values = _distance_descriptor(mesh, spec, distances, diameter, jobs, rep, on_column,
                                      timings, on_distances)
        scales = _known_scales(spec)
    else:
        t0 = time.perf_counter()
        from . import spectral

        if spectrum is None:
            rep(0.0, f"{spec.kind.upper()} eigenpairs")
            evals, evecs = spectral.eigenpairs(mesh, spec.eigs)
        else:
            evals, evecs = spectral._spectrum(mesh, spec.eigs, True, *spectrum)
            if evals.size < spec.eigs:
                raise ParameterError(f"{mesh.name}: {spec.kind.upper()} needs {spec.eigs} "
                                     f"eigenpairs, the spectrum given has {evals.size}")
        if spec.kind == "hks":
            values = spectral.hks(mesh, n=spec.dim, k=spec.eigs, evals=evals, evecs=evecs)
            scales = spectral.hks_times(evals, spec.dim)
        else:
            values = spectral.wks(mesh, n=spec.dim, k=spec.eigs, evals=evals, evecs=evecs)
            scales = spectral.wks_energies(evals, spec.dim)[0]
        rep.check()
        timings["spectral"] = time.perf_counter() - t0
        if on_column is not None:
            for q in range(values.shape[1]):
                on_column(q, values[:, q])
    rep(1.0, "done")
    if cache is not None:
        cache.put(key, values)
        _store_scales(spec, cache, key, scales)
    return DescriptorResult(values, spec.column_names(), spec, timings, scales=scales)


def _known_scales(spec: DescriptorSpec) -> np.ndarray | None:
    """The DEP family's column scales (its δ); the spectral kinds' depend on the spectrum."""
    return None if spec.kind in SPECTRAL_KINDS else np.asarray(spec.scales, dtype=np.float64)


def _store_scales(spec: DescriptorSpec, cache, key, scales: np.ndarray | None) -> None:
    """A spectral descriptor's times or energies, beside its values in the cache."""
    if spec.kind in SPECTRAL_KINDS and scales is not None:
        cache.put_array("scales", key, np.asarray(scales, dtype=np.float64))


def _cached_scales(spec: DescriptorSpec, cache, key) -> np.ndarray | None:
    """The column scales of a cache hit (None: an entry stored without them)."""
    if spec.kind not in SPECTRAL_KINDS:
        return _known_scales(spec)
    scales = cache.get_array("scales", key)
    return scales if scales is not None and scales.shape == (spec.dim,) else None


def warm_up(float64: bool = False, spectral: bool = True) -> float:
    """Load (or, after an install, compile) every numba kernel and the eigensolver once.

    Numba's compiled code is cached on disk, but the first call in each process still loads
    it while holding the GIL (0.1–0.25 s per kernel); the viewer calls this at start-up so
    those pauses do not fall in the middle of a computation. Returns the seconds it took.

    Examples
    --------
    >>> warm_up(spectral=False) >= 0.0
    True
    """
    from .mesh import icosphere, mesh_from_arrays

    t0 = time.perf_counter()
    v, f = icosphere(2)
    mesh = mesh_from_arrays(v * np.array([1.0, 1.2, 0.9]), f, name="warm-up")
    specs = [DescriptorSpec()] + ([DescriptorSpec(float64=True)] if float64 else [])
    specs += [DescriptorSpec(kind="onestep")]
    if spectral:
        specs.append(DescriptorSpec(kind="hks", dim=4, eigs=8))
    for spec in specs:
        compute_descriptor(mesh, spec, cache=None)
    return time.perf_counter() - t0


#: The numerics version of the float32 DEP values, in their cache key only: bump it when a
#: change alters those values within a package version, so the cache never serves the old
#: ones (other kinds, and DEP in float64, keep their keys and entries). Absent (= 1): before
#: issue 10 item 7. 2: the float32 balls are exactly the float64 ones (pairs at a threshold
#: settled by their float64 distances), and the dense products sum in float64 across blocks.
#: 3: ρ certified by a Collatz–Wielandt bracket (issue 18 item 5): a scale whose two largest
#: eigenvalues nearly tie gets the largest (values elsewhere unchanged, bit for bit).
DEP_FLOAT32_NUMERICS = 3


def cache_key(mesh: Mesh, spec: DescriptorSpec, mode: str = "exact") -> dict:
    """The cache key: mesh content, parameters, mode (``'exact'`` or ``'proxy-K'``), version
    (and, for float32 DEP, :data:`DEP_FLOAT32_NUMERICS`)."""
    from .._version import __version__

    key = {"mesh": mesh.content_hash(), "spec": spec.to_dict(), "mode": mode,
           "version": __version__}
    if spec.kind == "dep" and not spec.float64:
        key["numerics"] = DEP_FLOAT32_NUMERICS
    return key


def _resolve_proxy(mesh: Mesh, spec: DescriptorSpec, proxy) -> tuple[int | None, object]:
    """(K or None for exact, a prebuilt Proxy or None) from the ``proxy`` argument."""
    from .proxy import Proxy, choose_proxy

    if proxy is None:
        return None, None
    if isinstance(proxy, Proxy):
        if proxy.corners.shape[0] != mesh.n_vertices:
            raise ParameterError(f"{mesh.name}: the proxy given was built for another mesh")
        return (None, None) if proxy.target >= mesh.n_vertices else (proxy.target, proxy)
    if isinstance(proxy, str):
        if proxy != "auto":
            raise ParameterError(f"proxy must be an int, 'auto' or None, got {proxy!r}")
        return choose_proxy(mesh.n_vertices, distance_based=spec.needs_geodesics,
                            float64=spec.float64), None
    k = int(proxy)
    if k < 4:
        raise ParameterError(f"{mesh.name}: a proxy needs at least 4 vertices, got {k}")
    return (k if k < mesh.n_vertices else None), None


def _proxy_descriptor(mesh, spec, k, built, jobs, cache, rep, cancel, on_column) -> DescriptorResult:
    """The descriptor computed on a proxy of about ``k`` vertices, carried to every vertex."""
    from .proxy import build_proxy

    columns = spec.column_names()
    key = cache_key(mesh, spec, mode=f"proxy-{k}") if cache is not None else None
    if cache is not None:
        hit = cache.get(key)
        size = cache.get_array("proxy_size", key)
        if (hit is not None and hit.shape == (mesh.n_vertices, len(columns))
                and size is not None and size.shape == (1,)):
            rep(1.0, "cached")
            if on_column is not None:
                for q in range(hit.shape[1]):
                    on_column(q, hit[:, q])
            return DescriptorResult(hit, columns, spec, {}, from_cache=True,
                                    proxy_size=int(size[0]),
                                    scales=_cached_scales(spec, cache, key))
    timings: dict[str, float] = {}
    px = built if built is not None else build_proxy(mesh, k, progress=rep.sub(0.0, 0.1))
    timings["proxy"] = px.seconds
    carried = None if on_column is None else (lambda q, v: on_column(q, px.carry(v)))
    sub = compute_descriptor(px.mesh, spec, jobs=jobs, cache=None, progress=rep.sub(0.1, 0.98),
                             cancel=cancel, on_column=carried)
    timings.update(sub.timings)
    t0 = time.perf_counter()
    values = px.carry(sub.values)
    timings["interpolation"] = time.perf_counter() - t0
    rep(1.0, "done")
    if cache is not None:
        cache.put(key, values)
        cache.put_array("proxy_size", key, np.array([px.size], dtype=np.int64))
        _store_scales(spec, cache, key, sub.scales)
    return DescriptorResult(values, columns, spec, timings, proxy_size=px.size,
                            scales=sub.scales)


_PATHS = ("dense", "sparse", "hybrid", "proxy")


def cached_plan(mesh: Mesh, spec: DescriptorSpec, cache=None, *, exact: bool = False,
                proxy=None, exact_up_to: float | None = None, jobs: int | None = None,
                progress=None, cancel=None) -> PathPlan:
    """:func:`dep_core.core.paths.plan_path`, its decision kept in ``cache`` (the diameter and
    the ball sample of a large mesh cost seconds; a cache hit should not; plans that needed no
    diameter are not stored): keyed by the mesh,
    the parameters, the options, the memory budget and the version. A plan from the cache has
    no time or memory estimates (``seconds``, ``bytes`` empty)."""
    from .._version import __version__
    from .geodesics import memory_budget
    from .paths import PathPlan, plan_path

    key = {"mesh": mesh.content_hash(), "spec": spec.to_dict(), "budget": memory_budget(),
           "options": [bool(exact), proxy if isinstance(proxy, int) else None, exact_up_to],
           "version": __version__}
    hit = cache.get_array("plan", key) if cache is not None else None
    if hit is not None and hit.shape == (4,) and 0 <= int(hit[0]) < len(_PATHS):
        path = _PATHS[int(hit[0])]
        star = None if hit[1] < 0 else float(hit[1])
        exact_cols = {"dense": (True,) * len(spec.scales), "proxy": (False,) * len(spec.scales)}
        cols = exact_cols.get(path) or tuple(s <= star for s in spec.scales)
        return PathPlan(path, proxy_size=None if hit[3] < 0 else int(hit[3]), delta_star=star,
                        diameter=None if hit[2] < 0 else float(hit[2]), exact=cols)
    plan = plan_path(mesh, spec, exact=exact, proxy=proxy, exact_up_to=exact_up_to, jobs=jobs,
                     progress=progress, cancel=cancel)
    if cache is not None and plan.diameter is not None:  # only plans that cost something
        code = [_PATHS.index(plan.path),
                -1.0 if plan.delta_star is None else plan.delta_star,
                -1.0 if plan.diameter is None else plan.diameter,
                -1.0 if plan.proxy_size is None else plan.proxy_size]
        cache.put_array("plan", key, np.array(code, dtype=np.float64))
    return plan


def _sparse_result(mesh, spec, plan, jobs, cache, rep, cancel, on_column) -> DescriptorResult:
    """The sparse or hybrid path of ``plan`` (:func:`dep_core.core.paths.sparse_descriptor`),
    cached under its own mode (its values are not the dense path's bit for bit)."""
    from .paths import sparse_descriptor

    columns = spec.column_names()
    mode = f"{plan.path}-{plan.delta_star!r}" + (
        f"-proxy-{plan.proxy_size}" if plan.path == "hybrid" else "")
    key = cache_key(mesh, spec, mode=mode) if cache is not None else None
    exact = np.asarray(plan.exact, dtype=bool)
    proxy_size = None
    if cache is not None:
        hit = cache.get(key)
        size = cache.get_array("proxy_size", key)
        if hit is not None and hit.shape == (mesh.n_vertices, len(columns)):
            rep(1.0, "cached")
            if on_column is not None:
                for q in range(hit.shape[1]):
                    on_column(q, hit[:, q])
            if size is not None and size.shape == (1,):
                proxy_size = int(size[0]) if size[0] > 0 else None
            flags = cache.get_array("exact_columns", key)
            if flags is not None and flags.shape == exact.shape:
                exact = flags.astype(bool)
            return DescriptorResult(hit, columns, spec, {}, from_cache=True,
                                    proxy_size=proxy_size, scales=_known_scales(spec),
                                    path=plan.path, exact_columns=exact,
                                    delta_star=plan.delta_star)
    values, timings, proxy_size, exact = sparse_descriptor(
        mesh, spec, plan, compute_descriptor, jobs=jobs, rep=rep, on_column=on_column,
        cancel=cancel)
    rep(1.0, "done")
    if cache is not None:
        cache.put(key, values)
        cache.put_array("proxy_size", key, np.array([proxy_size or 0], dtype=np.int64))
        cache.put_array("exact_columns", key, exact.astype(np.int64))
    return DescriptorResult(values, columns, spec, timings, proxy_size=proxy_size,
                            scales=_known_scales(spec), path=plan.path, exact_columns=exact,
                            delta_star=plan.delta_star)


def _cached_geodesics(mesh, spec, cache, jobs, rep, timings):
    from .._version import __version__
    from .geodesics import geodesic_distances

    key = {"mesh": mesh.content_hash(), "geodesic": spec.geodesic, "float64": spec.float64,
           "version": __version__}
    hit = cache.get_array("geodesics", key, mmap=True)
    diam = cache.get_array("diameter", key)  # float64, exact: float32 storage would round it
    if (hit is not None and hit.shape == (mesh.n_vertices, mesh.n_vertices)
            and diam is not None and diam.shape == (1,)):
        return hit, float(diam[0])
    t0 = time.perf_counter()
    g, d = geodesic_distances(mesh, spec.geodesic, float64=spec.float64, jobs=jobs,
                              progress=rep, return_diameter=True)
    timings["geodesics"] = time.perf_counter() - t0
    cache.put_array("geodesics", key, g)
    cache.put_array("diameter", key, np.array([d]))
    return g, d


def _distance_descriptor(mesh, spec, distances, diameter, jobs, rep, on_column, timings,
                         on_distances=None):
    from .geodesics import exact_distances, geodesic_distances

    if distances is None:
        t0 = time.perf_counter()
        distances, diameter = geodesic_distances(mesh, spec.geodesic, float64=spec.float64,
                                                 jobs=jobs, progress=rep.sub(0.0, 0.6),
                                                 return_diameter=True)
        timings["geodesics"] = time.perf_counter() - t0
    if on_distances is not None:
        on_distances(distances, diameter)
    t0 = time.perf_counter()
    sub = rep.sub(0.6, 1.0)
    if spec.kind == "dep":
        # the distances are spec.geodesic's for this mesh (the cache key says so): their
        # float64 values settle the pairs at exactly a ball threshold in float32
        exact = None if spec.float64 else exact_distances(mesh, spec.geodesic, jobs)
        values = _dep.dep_descriptor(distances, mesh.areas, spec.scales, spec.c,
                                     diameter=diameter, float64=spec.float64, jobs=jobs,
                                     progress=sub, on_column=on_column,
                                     exact_distances=exact)
    else:
        fn = {"onestep": _dep.one_step, "agd": _dep.agd, "d": _dep.raw_d}[spec.kind]
        values = fn(distances, mesh.areas, spec.scales, progress=sub, diameter=diameter)
        if on_column is not None:
            for q in range(values.shape[1]):
                on_column(q, values[:, q])
    timings["descriptor"] = time.perf_counter() - t0
    return values

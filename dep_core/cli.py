"""The ``dep`` command line (docs/SPEC.md §5): thin — parse, call the library, print.

Exit status: 0 success; 2 bad input or bad usage (one line on stderr naming the file and the
problem, no traceback, no output file); 130 interrupted (Ctrl-C; no partial file: every write
is atomic). Heavy imports happen after parsing, so ``dep --help`` and bad usage answer at once.
"""
from __future__ import annotations

import argparse
import dataclasses
import importlib
import json
import os
import sys
import time
from collections.abc import Sequence
from pathlib import Path

from .batch.arguments import add_engine_options, nonnegative_int, positive_int

PROG = "dep"
OUTPUT_FORMATS = (".csv", ".npz", ".ply")
#: The library's descriptor kinds, geodesic methods and batch formats, written here too so
#: that parsing imports no numerics (tests/test_cli.py checks that they are the library's).
KINDS = ("dep", "onestep", "agd", "d", "hks", "wks")
GEODESICS = ("dijkstra", "heat", "exact")
BATCH_FORMATS = ("csv", "npz")


class UsageError(Exception):
    """Bad usage found after parsing (reported like argparse's, on one line)."""


class _Parser(argparse.ArgumentParser):
    def error(self, message: str):  # one line on stderr, exit 2
        raise UsageError(message)


def _scales_arg(text: str) -> tuple[float, ...]:
    try:
        out = tuple(float(t) for t in text.split(",") if t.strip())
    except ValueError:
        raise argparse.ArgumentTypeError(f"cannot read scales from {text!r} "
                                         "(expected e.g. 0.01,0.05,1)") from None
    if not out:
        raise argparse.ArgumentTypeError("no scales given")
    return out


class FieldDefault:
    """An option's default that is a field default of a library dataclass (each default is
    written once, there). It is looked up only when needed — for the help text (``%(default)s``)
    or after parsing (:func:`resolve_defaults`) — so ``dep --help`` imports nothing heavy.

    Examples
    --------
    >>> str(FieldDefault("core.descriptors.DescriptorSpec", "eigs"))
    '100'
    """

    def __init__(self, owner: str, name: str):
        self.owner, self.name = owner, name

    @property
    def value(self):
        module, _, cls = self.owner.rpartition(".")
        klass = getattr(importlib.import_module(f".{module}", __package__), cls)
        return {f.name: f.default for f in dataclasses.fields(klass)}[self.name]

    def __str__(self) -> str:
        return str(self.value)


_SPEC = "core.descriptors.DescriptorSpec"
_BATCH = "batch.run.BatchOptions"


def resolve_defaults(args: argparse.Namespace) -> argparse.Namespace:
    """Replace every :class:`FieldDefault` left in ``args`` (an option not given) by its value."""
    for key, value in vars(args).items():
        if isinstance(value, FieldDefault):
            setattr(args, key, value.value)
    return args


def _delta_star_arg(text: str) -> float:
    try:
        v = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a scale in [0, 1], got {text!r}") from None
    if not 0.0 <= v <= 1.0:
        raise argparse.ArgumentTypeError(f"expected a scale in [0, 1], got {text!r}")
    return v


def _kinds_arg(text: str) -> tuple[str, ...]:
    kinds = tuple(k.strip() for k in text.split(",") if k.strip())
    bad = [k for k in kinds if k not in KINDS]
    if bad or not kinds:
        raise argparse.ArgumentTypeError(f"unknown descriptor {','.join(bad) or text!r}; "
                                         f"choose from {', '.join(KINDS)}")
    if len(set(kinds)) != len(kinds):
        raise argparse.ArgumentTypeError(f"a descriptor is named twice in {text!r}")
    return kinds


def _add_compute_options(p: argparse.ArgumentParser, descriptors: Sequence[str],
                         several: bool = False, hybrid: bool = True) -> None:
    if several:
        p.add_argument("--descriptor", type=_kinds_arg, default=FieldDefault(_SPEC, "kind"),
                       metavar="KIND[,KIND...]",
                       help=f"descriptors to compute, comma-separated ({', '.join(descriptors)}; "
                       "default: %(default)s); the DEP family of one mesh shares its geodesics")
    else:
        p.add_argument("--descriptor", choices=descriptors, default=None,
                       help="which descriptor (default: dep; for match --method fmap, WKS and "
                       "DEP side by side)")
    sc = p.add_mutually_exclusive_group()
    sc.add_argument("--scales", type=_scales_arg, metavar="D1,D2,...",
                    help="scales δ in (0, 1] (default: the 16 of the paper's Fig. 3)")
    sc.add_argument("--num-scales", type=positive_int, metavar="Q",
                    help="δ_k = k/Q, k = 1..Q (Q = 100 gives DEP100)")
    p.add_argument("--c", type=float, default=FieldDefault(_SPEC, "c"),
                   help="regularisation c in (0, 1) (default: %(default)s)")
    p.add_argument("--geodesic", choices=GEODESICS,
                   default=FieldDefault(_SPEC, "geodesic"),
                   help="geodesic distances: dijkstra on the edge graph, the heat method, or "
                   "exact (default: %(default)s)")
    p.add_argument("--dim", type=positive_int, default=FieldDefault(_SPEC, "dim"),
                   help="HKS/WKS dimensions (default: %(default)s)")
    p.add_argument("--eigs", type=positive_int, default=FieldDefault(_SPEC, "eigs"),
                   help="Laplace-Beltrami eigenpairs for HKS/WKS (default: %(default)s)")
    p.add_argument("--jobs", type=positive_int, default=None,
                   help="worker threads (default: all cores)")
    px = p.add_mutually_exclusive_group()
    px.add_argument("--exact", action="store_true",
                    help="always the exact N x N path (never a proxy)")
    px.add_argument("--proxy", type=positive_int, metavar="K",
                    help="compute on a proxy of K vertices")
    if hybrid:
        p.add_argument("--exact-up-to", type=_delta_star_arg, default=None, metavar="DELTA",
                       help="DEP: the scales δ <= DELTA exact at full resolution (sparse "
                       "geodesic balls), the larger ones on the proxy; 0 puts every scale on "
                       "the proxy (default over the memory budget: the largest DELTA whose "
                       "balls fit it)")
    p.add_argument("--no-cache", action="store_true", help="neither read nor write the cache")
    p.add_argument("--cache-geodesics", action="store_true",
                   help="also cache the N x N geodesic distances (large; off by default)")
    p.add_argument("--float64", action="store_true",
                   help="float64 distances and products (1e-8 of the dense reference)")


def build_parser() -> argparse.ArgumentParser:
    from ._version import __version__
    from .io.formats import extensions

    parser = _Parser(prog=PROG, description="DEP shape descriptors (Melzi et al. 2018): "
                     "compute, match, inspect. Mesh files: " + " ".join(extensions()) + ".")
    parser.add_argument("--version", action="version", version=f"{PROG} {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=_Parser)
    kinds = KINDS

    from .io.formats import describe

    mesh_help = f"a mesh file: {describe()}; the format is read from the content"
    p = sub.add_parser("compute", help="per-vertex descriptors of a mesh",
                       description=f"Per-vertex descriptors of a mesh. Meshes: {describe()}.")
    p.add_argument("mesh", metavar="MESH", help=mesh_help)
    p.add_argument("-o", "--output", required=True, metavar="OUT",
                   help="output file: .csv, .npz or .ply (a .json with provenance beside it)")
    _add_compute_options(p, kinds)
    p.set_defaults(func=cmd_compute)

    p = sub.add_parser("match", help="nearest-neighbour correspondence A -> B")
    p.add_argument("a", metavar="A", help="mesh (any format of `dep compute`), or .npz made by "
                   "`dep compute`")
    p.add_argument("b", metavar="B", help="mesh (any format of `dep compute`), or .npz made by "
                   "`dep compute`")
    p.add_argument("-o", "--output", required=True, metavar="OUT.csv")
    p.add_argument("--method", choices=("nn", "fmap"), default="nn",
                   help="nn: nearest neighbours in descriptor space (default); fmap: a "
                   "functional map (descriptors + Laplacian and DEP-operator commutativity, "
                   "orientation term, ZoomOut)")
    p.add_argument("--normalize", choices=("none", "zscore", "minmax"), default=None,
                   help="descriptor normalisation (default: none for DEP kinds, zscore for "
                   "HKS/WKS)")
    p.add_argument("--landmarks", metavar="PAIRS.csv", default=None,
                   help="--method fmap: known pairs, lines 'a,b' (0-based vertex of A, of B), "
                   "kept exactly by the map")
    _add_compute_options(p, kinds)
    p.set_defaults(func=cmd_match)

    p = sub.add_parser("info", help="mesh summary, and the path and cost of `dep compute` on it")
    p.add_argument("mesh", metavar="MESH", help=mesh_help)
    p.add_argument("--json", action="store_true", help="print JSON")
    p.set_defaults(func=cmd_info)

    p = sub.add_parser("batch", help="descriptors for many meshes on Dask (local cluster or "
                       "a running one)")
    p.add_argument("inputs", nargs="+", metavar="INPUT",
                   help="mesh files, folders (their mesh files) or quoted glob patterns")
    p.add_argument("-o", "--output", required=True, metavar="OUTDIR",
                   help="folder for <stem>.<kind>.<csv|npz>, their .json and manifest.csv")
    p.add_argument("--format", choices=BATCH_FORMATS, default=FieldDefault(_BATCH, "fmt"),
                   help="output format (default: %(default)s)")
    add_engine_options(p, "the tasks", "as many workers as the cores and the memory budget "
                       "allow")
    p.add_argument("--retries", type=nonnegative_int, default=FieldDefault(_BATCH, "retries"),
                   metavar="R", help="times a task lost with its worker runs again "
                   "(default: %(default)s)")
    _add_compute_options(p, kinds, several=True, hybrid=False)
    p.set_defaults(func=cmd_batch)

    p = sub.add_parser("cache", help="the descriptor cache")
    p.add_argument("action", choices=("info", "clear"))
    p.set_defaults(func=cmd_cache)

    from .evaluation import command as evaluate  # argparse only; the runs import lazily

    evaluate.add_parser(sub).set_defaults(func=evaluate.run)
    return parser


# --- helpers --------------------------------------------------------------------------------

def _note(msg: str) -> None:
    print(f"{PROG}: {msg}", file=sys.stderr, flush=True)


def _spec_from_args(args, kind: str | None = None):
    from .core.dep import chosen_scales
    from .core.descriptors import DescriptorSpec

    kind = kind or args.descriptor or FieldDefault(_SPEC, "kind").value
    return DescriptorSpec(kind=kind, scales=chosen_scales(args.scales, args.num_scales),
                          c=args.c, geodesic=args.geodesic, dim=args.dim, eigs=args.eigs,
                          float64=args.float64)


def _check_output(path: str, allowed: Sequence[str]) -> Path:
    out = Path(path)
    if out.suffix.lower() not in allowed:
        raise UsageError(f"{path}: unknown output format {out.suffix or '(none)'!r}; "
                         f"use one of {', '.join(allowed)}")
    parent = out.parent if str(out.parent) else Path(".")
    if not parent.is_dir():
        from .core.errors import DepError

        raise DepError(f"{path}: the folder {str(parent)!r} does not exist")
    if out.is_dir():
        from .core.errors import DepError

        raise DepError(f"{path}: is a folder")
    return out


def _check_proxy(args) -> None:
    if args.proxy is not None and args.proxy < 4:
        raise UsageError(f"--proxy: a proxy needs at least 4 vertices, got {args.proxy}")


class _Progress:
    """A tqdm bar on stderr (only when stderr is a terminal) driven by progress callbacks."""

    def __init__(self, label: str):
        from tqdm import tqdm

        self.bar = tqdm(total=1000, desc=label, file=sys.stderr, disable=None, leave=False,
                        bar_format="{desc}: {percentage:3.0f}%|{bar}| {elapsed}<{remaining}")
        self.label = label

    def __call__(self, fraction: float, stage: str) -> None:
        target = int(fraction * 1000)
        if target > self.bar.n:
            self.bar.update(target - self.bar.n)
        self.bar.set_description_str(f"{self.label} {stage}", refresh=False)

    def close(self) -> None:
        self.bar.close()


def _announce(mesh, spec, n: int | None = None, plan=None) -> None:
    from .core.geodesics import estimate_bytes, format_size
    from .core.paths import estimate_seconds

    if plan is not None and plan.path in ("sparse", "hybrid"):
        if not plan.seconds:  # a plan from the cache: no estimates
            return
        secs, mem = sum(plan.seconds.values()), max(plan.bytes.values())
        if secs >= 2.0:
            _note(f"{mesh.name}: {mesh.n_vertices} vertices: about {secs:.0f} s and "
                  f"{format_size(mem)}")
        return
    n = mesh.n_vertices if n is None else n  # the proxy's size on the proxy path
    secs = estimate_seconds(n, spec)
    if secs < 2.0:
        return
    mem = estimate_bytes(n, spec.float64) if spec.needs_geodesics else 0
    _note(f"{mesh.name}: {n} vertices: about {secs:.0f} s"
          + (f" and {format_size(mem)}" if mem else ""))


def _compute(mesh, spec, args, label: str, progress=None):
    """One descriptor by the path docs/SPEC.md §5 picks, with its own progress bar (or
    ``progress(fraction, stage)``: a part of the caller's)."""
    from .core.descriptors import cached_plan, compute_descriptor
    from .core.proxy import build_proxy
    from .io.cache import default_cache

    # docs/SPEC.md §5: dense if the N x N work fits the budget (or sparse if measured faster),
    # else the hybrid (DEP) or the proxy; --exact / --proxy K / --exact-up-to force a path
    up_to = getattr(args, "exact_up_to", None)
    cache = None if args.no_cache else default_cache()
    plan = cached_plan(mesh, spec, cache, exact=args.exact, proxy=args.proxy,
                       exact_up_to=up_to, jobs=args.jobs)
    for w in mesh.warnings:
        _note(f"{mesh.name}: warning: {w}")
    bar = _Progress(label) if progress is None else progress
    try:
        px = None
        if plan.path == "proxy":
            px = build_proxy(mesh, plan.proxy_size, progress=lambda f, s: bar(0.05 * f, s))
            _proxy_note(mesh, spec, px.size, forced=args.proxy is not None or up_to == 0.0)
        elif plan.path in ("sparse", "hybrid"):
            _sparse_note(mesh, spec, plan, forced=up_to is not None)
        _announce(mesh, spec, px.size if px is not None else None, plan)
        return compute_descriptor(mesh, spec, jobs=args.jobs, cache=cache, progress=bar,
                                  cache_geodesics=args.cache_geodesics, proxy=px, plan=plan)
    finally:
        if progress is None:
            bar.close()


def _sparse_note(mesh, spec, plan, forced: bool) -> None:
    """The one line saying which scales are exact on the sparse path (a warning when some are
    on a proxy and that was not asked for)."""
    exact = [f"{s:g}" for s, e in zip(spec.scales, plan.exact) if e]
    if plan.path == "sparse":
        _note(f"{mesh.name}: the sparse exact path (geodesic balls up to δ = "
              f"{plan.delta_star:g}): every scale at full resolution")
        return
    head = f"{mesh.name}: " + ("" if forced else "warning: ")
    _note(f"{head}{mesh.n_vertices} vertices: δ <= {plan.delta_star:g} ({len(exact)} scales) "
          f"exact at full resolution, the other {len(spec.scales) - len(exact)} on a proxy of "
          f"{plan.proxy_size} vertices (--exact-up-to sets the split, --exact forces the "
          "dense path)")


def _proxy_note(mesh, spec, size: int, forced: bool) -> None:
    """The one line saying a proxy is used (a warning when it was not asked for)."""
    if forced:
        _note(f"{mesh.name}: computing on a proxy of {size} vertices (--proxy), "
              f"interpolated to all {mesh.n_vertices}")
        return
    from .core.geodesics import estimate_bytes, format_size, memory_budget

    need, budget = estimate_bytes(mesh.n_vertices, spec.float64), memory_budget()
    _note(f"{mesh.name}: warning: {mesh.n_vertices} vertices need about {format_size(need)} on "
          f"the exact path, over the memory budget of {format_size(budget)}: computing on a proxy "
          f"of {size} vertices, interpolated to every vertex (--exact forces the exact path)")


def _set_threads(jobs: int | None) -> None:
    """Cap BLAS threads (numba's come from --jobs) so the two pools do not oversubscribe."""
    if jobs:
        for var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
            os.environ[var] = str(jobs)
        os.environ["NUMBA_NUM_THREADS"] = str(jobs)


# --- commands -------------------------------------------------------------------------------

def cmd_compute(args) -> int:
    t0 = time.perf_counter()
    out = _check_output(args.output, OUTPUT_FORMATS)
    _check_proxy(args)
    spec = _spec_from_args(args)
    from .io.export import export_descriptors
    from .io.meshes import load_mesh

    mesh = load_mesh(args.mesh)
    t_load = time.perf_counter() - t0
    res = _compute(mesh, spec, args, Path(args.mesh).name)
    res.timings = {"load": t_load, **res.timings}
    t1 = time.perf_counter()
    export_descriptors(out, mesh, res, extra={"command": "compute", "source": str(args.mesh),
                                              "jobs": args.jobs,
                                              "write_started_after": t1 - t0})
    return 0


def _descriptor_of(path: str, spec, args, label: str):
    """(values, kind) from a mesh (computed) or from an .npz made by `dep compute`."""
    from .io.export import read_descriptor_file

    p = Path(path)
    if p.suffix.lower() == ".npz":
        values, columns, meta = read_descriptor_file(p)
        kind = (meta.get("descriptor") or (meta.get("parameters") or {}).get("kind")
                or columns[0].split("_")[0])
        return values, kind
    from .io.meshes import load_mesh

    mesh = load_mesh(path)
    return _compute(mesh, spec, args, label).values, spec.kind


def _fmap_options(args):
    from .correspondence.landmarks import read_landmarks
    from .correspondence.options import CorrespondenceOptions

    landmarks = read_landmarks(args.landmarks) if args.landmarks else ()
    return CorrespondenceOptions(geodesic=args.geodesic, float64=args.float64, jobs=args.jobs,
                                 exact=args.exact, proxy=args.proxy, landmarks=landmarks)


#: Of one shape's side of ``dep match --method fmap`` at 12,500 vertices, the share of its time
#: the geodesics take (the DEP descriptor most of the rest, WKS about a twentieth).
_GEODESIC_SHARE = 0.45


def _fmap_side(path: str, kinds, args, options, label: str, progress=None):
    """(mesh, descriptor columns side by side, geodesic distances or None, map basis or None)
    for one shape; ``progress(fraction, stage)`` told the geodesics and each descriptor.

    The map's Laplace–Beltrami basis and HKS / WKS solve the same eigenproblem, so with a
    spectral kind the basis is solved once, at the larger of the two sizes, and the
    descriptor takes its first pairs (``compute_descriptor(spectrum=)``)."""
    import numpy as np

    from .core.errors import DepError
    from .core.mesh import mesh_from_arrays
    from .core.progress import Reporter
    from .correspondence.pipeline import fits_exact_path
    from .io.export import read_descriptor_file
    from .io.meshes import load_mesh

    p = Path(path)
    if p.suffix.lower() == ".npz":  # descriptors made by `dep compute`, mesh inside
        values, _, meta = read_descriptor_file(p)
        if "faces" not in meta:
            raise DepError(f"{path}: holds no faces; --method fmap needs the mesh")
        return mesh_from_arrays(meta["vertices"], meta["faces"], str(p)), values, None, None
    mesh = load_mesh(path)
    rep = Reporter(progress)
    distances = diameter = None
    start = 0.0
    if fits_exact_path(mesh, options):
        from .core.geodesics import geodesic_distances

        # computed once: the DEP descriptor and the DEP commutativity operator share them
        start = _GEODESIC_SHARE
        part = rep.sub(0.0, start)
        distances, diameter = geodesic_distances(
            mesh, args.geodesic, float64=args.float64, jobs=args.jobs, return_diameter=True,
            progress=lambda f, _s: part(f, f"{label}: geodesics"))
    specs = [_spec_from_args(args, kind) for kind in kinds]
    spectral = [spec.eigs for spec in specs if not spec.needs_geodesics]
    basis = None
    size = max(options.basis_size, *spectral) if spectral else 0
    # (a mesh too small for either size clips it with a warning: then each solves its own)
    if spectral and mesh.n_vertices > size + 1:
        from .correspondence.fmaps import basis as map_basis

        rep(start, f"{label}: spectrum")
        basis = map_basis(mesh, size)
    blocks = []
    # the distance kinds take the time, the spectral ones about a twentieth each
    weights = [1.0 if spec.needs_geodesics else 0.1 for spec in specs]
    ends = start + (1.0 - start) * np.cumsum(weights) / sum(weights)
    for kind, spec, lo, hi in zip(kinds, specs, np.r_[start, ends[:-1]], ends):
        part = rep.sub(float(lo), float(hi))
        sub = None if progress is None else (
            lambda f, _s, part=part, kind=kind: part(f, f"{label}: {kind.upper()}"))
        if distances is not None and spec.needs_geodesics:
            from .core.descriptors import compute_descriptor
            from .io.cache import default_cache

            res = compute_descriptor(mesh, spec, distances=distances, diameter=diameter,
                                     jobs=args.jobs, progress=sub,
                                     cache=None if args.no_cache else default_cache())
        elif basis is not None and not spec.needs_geodesics:
            from .core.descriptors import compute_descriptor

            res = compute_descriptor(mesh, spec, spectrum=(basis.evals, basis.evecs),
                                     progress=sub)
        else:
            res = _compute(mesh, spec, args, f"{label} {kind}", progress=sub)
        blocks.append(res.values)
    rep(1.0, f"{label}: descriptors")
    return mesh, np.hstack(blocks), distances, basis


#: Of ``dep match --method fmap``'s progress bar, the share each shape's geodesics and
#: descriptors take (the map the rest).
_SIDE_SHARE = 0.25


def _match_fmap(args, out: Path) -> int:
    import numpy as np

    from .core.errors import DepError
    from .correspondence.pipeline import DEFAULT_DESCRIPTORS, compute_correspondence
    from .io.export import export_matches

    kinds = (args.descriptor,) if args.descriptor else DEFAULT_DESCRIPTORS
    options = _fmap_options(args)
    # one bar for the whole command, each part's share of it about its share of the time
    # (at 12,500 vertices: each shape's geodesics and descriptors a quarter, the map a half)
    bar = _Progress("A -> B functional map")
    try:
        ma, da, ga, ba = _fmap_side(args.a, kinds, args, options, "A",
                                    progress=lambda f, s: bar(_SIDE_SHARE * f, s))
        mb, db, gb, bb = _fmap_side(args.b, kinds, args, options, "B",
                                    progress=lambda f, s: bar(_SIDE_SHARE * (1 + f), s))
        if da.shape[1] != db.shape[1]:
            raise DepError(f"{args.b}: its descriptor has {db.shape[1]} dimensions but "
                           f"{args.a}'s has {da.shape[1]}")
        if options.landmarks:
            from .correspondence.landmarks import check_landmarks

            check_landmarks(options.landmarks, ma.n_vertices, mb.n_vertices, args.landmarks)
        # both sides' distances, when both were computed; otherwise the pipeline decides
        distances = (ga, gb) if ga is not None and gb is not None else None
        start = 2 * _SIDE_SHARE
        res = compute_correspondence(
            ma, mb, da, db, options, distances=distances, bases=(ba, bb),
            progress=lambda f, s: bar(start + (1 - start) * f, s))
    finally:
        bar.close()
    export_matches(out, np.arange(len(res.target)), res.target, res.distance,
                   extra={"command": "match", "a": str(args.a), "b": str(args.b),
                          "method": "fmap", "descriptors": list(kinds),
                          "operator": res.operator,
                          "distance": "in the final spectral embedding",
                          "options": res.options.to_dict(),
                          "timings": {k: v for k, v in res.timings.items()
                                      if isinstance(v, (int, float))},
                          "seconds": res.seconds,
                          "orientation": res.orientation})
    return 0


def cmd_match(args) -> int:
    from .core.errors import DepError

    out = _check_output(args.output, (".csv",))
    _check_proxy(args)
    if args.landmarks and args.method != "fmap":
        raise DepError(f"{args.landmarks}: --landmarks needs --method fmap")
    if args.method == "fmap":
        return _match_fmap(args, out)
    spec = _spec_from_args(args)
    from .core.matching import default_normalization, nearest_neighbours, normalize_descriptors
    from .io.export import export_matches

    da, kind_a = _descriptor_of(args.a, spec, args, "A")
    db, _kind_b = _descriptor_of(args.b, spec, args, "B")
    if da.shape[1] != db.shape[1]:
        raise DepError(f"{args.b}: its descriptor has {db.shape[1]} dimensions but "
                       f"{args.a}'s has {da.shape[1]}")
    method = args.normalize or default_normalization(kind_a)
    na, nb = normalize_descriptors(da, db, method)
    idx, dist = nearest_neighbours(na, nb)
    export_matches(out, __import__("numpy").arange(len(idx)), idx, dist,
                   extra={"command": "match", "a": str(args.a), "b": str(args.b),
                          "method": args.method, "normalize": method,
                          "descriptor": kind_a, "parameters": spec.to_dict()})
    return 0


def cmd_batch(args) -> int:
    from .batch.inputs import expand_inputs
    from .batch.run import BatchOptions, run_batch

    _check_proxy(args)
    kinds = (args.descriptor,) if isinstance(args.descriptor, str) else args.descriptor
    specs = tuple(_spec_from_args(args, kind) for kind in kinds)
    inputs = expand_inputs(args.inputs)           # two inputs with one stem: exit 2 here
    options = BatchOptions(Path(args.output), specs, fmt=args.format, exact=args.exact,
                           proxy=args.proxy, jobs=args.jobs, use_cache=not args.no_cache,
                           cache_geodesics=args.cache_geodesics, workers=args.workers,
                           scheduler=args.scheduler, retries=args.retries)
    report = run_batch(inputs, options, note=_note)
    summary = (f"{report.count('ok')} ok, {report.count('skipped')} skipped, "
               f"{report.failed} failed; manifest: {Path(args.output) / 'manifest.csv'}")
    if report.interrupted:
        _note(f"interrupted; finished outputs kept ({summary})")
        return 130
    _note(summary)
    reasons = list(dict.fromkeys(r.message for r in report.rows if r.status == "failed"))
    for reason in reasons[:20]:                  # one line per failed input, not per kind
        _note(f"failed: {reason}")
    if len(reasons) > 20:
        _note(f"... and {len(reasons) - 20} more failures (manifest.csv has them all)")
    return 2 if report.failed else 0


def cmd_info(args) -> int:
    from .core.descriptors import DescriptorSpec
    from .core.errors import MemoryBudgetError
    from .core.geodesics import estimate_bytes, format_size, memory_budget
    from .core.paths import estimate_seconds
    from .io.meshes import load_mesh

    mesh = load_mesh(args.mesh)
    info = mesh.summary()
    n = mesh.n_vertices
    spec = DescriptorSpec()  # what `dep compute MESH` computes: DEP16
    info["exact_path_bytes"] = estimate_bytes(n)
    info["memory_budget_bytes"] = memory_budget()
    info["fits_budget"] = info["exact_path_bytes"] <= info["memory_budget_bytes"]
    info["exact_path_seconds_dep16"] = round(estimate_seconds(n, spec), 2)
    # docs/SPEC.md §5.5: the path `dep compute` takes (§5.11) and that path's estimates
    from .core.paths import plan_path

    try:
        plan = plan_path(mesh, spec)
    except MemoryBudgetError as err:
        info.update(compute_path="none", proxy_size=None, estimated_seconds_dep16=None,
                    estimated_bytes_dep16=None, compute_path_note=str(err))
    else:
        info["compute_path"] = "exact" if plan.path == "dense" else plan.path
        info["proxy_size"] = plan.proxy_size
        info["estimated_seconds_dep16"] = round(sum(plan.seconds.values()), 2)
        info["estimated_bytes_dep16"] = max(plan.bytes.values())
        info["delta_star"] = plan.delta_star
        info["exact_columns"] = [c for c, e in zip(spec.column_names(), plan.exact) if e]
        info["parts"] = {k: {"seconds": round(plan.seconds[k], 2), "bytes": plan.bytes[k]}
                         for k in plan.seconds}
    if args.json:
        print(json.dumps(info, indent=2, default=str))
        return 0
    human = dict(info)
    if info["compute_path"] == "exact":
        human["compute_path"] = "exact (all N x N distances fit the memory budget)"
    elif info["compute_path"] == "proxy":
        human["compute_path"] = (f"proxy of {info['proxy_size']} vertices (the exact path needs "
                                 f"{format_size(info['exact_path_bytes'])}, over the budget of "
                                 f"{format_size(info['memory_budget_bytes'])}; --exact forces it)")
    elif info["compute_path"] in ("sparse", "hybrid"):
        rest = (f", the larger on a proxy of {info['proxy_size']} vertices"
                if info["compute_path"] == "hybrid" else "")
        human["compute_path"] = (f"{info['compute_path']}: δ <= {info['delta_star']:g} exact "
                                 f"on sparse geodesic balls{rest}")
    if info.get("parts"):
        human["parts"] = "; ".join(f"{k} about {v['seconds']:g} s, {format_size(v['bytes'])}"
                                   for k, v in info["parts"].items())
    if "exact_columns" in human:
        human["exact_columns"] = ", ".join(info["exact_columns"]) or "none"
    if info["estimated_bytes_dep16"] is not None:
        human["estimated_seconds_dep16"] = f"{info['estimated_seconds_dep16']} (that path)"
        human["estimated_bytes_dep16"] = (f"{info['estimated_bytes_dep16']} "
                                          f"({format_size(info['estimated_bytes_dep16'])}, "
                                          "that path)")
    width = max(len(k) for k in human)
    for k, v in human.items():
        if k == "warnings":
            v = "; ".join(v) if v else "none"
        print(f"{k:<{width}}  {v}")
    return 0


def cmd_cache(args) -> int:
    from .io.cache import default_cache

    cache = default_cache()
    if args.action == "clear":
        removed = cache.clear()
        print(f"removed {removed} entries from {cache.directory}")
        return 0
    info = cache.info()
    for k, v in info.items():
        print(f"{k}: {v}")
    return 0


def main(argv: Sequence[str] | None = None) -> int:
    """Run the command line; returns the exit status."""
    argv = list(sys.argv[1:] if argv is None else argv)
    try:
        parser = build_parser()
        args = parser.parse_args(argv)
        if not getattr(args, "command", None):
            parser.print_help(sys.stderr)
            return 2
        _set_threads(getattr(args, "jobs", None))
        return int(args.func(resolve_defaults(args)) or 0)
    except UsageError as err:
        _note(f"error: {err}")
        return 2
    except KeyboardInterrupt:
        _note("interrupted; no output written")
        return 130
    except Exception as err:  # noqa: BLE001 — the one place that turns errors into status 2
        from .core.errors import Cancelled, DepError

        if isinstance(err, Cancelled):
            _note("cancelled; no output written")
            return 130
        if isinstance(err, DepError):
            _note(str(err))
            return 2
        if isinstance(err, MemoryError):
            _note("out of memory (set DEP_MEMORY_BUDGET lower to be stopped before starting)")
            return 2
        raise


def run() -> None:
    sys.exit(main())


if __name__ == "__main__":
    run()

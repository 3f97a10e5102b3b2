"""``dep evaluate``: its arguments (:func:`add_parser`) and what it runs (:func:`run`).

The only module of the evaluation that the command line imports. Parsing needs nothing heavy;
the evaluations and their numerics are imported when the command runs.

The data folder is ``--data DIR``, else ``$DEP_DATA_DIR`` (docs/SPEC.md §8.1); with neither the
command stops (exit 2) naming the dataset folders the run needs and pointing at docs/DATASETS.md.
"""
from __future__ import annotations

import argparse
import os
import sys
import time
from pathlib import Path

from ..batch.arguments import add_engine_options, positive_int
from ..core.errors import DepError, ParameterError
from .datasets import DATASETS, check_map_datasets, layout_text, needed_datasets
from .protocol import MAP_DATASETS
from .timing import Log

#: The environment variable naming the data folder when ``--data`` is not given.
DATA_ENV = "DEP_DATA_DIR"


def add_parser(subparsers) -> argparse.ArgumentParser:
    """Add ``dep evaluate`` to an argparse subparsers object; returns the new parser."""
    p = subparsers.add_parser(
        "evaluate", help="the paper's matching evaluation (AUC, geodesic-error curves)",
        description="Reproduce the matching evaluation of Melzi et al. 2018 (Section 7.1, "
                    "Table 2) by the protocol of docs/SPEC.md §8, writing tables and plots.")
    mode = p.add_mutually_exclusive_group()
    mode.add_argument("--all", action="store_true",
                      help="every pair of every dataset, the normalisation sweep and the "
                      "geodesic-method experiment (default)")
    mode.add_argument("--quick", action="store_true",
                      help="a few pairs of each dataset (a few minutes)")
    p.add_argument("--maps", action="store_true",
                   help="the functional-map evaluation instead (paper Figs. 9 and 11 and our "
                   "fmap pipeline on FAUST_5k intra/inter, TOSCA, cat/lion): writes "
                   "OUT/fmaps/maps.md, maps.json, fig9.png, fig11.png")
    p.add_argument("--data", default=None, metavar="DIR",
                   help=f"folder holding FAUST_orig_6890/ etc. (default: ${DATA_ENV}; "
                   "docs/DATASETS.md says where each dataset comes from)")
    p.add_argument("--out", default="docs/results", metavar="DIR",
                   help="where results.md, results.json and the PNGs go (docs/results)")
    p.add_argument("--datasets", default=",".join(DATASETS), metavar="LIST",
                   help=f"comma-separated subset of {','.join(DATASETS)}")
    p.add_argument("--ablations-on", default="faust,catlion,shrec16", metavar="LIST",
                   help="datasets on which 1-step16, AGD16 and D16 are computed "
                   "(default: faust,catlion,shrec16; 'all' for every one)")
    p.add_argument("--no-sweep", action="store_true", help="skip the normalisation sweep")
    p.add_argument("--no-experiment", action="store_true",
                   help="skip the geodesic-method experiment")
    p.add_argument("--no-plots", action="store_true", help="write no PNGs")
    p.add_argument("--jobs", type=positive_int, default=None,
                   help="threads (default: all cores)")
    p.add_argument("--no-cache", action="store_true", help="neither read nor write the cache")
    p.add_argument("--cache-max", default="4G", metavar="SIZE",
                   help="size cap of the descriptor cache during the run (default 4G: the "
                   "full run stores about 2.3 GB of descriptors)")
    add_engine_options(p, "the per-shape and per-pair work",
                       "in this process; the tables are the same either way")
    return p


def _on_engine(args) -> bool:
    return bool(getattr(args, "workers", None) or getattr(args, "scheduler", None))


def _run(evaluation, args, runner_name: str, log: Log):
    """``evaluation.run()``, or the same work on the Dask engine (docs/SPEC.md §10)."""
    if not _on_engine(args):
        return evaluation.run()
    from ..batch.engine import Engine
    from . import parallel

    with Engine(workers=args.workers, scheduler=args.scheduler) as engine:
        log(engine.describe() + (f"; dashboard: {engine.dashboard}" if engine.dashboard else ""))
        run = parallel.EngineRun(engine, args.cache_max, not args.no_cache, args.jobs)
        getattr(parallel, runner_name)(evaluation, run)
    return evaluation


def run(args) -> int:
    """``dep evaluate``: returns the exit status (errors raise DepError, which the CLI turns
    into status 2)."""
    if getattr(args, "maps", False):
        return run_maps(args)
    return run_descriptors(args)


# ---------------------------------------------------------------------------------------------
# what every run needs: the data folder, a logger, the cache
# ---------------------------------------------------------------------------------------------

def data_folder(args, keys) -> Path:
    """``--data``, else ``$DEP_DATA_DIR``: the folder of the datasets (it must exist)."""
    given = args.data or os.environ.get(DATA_ENV)
    if not given:
        raise DepError(
            f"no data folder: give --data DIR or set {DATA_ENV}; this run reads "
            f"{layout_text(keys)} (one sub-folder per dataset; docs/DATASETS.md says where "
            "each comes from and what it holds)")
    data = Path(given)
    if not data.is_dir():
        raise DepError(f"{data}: no such folder (give the datasets' folder with --data)")
    return data


def stderr_log(prefix: str) -> Log:
    def log(msg: str) -> None:
        print(f"{prefix}: {msg}", file=sys.stderr, flush=True)

    return log


def open_cache(args):
    """The descriptor cache of the run with its ``--cache-max`` cap (None: ``--no-cache``)."""
    from ..io.cache import DescriptorCache, default_directory

    return None if args.no_cache else DescriptorCache(default_directory(), args.cache_max)


def _keys(text: str) -> list[str]:
    return [k.strip() for k in text.split(",") if k.strip()]


# ---------------------------------------------------------------------------------------------
# the descriptor evaluation
# ---------------------------------------------------------------------------------------------

def _descriptor_keys(args) -> list[str]:
    keys = _keys(args.datasets)
    for k in keys:
        if k not in DATASETS:
            raise ParameterError(f"--datasets: unknown dataset {k!r}; choose from "
                                 f"{','.join(DATASETS)}")
    return keys


def _ablations_on(args) -> tuple[str, ...]:
    if args.ablations_on.strip() == "all":
        return DATASETS
    return tuple(k.strip() for k in args.ablations_on.split(","))


def run_descriptors(args) -> int:
    """``dep evaluate`` (``--all`` or ``--quick``): results.md, results.json, the PNGs."""
    from .datasets import load_datasets, sweep_pairs
    from .descriptor_eval import Evaluation, geodesic_method_experiment
    from .report import write_results

    t0 = time.perf_counter()
    keys = _descriptor_keys(args)
    quick = bool(args.quick)
    data = data_folder(args, needed_datasets(keys, quick))
    log, cache = stderr_log("dep evaluate"), open_cache(args)
    datasets = load_datasets(data, keys, quick, _ablations_on(args))
    sweep = set() if (args.no_sweep or quick) else sweep_pairs(datasets)
    evaluation = Evaluation(datasets, cache, args.jobs, sweep=sweep, log=log)
    res = _run(evaluation, args, "run_descriptor_evaluation", log).results_with_histograms()
    if not (quick or args.no_experiment or "faust" not in keys):
        t1 = time.perf_counter()
        res["geodesic_experiment"] = geodesic_method_experiment(data, cache, args.jobs, log)
        res["timings"]["geodesic-method experiment"] = time.perf_counter() - t1
    wall = time.perf_counter() - t0
    command = "dep evaluate " + " ".join(getattr(args, "argv", None) or _argv_of(args))
    path = write_results(res, args.out, command, wall, plots=not args.no_plots)
    log(f"done in {wall:.0f} s: {path}")
    return 0


def _argv_of(args) -> list[str]:
    """The arguments that shaped the descriptor run, for the ``command`` of its results."""
    out = ["--quick" if args.quick else "--all", "--out", str(args.out)]
    if args.datasets != ",".join(DATASETS):
        out += ["--datasets", args.datasets]
    for flag in ("no_sweep", "no_experiment", "no_plots", "no_cache"):
        if getattr(args, flag):
            out.append("--" + flag.replace("_", "-"))
    return out


# ---------------------------------------------------------------------------------------------
# the map evaluation
# ---------------------------------------------------------------------------------------------

def _map_keys(args) -> list[str]:
    keys = _keys(args.datasets)
    if args.datasets == ",".join(DATASETS):     # the descriptor evaluation's default list
        keys = list(MAP_DATASETS)
    try:
        check_map_datasets(keys)
    except ParameterError as err:                # the library's words, the option's name
        raise ParameterError(f"--datasets: {err}") from None
    return keys


def run_maps(args) -> int:
    """``dep evaluate --maps``: OUT/fmaps/maps.md, maps.json, fig9.png, fig11.png."""
    from .datasets import map_datasets
    from .map_eval import MapEvaluation
    from .report import write_map_results

    t0 = time.perf_counter()
    keys = _map_keys(args)
    data = data_folder(args, keys)
    log, cache = stderr_log("dep evaluate --maps"), open_cache(args)
    datasets = map_datasets(data, keys, bool(args.quick))
    res = _run(MapEvaluation(datasets, cache, args.jobs, log=log), args, "run_map_evaluation",
               log).results()
    wall = time.perf_counter() - t0
    argv = ["--maps"] + (["--quick"] if args.quick else []) + ["--out", str(args.out)]
    if keys != list(MAP_DATASETS):
        argv += ["--datasets", ",".join(keys)]
    path = write_map_results(res, Path(args.out) / "fmaps", "dep evaluate " + " ".join(argv),
                             wall, plots=not args.no_plots)
    log(f"done in {wall:.0f} s: {path}")
    return 0

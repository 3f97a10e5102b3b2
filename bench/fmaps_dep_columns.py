"""Diagnostic for the map evaluation's Fig. 9: is DEP's weakness as a functional constraint its
smallest scale?

The paper's 6 columns of DEP100 are scales 1, 20, 40, 60, 80, 100 (δ = 0.01, 0.2, ..., 1). On a
5000-vertex mesh the δ = 0.01 ball holds a handful of vertices. This runs the Fig. 9 set-up of
``dep evaluate --maps`` (dep_core/evaluation/map_eval.py) on 6 FAUST_5k inter pairs and 6 TOSCA pairs
(every 47th) with DEP's columns as in the paper, with δ = 0.1 in place of δ = 0.01, and with a
mid-range set, beside HKS; it prints the mean error (symmetric ground truth accepted).

    python bench/fmaps_dep_columns.py [--data DIR]   # ~4 min on the shared 2-core machine

The data folder: ``--data DIR``, else ``$DEP_DATA_DIR``, else ../shared/data beside the
repository (bench/datadir.py).
"""
from __future__ import annotations

import argparse
import sys
from dataclasses import replace
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from datadir import add_data_argument, data_dir

import dep_core
from dep_core.evaluation.datasets import map_datasets
from dep_core.evaluation.map_eval import MapEvaluation
from dep_core.evaluation.protocol import FIGURE_OPTIONS, PAPER_COLUMNS, MapVariant
from dep_core.evaluation.report import MAP_ROW_TITLES

OPTS = replace(FIGURE_OPTIONS, operator="lbo", w_dcomm=1.0)
VARIANTS = [
    MapVariant("DEP paper columns (δ 0.01, 0.2, 0.4, 0.6, 0.8, 1)", "fig9", ("dep100",),
               PAPER_COLUMNS, OPTS),
    MapVariant("DEP δ 0.1 for 0.01", "fig9", ("dep100",), (9, 19, 39, 59, 79, 99), OPTS),
    MapVariant("DEP δ 0.05, 0.1, 0.2, 0.4, 0.7, 1", "fig9", ("dep100",), (4, 9, 19, 39, 69, 99),
               OPTS),
    MapVariant("HKS paper columns", "fig9", ("hks",), PAPER_COLUMNS, OPTS),
]


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    add_data_argument(ap)
    args = ap.parse_args(argv)
    faust, tosca = map_datasets(data_dir(args.data), ("faust5k", "tosca"))
    faust.pairs = [p for p in faust.pairs if p.group == "inter"][:6]
    tosca.pairs = tosca.pairs[::47][:6]
    for ds in (faust, tosca):
        ds.keep_used_shapes()
    run = MapEvaluation([faust, tosca], dep_core.default_cache(), variants=VARIANTS,
                        log=lambda m: print(m, flush=True)).run()
    for row, table in run.results()["table"].items():
        print(f"\n{MAP_ROW_TITLES[row]} ({next(iter(table.values()))['pairs']} pairs)")
        for name, s in table.items():
            print(f"  {name:52s} {s['mean_error_sym']:.4f}")


if __name__ == "__main__":
    main()

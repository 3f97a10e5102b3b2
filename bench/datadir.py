"""Where the benchmarks read the research data (docs/DATASETS.md): one convention for all.

``--data DIR``, else ``$DEP_DATA_DIR``, else ``../shared/data`` beside the repository (the
development machine's layout; elsewhere give the path). ``dep evaluate`` itself has no such
fallback: it needs ``--data`` or ``DEP_DATA_DIR`` (docs/SPEC.md §8.1).
"""
from __future__ import annotations

import argparse
import os
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
#: The fallback: ``../shared/data`` relative to the repository root.
FALLBACK = ROOT.parent / "shared" / "data"
#: The mesh of the compute and viewer benchmarks, inside the data folder.
FAUST_MESH = Path("FAUST_orig_6890") / "tr_reg_000.off"


def data_dir(given: str | os.PathLike | None = None) -> Path:
    """``given`` (the ``--data`` argument), else ``$DEP_DATA_DIR``, else :data:`FALLBACK`."""
    if given:
        return Path(given)
    env = os.environ.get("DEP_DATA_DIR")
    return Path(env) if env else FALLBACK


def add_data_argument(parser: argparse.ArgumentParser) -> None:
    """The ``--data DIR`` option, documented the same way in every benchmark."""
    parser.add_argument("--data", default=None, metavar="DIR",
                        help="the data folder (default: $DEP_DATA_DIR, else ../shared/data "
                        "beside the repository; docs/DATASETS.md)")

"""Compile and cache dep_core's numba kernels once per install (run by scripts/bootstrap.sh).

numba keeps compiled machine code on disk (``cache=True``), keyed by the source files, so after
this one run every later ``dep compute``, test or viewer session starts without compiling.
A tiny mesh is enough: compilation depends on argument types, not sizes.
"""
from __future__ import annotations

import sys


def main() -> int:
    import dep_core

    seconds = dep_core.warm_up(float64=True)
    print(f"numba kernels compiled and cached in {seconds:.1f} s")
    return 0


if __name__ == "__main__":
    sys.exit(main())

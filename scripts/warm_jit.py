"""Compile and cache dep_core's numba kernels once per install (run by scripts/bootstrap.sh).

numba keeps compiled machine code on disk (``cache=True``), keyed by the source files, so after
this one run every later ``dep compute``, test or viewer session starts without compiling.
A tiny mesh is enough: compilation depends on argument types, not sizes.
"""
from __future__ import annotations

import sys
import time

import numpy as np


def icosphere(levels: int = 2):
    """A unit icosphere (``levels`` midpoint subdivisions): 162 vertices for ``levels=2``."""
    t = (1 + 5 ** 0.5) / 2
    v = np.array([[-1, t, 0], [1, t, 0], [-1, -t, 0], [1, -t, 0], [0, -1, t], [0, 1, t],
                  [0, -1, -t], [0, 1, -t], [t, 0, -1], [t, 0, 1], [-t, 0, -1], [-t, 0, 1]],
                 dtype=float)
    f = np.array([[0, 11, 5], [0, 5, 1], [0, 1, 7], [0, 7, 10], [0, 10, 11], [1, 5, 9],
                  [5, 11, 4], [11, 10, 2], [10, 7, 6], [7, 1, 8], [3, 9, 4], [3, 4, 2],
                  [3, 2, 6], [3, 6, 8], [3, 8, 9], [4, 9, 5], [2, 4, 11], [6, 2, 10],
                  [8, 6, 7], [9, 8, 1]])
    for _ in range(levels):
        e = np.sort(np.concatenate([f[:, [0, 1]], f[:, [1, 2]], f[:, [2, 0]]]), axis=1)
        edges, inv = np.unique(e, axis=0, return_inverse=True)
        mid = len(v) + inv.reshape(3, -1).T          # midpoint of edges (01, 12, 20)
        v = np.vstack([v, (v[edges[:, 0]] + v[edges[:, 1]]) / 2])
        a, b, c = f.T
        ab, bc, ca = mid.T
        f = np.concatenate([np.stack(x, 1) for x in
                            ((a, ab, ca), (b, bc, ab), (c, ca, bc), (ab, bc, ca))])
    return v / np.linalg.norm(v, axis=1, keepdims=True), f


def main() -> int:
    import dep_core

    t0 = time.perf_counter()
    v, f = icosphere()
    mesh = dep_core.mesh_from_arrays(v, f, name="warm-up icosphere")
    for spec in (dep_core.DescriptorSpec(), dep_core.DescriptorSpec(float64=True)):
        res = dep_core.compute_descriptor(mesh, spec, cache=None)
        if not np.isfinite(res.values).all():
            print("warm-up: non-finite DEP values", file=sys.stderr)
            return 1
    print(f"numba kernels compiled and cached in {time.perf_counter() - t0:.1f} s")
    return 0


if __name__ == "__main__":
    sys.exit(main())

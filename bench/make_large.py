"""Generate the large benchmark mesh: a bumpy icosphere (issue 6), never committed as a file.

    python bench/make_large.py OUT.ply [--level 7] [--bumps 0.08]
    python bench/make_large.py OUT.ply --torus [125x100]    # 12,500 vertices (issue 11)
    python bench/make_large.py OUT.ply --split MESH [2500]  # MESH + 2500 vertices (issue 19)
    python bench/make_large.py OUT.ply --subdivide MESH [--times 2]  # midpoint subdivision

``--split``: N evenly spaced triangles of MESH (by index, not by geometry) split at their
centroid (1 to 3), so two meshes of a class with one connectivity (TOSCA_simplified_10k's cat0,
cat1: 10,008 vertices) become two of 12,508 with one connectivity again, their identity ground
truth kept.

Level 7 has 10 * 4**7 + 2 = 163,842 vertices and 327,680 triangles: a stand-in for a
scan (paper Section 7.3). The bumps (a sum of a few low-frequency spherical waves, fixed seed)
break the sphere's symmetry so that DEP varies over the surface and the proxy has features to
keep. Written as binary PLY (fast to load).
"""
from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

from dep_core.core.mesh import icosphere


def bumpy_icosphere(level: int = 7, bumps: float = 0.08, seed: int = 0
                    ) -> tuple[np.ndarray, np.ndarray]:
    """The icosphere with radius ``1 + bumps * w(x)``, w a fixed random sum of six waves.

    Examples
    --------
    >>> V, F = bumpy_icosphere(3)
    >>> len(V), bool(np.linalg.norm(V, axis=1).std() > 0.01)
    (642, True)
    """
    V, F = icosphere(level)
    rng = np.random.default_rng(seed)
    dirs = rng.normal(size=(6, 3))
    dirs /= np.linalg.norm(dirs, axis=1, keepdims=True)
    freq = rng.uniform(2.0, 5.0, size=6)
    phase = rng.uniform(0, 2 * np.pi, size=6)
    w = np.sin((V @ dirs.T) * freq + phase).mean(axis=1)
    return V * (1.0 + bumps * w)[:, None], F


def bumpy_torus(nu: int = 125, nv: int = 100, bumps: float = 0.06, seed: int = 0
                ) -> tuple[np.ndarray, np.ndarray]:
    """A closed torus (R = 1, r = 0.35) of ``nu * nv`` vertices with low-frequency bumps: the
    ~12.5K-vertex mesh of the viewer's responsiveness targets (issue 11).

    Examples
    --------
    >>> V, F = bumpy_torus(20, 10)
    >>> len(V), len(F)
    (200, 400)
    """
    rng = np.random.default_rng(seed)
    u = np.linspace(0, 2 * np.pi, nu, endpoint=False)
    v = np.linspace(0, 2 * np.pi, nv, endpoint=False)
    U, W = np.meshgrid(u, v, indexing="ij")
    a, b = rng.uniform(0, 2 * np.pi, size=2)
    r = 0.35 * (1 + bumps * (np.sin(3 * U + a) * np.cos(2 * W + b) + 0.5 * np.sin(5 * U)))
    V = np.stack([(1 + r * np.cos(W)) * np.cos(U), (1 + r * np.cos(W)) * np.sin(U),
                  r * np.sin(W)], axis=-1).reshape(-1, 3)
    i, j = np.meshgrid(np.arange(nu), np.arange(nv), indexing="ij")
    p00 = i * nv + j
    p10 = ((i + 1) % nu) * nv + j
    p01 = i * nv + (j + 1) % nv
    p11 = ((i + 1) % nu) * nv + (j + 1) % nv
    F = np.concatenate([np.stack([p00, p10, p11], -1).reshape(-1, 3),
                        np.stack([p00, p11, p01], -1).reshape(-1, 3)])
    return V, F.astype(np.int64)


def split_triangles(V: np.ndarray, F: np.ndarray, n: int) -> tuple[np.ndarray, np.ndarray]:
    """``n`` evenly spaced triangles (by index) split at their centroid: ``n`` new vertices
    after the old ones (the same geometry, the old vertices in their order; meshes with one
    connectivity keep one connectivity).

    Examples
    --------
    >>> V, F = split_triangles(np.eye(3), np.array([[0, 1, 2]]), 1)
    >>> len(V), len(F), V[3].round(3).tolist()
    (4, 3, [0.333, 0.333, 0.333])
    """
    big = np.unique(np.linspace(0, len(F) - 1, min(n, len(F))).round().astype(np.int64))
    c = len(V) + np.arange(len(big))
    a, b, d = F[big, 0], F[big, 1], F[big, 2]
    keep = np.setdiff1d(np.arange(len(F)), big)
    new = np.concatenate([F[keep], np.stack([a, b, c], 1), np.stack([b, d, c], 1),
                          np.stack([d, a, c], 1)])
    return np.vstack([V, V[F[big]].mean(axis=1)]), new


def midpoint_subdivide(V: np.ndarray, F: np.ndarray, times: int = 1
                       ) -> tuple[np.ndarray, np.ndarray]:
    """Split every triangle into four at its edge midpoints, ``times`` times; vertex i of the
    input stays vertex i (so a ground truth on the input carries over), midpoints follow.

    Examples
    --------
    >>> V, F = icosphere(1)
    >>> V2, F2 = midpoint_subdivide(V, F)
    >>> len(V2), len(F2), bool((V2[:len(V)] == V).all())
    (162, 320, True)
    """
    for _ in range(times):
        e = np.sort(np.concatenate([F[:, [0, 1]], F[:, [1, 2]], F[:, [2, 0]]]), axis=1)
        uniq, inv = np.unique(e, axis=0, return_inverse=True)
        mid = len(V) + inv.reshape(3, -1).T  # (M, 3): midpoints of edges 01, 12, 20
        V = np.concatenate([V, 0.5 * (V[uniq[:, 0]] + V[uniq[:, 1]])])
        a, b, c = F.T
        ab, bc, ca = mid.T
        F = np.concatenate([np.stack([a, ab, ca], 1), np.stack([ab, b, bc], 1),
                            np.stack([ca, bc, c], 1), np.stack([ab, bc, ca], 1)]
                           ).astype(np.int64)
    return V, F


def write_ply(path: Path, V: np.ndarray, F: np.ndarray) -> None:
    """Binary little-endian PLY: float64 x, y, z; uchar-count int32 vertex_indices."""
    header = ("ply\nformat binary_little_endian 1.0\n"
              f"element vertex {len(V)}\nproperty double x\nproperty double y\n"
              f"property double z\nelement face {len(F)}\n"
              "property list uchar int vertex_indices\nend_header\n").encode()
    faces = np.zeros(len(F), dtype=[("n", "u1"), ("i", "<i4", (3,))])
    faces["n"] = 3
    faces["i"] = F
    with open(path, "wb") as fh:
        fh.write(header)
        fh.write(np.ascontiguousarray(V, dtype="<f8").tobytes())
        fh.write(faces.tobytes())


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("out", type=Path)
    ap.add_argument("--level", type=int, default=7)
    ap.add_argument("--bumps", type=float, default=0.08)
    ap.add_argument("--subdivide", type=Path, default=None, metavar="MESH",
                    help="midpoint-subdivide MESH (--times, default 1) instead")
    ap.add_argument("--times", type=int, default=1)
    ap.add_argument("--torus", nargs="?", const="125x100", default=None, metavar="NUxNV",
                    help="a bumpy torus of NU x NV vertices instead (default 125x100)")
    ap.add_argument("--split", nargs="+", default=None, metavar=("MESH", "N"),
                    help="MESH with its N largest triangles split at their centroid "
                    "(default N = 2500)")
    args = ap.parse_args(argv)
    if args.split:
        from dep_core.io.meshes import load_mesh

        mesh = load_mesh(args.split[0])
        V, F = split_triangles(mesh.vertices, mesh.faces,
                             int(args.split[1]) if len(args.split) > 1 else 2500)
    elif args.subdivide:
        from dep_core import load_mesh

        m = load_mesh(args.subdivide)
        V, F = midpoint_subdivide(m.vertices, m.faces, args.times)
    elif args.torus:
        nu, nv = (int(t) for t in args.torus.lower().split("x"))
        V, F = bumpy_torus(nu, nv)
    else:
        V, F = bumpy_icosphere(args.level, args.bumps)
    write_ply(args.out, V, F)
    print(f"{args.out}: {len(V)} vertices, {len(F)} triangles")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

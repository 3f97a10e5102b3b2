"""Generate the large benchmark mesh: a bumpy icosphere (issue 6), never committed as a file.

    python bench/make_large.py OUT.ply [--level 7] [--bumps 0.08]

Level 7 has 10 * 4**7 + 2 = 163,842 vertices and 327,680 triangles: a stand-in for a
scan (paper Section 7.3). The bumps (a sum of a few low-frequency spherical waves, fixed seed)
break the sphere's symmetry so that DEP varies over the surface and the proxy has features to
keep. Written as binary PLY (fast to load).
"""
from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np


def icosphere(level: int) -> tuple[np.ndarray, np.ndarray]:
    """Unit icosphere by ``level`` midpoint subdivisions (vertices pushed onto the sphere).

    Examples
    --------
    >>> V, F = icosphere(2)
    >>> V.shape, F.shape
    ((162, 3), (320, 3))
    """
    t = (1.0 + 5.0 ** 0.5) / 2.0
    V = np.array([[-1, t, 0], [1, t, 0], [-1, -t, 0], [1, -t, 0], [0, -1, t], [0, 1, t],
                  [0, -1, -t], [0, 1, -t], [t, 0, -1], [t, 0, 1], [-t, 0, -1], [-t, 0, 1]],
                 float)
    F = np.array([[0, 11, 5], [0, 5, 1], [0, 1, 7], [0, 7, 10], [0, 10, 11], [1, 5, 9],
                  [5, 11, 4], [11, 10, 2], [10, 7, 6], [7, 1, 8], [3, 9, 4], [3, 4, 2],
                  [3, 2, 6], [3, 6, 8], [3, 8, 9], [4, 9, 5], [2, 4, 11], [6, 2, 10],
                  [8, 6, 7], [9, 8, 1]], np.int64)
    V /= np.linalg.norm(V, axis=1, keepdims=True)
    for _ in range(level):
        V, F = _subdivide(V, F)
    return V, F


def _subdivide(V: np.ndarray, F: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    # one new vertex per undirected edge, found by a unique over sorted edge pairs (vectorised)
    e = np.concatenate([F[:, [0, 1]], F[:, [1, 2]], F[:, [2, 0]]])
    e.sort(axis=1)
    uniq, inv = np.unique(e, axis=0, return_inverse=True)
    mid = V[uniq[:, 0]] + V[uniq[:, 1]]
    mid /= np.linalg.norm(mid, axis=1, keepdims=True)
    m = len(F)
    a, b, c = F[:, 0], F[:, 1], F[:, 2]
    ab, bc, ca = (len(V) + inv.reshape(-1)[k * m:(k + 1) * m] for k in range(3))
    F2 = np.concatenate([np.stack([a, ab, ca], 1), np.stack([b, bc, ab], 1),
                         np.stack([c, ca, bc], 1), np.stack([ab, bc, ca], 1)])
    return np.vstack([V, mid]), F2.astype(np.int64)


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
    args = ap.parse_args(argv)
    V, F = bumpy_icosphere(args.level, args.bumps)
    write_ply(args.out, V, F)
    print(f"{args.out}: {len(V)} vertices, {len(F)} triangles")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

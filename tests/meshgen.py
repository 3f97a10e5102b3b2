"""Small deterministic test meshes (pure numpy) and tiny writers for the four file formats.

Every generator returns ``(V, F)``: ``V`` (N, 3) float64, ``F`` (M, 3) int64, triangles
oriented consistently (outward normals for closed surfaces). Import from any test::

    from meshgen import icosphere, grid, two_tetrahedra, torus, two_components
    V, F = icosphere(2)

The writers (``write_off``, ``write_obj``, ``write_ply``, ``write_stl``) write exactly what they
are given (``%.17g``, so ascii round trips are exact) and accept polygons as lists of lists.
"""
from __future__ import annotations

import struct
from collections.abc import Sequence
from pathlib import Path

import numpy as np

# --------------------------------------------------------------------------------------------
# generators
# --------------------------------------------------------------------------------------------


def icosphere(level: int = 1, radius: float = 1.0) -> tuple[np.ndarray, np.ndarray]:
    """Unit icosahedron subdivided ``level`` times, projected to the sphere.

    ``10 * 4**level + 2`` vertices, ``20 * 4**level`` faces; closed, genus 0.

    >>> V, F = icosphere(1)
    >>> V.shape, F.shape
    ((42, 3), (80, 3))
    """
    t = (1.0 + 5 ** 0.5) / 2.0
    V = np.array([[-1, t, 0], [1, t, 0], [-1, -t, 0], [1, -t, 0],
                  [0, -1, t], [0, 1, t], [0, -1, -t], [0, 1, -t],
                  [t, 0, -1], [t, 0, 1], [-t, 0, -1], [-t, 0, 1]], dtype=np.float64)
    F = np.array([[0, 11, 5], [0, 5, 1], [0, 1, 7], [0, 7, 10], [0, 10, 11],
                  [1, 5, 9], [5, 11, 4], [11, 10, 2], [10, 7, 6], [7, 1, 8],
                  [3, 9, 4], [3, 4, 2], [3, 2, 6], [3, 6, 8], [3, 8, 9],
                  [4, 9, 5], [2, 4, 11], [6, 2, 10], [8, 6, 7], [9, 8, 1]], dtype=np.int64)
    V /= np.linalg.norm(V, axis=1, keepdims=True)
    for _ in range(level):
        V, F = _subdivide(V, F)
        V /= np.linalg.norm(V, axis=1, keepdims=True)
    return V * radius, F


def _subdivide(V: np.ndarray, F: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Split every triangle into four at its edge midpoints (midpoints shared between faces)."""
    e = np.concatenate([F[:, [0, 1]], F[:, [1, 2]], F[:, [2, 0]]])
    e.sort(axis=1)
    uniq, inv = np.unique(e, axis=0, return_inverse=True)
    mid = V.shape[0] + inv.reshape(3, -1).T  # (M, 3): midpoint of edges 01, 12, 20
    V2 = np.concatenate([V, 0.5 * (V[uniq[:, 0]] + V[uniq[:, 1]])])
    a, b, c = F.T
    ab, bc, ca = mid.T
    F2 = np.concatenate([np.stack([a, ab, ca], 1), np.stack([ab, b, bc], 1),
                         np.stack([ca, bc, c], 1), np.stack([ab, bc, ca], 1)])
    return V2, F2.astype(np.int64)


def grid(nx: int = 4, ny: int = 3, sx: float = 1.0, sy: float = 1.0
         ) -> tuple[np.ndarray, np.ndarray]:
    """A flat ``nx`` × ``ny`` cell rectangle in z = 0, two triangles per cell.

    ``(nx+1)(ny+1)`` vertices (row-major, x fastest), ``2 nx ny`` faces, one boundary loop of
    ``2 (nx + ny)`` edges.

    >>> V, F = grid(2, 1)
    >>> V.shape, F.shape
    ((6, 3), (4, 3))
    """
    xs, ys = np.meshgrid(np.linspace(0, sx, nx + 1), np.linspace(0, sy, ny + 1))
    V = np.stack([xs.ravel(), ys.ravel(), np.zeros(xs.size)], axis=1)
    i, j = np.meshgrid(np.arange(nx), np.arange(ny))
    v00 = (j * (nx + 1) + i).ravel()
    v10, v01 = v00 + 1, v00 + nx + 1
    v11 = v01 + 1
    F = np.concatenate([np.stack([v00, v10, v11], 1), np.stack([v00, v11, v01], 1)])
    return V, F.astype(np.int64)


def square_grid(n: int = 6, h: float = 1.0) -> tuple[np.ndarray, np.ndarray]:
    """An ``n`` × ``n`` vertex planar grid of spacing ``h``: vertex ``i * n + j`` at
    ``(i h, j h, 0)`` (y fastest), two triangles per square.

    >>> V, F = square_grid(3)
    >>> V.shape, F.shape, V[5].tolist()
    ((9, 3), (8, 3), [1.0, 2.0, 0.0])
    """
    xs, ys = np.meshgrid(np.arange(n) * h, np.arange(n) * h, indexing="ij")
    V = np.column_stack([xs.ravel(), ys.ravel(), np.zeros(n * n)])
    i, j = np.meshgrid(np.arange(n - 1), np.arange(n - 1), indexing="ij")
    a = (i * n + j).ravel()
    b, c, d = a + n, a + n + 1, a + 1
    F = np.stack([np.stack([a, b, c], 1), np.stack([a, c, d], 1)], 1).reshape(-1, 3)
    return V, F.astype(np.int64)


def two_tetrahedra(height_a: float = 1.0, height_b: float = 0.5, side: float = 1.0
                   ) -> tuple[np.ndarray, np.ndarray]:
    """The toy shape of the paper's Section 5.3 / Fig. 4: the lateral surfaces of two tetrahedra
    glued on the same equilateral base (a triangular bipyramid).

    Vertices 0, 1, 2: the base (equilateral, side ``side``, centred at the origin in z = 0);
    vertex 3: apex at ``+height_a``; vertex 4: apex at ``-height_b``. 6 faces, closed.

    >>> V, F = two_tetrahedra()
    >>> V.shape, F.shape
    ((5, 3), (6, 3))
    """
    r = side / np.sqrt(3.0)  # circumradius of the equilateral base
    ang = 2 * np.pi * np.arange(3) / 3
    base = np.stack([r * np.cos(ang), r * np.sin(ang), np.zeros(3)], axis=1)
    V = np.concatenate([base, [[0, 0, height_a], [0, 0, -height_b]]])
    F = np.array([[0, 1, 3], [1, 2, 3], [2, 0, 3], [1, 0, 4], [2, 1, 4], [0, 2, 4]],
                 dtype=np.int64)
    return V.astype(np.float64), F


def torus(n_major: int = 12, n_minor: int = 6, R: float = 1.0, r: float = 0.3
          ) -> tuple[np.ndarray, np.ndarray]:
    """A closed torus (genus 1): ``n_major * n_minor`` vertices, twice as many faces.

    >>> V, F = torus(8, 4)
    >>> V.shape, F.shape
    ((32, 3), (64, 3))
    """
    u = 2 * np.pi * np.arange(n_major) / n_major
    v = 2 * np.pi * np.arange(n_minor) / n_minor
    uu, vv = np.meshgrid(u, v, indexing="ij")
    V = np.stack([(R + r * np.cos(vv)) * np.cos(uu), (R + r * np.cos(vv)) * np.sin(uu),
                  r * np.sin(vv)], axis=-1).reshape(-1, 3)
    i, j = np.meshgrid(np.arange(n_major), np.arange(n_minor), indexing="ij")
    a = i * n_minor + j
    b = ((i + 1) % n_major) * n_minor + j
    c = ((i + 1) % n_major) * n_minor + (j + 1) % n_minor
    d = i * n_minor + (j + 1) % n_minor
    F = np.concatenate([np.stack([a, b, c], -1).reshape(-1, 3),
                        np.stack([a, c, d], -1).reshape(-1, 3)])
    return V, F.astype(np.int64)


def two_components(level: int = 1, offset: float = 3.0) -> tuple[np.ndarray, np.ndarray]:
    """Two disjoint icospheres (the second shifted by ``offset`` along x): two components.

    >>> V, F = two_components(0)
    >>> V.shape, F.shape
    ((24, 3), (40, 3))
    """
    V, F = icosphere(level)
    return np.concatenate([V, V + [offset, 0.0, 0.0]]), np.concatenate([F, F + V.shape[0]])


def box(center=(0.0, 0.0, 0.0), size=(1.0, 1.0, 1.0), n: int = 4
        ) -> tuple[np.ndarray, np.ndarray]:
    """A closed axis-aligned box, each side an ``n`` × ``n`` grid, outward triangles.

    >>> V, F = box(n=2)
    >>> V.shape, F.shape
    ((26, 3), (48, 3))
    """
    g = np.linspace(-0.5, 0.5, n + 1)
    verts: dict[tuple, int] = {}
    V, F = [], []

    def vid(p):
        key = tuple(np.round(p, 12))
        if key not in verts:
            verts[key] = len(V)
            V.append(p)
        return verts[key]

    for axis in range(3):
        for sign in (-1.0, 1.0):
            a, b = [k for k in range(3) if k != axis]
            for i in range(n):
                for j in range(n):
                    quad = []
                    for di, dj in ((0, 0), (1, 0), (1, 1), (0, 1)):
                        p = np.zeros(3)
                        p[axis], p[a], p[b] = 0.5 * sign, g[i + di], g[j + dj]
                        quad.append(vid(p))
                    # outward: (a, b, axis) right-handed for sign +1
                    if (sign > 0) == ((a, b, axis) in ((0, 1, 2), (1, 2, 0), (2, 0, 1))):
                        F += [[quad[0], quad[1], quad[2]], [quad[0], quad[2], quad[3]]]
                    else:
                        F += [[quad[0], quad[2], quad[1]], [quad[0], quad[3], quad[2]]]
    V = np.asarray(V) * np.asarray(size, float) + np.asarray(center, float)
    return V, np.asarray(F, dtype=np.int64)


def _union(parts) -> tuple[np.ndarray, np.ndarray]:
    Vs, Fs, off = [], [], 0
    for V, F in parts:
        Vs.append(V)
        Fs.append(F + off)
        off += len(V)
    return np.concatenate(Vs), np.concatenate(Fs)


def quadruped(n: int = 4) -> tuple[np.ndarray, np.ndarray]:
    """A box-modelled four-legged animal, z up, its body along y (TOSCA / SHREC'16 style):
    body 1.2 long, 0.35 wide, legs 0.45 tall, a head at +y, a tail at -y. Separate boxes.

    >>> V, F = quadruped(2)
    >>> [round(float(e), 2) for e in np.ptp(V, axis=0)]
    [0.35, 1.65, 1.0]
    """
    parts = [box((0, 0, 0.65), (0.35, 1.2, 0.4), n)]                     # body
    for x in (-0.12, 0.12):
        for y in (-0.5, 0.5):
            parts.append(box((x, y, 0.225), (0.09, 0.09, 0.45), n))       # legs
    parts.append(box((0, 0.7, 0.9), (0.22, 0.3, 0.2), n))                 # head
    parts.append(box((0, -0.7, 0.8), (0.06, 0.2, 0.06), n))               # tail
    return _union(parts)


def human(n: int = 4) -> tuple[np.ndarray, np.ndarray]:
    """A box-modelled standing human, y up, facing +z (FAUST style), 1.75 tall: legs, torso,
    arms hanging a little out from the body, a head. Separate boxes.

    >>> V, F = human(2)
    >>> [round(float(e), 2) for e in np.ptp(V, axis=0)]
    [0.7, 1.75, 0.25]
    """
    parts = [box((-0.1, 0.42, 0), (0.14, 0.84, 0.16), n), box((0.1, 0.42, 0), (0.14, 0.84, 0.16), n),
             box((0, 1.15, 0), (0.42, 0.62, 0.25), n),                     # torso
             box((0, 1.62, 0), (0.2, 0.26, 0.22), n)]                      # head
    for x in (-0.3, 0.3):
        parts.append(box((x, 1.1, 0), (0.1, 0.7, 0.1), n))                # arms
    return _union(parts)


# --------------------------------------------------------------------------------------------
# writers (exact: %.17g for ascii, float64 for binary PLY)
# --------------------------------------------------------------------------------------------

def bumpy_sphere(level: int = 2) -> tuple[np.ndarray, np.ndarray]:
    """An icosphere with asymmetric bumps: no two vertices look alike (no symmetry)."""
    v, f = icosphere(level)
    r = (1.0 + 0.25 * np.sin(3 * v[:, 0] + 1.0) * np.cos(2 * v[:, 1] + 0.5)
         + 0.15 * v[:, 2] ** 3 + 0.1 * v[:, 0] * v[:, 1])
    return v * r[:, None], f


def moved_copy(v: np.ndarray, f: np.ndarray, seed: int = 3
               ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """A permuted, rotated and translated copy: returns ``(V_B, F_B, a_to_b)`` with B's vertex
    ``a_to_b[i]`` being A's vertex i. A proper rotation, so orientation is kept too."""
    rng = np.random.default_rng(seed)
    perm = rng.permutation(len(v))          # B vertex j = A vertex perm[j]
    inv = np.argsort(perm)                  # A vertex i -> B vertex inv[i]
    q, _ = np.linalg.qr(rng.normal(size=(3, 3)))
    q *= np.sign(np.linalg.det(q))
    return v[perm] @ q.T + np.array([3.0, -1.0, 2.0]), inv[f], inv


def _g(x: float) -> str:
    return f"{x:.17g}"


def _polys(F) -> list[list[int]]:
    return [list(map(int, f)) for f in F]


def write_off(path, V, F, header_extra: str = "") -> Path:
    """ascii OFF; ``F`` may hold polygons of any size."""
    F = _polys(F)
    lines = [f"OFF{header_extra}", f"{len(V)} {len(F)} 0"]
    lines += [" ".join(map(_g, v)) for v in V]
    lines += [" ".join(map(str, [len(f)] + f)) for f in F]
    Path(path).write_text("\n".join(lines) + "\n")
    return Path(path)


def write_obj(path, V, F, corner_style: str = "plain") -> Path:
    """ascii OBJ (1-based); ``corner_style`` 'plain' (``f 1 2 3``), 'vn' (``1//1``) or 'vtvn'."""
    lines = ["# written by tests/meshgen.py"] + ["v " + " ".join(map(_g, v)) for v in V]
    if corner_style != "plain":
        lines += ["vt 0 0", "vn 0 0 1"]
    for f in _polys(F):
        c = [str(i + 1) for i in f]
        if corner_style == "vn":
            c = [x + "//1" for x in c]
        elif corner_style == "vtvn":
            c = [x + "/1/1" for x in c]
        lines.append("f " + " ".join(c))
    Path(path).write_text("\n".join(lines) + "\n")
    return Path(path)


def write_ply(path, V, F, binary: bool = False, big_endian: bool = False,
              vertex_extra: Sequence[str] = (), face_extra: bool = False) -> Path:
    """PLY with double x y z (+ ``vertex_extra`` float properties set to 0.5), an int list
    ``vertex_indices`` (uchar count) and optionally an extra uchar ``red`` per face after it."""
    F = _polys(F)
    fmt = ("binary_big_endian" if big_endian else "binary_little_endian") if binary else "ascii"
    head = ["ply", f"format {fmt} 1.0", "comment meshgen", f"element vertex {len(V)}",
            "property double x", "property double y", "property double z"]
    head += [f"property float {name}" for name in vertex_extra]
    head += [f"element face {len(F)}", "property list uchar int vertex_indices"]
    if face_extra:
        head.append("property uchar red")
    head.append("end_header")
    out = ("\n".join(head) + "\n").encode()
    if not binary:
        body = [" ".join([_g(x) for x in v] + ["0.5"] * len(vertex_extra)) for v in V]
        body += [" ".join(map(str, [len(f)] + f + ([7] if face_extra else []))) for f in F]
        out += ("\n".join(body) + "\n").encode()
    else:
        e = ">" if big_endian else "<"
        parts = []
        for v in V:
            parts.append(struct.pack(e + "3d", *map(float, v)))
            parts.append(struct.pack(e + "f" * len(vertex_extra), *[0.5] * len(vertex_extra)))
        for f in F:
            parts.append(struct.pack(e + "B" + "i" * len(f), len(f), *f))
            if face_extra:
                parts.append(struct.pack("B", 7))
        out += b"".join(parts)
    Path(path).write_bytes(out)
    return Path(path)


def write_stl(path, V, F, binary: bool = True, header: bytes = b"meshgen binary stl") -> Path:
    """STL triangle soup (binary float32 or ascii %.17g); normals are written as 0."""
    V = np.asarray(V, np.float64)
    F = np.asarray(F, np.int64)
    if binary:
        rec = np.zeros(len(F), dtype=[("n", "<f4", (3,)), ("v", "<f4", (3, 3)), ("a", "<u2")])
        rec["v"] = V[F]
        Path(path).write_bytes(header[:80].ljust(80, b" ") + struct.pack("<I", len(F))
                               + rec.tobytes())
    else:
        lines = ["solid meshgen"]
        for f in F:
            lines += ["  facet normal 0 0 0", "    outer loop"]
            lines += ["      vertex " + " ".join(map(_g, V[i])) for i in f]
            lines += ["    endloop", "  endfacet"]
        lines.append("endsolid meshgen")
        Path(path).write_text("\n".join(lines) + "\n")
    return Path(path)


def write_cat_lion(root, level: int = 2) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """A ``cat_lion_pyFM`` data folder under ``root`` in the evaluation's layout: the lion is a
    bumpy sphere, the cat its moved copy, ``lion2cat`` the true map (0-based). Returns the
    lion's ``(V, F)`` and the map."""
    va, fa = bumpy_sphere(level)
    vb, fb, a_to_b = moved_copy(va, fa)
    cl = Path(root) / "cat_lion_pyFM"
    cl.mkdir(parents=True, exist_ok=True)
    write_off(cl / "lion-00.off", va, fa)
    write_off(cl / "cat-00.off", vb, fb)
    (cl / "lion2cat").write_text("\n".join(str(int(i)) for i in a_to_b) + "\n")
    return va, fa, a_to_b

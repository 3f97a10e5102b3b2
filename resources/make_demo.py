#!/usr/bin/env python3
"""Generate the bundled demo pair: one articulated figure in two poses, identity ground truth.

The figure is box-modelled: a coarse quad *cage* (a torso box with limbs, neck and head made by
extruding faces) that is posed by rotating its rings about joints, then smoothed by two
Catmull-Clark subdivisions and split into triangles. Posing happens on the cage and the
subdivision only depends on the cage's connectivity, so both poses have the SAME vertices in the
SAME order and the same faces: the ground-truth correspondence is the identity. Joints rotate
their ring by half the joint angle and the limb beyond it by the full angle, so each limb is
moved rigidly and only the few rings at a joint stretch: the pair is near-isometric.

Only numpy is needed. ``--render PNG`` also draws both poses with pyvista (off screen).

Usage::

    python resources/make_demo.py                 # writes resources/demo_a.ply, demo_b.ply
    python resources/make_demo.py --check         # compare with the committed files, exit 1 if not equal
    python resources/make_demo.py --render resources/demo.png
"""
from __future__ import annotations

import argparse
import sys
from collections import deque
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
#: Height of the figure in its rest pose, in metres (FAUST-like units).
HEIGHT = 1.75
SUBDIVISIONS = 2

# The figure faces -y; +x is its left side; z is up. Rest pose: a T-pose.
FRONT = np.array([0.0, -1.0, 0.0])


# ----------------------------------------------------------------------------- the cage
@dataclass
class Cage:
    """A closed quad mesh under construction, with the bone that moves each vertex.

    ``bone[i]`` names the bone of vertex ``i``; ``half[i]`` says the vertex sits on the joint of
    that bone and turns by half the joint's rotation (a smooth bend instead of a crease).
    """

    verts: list = field(default_factory=list)
    faces: list = field(default_factory=list)
    bone: list = field(default_factory=list)
    half: list = field(default_factory=list)
    #: bone name -> (parent name or None, joint pivot in the rest pose)
    bones: dict = field(default_factory=dict)

    def add_vertex(self, p, bone, half=False) -> int:
        self.verts.append(np.asarray(p, dtype=np.float64))
        self.bone.append(bone)
        self.half.append(half)
        return len(self.verts) - 1

    def normal(self, fid: int) -> np.ndarray:
        p = np.array([self.verts[i] for i in self.faces[fid]])
        n = np.cross(p[2] - p[0], p[3] - p[1])
        return n / np.linalg.norm(n)

    def extrude(self, fid: int, direction, length: float, scale: float, bone: str,
                half: bool = False) -> list[int]:
        """Push face ``fid`` out along ``direction``; return the ids of the 4 new side faces.

        The face keeps its id (it becomes the cap); its ring is scaled about its centre.
        """
        old = list(self.faces[fid])
        p = np.array([self.verts[i] for i in old])
        c = p.mean(axis=0)
        d = np.asarray(direction, dtype=np.float64)
        d = d / np.linalg.norm(d)
        new = [self.add_vertex(c + (q - c) * scale + d * length, bone, half) for q in p]
        self.faces[fid] = new
        sides = []
        for k in range(4):  # (a, b, b', a') keeps the outward orientation of (a, b, c, d)
            a, b = old[k], old[(k + 1) % 4]
            self.faces.append([a, b, new[(k + 1) % 4], new[k]])
            sides.append(len(self.faces) - 1)
        return sides

    def ring_centre(self, fid: int) -> np.ndarray:
        return np.mean([self.verts[i] for i in self.faces[fid]], axis=0)

    def face_towards(self, fids, direction) -> int:
        return max(fids, key=lambda f: float(self.normal(f) @ direction))

    def arrays(self):
        return np.array(self.verts), np.array(self.faces, dtype=np.int64)


def _box(cage: Cage, lo, hi, cells, bone: str) -> dict:
    """The surface of an axis-aligned box split into ``cells`` quads per axis.

    Returns a dict (axis, side, i, j) -> face id for picking faces to extrude.
    """
    lo, hi, cells = np.asarray(lo, float), np.asarray(hi, float), np.asarray(cells)
    index = {}

    def vid(ijk):
        ijk = tuple(int(t) for t in ijk)
        if ijk not in index:
            index[ijk] = cage.add_vertex(lo + (hi - lo) * np.array(ijk) / cells, bone)
        return index[ijk]

    centre = (lo + hi) / 2
    lookup = {}
    for axis in range(3):
        u, v = [a for a in range(3) if a != axis]
        for side in (0, 1):
            for i in range(cells[u]):
                for j in range(cells[v]):
                    corners = []
                    for du, dv in ((0, 0), (1, 0), (1, 1), (0, 1)):
                        ijk = [0, 0, 0]
                        ijk[axis] = side * cells[axis]
                        ijk[u], ijk[v] = i + du, j + dv
                        corners.append(vid(ijk))
                    cage.faces.append(corners)
                    fid = len(cage.faces) - 1
                    fc = cage.ring_centre(fid)
                    if cage.normal(fid) @ (fc - centre) < 0:  # make it point outwards
                        cage.faces[fid] = corners[::-1]
                    lookup[(axis, side, i, j)] = fid
    return lookup


def _limb(cage: Cage, fid: int, direction, segments, parent: str):
    """Extrude a chain of ``(length, scale, bone, joint)`` segments from face ``fid``.

    A segment with ``joint=True`` starts bone ``bone``: its ring is the joint (half rotation,
    pivot at the ring's centre) and later segments of the same bone move rigidly with it.
    Returns the side faces of the last segment.
    """
    sides = []
    for length, scale, bone, joint in segments:
        sides = cage.extrude(fid, direction, length, scale, bone, half=joint)
        if joint:
            cage.bones[bone] = (parent, cage.ring_centre(fid))
            parent = bone
    return sides


def build_cage() -> Cage:
    """The rest-pose cage (T-pose), in cage units (about 8.5 units tall)."""
    cage = Cage()
    cage.bones["pelvis"] = (None, np.zeros(3))
    # Torso: 3 wide (x), 1 deep (y), 3 high (z). Legs hang from the two outer bottom cells,
    # the neck rises from the middle top cell, arms leave from the top side cells.
    box = _box(cage, [-1.5, -0.5, 0.0], [1.5, 0.5, 3.0], [3, 1, 3], "pelvis")
    # A waist and a narrower pelvis; the upper two vertex levels belong to the spine (waist bend).
    for i, p in enumerate(cage.verts):
        p[0] *= {0.0: 0.95, 1.0: 0.82, 2.0: 0.97, 3.0: 1.0}[float(p[2])]
        if p[2] > 1.5:
            cage.bone[i] = "spine"
            cage.half[i] = p[2] < 2.5
    cage.bones["spine"] = ("pelvis", np.array([0.0, 0.0, 2.0]))

    neck = box[(2, 1, 1, 0)]        # top face, middle cell
    _limb(cage, neck, [0, 0, 1], [
        (0.30, 0.55, "neck", True),
        (0.25, 1.70, "neck", False),
        (0.85, 1.00, "neck", False),
        (0.30, 0.65, "neck", False),
    ], parent="spine")
    for sign, name in ((1, "l"), (-1, "r")):
        # arm: side face of the top row (x = +-1.5, z in [2, 3])
        arm = box[(0, 1 if sign > 0 else 0, 0, 2)]
        _limb(cage, arm, [sign, 0, 0], [
            (0.30, 0.80, f"{name}_shoulder", True),
            (1.05, 0.88, f"{name}_shoulder", False),
            (0.40, 0.95, f"{name}_elbow", True),
            (0.95, 0.85, f"{name}_elbow", False),
            (0.30, 0.90, f"{name}_wrist", True),
            (0.45, 1.15, f"{name}_wrist", False),
            (0.25, 0.60, f"{name}_wrist", False),
        ], parent="spine")
        # leg: bottom face of the outer cell (x in [0.5, 1.5] or [-1.5, -0.5])
        leg = box[(2, 0, 2 if sign > 0 else 0, 0)]
        sides = _limb(cage, leg, [0, 0, -1], [
            (0.35, 0.95, f"{name}_hip", True),
            (1.45, 0.85, f"{name}_hip", False),
            (0.40, 0.95, f"{name}_knee", True),
            (1.25, 0.80, f"{name}_knee", False),
            (0.30, 0.95, f"{name}_ankle", True),
        ], parent="pelvis")
        toe = cage.face_towards(sides, FRONT)
        cage.extrude(toe, FRONT, 0.65, 0.75, f"{name}_ankle")
    return cage


# ----------------------------------------------------------------------------- posing
def _rotation(rotvec) -> np.ndarray:
    """Rotation matrix of a rotation vector (axis * angle in radians), Rodrigues' formula."""
    r = np.asarray(rotvec, dtype=np.float64)
    theta = float(np.linalg.norm(r))
    if theta == 0.0:
        return np.eye(3)
    k = r / theta
    kx = np.array([[0, -k[2], k[1]], [k[2], 0, -k[0]], [-k[1], k[0], 0]])
    return np.eye(3) + np.sin(theta) * kx + (1 - np.cos(theta)) * (kx @ kx)


def _deg(axis, angle):
    return np.asarray(axis, dtype=np.float64) * np.deg2rad(angle)


#: Joint rotations (rotation vectors in the rest frame) of the two poses.
#: Pose A: relaxed A-pose. Pose B: a step forward while waving.
POSES = {
    "a": {
        "l_shoulder": _deg([0, 1, 0], 45), "r_shoulder": _deg([0, 1, 0], -45),
        "l_elbow": _deg([0, 0, 1], -15), "r_elbow": _deg([0, 0, 1], 15),
        "l_hip": _deg([0, 1, 0], -6), "r_hip": _deg([0, 1, 0], 6),
    },
    "b": {
        "spine": _deg([0, 0, 1], 12) + _deg([0, 1, 0], -6),
        "neck": _deg([0, 0, 1], -30) + _deg([1, 0, 0], 8),
        "l_shoulder": _deg([0, 1, 0], -15), "l_elbow": _deg([0, 1, 0], -80),
        "l_wrist": _deg([0, 1, 0], -15),
        "r_shoulder": _deg([0, 1, 0], -55) + _deg([0, 0, 1], 20), "r_elbow": _deg([0, 0, 1], 60),
        "r_hip": _deg([1, 0, 0], -45), "r_knee": _deg([1, 0, 0], 65),
        "r_ankle": _deg([1, 0, 0], -15),
        "l_hip": _deg([1, 0, 0], 15), "l_knee": _deg([1, 0, 0], 20),
    },
}


def pose_cage(cage: Cage, pose: dict) -> np.ndarray:
    """Vertex positions of the cage with the joints of ``pose`` rotated (forward kinematics)."""
    world: dict[str, tuple[np.ndarray, np.ndarray]] = {}  # bone -> (R, t): x -> R x + t

    def local(name, fraction):
        pivot = cage.bones[name][1]
        rot = _rotation(fraction * np.asarray(pose.get(name, np.zeros(3))))
        return rot, pivot - rot @ pivot

    def parent_of(name):
        parent = cage.bones[name][0]
        return (np.eye(3), np.zeros(3)) if parent is None else transform(parent)

    def transform(name):
        if name not in world:
            pr, pt = parent_of(name)
            lr, lt = local(name, 1.0)
            world[name] = (pr @ lr, pr @ lt + pt)
        return world[name]

    out = np.empty((len(cage.verts), 3))
    for i, (p, name, half) in enumerate(zip(cage.verts, cage.bone, cage.half)):
        if half:
            pr, pt = parent_of(name)
            lr, lt = local(name, 0.5)
            rot, t = pr @ lr, pr @ lt + pt
        else:
            rot, t = transform(name)
        out[i] = rot @ p + t
    return out


# ----------------------------------------------------------------------------- subdivision
def catmull_clark(verts: np.ndarray, quads: np.ndarray):
    """One Catmull-Clark step on a closed quad mesh; returns (vertices, quads).

    New vertices are ordered: moved old vertices, then edge points (in sorted edge order), then
    face points, so the result depends only on the input's connectivity and positions.
    """
    nv, nf = len(verts), len(quads)
    face_pts = verts[quads].mean(axis=1)
    directed = np.stack([quads, np.roll(quads, -1, axis=1)], axis=-1).reshape(-1, 2)
    edges, edge_of = np.unique(np.sort(directed, axis=1), axis=0, return_inverse=True)
    edge_of = edge_of.reshape(nf, 4)           # edge_of[f, k]: edge from corner k to k+1
    ne = len(edges)
    adj_face_sum = np.zeros((ne, 3))
    np.add.at(adj_face_sum, edge_of.ravel(), np.repeat(face_pts, 4, axis=0))
    edge_pts = (verts[edges[:, 0]] + verts[edges[:, 1]] + adj_face_sum) / 4.0

    valence = np.bincount(edges.ravel(), minlength=nv).astype(np.float64)
    f_sum = np.zeros((nv, 3))
    np.add.at(f_sum, quads.ravel(), np.repeat(face_pts, 4, axis=0))
    mid = (verts[edges[:, 0]] + verts[edges[:, 1]]) / 2.0
    r_sum = np.zeros((nv, 3))
    np.add.at(r_sum, edges[:, 0], mid)
    np.add.at(r_sum, edges[:, 1], mid)
    n = valence[:, None]  # closed manifold: as many faces as edges at a vertex
    moved = (f_sum / n + 2.0 * r_sum / n + (n - 3.0) * verts) / n

    new_verts = np.concatenate([moved, edge_pts, face_pts])
    fid = nv + ne + np.arange(nf)
    new_quads = np.concatenate([
        np.stack([quads[:, k], nv + edge_of[:, k], fid, nv + edge_of[:, (k - 1) % 4]], axis=1)
        for k in range(4)])
    # Keep the children of one coarse face together (better memory locality downstream).
    order = np.argsort(np.tile(np.arange(nf), 4), kind="stable")
    return new_verts, new_quads[order]


def triangulate(quads: np.ndarray, verts: np.ndarray) -> np.ndarray:
    """Split each quad along its shorter diagonal (measured on ``verts``)."""
    a, b, c, d = quads.T
    d02 = np.linalg.norm(verts[a] - verts[c], axis=1)
    d13 = np.linalg.norm(verts[b] - verts[d], axis=1)
    use02 = d02 <= d13
    t1 = np.where(use02[:, None], np.stack([a, b, c], 1), np.stack([a, b, d], 1))
    t2 = np.where(use02[:, None], np.stack([a, c, d], 1), np.stack([b, c, d], 1))
    return np.stack([t1, t2], axis=1).reshape(-1, 3)


# ----------------------------------------------------------------------------- the demo pair
def make_pair():
    """The demo pair ``(vertices_a, vertices_b, faces)``; faces are shared (identity map).

    Examples
    --------
    >>> va, vb, f = make_pair()
    >>> va.shape == vb.shape, f.shape[1]
    (True, 3)
    """
    cage = build_cage()
    rest, quads = cage.arrays()
    posed = {}
    for name in ("rest", "a", "b"):
        v = rest if name == "rest" else pose_cage(cage, POSES[name])
        q = quads
        for _ in range(SUBDIVISIONS):
            v, q = catmull_clark(v, q)
        posed[name] = v
    faces = triangulate(q, posed["rest"])  # chosen once: same triangles in every pose
    scale = HEIGHT / np.ptp(posed["rest"][:, 2])
    out = []
    for name in ("a", "b"):
        v = posed[name] * scale
        # Stand on z = 0, centred in x and y (a rigid move: isometry untouched).
        lo, hi = v.min(axis=0), v.max(axis=0)
        v = v - np.array([(lo[0] + hi[0]) / 2, (lo[1] + hi[1]) / 2, lo[2]])
        out.append(np.round(v, 12) + 0.0)  # round: identical files across platforms' last bits
    return out[0], out[1], faces


# ----------------------------------------------------------------------------- PLY i/o
def write_ply(path, vertices: np.ndarray, faces: np.ndarray, comment: str = "") -> None:
    """Write a binary little-endian PLY (double coordinates, int32 triangle indices)."""
    header = ["ply", "format binary_little_endian 1.0"]
    if comment:
        header.append(f"comment {comment}")
    header += [f"element vertex {len(vertices)}",
               "property double x", "property double y", "property double z",
               f"element face {len(faces)}", "property list uchar int vertex_indices",
               "end_header"]
    face_rec = np.zeros(len(faces), dtype=[("n", "u1"), ("i", "<i4", (3,))])
    face_rec["n"] = 3
    face_rec["i"] = faces
    data = ("\n".join(header) + "\n").encode("ascii")
    data += np.ascontiguousarray(vertices, dtype="<f8").tobytes() + face_rec.tobytes()
    tmp = Path(str(path) + ".tmp")
    tmp.write_bytes(data)
    tmp.replace(path)


def read_ply(path):
    """Read back a PLY written by :func:`write_ply` (only that layout); returns (V, F)."""
    raw = Path(path).read_bytes()
    end = raw.index(b"end_header\n") + len(b"end_header\n")
    header = raw[:end].decode("ascii").splitlines()
    if "format binary_little_endian 1.0" not in header:
        raise ValueError(f"{path}: not a binary little-endian PLY")
    counts = {ln.split()[1]: int(ln.split()[2]) for ln in header if ln.startswith("element")}
    nv, nf = counts["vertex"], counts["face"]
    v = np.frombuffer(raw, dtype="<f8", count=3 * nv, offset=end).reshape(nv, 3)
    rec = np.frombuffer(raw, dtype=[("n", "u1"), ("i", "<i4", (3,))], count=nf,
                        offset=end + 24 * nv)
    if not (rec["n"] == 3).all():
        raise ValueError(f"{path}: faces are not all triangles")
    return v.copy(), rec["i"].astype(np.int64)


# ----------------------------------------------------------------------------- checks
def mesh_report(vertices: np.ndarray, faces: np.ndarray) -> dict:
    """Topology and quality facts: boundary and non-manifold edges, components, genus, areas."""
    nv = len(vertices)
    directed = np.concatenate([faces[:, [0, 1]], faces[:, [1, 2]], faces[:, [2, 0]]])
    und, counts = np.unique(np.sort(directed, axis=1), axis=0, return_counts=True)
    dir_unique = len(np.unique(directed, axis=0))
    # components by breadth-first search over the edge graph (numpy only, no scipy)
    nbrs = [[] for _ in range(nv)]
    for i, j in und:
        nbrs[i].append(j)
        nbrs[j].append(i)
    label = np.full(nv, -1)
    ncomp = 0
    for s in range(nv):
        if label[s] >= 0:
            continue
        label[s] = ncomp
        queue = deque([s])
        while queue:
            u = queue.popleft()
            for w in nbrs[u]:
                if label[w] < 0:
                    label[w] = ncomp
                    queue.append(w)
        ncomp += 1
    # vertex manifoldness: the faces around each vertex form a single fan (one link cycle)
    link = [dict() for _ in range(nv)]
    for a, b, c in faces:
        link[a][b] = c
        link[b][c] = a
        link[c][a] = b
    bad_vertices = 0
    for v in range(nv):
        nxt = link[v]
        if not nxt:
            bad_vertices += 1
            continue
        start = next(iter(nxt))
        cur, steps = nxt[start], 1
        while cur != start and cur in nxt and steps <= len(nxt):
            cur, steps = nxt[cur], steps + 1
        bad_vertices += int(cur != start or steps != len(nxt))
    cross = np.cross(vertices[faces[:, 1]] - vertices[faces[:, 0]],
                     vertices[faces[:, 2]] - vertices[faces[:, 0]])
    areas = 0.5 * np.linalg.norm(cross, axis=1)
    chi = nv - len(und) + len(faces)
    return {
        "vertices": nv, "faces": len(faces), "edges": len(und),
        "boundary_edges": int((counts == 1).sum()),
        "nonmanifold_edges": int((counts > 2).sum()),
        "consistently_oriented": bool(dir_unique == len(directed)),
        "nonmanifold_vertices": bad_vertices,
        "components": ncomp,
        "genus": (2 * ncomp - chi) // 2,
        "min_face_area": float(areas.min()),
        "signed_volume": float(np.einsum("ij,ij->i", vertices[faces[:, 0]], cross).sum() / 6),
    }


def edge_distortion(va: np.ndarray, vb: np.ndarray, faces: np.ndarray) -> np.ndarray:
    """Relative edge-length change |l_b / l_a - 1| per undirected edge."""
    e = np.unique(np.sort(np.concatenate([faces[:, [0, 1]], faces[:, [1, 2]],
                                          faces[:, [2, 0]]]), axis=1), axis=0)
    la = np.linalg.norm(va[e[:, 0]] - va[e[:, 1]], axis=1)
    lb = np.linalg.norm(vb[e[:, 0]] - vb[e[:, 1]], axis=1)
    return np.abs(lb / la - 1.0)


def validate(va, vb, faces) -> list[str]:
    """Problems that would make the pair unfit as a demo (empty list when it is fine)."""
    problems = []
    for name, v in (("demo_a", va), ("demo_b", vb)):
        r = mesh_report(v, faces)
        if r["boundary_edges"] or r["nonmanifold_edges"] or r["nonmanifold_vertices"]:
            problems.append(f"{name}: not a closed manifold: {r}")
        if r["components"] != 1 or r["genus"] != 0 or not r["consistently_oriented"]:
            problems.append(f"{name}: not one oriented sphere-like component: {r}")
        if r["min_face_area"] <= 1e-10 or r["signed_volume"] <= 0:
            problems.append(f"{name}: degenerate or inside-out faces: {r}")
    return problems


# ----------------------------------------------------------------------------- picture
def render(path, va, vb, faces, size=(1400, 800)) -> None:
    """Both poses side by side, coloured by the same per-vertex field (identity correspondence)."""
    import pyvista as pv

    cells = np.hstack([np.full((len(faces), 1), 3), faces]).ravel()
    # A field that varies over the whole body: position along the rest-pose limbs.
    field_ = va[:, 2] + 0.6 * va[:, 0]
    plotter = pv.Plotter(off_screen=True, window_size=size, shape=(1, 2), border=False)
    for col, (v, title) in enumerate(((va, "demo_a.ply"), (vb, "demo_b.ply"))):
        plotter.subplot(0, col)
        mesh = pv.PolyData(v, cells)
        mesh["vertex field"] = field_
        plotter.add_mesh(mesh, scalars="vertex field", cmap="viridis", smooth_shading=True,
                         show_scalar_bar=False, show_edges=False)
        plotter.add_text(title, font_size=12, color="black")
        plotter.camera_position = [(2.2, -3.2, 1.4), (0.0, 0.0, 0.85), (0, 0, 1)]
    plotter.set_background("white")
    plotter.screenshot(str(path))
    plotter.close()


# ----------------------------------------------------------------------------- main
def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", type=Path, default=HERE, help="folder for demo_a.ply, demo_b.ply")
    ap.add_argument("--check", action="store_true",
                    help="compare the files in --out with a fresh generation, write nothing")
    ap.add_argument("--render", type=Path, metavar="PNG", help="also draw both poses (pyvista)")
    args = ap.parse_args(argv)

    va, vb, faces = make_pair()
    problems = validate(va, vb, faces)
    if problems:
        print("\n".join(problems), file=sys.stderr)
        return 1
    dist = edge_distortion(va, vb, faces)
    print(f"{len(va)} vertices, {len(faces)} faces; edge-length change between poses: "
          f"median {np.median(dist):.2%}, 95th percentile {np.percentile(dist, 95):.2%}, "
          f"max {dist.max():.2%}")
    paths = [args.out / "demo_a.ply", args.out / "demo_b.ply"]
    if args.check:
        ok = True
        for p, v in zip(paths, (va, vb)):
            rv, rf = read_ply(p)
            same = rv.shape == v.shape and np.allclose(rv, v, rtol=0, atol=1e-9) \
                and np.array_equal(rf, faces)
            print(f"{p}: {'matches' if same else 'DIFFERS from'} make_demo.py")
            ok &= same
        return 0 if ok else 1
    comment = "DEP Viewer demo figure (resources/make_demo.py); correspondence = identity"
    write_ply(paths[0], va, faces, comment + "; pose a")
    write_ply(paths[1], vb, faces, comment + "; pose b")
    print("wrote", *paths)
    if args.render:
        render(args.render, va, vb, faces)
        print("wrote", args.render)
    return 0


if __name__ == "__main__":
    sys.exit(main())

"""The orientation decision of a functional map: candidate point maps, their energy, the choice.

Intrinsic descriptors leave a near-symmetric body's mirror image almost as cheap as the truth,
and a map often comes out with one limb mirrored (a hand sent to the other hand). Such a map is
not isometric: the mirrored limb is far from where it should be relative to the rest of the body.
So each candidate is measured twice (docs/SPEC.md §5.4):

* its **distortion** (the energy): for :data:`N_ANCHORS` farthest-point anchors s on A, how far
  ``d_B(T x, T s)`` is from ``d_A(x, s)`` (geodesics in units of sqrt(area)), the median over the
  anchors per vertex, the mean over A's vertices;
* its **orientation consistency** (:func:`dep_core.correspondence.orientation.orientation_consistency`).

A candidate is **repaired** (:func:`repair`): every vertex whose images' distances to the
reliable anchors (the half of the anchors with the smallest distortion) are matched better
elsewhere on B moves there, and ZoomOut smooths the result. The map kept is the most
orientation-consistent candidate whose distortion is within :data:`COMPETITIVE` of the lowest.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..core.matching import nearest_neighbours
from ..core.mesh import Mesh
from .landmarks import pin

#: Farthest-point anchors on A for the distortion.
N_ANCHORS = 64
#: A vertex moves only if its distance signature is matched better by this much (sqrt(area)).
SWITCH_MARGIN = 0.02
#: The share of anchors (the least distorted) whose images are trusted when repairing.
RELIABLE_SHARE = 0.5
#: Repair rounds per candidate (each followed by ZoomOut).
REPAIR_ROUNDS = 2
#: A repair that moves less than this share of A's vertices is not pursued.
MIN_MOVED = 0.01
#: ZoomOut after a repair runs its intermediate steps on this many vertices of A.
REPAIR_SUBSAMPLE = 2000
#: A candidate is competitive when its distortion is at most (1 + this) times the lowest.
COMPETITIVE = 0.1


@dataclass
class Anchors:
    """Farthest-point samples of A and their geodesic rows, in units of sqrt(area of A)."""

    vertices: np.ndarray     # (n,)
    rows: np.ndarray         # (n, N_A) float64


def _rows(mesh: Mesh, vertices, distances) -> np.ndarray:
    from ..core.geodesics import geodesic_rows

    v = np.asarray(vertices, dtype=np.int64)
    rows = distances[v] if distances is not None else geodesic_rows(mesh, v)
    out = np.asarray(rows, dtype=np.float64) / np.sqrt(mesh.total_area)
    out[~np.isfinite(out)] = np.sqrt(mesh.n_vertices)   # another component: far away
    return out


def anchors(mesh_a: Mesh, n: int = N_ANCHORS, distances: np.ndarray | None = None) -> Anchors:
    """``n`` anchors of A spread by farthest-point sampling (in space, from vertex 0:
    deterministic and cheap) and their geodesic rows (one multi-source search).

    Examples
    --------
    >>> import dep_core
    >>> m = dep_core.mesh_from_arrays(*dep_core.icosphere(2))
    >>> a = anchors(m, 8)
    >>> a.vertices.shape, a.rows.shape, len(set(a.vertices.tolist()))
    ((8,), (8, 162), 8)
    """
    V = mesh_a.vertices
    n = min(n, mesh_a.n_vertices)
    idx = [0]
    nearest = np.linalg.norm(V - V[0], axis=1)
    while len(idx) < n:
        j = int(np.argmax(nearest))
        idx.append(j)
        nearest = np.minimum(nearest, np.linalg.norm(V - V[j], axis=1))
    idx = np.asarray(idx)
    return Anchors(idx, _rows(mesh_a, idx, distances))


def distortion(anch: Anchors, mesh_b: Mesh, target: np.ndarray,
               distances_b: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Per vertex x of A, ``median_s |d_A(x, s) − d_B(T x, T s)|`` over the anchors s, and the
    rows ``d_B(T s, ·)`` (n, N_B) it used."""
    rows_b = _rows(mesh_b, np.asarray(target)[anch.vertices], distances_b)
    return np.median(np.abs(anch.rows - rows_b[:, target]), axis=0), rows_b


def repair(anch: Anchors, mesh_b: Mesh, target: np.ndarray,
           distances_b: np.ndarray | None = None, landmarks: np.ndarray | None = None
           ) -> np.ndarray:
    """The map with each vertex whose distances to the reliable anchors are better matched
    elsewhere on B moved there (before any smoothing; landmarks kept)."""
    per_vertex, rows_b = distortion(anch, mesh_b, target, distances_b)
    at_anchor = per_vertex[anch.vertices]
    reliable = at_anchor <= np.quantile(at_anchor, RELIABLE_SHARE)
    # the vertex of B whose distances to the reliable anchors' images best match x's
    sig, _ = nearest_neighbours(anch.rows[reliable].T, rows_b[reliable].T)
    moved = np.median(np.abs(anch.rows - rows_b[:, sig]), axis=0) + SWITCH_MARGIN < per_vertex
    return pin(np.where(moved, sig, target), landmarks)


@dataclass
class Candidate:
    """One candidate point map and its measures."""

    name: str
    k: int
    C: np.ndarray
    target: np.ndarray
    distance: np.ndarray
    consistency: float = float("nan")
    distortion: float = float("nan")

    def summary(self) -> dict:
        return {"name": self.name, "k": self.k, "consistency": self.consistency,
                "distortion": self.distortion}


def choose(cands: list[Candidate]) -> Candidate:
    """The most orientation-consistent candidate among those whose distortion is within
    :data:`COMPETITIVE` of the lowest (the first such in order on a tie).

    Examples
    --------
    >>> c = lambda n, o, d: Candidate(n, 30, None, None, None, o, d)
    >>> choose([c("a", 0.9, 0.05), c("b", 0.95, 0.2), c("c", 0.93, 0.052)]).name
    'c'
    """
    low = min(c.distortion for c in cands)
    ok = [c for c in cands if c.distortion <= (1.0 + COMPETITIVE) * low]
    return max(ok, key=lambda c: c.consistency)


def decide(cands: list[Candidate], ba, bb, refine, distances_a=None, distances_b=None,
           lm: np.ndarray | None = None, report=None) -> Candidate:
    """The orientation decision of :func:`dep_core.correspondence.fmaps.fmap_match`: measure
    every size's map (``cands``, refined to ``k_sel``), add its repaired versions (``cands``
    grows), choose; returns the winner. ``refine(point_map, k)``: the functional map of a
    repaired point map at size ``k``, refined (ZoomOut) to ``k_sel`` -> ``(C, target,
    distance)`` — passed in by fmaps, which this module must not import (no cycle);
    ``lm``: landmarks; ``report``: a :class:`dep_core.core.progress.Reporter`."""
    from .orientation import orientation_consistency

    report = report or (lambda *_: None)
    mesh_a, mesh_b = ba.mesh, bb.mesh
    anch = anchors(mesh_a, distances=distances_a)

    def measure(c):
        c.consistency = orientation_consistency(mesh_a, mesh_b, c.target)
        c.distortion = float(distortion(anch, mesh_b, c.target, distances_b)[0].mean())
        return c

    sizes = list(cands)
    for i, c in enumerate(sizes):
        measure(c)
        cur = c
        for r in range(REPAIR_ROUNDS):
            report((i * REPAIR_ROUNDS + r) / (len(sizes) * REPAIR_ROUNDS),
                   f"orientation: repairing k = {c.k}")
            moved = repair(anch, mesh_b, cur.target, distances_b, lm)
            if np.mean(moved != cur.target) < MIN_MOVED:   # nothing to repair
                break
            C, tgt, dist = refine(moved, c.k)
            cur = measure(Candidate(f"k={c.k} repaired x{r + 1}", c.k, C, tgt, dist))
            cands.append(cur)
    report(1.0, "orientation: decided")
    return choose(cands)

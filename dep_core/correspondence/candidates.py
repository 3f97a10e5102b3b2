"""The orientation decision of a functional map: candidate point maps, their energy, the choice.

Intrinsic descriptors leave a near-symmetric body's mirror image almost as cheap as the truth,
and a map often comes out with one limb mirrored (a hand sent to the other hand). Such a map is
not isometric: the mirrored limb is far from where it should be relative to the rest of the body.
So each candidate is measured three times (docs/SPEC.md §5.4):

* its **distortion**: for :data:`N_ANCHORS` farthest-point anchors s on A, how far
  ``d_B(T x, T s)`` is from ``d_A(x, s)`` (geodesics in units of sqrt(area)), the mean over the
  anchors and A's vertices (a mirrored limb is far from every anchor, and every vertex is far
  from an anchor in it);
* its **orientation consistency** (:func:`dep_core.correspondence.orientation.orientation_consistency`);
* its **descriptor residual**: the mean over A's vertices of ``‖f_A(x) − f_B(T x)‖`` in the
  pooled z-scored descriptors the map was solved with.

A candidate is **repaired** (:func:`repair`): every vertex whose images' distances to the
reliable anchors (the half of the anchors with the smallest per-vertex median distortion) are
matched better elsewhere on B moves there, and ZoomOut smooths the result. The repair lowers the
very distortion it is steered by, so the distortion alone cannot judge it (on a pair far from
isometric a repaired map had the lowest distortion and a larger error); the descriptors, which
the repair does not look at, do. But a repaired map, smoothed on a subsample, always has a larger
residual than the map it came from, however right it is, so the residual only compares like with
like: an unrepaired map competes only when no repair lowered the distortion below its own (else
its mirrored limb could win on descriptors that cannot see it). The map kept (:func:`choose`):
of those candidates, among the ones whose consistency is within :data:`CONSISTENCY_MARGIN` of the
highest (a whole mirror image is isometric, only its consistency tells) and whose distortion is
within :data:`COMPETITIVE` of the lowest of those (a mirrored limb is not), the one with the
smallest descriptor residual.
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
COMPETITIVE = 0.2
#: A candidate is eligible when its orientation consistency is at least the highest minus this
#: (good maps differ by a few hundredths, a whole mirror image sits near 0).
CONSISTENCY_MARGIN = 0.1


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


def deviations(anch: Anchors, mesh_b: Mesh, target: np.ndarray,
               distances_b: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
    """``|d_A(x, s) − d_B(T x, T s)|`` (n, N_A) for the anchors s and A's vertices x, and the
    rows ``d_B(T s, ·)`` (n, N_B) it used."""
    rows_b = _rows(mesh_b, np.asarray(target)[anch.vertices], distances_b)
    return np.abs(anch.rows - rows_b[:, target]), rows_b


def distortion(anch: Anchors, mesh_b: Mesh, target: np.ndarray,
               distances_b: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Per vertex x of A, ``median_s |d_A(x, s) − d_B(T x, T s)|`` over the anchors s (the
    repair's per-vertex measure), and the rows ``d_B(T s, ·)`` (n, N_B) it used."""
    dev, rows_b = deviations(anch, mesh_b, target, distances_b)
    return np.median(dev, axis=0), rows_b


def descriptor_residual(desc_a: np.ndarray, desc_b: np.ndarray, target: np.ndarray) -> float:
    """Mean over A's vertices of ``‖f_A(x) − f_B(T x)‖`` (the descriptors as the map used them).

    Examples
    --------
    >>> import numpy as np
    >>> f = np.array([[0.0], [1.0], [3.0]])
    >>> descriptor_residual(f, f, np.array([0, 1, 2])), descriptor_residual(f, f, np.array([1, 1, 2]))
    (0.0, 0.3333333333333333)
    """
    return float(np.linalg.norm(desc_a - desc_b[np.asarray(target)], axis=1).mean())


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
    residual: float = float("nan")
    rounds: int = 0          # repair rounds behind this map (0: the size's own map)

    def summary(self) -> dict:
        return {"name": self.name, "k": self.k, "consistency": self.consistency,
                "distortion": self.distortion, "residual": self.residual}


def choose(cands: list[Candidate]) -> Candidate:
    """The winner: the repaired candidates and the unrepaired ones whose distortion is at most
    the repaired ones' lowest (all of them when nothing was repaired); of those, among the ones
    whose consistency is within :data:`CONSISTENCY_MARGIN` of the highest and whose distortion
    is within :data:`COMPETITIVE` of the lowest of those, the one with the smallest descriptor
    residual (the first such in order on a tie).

    Examples
    --------
    >>> c = lambda n, o, d, r, rounds=1: Candidate(n, 30, None, None, None, o, d, r, rounds)
    >>> choose([c("mirror", 0.05, 0.03, 2.0), c("limb", 0.93, 0.06, 2.5, 0),
    ...         c("repaired", 0.94, 0.04, 3.4), c("good", 0.92, 0.045, 2.9)]).name
    'good'
    """
    repaired = [c for c in cands if c.rounds]
    pool = cands
    if repaired:
        low = min(c.distortion for c in repaired)
        pool = repaired + [c for c in cands if not c.rounds and c.distortion <= low]
    top = max(c.consistency for c in pool)
    eligible = [c for c in pool if c.consistency >= top - CONSISTENCY_MARGIN]
    low = min(c.distortion for c in eligible)
    ok = [c for c in eligible if c.distortion <= (1.0 + COMPETITIVE) * low]
    return min(ok, key=lambda c: c.residual)


def decide(cands: list[Candidate], ba, bb, refine, desc_a: np.ndarray, desc_b: np.ndarray,
           distances_a=None, distances_b=None, lm: np.ndarray | None = None, report=None
           ) -> Candidate:
    """The orientation decision of :func:`dep_core.correspondence.fmaps.fmap_match`: measure
    every size's map (``cands``, refined to ``k_sel``), add its repaired versions (``cands``
    grows), choose; returns the winner. ``refine(point_map, k)``: the functional map of a
    repaired point map at size ``k``, refined (ZoomOut) to ``k_sel`` -> ``(C, target,
    distance)`` — passed in by fmaps, which this module must not import (no cycle);
    ``desc_a, desc_b``: the descriptors the map was solved with (for the residual);
    ``lm``: landmarks; ``report``: a :class:`dep_core.core.progress.Reporter`."""
    from .orientation import orientation_consistency

    report = report or (lambda *_: None)
    mesh_a, mesh_b = ba.mesh, bb.mesh
    anch = anchors(mesh_a, distances=distances_a)

    def measure(c):
        c.consistency = orientation_consistency(mesh_a, mesh_b, c.target)
        c.distortion = float(deviations(anch, mesh_b, c.target, distances_b)[0].mean())
        c.residual = descriptor_residual(desc_a, desc_b, c.target)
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
            cur = measure(Candidate(f"k={c.k} repaired x{r + 1}", c.k, C, tgt, dist,
                                    rounds=r + 1))
            cands.append(cur)
    report(1.0, "orientation: decided")
    return choose(cands)

"""Which vertices have a ground-truth match, and the nearest one that has, without Qt.

A correspondence file may cover only part of a mesh (a SHREC/TOSCA ``.vts`` pair of 900 of 5,000
vertices): most clicks then have no true match. :func:`truth_vertices` lists the vertices that
have one (the window can draw them as small points) and :func:`nearest_with_truth` finds, for a
pick without one, the nearest vertex with one (in space: within a few edge lengths on a sparse
sample that is the vertex a user meant; the window can snap picks to it).

``lookup`` is the model's ground truth of one slot
(:attr:`app.model.viewer.ViewerModel.ground_truth`): for each vertex, its match on the other
mesh, or -1.
"""
from __future__ import annotations

import numpy as np


def truth_vertices(lookup: np.ndarray | None) -> np.ndarray:
    """Indices of the vertices that have a match (empty without a ground truth).

    Examples
    --------
    >>> truth_vertices(np.array([-1, 4, -1, 0])).tolist()
    [1, 3]
    """
    if lookup is None:
        return np.zeros(0, dtype=np.int64)
    return np.flatnonzero(np.asarray(lookup) >= 0)


def is_sparse(lookup: np.ndarray | None) -> bool:
    """Whether some vertex has no match (a partial correspondence).

    Examples
    --------
    >>> is_sparse(np.array([2, 0, 1])), is_sparse(np.array([2, -1, 1])), is_sparse(None)
    (False, True, False)
    """
    return lookup is not None and bool((np.asarray(lookup) < 0).any())


def nearest_with_truth(vertices: np.ndarray, lookup: np.ndarray | None,
                       index: int) -> tuple[int, float] | None:
    """(vertex, distance) of the vertex with a match nearest to vertex ``index`` (itself, at
    distance 0, when it has one); None when no vertex has a match.

    Examples
    --------
    >>> V = np.array([[0.0, 0, 0], [1, 0, 0], [3, 0, 0]])
    >>> nearest_with_truth(V, np.array([-1, -1, 7]), 1)
    (2, 2.0)
    >>> nearest_with_truth(V, np.array([5, -1, 7]), 0)
    (0, 0.0)
    """
    have = truth_vertices(lookup)
    if have.size == 0:
        return None
    V = np.asarray(vertices, dtype=np.float64)
    d = np.linalg.norm(V[have] - V[int(index)], axis=1)
    k = int(np.argmin(d))
    return int(have[k]), float(d[k])


def coverage_text(lookups, sizes) -> str:
    """"900 of 5,000 vertices of A, 900 of 4,800 of B" for a partial ground truth ('' for a
    complete one).

    Examples
    --------
    >>> coverage_text({"A": np.array([0, -1]), "B": np.array([0])}, {"A": 2, "B": 1})
    '1 of 2 vertices of A have a true match'
    """
    parts = [f"{len(truth_vertices(lookups[s])):,} of {sizes[s]:,} vertices of {s}"
             for s in sorted(lookups) if is_sparse(lookups[s])]
    return f"{', '.join(parts)} have a true match" if parts else ""


__all__ = ["coverage_text", "is_sparse", "nearest_with_truth", "truth_vertices"]

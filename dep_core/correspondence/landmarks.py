"""Landmarks: a few points the user knows, ``a`` on A goes to ``b`` on B, as hard constraints.

A landmark pair enters a functional map twice (docs/SPEC.md §5.4, ``dep match --landmarks``):

* as functions to preserve: the geodesic distance from ``a`` on A and from ``b`` on B (in units
  of sqrt(area), and a Gaussian of it that is local to the landmark), appended to the
  descriptors after their column selection, so they are always kept; two or three landmarks
  off the plane of symmetry also tell left from right, which intrinsic descriptors cannot;
* as pins: every point map of the pipeline sends ``a`` to ``b`` exactly (:func:`pin`).
"""
from __future__ import annotations

from pathlib import Path

import numpy as np

from ..core.errors import DepError, ParameterError
from ..core.mesh import Mesh

#: Width of the Gaussian landmark function, in units of sqrt(area).
SIGMA = 0.1
#: The landmark functions' scale beside the z-scored descriptors (their weight is its square).
WEIGHT = 2.0


def check_landmarks(landmarks, n_a: int, n_b: int, source: str = "landmarks") -> np.ndarray:
    """Landmark pairs as an (L, 2) int64 array, each ``a`` in [0, n_a) and ``b`` in [0, n_b).

    Examples
    --------
    >>> check_landmarks([(0, 5), (3, 2)], 10, 10).tolist()
    [[0, 5], [3, 2]]
    >>> check_landmarks([(0, 12)], 10, 10, "lm.csv")
    Traceback (most recent call last):
    ...
    dep_core.core.errors.ParameterError: lm.csv: landmark 0 -> 12 is outside B's 10 vertices
    """
    arr = np.asarray(landmarks, dtype=np.int64).reshape(-1, 2)
    for a, b in arr:
        if not 0 <= a < n_a:
            raise ParameterError(f"{source}: landmark {a} -> {b} is outside A's {n_a} vertices")
        if not 0 <= b < n_b:
            raise ParameterError(f"{source}: landmark {a} -> {b} is outside B's {n_b} vertices")
    return arr


def read_landmarks(path) -> tuple[tuple[int, int], ...]:
    """Landmark pairs from a CSV file of lines ``a,b`` (0-based vertex of A, of B); a first
    line that is not two integers is a header; blank lines and ``#`` comments are skipped.

    Raises :class:`dep_core.core.errors.DepError` naming the file and line otherwise.
    """
    p = Path(path)
    try:
        text = p.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as exc:
        raise DepError(f"{p}: cannot read landmarks ({exc})") from None
    pairs, first = [], True
    for no, raw in enumerate(text.splitlines(), 1):
        line = raw.split("#", 1)[0].strip()
        if not line:
            continue
        cells = [c.strip() for c in line.split(",")]
        try:
            a, b = (int(c) for c in cells)
        except ValueError:
            if first:      # a header line such as "a,b"
                first = False
                continue
            raise DepError(f"{p}:{no}: expected 'a,b' (two vertex indices), got {raw!r}") from None
        first = False
        if a < 0 or b < 0:
            raise DepError(f"{p}:{no}: vertex indices are 0-based and not negative, got {raw!r}")
        pairs.append((a, b))
    if not pairs:
        raise DepError(f"{p}: holds no landmark pairs 'a,b'")
    return tuple(pairs)


def landmark_functions(mesh: Mesh, vertices: np.ndarray, distances: np.ndarray | None = None
                       ) -> np.ndarray:
    """(N, 2L): for each landmark vertex, its geodesic distance function (units of
    sqrt(area)) and the Gaussian ``exp(-(d / SIGMA)²)`` of it."""
    from ..core.geodesics import geodesic_rows

    v = np.asarray(vertices, dtype=np.int64)
    rows = (np.asarray(distances[v], dtype=np.float64) if distances is not None
            else np.asarray(geodesic_rows(mesh, v), dtype=np.float64))
    d = rows.T / np.sqrt(mesh.total_area)
    far = np.nanmax(np.where(np.isfinite(d), d, np.nan)) if np.isfinite(d).any() else 1.0
    d = np.where(np.isfinite(d), d, far)      # another component: as far as anything
    return np.hstack([d, np.exp(-np.square(d / SIGMA))])


def pin(target_idx: np.ndarray, landmarks: np.ndarray | None) -> np.ndarray:
    """The point map with every landmark ``a`` sent to its ``b`` (in place; returned).

    >>> pin(np.array([0, 0, 0]), np.array([[2, 1]])).tolist()
    [0, 0, 1]
    """
    if landmarks is not None and len(landmarks):
        target_idx[landmarks[:, 0]] = landmarks[:, 1]
    return target_idx

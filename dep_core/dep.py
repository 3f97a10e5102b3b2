"""The Discrete Time Evolution Process (Melzi et al. 2018, Sections 3 and 5, Algorithm 1).

Definitions (CONTRACTS §1). With normalised geodesics Ĝ = G / diam (diam = the largest finite
distance) and barycentric areas Ω:

* relation at scale δ:  D_δ(i, j) = 1 − Ĝ(i, j) if Ĝ(i, j) ≤ δ, else 0   (D_δ(i, i) = 1)
* process operator:     A_δ = D_δ Ω
* regularisation:       r_δ = c / ρ(A_δ),  ρ = spectral radius
* score:                v_δ solves (I − r_δ A_δ) v = f0;   DEP(i) = [v_δ1(i), …, v_δQ(i)]

This module holds the dense float64 *reference* (:func:`dep_reference`: a dense eigenvalue and a
dense solve per scale, used by the tests), the fast solver used everywhere else
(:func:`dep_descriptor`), the ablations of Section 7.5 and the score operator Š = (I − rA)⁻¹.
"""
from __future__ import annotations

from typing import Callable, Optional, Sequence

import numpy as np
import scipy.sparse.linalg as spla

from .errors import ParameterError

#: The 16 scales under Fig. 3 of the paper (DEP16).
PAPER_SCALES: tuple[float, ...] = (
    1 / 100, 1 / 50, 1 / 40, 3 / 100, 1 / 25, 1 / 20, 7 / 100, 3 / 40,
    2 / 25, 9 / 100, 1 / 10, 3 / 20, 7 / 20, 11 / 20, 8 / 10, 1.0,
)

DEFAULT_C = 0.1


def uniform_scales(q: int) -> tuple[float, ...]:
    """δ_k = k / Q for k = 1…Q (``--num-scales Q``; Q = 100 gives DEP100)."""
    if int(q) != q or q < 1:
        raise ParameterError(f"the number of scales must be a positive integer, got {q!r}")
    q = int(q)
    return tuple(k / q for k in range(1, q + 1))


def validate_scales(scales: Sequence[float]) -> tuple[float, ...]:
    """Check that every δ lies in (0, 1]; keep the caller's order."""
    out = tuple(float(s) for s in scales)
    if not out:
        raise ParameterError("at least one scale is needed")
    for s in out:
        if not (0.0 < s <= 1.0):
            raise ParameterError(f"scales must lie in (0, 1], got {s!r}")
    return out


def validate_c(c: float) -> float:
    c = float(c)
    if not (0.0 < c < 1.0):
        raise ParameterError(f"c must lie in (0, 1), got {c!r}")
    return c


def finite_diameter(distances: np.ndarray) -> float:
    """The largest finite entry of a distance matrix (the mesh diameter of CONTRACTS §1)."""
    from ._kernels import finite_max

    d = float(finite_max(distances))
    if not d > 0.0:
        raise ParameterError("the distance matrix has no positive finite entry (diameter 0)")
    return d


def _check_inputs(distances, areas, f0):
    g = np.asarray(distances)
    if g.ndim != 2 or g.shape[0] != g.shape[1]:
        raise ParameterError(f"distances must be a square matrix, got shape {g.shape}")
    n = g.shape[0]
    w = np.asarray(areas, dtype=np.float64)
    if w.shape != (n,):
        raise ParameterError(f"areas must have shape ({n},), got {w.shape}")
    if (w < 0).any() or not np.isfinite(w).all():
        raise ParameterError("areas must be finite and non-negative")
    if f0 is None:
        f = np.ones(n)
    else:
        f = np.asarray(f0, dtype=np.float64)
        if f.shape != (n,):
            raise ParameterError(f"f0 must have shape ({n},), got {f.shape}")
        if not np.isfinite(f).all():
            raise ParameterError("f0 must be finite")
    return g, w, f


def relation_matrix(normalized: np.ndarray, delta: float) -> np.ndarray:
    """Dense D_δ from normalised distances Ĝ (float64; reference and small meshes only)."""
    g = np.asarray(normalized, dtype=np.float64)
    d = np.where(g <= delta, 1.0 - g, 0.0)
    np.fill_diagonal(d, 1.0)
    return d


def solve_relation_dense(relation: np.ndarray, areas: np.ndarray, c: float,
                         f0: np.ndarray) -> np.ndarray:
    """v = (I − r D Ω)⁻¹ f0 with r = c / ρ(D Ω), all dense float64 (the reference solver)."""
    sq = np.sqrt(areas)
    s = sq[:, None] * relation * sq[None, :]
    s = 0.5 * (s + s.T)
    rho = float(np.linalg.eigvalsh(s)[-1])
    if not rho > 0.0:
        return f0.copy()
    r = c / rho
    a = relation * areas[None, :]
    return np.linalg.solve(np.eye(len(areas)) - r * a, f0)


def dep_reference(distances, areas, scales: Sequence[float] = PAPER_SCALES,
                  c: float = DEFAULT_C, f0=None) -> np.ndarray:
    """Dense float64 DEP, literally Algorithm 1 (an eigenvalue and a solve per scale).

    O(N³) per scale: for tests and small meshes only.
    """
    g, w, f = _check_inputs(distances, areas, f0)
    scales = validate_scales(scales)
    c = validate_c(c)
    g = np.asarray(g, dtype=np.float64)
    gn = g / finite_diameter(g)
    out = np.empty((g.shape[0], len(scales)))
    for q, delta in enumerate(scales):
        out[:, q] = solve_relation_dense(relation_matrix(gn, delta), w, c, f)
    return out

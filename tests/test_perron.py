"""The certified spectral radius (dep_core/core/_perron.py, used by _lanczos.py)."""
from __future__ import annotations

import numpy as np
import pytest

from dep_core.core import _lanczos as L
from dep_core.core import _perron as P
from dep_core.core.progress import Reporter


class MatrixProduct:
    """product(x, active) = D x per row, one relation matrix D per scale."""

    def __init__(self, relations):
        self.relations = relations
        self.width = len(relations)
        self.calls = 0

    def __call__(self, x, active):
        self.calls += 1
        return np.stack([self.relations[k] @ x[a] for a, k in enumerate(active)])


def rho_of(relations, areas, tol_cert=1e-10, tol_rho=1e-13):
    sqrt_w = np.sqrt(areas)
    out = {}

    def keep(k, r, image):
        out[k] = 0.1 / r

    L.lanczos_group(MatrixProduct(relations), sqrt_w, sqrt_w.copy(), 0.1, None, tol_rho,
                    1e-13, Reporter(), keep, tol_cert=tol_cert)
    return np.array([out[k] for k in range(len(relations))])


def exact_rho(relation, areas):
    s = np.sqrt(areas)[:, None] * relation * np.sqrt(areas)[None, :]
    return float(np.linalg.eigvalsh(0.5 * (s + s.T))[-1])


def test_two_nearly_equal_cells_far_apart():
    # D = I (balls of one vertex): ρ = max Ω. Lanczos's gap test alone stops between the two
    # largest cells (1e-5 apart, the rest well below); the bracket sends it on.
    rng = np.random.default_rng(0)
    w = rng.uniform(0.5, 1.2, 800)
    w[100], w[600] = 1.5625, 1.5625 * (1 - 1e-5)
    got = rho_of([np.eye(800)], w, tol_cert=1e-6, tol_rho=1e-7)
    assert got[0] == pytest.approx(1.5625, rel=1e-6)


@pytest.mark.parametrize("seed", range(4))
def test_random_ball_relations(seed):
    # relations like D_δ: 1 − d inside a ball around random points on a line, 0 outside
    rng = np.random.default_rng(seed)
    p = np.sort(rng.random(300))
    d = np.abs(p[:, None] - p[None, :])
    w = rng.uniform(0.2, 1.0, 300)
    rels = [np.where(d <= delta, 1 - d, 0.0) for delta in (0.003, 0.02, 0.2, 1.0)]
    got = rho_of(rels, w)
    want = [exact_rho(r, w) for r in rels]
    np.testing.assert_allclose(got, want, rtol=1e-10)


def test_resolvent_bound_is_sound():
    # after enough steps it proves ρ ≤ σ just above ρ, and never proves it for σ below ρ
    rng = np.random.default_rng(5)
    n = 200
    a = rng.random((n, n))
    s = 0.5 * (a + a.T) * (rng.random((n, n)) < 0.05)
    s = 0.5 * (s + s.T) + np.diag(rng.random(n))
    rho = float(np.linalg.eigvalsh(s)[-1])
    b = np.ones(n) / np.sqrt(n)
    st = L._LanczosState(b, 60)
    positive = np.ones(n, dtype=bool)
    for _ in range(60):
        bnorm = st.extend(s @ st.basis[st.m], np.ones(n))
        assert P.resolvent_upper(st, rho * (1 - 1e-6), bnorm, b, positive) > rho * (1 - 1e-6)
    assert P.resolvent_upper(st, rho * (1 + 1e-6), bnorm, b, positive) <= rho * (1 + 1e-6)


def test_collatz_upper_needs_a_positive_vector():
    s = np.array([[2.0, 1.0], [1.0, 2.0]])
    pos = np.ones(2, dtype=bool)
    assert P.collatz_upper(np.array([1.0, 1.0]), s @ [1.0, 1.0], pos) == 3.0
    assert P.collatz_upper(np.array([1.0, 0.5]), s @ [1.0, 0.5], pos) == 4.0  # ≥ ρ = 3
    assert P.collatz_upper(np.array([1.0, -0.1]), s @ [1.0, -0.1], pos) == np.inf

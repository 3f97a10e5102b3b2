"""A certified spectral radius for the DEP solver: Collatz–Wielandt brackets around Lanczos.

S_δ = Ω^½ D_δ Ω^½ is symmetric and non-negative, so for any vector x (docs/SPEC.md §1):

* ρ ≥ xᵀ S x / xᵀ x (a Rayleigh quotient; a Lanczos Ritz value is one), and
* ρ ≤ max_i (S x)_i / x_i if x > 0 on every vertex of positive area (Collatz–Wielandt; the
  rows of zero-area vertices are zero and do not count).

Lanczos's own stopping test (the residual over the gap to the next Ritz value) can be fooled
when the two largest eigenvalues are closer than the Ritz values resolve: at a small δ whose
balls hold one or two vertices, S is nearly diagonal and two far-apart vertices with nearly
equal cells give eigenvalues 1e-5 apart; Lanczos then settles between them and r = c/ρ comes
out high. So the Ritz value is accepted only once the upper bound, free from the Lanczos
relation S y = θ y + β s_m q_{m+1}, is within the tolerance of it. Otherwise a few refinement
steps on products follow (:class:`Refinement`): power steps keep x positive and tighten the
upper bound; the Rayleigh quotient of x restricted to its vertices of largest ratio (where the
larger eigenvalue lives) raises the lower bound. Most scales pass the first test, and their ρ
(and so their values) are the Ritz value as before.
"""
from __future__ import annotations

import numpy as np

#: relative width of the bracket [lower, upper] around ρ; an error ε in ρ moves DEP by at most
#: c / (1 − c) · ε (about 0.11 ε at c = 0.1)
CERTIFY_TOL = {False: 1e-6, True: 1e-10}  # keyed by float64
#: refinement steps (two products each) before the best lower bound is taken as it is
MAX_REFINE = 60


def collatz_upper(y: np.ndarray, sy: np.ndarray, positive: np.ndarray) -> float:
    """max_i (S y)_i / y_i over the ``positive``-area vertices, or inf unless y > 0 there."""
    yp = y[positive]
    if yp.size == 0:
        return 0.0
    if not (yp > 0.0).all():
        return np.inf
    return float((sy[positive] / yp).max())


def resolvent_upper(st, sigma: float, bnorm: float, b: np.ndarray,
                    positive: np.ndarray) -> float:
    """A Collatz–Wielandt bound from x = (σ I − S)⁻¹ b in the Krylov space of ``st``
    (a :class:`._lanczos._LanczosState` started from the unit vector b > 0): ≤ σ proves
    ρ ≤ σ, inf if x is not positive.

    If σ > ρ the exact x = Σ_k S^k b / σ^(k+1) is positive and at least b / σ everywhere, so
    unlike an eigenvector it has no entries below its own accuracy, and its ratios are
    σ − b_i / x_i < σ. In the basis Q: (σ I − S) Q y = b − β_m y_m q_{m+1} for y solving
    (σ I − T) y = e_1, so the ratios of x = Q y are σ − (b − β_m y_m q_{m+1})_i / x_i, free.
    """
    m = st.m
    t = np.diag(sigma - st.alpha[:m])
    if m > 1:
        e = st.beta[: m - 1]
        t -= np.diag(e, 1) + np.diag(e, -1)
    rhs = np.zeros(m)
    rhs[0] = 1.0
    try:
        y = np.linalg.solve(t, rhs)
    except np.linalg.LinAlgError:
        return np.inf
    x = (y @ st.basis[:m])[positive]
    if not (x > 0.0).all():
        return np.inf
    slack = b[positive]
    if bnorm > 0.0:
        slack = slack - (bnorm * y[-1]) * st.basis[m][positive]
    return float((sigma - slack / x).max()) if x.size else 0.0


def ritz_vector(basis: np.ndarray, s_top: np.ndarray) -> np.ndarray:
    """The top Ritz vector y = Q s, signed so that its sum is positive."""
    y = s_top @ basis
    return -y if y.sum() < 0 else y


class Refinement:
    """Collatz–Wielandt refinement of one scale's ρ, started from Lanczos's Ritz pair.

    Each step takes S x and S x_M (x restricted to M, its vertices whose ratio lies in the
    upper half of the bracket) from the caller's products and updates the bracket; ``done``
    once its relative width is within ``tol``; ``rho`` is then the certified value (the Ritz
    value itself if no better lower bound was found).
    """

    def __init__(self, y, theta, upper, positive, tol, max_steps=MAX_REFINE):
        self.positive = positive
        self.tol = tol
        self.theta = float(theta)
        self.lower = float(theta)
        self.upper = float(upper)
        self.steps_left = max_steps
        top = np.abs(y).max() if y.size else 0.0
        # positive where the area is: a floor far below the Ritz vector's scale
        x = np.where(positive, np.abs(y) + 1e-3 * max(top, 1e-300), 0.0)
        self.x = x / max(x.max(), 1e-300)
        self.x_mask = None
        self.done = False

    def take(self, sx: np.ndarray) -> np.ndarray:
        """Use S x; return x_M, whose product the caller computes for :meth:`take_masked`."""
        p = self.positive
        x = self.x
        ratio = np.zeros_like(x)
        ratio[p] = sx[p] / x[p]
        self.upper = min(self.upper, float(ratio[p].max()))
        self._lift(float(x @ sx) / float(x @ x))
        cut = 0.5 * (self.lower + self.upper)
        self.x_mask = np.where(p & (ratio >= cut), x, 0.0)
        self._next = sx / max(float(sx.max()), 1e-300)  # the power step
        return self.x_mask

    def take_masked(self, sxm: np.ndarray) -> None:
        xm = self.x_mask
        self._lift(float(xm @ sxm) / max(float(xm @ xm), 1e-300))
        self.x = np.where(self.positive, self._next, 0.0)
        self.steps_left -= 1
        if self.upper - self.lower <= self.tol * self.lower or self.steps_left <= 0:
            self.done = True

    def _lift(self, rayleigh: float) -> None:
        if rayleigh > self.lower:
            self.lower = min(rayleigh, self.upper)

    @property
    def rho(self) -> float:
        """The certified ρ: the best lower bound (the Ritz value itself unless a Rayleigh
        quotient beat it). A Rayleigh quotient is accurate to the square of its vector's
        error, so it is also the best estimate if the bracket did not close in time."""
        return self.lower

"""Lockstep Lanczos for the DEP solver: ρ and the solve of every scale of a group at once.

Each scale is solved on the symmetric form S_δ = Ω^½ D_δ Ω^½ (same spectrum as A_δ = D_δ Ω).
A Lanczos run started from b = Ω^½ e gives ρ (its largest Ritz value) and, in the same Krylov
space, w = (I − r S_δ)⁻¹ b; then v = e + r D_δ Ω^½ w without ever dividing by Ω, so zero-area
vertices stay finite. ``product(x, active)`` returns D_δ x for the rows of x, row a at scale
``active[a]``, so one pass over the distance matrix (or its sparse copy) feeds every active
scale.

ρ is certified (:mod:`._perron`): where Lanczos's own test stops, its answer is kept as the
*candidate* and the run goes on until a Collatz–Wielandt bracket of relative width
``tol_cert`` holds the candidate's Ritz value; the candidate's r and solution are then the
output, so a scale whose ρ was right gives the values it gave before the bracket existed.
A larger Ritz value on the way replaces the candidate; a bracket still open after as many
steps again as the candidate took is closed by :class:`._perron.Refinement`.
"""
from __future__ import annotations

import numpy as np

from ._perron import CERTIFY_TOL, Refinement, resolvent_upper, ritz_vector

MAX_STEPS = 300


class _LanczosState:
    """The Krylov basis of one scale and its tridiagonal matrix (alpha, beta)."""

    def __init__(self, b_unit: np.ndarray, steps: int):
        self.n = b_unit.shape[0]
        self.steps = steps
        self.basis = np.empty((min(steps + 1, 16), self.n))  # grows by doubling
        self.alpha = np.zeros(steps)
        self.beta = np.zeros(steps)
        self.basis[0] = b_unit
        self.m = 0  # steps taken
        self.r = None  # r = c/ρ once ρ is fixed (given or refined): then only the solve
        self.candidate = None  # (r, θ, solve coefficients) awaiting its bracket
        self.refine = None  # a Refinement while the bracket is being closed

    def extend(self, u: np.ndarray, sqrt_w: np.ndarray) -> float:
        """Take one step given u = D_δ Ω^½ q_m; return the new off-diagonal β_m."""
        j = self.m
        q = self.basis[j]
        z = u * sqrt_w
        a = float(z @ q)
        self.alpha[j] = a
        z -= a * q
        if j > 0:
            z -= self.beta[j - 1] * self.basis[j - 1]
        v = self.basis[: j + 1]
        for _ in range(2):  # full re-orthogonalisation; twice is enough
            z -= (v @ z) @ v
        bnorm = float(np.linalg.norm(z))
        self.beta[j] = bnorm
        if j + 1 >= self.basis.shape[0]:
            grown = np.empty((min(2 * self.basis.shape[0], self.steps + 1), self.n))
            grown[: j + 1] = self.basis[: j + 1]
            self.basis = grown
        if bnorm > 0.0:
            self.basis[j + 1] = z / bnorm
        self.m = j + 1
        return bnorm

    def ritz(self, bnorm: float):
        """The largest Ritz value θ, its coefficient vector and Lanczos's error estimate
        (the residual, or its square over the gap to the next Ritz value)."""
        from scipy.linalg import eigh_tridiagonal

        m = self.m
        d, e = self.alpha[:m], self.beta[: m - 1]
        theta, s_vec = (d.copy(), np.ones((1, 1))) if m == 1 else eigh_tridiagonal(d, e)
        rho = float(theta[-1])
        res = abs(bnorm * s_vec[-1, -1])
        gap = float(theta[-1] - theta[-2]) if m > 1 else abs(rho)
        return rho, s_vec[:, -1], min(res, res * res / max(gap, 1e-300))

    def solve(self, r: float, beta0: float, tol_solve: float, bnorm: float):
        """The Krylov solution of (I − r S) w = b (coefficients in the basis) and whether its
        residual is within ``tol_solve``."""
        m = self.m
        d, e = self.alpha[:m], self.beta[: m - 1]
        t = np.diag(1.0 - r * d)
        if m > 1:
            t -= r * (np.diag(e, 1) + np.diag(e, -1))
        rhs = np.zeros(m)
        rhs[0] = beta0
        y = np.linalg.solve(t, rhs)
        return y, abs(r * bnorm * y[-1]) <= tol_solve * beta0


class _Group:
    """The scales of one lockstep run and where each one stands."""

    def __init__(self, product, sqrt_w, b, c, r_fixed, tols, max_steps):
        self.product, self.sqrt_w, self.c = product, sqrt_w, c
        self.tol_rho, self.tol_solve, self.tol_cert = tols
        width = product.width
        n = b.shape[0]
        self.beta0 = float(np.linalg.norm(b))
        self.r_out = np.zeros(width) if r_fixed is None else np.asarray(r_fixed, float)
        self.solutions = np.zeros((width, n))
        self.positive = sqrt_w > 0.0
        self.states = {}
        if self.beta0 > 0.0:  # else no area at all: A = 0, v = f0
            self.b = b / self.beta0
            steps = min(max_steps, n)
            self.states = {k: _LanczosState(self.b, steps) for k in range(width)}
        for k, st in self.states.items():
            if r_fixed is not None:
                st.r = float(r_fixed[k])

    def finish(self, k, r, y):
        st = self.states.pop(k)
        self.r_out[k] = r
        self.solutions[k] = y @ st.basis[: len(y)]

    def step(self, k, u):
        """One Lanczos step of scale k given u = D_δ Ω^½ q_m."""
        st = self.states[k]
        bnorm = st.extend(u, self.sqrt_w)
        m = st.m
        exhausted = bnorm <= 1e-13 * max(float(np.abs(st.alpha[:m]).max()), 1e-300)
        last = exhausted or m == st.steps
        if st.r is not None:  # ρ fixed: the solve alone
            y, ok = st.solve(st.r, self.beta0, self.tol_solve, bnorm)
            if ok or last:
                self.finish(k, st.r, y)
            return
        theta, s_top, err = st.ritz(bnorm)
        r = self.c / theta if theta > 0 else 0.0
        if exhausted or theta <= 0:  # an invariant subspace: θ is the largest eigenvalue
            self.finish(k, r, st.solve(r, self.beta0, self.tol_solve, bnorm)[0])
            return
        cand = st.candidate
        if cand is not None and theta > cand[1] * (1.0 + self.tol_cert):
            st.candidate = cand = None  # a larger eigenvalue: the candidate was wrong
        if cand is None:
            y, ok = st.solve(r, self.beta0, self.tol_solve, bnorm)
            if not ((err <= self.tol_rho * theta and ok) or m == st.steps):
                return
            st.candidate = cand = (r, theta, y, m)
        sigma = cand[1] * (1.0 + self.tol_cert)
        if resolvent_upper(st, sigma, bnorm, self.b, self.positive) <= sigma:
            self.finish(k, cand[0], cand[2])
        elif m >= min(2 * cand[3] + 8, st.steps):
            st.refine = Refinement(ritz_vector(st.basis[:m], s_top), theta, np.inf,
                                   self.positive, self.tol_cert)

    def refined(self, k):
        """Scale k's refinement has closed (or given up): keep the candidate if the bracket
        holds it, else solve on with the refined ρ."""
        st = self.states[k]
        rho = st.refine.rho
        st.refine = None
        r_c, theta_c, y_c, _ = st.candidate
        if rho <= theta_c * (1.0 + self.tol_cert):
            self.finish(k, r_c, y_c)
            return
        st.r = self.c / rho
        st.candidate = None
        y, ok = st.solve(st.r, self.beta0, self.tol_solve, st.beta[st.m - 1])
        if ok or st.m == st.steps:
            self.finish(k, st.r, y)


def lanczos_group(product, sqrt_w, b, c, r_fixed, tol_rho, tol_solve, rep, on_done,
                  max_steps=MAX_STEPS, tol_cert=CERTIFY_TOL[False]):
    """Lockstep Lanczos for the ``product.width`` scales sharing ``product``.

    ``b`` (N,) is the start vector (Ω^½ e, or Ω^½ f0) of every scale. If ``r_fixed`` is None
    each scale finds ρ (so r = c/ρ, certified to ``tol_cert``) and solves; otherwise it only
    solves with the given r. Once every scale has converged, one more product gives
    D_δ Ω^½ w for all of them, and ``on_done(k, r, image)`` receives scale k's r and that
    image. (Keeping the images of the basis vectors instead would save that product but
    double the solver's memory.)
    """
    grp = _Group(product, sqrt_w, b, c, r_fixed, (tol_rho, tol_solve, tol_cert), max_steps)
    states = grp.states
    width = product.width
    while states:
        rep.check()
        act = np.fromiter(states, dtype=np.int64)
        q = np.stack([states[k].refine.x if states[k].refine is not None
                      else states[k].basis[states[k].m] for k in act])
        u = product(q * sqrt_w, act)
        refining = []
        for row, k in enumerate(act):
            if states[k].refine is not None:
                refining.append((k, states[k].refine.take(u[row] * sqrt_w)))
            else:
                grp.step(k, u[row])
        if refining:  # the Rayleigh quotients of the refinements' restricted vectors
            um = product(np.stack([xm for _, xm in refining]) * sqrt_w,
                         np.array([k for k, _ in refining], dtype=np.int64))
            for row, (k, _) in enumerate(refining):
                states[k].refine.take_masked(um[row] * sqrt_w)
                if states[k].refine.done:
                    grp.refined(k)
        rep(0.95 * (1.0 - len(states) / width), "DEP")
    sol = grp.solutions
    images = product(sol * sqrt_w, np.arange(width)) if grp.beta0 > 0.0 else sol
    for k in range(width):
        on_done(k, float(grp.r_out[k]), images[k])
    rep(1.0, "DEP")

"""DEP against the dense float64 reference (docs/SPEC.md §1), its invariances and the toy example."""
from __future__ import annotations

import numpy as np
import pytest
from meshgen import grid, icosphere, torus, two_components, two_tetrahedra
from scipy.optimize import brentq

import dep_core
from dep_core.core import dep as D
from dep_core.core.errors import Cancelled, ParameterError
from dep_core.core.geodesics import geodesic_distances
from dep_core.core.mesh import mesh_from_arrays


def bumpy_sphere(level=3, seed=0):
    V, F = icosphere(level)
    rng = np.random.default_rng(seed)
    V = V * (1.0 + 0.08 * np.sin(3 * V[:, :1]) * np.cos(2 * V[:, 1:2]))
    V = V + 0.01 * rng.standard_normal(V.shape)
    return mesh_from_arrays(V, F, "bumpy")


def jittered_grid():
    # a regular grid has many pairs at exactly δ·diam, which float32 rounding may flip (see
    # test_ties_at_exactly_delta_are_inside); jitter it to test accuracy on generic input
    V, F = grid(20, 14)
    V = V + 0.01 * np.random.default_rng(2).standard_normal(V.shape) * [1 / 19, 1 / 13, 0.2]
    return mesh_from_arrays(V, F, "grid")


def graded_strip(seed):
    # irregular: a 40 x 30 vertex strip whose cells shrink toward one end (x^2.5: vertex
    # areas over ~300x), bent and jittered
    V, F = grid(39, 29, 3.0, 1.0)
    V[:, 0] = 3.0 * (V[:, 0] / 3.0) ** 2.5
    V[:, 2] = 0.4 * np.sin(2 * V[:, 0]) * V[:, 1]
    V = V + 0.003 * np.random.default_rng(seed).standard_normal(V.shape)
    return mesh_from_arrays(V, F, f"strip{seed}")


MESHES = {
    "bumpy": lambda: bumpy_sphere(3),
    "torus": lambda: mesh_from_arrays(*torus(24, 10), "torus"),
    "grid": lambda: jittered_grid(),                                     # boundary
    "components": lambda: mesh_from_arrays(*two_components(2), "two"),  # inf distances
}


def rel_err(a, b):
    return np.abs(a - b) / np.abs(b)


@pytest.fixture(scope="module", params=sorted(MESHES))
def case(request):
    mesh = MESHES[request.param]()
    g64 = geodesic_distances(mesh, float64=True)
    ref = D.dep_reference(g64, mesh.areas)
    return mesh, g64, ref


def test_default_float32_matches_dense_reference(case):
    mesh, g64, ref = case
    fast = D.dep_descriptor(g64.astype(np.float32), mesh.areas)
    err = rel_err(fast, ref)
    assert np.isfinite(fast).all()
    assert np.quantile(err, 0.999) <= 1e-6
    assert err.max() < 1e-4  # a rare pair at exactly δ may flip in float32, nothing worse


@pytest.mark.slow
@pytest.mark.parametrize("seed", [3, 11])
def test_float32_default_holds_the_contract_on_irregular_meshes(seed):
    # Each strip has a pair whose float32 distance rounds onto a ball threshold of DEP16
    # (seed 3: from above, at δ = 0.15; seed 11: from below, at δ = 0.08, and more). Judged
    # on float32 distances alone, the pair falls on the wrong side of the ball, and at these
    # small scales (leading eigenvector concentrated) it moves ρ and so the whole column:
    # 0.1% of the entries were off by more than 2.9e-6 (seed 3) and 1.6e-5 (seed 11). The
    # default path settles such pairs by their float64 distances: only rounding is left.
    mesh = graded_strip(seed)
    g64 = geodesic_distances(mesh, float64=True)
    ref = D.dep_reference(g64, mesh.areas)
    fast = dep_core.compute_descriptor(mesh).values
    err = rel_err(fast, ref)
    assert np.quantile(err, 0.999) <= 1e-6
    assert err.max() <= 1e-7  # no pair on the wrong side of a ball (those were off by > 1e-5)
    # the same from the float32 matrix and its float64 values (the diameter found from them)
    direct = D.dep_descriptor(g64.astype(np.float32), mesh.areas,
                              exact_distances=lambda i, j: g64[i, j])
    np.testing.assert_allclose(direct, fast, rtol=1e-12)
    # float64 distances in the float32 mode are their own float64 values
    own = D.dep_descriptor(g64, mesh.areas, float64=False)
    np.testing.assert_allclose(own, fast, rtol=1e-12)


def twin_cells(gap=7e-5, seed=0):
    # A flat 40 x 30 vertex grid of random spacings (0.8-1, one column pair 0.3 apart) whose
    # two far-apart vertices (8, 8) and (30, 20) have the largest cells, 1.25 x 1.25 and that
    # times (1 - gap): at δ = 0.01 (0.64 here) each ball holds one vertex or two (that column
    # pair), A_δ is nearly diagonal and its two largest eigenvalues are those cells, 1.1e-5
    # apart (two more within 5e-5: the z jitter's doing).
    rng = np.random.default_rng(seed)
    hx, hy = rng.uniform(0.8, 1.0, 39), rng.uniform(0.8, 1.0, 29)
    hx[20] = 0.3
    hx[[7, 8, 29, 30]] = 1.25
    hy[[7, 8]] = 1.25
    hy[[19, 20]] = 1.25 * np.sqrt(1 - gap)
    V, F = grid(39, 29)
    i, j = np.rint(V[:, 0] * 39).astype(int), np.rint(V[:, 1] * 29).astype(int)
    xs, ys = np.concatenate([[0], np.cumsum(hx)]), np.concatenate([[0], np.cumsum(hy)])
    V = np.stack([xs[i], ys[j], 0.002 * rng.standard_normal(len(i))], 1)
    return mesh_from_arrays(V, F, "twin")


@pytest.fixture(scope="module")
def twin():
    mesh = twin_cells()
    g64 = geodesic_distances(mesh, float64=True)
    return mesh, g64, D.dep_reference(g64, mesh.areas, [0.01, 0.02])


@pytest.mark.parametrize("path", ["sparse", "dense"])
@pytest.mark.parametrize("float64", [False, True])
def test_rho_is_certified_when_the_largest_eigenvalues_nearly_tie(twin, path, float64,
                                                                  monkeypatch):
    # Lanczos's own test (its residual over the gap to the next Ritz value) stopped between
    # the two largest eigenvalues: r = c/ρ came out high and the float32 default was off by
    # 2.9e-6 at δ = 0.01. The Collatz–Wielandt bracket sends it on to the largest.
    mesh, g64, ref = twin
    if path == "dense":
        monkeypatch.setattr(D, "SPARSE_FRACTION", -1.0)  # every scale on the dense product
    g = g64 if float64 else g64.astype(np.float32)
    fast = D.dep_descriptor(g, mesh.areas, [0.01, 0.02], float64=float64,
                            exact_distances=lambda i, j: g64[i, j])
    assert rel_err(fast, ref).max() <= (1e-12 if float64 else 1e-7)


def test_float64_mode_reaches_1e8(case):
    mesh, g64, ref = case
    fast = D.dep_descriptor(g64, mesh.areas, float64=True)
    assert rel_err(fast, ref).max() <= 1e-8


def test_dep100_and_arbitrary_scale_order(case):
    mesh, g64, _ = case
    scales = D.uniform_scales(100)
    fast = D.dep_descriptor(g64, mesh.areas, scales)
    idx = [99, 3, 50, 3]  # any order, repeats allowed: columns follow the caller's list
    picked = D.dep_descriptor(g64, mesh.areas, [scales[i] for i in idx])
    np.testing.assert_allclose(picked, fast[:, idx], rtol=1e-10)
    ref = D.dep_reference(g64, mesh.areas, [scales[i] for i in (0, 9, 99)])
    assert rel_err(fast[:, [0, 9, 99]], ref).max() <= 1e-8


def test_scores_exceed_f0_and_regularisation_is_c(case):
    mesh, g64, _ = case
    v = D.dep_descriptor(g64, mesh.areas, float64=True)
    assert (v >= 1.0 - 1e-12).all()  # v = Σ (rA)^l e >= e: every term is non-negative
    for delta in (0.05, 1.0):
        op = D.score_operator(g64, mesh.areas, delta)
        gn = g64 / D.finite_diameter(g64)
        a = D.relation_matrix(gn, delta) * mesh.areas[None, :]
        rho = np.abs(np.linalg.eigvals(a)).max()
        assert op.r * rho == pytest.approx(0.1, rel=1e-9)  # ρ(r A) = c


def test_ties_at_exactly_delta_are_inside():
    # on a regular grid whole rings of pairs sit exactly at δ·diam: the ball is inclusive and
    # the float64 path agrees with the reference there too
    mesh = mesh_from_arrays(*grid(20, 14))
    g = geodesic_distances(mesh, float64=True)
    fast = D.dep_descriptor(g, mesh.areas, float64=True)
    np.testing.assert_allclose(fast, D.dep_reference(g, mesh.areas), rtol=1e-8)


def test_generic_f0_and_c():
    mesh = bumpy_sphere(2)
    g = geodesic_distances(mesh, float64=True)
    f0 = np.random.default_rng(3).random(mesh.n_vertices) - 0.3  # e.g. a colour channel
    for c in (0.1, 0.5, 0.9):
        ref = D.dep_reference(g, mesh.areas, [0.05, 0.3, 1.0], c=c, f0=f0)
        fast = D.dep_descriptor(g, mesh.areas, [0.05, 0.3, 1.0], c=c, f0=f0)
        np.testing.assert_allclose(fast, ref, rtol=1e-8, atol=1e-10)


def test_zero_area_vertices_stay_finite():
    mesh = bumpy_sphere(2)
    g = geodesic_distances(mesh, float64=True)
    w = mesh.areas.copy()
    w[::7] = 0.0  # recovered without dividing by Ω
    fast = D.dep_descriptor(g, w, float64=True)
    assert np.isfinite(fast).all()
    np.testing.assert_allclose(fast, D.dep_reference(g, w), rtol=1e-8)


def _transformed(mesh, scale=1.0):
    rng = np.random.default_rng(7)
    q, _ = np.linalg.qr(rng.standard_normal((3, 3)))
    return mesh_from_arrays(scale * mesh.vertices @ q.T + [3.0, -1.0, 2.0], mesh.faces)


def test_rigid_motion_and_uniform_scaling_invariance():
    mesh = bumpy_sphere(3)
    base = dep_core.compute_descriptor(mesh).values
    for scale in (1.0, 7.5):
        moved = dep_core.compute_descriptor(_transformed(mesh, scale)).values
        assert np.quantile(rel_err(moved, base), 0.999) <= 1e-6


def test_permutation_equivariance():
    mesh = bumpy_sphere(3)
    perm = np.random.default_rng(1).permutation(mesh.n_vertices)
    inv = np.argsort(perm)
    permuted = mesh_from_arrays(mesh.vertices[perm], inv[mesh.faces])
    a = dep_core.compute_descriptor(mesh).values
    b = dep_core.compute_descriptor(permuted).values
    assert np.quantile(rel_err(b, a[perm]), 0.999) <= 1e-6


def test_isometric_copies_agree():
    # a flat strip and the same strip rolled onto a half cylinder: lengths along the roll
    # change only by the chord/arc ratio, O(h^2)
    V, F = grid(60, 12, sx=np.pi, sy=1.0)
    flat = mesh_from_arrays(V, F)
    x = V[:, 0]
    rolled = mesh_from_arrays(np.stack([np.cos(x), V[:, 1], np.sin(x)], 1), F)
    a = dep_core.compute_descriptor(flat).values
    b = dep_core.compute_descriptor(rolled).values
    assert rel_err(b, a).max() < 2e-3
    # and the descriptor is informative: the map is far from constant
    assert a.std(axis=0).max() > 1e-3


# --- the toy example of Section 5.3 / Table 1 -----------------------------------------------

def _toy(height_a, height_b=0.3):
    mesh = mesh_from_arrays(*two_tetrahedra(height_a, height_b))
    return mesh, geodesic_distances(mesh, float64=True)


def test_toy_example_dep_separates_what_one_step_confuses():
    # vertices 0,1,2: the equilateral base ("red"); 3: apex "blue"; 4: apex "cyan".
    # Choose the blue apex height where its 1-step score ties with the base vertices'.
    def gap(h):
        mesh, g = _toy(h)
        s = D.one_step(g, mesh.areas, [1.0])[:, 0]
        return s[3] - s[0]

    h = brentq(gap, 0.1, 1.0, xtol=1e-14)
    mesh, g = _toy(h)
    one = D.one_step(g, mesh.areas, [1.0])[:, 0]
    dep = D.dep_descriptor(g, mesh.areas, [1.0], float64=True)[:, 0]
    assert one[3] == pytest.approx(one[0], rel=1e-12)            # 1-step confuses blue, red
    np.testing.assert_allclose(dep[:3], dep[0], rtol=1e-12)      # the reds stay equal
    # DEP separates blue from red, far above rounding (8e-6 relative at c = 0.1: the
    # higher-order terms carry weight c^l), and more so as c gives longer paths more weight
    assert abs(dep[3] - dep[0]) > 1e-6 * dep[0]
    assert len({round(x, 9) for x in (dep[0], dep[3], dep[4])}) == 3
    seps = [abs(np.diff(D.dep_descriptor(g, mesh.areas, [1.0], c=c, float64=True)[[0, 3], 0]))
            / dep[0] for c in (0.1, 0.5, 0.9)]
    assert seps[0] < seps[1] < seps[2] and seps[2] > 5e-4
    assert (dep >= 1.0).all()  # why Table 1's DEP value below 1 cannot be matched


# --- ablations and generic relations --------------------------------------------------------

def test_ablations_match_their_definitions():
    mesh = bumpy_sphere(2)
    g = geodesic_distances(mesh, float64=True)
    gn = g / D.finite_diameter(g)
    w = mesh.areas
    scales = [0.05, 0.2, 1.0]
    one, d, agd = (D.one_step(g, w, scales), D.raw_d(g, w, scales), D.agd(g, w, scales))
    for q, delta in enumerate(scales):
        rel = D.relation_matrix(gn, delta)
        inside = gn <= delta
        np.testing.assert_allclose(one[:, q], rel @ w, rtol=1e-12)
        np.testing.assert_allclose(d[:, q], rel.sum(1), rtol=1e-12)
        np.testing.assert_allclose(agd[:, q], (inside * gn) @ w / (inside @ w), rtol=1e-12)


def test_score_operator_is_the_inverse():
    mesh = bumpy_sphere(2)
    g = geodesic_distances(mesh, float64=True)
    gn = g / D.finite_diameter(g)
    a = D.relation_matrix(gn, 1.0) * mesh.areas[None, :]
    op = D.score_operator(g, mesh.areas, 1.0, 0.1)
    m = np.eye(mesh.n_vertices) - op.r * a
    f = np.random.default_rng(0).standard_normal((mesh.n_vertices, 3))
    np.testing.assert_allclose(op @ f, np.linalg.solve(m, f), rtol=1e-8, atol=1e-10)
    np.testing.assert_allclose(op.T @ f, np.linalg.solve(m.T, f), rtol=1e-8, atol=1e-10)


def test_score_operator_uses_float32_distances_without_a_copy():
    # the N x N matrix is not copied (0.6 GB at 12,500 vertices); the operator is the same as
    # on a private copy of the distances, bit for bit
    mesh = bumpy_sphere(2)
    g = geodesic_distances(mesh).astype(np.float32)
    op = D.score_operator(g, mesh.areas, 1.0, 0.1)
    assert np.shares_memory(op.g, g)
    ref = D.score_operator(g.copy(), mesh.areas, 1.0, 0.1)
    f = np.random.default_rng(0).standard_normal((mesh.n_vertices, 3))
    assert op.rho == ref.rho
    np.testing.assert_array_equal(op @ f, ref @ f)


def test_dep_from_relation_and_distance_like_relations():
    mesh = bumpy_sphere(2)
    g = geodesic_distances(mesh, float64=True)
    rel = D.relation_matrix(g / D.finite_diameter(g), 0.3)
    ref = D.dep_reference(g, mesh.areas, [0.3])[:, 0]
    np.testing.assert_allclose(D.dep_from_relation(rel, mesh.areas), ref, rtol=1e-10)
    as_callable = D.dep_from_relation(lambda i, j: rel[i, j], mesh.areas)  # a user callable
    np.testing.assert_allclose(as_callable, ref, rtol=1e-10)
    # any distance-like matrix works in place of geodesics (Section 7.5), e.g. Euclidean
    e = np.linalg.norm(mesh.vertices[:, None] - mesh.vertices[None], axis=2)
    np.testing.assert_allclose(D.dep_descriptor(e, mesh.areas, [0.5], float64=True),
                               D.dep_reference(e, mesh.areas, [0.5]), rtol=1e-8)


# --- plumbing --------------------------------------------------------------------------------

def test_on_column_progress_and_cancel():
    mesh = bumpy_sphere(2)
    g = geodesic_distances(mesh)
    seen, fractions = {}, []
    out = D.dep_descriptor(g, mesh.areas, on_column=lambda q, v: seen.setdefault(q, v.copy()),
                           progress=lambda f, s: fractions.append(f))
    assert sorted(seen) == list(range(16))
    for q, v in seen.items():
        np.testing.assert_array_equal(v, out[:, q])
    assert fractions == sorted(fractions) and fractions[-1] == pytest.approx(1.0)
    with pytest.raises(Cancelled):
        D.dep_descriptor(g, mesh.areas, cancel=lambda: True)


@pytest.mark.parametrize("kwargs, match", [
    ({"scales": [0.0]}, "scales"), ({"scales": [1.5]}, "scales"), ({"scales": []}, "scale"),
    ({"c": 1.0}, "c must"), ({"c": 0.0}, "c must"), ({"f0": np.ones(3)}, "f0"),
])
def test_bad_parameters_are_rejected(kwargs, match):
    g = np.array([[0.0, 1.0], [1.0, 0.0]])
    with pytest.raises(ParameterError, match=match):
        D.dep_descriptor(g, np.ones(2), **kwargs)


def test_bad_shapes_are_rejected():
    with pytest.raises(ParameterError):
        D.dep_descriptor(np.zeros((3, 4)), np.ones(3))
    with pytest.raises(ParameterError):
        D.dep_descriptor(np.zeros((3, 3)) + np.eye(3), np.ones(2))
    with pytest.raises(ParameterError, match="diameter"):
        D.dep_descriptor(np.zeros((3, 3)), np.ones(3))


def test_dense_product_skips_far_blocks_without_changing_a_bit():
    """The blocked float32 product skips a block of 4 rows x 512 columns whose distances all
    exceed a scale's threshold; the sums are those of the full loop, bit for bit."""
    from dep_core.core import _dep_kernels as K

    rng = np.random.default_rng(5)
    n = 1500  # three column blocks, the last partial, and n % 4 = 0
    pts = np.sort(rng.random(n)) * 10.0  # sorted points: far blocks exist for small scales
    g = np.abs(pts[:, None] - pts[None, :]).astype(np.float32)
    thr = np.array([0.3, 2.0, 9.0, 11.0], dtype=np.float32)
    x = rng.normal(size=(4, n)).astype(np.float32)
    inv = np.array([1 / 10.0], dtype=np.float32)
    shape = (n // 4, n // K.SUM_BLOCK + 1)
    full = np.empty((4, n))
    K.masked_product_blocked(g, inv, thr, x, full, np.full(shape, -np.inf, np.float32), False)
    minima = np.empty(shape, np.float32)
    skipped = np.empty((4, n))
    K.masked_product_blocked(g, inv, thr, x, skipped, minima, True)  # finds the minima
    again = np.empty((4, n))
    K.masked_product_blocked(g, inv, thr, x, again, minima, False)
    assert (minima > thr[0]).mean() > 0.3  # the smallest scale skips most blocks
    assert np.array_equal(skipped, full) and np.array_equal(again, full)
    relation = np.where(g[None] <= thr[:, None, None], 1 - g[None] / 10.0, 0.0)  # float64
    np.testing.assert_allclose(full, np.einsum("qij,qj->qi", relation, x), rtol=1e-5,
                               atol=1e-4)

"""Functional maps (dep_core.correspondence.fmaps): identity on permuted copies for every operator, an isometry's
C is diagonal with signs, Φ⁺ŠΦ by solves equals the dense reduction, the orientation term tells
a shape from its mirror image and from its own left-right flip, and the p2p direction.

The test shape is a sphere with bumps placed symmetrically about the plane x = 0 only (and
stretched so that no eigenvalue is repeated): its one intrinsic symmetry is the reflection S,
which descriptors cannot see and the orientation term can.
"""
from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest
from meshgen import icosphere
from scipy.spatial import cKDTree

import dep_core
from dep_core.core.errors import ParameterError
from dep_core.correspondence import fmaps
from dep_core.correspondence.ground_truth import geodesic_error
from dep_core.correspondence.options import CorrespondenceOptions as O

BUMPS = [((0.0, 0.0, 1.0), 0.45), ((0.0, -1.0, 0.0), 0.3),
         ((0.7, 0.7, 0.0), 0.2), ((-0.7, 0.7, 0.0), 0.2)]


def bumpy(level: int = 3) -> tuple[np.ndarray, np.ndarray]:
    """The bilateral test shape: mirror-symmetric about x = 0, no other symmetry."""
    V, F = icosphere(level)
    r = np.ones(len(V))
    for centre, amp in BUMPS:
        c = np.asarray(centre) / np.linalg.norm(centre)
        r += amp * np.exp(-np.sum((V - c) ** 2, axis=1) / 0.15)
    return V * r[:, None] * np.array([1.0, 1.3, 0.8]), F


def reflection_map(V: np.ndarray) -> np.ndarray:
    """S: vertex i -> the vertex at (-x, y, z) (exact on the icosphere)."""
    dist, j = cKDTree(V).query(V * np.array([-1.0, 1.0, 1.0]))
    assert dist.max() < 1e-9
    return j


def permuted(V, F, seed=0):
    """B = A with its vertices shuffled: B's vertex j is A's vertex perm[j]; truth A->B is inv."""
    perm = np.random.default_rng(seed).permutation(len(V))
    inv = np.empty_like(perm)
    inv[perm] = np.arange(len(V))
    return V[perm], inv[F], inv


@pytest.fixture(scope="module")
def shape():
    V, F = bumpy(3)
    mesh = dep_core.mesh_from_arrays(V, F, name="bumpy")
    desc = dep_core.wks(mesh, n=40, k=60)
    return V, F, mesh, desc


def _copy(shape, seed=0, mirror=False, rotate=False):
    V, F, _, desc = shape
    W, G, truth = permuted(V, F, seed)
    if rotate:  # a rigid motion: the same intrinsic shape
        q, _ = np.linalg.qr(np.random.default_rng(seed + 1).normal(size=(3, 3)))
        q *= np.sign(np.linalg.det(q))
        W = W @ q.T + 0.3
    if mirror:  # the mirror image, faces re-wound so that normals still point outwards
        W = W * np.array([-1.0, 1.0, 1.0])
        G = G[:, ::-1]
    mesh_b = dep_core.mesh_from_arrays(W, G, name="copy")
    desc_b = np.empty_like(desc)
    desc_b[truth] = desc  # B's vertex truth[i] is A's vertex i
    return mesh_b, desc_b, truth


@pytest.mark.parametrize("operator", ["lbo", "dep", "dis", "lbo+dep", "lbo+dis"])
def test_permuted_copy_gives_identity(shape, operator):
    _, _, mesh, desc = shape
    mesh_b, desc_b, truth = _copy(shape, seed=1)
    g_a = dep_core.geodesic_distances(mesh, float64=True)
    g_b = dep_core.geodesic_distances(mesh_b, float64=True)
    tgt, dist = fmaps.fmap_match(mesh, mesh_b, desc, desc_b, O(operator=operator, k=20, k_final=40),
                                 distances_a=g_a, distances_b=g_b)
    assert tgt.shape == (mesh.n_vertices,) and dist.shape == (mesh.n_vertices,)
    np.testing.assert_array_equal(tgt, truth)
    assert geodesic_error(mesh_b, tgt, truth).max() == 0.0


def test_isometry_map_is_diagonal_with_signs(shape):
    _, _, mesh, desc = shape
    mesh_b, desc_b, _ = _copy(shape, seed=2, rotate=True)
    ba, bb = fmaps.basis(mesh, 20), fmaps.basis(mesh_b, 20)
    da, db = fmaps._prepare_descriptors(desc, desc_b, 64)
    C = fmaps.functional_map(ba, bb, da, db, O(k=20, operator="lbo"))
    assert C.shape == (20, 20)
    np.testing.assert_allclose(np.abs(np.diag(C)), 1.0, atol=0.02)
    off = C - np.diag(np.diag(C))
    assert np.abs(off).max() < 0.02
    # the map from a permuted copy's own point map is the same C (fmap_from_p2p)
    tgt, _ = fmaps.fmap_to_p2p(C, ba, bb)
    C2 = fmaps.fmap_from_p2p(tgt, ba, bb, 20, 20)
    np.testing.assert_allclose(C2, np.diag(np.sign(np.diag(C))), atol=1e-8)


def test_score_operator_reduction_equals_dense():
    V, F = bumpy(2)
    mesh = dep_core.mesh_from_arrays(V, F)
    g = dep_core.geodesic_distances(mesh, float64=True)
    b = fmaps.basis(mesh, 15)
    for delta, c in ((1.0, 0.1), (0.3, 0.5)):
        red = fmaps.score_operator_reduced(b, g, 15, delta=delta, c=c)
        # dense: Š = (I − r D Ω)⁻¹, r = c / ρ(D Ω)
        from dep_core.core.dep import relation_matrix

        D = relation_matrix(g / g.max(), delta)
        A = D * mesh.areas[None, :]
        rho = np.max(np.abs(np.linalg.eigvals(A)))
        S = np.linalg.inv(np.eye(len(V)) - (c / rho) * A)
        dense = b.evecs.T @ (b.mass[:, None] * (S @ b.evecs))
        np.testing.assert_allclose(red, dense, atol=1e-8, rtol=0)
    dis = fmaps.distance_operator_reduced(b, g, 15)
    wphi = b.mass[:, None] * b.evecs
    np.testing.assert_allclose(dis, wphi.T @ g @ wphi / np.sqrt(mesh.total_area), atol=1e-12)


def test_kept_reductions_replace_the_distances(shape):
    """reduce_operators keeps Š and the distance operator on the basis: a map computed later
    without the N x N distances equals the one computed with them."""
    _, _, mesh, desc = shape
    mesh_b, desc_b, _ = _copy(shape, seed=4, rotate=True)
    g_a, g_b = dep_core.geodesic_distances(mesh), dep_core.geodesic_distances(mesh_b)
    opts = O(operator="lbo+dep", k=12, zoomout=False, orientation="none")
    ba, bb = fmaps.basis(mesh, 40), fmaps.basis(mesh_b, 40)
    fresh = tuple(fmaps.Basis(b.mesh, b.evals, b.evecs, b.mass, b.scale) for b in (ba, bb))
    with_g = fmaps.fmap_match(mesh, mesh_b, desc, desc_b, opts, distances_a=g_a, distances_b=g_b,
                              bases=fresh, info=(info_g := {}))
    with pytest.raises(ParameterError, match="reduce_operators"):
        fmaps.fmap_match(mesh, mesh_b, desc, desc_b, opts, bases=(ba, bb))
    fmaps.reduce_operators(ba, g_a, 12, ("dep",))
    fmaps.reduce_operators(bb, g_b, 12, ("dep",))
    kept = fmaps.fmap_match(mesh, mesh_b, desc, desc_b, opts, bases=(ba, bb),
                            info=(info_k := {}))
    np.testing.assert_array_equal(kept[0], with_g[0])
    np.testing.assert_allclose(np.abs(info_k["C"]), np.abs(info_g["C"]), atol=1e-6)
    with pytest.raises(ParameterError, match="size >= 20"):   # a larger map needs a new one
        fmaps.fmap_match(mesh, mesh_b, desc, desc_b, replace(opts, k=20), bases=(ba, bb))


def test_orientation_picks_the_true_map_not_the_flip(shape):
    V, _, mesh, desc = shape
    mesh_b, desc_b, truth = _copy(shape, seed=3, rotate=True)
    S = reflection_map(V)
    ba, bb = fmaps.basis(mesh, 60), fmaps.basis(mesh_b, 60)
    out = {}
    for orientation in ("preserving", "reversing"):
        tgt, _ = fmaps.fmap_match(mesh, mesh_b, desc, desc_b,
                                  O(operator="lbo", k=20, k_final=40, orientation=orientation),
                                  bases=(ba, bb))
        out[orientation] = tgt
    # preserving: the identity; reversing: the left-right flip truth ∘ S
    assert (out["preserving"] == truth).mean() > 0.99
    assert (out["reversing"] == truth[S]).mean() > 0.99
    # and the two really differ (the shape is not symmetric pointwise)
    assert (truth[S] != truth).mean() > 0.9


def test_mirrored_copy_is_detected(shape):
    V, _, mesh, desc = shape
    mesh_b, desc_b, truth = _copy(shape, seed=4, mirror=True)
    S = reflection_map(V)
    ba, bb = fmaps.basis(mesh, 60), fmaps.basis(mesh_b, 60)
    # the true map (vertex -> its mirror image) reverses orientation: 'reversing' finds it,
    # 'preserving' finds the orientation-preserving one, truth ∘ S
    rev, _ = fmaps.fmap_match(mesh, mesh_b, desc, desc_b,
                              O(operator="lbo", k=20, k_final=40, orientation="reversing"),
                              bases=(ba, bb))
    pres, _ = fmaps.fmap_match(mesh, mesh_b, desc, desc_b,
                               O(operator="lbo", k=20, k_final=40, orientation="preserving"),
                               bases=(ba, bb))
    assert (rev == truth).mean() > 0.99
    assert (pres == truth[S]).mean() > 0.99
    # the orientation operators themselves change sign under the mirror
    da, db = fmaps._prepare_descriptors(desc, desc_b, 8)
    wa = fmaps.orientation_operators(ba, da, 10)
    wb = fmaps.orientation_operators(bb, db, 10)
    C = fmaps.fmap_from_p2p(truth, ba, bb, 10, 10)  # the true (reversing) map
    res_pres = np.linalg.norm(np.matmul(C, wa) - np.matmul(wb, C))
    res_rev = np.linalg.norm(np.matmul(C, wa) + np.matmul(wb, C))
    assert res_rev < 0.05 * res_pres


def test_p2p_direction(shape):
    _, _, mesh, _ = shape
    mesh_b, _, truth = _copy(shape, seed=5)
    ba, bb = fmaps.basis(mesh, 30), fmaps.basis(mesh_b, 30)
    # C of the map A -> B (truth), then back: the same map, not its inverse
    C = fmaps.fmap_from_p2p(truth, ba, bb, 30, 30)
    tgt, dist = fmaps.fmap_to_p2p(C, ba, bb)
    np.testing.assert_array_equal(tgt, truth)
    assert dist.max() < 1e-6  # (the distance is computed through |q|² + |p|² − 2 q·p)
    inverse = np.argsort(truth)
    assert (inverse != truth).any()  # the test would notice the wrong direction
    # C carries a function on A to B: f_B = f_A ∘ truth⁻¹, i.e. f_B[truth] = f_A
    f_a = ba.evecs[:, :10] @ np.random.default_rng(0).normal(size=10)  # in the span
    f_b = bb.evecs[:, :30] @ (C @ ba.project(f_a, 30))
    np.testing.assert_allclose(f_b[truth], f_a, atol=1e-8)


def test_p2p_between_different_meshes_has_the_source_length():
    Va, Fa = bumpy(3)
    Vb, Fb = bumpy(4)  # its first 642 vertices are A's
    ma, mb = dep_core.mesh_from_arrays(Va, Fa), dep_core.mesh_from_arrays(Vb, Fb)
    da, db = dep_core.wks(ma, n=20, k=40), dep_core.wks(mb, n=20, k=40)
    tgt, _ = fmaps.fmap_match(ma, mb, da, db, O(operator="lbo", k=15, k_final=30))
    assert tgt.shape == (ma.n_vertices,) and tgt.max() < mb.n_vertices
    # a coarse and a fine sampling of the same surface: points land on their own position
    err = np.linalg.norm(mb.vertices[tgt] - ma.vertices, axis=1)
    assert np.median(err) < 0.02 and np.mean(err < 0.1) > 0.95


def test_bad_input():
    V, F = bumpy(1)
    m = dep_core.mesh_from_arrays(V, F)
    d = np.random.default_rng(0).normal(size=(m.n_vertices, 4))
    with pytest.raises(ParameterError, match="shape"):
        fmaps.fmap_match(m, m, d[:-1], d)
    with pytest.raises(ParameterError, match="width"):
        fmaps.fmap_match(m, m, d, d[:, :3])
    with pytest.raises(ParameterError, match="distances"):
        fmaps.fmap_match(m, m, d, d, O(operator="dep", k=5, k_final=5))
    with pytest.raises(ParameterError, match="operator"):
        O(operator="xyz", k=5, k_final=5)


def test_progress_is_monotone_and_cancel_stops(shape):
    from dep_core.core.errors import Cancelled

    _, _, mesh, desc = shape
    mesh_b, desc_b, _truth = _copy(shape, seed=5, rotate=True)
    seen = []
    _tgt, _ = fmaps.fmap_match(mesh, mesh_b, desc, desc_b, O(operator="lbo", k=(10, 15), k_final=30),
                              progress=lambda f, s: seen.append((f, s)))
    fractions = [f for f, _ in seen]
    assert fractions == sorted(fractions) and fractions[-1] == 1.0
    assert any("ZoomOut" in s for _, s in seen)
    calls = []
    with pytest.raises(Cancelled):
        fmaps.fmap_match(mesh, mesh_b, desc, desc_b, O(operator="lbo", k=(10, 15), k_final=30),
                         cancel=lambda: calls.append(1) or len(calls) > 3)
    b = fmaps.basis_with_operators(mesh, k=20, k_ops=10,
                                   progress=lambda f, s: seen.append((f, s)))
    assert b.kept_operator("dep").shape == (10, 10)


def test_options_are_passed_whole_and_auto_is_resolved_once(shape):
    """fmap_problem takes the options whole and refuses an unresolved 'auto'; a map computed
    with distances keeps its reductions in the basis' explicit operator cache."""
    _, _, mesh, desc = shape
    mesh_b, desc_b, _ = _copy(shape, seed=6, rotate=True)
    ba, bb = fmaps.basis(mesh, 20), fmaps.basis(mesh_b, 20)
    da, db = fmaps._prepare_descriptors(desc, desc_b, 16)
    with pytest.raises(ParameterError, match="resolve 'auto'"):
        fmaps.fmap_problem(ba, bb, da, db, O(k=10))
    prob = fmaps.fmap_problem(ba, bb, da, db, O(k=10).resolved(False))
    assert set(prob.terms) == {"descr", "dcomm", "lbo", "orient"} and prob.ka == 10
    g_a, g_b = dep_core.geodesic_distances(mesh), dep_core.geodesic_distances(mesh_b)
    info = {}
    fmaps.fmap_match(mesh, mesh_b, desc, desc_b, O(k=(8, 10), k_final=20), distances_a=g_a,
                     distances_b=g_b, bases=(ba, bb), info=info)
    assert info["operator"] == "lbo+dep" and set(ba.operators) == {("dep", 1.0, 0.1)}
    np.testing.assert_allclose(ba.kept_operator("dep"),
                               fmaps.score_operator_reduced(ba, g_a, 10), atol=1e-12)

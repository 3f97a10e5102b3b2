"""Spectral baselines (docs/SPEC.md §2): Laplacian, eigenpairs, HKS, WKS and the spectral relations.

The references here are independent of dep_core.core.spectral: a cotangent Laplacian written out by
hand, ``scipy.linalg.eigh`` on the dense matrices, and HKS/WKS written from their definitions.
"""
from __future__ import annotations

import itertools
import warnings

import numpy as np
import pytest
import scipy.linalg as sla
from meshgen import icosphere
from scipy.spatial.distance import cdist

import dep_core
from dep_core.core import spectral
from dep_core.core.errors import MeshError, ParameterError

# ---------------------------------------------------------------------------------------------
# test meshes
# ---------------------------------------------------------------------------------------------

def torus(nu: int = 15, nv: int = 20, R: float = 1.0, r: float = 0.4,
          noise: float = 0.0, seed: int = 0) -> tuple[np.ndarray, np.ndarray]:
    """A torus grid of ``nu * nv`` vertices; ``noise`` jitters the vertices (breaks symmetry)."""
    u, w = np.meshgrid(np.arange(nu) * 2 * np.pi / nu, np.arange(nv) * 2 * np.pi / nv,
                       indexing="ij")
    v = np.stack([(R + r * np.cos(w)) * np.cos(u), (R + r * np.cos(w)) * np.sin(u),
                  r * np.sin(w)], axis=-1).reshape(-1, 3)
    if noise:
        v = v + noise * np.random.default_rng(seed).standard_normal(v.shape)
    idx = np.arange(nu * nv).reshape(nu, nv)
    a, b = idx, np.roll(idx, -1, axis=0)
    c, d = np.roll(idx, -1, axis=1), np.roll(b, -1, axis=1)
    faces = np.concatenate([np.stack([a, b, d], -1).reshape(-1, 3),
                            np.stack([a, d, c], -1).reshape(-1, 3)])
    return v, faces


@pytest.fixture(scope="module")
def bumpy():
    """300 vertices, no symmetry: every eigenvalue simple, so a truncation is well defined."""
    return dep_core.mesh_from_arrays(*torus(noise=0.02), name="bumpy torus")


@pytest.fixture(scope="module")
def bumpy_dense(bumpy):
    """All eigenpairs of the hand-built (L, M) of ``bumpy`` at unit area, dense."""
    L, M = reference_laplacian(bumpy.vertices, bumpy.faces)
    evals, evecs = sla.eigh(L, M)
    return evals, evecs, np.diag(M)


def reference_laplacian(v: np.ndarray, f: np.ndarray):
    """Cotangent stiffness (PSD) and barycentric mass of the mesh scaled to unit area, dense,
    written from the formulas: L_ij = −(cot α_ij + cot β_ij) / 2, L_ii = −Σ_j L_ij."""
    n = len(v)
    area = 0.5 * np.linalg.norm(np.cross(v[f[:, 1]] - v[f[:, 0]], v[f[:, 2]] - v[f[:, 0]]),
                                axis=1)
    L = np.zeros((n, n))
    m = np.zeros(n)
    for tri, a in zip(f, area):
        for k in range(3):
            i, j, o = tri[k], tri[(k + 1) % 3], tri[(k + 2) % 3]
            e1, e2 = v[i] - v[o], v[j] - v[o]
            cot = e1 @ e2 / np.linalg.norm(np.cross(e1, e2))
            L[i, j] -= cot / 2
            L[j, i] -= cot / 2
            m[tri[k]] += a / 3
    L -= np.diag(L.sum(axis=1))
    return L, np.diag(m / area.sum())


def hks_by_definition(evals, evecs, n):
    """HKS straight from docs/SPEC.md §2, one time and one eigenpair at a time."""
    nonzero = evals[evals > 1e-8 * evals.max()]
    times = np.exp(np.linspace(np.log(4 * np.log(10) / nonzero.max()),
                               np.log(4 * np.log(10) / nonzero.min()), n))
    out = np.zeros((evecs.shape[0], n))
    for j, t in enumerate(times):
        for lam, phi in zip(evals, evecs.T):
            out[:, j] += np.exp(-t * lam) * phi ** 2
        out[:, j] /= np.exp(-t * evals).sum()
    return out, times


def wks_by_definition(evals, evecs, n):
    """WKS straight from docs/SPEC.md §2."""
    keep = evals > 1e-8 * evals.max()
    logs, phis = np.log(evals[keep]), evecs[:, keep]
    sigma = 7 * (logs.max() - logs.min()) / n
    energies = np.linspace(logs.min() + 2 * sigma, logs.max() - 2 * sigma, n)
    out = np.zeros((evecs.shape[0], n))
    for j, e in enumerate(energies):
        g = np.exp(-(e - logs) ** 2 / (2 * sigma ** 2))
        out[:, j] = (phis ** 2) @ g / g.sum()
    return out


def rotation(seed: int = 3) -> np.ndarray:
    q, _ = np.linalg.qr(np.random.default_rng(seed).standard_normal((3, 3)))
    return q * np.sign(np.linalg.det(q))


# ---------------------------------------------------------------------------------------------
# Laplacian and eigenpairs
# ---------------------------------------------------------------------------------------------

def test_laplacian_matches_hand_built_cotangent_and_mass(bumpy):
    L, M = spectral.laplacian(bumpy)
    L_ref, M_ref = reference_laplacian(bumpy.vertices, bumpy.faces)
    np.testing.assert_allclose(L.toarray(), L_ref, atol=1e-12)
    np.testing.assert_allclose(M.toarray(), M_ref, atol=1e-15)
    assert M.sum() == pytest.approx(1.0, abs=1e-14)  # unit area
    assert np.linalg.eigvalsh(L.toarray()).min() > -1e-10  # PSD sign convention


def test_laplacian_without_area_normalisation_uses_mesh_areas(bumpy):
    L, M = spectral.laplacian(bumpy, normalize_area=False)
    L1, _ = spectral.laplacian(bumpy)
    np.testing.assert_allclose(M.diagonal(), bumpy.areas, rtol=1e-14)
    np.testing.assert_allclose(L.toarray(), L1.toarray())  # cotangents are scale free


@pytest.mark.parametrize("solver", ["sparse", "dense"])
def test_eigenpairs_match_dense_reference(bumpy, bumpy_dense, solver):
    ref_vals, ref_vecs, mass = bumpy_dense
    evals, evecs = spectral.eigenpairs(bumpy, k=40, solver=solver)
    np.testing.assert_allclose(evals[1:], ref_vals[1:40], rtol=1e-9)
    assert abs(evals[0]) < 1e-9
    # M-orthonormal, and the same eigenvectors up to sign (all eigenvalues are simple here)
    np.testing.assert_allclose(evecs.T @ (mass[:, None] * evecs), np.eye(40), atol=1e-10)
    overlap = np.abs(np.einsum("ik,ik->k", evecs, mass[:, None] * ref_vecs[:, :40]))
    np.testing.assert_allclose(overlap, 1.0, atol=1e-8)
    assert np.all(np.diff(evals) > 0)


def test_unit_sphere_spectrum_has_multiplicities_1_3_5_7():
    mesh = dep_core.mesh_from_arrays(*icosphere(3), name="icosphere")  # 642 vertices
    # k = 16 here made plain eigsh skip one of the 4 copies of an l = 3 eigenvalue (icosahedral
    # symmetry splits the 7 into 3 + 4) and return an l = 4 one: the missed-eigenvalue check
    # in eigenpairs must catch it.
    evals, _ = spectral.eigenpairs(mesh, k=16)
    # unit-area sphere: radius² = 1 / (4π), so λ_l = l(l+1) / radius² = 4π l(l+1), 2l+1 times
    expected = np.concatenate([np.full(2 * ell + 1, 4 * np.pi * ell * (ell + 1))
                               for ell in range(4)])
    assert abs(evals[0]) < 1e-8
    np.testing.assert_allclose(evals[1:], expected[1:], rtol=0.02)
    groups = [evals[1:4], evals[4:9], evals[9:16]]
    for g, h in itertools.pairwise(groups):
        assert g.max() - g.min() < 0.1 * (h.min() - g.max())  # clusters, clearly separated


def test_eigenpairs_of_two_components_give_two_zeros():
    v1, f1 = torus(noise=0.02)
    v2, f2 = icosphere(2)
    mesh = dep_core.mesh_from_arrays(np.vstack([v1, v2 + 5.0]), np.vstack([f1, f2 + len(v1)]))
    evals, _ = spectral.eigenpairs(mesh, k=30)
    assert np.all(np.abs(evals[:2]) < 1e-8) and evals[2] > 1.0
    assert spectral.nonzero_eigenvalues(evals).sum() == 28
    h = spectral.hks(mesh, n=20, k=30)
    w = spectral.wks(mesh, n=20, k=30)
    assert np.isfinite(h).all() and np.isfinite(w).all()
    # the first nonzero eigenvalue sets the longest time (pyFM's abs_ev[1] would be 0 here)
    t = spectral.hks_times(evals, 20)
    assert t[-1] == pytest.approx(4 * np.log(10) / evals[2])


def test_unreferenced_vertex_gets_zero_rows_and_changes_nothing_else(bumpy):
    extra = dep_core.mesh_from_arrays(np.vstack([bumpy.vertices, [[9.0, 9.0, 9.0]]]),
                                      bumpy.faces)
    h0 = spectral.hks(bumpy, n=10, k=20)
    h1 = spectral.hks(extra, n=10, k=20)
    np.testing.assert_allclose(h1[:-1], h0, rtol=1e-8, atol=1e-12)
    assert np.all(h1[-1] == 0.0)


def test_zero_area_faces_are_left_out_of_the_laplacian(bumpy):
    # a new vertex on the edge 0-1 in a sliver face of zero area: infinite cotangents if kept
    v = np.vstack([bumpy.vertices, 0.5 * (bumpy.vertices[0] + bumpy.vertices[1])])
    f = np.vstack([bumpy.faces, [[0, 1, len(v) - 1]]])
    mesh = dep_core.mesh_from_arrays(v, f)
    L, _ = spectral.laplacian(mesh)
    assert np.isfinite(L.data).all()
    h = spectral.hks(mesh, n=10, k=20)
    np.testing.assert_allclose(h[:-1], spectral.hks(bumpy, n=10, k=20), rtol=1e-8)


def test_bad_parameters_and_tiny_meshes():
    tet = dep_core.mesh_from_arrays([[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1]],
                                    [[0, 2, 1], [0, 1, 3], [0, 3, 2], [1, 2, 3]], name="tet.off")
    with pytest.raises(ParameterError):
        spectral.eigenpairs(tet, k=1)
    with pytest.raises(ParameterError):
        spectral.eigenpairs(tet, k=3, solver="magic")
    with pytest.warns(UserWarning, match=r"tet\.off"):
        evals, evecs = spectral.eigenpairs(tet, k=100)
    assert evals.shape == (3,) and evecs.shape == (4, 3)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        assert spectral.hks(tet, n=7, k=100).shape == (4, 7)
    flat = dep_core.mesh_from_arrays([[0, 0, 0], [1, 0, 0], [2, 0, 0]], [[0, 1, 2]],
                                     name="flat.off")
    with pytest.raises(MeshError, match=r"flat\.off"):
        spectral.laplacian(flat)
    tri = dep_core.mesh_from_arrays(np.eye(3), [[0, 1, 2]])
    with pytest.raises(ParameterError, match="two distinct"):  # one nonzero eigenvalue only
        spectral.wks(tri, n=4, k=2)
    with pytest.raises(ParameterError):
        spectral.hks(tet, n=0, k=3)


# ---------------------------------------------------------------------------------------------
# HKS and WKS
# ---------------------------------------------------------------------------------------------

def test_hks_wks_sparse_k40_match_dense_reference(bumpy, bumpy_dense):
    ref_vals, ref_vecs, _ = bumpy_dense
    assert ref_vals[40] - ref_vals[39] > 1e-3 * ref_vals[39]  # the truncation is well defined
    h_ref, _ = hks_by_definition(ref_vals[:40], ref_vecs[:, :40], 30)
    w_ref = wks_by_definition(ref_vals[:40], ref_vecs[:, :40], 30)
    h = spectral.hks(bumpy, n=30, k=40)  # the sparse path (300 vertices, k = 40)
    w = spectral.wks(bumpy, n=30, k=40)
    np.testing.assert_allclose(h, h_ref, rtol=1e-6, atol=1e-6 * np.abs(h_ref).max())
    np.testing.assert_allclose(w, w_ref, rtol=1e-6, atol=1e-6 * np.abs(w_ref).max())


def test_hks_and_wks_columns_normalised_as_specified(bumpy):
    evals, evecs = spectral.eigenpairs(bumpy, k=40)
    h = spectral.hks(bumpy, n=9, k=40, evals=evals, evecs=evecs)
    # one column by hand: column 4 of 9 is the geometric middle of the two end times
    t = np.sqrt((4 * np.log(10) / evals[-1]) * (4 * np.log(10) / evals[1]))
    weights = np.exp(-t * evals)
    x = 17
    assert h[x, 4] == pytest.approx(np.sum(weights * evecs[x] ** 2) / weights.sum(), rel=1e-12)
    # Σ_x Ω_x φ_k(x)² = 1, so every normalised column integrates to 1 on the unit-area mesh
    omega = bumpy.areas / bumpy.total_area
    np.testing.assert_allclose(omega @ h, 1.0, rtol=1e-10)
    w = spectral.wks(bumpy, n=9, k=40, evals=evals, evecs=evecs)
    np.testing.assert_allclose(omega @ w, 1.0, rtol=1e-10)
    # the first WKS energy by hand
    logs = np.log(evals[1:])
    sigma = 7 * (logs[-1] - logs[0]) / 9
    g = np.exp(-(logs[0] + 2 * sigma - logs) ** 2 / (2 * sigma ** 2))
    assert w[x, 0] == pytest.approx(np.sum(g * evecs[x, 1:] ** 2) / g.sum(), rel=1e-12)


def test_precomputed_eigenpairs_first_k_are_used(bumpy):
    evals, evecs = spectral.eigenpairs(bumpy, k=40)
    np.testing.assert_allclose(spectral.hks(bumpy, n=8, k=25, evals=evals, evecs=evecs),
                               spectral.hks(bumpy, n=8, k=25), rtol=1e-9)
    with pytest.raises(ParameterError):
        spectral.hks(bumpy, evals=evals, evecs=evecs[:10])


def test_rigid_motion_and_uniform_scaling_leave_hks_wks_unchanged(bumpy):
    moved = dep_core.mesh_from_arrays(3.7 * bumpy.vertices @ rotation().T + [1.0, -2.0, 0.5],
                                      bumpy.faces)
    for fn in (spectral.hks, spectral.wks):
        a, b = fn(bumpy, n=20, k=30), fn(moved, n=20, k=30)
        np.testing.assert_allclose(b, a, rtol=1e-7, atol=1e-9 * np.abs(a).max())
    # without area normalisation the spectrum scales as 1 / s²
    e1, _ = spectral.eigenpairs(bumpy, k=10, normalize_area=False)
    e2, _ = spectral.eigenpairs(moved, k=10, normalize_area=False)
    np.testing.assert_allclose(e2[1:], e1[1:] / 3.7 ** 2, rtol=1e-8)


def test_permuting_vertices_permutes_hks_wks(bumpy):
    perm = np.random.default_rng(5).permutation(bumpy.n_vertices)
    inverse = np.argsort(perm)
    shuffled = dep_core.mesh_from_arrays(bumpy.vertices[perm], inverse[bumpy.faces])
    for fn in (spectral.hks, spectral.wks):
        a, b = fn(bumpy, n=20, k=30), fn(shuffled, n=20, k=30)
        np.testing.assert_allclose(b, a[perm], rtol=1e-7, atol=1e-9 * np.abs(a).max())


# ---------------------------------------------------------------------------------------------
# relations
# ---------------------------------------------------------------------------------------------

@pytest.mark.parametrize("normalize_area", [True, False])
def test_hks_relation_identity_with_barycentric_areas(bumpy, normalize_area):
    """Section 6: D_f Ω e = HKS_t, exactly, for the truncated spectrum."""
    evals, evecs = spectral.eigenpairs(bumpy, k=30, normalize_area=normalize_area)
    t = 2.0 / evals[5]
    df = spectral.hks_relation(bumpy, t, k=30, normalize_area=normalize_area)
    omega = bumpy.areas / (bumpy.total_area if normalize_area else 1.0)
    heat = (evecs ** 2) @ np.exp(-t * evals)
    np.testing.assert_allclose(df @ omega, heat, rtol=1e-8)
    np.testing.assert_allclose(df, df.T)


def test_scaled_hks_relation_gives_the_hks_columns(bumpy):
    evals, evecs = spectral.eigenpairs(bumpy, k=30)
    times = spectral.hks_times(evals, 6)
    h = spectral.hks(bumpy, n=6, k=30, evals=evals, evecs=evecs)
    omega = bumpy.areas / bumpy.total_area
    for j in (0, 3, 5):
        df = spectral.hks_relation(bumpy, times[j], scaled=True, evals=evals, evecs=evecs)
        np.testing.assert_allclose(df @ omega, h[:, j], rtol=1e-8)


def test_diffusion_distances_brute_force_and_eccentricity(bumpy):
    evals, evecs = spectral.eigenpairs(bumpy, k=30)
    t = 1.0 / evals[3]
    d = spectral.diffusion_distances(bumpy, t, k=30)
    assert d.shape == (300, 300) and d.dtype == np.float64
    np.testing.assert_array_equal(np.diag(d), 0.0)
    np.testing.assert_array_equal(d, d.T)
    for x, y in [(0, 1), (3, 250), (100, 200)]:
        brute = np.sqrt(np.sum(np.exp(-2 * t * evals) * (evecs[x] - evecs[y]) ** 2))
        assert d[x, y] == pytest.approx(brute, rel=1e-7)
    # Sun et al.: ∫ d_t² dy / Ω_M = HKS_2t(x) − 2 / Ω_M + H(2t) / Ω_M  (Ω_M = 1 here)
    omega = bumpy.areas / bumpy.total_area
    heat = np.exp(-2 * t * evals)
    np.testing.assert_allclose((d ** 2) @ omega, (evecs ** 2) @ heat - 2 + heat.sum(),
                               rtol=1e-8)
    with pytest.raises(ParameterError):
        spectral.diffusion_distances(bumpy, -1.0)


def test_descriptor_distances_against_cdist():
    rng = np.random.default_rng(2)
    desc = rng.standard_normal((500, 16)) * 3 + 100.0  # an offset the centring must absorb
    ref = cdist(desc, desc)
    d = spectral.descriptor_distances(desc, block=128)
    np.testing.assert_allclose(d, ref, rtol=1e-9, atol=1e-8 * ref.max())
    np.testing.assert_array_equal(np.diag(d), 0.0)
    np.testing.assert_array_equal(d, d.T)
    np.testing.assert_array_equal(spectral.descriptor_distances(desc, exact=True), ref)
    with pytest.raises(ParameterError):
        spectral.descriptor_distances(np.full((3, 2), np.nan))


def test_descriptor_results_carry_the_scale_of_each_column(bumpy, tmp_path):
    """HKS: the times of the mesh's spectrum, WKS: its energies, DEP: δ; a cache hit gives the
    same, an entry stored without them gives None (and the values as before)."""
    evals, _ = spectral.eigenpairs(bumpy, 30)
    cache = dep_core.DescriptorCache(tmp_path)
    for kind, want in (("hks", spectral.hks_times(evals, 12)),
                       ("wks", spectral.wks_energies(evals, 12)[0])):
        spec = dep_core.DescriptorSpec(kind=kind, dim=12, eigs=30)
        res = dep_core.compute_descriptor(bumpy, spec, cache=cache)
        np.testing.assert_array_equal(res.scales, want)
        fn = spectral.hks if kind == "hks" else spectral.wks
        np.testing.assert_array_equal(res.values, fn(bumpy, n=12, k=30))
        hit = dep_core.compute_descriptor(bumpy, spec, cache=cache)
        assert hit.from_cache
        np.testing.assert_array_equal(hit.scales, want)
        for f in tmp_path.glob("scales-*.npy"):
            f.unlink()
        old = dep_core.compute_descriptor(bumpy, spec, cache=cache)
        assert old.from_cache and old.scales is None
        np.testing.assert_array_equal(old.values, res.values)
    dep = dep_core.compute_descriptor(bumpy, dep_core.DescriptorSpec(scales=(0.05, 0.5)))
    np.testing.assert_array_equal(dep.scales, [0.05, 0.5])


def test_hks_wks_are_the_same_bits_on_one_or_two_blas_threads(bumpy):
    """A dep batch or dep evaluate worker runs one BLAS thread, the CLI and the viewer all the
    cores: their HKS/WKS must be the same bits (the evaluation's tables on two workers equal the
    sequential run's). OpenBLAS splits a product's sums by thread count, so a product outside the
    one-thread limit broke this (seen at a few hundred vertices)."""
    from threadpoolctl import threadpool_limits

    mesh = bumpy
    evals, evecs = spectral.eigenpairs(mesh, k=100)
    for fn in (spectral.hks, spectral.wks):
        with threadpool_limits(limits=1, user_api="blas"):
            one = fn(mesh, n=100, evals=evals, evecs=evecs)
        with threadpool_limits(limits=2, user_api="blas"):
            two = fn(mesh, n=100, evals=evals, evecs=evecs)
        assert np.array_equal(one, two), fn.__name__

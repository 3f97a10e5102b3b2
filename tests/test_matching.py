"""Matching in descriptor space (docs/SPEC.md §3): dissimilarity, normalisation, nearest neighbours."""
from __future__ import annotations

import numpy as np
import pytest

import dep_core
from dep_core.core import matching
from dep_core.core.errors import ParameterError


@pytest.fixture(scope="module")
def pair():
    rng = np.random.default_rng(7)
    a = rng.normal(3.0, 2.0, (120, 6)) * [1, 10, 100, 0.1, 1, 1]
    b = rng.normal(-1.0, 0.5, (80, 6)) * [1, 10, 100, 0.1, 1, 1]
    return a, b


def test_dissimilarity_matches_brute_force(pair):
    a, b = pair
    q = a[5]
    d = matching.dissimilarity(q, b)
    brute = np.array([np.sqrt(sum((q[j] - row[j]) ** 2 for j in range(6))) for row in b])
    np.testing.assert_allclose(d, brute, rtol=1e-13)
    assert d.shape == (80,)
    assert matching.dissimilarity(b[3], b)[3] == 0.0
    with pytest.raises(ParameterError, match="dimensions"):
        matching.dissimilarity(q[:4], b)


def test_zscore_statistics_are_pooled_over_both_shapes(pair):
    a, b = pair
    na, nb = matching.normalize_descriptors(a, b, "zscore")
    assert na.shape == a.shape and nb.shape == b.shape
    stacked = np.vstack([na, nb])
    np.testing.assert_allclose(stacked.mean(axis=0), 0.0, atol=1e-12)
    np.testing.assert_allclose(stacked.std(axis=0), 1.0, rtol=1e-12)
    # pooled, not per shape: each shape alone is off-centre (their means differ)
    assert np.all(na.mean(axis=0) > 0.5) and np.all(nb.mean(axis=0) < -0.5)
    # the same affine map on both shapes: distances between them are just rescaled per column
    pooled = np.vstack([a, b])
    np.testing.assert_allclose(na, (a - pooled.mean(0)) / pooled.std(0), rtol=1e-12)
    np.testing.assert_array_equal(a, pair[0])  # inputs untouched


def test_minmax_and_none(pair):
    a, b = pair
    na, nb = matching.normalize_descriptors(a, b, "minmax")
    stacked = np.vstack([na, nb])
    np.testing.assert_allclose(stacked.min(axis=0), 0.0, atol=1e-15)
    np.testing.assert_allclose(stacked.max(axis=0), 1.0, rtol=1e-14)
    ra, rb = matching.normalize_descriptors(a, b, "none")
    np.testing.assert_array_equal(ra, a)
    np.testing.assert_array_equal(rb, b)
    assert ra is not a and ra.dtype == np.float64


@pytest.mark.parametrize("method", ["zscore", "minmax"])
def test_constant_columns_become_zero_not_nan(method):
    a = np.column_stack([np.arange(4.0), np.full(4, 0.1), np.zeros(4)])
    b = np.column_stack([np.arange(3.0), np.full(3, 0.1), np.zeros(3)])
    # a column equal up to rounding (0.1 * 3 / 3 != 0.1 in binary)
    a[1, 1] = 0.1 * 3 / 3
    na, nb = matching.normalize_descriptors(a, b, method)
    assert np.isfinite(na).all() and np.isfinite(nb).all()
    np.testing.assert_array_equal(na[:, 1:], 0.0)
    np.testing.assert_array_equal(nb[:, 1:], 0.0)
    assert np.ptp(na[:, 0]) > 0


def test_normalisation_rejects_bad_input(pair):
    a, b = pair
    with pytest.raises(ParameterError, match="dimensions"):
        matching.normalize_descriptors(a, b[:, :3])
    with pytest.raises(ParameterError, match="normalisation"):
        matching.normalize_descriptors(a, b, "l2")
    bad = a.copy()
    bad[0, 0] = np.nan
    with pytest.raises(ParameterError, match="NaN"):
        matching.normalize_descriptors(bad, b)


def test_default_normalization_follows_contract():
    for kind in ("dep", "onestep", "agd", "d"):
        assert matching.default_normalization(kind) == "none"
    for kind in ("hks", "wks"):
        assert matching.default_normalization(kind) == "zscore"
    from dep_core.core.descriptors import KINDS

    assert {matching.default_normalization(k) for k in KINDS} <= set(matching.NORMALIZATIONS)
    with pytest.raises(ParameterError):
        matching.default_normalization("sift")


def test_nearest_neighbours_of_a_permuted_copy_recover_the_permutation(pair):
    a, _ = pair
    perm = np.random.default_rng(1).permutation(len(a))
    b = a[perm]  # b[i] = a[perm[i]], so a[j] sits at b[argsort(perm)[j]]
    idx, dist = matching.nearest_neighbours(a, b)
    np.testing.assert_array_equal(idx, np.argsort(perm))
    np.testing.assert_array_equal(dist, 0.0)
    assert idx.dtype == np.int64 and idx.shape == (len(a),)


def test_nearest_neighbours_match_brute_force(pair):
    a, b = pair
    brute = np.linalg.norm(a[:, None, :] - b[None, :, :], axis=2)
    idx, dist = matching.nearest_neighbours(a, b, jobs=1)
    np.testing.assert_array_equal(idx, brute.argmin(axis=1))
    np.testing.assert_allclose(dist, brute.min(axis=1), rtol=1e-12)
    idx3, dist3 = matching.nearest_neighbours(a, b, k=3)
    assert idx3.shape == (len(a), 3)
    np.testing.assert_array_equal(idx3, np.argsort(brute, axis=1)[:, :3])
    assert np.all(np.diff(dist3, axis=1) >= 0)
    one = matching.nearest_neighbours(a, b[:1], k=3)[0]
    assert one.shape == (len(a), 1)  # k clipped to the target size, still 2-D
    with pytest.raises(ParameterError):
        matching.nearest_neighbours(a, b, k=0)
    with pytest.raises(ParameterError):
        matching.nearest_neighbours(a, b, jobs=0)


def test_hks_of_a_permuted_mesh_is_matched_back():
    """End to end: HKS on a torus with its vertices shuffled, z-scored, matched by the KD-tree."""
    from dep_core.core import spectral

    nu, nv = 12, 16
    u, w = np.meshgrid(np.arange(nu) * 2 * np.pi / nu, np.arange(nv) * 2 * np.pi / nv,
                       indexing="ij")
    v = np.stack([(1 + 0.4 * np.cos(w)) * np.cos(u), (1 + 0.4 * np.cos(w)) * np.sin(u),
                  0.4 * np.sin(w)], axis=-1).reshape(-1, 3)
    v += 0.03 * np.random.default_rng(0).standard_normal(v.shape)  # no symmetric twins
    idx = np.arange(nu * nv).reshape(nu, nv)
    a, b = idx, np.roll(idx, -1, axis=0)
    c, d = np.roll(idx, -1, axis=1), np.roll(b, -1, axis=1)
    f = np.concatenate([np.stack([a, b, d], -1).reshape(-1, 3),
                        np.stack([a, d, c], -1).reshape(-1, 3)])
    perm = np.random.default_rng(4).permutation(len(v))
    mesh_a = dep_core.mesh_from_arrays(v, f)
    mesh_b = dep_core.mesh_from_arrays(v[perm], np.argsort(perm)[f])
    ha, hb = matching.normalize_descriptors(spectral.hks(mesh_a, n=16, k=30),
                                            spectral.hks(mesh_b, n=16, k=30),
                                            matching.default_normalization("hks"))
    found, _ = matching.nearest_neighbours(ha, hb)
    np.testing.assert_array_equal(found, np.argsort(perm))


def test_products_search_gives_the_same_map_whatever_the_block():
    # the block only sizes the float32 products (128 rows by default: the block stays in the
    # cache); near ties (tiny noise) and exact ties (duplicated rows) must come out the same
    rng = np.random.default_rng(3)
    b = rng.normal(size=(1500, 60))
    b[700:760] = b[100:160]                      # exact duplicates: the lower index wins
    a = b[rng.permutation(1500)[:1100]] + 1e-9 * rng.normal(size=(1100, 60))
    brute = ((a[:, None, :] - b[None, :, :]) ** 2).sum(-1)
    ref_idx, ref_dist = matching.nearest_neighbours(a, b, block=1024)
    np.testing.assert_array_equal(ref_idx, brute.argmin(axis=1))
    for block in (1, 7, 128, 5000):
        idx, dist = matching.nearest_neighbours(a, b, block=block)
        np.testing.assert_array_equal(idx, ref_idx)
        np.testing.assert_array_equal(dist, ref_dist)
    default = matching.nearest_neighbours.__defaults__[-1]
    assert default == matching.NN_BLOCK == 128


def test_products_search_is_the_same_on_one_thread_or_several(monkeypatch):
    # the blocks run on the search's own threads, one BLAS thread each (BLAS's threads
    # busy-wait on small products); the threads share the blocks and change nothing
    import threadpoolctl

    rng = np.random.default_rng(4)
    b = rng.normal(size=(900, 50))
    a = b[rng.permutation(900)] + 1e-9 * rng.normal(size=(900, 50))
    one = matching.nearest_neighbours(a, b, jobs=1, block=64)
    limits = []
    real = threadpoolctl.threadpool_limits

    def spy(*args, **kwargs):
        limits.append(kwargs.get("limits", args[0] if args else None))
        return real(*args, **kwargs)

    monkeypatch.setattr(threadpoolctl, "threadpool_limits", spy)
    several = matching.nearest_neighbours(a, b, jobs=3, block=64)
    np.testing.assert_array_equal(one[0], several[0])
    np.testing.assert_array_equal(one[1], several[1])
    assert limits == [1]          # the products ran on one BLAS thread

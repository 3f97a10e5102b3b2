"""All-pairs geodesics: Dijkstra exactly equal to scipy's, heat and exact close to the truth."""
from __future__ import annotations

import numpy as np
import pytest
from meshgen import bumpy_sphere, icosphere, square_grid, two_components
from scipy.sparse.csgraph import dijkstra

from dep_core.core.errors import Cancelled, MemoryBudgetError, ParameterError
from dep_core.core.geodesics import (
    check_budget,
    estimate_bytes,
    exact_distances,
    geodesic_distances,
    memory_budget,
    parse_size,
)
from dep_core.core.mesh import mesh_from_arrays


@pytest.fixture(scope="module")
def sphere():
    return mesh_from_arrays(*icosphere(3))


def great_circle(v):
    u = v / np.linalg.norm(v, axis=1, keepdims=True)
    return np.arccos(np.clip(u @ u.T, -1.0, 1.0))


def test_dijkstra_equals_scipy(sphere):
    ref = dijkstra(sphere.edge_graph, directed=False)
    g64 = geodesic_distances(sphere, float64=True)
    np.testing.assert_allclose(g64, ref, rtol=1e-14, atol=0)
    g32 = geodesic_distances(sphere)
    assert g32.dtype == np.float32
    np.testing.assert_allclose(g32, ref, rtol=1e-7)
    assert np.array_equal(g64, g64.T) or np.allclose(g64, g64.T, rtol=1e-14)
    assert (np.diag(g64) == 0).all()


@pytest.mark.parametrize("shape", ["noisy bumpy sphere", "square grid (many ties)"])
def test_heap_matches_scipy_on_irregular_and_tied_graphs(shape):
    """The 4-ary heap: irregular weights (deep heaps) and equal-length paths (ties) give
    scipy's distances too."""
    if shape.startswith("noisy"):
        v, f = bumpy_sphere(3)
        v = v + np.random.default_rng(0).normal(scale=0.01, size=v.shape)
    else:
        v, f = square_grid(20)
    mesh = mesh_from_arrays(v, f)
    ref = dijkstra(mesh.edge_graph, directed=False)
    np.testing.assert_allclose(geodesic_distances(mesh, float64=True), ref, rtol=1e-14, atol=0)



def noisy_sphere():
    v, f = bumpy_sphere(3)
    return mesh_from_arrays(v + np.random.default_rng(0).normal(scale=0.01, size=v.shape), f)


GRAPHS = {"noisy bumpy sphere": noisy_sphere,
          "square grid (many ties)": lambda: mesh_from_arrays(*square_grid(20)),
          "two components": lambda: mesh_from_arrays(*two_components(2))}


@pytest.mark.parametrize("shape", sorted(GRAPHS))
def test_kernel_is_scipys_to_the_last_bit_but_for_ties(shape):
    """The indexed heap: scipy's distances, bit for bit except (within an ulp) where two paths
    of different rounding tie; inf across components; the diameter is the largest finite."""
    mesh = GRAPHS[shape]()
    ref = dijkstra(mesh.edge_graph, directed=False)
    g64, diam = geodesic_distances(mesh, float64=True, return_diameter=True)
    finite = np.isfinite(ref)
    assert np.array_equal(np.isinf(g64), ~finite)
    assert (np.abs(g64[finite] - ref[finite]) <= np.spacing(ref[finite])).all()
    assert np.mean(g64[finite] == ref[finite]) > 0.99
    assert diam == ref[finite].max()


def test_jobs_do_not_change_the_result(sphere):
    one = geodesic_distances(sphere, float64=True, jobs=1)
    two = geodesic_distances(sphere, float64=True, jobs=2)
    np.testing.assert_array_equal(one, two)


def test_exact_distances_are_the_float64_originals_of_the_float32_ones():
    mesh = mesh_from_arrays(*two_components(2))  # inf across components too
    g64, g32 = geodesic_distances(mesh, float64=True), geodesic_distances(mesh)
    rng = np.random.default_rng(0)
    i, j = rng.integers(0, mesh.n_vertices, (2, 500))
    i[:3], j[:3] = 7, [7, 300, 7]  # the source itself, another component, a repeat
    got = exact_distances(mesh, jobs=2)(i, j)
    assert got.dtype == np.float64 and np.array_equal(got, g64[i, j])
    assert np.array_equal(got.astype(np.float32), g32[i, j])  # rounded to nearest
    assert exact_distances(mesh)(np.zeros(0, int), np.zeros(0, int)).shape == (0,)
    assert exact_distances(mesh, "heat") is None and exact_distances(mesh, "exact") is None


def test_components_are_infinitely_far():
    mesh = mesh_from_arrays(*two_components(1))
    for method in ("dijkstra", "heat", "exact"):
        g = geodesic_distances(mesh, method)
        n = mesh.n_vertices // 2
        assert np.isinf(g[:n, n:]).all() and np.isinf(g[n:, :n]).all(), method
        assert np.isfinite(g[:n, :n]).all() and np.isfinite(g[n:, n:]).all(), method


@pytest.mark.parametrize("method, tol", [("exact", 0.02), ("heat", 0.08), ("dijkstra", 0.15)])
def test_methods_approach_great_circle_distances(sphere, method, tol):
    g = geodesic_distances(sphere, method, float64=True)
    truth = great_circle(sphere.vertices)
    far = truth > 0.5
    err = np.abs(g[far] - truth[far]) / truth[far]
    assert np.median(err) < tol
    np.testing.assert_allclose(g, g.T, rtol=1e-12, atol=1e-12)  # symmetrised


def test_progress_and_cancel(sphere):
    seen = []
    geodesic_distances(sphere, progress=lambda f, s: seen.append(f))
    assert seen[0] == 0.0 and seen[-1] == pytest.approx(1.0) and seen == sorted(seen)
    with pytest.raises(Cancelled):
        geodesic_distances(sphere, cancel=lambda: True)


def test_memory_budget(monkeypatch, sphere):
    assert estimate_bytes(1000) >= 1000 * 1000 * 4
    monkeypatch.setenv("DEP_MEMORY_BUDGET", "8G")
    assert memory_budget() == 8 * 1024**3
    with pytest.raises(MemoryBudgetError, match="budget"):
        check_budget(200_000)
    with pytest.raises(MemoryBudgetError):
        geodesic_distances(sphere, budget=1000)
    monkeypatch.setenv("DEP_MEMORY_BUDGET", "lots")
    with pytest.raises(ParameterError):
        memory_budget()


@pytest.mark.parametrize("text, value", [("8G", 8 * 1024**3), ("512M", 512 * 1024**2),
                                         ("1.5g", int(1.5 * 1024**3)), ("1000", 1000),
                                         ("2GiB", 2 * 1024**3)])
def test_parse_size(text, value):
    assert parse_size(text) == value


def test_unknown_method(sphere):
    with pytest.raises(ParameterError, match="geodesic"):
        geodesic_distances(sphere, "fast-marching")

"""The exact diameter by bounding eccentricities (dep_core/core/diameter.py, docs/SPEC.md §1):
equal to the all-pairs maximum of finite distances, with few single-source runs."""
from __future__ import annotations

import numpy as np
import pytest
from meshgen import (
    bumpy_sphere,
    grid,
    human,
    icosphere,
    moved_copy,
    quadruped,
    torus,
    two_components,
)

import dep_core
from dep_core.core.diameter import exact_diameter
from dep_core.core.geodesics import geodesic_distances
from dep_core.core.mesh import mesh_from_arrays


def _all_pairs_max(mesh) -> float:
    g = geodesic_distances(mesh, float64=True)
    return float(g[np.isfinite(g)].max())


def _meshes():
    rng = np.random.default_rng(5)
    yield "human", human(4)
    yield "quadruped", quadruped(4)
    yield "torus", torus(16, 8)
    yield "grid", grid(9, 5, 2.0, 1.0)
    yield "bumpy", bumpy_sphere(2)
    V, F = grid(12, 7)
    yield "jittered grid", (V + rng.normal(scale=0.02, size=V.shape) * [1, 1, 0], F)
    V, F, _ = moved_copy(*human(3))
    yield "permuted human", (V, F)
    # several components of different sizes: the diameter is the largest finite distance
    Va, Fa = human(3)
    Vb, Fb = grid(4, 3, 0.2, 0.1)
    Vc, Fc = torus(10, 5, R=3.0, r=0.5)
    yield "three components", (np.concatenate([Va, Vb + 5, Vc - 9]),
                               np.concatenate([Fa, Fb + len(Va), Fc + len(Va) + len(Vb)]))
    V, F = two_components(1, offset=4.0)
    yield "two spheres and isolated vertices", (np.concatenate([V, [[9.0, 9, 9], [8, 8, 8]]]),
                                                F)


@pytest.mark.parametrize("name,mesh", list(_meshes()), ids=[n for n, _ in _meshes()])
def test_equals_the_all_pairs_maximum(name, mesh):
    m = mesh_from_arrays(*mesh, name=name)
    assert exact_diameter(m.edge_graph) == _all_pairs_max(m)


def test_largest_component_wins_and_small_ones_need_no_run():
    Va, Fa = human(4)
    Vb, Fb = grid(3, 3, 0.01, 0.01)
    parts = [(Va, Fa)] + [(Vb + 3 * k, Fb) for k in range(1, 30)]
    V = np.concatenate([p[0] for p in parts])
    offs = np.cumsum([0] + [len(p[0]) for p in parts[:-1]])
    F = np.concatenate([p[1] + o for p, o in zip(parts, offs)])
    m = mesh_from_arrays(V, F)
    d, sweeps = exact_diameter(m.edge_graph, return_sweeps=True)
    alone, sweeps_alone = exact_diameter(mesh_from_arrays(Va, Fa).edge_graph, return_sweeps=True)
    assert d == alone == _all_pairs_max(m)
    assert sweeps == sweeps_alone  # the 29 small grids are ruled out by their edge lengths


def test_a_round_sphere_needs_many_sweeps_and_is_still_exact():
    """Every vertex of a round sphere has nearly the same eccentricity, so no bound rules
    many out: the worst case, many runs, the same answer."""
    m = mesh_from_arrays(*icosphere(2))
    d, sweeps = exact_diameter(m.edge_graph, return_sweeps=True)
    assert d == _all_pairs_max(m)
    assert sweeps > 50
    assert exact_diameter(m.edge_graph, max_sweeps=20, return_sweeps=True) == (None, 20)
    assert exact_diameter(m.edge_graph, give_up=[(10, 0.25)], return_sweeps=True) == (None, 10)


def test_an_elongated_shape_needs_few_sweeps():
    V, F = grid(60, 6, 6.0, 0.5)
    m = mesh_from_arrays(V, F)
    d, sweeps = exact_diameter(m.edge_graph, return_sweeps=True)
    assert d == _all_pairs_max(m) and sweeps <= 12


def test_no_edge_is_an_error():
    import scipy.sparse as sp

    with pytest.raises(dep_core.ParameterError, match="diameter 0"):
        exact_diameter(sp.csr_matrix((4, 4)))


def test_cancel():
    m = mesh_from_arrays(*icosphere(2))
    with pytest.raises(dep_core.Cancelled):
        exact_diameter(m.edge_graph, cancel=lambda: True)

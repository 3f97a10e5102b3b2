"""Mesh geometry and diagnostics on generated meshes (no files)."""
from __future__ import annotations

import json

import igl
import numpy as np
import pytest
from meshgen import grid, icosphere, torus, two_components, two_tetrahedra

from dep_core.core.errors import MeshError
from dep_core.core.mesh import Mesh, diagnose, mesh_from_arrays


def signed_volume(V, F):
    return float(np.einsum("ij,ij->i", V[F[:, 0]], np.cross(V[F[:, 1]], V[F[:, 2]])).sum() / 6)


# ---- generators -----------------------------------------------------------------------------

@pytest.mark.parametrize("level", [0, 1, 2])
def test_icosphere_counts_and_closed(level):
    V, F = icosphere(level)
    m = mesh_from_arrays(V, F)
    assert m.n_vertices == 10 * 4 ** level + 2 and m.n_faces == 20 * 4 ** level
    assert m.boundary_edges.shape[0] == 0 and m.n_non_manifold_edges == 0
    assert np.allclose(np.linalg.norm(V, axis=1), 1.0)
    assert signed_volume(V, F) > 0  # outward orientation
    assert m.warnings == []
    # Euler characteristic of a sphere
    assert m.n_vertices - m.edges.shape[0] + m.n_faces == 2


def test_torus_genus_one():
    V, F = torus(10, 5)
    m = mesh_from_arrays(V, F)
    assert m.n_vertices - m.edges.shape[0] + m.n_faces == 0
    assert m.boundary_edges.shape[0] == 0 and m.n_components == 1
    assert signed_volume(V, F) > 0
    # area of a torus: 4 pi^2 R r, approached from below by the inscribed polyhedron
    assert 0.85 * 4 * np.pi ** 2 * 0.3 < m.total_area < 4 * np.pi ** 2 * 0.3


def test_grid_boundary_and_area():
    V, F = grid(4, 3, 2.0, 1.5)
    m = mesh_from_arrays(V, F)
    assert m.total_area == pytest.approx(3.0)
    assert m.boundary_edges.shape[0] == 2 * (4 + 3)
    assert m.n_boundary_loops == 1
    assert m.summary()["boundary_loops"] == 1
    assert any("14 boundary edges in 1 boundary loop" in w for w in m.warnings)


def test_two_tetrahedra_is_the_papers_toy():
    V, F = two_tetrahedra(1.0, 0.5)
    m = mesh_from_arrays(V, F)
    assert m.n_vertices == 5 and m.n_faces == 6 and m.warnings == []
    base = np.linalg.norm(V[[0, 1, 2]] - V[[1, 2, 0]], axis=1)
    assert np.allclose(base, 1.0)  # equilateral base
    assert signed_volume(V, F) > 0
    # the three base vertices are symmetric: equal areas
    assert np.allclose(m.areas[:3], m.areas[0])


def test_two_components():
    m = mesh_from_arrays(*two_components(1))
    assert m.n_components == 2
    assert np.bincount(m.component_labels).tolist() == [42, 42]
    assert any("2 connected components" in w for w in m.warnings)


# ---- areas and edges --------------------------------------------------------------------------

@pytest.mark.parametrize("maker", [lambda: icosphere(2), lambda: grid(5, 4), lambda: torus(9, 4),
                                   two_tetrahedra])
def test_areas_equal_libigl_barycentric_mass(maker):
    V, F = maker()
    V = V * [1.0, 2.0, 0.5]  # anisotropic so cells differ
    m = mesh_from_arrays(V, F)
    M = igl.massmatrix(V, F, igl.MASSMATRIX_TYPE_BARYCENTRIC)
    np.testing.assert_allclose(m.areas, M.diagonal(), rtol=1e-12, atol=1e-15)
    assert m.areas.sum() == pytest.approx(m.total_area)


def test_edges_match_libigl_and_face_counts():
    V, F = torus(7, 5)
    m = mesh_from_arrays(V, F)
    ref = np.unique(np.sort(igl.edges(F), axis=1), axis=0)
    np.testing.assert_array_equal(m.edges, ref)
    assert (m.edge_face_counts == 2).all()
    assert m.edge_graph.nnz == 2 * m.edges.shape[0]


# ---- diagnostics ------------------------------------------------------------------------------

def test_non_manifold_edge_detected():
    # three triangles on the edge (0, 1)
    V = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, -1, 0], [0, 0, 1.0]])
    F = np.array([[0, 1, 2], [1, 0, 3], [0, 1, 4]])
    m = mesh_from_arrays(V, F)
    assert m.n_non_manifold_edges == 1
    assert m.summary()["non_manifold_edges"] == 1
    assert any("1 non-manifold edges" in w for w in m.warnings)


def test_duplicate_unreferenced_zero_area():
    V, F = grid(2, 2)
    V = np.concatenate([V, V[:2], [[5.0, 5.0, 5.0]]])  # 2 duplicates + 1 isolated vertex
    F = np.concatenate([F, [[0, 1, 1]]])                # a degenerate (zero-area) face
    m = mesh_from_arrays(V, F)
    s = m.summary()
    assert s["duplicate_vertices"] == 2
    assert s["unreferenced_vertices"] == 3
    assert s["zero_area_faces"] == 1
    text = " | ".join(m.warnings)
    assert "2 duplicate vertices" in text and "3 unreferenced vertices" in text
    assert "1 zero-area faces" in text
    # the areas of unreferenced vertices are 0 and nothing is merged
    assert m.n_vertices == V.shape[0] and (m.areas[-3:] == 0).all()


def test_negative_zero_counts_as_duplicate():
    V = np.array([[0.0, 0, 0], [1, 0, 0], [0, 1, 0], [-0.0, 0, 0]])
    m = mesh_from_arrays(V, [[0, 1, 2]])
    assert m.n_duplicate_vertices == 1


def test_boundary_loops_count_holes():
    V, F = icosphere(2)
    m = mesh_from_arrays(V, F)
    # cut two far-apart holes: drop the faces around vertex 0 and around its antipode
    anti = int(np.argmin(V @ V[0]))
    keep = ~(np.isin(F, [0]).any(1) | np.isin(F, [anti]).any(1))
    m2 = mesh_from_arrays(V, F[keep])
    assert m2.n_boundary_loops == 2
    assert m2.boundary_edges.shape[0] == 10
    assert m.n_boundary_loops == 0


def test_summary_is_json_and_keeps_old_keys():
    m = mesh_from_arrays(*icosphere(1))
    s = m.summary()
    for key in ["name", "vertices", "faces", "edges", "components", "area",
                "bounding_box_diagonal", "warnings", "boundary_edges", "boundary_loops",
                "non_manifold_edges", "duplicate_vertices", "unreferenced_vertices",
                "zero_area_faces", "format", "polygons_triangulated"]:
        assert key in s
    json.dumps(s)
    assert s["format"] is None and s["polygons_triangulated"] == 0


def test_diagnose_does_not_change_the_mesh():
    V, F = grid(3, 3)
    m = Mesh(V.copy(), F.copy())
    diagnose(m)
    np.testing.assert_array_equal(m.vertices, V)
    np.testing.assert_array_equal(m.faces, F)


@pytest.mark.parametrize("V, F, words", [
    (np.zeros((0, 3)), [[0, 1, 2]], "no vertices"),
    (np.eye(3), np.zeros((0, 3), int), "no faces"),
    (np.eye(3), [[0, 1, 3]], "out of range"),
    (np.eye(3), [[0, 1, -1]], "out of range"),
    ([[0, 0, 0], [1, 0, np.nan], [0, 1, 0]], [[0, 1, 2]], "NaN"),
    ([[0, 0, 0], [1, 0, np.inf], [0, 1, 0]], [[0, 1, 2]], "infinite"),
    (np.eye(3), [[0, 1, 2, 0]], "triangles"),
    (np.eye(3)[:, :2], [[0, 1, 2]], "(N, 3)"),
])
def test_mesh_from_arrays_rejects(V, F, words):
    with pytest.raises(MeshError, match=None) as err:
        mesh_from_arrays(V, F, name="x")
    assert words in str(err.value) and str(err.value).startswith("x: ")


def test_huge_coordinates_rejected():
    with pytest.raises(MeshError, match="too large"):
        mesh_from_arrays([[0, 0, 0], [1e200, 0, 0], [0, 1, 0]], [[0, 1, 2]])

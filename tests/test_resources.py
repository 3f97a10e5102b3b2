"""The bundled demo pair: what make_demo.py generates, committed as is, and fit for a demo."""
from __future__ import annotations

import importlib.util
import sys
from pathlib import Path

import numpy as np
import pytest

RESOURCES = Path(__file__).resolve().parents[1] / "resources"


def _load_make_demo():
    spec = importlib.util.spec_from_file_location("make_demo", RESOURCES / "make_demo.py")
    module = importlib.util.module_from_spec(spec)
    sys.modules.setdefault("make_demo", module)
    spec.loader.exec_module(module)
    return module


make_demo = _load_make_demo()


@pytest.fixture(scope="module")
def generated():
    return make_demo.make_pair()


@pytest.fixture(scope="module")
def committed():
    a = make_demo.read_ply(RESOURCES / "demo_a.ply")
    b = make_demo.read_ply(RESOURCES / "demo_b.ply")
    return a, b


def test_committed_meshes_equal_the_generator(generated, committed):
    va, vb, faces = generated
    (ca, fa), (cb, fb) = committed
    np.testing.assert_array_equal(fa, faces)
    np.testing.assert_array_equal(fb, faces)
    # Same up to floating-point noise of another platform's libm (the files are rounded to 1e-12).
    np.testing.assert_allclose(ca, va, rtol=0, atol=1e-9)
    np.testing.assert_allclose(cb, vb, rtol=0, atol=1e-9)


def test_generator_is_deterministic(generated):
    again = make_demo.make_pair()
    for x, y in zip(generated, again):
        np.testing.assert_array_equal(x, y)


def test_size_is_a_few_thousand_vertices(committed):
    (va, fa), _ = committed
    assert 2000 <= len(va) <= 3000
    assert len(fa) == 2 * len(va) - 4  # Euler: a closed genus-0 triangle mesh


@pytest.mark.parametrize("which", [0, 1], ids=["demo_a", "demo_b"])
def test_closed_manifold_one_component(committed, which):
    v, f = committed[which]
    r = make_demo.mesh_report(v, f)
    assert r["boundary_edges"] == 0
    assert r["nonmanifold_edges"] == 0
    assert r["nonmanifold_vertices"] == 0
    assert r["consistently_oriented"]
    assert r["components"] == 1
    assert r["genus"] == 0
    assert r["signed_volume"] > 0  # outward normals
    bbox = np.ptp(v, axis=0).max()
    assert r["min_face_area"] > 1e-6 * bbox**2
    assert abs(np.ptp(v[:, 2]) - make_demo.HEIGHT) < 0.1 * make_demo.HEIGHT


def test_mesh_report_catches_defects():
    # a tetrahedron is closed; removing a face opens it, duplicating a vertex disconnects it
    v = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1.0]])
    f = np.array([[0, 2, 1], [0, 1, 3], [1, 2, 3], [0, 3, 2]])
    assert make_demo.mesh_report(v, f)["boundary_edges"] == 0
    assert make_demo.mesh_report(v, f[:3])["boundary_edges"] == 3
    two = make_demo.mesh_report(np.vstack([v, v + 5]), np.vstack([f, f + 4]))
    assert two["components"] == 2 and two["genus"] == 0
    # two tetrahedra sharing one vertex: closed, but that vertex is not manifold
    bow = make_demo.mesh_report(np.vstack([v, v[1:] - 2]),
                                np.vstack([f, np.where(f == 0, 0, f + 3)]))
    assert bow["nonmanifold_vertices"] == 1


def test_poses_are_different_but_near_isometric(committed):
    (va, f), (vb, _) = committed
    # clearly different poses: vertices move by a good fraction of the height
    moved = np.linalg.norm(va - vb, axis=1)
    assert np.percentile(moved, 90) > 0.1 * make_demo.HEIGHT
    # ... while edge lengths barely change (limbs move rigidly; only joints stretch)
    dist = make_demo.edge_distortion(va, vb, f)
    assert np.median(dist) < 0.03
    assert np.percentile(dist, 90) < 0.15


def test_geodesics_agree_between_poses(committed):
    """Identity ground truth: Dijkstra distances from sample vertices nearly equal in both poses."""
    sp = pytest.importorskip("scipy.sparse")
    from scipy.sparse.csgraph import dijkstra

    (va, f), (vb, _) = committed
    e = np.unique(np.sort(np.concatenate([f[:, [0, 1]], f[:, [1, 2]], f[:, [2, 0]]]), axis=1),
                  axis=0)

    def graph(v):
        w = np.linalg.norm(v[e[:, 0]] - v[e[:, 1]], axis=1)
        return sp.coo_matrix((w, (e[:, 0], e[:, 1])), shape=(len(v), len(v))).tocsr()

    src = np.arange(0, len(va), 97)
    da = dijkstra(graph(va), directed=False, indices=src)
    db = dijkstra(graph(vb), directed=False, indices=src)
    rel = np.abs(da - db) / da.max()
    assert rel.mean() < 0.04
    assert rel.max() < 0.15


def test_dep_core_reads_the_demo_files(committed):
    """The library's loader gives the file's vertices in file order (docs/SPEC.md §4)."""
    import dep_core

    mesh = dep_core.load_mesh(RESOURCES / "demo_a.ply")
    (va, fa), _ = committed
    np.testing.assert_allclose(mesh.vertices, va, rtol=0, atol=1e-12)
    np.testing.assert_array_equal(mesh.faces, fa)
    assert mesh.n_components == 1

"""Ground-truth readers (identity, .vts, .map) and the geodesic error of docs/SPEC.md §8."""
import numpy as np
import pytest
from meshgen import square_grid
from scipy.sparse.csgraph import dijkstra

from dep_core.core.errors import DepError, ParameterError
from dep_core.core.mesh import mesh_from_arrays
from dep_core.correspondence.ground_truth import (
    correspondence_lookup,
    geodesic_error,
    guess_kind,
    load_correspondence,
)


def grid_mesh(n=6, h=1.0):
    """An n x n planar grid of spacing h, two triangles per square."""
    return mesh_from_arrays(*square_grid(n, h))


def write(path, values):
    path.write_text("\n".join(str(v) for v in values) + "\n")
    return str(path)


def test_identity():
    s, t = load_correspondence(None, None, "identity", n_a=5, n_b=7)
    assert s.tolist() == t.tolist() == [0, 1, 2, 3, 4]
    with pytest.raises(ParameterError):
        load_correspondence(None, None, "identity")


def test_vts_is_one_based_and_line_matched(tmp_path):
    a = write(tmp_path / "a.vts", [1, 5, 3])
    b = write(tmp_path / "b.vts", [2, 2, 6])
    s, t = load_correspondence(a, b, n_a=5, n_b=6)  # kind guessed from the extension
    assert s.tolist() == [0, 4, 2]
    assert t.tolist() == [1, 1, 5]


def test_vts_errors_name_the_file(tmp_path):
    a = write(tmp_path / "a.vts", [1, 2, 3])
    short = write(tmp_path / "short.vts", [1, 2])
    zero = write(tmp_path / "zero.vts", [0, 1, 2])
    junk = tmp_path / "junk.vts"
    junk.write_text("1\nx\n3\n")
    with pytest.raises(DepError, match=r"short\.vts"):
        load_correspondence(a, short, "vts")
    with pytest.raises(DepError, match=r"zero\.vts.*below 1"):
        load_correspondence(a, zero, "vts")
    with pytest.raises(DepError, match=r"junk\.vts"):
        load_correspondence(a, str(junk), "vts")
    with pytest.raises(DepError, match="out of range"):
        load_correspondence(a, a, "vts", n_a=3, n_b=2)
    with pytest.raises(DepError, match="no such file"):
        load_correspondence(str(tmp_path / "missing.vts"), a, "vts")


def test_map_is_zero_based_and_skips_minus_one(tmp_path):
    m = write(tmp_path / "lion2cat", [3, -1, 0, 9])
    s, t = load_correspondence(m, None, "map", n_a=4, n_b=10)
    assert s.tolist() == [0, 2, 3]
    assert t.tolist() == [3, 0, 9]
    with pytest.raises(DepError, match="4 lines"):
        load_correspondence(m, None, "map", n_a=5)
    with pytest.raises(DepError, match="out of range"):
        load_correspondence(m, None, "map", n_b=9)


def test_guess_kind():
    assert guess_kind("x/tr_reg_000.vts", "y.vts") == "vts"
    assert guess_kind("cuts-cat1_cuts-cat.map") == "map"
    assert guess_kind(None, None) == "identity"


def test_lookup_first_wins():
    lut = correspondence_lookup(np.array([1, 1, 3]), np.array([4, 5, 6]), 4)
    assert lut.tolist() == [-1, 4, -1, 6]


def test_geodesic_error_matches_dijkstra_over_sqrt_area():
    mesh = grid_mesh(6, h=0.5)
    rng = np.random.default_rng(0)
    pred = rng.integers(0, mesh.n_vertices, 40)
    truth = rng.integers(0, mesh.n_vertices, 40)
    full = dijkstra(mesh.edge_graph, directed=False)
    expect = full[pred, truth] / np.sqrt(mesh.areas.sum())
    got = geodesic_error(mesh, pred, truth)
    np.testing.assert_allclose(got, expect, rtol=1e-12)
    # area of the grid is 2.5^2: the corner-to-neighbour error is 0.5 / 2.5
    assert geodesic_error(mesh, [0], [1])[0] == pytest.approx(0.2)
    assert geodesic_error(mesh, [7], [7])[0] == 0.0


def test_geodesic_error_symmetric_takes_the_smaller():
    mesh = grid_mesh(5)
    pred, truth, sym = [0, 0], [24, 1], [2, 24]
    err = geodesic_error(mesh, pred, truth, symmetric=sym)
    single = geodesic_error(mesh, pred, truth)
    assert err[0] < single[0]           # the symmetric point is closer
    assert err[1] == single[1]          # the true point is closer
    with pytest.raises(ParameterError):
        geodesic_error(mesh, [0], [99])


def test_geodesic_error_scale_invariant():
    a, b = grid_mesh(5, 1.0), grid_mesh(5, 3.0)
    np.testing.assert_allclose(geodesic_error(a, [0, 3], [12, 4]),
                               geodesic_error(b, [0, 3], [12, 4]), rtol=1e-12)

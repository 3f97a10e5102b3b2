"""Loading mesh files: formats, round trips, STL welding, the hostile corpus of issue 6, fuzzing.

Every file is written by the test into ``tmp_path``.
"""
from __future__ import annotations

import ctypes
import os
import struct
import time
import tracemalloc

import igl
import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from meshgen import (
    grid,
    icosphere,
    torus,
    two_tetrahedra,
    write_obj,
    write_off,
    write_ply,
    write_stl,
)

from dep_core.core.errors import MeshError
from dep_core.core.mesh import Mesh
from dep_core.io._parsing import quiet_native as _quiet_native
from dep_core.io.meshes import detect_format, load_mesh

TRI_OFF = "OFF\n4 2 0\n0 0 0\n1 0 0\n0 1 0\n1 1 0\n3 0 1 2\n3 1 3 2\n"


def bad(path, *words):
    """load_mesh(path) must raise MeshError naming the file and containing every word."""
    with pytest.raises(MeshError) as err:
        load_mesh(path)
    msg = str(err.value)
    assert msg.startswith(str(path) + ": "), msg
    for w in words:
        assert w.lower() in msg.lower(), msg
    return msg


def first_appearance(F):
    """Vertex ids in the order a triangle soup first mentions them."""
    flat = np.asarray(F).ravel()
    _, idx = np.unique(flat, return_index=True)
    return flat[np.sort(idx)]


def assert_valid(m: Mesh):
    assert isinstance(m, Mesh)
    assert m.vertices.dtype == np.float64 and m.vertices.ndim == 2 and m.vertices.shape[1] == 3
    assert m.faces.dtype == np.int64 and m.faces.ndim == 2 and m.faces.shape[1] == 3
    assert m.n_faces > 0 and np.isfinite(m.vertices).all()
    assert m.faces.min() >= 0 and m.faces.max() < m.n_vertices


# ---- round trips: every format returns the file's vertices in file order, exactly -----------

V_ANISO, F_ANISO = icosphere(1)
V_ANISO = V_ANISO * [1.0, 0.7, 1.3] + [0.1, -2.0, 3.0]


@pytest.mark.parametrize("kind", ["off", "obj", "obj-vn", "obj-vtvn", "ply-ascii", "ply-le",
                                  "ply-be", "ply-extra-ascii", "ply-extra-le"])
def test_round_trip_exact(tmp_path, kind):
    V, F = V_ANISO, F_ANISO
    p = tmp_path / ("m." + kind.split("-")[0])
    if kind == "off":
        write_off(p, V, F)
    elif kind.startswith("obj"):
        write_obj(p, V, F, {"obj": "plain", "obj-vn": "vn", "obj-vtvn": "vtvn"}[kind])
    else:
        extra = "extra" in kind
        write_ply(p, V, F, binary=not kind.endswith("ascii"), big_endian=kind.endswith("be"),
                  vertex_extra=("nx", "quality") if extra else (), face_extra=extra)
    m = load_mesh(p)
    np.testing.assert_array_equal(m.vertices, V)
    np.testing.assert_array_equal(m.faces, F)
    assert m.warnings == [] and m.name == str(p)
    assert m.source_info["format"] == kind.split("-")[0]


@pytest.mark.parametrize("ext", ["off", "obj", "ply"])
def test_agrees_with_libigl_on_clean_files(tmp_path, ext):
    V, F = torus(9, 5)
    p = tmp_path / f"t.{ext}"
    {"off": write_off, "obj": write_obj, "ply": write_ply}[ext](p, V, F)
    with _quiet_native():
        Vi, Fi = igl.read_triangle_mesh(str(p))
    m = load_mesh(p)
    np.testing.assert_array_equal(m.vertices, Vi)
    np.testing.assert_array_equal(m.faces, Fi)


def test_medit_through_libigl(tmp_path, capfd):
    p = tmp_path / "a.mesh"
    p.write_text("MeshVersionFormatted 1\nDimension 3\nVertices\n4\n0 0 0 0\n1 0 0 0\n"
                 "0 1 0 0\n0 0 1 0\nTriangles\n2\n1 2 3 0\n1 3 4 0\nEnd\n")
    m = load_mesh(p)
    assert m.faces.tolist() == [[0, 1, 2], [0, 2, 3]] and m.source_info["reader"] == "libigl"
    q = tmp_path / "bad.mesh"
    q.write_text("MeshVersionFormatted 1\nDimension 3\nVertices\n4\n0 0 0 0\n1 0 0 0\n")
    bad(q, "unparsable Medit")
    out, errtext = capfd.readouterr()
    assert out == "" and errtext == ""  # libigl's own printing never reaches the terminal


def test_medit_huge_count_rejected_before_libigl(tmp_path):
    p = tmp_path / "huge.mesh"
    p.write_text("MeshVersionFormatted 1\nDimension 3\nVertices\n10000000000\n0 0 0 0\nEnd\n")
    bad(p, "declares")


# ---- STL: soup, welded in first-appearance order --------------------------------------------

@pytest.mark.parametrize("binary", [True, False])
def test_stl_welds_coincident_corners(tmp_path, binary):
    V, F = grid(3, 2)
    p = write_stl(tmp_path / "g.stl", V, F, binary=binary)
    m = load_mesh(p)
    order = first_appearance(F)
    expected = V[order].astype(np.float32).astype(np.float64) if binary else V[order]
    np.testing.assert_array_equal(m.vertices, expected)
    rank = np.empty(V.shape[0], np.int64)
    rank[order] = np.arange(order.size)
    np.testing.assert_array_equal(m.faces, rank[F])
    assert m.source_info["stl_corners"] == 3 * F.shape[0]
    assert m.source_info["stl_format"] == ("binary" if binary else "ascii")
    assert m.n_components == 1  # welding reconnected the soup


def test_stl_weld_negative_zero_and_exactness(tmp_path):
    V = np.array([[0.0, 0, 0], [1, 0, 0], [0, 1, 0], [-0.0, 0, 0], [1, 0, 0],
                  [0, -1, 0], [1e-300, 0, 0]])
    F = np.array([[0, 1, 2], [3, 5, 4], [6, 1, 2]])
    m = load_mesh(write_stl(tmp_path / "z.stl", V, F, binary=False))
    # 0 and -0 weld; 1e-300 is a different point (exact welding only)
    assert m.n_vertices == 5
    assert m.faces[1, 0] == 0 and m.faces[2, 0] == 4


def test_binary_stl_whose_header_says_solid(tmp_path):
    V, F = two_tetrahedra()
    p = write_stl(tmp_path / "s.stl", V, F, binary=True, header=b"solid fooled you")
    m = load_mesh(p)
    assert m.source_info["stl_format"] == "binary" and m.n_vertices == 5 and m.n_faces == 6


def test_stl_nan_rejected(tmp_path):
    V, F = two_tetrahedra()
    V = V.copy()
    V[2, 1] = np.nan
    bad(write_stl(tmp_path / "n.stl", V, F), "NaN")
    bad(write_stl(tmp_path / "n2.stl", V, F, binary=False), "NaN")


# ---- tolerated, with a warning --------------------------------------------------------------

def test_duplicate_and_isolated_vertices_kept(tmp_path):
    V, F = grid(2, 2)
    V2 = np.concatenate([V, V[[4]], [[9.0, 9, 9]]])
    m = load_mesh(write_off(tmp_path / "d.off", V2, F))
    assert m.n_vertices == V2.shape[0]  # nothing merged, file order kept
    np.testing.assert_array_equal(m.vertices, V2)
    s = m.summary()
    assert s["duplicate_vertices"] == 1 and s["unreferenced_vertices"] == 2
    assert any("1 duplicate vertices" in w for w in m.warnings)
    assert any("2 unreferenced vertices" in w for w in m.warnings)


def test_zero_area_faces(tmp_path):
    V = np.array([[0.0, 0, 0], [1, 0, 0], [0, 1, 0], [2, 0, 0]])
    F = [[0, 1, 2], [0, 1, 3], [1, 1, 2]]  # collinear, and repeated vertex
    m = load_mesh(write_off(tmp_path / "z.off", V, F))
    assert m.summary()["zero_area_faces"] == 2
    assert any("2 zero-area faces" in w for w in m.warnings)


def test_many_components(tmp_path):
    V = np.concatenate([np.eye(3) + 3 * k for k in range(50)])
    F = np.arange(150).reshape(50, 3)
    m = load_mesh(write_obj(tmp_path / "c.obj", V, F))
    assert m.n_components == 50
    assert any("50 connected components" in w for w in m.warnings)


def test_non_manifold_edges(tmp_path):
    V = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, -1, 0], [0, 0, 1.0], [0, 0, -1.0]])
    F = [[0, 1, 2], [1, 0, 3], [0, 1, 4], [1, 0, 5]]  # edge (0, 1) in four faces
    m = load_mesh(write_ply(tmp_path / "nm.ply", V, F, binary=True))
    assert m.summary()["non_manifold_edges"] == 1
    assert any("non-manifold" in w for w in m.warnings)


def test_boundaries_reported(tmp_path):
    V, F = grid(3, 3)
    m = load_mesh(write_off(tmp_path / "open.off", V, F))
    s = m.summary()
    assert s["boundary_edges"] == 12 and s["boundary_loops"] == 1
    assert any("12 boundary edges in 1 boundary loop" in w for w in m.warnings)


QUADS_V, _ = grid(2, 1)  # 6 vertices, 2 unit cells


@pytest.mark.parametrize("kind", ["off", "obj", "ply-ascii", "ply-le"])
def test_quads_and_polygons_fan_triangulated(tmp_path, kind):
    V = np.concatenate([QUADS_V, [[1.0, 1.5, 0], [0.5, 2.0, 0]]])
    polys = [[0, 1, 4, 3], [1, 2, 5, 4], [3, 4, 6, 7], [4, 5, 6]]  # 3 quads... and a triangle
    polys[2] = [3, 4, 5, 6, 7]  # make one a pentagon: mixed sizes
    p = tmp_path / ("poly." + kind.split("-")[0])
    if kind == "off":
        write_off(p, V, polys)
    elif kind == "obj":
        write_obj(p, V, polys)
    else:
        write_ply(p, V, polys, binary=kind == "ply-le")
    m = load_mesh(p)
    assert m.faces.tolist() == [[0, 1, 4], [0, 4, 3], [1, 2, 5], [1, 5, 4],
                                [3, 4, 5], [3, 5, 6], [3, 6, 7], [4, 5, 6]]
    assert m.source_info["polygons_triangulated"] == 3
    assert any("3 polygons with more than 3 vertices triangulated (fan) into 7" in w
               for w in m.warnings)


def test_faces_with_fewer_than_three_vertices_dropped(tmp_path):
    p = tmp_path / "e.off"
    p.write_text("OFF\n3 2 0\n0 0 0\n1 0 0\n0 1 0\n2 0 1\n3 0 1 2\n")
    m = load_mesh(p)
    assert m.faces.tolist() == [[0, 1, 2]]
    assert any("fewer than 3" in w for w in m.warnings)


@pytest.mark.parametrize("content_kind, name", [
    ("off", "really_off.ply"), ("ply", "really_ply.off"), ("stl", "really_stl.obj"),
    ("obj", "really_obj.stl"), ("off", "noext"), ("ply", "weird.txt"),
])
def test_wrong_extension_reads_content(tmp_path, content_kind, name):
    V, F = two_tetrahedra()
    p = tmp_path / name
    {"off": write_off, "ply": lambda p, V, F: write_ply(p, V, F, binary=True),
     "stl": write_stl, "obj": write_obj}[content_kind](p, V, F)
    m = load_mesh(p)
    assert m.source_info["format"] == content_kind
    assert m.n_vertices == 5 and m.n_faces == 6
    assert "extension" in m.warnings[0] and content_kind.upper() in m.warnings[0]


# ---- text variants that must load ---------------------------------------------------------

@pytest.mark.parametrize("text", [
    "OFF 3 1 0\n0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n",                      # counts on the OFF line
    "# comment\nOFF\n# more\n3 1 0\n0 0 0 # x\n1 0 0\n\n0 1 0\n3 0 1 2\n",  # comments, blanks
    "OFF\r\n3 1 0\r\n0 0 0\r\n1 0 0\r\n0 1 0\r\n3 0 1 2\r\n",            # CRLF
    "\ufeffOFF\n3 1 0\n0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n",                   # UTF-8 BOM
    "COFF\n3 1 0\n0 0 0 255 0 0 255\n1 0 0 255 0 0 255\n0 1 0 255 0 0 255\n3 0 1 2\n",
    "NOFF\n3 1 0\n0 0 0 0 0 1\n1 0 0 0 0 1\n0 1 0 0 0 1\n3 0 1 2 200 10 10\n",  # face colour
    "OFF\n3 1\n0 0 0\n1 0 0 9\n0 1 0\n3 0 1 2\n",                        # no edge count, ragged
])
def test_off_variants(tmp_path, text):
    p = tmp_path / "v.off"
    p.write_bytes(text.encode("utf-8"))
    m = load_mesh(p)
    np.testing.assert_array_equal(m.vertices, [[0, 0, 0], [1, 0, 0], [0, 1, 0]])
    assert m.faces.tolist() == [[0, 1, 2]]


def test_obj_relative_indices_colours_and_extras(tmp_path):
    p = tmp_path / "r.obj"
    p.write_text("mtllib x.mtl\no thing\nv 0 0 0 1 0 0\nv 1 0 0 1 0 0\nv 0 1 0 1 0 0\n"
                 "usemtl m\ns off\nf -3 -2 -1\nv 1 1 0 1 0 0\nf 2/1 4/1 3/1\nl 1 2\n")
    m = load_mesh(p)
    assert m.faces.tolist() == [[0, 1, 2], [1, 3, 2]] and m.n_vertices == 4
    assert m.warnings[:1] == ["4 boundary edges in 1 boundary loop (an open or partial shape)"]


def test_ply_crlf_header_and_vertex_index_name(tmp_path):
    p = tmp_path / "c.ply"
    p.write_bytes(b"ply\r\nformat ascii 1.0\r\nelement vertex 3\r\nproperty float x\r\n"
                  b"property float y\r\nproperty float z\r\nelement face 1\r\n"
                  b"property list uchar uint vertex_index\r\nend_header\r\n"
                  b"0 0 0\r\n1 0 0\r\n0 1 0\r\n3 0 1 2\r\n")
    m = load_mesh(p)
    assert m.faces.tolist() == [[0, 1, 2]]


def test_ply_with_extra_elements_skipped(tmp_path):
    p = tmp_path / "x.ply"
    head = (b"ply\nformat binary_little_endian 1.0\nelement material 2\nproperty uchar r\n"
            b"property list uchar float w\nelement vertex 3\nproperty float x\nproperty float y\n"
            b"property float z\nelement face 1\nproperty list uchar int vertex_indices\n"
            b"element edge 1\nproperty int a\nproperty int b\nend_header\n")
    body = struct.pack("<BBf", 1, 1, 0.5) + struct.pack("<BBff", 2, 2, 0.5, 0.25)  # ragged
    body += struct.pack("<9f", 0, 0, 0, 1, 0, 0, 0, 1, 0) + struct.pack("<B3i", 3, 0, 1, 2)
    body += struct.pack("<2i", 0, 1)
    p.write_bytes(head + body)
    m = load_mesh(p)
    np.testing.assert_array_equal(m.vertices, [[0, 0, 0], [1, 0, 0], [0, 1, 0]])
    assert m.faces.tolist() == [[0, 1, 2]]


def test_detect_format_from_content():
    assert detect_format(TRI_OFF.encode()) == "off"
    assert detect_format(b"v 0 0 0\nf 1 2 3\n") == "obj"
    assert detect_format(b"ply\nformat ascii 1.0\n") == "ply"
    assert detect_format(b"solid x\nfacet normal 0 0 0\n") == "stl"
    assert detect_format(b"\x01" * 80 + struct.pack("<I", 1) + b"\0" * 50) == "stl"
    assert detect_format(b"1 2 3\n4 5 6\n") is None


# ---- rejected with MeshError (the hostile corpus) ------------------------------------------

def test_missing_file(tmp_path):
    bad(tmp_path / "nope.off", "no such file")


def test_directory(tmp_path):
    bad(tmp_path, "directory")


def test_permission_denied(tmp_path, monkeypatch):
    p = tmp_path / "locked.off"
    p.write_text(TRI_OFF)
    if os.geteuid() != 0:
        p.chmod(0)
        bad(p, "permission denied")
        p.chmod(0o644)
    import dep_core.io.meshes as mio

    def deny(*a, **k):
        raise PermissionError(13, "Permission denied")
    monkeypatch.setattr(mio, "open", deny, raising=False)  # also when running as root
    bad(p, "permission denied")


def test_fifo_does_not_hang(tmp_path):
    p = tmp_path / "pipe.off"
    os.mkfifo(p)
    t = time.perf_counter()
    bad(p, "not a regular file")
    assert time.perf_counter() - t < 1


@pytest.mark.parametrize("content", [b"", b"   \n\t\n"])
def test_empty_file(tmp_path, content):
    p = tmp_path / "e.off"
    p.write_bytes(content)
    bad(p, "empty")


@pytest.mark.parametrize("name", ["g.off", "g.ply", "g.stl", "g.obj", "g.bin"])
def test_binary_garbage(tmp_path, name):
    p = tmp_path / name
    p.write_bytes(np.random.default_rng(0).integers(0, 256, 3000, dtype=np.uint8).tobytes())
    msg = bad(p)
    assert "unparsable" in msg or "unknown format" in msg or "not a valid STL" in msg


@pytest.mark.parametrize("text, words", [
    ("hello world\nthis is not a mesh\n", ["unknown format"]),
    ("1 2 3\n4 5 6\n7 8 9\n", ["unknown format"]),
])
def test_unknown_format(tmp_path, text, words):
    p = tmp_path / "u.xyz"
    p.write_text(text)
    bad(p, *words)


def test_known_extension_unknown_content(tmp_path):
    p = tmp_path / "headerless.off"
    p.write_text("3 1 0\n0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n")
    bad(p, "extension says OFF")


@pytest.mark.parametrize("text, words", [
    ("OFF\n4 2 0\n0 0 0\n1 0 0\n0 1 0\n1 1 0\n3 0 1 2\n3 1 3", ["declares"]),  # libigl: silent
    ("OFF\n4 2 0\n0 0 0\n1 0 0\n0 1 0\n1 1 0\n3 0 1 2\n3 1 3 2 0 0 0 0 0 0 0 0\n"[:48],
     ["truncated"]),
    ("OFF\n4 2 0\n0 0 0\n1 0 0\n0 1 0\n1 1 0\n3 0 1 2\n4 1 3 2      \n", ["declares 4"]),
    ("OFF\n4 2 0\n0 0 0\n1 0 0\n0 1 0\n1 1\n3 0 1 2\n3 1 3 2\n", ["vertex 3"]),
    ("OFF\n", ["truncated"]),
    ("OFF\n3\n0 0 0\n", ["counts"]),
])
def test_truncated_off(tmp_path, text, words):
    p = tmp_path / "t.off"
    p.write_text(text)
    bad(p, *words)


def test_every_prefix_of_binary_files_is_rejected(tmp_path):
    V, F = two_tetrahedra()
    for kind in ["ply", "stl"]:
        full = tmp_path / f"full.{kind}"
        (write_ply(full, V, F, binary=True) if kind == "ply" else write_stl(full, V, F))
        data = full.read_bytes()
        cut = tmp_path / f"cut.{kind}"
        for n in range(1, len(data), 7):
            cut.write_bytes(data[:n])
            with pytest.raises(MeshError):
                load_mesh(cut)


def test_prefixes_of_text_files_never_escape(tmp_path):
    """Any prefix of a text file: a valid mesh or a MeshError, never another exception."""
    V, F = two_tetrahedra()
    for kind, writer in [("off", write_off), ("obj", write_obj),
                         ("ply", write_ply), ("stl", lambda p, V, F: write_stl(p, V, F, False))]:
        data = writer(tmp_path / f"full.{kind}", V, F).read_bytes()
        cut = tmp_path / f"cut.{kind}"
        for n in range(1, len(data), 3):
            cut.write_bytes(data[:n])
            try:
                assert_valid(load_mesh(cut))
            except MeshError:
                pass
    # the ascii STL without its 'endsolid' is refused
    cut = tmp_path / "cut.stl"
    cut.write_bytes((tmp_path / "full.stl").read_bytes()[:-20])
    bad(cut, "endsolid")


@pytest.mark.parametrize("name, text", [
    ("n.off", "OFF\n3 1 0\n0 0 0\nnan 0 0\n0 1 0\n3 0 1 2\n"),
    ("i.off", "OFF\n3 1 0\n0 0 0\n1 inf 0\n0 1 0\n3 0 1 2\n"),
    ("o.off", "OFF\n3 1 0\n0 0 0\n1 1e999 0\n0 1 0\n3 0 1 2\n"),
    ("n.obj", "v 0 0 0\nv NaN 0 0\nv 0 1 0\nf 1 2 3\n"),
    ("n.ply", ("ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\n"
              "property float z\nelement face 1\nproperty list uchar int vertex_indices\n"
              "end_header\n0 0 0\n1 0 -inf\n0 1 0\n3 0 1 2\n")),
])
def test_nan_inf_coordinates(tmp_path, name, text):
    p = tmp_path / name
    p.write_text(text)
    bad(p, "NaN or infinite")


@pytest.mark.parametrize("name, text, words", [
    ("a.off", "OFF\n3 1 0\n0 0 0\n1 0 0\n0 1 0\n3 0 1 3\n", ["out of range"]),
    ("b.off", "OFF\n3 1 0\n0 0 0\n1 0 0\n0 1 0\n3 0 -1 2\n", ["out of range"]),
    ("c.off", "OFF\n3 1 0\n0 0 0\n1 0 0\n0 1 0\n3 0 1 99999999999999999999999\n",
     ["out of range"]),
    ("d.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 4\n", ["out of range"]),
    ("e.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 0 1 2\n", ["index 0"]),
    ("f.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nf -4 -2 -1\n", ["out of range"]),
    ("g.ply", ("ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\n"
              "property float z\nelement face 1\nproperty list uchar int vertex_indices\n"
              "end_header\n0 0 0\n1 0 0\n0 1 0\n3 0 1 7\n"), ["out of range"]),
    ("h.off", "OFF\n3 1 0\n0 0 0\n1 0 0\n0 1 0\n3 0 1 2.5\n", ["not an integer"]),
    ("i.off", "OFF\n3 1 0\n0 0 0\n1 zero 0\n0 1 0\n3 0 1 2\n", ["not a number"]),
])
def test_bad_indices_and_numbers(tmp_path, name, text, words):
    p = tmp_path / name
    p.write_text(text)
    bad(p, *words)


@pytest.mark.parametrize("name, text", [
    ("pc.off", "OFF\n3 0 0\n0 0 0\n1 0 0\n0 1 0\n"),
    ("pc.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\n"),
    ("pc.ply", ("ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\n"
               "property float z\nend_header\n0 0 0\n1 0 0\n0 1 0\n")),
    ("pc.stl", "solid x\nendsolid x\n"),
])
def test_point_cloud_rejected(tmp_path, name, text):
    p = tmp_path / name
    p.write_text(text)
    bad(p, "no")  # "no faces" (or no vertices, for the empty STL)


def _ply_header(fmt, nv, nf):
    return (f"ply\nformat {fmt} 1.0\nelement vertex {nv}\nproperty float x\nproperty float y\n"
            f"property float z\nelement face {nf}\nproperty list uchar int vertex_indices\n"
            "end_header\n").encode()


@pytest.mark.parametrize("name, content", [
    ("huge.off", b"OFF\n10000000000 1 0\n0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n"),
    ("huge2.off", b"OFF\n3 4000000000 0\n0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n"),
    ("huge.ply", _ply_header("ascii", 10 ** 10, 1) + b"0 0 0\n3 0 0 0\n"),
    ("huge_le.ply", _ply_header("binary_little_endian", 10 ** 10, 10 ** 9) + b"\0" * 64),
    ("huge_be.ply", _ply_header("binary_big_endian", 3, 10 ** 12) + b"\0" * 64),
    ("huge.stl", b"\x07" * 80 + struct.pack("<I", 2 ** 32 - 1) + b"\0" * 100),
])
def test_billion_element_header_fails_fast_without_allocating(tmp_path, name, content):
    p = tmp_path / name
    p.write_bytes(content)
    tracemalloc.start()
    t = time.perf_counter()
    try:
        bad(p)
    finally:
        _, peak = tracemalloc.get_traced_memory()
        tracemalloc.stop()
    assert time.perf_counter() - t < 0.5
    assert peak < 2 ** 20, peak  # < 1 MiB: nothing of the declared size was allocated


def test_ply_header_problems(tmp_path):
    p = tmp_path / "h.ply"
    p.write_bytes(b"ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\n")
    bad(p, "end_header")
    p.write_bytes(b"ply\nformat ebcdic 1.0\nend_header\n")
    bad(p, "format")
    p.write_bytes(b"ply\nformat ascii 1.0\nelement vertex 1\nproperty blob x\nend_header\n0\n")
    bad(p, "property")
    p.write_bytes(_ply_header("binary_little_endian", 3, 1) + struct.pack("<9f", *range(9))
                  + struct.pack("<b3i", -3, 0, 1, 2))
    bad(p)


def test_ascii_stl_facet_structure(tmp_path):
    p = tmp_path / "s.stl"
    p.write_text("solid x\nfacet normal 0 0 1\nouter loop\nvertex 0 0 0\nvertex 1 0 0\n"
                 "endloop\nendfacet\nendsolid x\n")
    bad(p, "each facet needs exactly 3")


def test_truncated_binary_stl_message(tmp_path):
    V, F = two_tetrahedra()
    data = write_stl(tmp_path / "a.stl", V, F, header=b"\x01" * 80).read_bytes()
    (tmp_path / "cut.stl").write_bytes(data[:-10])
    bad(tmp_path / "cut.stl", "declares 6 triangles", "truncated")


# ---- native printing stays off the terminal ------------------------------------------------

def test_quiet_native_captures_c_level_output(capfd):
    libc = ctypes.CDLL(None)
    with _quiet_native() as log:
        os.write(1, b"raw fd1\n")
        os.write(2, b"raw fd2\n")
        libc.printf(b"buffered printf\n")
    out, err = capfd.readouterr()
    assert out == "" and err == ""
    assert "raw fd1" in log[0] and "raw fd2" in log[0] and "buffered printf" in log[0]
    os.write(1, b"after\n")  # file descriptors restored
    assert capfd.readouterr().out == "after\n"


def test_loading_prints_nothing(tmp_path, capfd):
    for text in ["OFF\ngarbage\n", "OFF\n4 2 0\n0 0 0\n1 0 0\n0 1 0\n1 1 0\n3 0 1 2\n3 1 3",
                 TRI_OFF]:
        p = tmp_path / "q.off"
        p.write_text(text)
        try:
            load_mesh(p)
        except MeshError:
            pass
    assert capfd.readouterr() == ("", "")


# ---- fuzzing: a Mesh or a MeshError, quickly, nothing else ---------------------------------

def _valid_files() -> dict[str, bytes]:
    import tempfile
    from pathlib import Path

    V, F = two_tetrahedra()
    quads = [[0, 1, 3], [1, 2, 3, 4], [2, 0, 4]]
    out = {}
    with tempfile.TemporaryDirectory() as d:
        d = Path(d)
        makers = {
            "a.off": lambda p: write_off(p, V, F), "q.off": lambda p: write_off(p, V, quads),
            "a.obj": lambda p: write_obj(p, V, F, "vtvn"),
            "a.ply": lambda p: write_ply(p, V, F),
            "b.ply": lambda p: write_ply(p, V, quads, binary=True, face_extra=True),
            "c.ply": lambda p: write_ply(p, V, F, binary=True, big_endian=True),
            "a.stl": lambda p: write_stl(p, V, F), "b.stl": lambda p: write_stl(p, V, F, False),
        }
        for name, make in makers.items():
            out[name] = make(d / name).read_bytes()
    return out


VALID = _valid_files()


def _check_one(tmp_path, name: str, data: bytes) -> None:
    p = tmp_path / name
    p.write_bytes(data)
    t = time.perf_counter()
    try:
        assert_valid(load_mesh(p))
    except MeshError as err:
        assert str(err).startswith(str(p) + ": ")
    assert time.perf_counter() - t < 2.0


@settings(max_examples=150, deadline=2000,
          suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(data=st.binary(max_size=600),
       name=st.sampled_from(["f.off", "f.obj", "f.ply", "f.stl", "f"]),
       prefix=st.sampled_from([b"", b"OFF\n", b"ply\nformat ascii 1.0\n",
                               b"ply\nformat binary_little_endian 1.0\n", b"solid ", b"v "]))
def test_fuzz_random_bytes(tmp_path, data, name, prefix):
    _check_one(tmp_path, name, prefix + data)


@settings(max_examples=200, deadline=2000,
          suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(name=st.sampled_from(sorted(VALID)),
       edits=st.lists(st.tuples(st.sampled_from(["flip", "insert", "delete", "cut"]),
                                st.floats(0, 1), st.binary(min_size=1, max_size=8)),
                      min_size=1, max_size=4))
def test_fuzz_mutated_valid_files(tmp_path, name, edits):
    data = bytearray(VALID[name])
    for op, where, payload in edits:
        i = int(where * (len(data) - 1)) if data else 0
        if op == "flip" and data:
            data[i] ^= payload[0] or 1
        elif op == "insert":
            data[i:i] = payload
        elif op == "delete":
            del data[i:i + len(payload)]
        else:
            del data[i:]
    _check_one(tmp_path, name, bytes(data))

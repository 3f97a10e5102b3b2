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


def test_medit_read_by_our_reader(tmp_path, capfd):
    p = tmp_path / "a.mesh"
    p.write_text("MeshVersionFormatted 1\nDimension 3\nVertices\n4\n0 0 0 0\n1 0 0 0\n"
                 "0 1 0 0\n0 0 1 0\nTriangles\n2\n1 2 3 0\n1 3 4 0\nEnd\n")
    m = load_mesh(p)
    assert m.faces.tolist() == [[0, 1, 2], [0, 2, 3]] and m.source_info["reader"] == "own"
    q = tmp_path / "bad.mesh"
    q.write_text("MeshVersionFormatted 1\nDimension 3\nVertices\n4\n0 0 0 0\n1 0 0 0\n")
    bad(q, "the header declares 4 vertices (Medit section on line 3)", "truncated")
    q.write_text("MeshVersionFormatted 1\nDimension 3\nVertices\n2\n0 0 0 0\n1 0 0\n")
    bad(q, "truncated Medit file: section 'vertices' on line 3 declares 2 records of 4 numbers "
        "but holds 7 numbers")
    assert capfd.readouterr() == ("", "")


def test_medit_huge_count_rejected_before_reading(tmp_path):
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
    assert m.warnings[:2] == ["1 cell that is not a surface cell ignored (1 line)",
                              "4 boundary edges in 1 boundary loop (an open or partial shape)"]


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


# ---- real-world quirks (issue 13) -----------------------------------------------------------

SQ_V = "0 0 0\n1 0 0\n1 1 0\n0 1 0\n2 0 0\n2 1 0\n"  # two unit squares side by side


def _ascii_ply(elements: str, body: str, extra_header: str = "") -> bytes:
    return (f"ply\nformat ascii 1.0\n{extra_header}element vertex 6\nproperty float x\n"
            f"property float y\nproperty float z\n{elements}end_header\n{SQ_V}{body}").encode()


FACE = "element face {n}\nproperty list uchar int vertex_indices\n"


@pytest.mark.parametrize("body, faces", [
    ("4 0 1 2 3\n3 1 4 5\n3 1 5 2\n", [[0, 1, 2], [0, 2, 3], [1, 4, 5], [1, 5, 2]]),  # Blender
    ("3 1 4 5\n3 1 5 2\n4 0 1 2 3\n", [[1, 4, 5], [1, 5, 2], [0, 1, 2], [0, 2, 3]]),
    ("4 0 1 2 3 4 1 4 5 2\n", [[0, 1, 2], [0, 2, 3], [1, 4, 5], [1, 5, 2]]),  # one line
])
def test_ply_ascii_mixed_polygon_sizes(tmp_path, body, faces):
    n = 2 if body.count("\n") == 1 else body.count("\n")
    p = tmp_path / "mixed.ply"
    p.write_bytes(_ascii_ply(FACE.format(n=n), body))
    m = load_mesh(p)
    assert m.faces.tolist() == faces


def test_ply_ascii_mixed_sizes_truncated_names_the_record(tmp_path):
    p = tmp_path / "cut.ply"
    p.write_bytes(_ascii_ply(FACE.format(n=3), "4 0 1 2 3\n3 1 4 5\n3 1 5"))
    bad(p, "truncated PLY", "face", "record 2 of 3")


def test_ply_values_the_header_does_not_declare_read_by_line(tmp_path):
    p = tmp_path / "vcg.ply"
    p.write_bytes(_ascii_ply(FACE.format(n=2), "4 0 1 2 3 9 1 1 1\n4 1 4 5 2 9 1 1 1\n"))
    m = load_mesh(p)
    assert m.faces.tolist() == [[0, 1, 2], [0, 2, 3], [1, 4, 5], [1, 5, 2]]
    assert any("more values on their line than the header declares" in w for w in m.warnings)
    # a record legitimately spread over two lines is still read as the token stream
    p.write_bytes(_ascii_ply(FACE.format(n=2), "4 0 1\n2 3\n4 1 4 5 2\n"))
    assert load_mesh(p).faces.tolist() == [[0, 1, 2], [0, 2, 3], [1, 4, 5], [1, 5, 2]]


STRIPS = "element tristrips 1\nproperty list int int vertex_indices\n"


@pytest.mark.parametrize("binary", [False, True])
def test_ply_tristrips(tmp_path, binary):
    strip = [3, 0, 4, 1, 5, 2, -1, 0, 3, 1]  # (3 0 4) (4 0 1) (4 1 5) (5 1 2), restart, (0 3 1)
    p = tmp_path / "s.ply"
    if binary:
        head = _ascii_ply(STRIPS, "").replace(b"ascii", b"binary_little_endian").split(
            b"end_header\n")[0] + b"end_header\n"
        xyz = np.array([[float(t) for t in ln.split()] for ln in SQ_V.splitlines()], "<f4")
        p.write_bytes(head + xyz.tobytes() + struct.pack("<i", len(strip))
                      + np.array(strip, "<i4").tobytes())
    else:
        p.write_bytes(_ascii_ply(STRIPS, f"{len(strip)} " + " ".join(map(str, strip)) + "\n"))
    m = load_mesh(p)
    assert m.faces.tolist() == [[3, 0, 4], [4, 0, 1], [4, 1, 5], [5, 1, 2], [0, 3, 1]]
    assert m.source_info["ply_strip_triangles"] == 5


def test_ply_faces_and_strips_in_element_order(tmp_path):
    p = tmp_path / "fs.ply"
    p.write_bytes(_ascii_ply(STRIPS + FACE.format(n=1), "4 1 4 2 5\n3 0 1 3\n"))
    assert load_mesh(p).faces.tolist() == [[1, 4, 2], [2, 4, 5], [0, 1, 3]]
    p.write_bytes(_ascii_ply(STRIPS, "4 1 4 -2 5\n"))
    bad(p, "strip index -2")


def test_ply_free_text_header_line_tolerated_with_a_warning(tmp_path):
    p = tmp_path / "t.ply"
    p.write_bytes(_ascii_ply(FACE.format(n=1), "4 0 1 2 3\n", "Created by an old exporter\n"))
    m = load_mesh(p)
    assert m.n_faces == 2
    assert any("header line 3" in w and "Created by an old exporter" in w for w in m.warnings)
    # malformed PLY keyword lines are still refused, with their header line
    p.write_bytes(b"ply\nformat ascii 1.0\nelement vertex\nend_header\n")
    bad(p, "header line 3")
    p.write_bytes(b"ply\nformat ascii 1.0\nelement vertex 1\nproperty blob x\nend_header\n0\n")
    bad(p, "header line 4", "property")


@pytest.mark.parametrize("faces", [
    "4 0 1\n2 3\n",                 # a quad over two lines
    "4 0\n1\n2\n3\n",               # one index a line (libigl's tutorial data)
    "4 0 \n1 \n\n2 \n3 \n\n",       # with blank lines between
    "4\n0 1 2 3\n",
])
def test_off_face_records_wrapped_over_lines(tmp_path, faces):
    p = tmp_path / "w.off"
    p.write_text("OFF\n4 1 0\n0 0 0\n1 0 0\n1 1 0\n0 1 0\n" + faces)
    assert load_mesh(p).faces.tolist() == [[0, 1, 2], [0, 2, 3]]


def test_off_vertex_wrapped_and_records_that_do_not_end_with_their_line(tmp_path):
    p = tmp_path / "v.off"
    p.write_text("OFF\n3 1 0\n0 0\n0\n1\n0 0\n0 1 0\n3 0 1 2\n")
    assert load_mesh(p).vertices.tolist() == [[0, 0, 0], [1, 0, 0], [0, 1, 0]]
    # a short face followed by the next record is an error (not a wrapped record)
    p.write_text("OFF\n3 2 0\n0 0 0\n1 0 0\n0 1 0\n3 0 1\n3 0 1 2\n")
    bad(p, "face 0 on line 6 declares 3 vertices but lists 2")


@pytest.mark.parametrize("head", [
    "OFF3 1 0\n", "COFF3 1 0\n", "OFF3 1\n", "   OFF\n  3 1 0\n", "\t\n \nOFF\n\t3 1 0\n",
    "\ufeff  OFF 3 1 0\n", "# c\n  OFF3 1 0 # glued\n",
])
def test_off_glued_and_indented_headers(tmp_path, head):
    p = tmp_path / "h.off"
    colour = " 255 0 0 255" if head.lstrip("\ufeff \t\n").startswith("C") else ""
    p.write_bytes((head + "".join(f"{v}{colour}\n" for v in ("0 0 0", "1 0 0", "0 1 0"))
                   + "3 0 1 2\n").encode("utf-8"))
    m = load_mesh(p)
    assert m.faces.tolist() == [[0, 1, 2]] and m.n_vertices == 3


def test_obj_line_continuation(tmp_path):
    p = tmp_path / "c.obj"
    p.write_text("# a comment ending in a backslash \\\nv 0 0 0\nv 1 \\\n 0 0\nv 0 1 0\n"
                 "v 1 1 0\nf 1 2 \\\n3\nf 2 4 3\n")
    m = load_mesh(p)
    assert m.n_vertices == 4 and m.faces.tolist() == [[0, 1, 2], [1, 3, 2]]
    assert m.source_info["obj_continued_lines"] == 2
    # line numbers stay the file's after a continuation
    p.write_text("v 0 0 0\nv 1 \\\n 0 0\nv 0 1 0\nf 1 2 x\n")
    bad(p, "on line 5", "b'x' is not an integer")
    p.write_text("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3 \\")  # nothing to continue with
    bad(p, "on line 4")


def test_obj_planar_vertices_and_stray_text(tmp_path):
    p = tmp_path / "p.obj"
    p.write_text("v 0 0\nv 1 0\nv 0 1\nf 1 2 3\n")
    m = load_mesh(p)
    assert m.vertices.tolist() == [[0, 0, 0], [1, 0, 0], [0, 1, 0]]
    assert any("planar" in w for w in m.warnings)
    p.write_text("v 0 0 0\nv 1 0\nv 0 1 0\nf 1 2 3\n")  # mixed: an error, with its line
    bad(p, "vertex 2 on line 2 has 2 coordinates")
    p.write_text("# credits\n Contributed by someone\n\nv 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n")
    m = load_mesh(p)
    assert m.n_faces == 1 and any("1 unrecognised OBJ lines" in w for w in m.warnings)


def _text_files():
    V, F = two_tetrahedra()
    import tempfile
    from pathlib import Path

    out = {}
    with tempfile.TemporaryDirectory() as d:
        for kind, writer in [("off", write_off), ("obj", write_obj), ("ply", write_ply),
                             ("stl", lambda p, V, F: write_stl(p, V, F, False))]:
            out[kind] = writer(Path(d) / f"t.{kind}", V, F).read_bytes().decode("ascii")
    return out


TEXT_FILES = _text_files()


@pytest.mark.parametrize("encoding", ["utf-8-sig", "utf-16-le", "utf-16-be", "utf-32-le",
                                      "utf-32-be"])
@pytest.mark.parametrize("kind", sorted(TEXT_FILES))
def test_text_with_a_byte_order_mark(tmp_path, kind, encoding):
    text = TEXT_FILES[kind].replace("\n", "\r\n") if encoding.startswith("utf-16") else \
        TEXT_FILES[kind]
    bom = {"utf-8-sig": b"", "utf-16-le": b"\xff\xfe", "utf-16-be": b"\xfe\xff",
           "utf-32-le": b"\xff\xfe\x00\x00", "utf-32-be": b"\x00\x00\xfe\xff"}[encoding]
    p = tmp_path / f"e.{kind}"
    p.write_bytes(bom + text.encode(encoding))
    plain = tmp_path / f"plain.{kind}"
    plain.write_text(TEXT_FILES[kind])
    m, ref = load_mesh(p), load_mesh(plain)
    np.testing.assert_array_equal(m.vertices, ref.vertices)
    np.testing.assert_array_equal(m.faces, ref.faces)
    assert m.source_info.get("encoding") == (None if encoding == "utf-8-sig" else encoding)


def test_broken_utf16_refused(tmp_path):
    p = tmp_path / "b.off"
    p.write_bytes(b"\xff\xfe" + "OFF\n".encode("utf-16-le") + b"\x00\xd8\x41")  # lone surrogate
    bad(p, "UTF-16-LE byte-order mark", "not valid")


@pytest.mark.parametrize("name, text, words", [
    ("a.off", "OFF\n3 1 0\n0 0 0\n1 q 0\n0 1 0\n3 0 1 2\n", ["vertex on line 4", "b'q'"]),
    ("b.off", "OFF\n# c\n3 1 0\n0 0 0\n1 0 0\n\n0 1 0\n3 0 1 z\n", ["face on line 8"]),
    ("c.off", "OFF\n3 1 0\n0 0 0\n1 0\n0 1 0\n3 0 1 2\n", ["vertex 1 on line 4"]),
    ("d.obj", "v 0 0 0\n# c\nv 1 0 q\nv 0 1 0\nf 1 2 3\n", ["vertex on line 3"]),
    ("e.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\n\nf 1 2 3\nf 1 0 3\n", ["index 0 on line 6"]),
    ("f.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nf -1 -2 -3\nf 1 2 w\n", ["face on line 5"]),
    ("g.ply", _ascii_ply(FACE.format(n=1), "4 0 1 2 x\n").decode(), ["on line 16"]),
    ("h.ply", _ascii_ply(FACE.format(n=2), "3 0 1 2\nfour 0 1 2\n").decode(),
     ["on line 17", "b'four'"]),
    ("i.stl", ("solid x\nfacet normal 0 0 1\nouter loop\nvertex 0 0 0\nvertex 1 0 0\n"
              "vertex 0 q 0\nendloop\nendfacet\nendsolid x\n"), ["STL vertex on line 6"]),
])
def test_error_messages_name_the_line(tmp_path, name, text, words):
    p = tmp_path / name
    p.write_text(text)
    bad(p, *words)


# ---- formats read through other libraries: glTF (trimesh), VTK (meshio, VTK), Gmsh (meshio) --

def _gltf_json(tmp_path, primitives, extra=None, name="m.gltf"):
    """A glTF whose buffer is a data: URI: positions of a unit square, two triangles."""
    import base64
    import json

    pos = np.array([[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0]], "<f4")
    idx = np.array([0, 1, 2, 0, 2, 3], "<u2")
    blob = pos.tobytes() + idx.tobytes()
    tree = {
        "asset": {"version": "2.0"}, "scene": 0, "scenes": [{"nodes": [0]}],
        "nodes": [{"mesh": 0, "name": "n"}], "meshes": [{"primitives": primitives}],
        "buffers": [{"byteLength": len(blob), "uri": "data:application/octet-stream;base64,"
                     + base64.b64encode(blob).decode()}],
        "bufferViews": [{"buffer": 0, "byteOffset": 0, "byteLength": 48},
                        {"buffer": 0, "byteOffset": 48, "byteLength": 12}],
        "accessors": [{"bufferView": 0, "componentType": 5126, "count": 4, "type": "VEC3",
                       "min": [0, 0, 0], "max": [1, 1, 0]},
                      {"bufferView": 1, "componentType": 5123, "count": 6, "type": "SCALAR"}],
        **(extra or {}),
    }
    p = tmp_path / name
    p.write_text(json.dumps(tree))
    return p


TRI = {"attributes": {"POSITION": 0}, "indices": 1}


def test_gltf_and_glb_through_trimesh(tmp_path):
    import trimesh

    V, F = V_ANISO, F_ANISO
    mesh = trimesh.Trimesh(V, F, process=False)
    for name in ("m.glb", "m.gltf"):
        data = mesh.export(file_type=name.split(".")[1])
        if isinstance(data, dict):  # .gltf: the JSON and its .bin files
            for k, v in data.items():
                (tmp_path / (name if k.endswith(".gltf") else k)).write_bytes(v)
        else:
            (tmp_path / name).write_bytes(data)
        m = load_mesh(tmp_path / name)
        np.testing.assert_array_equal(m.vertices, V.astype(np.float32))  # glTF stores float32
        np.testing.assert_array_equal(m.faces, F)
        assert m.source_info["format"] == "gltf" and m.source_info["reader"] == "trimesh"


def test_gltf_primitives_that_are_not_triangles_ignored_with_a_warning(tmp_path):
    p = _gltf_json(tmp_path, [TRI, {"attributes": {"POSITION": 0}, "mode": 0},
                              {"attributes": {"POSITION": 0}, "mode": 1}])
    m = load_mesh(p)
    assert m.n_faces == 2
    assert "2 cells that are not surface cells ignored (1 POINTS primitive, 1 LINES primitive)" \
        in m.warnings
    p = _gltf_json(tmp_path, [{"attributes": {"POSITION": 0}, "mode": 0}])
    bad(p, "no")


def test_gltf_compressed_or_incomplete_refused_by_name(tmp_path, capfd):
    draco = {"extensions": {"KHR_draco_mesh_compression": {"bufferView": 0,
                                                           "attributes": {"POSITION": 0}}}}
    p = _gltf_json(tmp_path, [{**TRI, **draco}],
                   {"extensionsUsed": ["KHR_draco_mesh_compression"],
                    "extensionsRequired": ["KHR_draco_mesh_compression"]})
    bad(p, "KHR_draco_mesh_compression", "not supported")
    # only "used": the uncompressed data is there and read
    p = _gltf_json(tmp_path, [{**TRI, **draco}], {"extensionsUsed": ["KHR_draco_mesh_compression"]})
    assert load_mesh(p).n_faces == 2
    import json

    tree = json.loads(p.read_text())
    tree["buffers"][0]["uri"] = "missing.bin"
    p.write_text(json.dumps(tree))
    bad(p, "missing.bin", "not beside it")
    q = tmp_path / "v1.gltf"
    q.write_text('{"asset": {"version": "1.0"}}')
    bad(q, "glTF version '1.0'")
    assert capfd.readouterr() == ("", "")  # trimesh's logging stayed off the terminal


def test_glb_container_checks(tmp_path):
    p = tmp_path / "t.glb"
    p.write_bytes(b"glTF" + struct.pack("<II", 2, 10 ** 9) + b"\0" * 20)
    bad(p, "truncated GLB")
    p.write_bytes(b"glTF" + struct.pack("<II", 1, 32) + b"\0" * 20)
    bad(p, "GLB container version 1")


def _meshio_write(path, cells, points=None, **kw):
    import meshio

    pts = V_ANISO if points is None else points
    meshio.write(str(path), meshio.Mesh(pts, cells), **kw)
    return path


@pytest.mark.parametrize("name, kw", [
    ("a.vtk", {"binary": False}), ("b.vtk", {"binary": True}),
    ("c.vtk", {"binary": False, "file_format": "vtk42"}),
    ("d.vtu", {"binary": False}), ("e.vtu", {"binary": True, "compression": None}),
    ("f.vtu", {"binary": True, "compression": "lzma"}),
    ("g.msh", {"file_format": "gmsh22", "binary": False}),
    ("h.msh", {"file_format": "gmsh22", "binary": True}),
    ("i.msh", {"file_format": "gmsh", "binary": False}),
    ("j.msh", {"file_format": "gmsh", "binary": True}),
])
def test_vtk_and_gmsh_through_meshio(tmp_path, name, kw):
    import warnings

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        p = _meshio_write(tmp_path / name, [("triangle", F_ANISO)], **kw)
    m = load_mesh(p)
    if name == "d.vtu":  # meshio writes ASCII VTU with 11 decimals
        np.testing.assert_allclose(m.vertices, V_ANISO, rtol=1e-10)
    else:
        np.testing.assert_array_equal(m.vertices, V_ANISO)
    np.testing.assert_array_equal(m.faces, F_ANISO)
    assert m.source_info["reader"] == "meshio"
    assert m.source_info["format"] == {"vtk": "vtk", "vtu": "vtu", "msh": "gmsh"}[name[-3:]]


def test_vtk_polydata_and_vtp_through_vtk(tmp_path):
    from vtkmodules.util.numpy_support import numpy_to_vtk, numpy_to_vtkIdTypeArray
    from vtkmodules.vtkCommonCore import vtkPoints
    from vtkmodules.vtkCommonDataModel import vtkCellArray, vtkPolyData
    from vtkmodules.vtkIOLegacy import vtkPolyDataWriter
    from vtkmodules.vtkIOXML import vtkXMLPolyDataWriter

    poly = vtkPolyData()
    pts = vtkPoints()
    pts.SetData(numpy_to_vtk(V_ANISO, deep=True))
    poly.SetPoints(pts)
    cells = vtkCellArray()
    cells.SetData(numpy_to_vtkIdTypeArray(np.arange(0, 3 * len(F_ANISO) + 1, 3), deep=True),
                  numpy_to_vtkIdTypeArray(F_ANISO.ravel().astype(np.int64), deep=True))
    poly.SetPolys(cells)
    for name, writer in (("p.vtk", vtkPolyDataWriter()), ("p.vtp", vtkXMLPolyDataWriter())):
        writer.SetFileName(str(tmp_path / name))
        writer.SetInputData(poly)
        if name.endswith(".vtk"):
            writer.SetFileTypeToBinary()
        writer.Write()
        m = load_mesh(tmp_path / name)
        np.testing.assert_array_equal(m.vertices, V_ANISO)
        np.testing.assert_array_equal(m.faces, F_ANISO)
        assert m.source_info["reader"] == "vtk"


def test_vtk_without_the_vtk_package_says_what_to_install(tmp_path, monkeypatch):
    import dep_core.io.vtk as vtkio

    monkeypatch.setattr(vtkio, "_vtk_available", lambda: False)
    p = tmp_path / "p.vtk"
    p.write_text("# vtk DataFile Version 3.0\nx\nASCII\nDATASET POLYDATA\nPOINTS 3 float\n"
                 "0 0 0 1 0 0 0 1 0\nPOLYGONS 1 4\n3 0 1 2\n")
    bad(p, "VTK PolyData", 'pip install "dep-viewer[vtk]"')


def test_volume_cells_ignored_beside_a_surface_and_volume_meshes_refused(tmp_path):
    tet = np.array([[0, 1, 2, 3]])
    p = _meshio_write(tmp_path / "s.vtu", [("triangle", F_ANISO), ("tetra", tet),
                                           ("line", np.array([[0, 1]]))])
    m = load_mesh(p)
    assert m.n_faces == len(F_ANISO)
    assert any("2 cells that are not surface cells ignored (1 tetra, 1 line)" in w
               for w in m.warnings)
    bad(_meshio_write(tmp_path / "v.msh", [("tetra", tet)], file_format="gmsh22"),
        "a volume mesh (1 tetra cells)", "extract its boundary")
    bad(_meshio_write(tmp_path / "l.vtk", [("line", np.array([[0, 1], [1, 2]]))]),
        "only 2 line cells")


def test_second_order_cells_read_by_their_corners(tmp_path):
    pts = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [.5, 0, 0], [.5, .5, 0], [0, .5, 0.]])
    p = _meshio_write(tmp_path / "q.vtu", [("triangle6", np.array([[0, 1, 2, 3, 4, 5]]))],
                      points=pts)
    m = load_mesh(p)
    assert m.faces.tolist() == [[0, 1, 2]]
    assert any("second-order" in w for w in m.warnings)


def test_triangle_strips_meshio_cannot_read_go_to_vtk(tmp_path, capfd):
    p = tmp_path / "strip.vtk"
    p.write_text("# vtk DataFile Version 4.2\nx\nASCII\nDATASET UNSTRUCTURED_GRID\n"
                 "POINTS 4 float\n0 0 0 0 1 0 1 0 0 1 1 0\nCELLS 1 5\n4 0 1 2 3\nCELL_TYPES 1\n6\n")
    m = load_mesh(p)  # meshio calls sys.exit on this one: neither an exit nor a print escapes
    assert m.faces.tolist() == [[0, 1, 2], [2, 1, 3]] and m.source_info["reader"] == "vtk"
    assert capfd.readouterr() == ("", "")


def test_gmsh_post_processing_sections_skipped(tmp_path):
    p = _meshio_write(tmp_path / "d.msh", [("triangle", F_ANISO)], file_format="gmsh22",
                      binary=False)
    text = p.read_text()
    # a field whose size meshio would refuse: it is not needed for the mesh
    p.write_text(text + '$ElementData\n1\n"E"\n1\n0.0\n3\n0\n1\n2\n1 0.5\n2 0.5\n$EndElementData\n')
    m = load_mesh(p)
    assert m.n_faces == len(F_ANISO) and m.source_info["gmsh_data_sections_skipped"]


@pytest.mark.parametrize("name, content", [
    ("huge.vtk", b"# vtk DataFile Version 3.0\nx\nBINARY\nDATASET POLYDATA\n"
                 b"POINTS 10000000000 float\n" + b"\0" * 64),
    ("huge2.vtk", (b"# vtk DataFile Version 3.0\nx\nASCII\nDATASET UNSTRUCTURED_GRID\n"
                  b"POINTS 3 float\n0 0 0 1 0 0 0 1 0\nCELLS 1 4000000000\n3 0 1 2\n")),
    ("huge3.vtk", b"# vtk DataFile Version 3.0\nx\nBINARY\nDATASET POLYDATA\nPOINTS 3 float\n"
                  + b"\0" * 36 + b"\nPOINT_DATA 3\nNORMALS n float\n" + b"\0" * 36
                  + b"\nPOINT_DATA 900000000\nSCALARS s float 4\nLOOKUP_TABLE default\n"),
    ("grid.vtk", (b"# vtk DataFile Version 3.0\nx\nASCII\nDATASET STRUCTURED_POINTS\n"
                 b"DIMENSIONS 100000 100000 1\nORIGIN 0 0 0\nSPACING 1 1 1\n")),
    ("huge.msh", b"$MeshFormat\n2.2 0 8\n$EndMeshFormat\n$Nodes\n10000000000\n1 0 0 0\n"),
    ("huge4.msh", b"$MeshFormat\n4.1 0 8\n$EndMeshFormat\n$Nodes\n1 9000000000 1 9000000000\n"),
])
def test_library_formats_check_declared_sizes_first(tmp_path, name, content):
    p = tmp_path / name
    p.write_bytes(content)
    t = time.perf_counter()
    msg = bad(p)
    assert time.perf_counter() - t < 1.0, msg
    assert "declares" in msg or "needs at least" in msg, msg


def test_3d_structured_grids_refused_as_volumes(tmp_path):
    p = tmp_path / "g.vtk"
    p.write_text("# vtk DataFile Version 3.0\nx\nASCII\nDATASET STRUCTURED_POINTS\n"
                 "DIMENSIONS 3 3 3\nORIGIN 0 0 0\nSPACING 1 1 1\n")
    bad(p, "a 3D VTK STRUCTURED_POINTS grid (3 x 3 x 3 points): a volume")
    p.write_text("# vtk DataFile Version 3.0\nx\nASCII\nDATASET STRUCTURED_POINTS\n"
                 "DIMENSIONS 3 2 1\nORIGIN 0 0 0\nSPACING 1 1 1\n")
    m = load_mesh(p)  # a 2D grid is a planar surface of quads
    assert m.n_vertices == 6 and m.n_faces == 4


@pytest.mark.parametrize("name, content, words", [
    ("x.vti", b'<?xml version="1.0"?>\n<VTKFile type="ImageData" version="1.0">\n</VTKFile>\n',
     ["VTK XML ImageData files are not read here"]),
    ("x.vtu", b'<?xml version="1.0"?>\n<VTKFile type="UnstructuredGrid" version="1.0">\n<Un',
     ["unparsable"]),
    ("x.vtp", b'<?xml version="1.0"?>\n<VTKFile type="PolyData" version="1.0">\n<Poly',
     ["unparsable"]),
    ("x.msh", b"$MeshFormat\n1.0 0 8\n$EndMeshFormat\n", ["version"]),
    ("y.msh", b"$MeshFormat\n2.2 0 8\n$EndMeshFormat\n$Nodes\n0\n$EndNodes\n", ["no vertices"]),
    ("x.vtk", b"# vtk DataFile Version 3.0\nx\nEBCDIC\nDATASET POLYDATA\n", ["ASCII or BINARY"]),
    ("x.glb", b"glTF" + struct.pack("<II", 2, 36) + struct.pack("<I4s", 8, b"JSON") + b"{oops}  "
     + b"\0" * 8, ["glTF JSON"]),
])
def test_library_formats_garbage_is_one_line_and_quiet(tmp_path, capfd, name, content, words):
    p = tmp_path / name
    p.write_bytes(content)
    bad(p, *words)
    assert capfd.readouterr() == ("", "")


def test_library_formats_with_the_wrong_extension_read_as_content(tmp_path):
    import trimesh

    data = trimesh.Trimesh(V_ANISO, F_ANISO, process=False).export(file_type="glb")
    p = tmp_path / "really_glb.ply"
    p.write_bytes(data)
    m = load_mesh(p)
    assert m.source_info["format"] == "gltf" and "which is glTF" in m.warnings[0]
    q = _meshio_write(tmp_path / "really_msh.vtk", [("triangle", F_ANISO)], file_format="gmsh22")
    assert load_mesh(q).source_info["format"] == "gmsh"


def test_library_formats_from_bytes_without_a_file(tmp_path):
    """parse_mesh (a dep batch worker has the bytes, not the file) reads every format as
    load_mesh does, through a temporary copy for the readers that want a file name."""
    from dep_core.io.meshes import parse_mesh

    files = {"m.vtu": _meshio_write(tmp_path / "m.vtu", [("triangle", F_ANISO)]),
             "m.msh": _meshio_write(tmp_path / "m.msh", [("triangle", F_ANISO)],
                                    file_format="gmsh22"),
             "m.vtk": _meshio_write(tmp_path / "m.vtk", [("triangle", F_ANISO)])}
    p = tmp_path / "p.vtk"
    p.write_text("# vtk DataFile Version 3.0\nx\nASCII\nDATASET POLYDATA\nPOINTS 3 float\n"
                 "0 0 0 1 0 0 0 1 0\nPOLYGONS 1 4\n3 0 1 2\n")
    files["p.vtk"] = p
    q = tmp_path / "m.mesh"
    q.write_text("MeshVersionFormatted 1\nDimension 3\nVertices\n3\n0 0 0 0\n1 0 0 0\n"
                 "0 1 0 0\nTriangles\n1\n1 2 3 0\nEnd\n")
    files["m.mesh"] = q
    for name, path in files.items():
        ref = load_mesh(path)
        m = parse_mesh(path.read_bytes(), f"/nowhere/{name}")
        assert m.name == f"/nowhere/{name}"
        np.testing.assert_array_equal(m.vertices, ref.vertices)
        np.testing.assert_array_equal(m.faces, ref.faces)
    with pytest.raises(MeshError) as err:
        parse_mesh(b"# vtk DataFile Version 3.0\nx\nASCII\nDATASET POLYDATA\nPOINTS 3 float\n"
                   b"0 0 0 1 0 0\n", "/nowhere/bad.vtk")
    assert str(err.value).startswith("/nowhere/bad.vtk: ") and "/tmp" not in str(err.value)


def test_detect_format_of_the_new_formats():
    assert detect_format(b"glTF\x02\x00\x00\x00") == "gltf"
    assert detect_format(b'{"asset": {"version": "2.0"}}') == "gltf"
    assert detect_format(b"# vtk DataFile Version 3.0\nx\nBINARY\n\x00\x01\x02") == "vtk"
    assert detect_format(b'<?xml version="1.0"?>\n<VTKFile type="PolyData">') == "vtp"
    assert detect_format(b'<VTKFile type="UnstructuredGrid" version="1.0">') == "vtu"
    assert detect_format(b"$MeshFormat\n4.1 0 8\n") == "gmsh"
    assert detect_format(b"\xff\xfe" + "OFF\n3 1 0\n".encode("utf-16-le")) == "off"
    assert detect_format(b"OFF8 6 12\n") == "off"
    assert detect_format(b'<?xml version="1.0"?>\n<VTKFile type="ImageData">') is None


# ---- fuzzing: a Mesh or a MeshError, quickly, nothing else ---------------------------------
#
# Budget per run (examples): random bytes 200, mutated valid files of the own parsers and the
# glTF/meshio paths 400, mutated files VTK reads (a child process each) 30, and 100 for each
# property that a rewriting of a valid file keeps the mesh (wrapped OFF records, OBJ
# continuations, encodings, PLY records spread over lines, strips against a plain decoder).

def _valid_files() -> dict[str, bytes]:
    import tempfile
    import warnings
    from pathlib import Path

    import meshio
    import trimesh

    V, F = two_tetrahedra()
    quads = [[0, 1, 3], [1, 2, 3, 4], [2, 0, 4]]
    out = {}
    with tempfile.TemporaryDirectory() as d:
        d = Path(d)

        def mio(p, **kw):
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                meshio.write(str(p), meshio.Mesh(V, [("triangle", F), ("tetra", [[0, 1, 2, 3]])]),
                             **kw)
            return p

        makers = {
            "a.off": lambda p: write_off(p, V, F), "q.off": lambda p: write_off(p, V, quads),
            "a.obj": lambda p: write_obj(p, V, F, "vtvn"),
            "a.ply": lambda p: write_ply(p, V, F),
            "b.ply": lambda p: write_ply(p, V, quads, binary=True, face_extra=True),
            "c.ply": lambda p: write_ply(p, V, F, binary=True, big_endian=True),
            "m.ply": lambda p: write_ply(p, V, quads),  # ASCII, mixed polygon sizes
            "a.stl": lambda p: write_stl(p, V, F), "b.stl": lambda p: write_stl(p, V, F, False),
            "a.glb": lambda p: p.write_bytes(trimesh.Trimesh(V, F, process=False).export(
                file_type="glb")) and p,
            "a.vtk": lambda p: mio(p, binary=False), "b.vtk": lambda p: mio(p, binary=True),
            "a.vtu": lambda p: mio(p, binary=True, compression="zlib"),
            "a.msh": lambda p: mio(p, file_format="gmsh22", binary=False),
            "b.msh": lambda p: mio(p, file_format="gmsh22", binary=True),
        }
        for name, make in makers.items():
            make(d / name)
            out[name] = (d / name).read_bytes()
    tri = "".join(f"{x!r} {y!r} {z!r}\n" for x, y, z in V.tolist())
    out["s.ply"] = (f"ply\nformat ascii 1.0\nelement vertex {len(V)}\nproperty float x\n"
                    "property float y\nproperty float z\nelement tristrips 1\n"
                    "property list int int vertex_indices\nend_header\n" + tri
                    + "7 0 1 3 2 -1 4 2\n").encode()
    out["w.off"] = (f"OFF\n{len(V)} {len(F)} 0\n{tri}" + "".join(
        f"3 {a}\n{b} {c}\n" for a, b, c in F.tolist())).encode()
    out["c.obj"] = ("".join(f"v {x!r} \\\n{y!r} {z!r}\n" for x, y, z in V.tolist()) + "".join(
        f"f {a + 1} {b + 1} \\\n {c + 1}\n" for a, b, c in F.tolist())).encode()
    out["u.off"] = b"\xff\xfe" + out["a.off"].decode().replace("\n", "\r\n").encode("utf-16-le")
    # VTK reads these (in a child process: slower, fuzzed with a smaller budget)
    out["p.vtk"] = ("# vtk DataFile Version 3.0\nx\nASCII\nDATASET POLYDATA\nPOINTS 5 double\n"
                    + tri + f"POLYGONS {len(F)} {4 * len(F)}\n"
                    + "".join(f"3 {a} {b} {c}\n" for a, b, c in F.tolist())
                    + "TRIANGLE_STRIPS 1 5\n4 0 1 3 2\n").encode()
    return out


VALID = _valid_files()
VTK_READ = {"p.vtk"}  # read by VTK in a child process


def _check_one(tmp_path, name: str, data: bytes, limit: float = 2.0) -> None:
    p = tmp_path / name
    p.write_bytes(data)
    t = time.perf_counter()
    try:
        assert_valid(load_mesh(p))
    except MeshError as err:
        assert str(err).startswith(str(p) + ": ") and "\n" not in str(err)
    assert time.perf_counter() - t < limit


def _mutate(data: bytes, edits) -> bytes:
    data = bytearray(data)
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
    return bytes(data)


EDITS = st.lists(st.tuples(st.sampled_from(["flip", "insert", "delete", "cut"]), st.floats(0, 1),
                           st.binary(min_size=1, max_size=8)), min_size=1, max_size=4)


@settings(max_examples=200, deadline=2000,
          suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(data=st.binary(max_size=600),
       name=st.sampled_from(["f.off", "f.obj", "f.ply", "f.stl", "f", "f.glb", "f.gltf",
                             "f.vtu", "f.msh"]),
       prefix=st.sampled_from([
           b"", b"OFF\n", b"OFF3 1 0\n", b"ply\nformat ascii 1.0\n",
           b"ply\nformat binary_little_endian 1.0\n", b"solid ", b"v ", b"\xff\xfe",
           b"\xfe\xff\x00O\x00F\x00F\x00\n", b"glTF\x02\x00\x00\x00",
           b'{"asset": {"version": "2.0"}, "meshes": ',
           b'<?xml version="1.0"?>\n<VTKFile type="UnstructuredGrid" version="1.0">',
           b"$MeshFormat\n2.2 0 8\n$EndMeshFormat\n", b"$MeshFormat\n4.1 1 8\n",
           b"# vtk DataFile Version 3.0\nx\nASCII\nDATASET UNSTRUCTURED_GRID\n",
           (b"ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\n"
           b"property float z\nelement tristrips 1\nproperty list int int vertex_indices\n"
           b"end_header\n0 0 0\n1 0 0\n0 1 0\n")]))
def test_fuzz_random_bytes(tmp_path, data, name, prefix):
    _check_one(tmp_path, name, prefix + data)


@settings(max_examples=400, deadline=2000,
          suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(name=st.sampled_from(sorted(set(VALID) - VTK_READ)), edits=EDITS)
def test_fuzz_mutated_valid_files(tmp_path, name, edits):
    _check_one(tmp_path, name, _mutate(VALID[name], edits))


@settings(max_examples=30, deadline=None,
          suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(name=st.sampled_from(sorted(VTK_READ)), edits=EDITS)
def test_fuzz_mutated_files_vtk_reads(tmp_path, name, edits):
    _check_one(tmp_path, name, _mutate(VALID[name], edits), limit=30.0)


def test_fuzzed_loading_prints_nothing(tmp_path, capfd):
    """The library-backed readers' chatter (meshio's rich warnings and sys.exit, trimesh's
    logging, VTK's error output) never reaches the terminal, on valid or broken files."""
    for name, data in VALID.items():
        for variant in (data, data[: len(data) // 2], data[:-7] + b"\x00garbage"):
            p = tmp_path / name
            p.write_bytes(variant)
            try:
                load_mesh(p)
            except MeshError:
                pass
    assert capfd.readouterr() == ("", "")


# ---- properties: rewriting a valid file the ways real files differ keeps the mesh -----------

MESH_V, MESH_F = icosphere(1)
MESH_POLY = [list(f) for f in MESH_F[:6]] + [[0, 1, 2, 3][:3]] + [list(f) for f in MESH_F[6:]]


def _same(path, ref):
    m = load_mesh(path)
    np.testing.assert_array_equal(m.vertices, ref.vertices)
    np.testing.assert_array_equal(m.faces, ref.faces)


@pytest.fixture(scope="module")
def reference_files(tmp_path_factory):
    d = tmp_path_factory.mktemp("ref")
    files = {"off": write_off(d / "r.off", MESH_V, MESH_F), "obj": write_obj(d / "r.obj",
                                                                              MESH_V, MESH_F),
             "ply": write_ply(d / "r.ply", MESH_V, MESH_F),
             "stl": write_stl(d / "r.stl", MESH_V, MESH_F, binary=False)}
    return {k: (p.read_text(), load_mesh(p)) for k, p in files.items()}


def _split_tokens(line: str, cuts: list[float], sep: str) -> str:
    """``line`` with ``sep`` inserted before some of its tokens (chosen by ``cuts``)."""
    tokens = line.split()
    if len(tokens) < 2:
        return line
    at = {1 + int(c * (len(tokens) - 1)) for c in cuts}
    return "".join((sep if i in at else " " if i else "") + t for i, t in enumerate(tokens))


@settings(max_examples=100, deadline=2000,
          suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(cuts=st.lists(st.lists(st.floats(0, 0.999), max_size=3), min_size=1, max_size=40),
       blank=st.booleans())
def test_property_off_records_wrapped_anywhere(tmp_path, reference_files, cuts, blank):
    text, ref = reference_files["off"]
    lines = text.split("\n")
    head, body = lines[:2], lines[2:]
    out = []
    for i, ln in enumerate(body):
        c = cuts[i % len(cuts)]
        out.append(_split_tokens(ln, c, "\n") if ln.strip() else ln)
        if blank and i % 7 == 3:
            out.append("")
    p = tmp_path / "w.off"
    p.write_text("\n".join(head + out))
    _same(p, ref)


@settings(max_examples=100, deadline=2000,
          suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(cuts=st.lists(st.lists(st.floats(0, 0.999), max_size=3), min_size=1, max_size=40),
       crlf=st.booleans())
def test_property_obj_lines_continued_anywhere(tmp_path, reference_files, cuts, crlf):
    text, ref = reference_files["obj"]
    out = [(_split_tokens(ln, cuts[i % len(cuts)], " \\\n  ") if ln[:2] in ("v ", "f ") else ln)
           for i, ln in enumerate(text.split("\n"))]
    p = tmp_path / "c.obj"
    p.write_bytes("\n".join(out).replace("\n", "\r\n" if crlf else "\n").encode())
    _same(p, ref)


@settings(max_examples=100, deadline=2000,
          suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(kind=st.sampled_from(["off", "obj", "ply", "stl"]),
       encoding=st.sampled_from(["utf-8", "utf-8-sig", "utf-16-le", "utf-16-be", "utf-32-le",
                                 "utf-32-be"]),
       crlf=st.booleans(), indent=st.sampled_from(["", " ", "\t", "  \t"]))
def test_property_encodings_and_whitespace(tmp_path, reference_files, kind, encoding, crlf,
                                           indent):
    text, ref = reference_files[kind]
    if kind != "ply":  # PLY's header keywords must start their lines
        text = "\n".join(indent + ln for ln in text.split("\n"))
    text = text.replace("\n", "\r\n") if crlf else text
    bom = {"utf-16-le": b"\xff\xfe", "utf-16-be": b"\xfe\xff", "utf-32-le": b"\xff\xfe\x00\x00",
           "utf-32-be": b"\x00\x00\xfe\xff"}.get(encoding, b"")
    p = tmp_path / f"e.{kind}"
    p.write_bytes(bom + text.encode(encoding))
    _same(p, ref)


@settings(max_examples=100, deadline=2000,
          suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(sizes=st.lists(st.integers(3, 7), min_size=1, max_size=30), regroup=st.integers(1, 9),
       binary=st.booleans())
def test_property_ply_polygons_of_any_sizes_and_line_breaks(tmp_path, sizes, regroup, binary):
    """Polygons of random sizes, written ASCII with their tokens regrouped over lines (or
    binary): the faces are the fans of those polygons, as in any order of sizes."""
    n = 12
    rng = np.random.default_rng(len(sizes) * 31 + regroup)
    V = rng.normal(size=(n, 3))
    polys = [list(rng.choice(n, size=k, replace=False)) for k in sizes]
    p = tmp_path / "p.ply"
    if binary:
        write_ply(p, V, polys, binary=True)
    else:
        head = (f"ply\nformat ascii 1.0\nelement vertex {n}\nproperty double x\n"
                "property double y\nproperty double z\nelement face "
                f"{len(polys)}\nproperty list uchar int vertex_indices\nend_header\n")
        rows = "".join(f"{x!r} {y!r} {z!r}\n" for x, y, z in V.tolist())
        tokens = [str(t) for q in polys for t in [len(q), *q]]
        body = "\n".join(" ".join(tokens[i:i + regroup]) for i in range(0, len(tokens), regroup))
        p.write_text(head + rows + body + "\n")
    m = load_mesh(p)
    expected = [[q[0], q[j], q[j + 1]] for q in polys for j in range(1, len(q) - 1)]
    assert m.faces.tolist() == expected


def _strips_by_hand(strips):
    out = []
    for s in strips:
        runs, run = [], []
        for i in s + [-1]:
            if i < 0:
                runs.append(run)
                run = []
            else:
                run.append(i)
        for r in runs:
            for j in range(len(r) - 2):
                a, b, c = r[j], r[j + 1], r[j + 2]
                out.append([b, a, c] if j % 2 else [a, b, c])
    return out


@settings(max_examples=100, deadline=2000,
          suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(strips=st.lists(st.lists(st.integers(-1, 9), max_size=14), min_size=1, max_size=6),
       binary=st.booleans())
def test_property_tristrips_decode_as_the_plain_loop(tmp_path, strips, binary):
    V = np.random.default_rng(7).normal(size=(10, 3))
    expected = _strips_by_hand(strips)
    head = (f"ply\nformat {'binary_little_endian' if binary else 'ascii'} 1.0\n"
            "element vertex 10\nproperty double x\nproperty double y\nproperty double z\n"
            f"element tristrips {len(strips)}\nproperty list int int vertex_indices\n"
            "end_header\n").encode()
    if binary:
        body = V.astype("<f8").tobytes() + b"".join(
            struct.pack("<i", len(s)) + np.array(s, "<i4").tobytes() for s in strips)
    else:
        body = ("".join(f"{x!r} {y!r} {z!r}\n" for x, y, z in V.tolist()) + "".join(
            f"{len(s)} " + " ".join(map(str, s)) + "\n" for s in strips)).encode()
    p = tmp_path / "s.ply"
    p.write_bytes(head + body)
    if not expected:
        bad(p, "no faces")
        return
    assert load_mesh(p).faces.tolist() == expected

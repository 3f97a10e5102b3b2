"""Readers of formats beyond the common four: Medit beyond triangles and tetrahedra, Gmsh 1.0 and
4.1, line ends (LF, CRLF, CR alone) in every text format, the byte sizes of binary legacy VTK
data, the one warning for cells that are not surface cells, and coordinates at float32's limits.

Every file is written by the test into ``tmp_path``.
"""
from __future__ import annotations

import struct

import numpy as np
import pytest
from meshgen import grid, icosphere, write_obj, write_off, write_ply, write_stl

from dep_core.core.errors import MeshError
from dep_core.io.meshes import load_mesh

V4 = "0 0 0 1\n1 0 0 1\n0 1 0 1\n0 0 1 1\n"  # a tetrahedron's corners, reference 1
CUBE = [(x, y, z) for z in (0, 1) for y in (0, 1) for x in (0, 1)]
CUBE_QUADS = [[1, 3, 4, 2], [5, 6, 8, 7], [1, 2, 6, 5], [3, 7, 8, 4], [1, 5, 7, 3], [2, 4, 8, 6]]


def bad(path, *words):
    with pytest.raises(MeshError) as err:
        load_mesh(path)
    msg = str(err.value)
    assert msg.startswith(f"{path}: ") and "\n" not in msg, msg
    for w in words:
        assert w in msg, msg
    return msg


def medit(tmp_path, body: str, dim: int = 3, name: str = "m.mesh"):
    p = tmp_path / name
    p.write_text(f"MeshVersionFormatted 2\nDimension {dim}\n{body}End\n")
    return p


def cube_vertices() -> str:
    return "Vertices\n8\n" + "".join(f"{x} {y} {z} 0\n" for x, y, z in CUBE)


# ---- Medit ------------------------------------------------------------------------------------

def test_medit_quadrilaterals_and_triangles_beside_other_sections(tmp_path):
    p = medit(tmp_path, "# a comment\n" + cube_vertices() + "Corners\n2\n1 8\nRidges\n1\n1\n"
              "RequiredVertices\n1\n1\nNormals\n1\n0 0 1\nNormalAtVertices\n1\n1 1\n"
              "Edges\n2\n1 2 0\n2 4 0\nQuadrilaterals\n5\n" + "".join(
                  " ".join(map(str, q)) + " 0\n" for q in CUBE_QUADS[:5])
              + "Triangles\n2\n2 4 8 0\n2 8 6 0\n")
    m = load_mesh(p)
    assert m.n_vertices == 8 and m.n_faces == 12 and m.summary()["boundary_edges"] == 0
    assert m.faces[:2].tolist() == [[0, 2, 3], [0, 3, 1]]  # the first quad, fanned
    assert m.faces[-2:].tolist() == [[1, 3, 7], [1, 7, 5]]
    assert "2 cells that are not surface cells ignored (2 line)" in m.warnings
    assert m.source_info["medit_sections_skipped"] == ["Corners", "NormalAtVertices", "Normals",
                                                        "RequiredVertices", "Ridges"]


def test_medit_planar_mesh_lies_at_z0(tmp_path):
    p = medit(tmp_path, "Vertices\n4\n0 0 1\n2 0 1\n2 1 1\n0 1 1\nTriangles\n2\n1 2 3 0\n"
              "1 3 4 0\n", dim=2)
    m = load_mesh(p)
    np.testing.assert_array_equal(m.vertices, [[0, 0, 0], [2, 0, 0], [2, 1, 0], [0, 1, 0]])
    assert m.faces.tolist() == [[0, 1, 2], [0, 2, 3]] and m.source_info["medit_dimension"] == 2


@pytest.mark.parametrize("section, words", [
    ("Hexahedra\n1\n1 2 4 3 5 6 8 7 0\n", "a volume mesh (1 hexahedron cells)"),
    ("Tetrahedra\n2\n1 2 3 5 0\n2 4 3 8 0\n", "a volume mesh (2 tetra cells)"),
    ("Prisms\n1\n1 2 3 5 6 7 0\n", "a volume mesh (1 wedge cells)"),
])
def test_medit_volume_only_refused_as_a_volume_mesh(tmp_path, section, words):
    bad(medit(tmp_path, cube_vertices() + section), words, "extract its boundary first")


def test_medit_dropped_volume_cells_are_said(tmp_path):
    p = medit(tmp_path, cube_vertices() + "Tetrahedra\n2\n1 2 4 8 1\n1 4 3 8 1\n"
              "Hexahedra\n1\n1 2 4 3 5 6 8 7 0\nQuadrilaterals\n6\n" + "".join(
                  " ".join(map(str, q)) + " 0\n" for q in CUBE_QUADS))
    m = load_mesh(p)
    assert m.n_faces == 12
    assert "3 cells that are not surface cells ignored (2 tetra, 1 hexahedron)" in m.warnings


def test_medit_second_order_triangles_read_by_their_corners(tmp_path):
    p = medit(tmp_path, "Vertices\n6\n0 0 0 0\n1 0 0 0\n0 1 0 0\n0.5 0 0 0\n0.5 0.5 0 0\n"
              "0 0.5 0 0\nTrianglesP2\n1\n1 2 3 4 5 6 0\n")
    m = load_mesh(p)
    assert m.faces.tolist() == [[0, 1, 2]]
    assert any("second-order" in w for w in m.warnings)


@pytest.mark.parametrize("body, words", [
    ("Vertices\n4\n" + V4 + "Triangles\n1\n0 2 3 0\n",
     ("Medit Triangles record 1 (section on line 9) uses vertex 0, but vertices are numbered 1 "
      "to 4")),
    ("Vertices\n4\n" + V4 + "Triangles\n1\n1 2 9 0\n", "uses vertex 9"),
    ("Vertices\n4\n0 0 0 1\n1 0 x 1\n0 1 0 1\n0 0 1 1\nTriangles\n1\n1 2 3 0\n",
     "unparsable Medit vertices on line 6: b'x' is not a number"),
    ("Vertices\n4\n" + V4 + "Triangles\n1\n1 2 3 0\n4 4 4 4\n",
     "4 numbers after the 1 records of section 'Triangles' (line 9), from line 12"),
    ("Vertices\n4.5\n" + V4, "section 'vertices' on line 3 starts with b'4.5', not a count"),
    ("Triangles\n1\n1 2 3 0\n", "no Vertices section"),
    ("Vertices\n0\nTriangles\n0\n", "the mesh has no vertices (the Medit file declares 0"),
])
def test_medit_errors_name_the_line(tmp_path, body, words):
    bad(medit(tmp_path, body), words)


def test_medit_dimension_other_than_2_or_3_refused(tmp_path):
    bad(medit(tmp_path, "Vertices\n1\n0 0 0 0 0\n", dim=4), "Medit Dimension 4 (line 2)")


# ---- Gmsh 1.0 and 4.1 -------------------------------------------------------------------------

def msh1(nodes: list[tuple], elements: list[str]) -> str:
    return (f"$NOD\n{len(nodes)}\n" + "".join(" ".join(map(str, n)) + "\n" for n in nodes)
            + f"$ENDNOD\n$ELM\n{len(elements)}\n" + "".join(e + "\n" for e in elements)
            + "$ENDELM\n")


def test_msh1_surface_with_node_labels_and_mixed_elements(tmp_path):
    p = tmp_path / "old.msh"
    nodes = [(10, 0, 0, 0), (20, 1, 0, 0), (30, 1, 1, 0), (40, 0, 1, 0), (5, 2, 0, 0)]
    p.write_text(msh1(nodes, ["1 2 1 1 3 10 20 30", "2 3 1 1 4 20 5 30 30", "3 1 1 1 2 10 40",
                              "4 15 1 1 1 40", "5 2 1 1 3 10 30 40"]))
    m = load_mesh(p)
    np.testing.assert_array_equal(m.vertices, [n[1:] for n in nodes])
    assert m.faces.tolist() == [[0, 1, 2], [1, 4, 2], [1, 2, 2], [0, 2, 3]]
    assert "2 cells that are not surface cells ignored (1 line, 1 vertex)" in m.warnings
    assert m.source_info["gmsh_version"] == "1.0" and m.source_info["reader"] == "own"


@pytest.mark.parametrize("nodes, elements, words", [
    ([(1, 0, 0, 0), (2, 1, 0, 0), (3, 0, 1, 0)], ["1 2 1 1 3 1 2 7"],
     "a Gmsh triangle element uses node 7, which the $NOD section does not define"),
    ([(1, 0, 0, 0), (1, 1, 0, 0), (3, 0, 1, 0)], ["1 2 1 1 3 1 2 3"],
     "Gmsh node number 1 is given to two nodes"),
    ([(1, 0, 0, 0), (2, 1, 0, 0), (3, 0, 1, 0)], ["1 4 1 1 4 1 2 3 1"],
     "a volume mesh (1 tetra cells)"),
])
def test_msh1_errors(tmp_path, nodes, elements, words):
    p = tmp_path / "old.msh"
    p.write_text(msh1(nodes, elements))
    bad(p, words)


def test_msh1_declared_counts_checked_first(tmp_path):
    p = tmp_path / "huge.msh"
    p.write_text("$NOD\n1000000000\n1 0 0 0\n$ENDNOD\n$ELM\n0\n$ENDELM\n")
    bad(p, "1000000000 nodes", "truncated file or corrupt header")


def msh41(physical_surface: int, physical_volume: int) -> str:
    """Triangles on surface 1 and a tetrahedron in volume 1, each entity with or without a
    physical group, as Gmsh writes MSH 4.1."""
    ps = f"1 {physical_surface}" if physical_surface else "0"
    pv = f"1 {physical_volume}" if physical_volume else "0"
    return ("$MeshFormat\n4.1 0 8\n$EndMeshFormat\n$Entities\n0 0 1 1\n"
            f"1 0 0 0 1 1 1 {ps} 0\n1 0 0 0 1 1 1 {pv} 1 1\n$EndEntities\n"
            "$Nodes\n2 5 1 5\n2 1 0 4\n1\n2\n3\n4\n0 0 0\n1 0 0\n1 1 0\n0 1 0\n"
            "3 1 0 1\n5\n0.5 0.5 1\n$EndNodes\n"
            "$Elements\n2 3 1 3\n2 1 2 2\n1 1 2 3\n2 1 3 4\n3 1 4 1\n3 1 2 3 5\n$EndElements\n")


@pytest.mark.parametrize("surface, volume", [(0, 7), (3, 0), (3, 7), (0, 0)])
def test_msh41_physical_groups_on_some_entities_only(tmp_path, surface, volume):
    p = tmp_path / "v41.msh"
    p.write_text(msh41(surface, volume))
    m = load_mesh(p)  # meshio alone: "Incompatible cell data 'gmsh:physical'" for (0, 7), (3, 0)
    assert m.faces.tolist() == [[0, 1, 2], [0, 2, 3]]
    assert "1 cell that is not a surface cell ignored (1 tetra)" in m.warnings
    assert m.source_info["gmsh_sections_skipped"] == ["Entities"]


# ---- line ends: LF, CRLF and CR alone in every text header -------------------------------------

def _text_files(tmp_path) -> dict:
    """One small file per text format (LF line ends), by name."""
    V, F = grid(3, 2)
    V, F = V.tolist(), F.tolist()  # (plain numbers: their repr is the number)
    files = {"g.off": write_off(tmp_path / "g.off", V, F),
             "g.obj": write_obj(tmp_path / "g.obj", V, F),
             "g.ply": write_ply(tmp_path / "g.ply", V, F),
             "gb.ply": write_ply(tmp_path / "gb.ply", V, F, binary=True),
             "g.stl": write_stl(tmp_path / "g.stl", V, F, binary=False)}
    text = {
        "g.mesh": "MeshVersionFormatted 1\nDimension 3\nVertices\n" + f"{len(V)}\n" + "".join(
            f"{x!r} {y!r} {z!r} 0\n" for x, y, z in V) + f"Triangles\n{len(F)}\n" + "".join(
            f"{a + 1} {b + 1} {c + 1} 0\n" for a, b, c in F) + "End\n",
        "g.vtk": "# vtk DataFile Version 3.0\ngrid\nASCII\nDATASET UNSTRUCTURED_GRID\n"
                 f"POINTS {len(V)} double\n" + "".join(f"{x!r} {y!r} {z!r}\n" for x, y, z in V)
                 + f"CELLS {len(F)} {4 * len(F)}\n" + "".join(f"3 {a} {b} {c}\n" for a, b, c in F)
                 + f"CELL_TYPES {len(F)}\n" + "5\n" * len(F),
        "g.msh": "$MeshFormat\n2.2 0 8\n$EndMeshFormat\n$Nodes\n" + f"{len(V)}\n" + "".join(
            f"{i + 1} {x!r} {y!r} {z!r}\n" for i, (x, y, z) in enumerate(V)) + "$EndNodes\n"
            + f"$Elements\n{len(F)}\n" + "".join(f"{k + 1} 2 2 0 1 {a + 1} {b + 1} {c + 1}\n"
                                                 for k, (a, b, c) in enumerate(F))
            + "$EndElements\n",
        "g1.msh": msh1([(i + 1, *v) for i, v in enumerate(V)],
                       [f"{k + 1} 2 1 1 3 {a + 1} {b + 1} {c + 1}" for k, (a, b, c) in
                        enumerate(F)]),
    }
    for name, t in text.items():
        files[name] = tmp_path / name
        files[name].write_text(t)
    return files


def _line_ends(data: bytes, eol: bytes, binary_ply: bool) -> bytes:
    if binary_ply:  # only the header is text
        end = data.index(b"end_header\n") + len(b"end_header\n")
        return data[:end].replace(b"\n", eol) + data[end:]
    return data.replace(b"\n", eol)


@pytest.mark.parametrize("eol", [b"\r", b"\r\n"], ids=["CR", "CRLF"])
@pytest.mark.parametrize("name", ["g.off", "g.obj", "g.ply", "gb.ply", "g.stl", "g.mesh", "g.vtk",
                                  "g.msh", "g1.msh"])
def test_every_text_format_reads_cr_and_crlf_line_ends(tmp_path, name, eol):
    path = _text_files(tmp_path)[name]
    want = load_mesh(path)
    other = tmp_path / ("x_" + name)
    other.write_bytes(_line_ends(path.read_bytes(), eol, name == "gb.ply"))
    got = load_mesh(other)
    np.testing.assert_array_equal(got.vertices, want.vertices)
    np.testing.assert_array_equal(got.faces, want.faces)


def test_rhino_binary_ply_with_cr_header(tmp_path):
    V, F = icosphere(1)
    head = (f"ply\rformat binary_little_endian 1.0\rcomment Rhino\relement vertex {len(V)}\r"
            "property float x\rproperty float y\rproperty float z\r"
            f"element face {len(F)}\rproperty list uchar int vertex_indices\rend_header\r")
    # the body's first byte is an LF (0x0a): with CR line ends it is data, not a line end
    V = V.copy()
    V[0, 0] = np.frombuffer(b"\n\0\0\0", "<f4")[0]
    body = V.astype("<f4").tobytes() + b"".join(struct.pack("<B3i", 3, *f) for f in F.tolist())
    p = tmp_path / "rhino.ply"
    p.write_bytes(head.encode() + body)
    m = load_mesh(p)
    np.testing.assert_array_equal(m.vertices, V.astype(np.float32))
    np.testing.assert_array_equal(m.faces, F)


def test_errors_in_a_cr_file_name_its_line(tmp_path):
    p = tmp_path / "bad.off"
    p.write_bytes(b"OFF\r3 1 0\r0 0 0\r1 0 x\r0 1 0\r3 0 1 2\r")
    bad(p, "line 4")


@pytest.mark.parametrize("name, head", [
    ("b.vtk", b"# vtk DataFile Version 3.0\rx\rBINARY\rDATASET UNSTRUCTURED_GRID\r"),
    ("b.msh", b"$MeshFormat\r2.2 1 8\r"),
])
def test_binary_files_with_cr_line_ends_refused_with_the_reason(tmp_path, name, head):
    p = tmp_path / name
    p.write_bytes(head + b"\x01\x00\x00\x00" * 64)
    bad(p, "whose lines end in CR alone", "binary")


# ---- legacy VTK: the byte size of each data type ----------------------------------------------

def _uchar_vtk(n_arrays: int) -> bytes:
    V, F = grid(3, 2)
    data = (b"# vtk DataFile Version 3.0\nbytes\nBINARY\nDATASET UNSTRUCTURED_GRID\n"
            b"POINTS %d float\n" % len(V) + V.astype(">f4").tobytes()
            + b"\nCELLS %d %d\n" % (len(F), 4 * len(F))
            + np.concatenate([np.full((len(F), 1), 3), F], axis=1).astype(">i4").tobytes()
            + b"\nCELL_TYPES %d\n" % len(F) + np.full(len(F), 5, ">i4").tobytes()
            + b"\nPOINT_DATA %d\n" % len(V) + b"".join(
                b"SCALARS c%d unsigned_char 4\nLOOKUP_TABLE default\n" % k
                + np.arange(4 * len(V), dtype="u1").tobytes() + b"\n" for k in range(n_arrays)))
    return data


def test_binary_vtk_unsigned_char_data_takes_one_byte_a_value(tmp_path):
    p = tmp_path / "u.vtk"
    p.write_bytes(_uchar_vtk(8))  # as 4 bytes a value, these arrays would not fit in the file
    m = load_mesh(p)
    assert (m.n_vertices, m.n_faces) == (12, 12)
    # more point data declared than the file holds: still refused, before meshio reads it
    p.write_bytes(_uchar_vtk(8).replace(b"POINT_DATA 12", b"POINT_DATA 40"))
    bad(p, "which needs at least 1664 bytes", "truncated file or corrupt header")


# ---- cells that are not surface cells: one warning ---------------------------------------------

def test_obj_and_ply_say_the_cells_they_leave_out(tmp_path):
    p = tmp_path / "l.obj"
    p.write_text("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\nl 1 2\nl 2 3\np 1\n")
    assert "3 cells that are not surface cells ignored (2 line, 1 point)" in load_mesh(p).warnings
    p = tmp_path / "e.ply"
    p.write_text("ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\n"
                 "property float z\nelement face 1\nproperty list uchar int vertex_indices\n"
                 "element edge 2\nproperty int vertex1\nproperty int vertex2\nend_header\n"
                 "0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n0 1\n1 2\n")
    assert "2 cells that are not surface cells ignored (2 edge)" in load_mesh(p).warnings


# ---- coordinates at float32's limits ------------------------------------------------------------

@pytest.mark.parametrize("scale, shift, words", [
    (3e38, 0.0, "the edges add up to"),
    (1.0, 1e39, "coordinates up to 1e+39 in magnitude, beyond float32's largest number"),
    (1e-39, 0.0, "edges as short as"),
])
def test_coordinates_beyond_float32_are_warned(tmp_path, scale, shift, words):
    V, F = icosphere(1)
    p = write_off(tmp_path / "s.off", V * scale + shift, F)
    m = load_mesh(p)
    assert sum(words in w for w in m.warnings) == 1, m.warnings
    normal = load_mesh(write_off(tmp_path / "n.off", V * 1e3, F))
    assert not any("float32" in w for w in normal.warnings)

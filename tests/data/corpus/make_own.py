"""Write the corpus files of our own (tests/data/corpus/own/): one small file per quirk of real
files whose public examples we cannot redistribute (docs/real_world_corpus.md, issue 13).

    python tests/data/corpus/make_own.py

Deterministic geometry (tests/meshgen.py); the binary glTF, VTU and Gmsh files are written by
trimesh and meshio (their bytes carry the writer's version, so they are committed as written,
not compared with a fresh run).
"""
from __future__ import annotations

import struct
import sys
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
OWN = HERE / "own"
sys.path.insert(0, str(HERE.parents[1]))

from meshgen import grid, icosphere, torus  # noqa: E402


def _g(x: float) -> str:
    return repr(float(x))


def torus_grid(n_major=16, n_minor=8):
    """A torus as a periodic grid: vertex (i, j) = i * n_major + j (i around the tube)."""
    R, r = 1.0, 0.35
    u = 2 * np.pi * np.arange(n_major) / n_major
    w = 2 * np.pi * np.arange(n_minor) / n_minor
    W, U = np.meshgrid(w, u, indexing="ij")
    V = np.stack([(R + r * np.cos(W)) * np.cos(U), (R + r * np.cos(W)) * np.sin(U),
                  r * np.sin(W)], axis=-1).reshape(-1, 3)
    return V, n_major, n_minor


def torus_strips():
    """One strip per ring of the torus: (v(i, j), v(i+1, j)) pairs, closed by repeating j = 0;
    every second triangle flips, so all are oriented alike (outward)."""
    V, nu, nw = torus_grid()
    strips = []
    for i in range(nw):
        s = []
        for j in list(range(nu)) + [0]:
            s += [((i + 1) % nw) * nu + j, i * nu + j]
        strips.append(s)
    return V, strips


def write(name: str, data) -> None:
    path = OWN / name
    path.write_bytes(data if isinstance(data, bytes) else data.encode("utf-8"))
    print(f"wrote {path.relative_to(HERE)} ({path.stat().st_size} bytes)")


def main() -> None:
    OWN.mkdir(exist_ok=True)
    Vg, Fg = grid(3, 2)  # 12 vertices, 12 triangles as 6 quads below
    quads = [[r * 4 + c, r * 4 + c + 1, (r + 1) * 4 + c + 1, (r + 1) * 4 + c]
             for r in range(2) for c in range(3)]

    # PLY: Blender's ASCII export, quads first and then triangles (issue 13: "truncated PLY")
    head = ("ply\nformat ascii 1.0\ncomment Created by Blender 2.79 (sub 0) - www.blender.org\n"
            "element vertex 12\nproperty float x\nproperty float y\nproperty float z\n"
            "property float nx\nproperty float ny\nproperty float nz\nproperty float s\n"
            "property float t\nelement face 8\nproperty list uchar uint vertex_indices\n"
            "end_header\n")
    body = "".join(f"{x:.6f} {y:.6f} {z:.6f} 0.000000 0.000000 1.000000 {x / 3:.6f} {y / 2:.6f}\n"
                   for x, y, z in Vg)
    mixed = quads[:4] + [[8, 9, 10], [8, 10, 11]][:0]
    polys = quads[:4] + [[quads[4][0], quads[4][1], quads[4][2]],
                         [quads[4][0], quads[4][2], quads[4][3]],
                         [quads[5][0], quads[5][1], quads[5][2]],
                         [quads[5][0], quads[5][2], quads[5][3]]]
    assert len(mixed) == 4
    body += "".join(f"{len(p)} " + " ".join(map(str, p)) + "\n" for p in polys)
    write("blender_quads_then_triangles.ply", head + body)

    # PLY: a header line that is free text (an old exporter's credit line, no 'comment')
    head = ("ply\nformat ascii 1.0\nCreated by an old exporter, 1999\nelement vertex 12\n"
            "property float x\nproperty float y\nproperty float z\nelement face 6\n"
            "property list uchar int vertex_indices\nend_header\n")
    write("free_text_header_line.ply", head + "".join(f"{_g(x)} {_g(y)} {_g(z)}\n" for x, y, z in Vg)
          + "".join("4 " + " ".join(map(str, q)) + "\n" for q in quads))

    # PLY: triangle strips, ASCII, with -1 restarts inside one list (Stanford's tristrips)
    head = ("ply\nformat ascii 1.0\ncomment triangle strips, -1 restarts a strip\n"
            "element vertex 12\nproperty float x\nproperty float y\nproperty float z\n"
            "element tristrips 1\nproperty list int int vertex_indices\nend_header\n")
    rows = []
    for r in range(2):
        rows += [x for c in range(4) for x in ((r + 1) * 4 + c, r * 4 + c)] + [-1]
    write("tristrips_ascii.ply", head + "".join(f"{_g(x)} {_g(y)} {_g(z)}\n" for x, y, z in Vg)
          + f"{len(rows) - 1} " + " ".join(map(str, rows[:-1])) + "\n")

    # PLY: triangle strips, binary, a closed torus (one strip per ring)
    V, strips = torus_strips()
    head = ("ply\nformat binary_little_endian 1.0\nelement vertex {}\nproperty float x\n"
            "property float y\nproperty float z\nelement tristrips {}\n"
            "property list int int vertex_indices\nend_header\n").format(len(V), len(strips))
    data = head.encode() + V.astype("<f4").tobytes()
    for s in strips:
        data += struct.pack("<i", len(s)) + np.asarray(s, "<i4").tobytes()
    write("tristrips_torus_binary.ply", data)

    # PLY: values after a face record that the header does not declare (VCGLIB's texnumber)
    head = ("ply\nformat ascii 1.0\ncomment VCGLIB generated\nelement vertex 12\n"
            "property float x\nproperty float y\nproperty float z\nelement face 6\n"
            "property list uchar int vertex_indices\nend_header\n")
    write("extra_values_after_records.ply",
          head + "".join(f"{_g(x)} {_g(y)} {_g(z)}\n" for x, y, z in Vg)
          + "".join("4 " + " ".join(map(str, q)) + " 1 0.5 0.5\n" for q in quads))

    # OFF: face records wrapped over several lines, blank lines between (libigl reads them)
    write("wrapped_face_records.off",
          "OFF\n12 6 0\n" + "".join(f"{_g(x)} {_g(y)} {_g(z)}\n" for x, y, z in Vg)
          + "".join(f"4 {q[0]} \n{q[1]} \n{q[2]} \n{q[3]} \n\n" for q in quads))

    # OFF: the counts glued to the keyword, and leading whitespace
    cube_v = [(x, y, z) for z in (0, 1) for y in (0, 1) for x in (0, 1)]
    cube_f = [[0, 2, 3, 1], [4, 5, 7, 6], [0, 1, 5, 4], [2, 6, 7, 3], [0, 4, 6, 2], [1, 3, 7, 5]]
    write("counts_glued_to_keyword.off", "OFF8 6 12\n" + "".join(
        f"{x} {y} {z}\n" for x, y, z in cube_v) + "".join(
        "4 " + " ".join(map(str, f)) + "\n" for f in cube_f))
    write("indented_header.off", "   OFF\n\t8 6 12\n" + "".join(
        f"  {x} {y} {z}\n" for x, y, z in cube_v) + "".join(
        "\t4 " + " ".join(map(str, f)) + "\n" for f in cube_f))

    # UTF-16 LE with a byte-order mark and CRLF (Windows tools), and UTF-8 with a BOM
    Vi, Fi = icosphere(1)
    text = "OFF\r\n" + f"{len(Vi)} {len(Fi)} 0\r\n" + "".join(
        f"{_g(x)} {_g(y)} {_g(z)}\r\n" for x, y, z in Vi) + "".join(
        "3 " + " ".join(map(str, f)) + "\r\n" for f in Fi)
    write("utf16le_bom.off", b"\xff\xfe" + text.encode("utf-16-le"))
    text = "# UTF-8 with a byte-order mark: ünïcödé comment\n" + "".join(
        f"v {_g(x)} {_g(y)} {_g(z)}\n" for x, y, z in Vi) + "".join(
        "f " + " ".join(str(i + 1) for i in f) + "\n" for f in Fi)
    write("utf8_bom.obj", b"\xef\xbb\xbf" + text.encode("utf-8"))

    # OBJ: lines continued with a trailing backslash (Rhino), a stray text line, 2D vertices
    text = "# Rhino\n" + "".join(f"v {_g(x)} {_g(y)} \\\n  {_g(z)}\n" for x, y, z in Vg)
    text += "".join(f"f {q[0] + 1} {q[1] + 1} \\\n {q[2] + 1} {q[3] + 1}\n" for q in quads)
    write("continued_lines.obj", text)
    write("stray_text_line.obj", "# exported long ago\n Contributed to the public domain\n\ng\n"
          + "".join(f"v {_g(x)} {_g(y)} {_g(z)}\n" for x, y, z in Vg)
          + "".join("f " + " ".join(str(i + 1) for i in q) + "\n" for q in quads))
    write("planar_2d_vertices.obj", "".join(f"v {_g(x)} {_g(y)}\n" for x, y, _z in Vg)
          + "".join("f " + " ".join(str(i + 1) for i in q) + "\n" for q in quads))

    # VTK legacy PolyData: polygons and triangle strips
    text = ("# vtk DataFile Version 3.0\npolygons and strips\nASCII\nDATASET POLYDATA\n"
            "POINTS 12 float\n" + "".join(f"{_g(x)} {_g(y)} {_g(z)}\n" for x, y, z in Vg)
            + "POLYGONS 3 15\n" + "".join("4 " + " ".join(map(str, q)) + "\n" for q in quads[:3])
            + "TRIANGLE_STRIPS 1 9\n8 4 8 5 9 6 10 7 11\n")
    write("polydata_polygons_and_strips.vtk", text)

    import meshio
    import trimesh

    # glTF: one mesh instanced twice by the scene graph, binary; and JSON + a .bin buffer
    Vs, Fs = icosphere(2)
    scene = trimesh.Scene()
    mesh = trimesh.Trimesh(Vs, Fs, process=False)
    scene.add_geometry(mesh, geom_name="ball", node_name="left",
                       transform=trimesh.transformations.translation_matrix([-1.5, 0, 0]))
    scene.add_geometry(mesh, geom_name="ball", node_name="right",
                       transform=trimesh.transformations.scale_and_translate(0.5, [1.5, 0, 0]))
    write("one_mesh_two_instances.glb", scene.export(file_type="glb"))
    files = trimesh.Scene(trimesh.Trimesh(Vi, Fi, process=False)).export(file_type="gltf")
    for name, data in files.items():
        target = "separate_buffer.gltf" if name.endswith(".gltf") else name
        write(target, data if isinstance(data, bytes) else data.encode())

    # VTU (binary, zlib) with a tetrahedron beside the surface; Gmsh 4.1 ASCII and 2.2 binary
    Vt = np.concatenate([Vg, [[1.5, 0.5, 1.0]]])
    cells = [("triangle", Fg), ("tetra", np.array([[0, 1, 4, 12]]))]
    meshio.write(str(OWN / "surface_and_tetra_zlib.vtu"),
                 meshio.Mesh(Vt, cells), binary=True, compression="zlib")
    print("wrote own/surface_and_tetra_zlib.vtu")
    gm = meshio.Mesh(Vt, cells + [("line", np.array([[0, 1], [1, 2]]))],
                     cell_data={"gmsh:physical": [np.ones(len(Fg), int), np.ones(1, int),
                                                  np.ones(2, int)],
                                "gmsh:geometrical": [np.ones(len(Fg), int), np.ones(1, int),
                                                     np.ones(2, int)]},
                     point_data={"gmsh:dim_tags": np.array([[2, 1]] * len(Vg) + [[3, 1]])})
    meshio.write(str(OWN / "surface_volume_lines_v22_binary.msh"), gm, file_format="gmsh22",
                 binary=True)
    print("wrote own/surface_volume_lines_v22_binary.msh")
    # Gmsh 4.1 ASCII as Gmsh writes it: entities, node and element blocks per entity
    lo, hi = Vt.min(axis=0), Vt.max(axis=0)
    box = " ".join(_g(x) for x in [*lo, *hi])
    text = ("$MeshFormat\n4.1 0 8\n$EndMeshFormat\n$Entities\n0 1 1 1\n"
            f"1 {box} 0 0\n1 {box} 0 1 1\n1 {box} 0 1 1\n$EndEntities\n"
            f"$Nodes\n2 13 1 13\n2 1 0 12\n" + "".join(f"{i + 1}\n" for i in range(12))
            + "".join(f"{_g(x)} {_g(y)} {_g(z)}\n" for x, y, z in Vg)
            + "3 1 0 1\n13\n" + " ".join(_g(x) for x in Vt[12]) + "\n$EndNodes\n"
            + f"$Elements\n3 {2 + len(Fg) + 1} 1 {2 + len(Fg) + 1}\n1 1 1 2\n1 1 2\n2 2 3\n"
            + f"2 1 2 {len(Fg)}\n" + "".join(f"{3 + k} " + " ".join(str(i + 1) for i in f) + "\n"
                                              for k, f in enumerate(Fg))
            + f"3 1 4 1\n{3 + len(Fg)} 1 2 5 13\n$EndElements\n")
    write("surface_volume_lines_v41.msh", text)
    _ = torus  # (meshgen's torus is the unstructured twin of torus_grid)
    issue20(Vg, Fg, quads, cube_v, cube_f, Vi, Fi)


def _medit(dim: int, vertices, sections: dict, head: str = "") -> str:
    """A Medit file: ``sections`` maps a keyword to its records (rows of numbers)."""
    text = head + f"MeshVersionFormatted 2\nDimension {dim}\nVertices\n{len(vertices)}\n"
    text += "".join(" ".join(_g(x) for x in v[:dim]) + " 0\n" for v in vertices)
    for word, rows in sections.items():
        text += f"{word}\n{len(rows)}\n" + "".join(" ".join(map(str, r)) + "\n" for r in rows)
    return text + "End\n"


def issue20(Vg, Fg, quads, cube_v, cube_f, Vi, Fi) -> None:
    """The files of issue 20: Medit beyond libigl's triangles and tetrahedra, Gmsh 1.0 and a
    4.1 file meshio stumbles on, CR line ends, unsigned_char VTK data, dropped cells, huge
    coordinates."""
    one = [[i + 1 for i in q] for q in quads]  # Medit and Gmsh number vertices from 1
    tris = [[i + 1 for i in t] for t in Fg]
    # Medit: quads and triangles, with Corners, Ridges, RequiredVertices, Edges and comments
    edges = [[1, 2, 1], [2, 3, 1], [3, 4, 1], [4, 8, 1], [8, 12, 1]]
    text = _medit(3, Vg, {
        "Corners": [[1], [4], [9], [12]], "RequiredVertices": [[1], [12]],
        "Edges": edges, "Ridges": [[1], [2]],
        "Quadrilaterals": [q + [3] for q in one[:3]],
        "Triangles": [[q[0], q[1], q[2], 7] for q in one[3:]] + [[q[0], q[2], q[3], 7]
                                                                 for q in one[3:]]},
        head="# written by make_own.py\n")
    write("medit_triangles_quads_corners.mesh", text.replace("Dimension 3", "Dimension\n3"))
    # Medit: a cube's six quadrilaterals around one hexahedron
    cube = [[i + 1 for i in f] + [0] for f in cube_f]
    write("medit_quads_and_hexahedra.mesh", _medit(3, cube_v, {
        "Quadrilaterals": cube, "Hexahedra": [[1, 2, 4, 3, 5, 6, 8, 7, 0]]}))
    # Medit: a planar mesh (Dimension 2: x y per vertex)
    write("medit_planar_dimension2.mesh", _medit(2, Vg, {"Triangles": [t + [0] for t in tris]}))
    # Medit: a volume mesh only (hexahedra)
    write("medit_hexahedra_only.mesh", _medit(3, cube_v, {
        "Hexahedra": [[1, 2, 4, 3, 5, 6, 8, 7, 1]]}))
    # Medit: tetrahedra with their boundary triangles (the tetrahedra are left out, said so)
    kuhn = [[0, 1, 3, 7], [0, 3, 2, 7], [0, 2, 6, 7], [0, 6, 4, 7], [0, 4, 5, 7], [0, 5, 1, 7]]
    boundary = [[f[0], f[1], f[2]] for f in cube_f] + [[f[0], f[2], f[3]] for f in cube_f]
    write("medit_tetrahedra_and_boundary.mesh", _medit(3, cube_v, {
        "Tetrahedra": [[i + 1 for i in t] + [1] for t in kuhn],
        "Triangles": [[i + 1 for i in t] + [2] for t in boundary]}))
    # Gmsh MSH 1.0: node numbers are labels (10, 20, ...), triangles and two lines
    text = (f"$NOD\n{len(Vg)}\n" + "".join(f"{10 * (i + 1)} {_g(x)} {_g(y)} {_g(z)}\n"
                                          for i, (x, y, z) in enumerate(Vg))
            + f"$ENDNOD\n$ELM\n{len(Fg) + 2}\n1 1 1 1 2 10 20\n2 1 1 1 2 20 30\n"
            + "".join(f"{k + 3} 2 1 1 3 " + " ".join(str(10 * (i + 1)) for i in t) + "\n"
                      for k, t in enumerate(Fg)) + "$ENDELM\n")
    write("gmsh_v1_surface.msh", text)
    # Gmsh 4.1: a physical group for the volume only (meshio: "Incompatible cell data")
    old = (OWN / "surface_volume_lines_v41.msh").read_text()
    write("gmsh_v41_physical_volume_only.msh", old.replace(
        "$Entities\n", "$PhysicalNames\n1\n3 1 \"solid\"\n$EndPhysicalNames\n$Entities\n")
        .replace("0 1 1\n$EndEntities", "1 1 0\n$EndEntities", 1))
    # PLY from Rhino: binary, the header's lines end in CR alone
    head = (f"ply\rformat binary_little_endian 1.0\rcomment Rhino\relement vertex {len(Vi)}\r"
            "property float x\rproperty float y\rproperty float z\r"
            f"element face {len(Fi)}\rproperty list uchar int vertex_indices\rend_header\r")
    body = np.asarray(Vi, "<f4").tobytes() + b"".join(
        struct.pack("<B3i", 3, *map(int, f)) for f in Fi)
    write("rhino_cr_header_binary.ply", head.encode() + body)
    # OFF with classic Mac OS line ends (CR alone)
    write("classic_mac_cr_line_ends.off", "OFF\r8 6 0\r" + "".join(
        f"{x} {y} {z}\r" for x, y, z in cube_v) + "".join(
        "4 " + " ".join(map(str, f)) + "\r" for f in cube_f))
    # legacy VTK, binary, unsigned_char point scalars (1 byte a value: more of them than a
    # check of 4 bytes a value lets fit in the file) and int cell scalars
    be = ">"
    text = (b"# vtk DataFile Version 3.0\nlabels as bytes\nBINARY\n"
            b"DATASET UNSTRUCTURED_GRID\nPOINTS %d float\n" % len(Vg)
            + np.asarray(Vg, be + "f4").tobytes()
            + b"\nCELLS %d %d\n" % (len(Fg), 4 * len(Fg))
            + np.concatenate([np.full((len(Fg), 1), 3), Fg], axis=1).astype(be + "i4").tobytes()
            + b"\nCELL_TYPES %d\n" % len(Fg) + np.full(len(Fg), 5, be + "i4").tobytes()
            + b"\nPOINT_DATA %d\nSCALARS label unsigned_char 1\nLOOKUP_TABLE default\n"
            % len(Vg) + np.arange(len(Vg), dtype="u1").tobytes()
            + b"".join(b"\nSCALARS rgba%d unsigned_char 4\nLOOKUP_TABLE default\n" % k
                       + np.arange(4 * len(Vg), dtype="u1").tobytes() for k in range(8))
            + b"\nCELL_DATA %d\nSCALARS part int 1\nLOOKUP_TABLE default\n" % len(Fg)
            + np.ones(len(Fg), be + "i4").tobytes() + b"\n")
    write("unsigned_char_scalars_binary.vtk", text)
    # PLY with float32 coordinates near float32's largest number (3.4e38)
    huge = np.asarray(Vi, np.float64) * 3.0e38
    head = (f"ply\nformat binary_little_endian 1.0\nelement vertex {len(Vi)}\n"
            "property float x\nproperty float y\nproperty float z\n"
            f"element face {len(Fi)}\nproperty list uchar int vertex_indices\nend_header\n")
    write("near_float32_limit.ply", head.encode() + huge.astype("<f4").tobytes() + b"".join(
        struct.pack("<B3i", 3, *map(int, f)) for f in Fi))


if __name__ == "__main__":
    main()

"""The table of docs/hostile_input.md: what `dep compute` gives on each bad input (issue 6).

    python bench/hostile_table.py [--markdown]

Builds one file per case of the hostile corpus (the same kinds of files tests/test_mesh_io.py
builds), runs ``dep compute FILE -o out.csv`` in-process (``dep_core.cli.main``) and prints, per
case: the exit status, the time, the one stderr line (errors) or the warnings (tolerated input),
and whether an output file was written.
"""
from __future__ import annotations

import argparse
import contextlib
import io
import struct
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "tests"))

TRI = "0 0 0\n1 0 0\n0 1 0\n"


def _ply_header(fmt, nv, nf):
    return (f"ply\nformat {fmt} 1.0\nelement vertex {nv}\nproperty float x\nproperty float y\n"
            f"property float z\nelement face {nf}\nproperty list uchar int vertex_indices\n"
            "end_header\n").encode()


def corpus(folder: Path) -> list[tuple[str, Path]]:
    from meshgen import grid, icosphere, two_tetrahedra, write_obj, write_off, write_ply

    cases: list[tuple[str, Path]] = []

    def text(label, name, content):
        p = folder / name
        p.write_bytes(content if isinstance(content, bytes) else content.encode())
        cases.append((label, p))

    text("empty file", "empty.off", b"")
    text("whitespace only", "blank.obj", "  \n\t\n")
    text("truncated OFF (face list cut)", "trunc.off",
         "OFF\n4 2 0\n0 0 0\n1 0 0\n0 1 0\n1 1 0\n3 0 1 2\n3 1 3")
    V, F = two_tetrahedra()
    data = write_ply(folder / "full.ply", V, F, binary=True).read_bytes()
    text("truncated binary PLY (half the file)", "trunc.ply", data[: len(data) // 2])
    text("binary garbage (.off)", "garbage.off",
         np.random.default_rng(0).integers(0, 256, 3000, dtype=np.uint8).tobytes())
    text("binary garbage (.stl)", "garbage.stl",
         np.random.default_rng(1).integers(0, 256, 3000, dtype=np.uint8).tobytes())
    text("NaN coordinate", "nan.off", "OFF\n3 1 0\n0 0 0\nnan 0 0\n0 1 0\n3 0 1 2\n")
    text("inf coordinate (1e999)", "inf.obj", "v 0 0 0\nv 1 1e999 0\nv 0 1 0\nf 1 2 3\n")
    text("index out of range", "oob.off", f"OFF\n3 1 0\n{TRI}3 0 1 3\n")
    text("negative index", "neg.off", f"OFF\n3 1 0\n{TRI}3 0 -1 2\n")
    text("OBJ index 0", "zero.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 0 1 2\n")
    text("non-integer index", "frac.off", f"OFF\n3 1 0\n{TRI}3 0 1 2.5\n")
    Vn = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, -1, 0], [0, 0, 1.0], [0, 0, -1.0]])
    write_ply(folder / "nonmanifold.ply", Vn, [[0, 1, 2], [1, 0, 3], [0, 1, 4], [1, 0, 5]],
              binary=True)
    cases.append(("non-manifold edge (4 faces)", folder / "nonmanifold.ply"))
    Vc = np.concatenate([np.eye(3) + 3 * k for k in range(50)])
    write_obj(folder / "components.obj", Vc, np.arange(150).reshape(50, 3))
    cases.append(("50 connected components", folder / "components.obj"))
    Vg, Fg = grid(2, 2)
    write_off(folder / "dup_iso.off", np.concatenate([Vg, Vg[[4]], [[9.0, 9, 9]]]), Fg)
    cases.append(("duplicated + isolated vertices", folder / "dup_iso.off"))
    write_off(folder / "zero_area.off", np.array([[0.0, 0, 0], [1, 0, 0], [0, 1, 0], [2, 0, 0]]),
              [[0, 1, 2], [0, 1, 3], [1, 1, 2]])
    cases.append(("zero-area faces (collinear, repeated index)", folder / "zero_area.off"))
    text("quads and a pentagon", "quads.off",
         "OFF\n6 2 0\n0 0 0\n1 0 0\n1 1 0\n0 1 0\n2 0 0\n2 1 0\n4 0 1 2 3\n5 1 4 5 2 1\n"
         .replace("5 1 4 5 2 1", "4 1 4 5 2"))
    text("point cloud (OFF, no faces)", "cloud.off", "OFF\n3 0 0\n" + TRI)
    text("point cloud (PLY, no face element)", "cloud.ply",
         _ply_header("ascii", 3, 0).replace(b"element face 0\n"
                                            b"property list uchar int vertex_indices\n", b"")
         + TRI.encode())
    text("header declares 10^10 vertices (OFF)", "huge.off",
         b"OFF\n10000000000 1 0\n0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n")
    text("header declares 10^12 faces (binary PLY)", "huge.ply",
         _ply_header("binary_big_endian", 3, 10 ** 12) + b"\0" * 64)
    text("STL declaring 2^32-1 triangles", "huge.stl",
         b"\x07" * 80 + struct.pack("<I", 2 ** 32 - 1) + b"\0" * 100)
    Vs, Fs = icosphere(1)
    write_off(folder / "sphere.off", Vs, Fs)
    text("wrong extension (OFF content named .ply)", "sphere_off.ply",
         (folder / "sphere.off").read_bytes())
    text("unknown content (.xyz)", "points.xyz", "1 2 3\n4 5 6\n7 8 9\n")
    text("headerless OFF named .off", "headerless.off", f"3 1 0\n{TRI}3 0 1 2\n")
    # the formats read through libraries (issue 13)
    text("GLB declaring more bytes than it has", "trunc.glb",
         b"glTF" + struct.pack("<II", 2, 10 ** 9) + b"\0" * 40)
    text("binary garbage (.glb)", "garbage.glb",
         np.random.default_rng(2).integers(0, 256, 3000, dtype=np.uint8).tobytes())
    text("glTF whose buffer file is missing", "nobin.gltf",
         '{"asset": {"version": "2.0"}, "buffers": [{"byteLength": 48, "uri": "gone.bin"}], '
         '"bufferViews": [{"buffer": 0, "byteLength": 48}], "accessors": [{"bufferView": 0, '
         '"componentType": 5126, "count": 4, "type": "VEC3"}], "meshes": [{"primitives": '
         '[{"attributes": {"POSITION": 0}}]}], "nodes": [{"mesh": 0}], "scenes": [{"nodes": '
         '[0]}], "scene": 0}')
    text("glTF requiring Draco compression", "draco.gltf",
         '{"asset": {"version": "2.0"}, "extensionsRequired": ["KHR_draco_mesh_compression"]}')
    text("VTK declaring 10^10 points", "huge.vtk",
         b"# vtk DataFile Version 3.0\nx\nBINARY\nDATASET POLYDATA\nPOINTS 10000000000 float\n"
         + b"\0" * 64)
    text("VTK 3D image grid (a volume)", "grid.vtk",
         "# vtk DataFile Version 3.0\nx\nASCII\nDATASET STRUCTURED_POINTS\n"
         "DIMENSIONS 64 64 64\nORIGIN 0 0 0\nSPACING 1 1 1\n")
    text("Gmsh volume mesh only (tetrahedra)", "tets.msh",
         "$MeshFormat\n2.2 0 8\n$EndMeshFormat\n$Nodes\n4\n1 0 0 0\n2 1 0 0\n3 0 1 0\n"
         "4 0 0 1\n$EndNodes\n$Elements\n1\n1 4 2 0 1 1 2 3 4\n$EndElements\n")
    text("Gmsh declaring 10^10 nodes", "huge.msh",
         b"$MeshFormat\n2.2 0 8\n$EndMeshFormat\n$Nodes\n10000000000\n1 0 0 0\n")
    text("truncated VTU", "trunc.vtu",
         b'<?xml version="1.0"?>\n<VTKFile type="UnstructuredGrid" version="1.0">\n<Unstr')
    text("UTF-16 byte-order mark, broken text", "bad16.obj",
         b"\xff\xfe" + "v 0 0 0\n".encode("utf-16-le") + b"\x00\xd8\x41")
    (folder / "a_folder.off").mkdir()
    cases.append(("a folder named .off", folder / "a_folder.off"))
    cases.append(("missing file", folder / "missing.off"))
    return cases


def run_case(path: Path, out: Path) -> tuple[int, float, str, bool]:
    from dep_core.cli import main

    for p in (out, out.with_suffix(".json")):
        p.unlink(missing_ok=True)
    err = io.StringIO()
    t0 = time.perf_counter()
    with contextlib.redirect_stderr(err):
        code = main(["compute", str(path), "-o", str(out), "--no-cache"])
    dt = time.perf_counter() - t0
    return code, dt, err.getvalue().strip(), out.exists()


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--markdown", action="store_true")
    args = ap.parse_args(argv)
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp)
        rows = []
        for label, path in corpus(folder):
            code, dt, err, wrote = run_case(path, folder / "out.csv")
            msg = " / ".join(ln.replace(str(folder) + "/", "").replace("dep: ", "", 1)
                             for ln in err.splitlines())
            rows.append((label, code, dt, msg, wrote))
    if args.markdown:
        print("| input | exit | time | stderr | output |\n|---|---|---|---|---|")
        for label, code, dt, msg, wrote in rows:
            print(f"| {label} | {code} | {dt * 1000:.0f} ms | {msg.replace('|', '/')} | "
                  f"{'written' if wrote else 'none'} |")
    else:
        for label, code, dt, msg, wrote in rows:
            print(f"{label:<45} exit {code}  {dt * 1000:6.0f} ms  "
                  f"{'out' if wrote else '---'}  {msg}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

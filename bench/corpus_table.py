"""The table of docs/real_world_corpus.md: what ``load_mesh`` makes of real mesh files from the
public test folders of mesh libraries, against trimesh, meshio, pyvista and libigl (issue 13).

    python bench/corpus_table.py [--mirror DIR] [--work DIR] [--max-bytes N] [--markdown FILE]
                                 [--no-own]

``--mirror`` holds bare git clones named ``owner+name/repo`` (or ``owner+name/repo/.git``), as
the project's fetch tool leaves them: mikedh/trimesh, assimp/assimp, pyvista/vtk-data,
libigl/libigl-tutorial-data, alecjacobson/common-3d-test-models, PyMesh/PyMesh, nschloe/meshio.
Every file with a mesh extension that is present (not a Git LFS pointer, not left out of the
clone) and at most ``--max-bytes`` is extracted (with the other files of its folder that a glTF
or OBJ may refer to); runs of more than 8 numbered frames of one data set are thinned to the
first 3. The committed corpus's own files (``tests/data/corpus/own``: quirks no public folder
shows, issues 13 and 20) are added unless ``--no-own``. Each file is read by ``load_mesh`` and
by each reference that knows its extension
(tests/reference_readers.py says how counts are taken). Verdicts:

* **equal**: loaded, with the vertex and triangle counts of a reference that read it as a
  surface;
* **equal geometry**: loaded with the triangle count of a reference and as many distinct vertex
  positions, where every reference that read it splits vertices at texture seams (trimesh and
  VTK do, for OBJ and PLY files with per-corner texture coordinates) so that no raw vertex
  count is comparable;
* **refused**: a reference read a surface, ``load_mesh`` refused with a reason (the table gives
  it; each is one of the refusals docs/SPEC.md §4 lists);
* **mismatch**: loaded with counts no reference gives, or refused although ...: none is
  acceptable;
* **not a surface**: no reference read a surface (points, lines, volumes, unreadable), and
  ``load_mesh`` refused too; **read, others did not**: ``load_mesh`` read a surface no reference
  read (listed for review).
"""
from __future__ import annotations

import argparse
import re
import shutil
import subprocess
import sys
import tempfile
import time
from collections import Counter
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "tests"))
sys.path.insert(0, str(ROOT))

MESH_EXT = {".off", ".obj", ".ply", ".stl", ".mesh", ".glb", ".gltf", ".vtk", ".vtu", ".vtp",
            ".msh"}
SIDE_EXT = {".bin", ".mtl"}
#: (repository, licence of its test files as the repository states it)
SOURCES = [
    ("mikedh/trimesh", "MIT (the repository's LICENSE.md; some models have their own origin)"),
    ("assimp/assimp", "BSD-3-Clause for test/models (test/models-nonbsd: other licences)"),
    ("pyvista/vtk-data", "Apache-2.0 (the repository's LICENSE; data from VTKData)"),
    ("libigl/libigl-tutorial-data", "per file, see its README (sources partly unknown)"),
    ("alecjacobson/common-3d-test-models", "per model, see its README"),
    ("PyMesh/PyMesh", "MPL-2.0 (the project's licence)"),
    ("nschloe/meshio", "MIT (test meshes are Git LFS pointers: none present)"),
]


NOTES = """
## The refusals, and the files compared by geometry

Each refusal is one of docs/SPEC.md §4's, for a file that is broken (most come from assimp's
regression folders for broken input):

- `ant-half.ply` declares 912 faces and holds 259 (a truncated file: trimesh and VTK read the
  259 that are there);
- `number_formats.obj` has coordinates such as `3.1+e2`, which are not numbers (libigl's
  `strtod` and trimesh read `3.1`);
- `BoxWithInfinites.glb` has infinite coordinates;
- `IncorrectVertexArrays/Cube.gltf` has attribute arrays of different lengths (trimesh stops on
  an assertion; VTK reads it);
- `AllIndicesOutOfRange.gltf` and `IndexOutOfRange.gltf` index vertices that do not exist;
- `invalid/malformed.obj` uses the index 0 (OBJ indices start at 1).

`fuze.ply` and `fuze_ascii.ply` give each face corner a texture coordinate: trimesh and VTK split
the 502 vertices into 664 there (libigl crashed and meshio failed on them), so the comparison is
of the triangles and the distinct vertex positions. `load_mesh` keeps the file's 502 vertices.

## What this run changed in the loader

The first run (80 files, issue 13) found the quirks `load_mesh` now reads: ASCII PLY with
mixed polygon sizes, PLY triangle strips (`igea.ply`, equal to libigl's), OFF faces wrapped over
lines (libigl's `inspired_mesh_quads_*.off`), OBJ continuation lines, UTF-16 (`box_UTF16BE.obj`),
glued OFF counts, free-text PLY header lines. This run added: VCGLIB's undeclared values after
PLY records (`fuze_ascii.ply`: one record per line, as trimesh), a stray text line before OBJ
records (`cow.obj`), 2D OBJ vertices (PyMesh), Gmsh field sections meshio refuses (`hand.msh`),
VTK cells meshio skips or cannot read (triangle strips: read by VTK), 2D structured VTK grids,
glTF Draco refused only when required. VTK's own OBJ reader crashed the reference process on
`cubevt.obj`: a C++ reader can, on a file it does not expect, which is why `load_mesh` runs VTK
(for PolyData) in a child process of its own.

## What issue 20 changed

Medit files are read by our own reader (libigl's knew only triangles and tetrahedra in 3-D):
quadrilaterals, `Corners` and the other annotation sections, `Dimension 2` (z = 0), and volume
meshes refused as such; Gmsh MSH 1.0 is read, and MSH 4.1 files whose physical groups meshio
cannot combine; every text format takes CR-only line ends (Rhino's PLY headers); a binary legacy
VTK file's data is sized by its type, so vtk-data's `StructuredPoints.vtk` and `ironProt.vtk`
(3D grids of `unsigned_char`) are refused as volumes, no longer as truncated files; cells left
out (volumes, lines, points) are said by one warning in every reader; coordinates beyond
float32's range are warned about. None of the public folders above has a file of the first
kinds, so the committed corpus's own files (`tests/data/corpus/own`) are in the table too. Its
two files read that no reference reads are Gmsh files: `gmsh_v1_surface.msh` (MSH 1.0, which
neither meshio nor libigl reads) and `gmsh_v41_physical_volume_only.msh` (meshio: "Incompatible
cell data 'gmsh:physical'"); `tests/test_corpus.py` checks their counts and warnings.
"""


def _git_dir(mirror: Path, repo: str) -> Path | None:
    base = mirror / repo.replace("/", "+") / "repo"
    for d in (base, base / ".git"):
        if (d / "HEAD").is_file() and (d / "objects").is_dir():
            return d
    return None


def _git(gd: Path, *args, binary=False):
    out = subprocess.run(["git", f"--git-dir={gd}", *args], capture_output=True, check=True)
    return out.stdout if binary else out.stdout.decode("utf-8", "replace")


def _thin(paths: list[str]) -> list[str]:
    groups: dict[tuple, list[str]] = {}
    for p in paths:
        d, name = p.rsplit("/", 1) if "/" in p else ("", p)
        groups.setdefault((d, re.sub(r"\d+", "#", name)), []).append(p)
    keep = set()
    for members in groups.values():
        members.sort()
        keep.update(members if len(members) <= 8 else members[:3])
    return [p for p in paths if p in keep]


def collect(mirror: Path, work: Path, max_bytes: int) -> list[dict]:
    files = []
    for repo, licence in SOURCES:
        gd = _git_dir(mirror, repo)
        if gd is None:
            print(f"[corpus] {repo}: no clone under {mirror}, skipped", file=sys.stderr)
            continue
        commit = _git(gd, "rev-parse", "HEAD").strip()
        listing = []
        for line in _git(gd, "ls-tree", "-r", "-l", "HEAD").splitlines():
            meta, path = line.split("\t", 1)
            _mode, _kind, sha, size = meta.split()
            listing.append((path, sha, size))
        by_dir: dict[str, list] = {}
        for path, sha, size in listing:
            by_dir.setdefault(path.rsplit("/", 1)[0] if "/" in path else "", []).append(
                (path, sha, size))
        candidates = [p for p, _, size in listing if Path(p).suffix.lower() in MESH_EXT
                      and size.isdigit() and int(size) <= max_bytes]
        sizes = {p: size for p, _, size in listing}
        for path in _thin(candidates):
            data = _git(gd, "cat-file", "blob", f"HEAD:{path}", binary=True) \
                if _present(gd, path) else None
            if data is None or data.startswith(b"version https://git-lfs"):
                continue
            target = work / repo.replace("/", "+") / path
            target.parent.mkdir(parents=True, exist_ok=True)
            target.write_bytes(data)
            if Path(path).suffix.lower() in (".gltf", ".obj"):
                folder = path.rsplit("/", 1)[0] if "/" in path else ""
                for side, _sha, size in by_dir.get(folder, []):
                    if Path(side).suffix.lower() in SIDE_EXT and size.isdigit() and \
                            int(size) <= max_bytes and _present(gd, side):
                        (work / repo.replace("/", "+") / side).write_bytes(
                            _git(gd, "cat-file", "blob", f"HEAD:{side}", binary=True))
            files.append({"repo": repo, "commit": commit, "path": path, "licence": licence,
                          "bytes": int(sizes[path]), "file": target})
    return files


#: The committed corpus's files of our own (tests/data/corpus/own, written by its make_own.py):
#: one per quirk that no public test folder above shows (issues 13 and 20).
OWN = ("own corpus", "MIT (this project): tests/data/corpus/own, written by its make_own.py")


def collect_own(work: Path, max_bytes: int) -> list[dict]:
    """The committed own files, copied with their side files (glTF buffers) under ``work``."""
    folder = ROOT / "tests" / "data" / "corpus" / "own"
    target = work / "own" / "tests" / "data" / "corpus" / "own"
    shutil.copytree(folder, target, dirs_exist_ok=True)
    commit = subprocess.run(["git", "-C", str(ROOT), "rev-parse", "HEAD"], capture_output=True,
                            text=True).stdout.strip() or "working tree"
    return [{"repo": OWN[0], "commit": commit, "path": f"tests/data/corpus/own/{p.name}",
             "licence": OWN[1], "bytes": p.stat().st_size, "file": p}
            for p in sorted(target.iterdir())
            if p.suffix.lower() in MESH_EXT and p.stat().st_size <= max_bytes]


def _present(gd: Path, path: str) -> bool:
    out = subprocess.run(["git", f"--git-dir={gd}", "cat-file", "-e", f"HEAD:{path}"],
                         capture_output=True)
    return out.returncode == 0


def judge(entry: dict, workers: dict) -> dict:
    from reference_readers import READERS, surface_counts, surface_geometry

    path = entry["file"]
    t = time.perf_counter()
    got = workers["ours"](path)
    seconds = time.perf_counter() - t
    if isinstance(got, tuple):
        ours, geometry, fmt = tuple(got[:2]), (got[2], got[1]), got[3]
    else:
        ours, geometry, fmt = got, None, "-"
    refs = {name: workers[name](path) for name, (_, exts) in READERS.items()
            if path.suffix.lower() in exts}
    surfaces = surface_counts(refs)
    if isinstance(ours, tuple):
        if ours in surfaces:
            verdict = "equal"
        elif geometry in surface_geometry(refs):
            verdict = "equal geometry"
        elif surfaces:
            verdict = "mismatch"
        else:
            verdict = "read, others did not"
    elif str(ours).startswith("error: the reader crashed"):
        verdict = "mismatch"
    else:
        verdict = "refused" if surfaces else "not a surface"
    return {**entry, "ours": ours, "format": fmt, "refs": refs, "verdict": verdict,
            "seconds": seconds}


def _cell(v) -> str:
    if isinstance(v, tuple):
        return f"{v[0]} / {v[1]}" + (f" ({v[2]} pos.)" if len(v) > 2 else "")
    if v is None:
        return "no surface"
    return str(v).replace("|", "\\|")[:90]


def markdown(rows: list[dict], args) -> str:
    counts = Counter(r["verdict"] for r in rows)
    lines = [
        "# Real-world mesh files (issue 13)",
        "",
        "What `load_mesh` makes of the mesh files in the public test folders of mesh libraries,",
        ("against trimesh, meshio, pyvista (VTK) and libigl. Made by `python "
        "bench/corpus_table.py "
        "--markdown docs/real_world_corpus.md`"),
        ("(the module's docstring says how files are chosen and how counts are taken); files up "
        f"to {args.max_bytes // 1_000_000} MB."),
        ("Counts are *vertices / triangles* (after triangulation; for STL the distinct corners), "
        "with the distinct positions of the vertices in use where they matter."),
        "",
        (f"**{len(rows)} files tried: {counts['equal']} read with the counts of a reference "
        f"({counts['equal geometry']} more with its triangles and vertex positions, where the "
        "references split vertices at texture seams), "
        f"{counts['refused']} refused with a reason although a reference read a surface, "
        f"{counts['mismatch']} mismatches; {counts['not a surface']} that no reference read "
        f"as a surface were refused too, {counts['read, others did not']} read that no "
        "reference read.**"),
        "",
        "| source | verdict | count |",
        "|---|---|---|",
    ]
    for (repo, verdict), n in sorted(Counter((r["repo"], r["verdict"]) for r in rows).items()):
        lines.append(f"| {repo} | {verdict} | {n} |")
    lines += ["", "Sources (commit read) and the licence of their test files:", ""]
    for repo, licence in [*SOURCES, OWN]:
        commit = next((r["commit"] for r in rows if r["repo"] == repo), None)
        if repo == OWN[0] and commit:
            lines.append(f"- {repo} at `{commit[:10]}`: {licence}")
            continue
        if commit:
            lines.append(f"- [{repo}](https://github.com/{repo}) at `{commit[:10]}`: {licence}")
    lines += ["", NOTES.strip(), ""]
    lines += ["", "## Every file", "",
              "| file | bytes | verdict | load_mesh | trimesh | meshio | pyvista | libigl |",
              "|---|---|---|---|---|---|---|---|"]
    order = {"mismatch": 0, "refused": 1, "read, others did not": 2, "equal geometry": 3,
             "equal": 4, "not a surface": 5}
    for r in sorted(rows, key=lambda r: (order[r["verdict"]], r["repo"], r["path"])):
        refs = r["refs"]
        lines.append(
            f"| {r['repo'].split('/')[-1]}:`{r['path']}` | {r['bytes']} | {r['verdict']} | "
            f"{_cell(r['ours'])} | {_cell(refs['trimesh']) if 'trimesh' in refs else ''} | "
            f"{_cell(refs['meshio']) if 'meshio' in refs else ''} | "
            f"{_cell(refs['pyvista']) if 'pyvista' in refs else ''} | "
            f"{_cell(refs['libigl']) if 'libigl' in refs else ''} |")
    return "\n".join(lines) + "\n"


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--mirror", type=Path, default=Path("/work/.mirror"))
    ap.add_argument("--work", type=Path, default=None, help="where the files are extracted")
    ap.add_argument("--max-bytes", type=int, default=4_000_000)
    ap.add_argument("--markdown", type=Path, default=None, help="write the table there")
    ap.add_argument("--no-own", action="store_true",
                    help="leave out the committed corpus's own files (tests/data/corpus/own)")
    args = ap.parse_args(argv)
    with tempfile.TemporaryDirectory() as tmp:
        work = args.work or Path(tmp)
        entries = collect(args.mirror, work, args.max_bytes)
        if not args.no_own:
            entries += collect_own(work, args.max_bytes)
        from reference_readers import READERS, Worker

        workers = {name: Worker(name) for name in ["ours", *READERS]}
        rows = []
        for i, e in enumerate(entries, 1):
            rows.append(judge(e, workers))
            r = rows[-1]
            print(f"[{i}/{len(entries)}] {r['verdict']:<22} {r['repo']}:{r['path']}  ours="
                  f"{_cell(r['ours'])}  refs={ {k: _cell(v) for k, v in r['refs'].items()} }",
                  file=sys.stderr, flush=True)
        for w in workers.values():
            w.close()
        text = markdown(rows, args)
    if args.markdown:
        args.markdown.write_text(text)
    else:
        print(text)
    counts = Counter(r["verdict"] for r in rows)
    print(dict(counts), file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())

"""The committed real-world corpus (tests/data/corpus, issue 13): every file loads with the counts
its manifest gives, which are those of every reference reader that reads it as a surface
(trimesh, meshio, pyvista, libigl; tests/reference_readers.py), or is refused with the reason
the manifest names; where the manifest gives a warning, the loader gives it."""
from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from reference_readers import READERS, Worker, positions, surface_counts, surface_geometry

from dep_core.core.errors import MeshError
from dep_core.io.meshes import load_mesh

CORPUS = Path(__file__).resolve().parent / "data" / "corpus"
MANIFEST = json.loads((CORPUS / "manifest.json").read_text())
FILES = MANIFEST["files"]


@pytest.fixture(scope="module")
def workers():
    """Each reference reader in a process of its own (VTK's OBJ reader can crash)."""
    found = {name: Worker(name) for name in READERS}
    yield found
    for w in found.values():
        w.close()


def test_manifest_and_readme_list_every_file():
    on_disk = {str(p.relative_to(CORPUS)) for p in CORPUS.rglob("*") if p.is_file()
               and p.parent != CORPUS and p.parent.name != "LICENSES"}
    listed = {e["file"] for e in FILES} | set(MANIFEST["side_files"])
    assert on_disk == listed
    readme = (CORPUS / "README.md").read_text()
    for e in FILES:
        assert f"`{e['file']}`" in readme and e["licence"]
    total = sum(p.stat().st_size for p in CORPUS.rglob("*") if p.is_file())
    assert total < 2_000_000  # a few hundred KB: small enough to commit


@pytest.mark.parametrize("entry", FILES, ids=[e["file"] for e in FILES])
def test_corpus_file(entry, workers):
    path = CORPUS / entry["file"]
    if "refused" in entry:
        with pytest.raises(MeshError) as err:
            load_mesh(path)
        msg = str(err.value)
        assert msg.startswith(f"{path}: ") and "\n" not in msg
        assert entry["refused"].lower() in msg.lower(), msg
        return
    m = load_mesh(path)
    assert (m.n_vertices, m.n_faces) == (entry["vertices"], entry["faces"]), m.warnings
    if "warns" in entry:  # what the loader leaves out or cannot keep is said
        assert any(entry["warns"] in w for w in m.warnings), m.warnings
    assert m.faces.min() >= 0 and m.faces.max() < m.n_vertices
    assert np.isfinite(m.vertices).all()
    refs = {name: workers[name](path) for name, (_, exts) in READERS.items()
            if path.suffix.lower() in exts}
    surfaces = surface_counts(refs)
    if surfaces:  # whoever reads a surface reads this one (up to vertices split at seams)
        assert (m.n_vertices, m.n_faces) in surfaces or \
            (positions(m.vertices, m.faces), m.n_faces) in surface_geometry(refs), refs


def test_tristrips_decode_to_a_consistently_oriented_closed_surface():
    m = load_mesh(CORPUS / "own" / "tristrips_torus_binary.ply")
    f = m.faces
    directed = {tuple(e) for e in np.concatenate([f[:, [0, 1]], f[:, [1, 2]], f[:, [2, 0]]])}
    assert len(directed) == 3 * len(f)  # no directed edge twice: one orientation
    assert all((b, a) in directed for a, b in directed)  # closed, manifold
    assert m.summary()["boundary_edges"] == 0 and m.n_components == 1
    # every normal points away from the torus' core circle (outward)
    c = m.vertices[f].mean(axis=1)
    n = np.cross(m.vertices[f[:, 1]] - m.vertices[f[:, 0]], m.vertices[f[:, 2]] - m.vertices[f[:, 0]])
    core = c.copy()
    core[:, 2] = 0
    core[:, :2] /= np.linalg.norm(core[:, :2], axis=1, keepdims=True)
    assert (np.einsum("ij,ij->i", n, c - core) > 0).all()


def test_glb_instances_carry_their_transforms():
    m = load_mesh(CORPUS / "own" / "one_mesh_two_instances.glb")
    left, right = m.vertices[:162], m.vertices[162:]
    np.testing.assert_allclose(left.mean(axis=0), [-1.5, 0, 0], atol=1e-6)
    np.testing.assert_allclose(right.mean(axis=0), [1.5, 0, 0], atol=1e-6)
    assert np.ptp(right[:, 0]) == pytest.approx(0.5 * np.ptp(left[:, 0]))
    assert m.n_components == 2 and m.source_info["gltf_mesh_instances"] == 2

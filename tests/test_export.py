"""Export formats (docs/SPEC.md §5): CSV exactly, NPZ and PLY round trips, JSON beside, atomicity."""
from __future__ import annotations

import csv
import json
import os

import numpy as np
import pytest

import dep_core
from dep_core.core.descriptors import DescriptorResult, DescriptorSpec
from dep_core.core.errors import DepError, MeshError, ParameterError
from dep_core.core.mesh import mesh_from_arrays
from dep_core.io import atomic
from dep_core.io.atomic import ExportError, atomic_open, atomic_write
from dep_core.io.export import (
    export_descriptors,
    export_matches,
    export_scalar_map,
    ply_property_names,
    read_descriptor_file,
    sidecar_path,
)

SCALES = (0.01, 0.05, 0.5, 1.0)


def octahedron():
    v = np.array([[1, 0, 0], [-1, 0, 0], [0, 1, 0], [0, -1, 0], [0, 0, 1], [0, 0, -1]], float)
    v = v * np.array([1.0, 2.0 / 3.0, np.pi / 7])  # coordinates with long decimal expansions
    f = [[0, 2, 4], [2, 1, 4], [1, 3, 4], [3, 0, 4], [2, 0, 5], [1, 2, 5], [3, 1, 5], [0, 3, 5]]
    return mesh_from_arrays(v, f, name="octa.off")


def result(mesh, spec=None, seed=0):
    spec = spec or DescriptorSpec(scales=SCALES)
    rng = np.random.default_rng(seed)
    # awkward float64 values: tiny, huge, negative, irrational-looking
    vals = rng.standard_normal((mesh.n_vertices, len(spec.column_names())))
    vals *= 10.0 ** rng.integers(-12, 12, size=vals.shape)
    return DescriptorResult(vals, spec.column_names(), spec, {"geodesics": 0.25})


def no_temporaries(folder):
    return [p for p in os.listdir(folder) if p.endswith(".tmp")] == []


# ---------------------------------------------------------------- CSV

def test_csv_header_and_values_exact(tmp_path):
    mesh = octahedron()
    res = result(mesh)
    out = tmp_path / "a.csv"
    written = export_descriptors(out, mesh, res)
    assert written == [out, tmp_path / "a.json"]
    lines = out.read_text().splitlines()
    assert lines[0] == "vertex,x,y,z,dep_0.01,dep_0.05,dep_0.5,dep_1"
    assert len(lines) == 1 + mesh.n_vertices  # nothing else in the file
    rows = list(csv.reader(lines[1:]))
    assert [int(r[0]) for r in rows] == list(range(mesh.n_vertices))
    table = np.array([[float(x) for x in r[1:]] for r in rows])
    # %.17g round-trips float64 bit for bit
    assert np.array_equal(table[:, :3], mesh.vertices)
    assert np.array_equal(table[:, 3:], res.values)
    assert rows[0][4] == f"{res.values[0, 0]:.17g}"
    assert out.read_bytes().endswith(b"\n") and b"\r" not in out.read_bytes()
    assert no_temporaries(tmp_path)


def test_csv_spectral_column_names(tmp_path):
    mesh = octahedron()
    spec = DescriptorSpec(kind="hks", dim=3, eigs=4)
    export_descriptors(tmp_path / "h.csv", mesh, result(mesh, spec))
    assert (tmp_path / "h.csv").read_text().splitlines()[0] == "vertex,x,y,z,hks_0,hks_1,hks_2"


def test_csv_round_trip_at_faust_size(tmp_path):
    # its speed (~0.1 s here) is timed by bench/bench_compute.py (dep compute to CSV): a timed assertion failed
    # whenever the shared machine was loaded
    rng = np.random.default_rng(1)
    n = 6890
    v = rng.random((n, 3))
    f = np.stack([np.arange(n - 2), np.arange(1, n - 1), np.arange(2, n)], axis=1)
    mesh = mesh_from_arrays(v, f)
    spec = DescriptorSpec(scales=tuple(np.arange(1, 21) / 20))
    res = DescriptorResult(1 + rng.random((n, 20)), spec.column_names(), spec, {})
    export_descriptors(tmp_path / "big.csv", mesh, res)
    back, cols, _ = read_descriptor_file(tmp_path / "big.csv")
    assert np.array_equal(back, res.values) and cols == spec.column_names()


# ---------------------------------------------------------------- JSON beside

def test_json_beside_has_provenance(tmp_path):
    mesh = octahedron()
    res = result(mesh)
    res.proxy_size = 500
    export_descriptors(tmp_path / "a.npz", mesh, res, extra={"command": ["dep", "compute"]})
    meta = json.loads((tmp_path / "a.json").read_text())
    assert meta["file"] == "a.npz" and meta["format"] == "npz"
    assert meta["parameters"] == res.spec.to_dict()
    assert meta["parameters"]["scales"] == list(SCALES)
    assert meta["dep_core_version"] == dep_core.__version__
    assert meta["mesh"] == {"name": "octa.off", "hash": mesh.content_hash(), "vertices": 6,
                            "faces": 8}
    assert meta["proxy_size"] == 500
    assert meta["timings"] == {"geodesics": 0.25}
    assert meta["columns"] == res.columns
    assert meta["extra"] == {"command": ["dep", "compute"]}
    assert meta["created"].endswith("+00:00")


def test_sidecar_replaces_extension():
    assert sidecar_path("d/out.csv") == sidecar_path("d/out.ply")
    assert str(sidecar_path("d/out.v2.csv")) == os.path.join("d", "out.v2.json")


# ---------------------------------------------------------------- NPZ and PLY

def test_npz_round_trip_without_pickle(tmp_path):
    mesh = octahedron()
    res = result(mesh)
    out = tmp_path / "a.npz"
    export_descriptors(out, mesh, res)
    with np.load(out, allow_pickle=False) as z:
        assert np.array_equal(z["values"], res.values) and z["values"].dtype == np.float64
        assert np.array_equal(z["vertices"], mesh.vertices)
        assert np.array_equal(z["faces"], mesh.faces)
        assert z["columns"].dtype.kind == "U" and list(z["columns"]) == res.columns
        assert np.array_equal(z["scales"], SCALES)
        assert json.loads(str(z["spec"])) == res.spec.to_dict()
    values, columns, meta = read_descriptor_file(out)
    assert np.array_equal(values, res.values) and columns == res.columns
    assert meta["mesh"]["hash"] == mesh.content_hash()
    assert np.array_equal(meta["faces"], mesh.faces)
    # the mesh can be rebuilt from the file alone (dep match A.npz B.npz)
    rebuilt = mesh_from_arrays(meta["vertices"], meta["faces"])
    assert rebuilt.content_hash() == mesh.content_hash()


def test_npz_spectral_has_no_scales(tmp_path):
    mesh = octahedron()
    export_descriptors(tmp_path / "w.npz", mesh, result(mesh, DescriptorSpec(kind="wks", dim=2)))
    with np.load(tmp_path / "w.npz", allow_pickle=False) as z:
        assert "scales" not in z.files


def test_ply_round_trip_meshio(tmp_path):
    meshio = pytest.importorskip("meshio")
    mesh = octahedron()
    res = result(mesh)
    out = tmp_path / "a.ply"
    export_descriptors(out, mesh, res)
    assert out.read_bytes().startswith(b"ply\nformat binary_little_endian 1.0\n")
    m = meshio.read(out)
    assert np.array_equal(m.points, mesh.vertices)
    assert m.cells[0].type == "triangle" and np.array_equal(m.cells[0].data, mesh.faces)
    names = ply_property_names(res.columns)
    assert names == ["dep_0p01", "dep_0p05", "dep_0p5", "dep_1"]
    for j, nm in enumerate(names):
        assert np.array_equal(m.point_data[nm], res.values[:, j])


def test_ply_property_names_safe_and_unique():
    assert ply_property_names(["a b", "a_b", "x", "d-1"]) == ["a_b", "a_b_1", "x_1", "dm1"]


# ---------------------------------------------------------------- matches, scalar map

def test_export_matches(tmp_path):
    out = tmp_path / "m.csv"
    dist = np.array([0.1, 1 / 3, 2.5e-300])
    export_matches(out, np.array([0, 1, 2]), np.array([4, 0, 4]), dist, extra={"method": "nn"})
    lines = out.read_text().splitlines()
    assert lines[0] == "source,target,distance"
    assert lines[1:3] == ["0,4,0.10000000000000001", "1,0,0.33333333333333331"]
    back = np.loadtxt(out, delimiter=",", skiprows=1)
    assert np.array_equal(back[:, 2], dist) and np.array_equal(back[:, 1], [4, 0, 4])
    meta = json.loads((tmp_path / "m.json").read_text())
    assert meta["rows"] == 3 and meta["extra"] == {"method": "nn"}


def test_export_matches_rejects_bad_input(tmp_path):
    with pytest.raises(ParameterError):
        export_matches(tmp_path / "m.csv", [0, 1], [0], [0.0, 1.0])
    with pytest.raises(ParameterError):
        export_matches(tmp_path / "m.csv", [0.5], [0], [0.0])
    with pytest.raises(ParameterError, match="json"):
        export_matches(tmp_path / "m.json", [0], [0], [0.0])
    assert os.listdir(tmp_path) == []


def test_export_scalar_map(tmp_path):
    mesh = octahedron()
    vals = np.linspace(0, 1, 6) ** 3
    out = tmp_path / "map.csv"
    export_scalar_map(out, mesh, vals, "dissimilarity")
    lines = out.read_text().splitlines()
    assert lines[0] == "vertex,x,y,z,dissimilarity" and len(lines) == 7
    back = np.loadtxt(out, delimiter=",", skiprows=1)
    assert np.array_equal(back[:, 4], vals) and np.array_equal(back[:, 1:4], mesh.vertices)
    with pytest.raises(ParameterError):
        export_scalar_map(tmp_path / "bad.csv", mesh, vals[:5], "d")
    with pytest.raises(ParameterError):
        export_scalar_map(tmp_path / "bad.csv", mesh, vals, "a,b")


# ---------------------------------------------------------------- errors and atomicity

def test_unknown_extension_lists_formats(tmp_path):
    mesh = octahedron()
    with pytest.raises(ParameterError, match=r"\.csv, \.npz, \.ply"):
        export_descriptors(tmp_path / "a.txt", mesh, result(mesh))
    assert os.listdir(tmp_path) == []


def test_wrong_row_count_rejected(tmp_path):
    mesh = octahedron()
    res = result(mesh)
    res.values = res.values[:4]
    with pytest.raises(ParameterError, match="6 rows"):
        export_descriptors(tmp_path / "a.csv", mesh, res)


def test_failure_mid_write_leaves_nothing(tmp_path):
    target = tmp_path / "out.bin"

    def boom(fh):
        fh.write(b"partial data" * 1000)
        raise RuntimeError("disk on fire")

    with pytest.raises(RuntimeError, match="disk on fire"):
        atomic_write(target, boom)
    assert os.listdir(tmp_path) == []


def test_failure_keeps_previous_file(tmp_path):
    target = tmp_path / "out.txt"
    atomic_write(target, lambda fh: fh.write("old\n"), mode="w")

    def boom(fh):
        fh.write("new, half")
        raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        atomic_write(target, boom, mode="w")
    assert target.read_text() == "old\n"
    assert os.listdir(tmp_path) == ["out.txt"]


def test_oserror_in_writer_becomes_export_error(tmp_path):
    def full(fh):
        raise OSError(28, "No space left on device")

    with pytest.raises(ExportError, match="no space left") as info:
        atomic_write(tmp_path / "x.csv", full)
    assert str(tmp_path / "x.csv") in str(info.value)
    assert isinstance(info.value, DepError)
    assert os.listdir(tmp_path) == []


def test_atomic_open_context_manager(tmp_path):
    target = tmp_path / "c.txt"
    with pytest.raises(ValueError), atomic_open(target) as fh:
        fh.write("half")
        raise ValueError("stop")
    assert os.listdir(tmp_path) == []
    with atomic_open(target) as fh:
        fh.write("whole")
    assert target.read_text() == "whole"
    # the permissions of a plain open(), not mkstemp's 0600
    assert target.stat().st_mode & 0o777 == 0o666 & ~atomic._umask()


def test_missing_folder_is_export_error(tmp_path):
    mesh = octahedron()
    out = tmp_path / "nope" / "a.csv"
    with pytest.raises(ExportError, match="does not exist") as info:
        export_descriptors(out, mesh, result(mesh))
    assert "a.csv" in str(info.value)


def test_file_in_place_of_folder_is_export_error(tmp_path):
    (tmp_path / "blocker").write_text("I am a file")
    with pytest.raises(ExportError, match="not a folder"):
        atomic_write(tmp_path / "blocker" / "a.csv", lambda fh: fh.write(b"x"))


def test_output_is_a_folder(tmp_path):
    (tmp_path / "a.csv").mkdir()
    mesh = octahedron()
    with pytest.raises(ExportError, match="folder"):
        export_descriptors(tmp_path / "a.csv", mesh, result(mesh))
    assert sorted(os.listdir(tmp_path)) == ["a.csv"]  # no JSON without its data file


@pytest.mark.skipif(not hasattr(os, "geteuid") or os.geteuid() == 0,
                    reason="root ignores folder permissions")
def test_read_only_folder_is_export_error(tmp_path):
    ro = tmp_path / "ro"
    ro.mkdir()
    ro.chmod(0o555)
    try:
        with pytest.raises(ExportError, match="permission denied"):
            atomic_write(ro / "a.csv", lambda fh: fh.write(b"x"))
    finally:
        ro.chmod(0o755)


def test_json_failure_removes_data_file(tmp_path):
    """The data file and its JSON are one unit: if the JSON cannot be written, neither stays."""
    mesh = octahedron()
    (tmp_path / "a.json").mkdir()  # the JSON's name is taken by a folder
    with pytest.raises(ExportError, match=r"a\.json"):
        export_descriptors(tmp_path / "a.csv", mesh, result(mesh))
    assert sorted(os.listdir(tmp_path)) == ["a.json"]


# ---------------------------------------------------------------- reading back

def test_read_descriptor_file_errors(tmp_path):
    with pytest.raises(MeshError, match="no such file"):
        read_descriptor_file(tmp_path / "missing.npz")
    bad = tmp_path / "bad.npz"
    bad.write_bytes(b"PK\x03\x04 this is not a zip")
    with pytest.raises(MeshError, match=r"bad\.npz"):
        read_descriptor_file(bad)
    other = tmp_path / "other.npz"
    np.savez(other, something=np.zeros(3))
    with pytest.raises(MeshError, match="not a descriptor file"):
        read_descriptor_file(other)
    csvf = tmp_path / "x.csv"
    csvf.write_text("a,b\n1,2\n")
    with pytest.raises(MeshError, match="vertex,x,y,z"):
        read_descriptor_file(csvf)
    csvf.write_text("vertex,x,y,z,dep_1\n0,0,0,0,abc\n")
    with pytest.raises(MeshError, match=r"x\.csv"):
        read_descriptor_file(csvf)


def test_read_csv_uses_its_own_json_only(tmp_path):
    mesh = octahedron()
    res = result(mesh)
    export_descriptors(tmp_path / "a.csv", mesh, res)
    _, _, meta = read_descriptor_file(tmp_path / "a.csv")
    assert meta["file"] == "a.csv" and np.array_equal(meta["vertices"], mesh.vertices)
    export_descriptors(tmp_path / "a.npz", mesh, res)  # now a.json describes a.npz
    _, cols, meta = read_descriptor_file(tmp_path / "a.csv")
    assert "file" not in meta and cols == res.columns


def test_rename_failure_of_json_removes_committed_data(tmp_path, monkeypatch):
    mesh = octahedron()
    real_replace = os.replace

    def flaky_replace(src, dst):
        if str(dst).endswith(".json"):
            raise OSError(28, "No space left on device")
        return real_replace(src, dst)

    monkeypatch.setattr(atomic.os, "replace", flaky_replace)
    with pytest.raises(ExportError, match=r"a\.json: cannot write: no space left"):
        export_descriptors(tmp_path / "a.csv", mesh, result(mesh))
    assert os.listdir(tmp_path) == []


def test_permission_denied_message(tmp_path, monkeypatch):
    """A read-only folder as seen by a non-root user (simulated: tests may run as root)."""
    def denied(*a, **k):
        raise PermissionError(13, "Permission denied")

    monkeypatch.setattr(atomic.tempfile, "mkstemp", denied)
    mesh = octahedron()
    with pytest.raises(ExportError, match=r"a\.csv: cannot write: permission denied"):
        export_descriptors(tmp_path / "a.csv", mesh, result(mesh))
    assert os.listdir(tmp_path) == []

"""The `dep` command line (docs/SPEC.md §5): outputs, exit codes, one-line errors."""
from __future__ import annotations

import csv
import json
import os
import signal
import subprocess
import sys
import time

import numpy as np
import pytest
from meshgen import icosphere, write_off, write_ply

import dep_core


def run(*args, env=None, cwd=None, timeout=300):
    e = dict(os.environ)
    e.update(env or {})
    return subprocess.run([sys.executable, "-m", "dep_core", *map(str, args)], env=e,
                          cwd=cwd, capture_output=True, text=True, timeout=timeout)


@pytest.fixture()
def cache_env(tmp_path):
    return {"DEP_CACHE_DIR": str(tmp_path / "cache")}


@pytest.fixture(scope="module")
def sphere_file(tmp_path_factory):
    V, F = icosphere(3)
    V = V * (1 + 0.1 * np.sin(3 * V[:, :1]))
    return write_off(tmp_path_factory.mktemp("m") / "bumpy.off", V, F), V, F


def read_csv(path):
    with open(path, newline="") as fh:
        rows = list(csv.reader(fh))
    return rows[0], np.array(rows[1:], dtype=float)


def test_compute_csv_equals_the_library(sphere_file, tmp_path, cache_env):
    path, V, _F = sphere_file
    out = tmp_path / "out.csv"
    r = run("compute", path, "-o", out, env=cache_env)
    assert r.returncode == 0, r.stderr
    header, values = read_csv(out)
    spec = dep_core.DescriptorSpec()
    assert header == ["vertex", "x", "y", "z"] + [f"dep_{s:g}" for s in dep_core.PAPER_SCALES]
    assert header[4] == "dep_0.01" and header[-1] == "dep_1"
    np.testing.assert_array_equal(values[:, 0], np.arange(len(V)))
    np.testing.assert_array_equal(values[:, 1:4], V)  # 17 significant digits: exact
    lib = dep_core.compute_descriptor(dep_core.load_mesh(path), spec).values
    np.testing.assert_allclose(values[:, 4:], lib, rtol=1e-9)  # the same function
    meta = json.loads((tmp_path / "out.json").read_text())
    assert meta["parameters"]["c"] == 0.1 and meta["mesh"]["vertices"] == len(V)


@pytest.mark.parametrize("opts, prefix, width", [
    (["--num-scales", "5"], "dep_0.2", 5), (["--scales", "0.05,1"], "dep_0.05", 2),
    (["--descriptor", "agd", "--scales", "0.5"], "agd_0.5", 1),
    (["--descriptor", "onestep", "--num-scales", "2"], "onestep_0.5", 2),
    (["--descriptor", "d", "--num-scales", "2"], "d_0.5", 2),
    (["--descriptor", "hks", "--dim", "7", "--eigs", "20"], "hks_0", 7),
    (["--descriptor", "wks", "--dim", "6", "--eigs", "20"], "wks_0", 6),
])
def test_compute_options(sphere_file, tmp_path, cache_env, opts, prefix, width):
    out = tmp_path / "o.csv"
    r = run("compute", sphere_file[0], "-o", out, *opts, env=cache_env)
    assert r.returncode == 0, r.stderr
    header, _values = read_csv(out)
    assert header[4] == prefix and len(header) == 4 + width


@pytest.mark.parametrize("kind", ["hks", "wks"])
def test_spectral_defaults_are_the_specs(sphere_file, tmp_path, cache_env, kind):
    """``dep compute --descriptor hks`` without --dim/--eigs computes DescriptorSpec's defaults
    (docs/SPEC.md §2: K = 100 eigenpairs, 100 dimensions), values and provenance."""
    out = tmp_path / "o.npz"
    r = run("compute", sphere_file[0], "-o", out, "--descriptor", kind, env=cache_env)
    assert r.returncode == 0, r.stderr
    spec = dep_core.DescriptorSpec(kind=kind)
    assert (spec.dim, spec.eigs) == (100, 100)
    meta = json.loads((tmp_path / "o.json").read_text())
    assert meta["parameters"] == {"kind": kind, "dim": 100, "eigs": 100, "float64": False}
    lib = dep_core.compute_descriptor(dep_core.load_mesh(sphere_file[0]), spec).values
    with np.load(out) as got:
        assert got["values"].shape == (len(sphere_file[1]), 100)
        np.testing.assert_allclose(got["values"], lib, rtol=1e-9, atol=1e-12)


def test_option_defaults_come_from_the_dataclasses():
    """Each default is written once, in the library's dataclass; the CLI reads it there and
    its help text shows it."""
    import dataclasses

    from dep_core import cli
    from dep_core.batch.run import BatchOptions

    spec = {f.name: f.default for f in dataclasses.fields(dep_core.DescriptorSpec)}
    batch = {f.name: f.default for f in dataclasses.fields(BatchOptions)}
    parser = cli.build_parser()
    args = cli.resolve_defaults(parser.parse_args(["batch", "in", "-o", "out"]))
    assert (args.c, args.geodesic, args.dim, args.eigs) == \
        (spec["c"], spec["geodesic"], spec["dim"], spec["eigs"])
    assert (args.descriptor, args.format, args.retries) == \
        (spec["kind"], batch["fmt"], batch["retries"])
    assert cli._spec_from_args(args) == dep_core.DescriptorSpec()
    args = cli.resolve_defaults(parser.parse_args(["compute", "m.off", "-o", "o.csv",
                                                   "--eigs", "7", "--c", "0.3"]))
    assert (args.eigs, args.c, args.dim) == (7, 0.3, spec["dim"])
    text = run("batch", "--help").stdout.split("options:", 1)[1]
    for option, value in (("--c C", spec["c"]), ("--eigs EIGS", spec["eigs"]),
                          ("--dim DIM", spec["dim"]), ("--retries R", batch["retries"])):
        line = " ".join(text.split(option, 1)[1].split("--", 1)[0].split())
        assert f"(default: {value})" in line, (option, line)
    assert "(default: dijkstra)" in " ".join(text.split())
    assert "default: dep)" in " ".join(text.split())


def test_the_cli_and_the_library_name_the_same_kinds_geodesics_and_formats():
    """The parser keeps its own lists (importing the library's would load numpy before
    parsing); they must stay the library's."""
    from dep_core import cli
    from dep_core.batch import run as batch_run
    from dep_core.core import descriptors, geodesics

    assert cli.KINDS == descriptors.KINDS and cli.GEODESICS == geodesics.METHODS
    assert cli.BATCH_FORMATS == batch_run.FORMATS


def test_npz_and_ply_outputs(sphere_file, tmp_path, cache_env):
    for ext in ("npz", "ply"):
        out = tmp_path / f"o.{ext}"
        assert run("compute", sphere_file[0], "-o", out, "--num-scales", "3",
                   env=cache_env).returncode == 0
        assert out.exists() and (tmp_path / "o.json").exists()
    z = np.load(tmp_path / "o.npz", allow_pickle=False)
    assert z["values"].shape == (len(sphere_file[1]), 3)


def test_float64_and_cache(sphere_file, tmp_path, cache_env):
    a, b = tmp_path / "a.csv", tmp_path / "b.csv"
    assert run("compute", sphere_file[0], "-o", a, "--float64", env=cache_env).returncode == 0
    assert run("compute", sphere_file[0], "-o", b, env=cache_env).returncode == 0
    _, va = read_csv(a)
    _, vb = read_csv(b)
    assert np.quantile(np.abs(va - vb) / np.abs(vb).clip(1e-300), 0.999) < 1e-6
    info = run("cache", "info", env=cache_env)
    assert info.returncode == 0 and "entries: 2" in info.stdout
    # a cached result comes back identical
    c = tmp_path / "c.csv"
    assert run("compute", sphere_file[0], "-o", c, env=cache_env).returncode == 0
    assert c.read_text() == b.read_text()
    assert run("cache", "clear", env=cache_env).returncode == 0
    assert "entries: 0" in run("cache", "info", env=cache_env).stdout


def test_cached_geodesics_are_reused(sphere_file, tmp_path, cache_env):
    a, b = tmp_path / "a.csv", tmp_path / "b.csv"
    assert run("compute", sphere_file[0], "-o", a, "--cache-geodesics",
               env=cache_env).returncode == 0
    assert list((tmp_path / "cache").glob("geodesics-*.npy"))
    r = run("compute", sphere_file[0], "-o", b, "--cache-geodesics", "--descriptor", "agd",
            env=cache_env)
    assert r.returncode == 0
    assert "geodesics" not in json.loads((tmp_path / "b.json").read_text())["timings"]
    _, plain = read_csv(a)
    c = tmp_path / "c.csv"
    assert run("compute", sphere_file[0], "-o", c, "--no-cache", env=cache_env).returncode == 0
    np.testing.assert_array_equal(read_csv(c)[1], plain)


def test_match_recovers_a_permutation(tmp_path, cache_env):
    V, F = icosphere(3)
    rng = np.random.default_rng(5)  # random bumps: no intrinsic symmetry to confuse
    V = V * (1 + 0.15 * np.sin(3 * V[:, :1] + 1) + 0.05 * rng.standard_normal((len(V), 1)))
    perm = np.random.default_rng(0).permutation(len(V))
    a = write_off(tmp_path / "a.off", V, F)
    b = write_ply(tmp_path / "b.ply", V[perm] + [1.0, 2.0, 3.0], np.argsort(perm)[F])
    out = tmp_path / "m.csv"
    r = run("match", a, b, "-o", out, env=cache_env)
    assert r.returncode == 0, r.stderr
    header, m = read_csv(out)
    assert header == ["source", "target", "distance"]
    truth = np.argsort(perm)  # vertex i of A is vertex argsort(perm)[i] of B
    assert (m[:, 1].astype(int) == truth).mean() > 0.98
    assert np.quantile(m[:, 2], 0.98) < 1e-5  # an isometric copy: (near) zero distances
    np.testing.assert_array_equal(m[:, 0], np.arange(len(V)))
    # descriptors computed once can be matched from their .npz files
    da, db = tmp_path / "a.npz", tmp_path / "b.npz"
    assert run("compute", a, "-o", da, env=cache_env).returncode == 0
    assert run("compute", b, "-o", db, env=cache_env).returncode == 0
    out2 = tmp_path / "m2.csv"
    assert run("match", da, db, "-o", out2, env=cache_env).returncode == 0
    assert out2.read_text() == out.read_text()


def test_match_fmap_recovers_a_permutation(tmp_path, cache_env):
    V, F = icosphere(3)
    rng = np.random.default_rng(5)
    V = V * (1 + 0.15 * np.sin(3 * V[:, :1] + 1) + 0.05 * rng.standard_normal((len(V), 1)))
    perm = rng.permutation(len(V))
    a = write_off(tmp_path / "a.off", V, F)
    b = write_ply(tmp_path / "b.ply", V[perm] + 1.0, np.argsort(perm)[F])
    out = tmp_path / "m.csv"
    r = run("match", a, b, "-o", out, "--method", "fmap", env=cache_env)
    assert r.returncode == 0, r.stderr
    header, m = read_csv(out)
    assert header == ["source", "target", "distance"]
    assert (m[:, 1].astype(int) == np.argsort(perm)).mean() > 0.98
    meta = json.loads((tmp_path / "m.json").read_text())["extra"]
    assert meta["method"] == "fmap" and meta["operator"] == "lbo+dep"
    assert meta["descriptors"] == ["wks", "dep"]
    # the orientation decision in the provenance: the winner and its consistency
    assert meta["orientation"]["chosen"] in [c["name"] for c in meta["orientation"]["candidates"]]
    assert meta["orientation"]["consistency"] > 0.95
    # landmarks: pairs a,b kept exactly, listed in the options
    lm = tmp_path / "lm.csv"
    lm.write_text("a,b\n3,0\n# a comment\n10,7\n")
    r = run("match", a, b, "-o", out, "--method", "fmap", "--landmarks", lm, env=cache_env)
    assert r.returncode == 0, r.stderr
    _, m = read_csv(out)
    assert m[3, 1].astype(int) == 0 and m[10, 1].astype(int) == 7
    meta = json.loads((tmp_path / "m.json").read_text())["extra"]
    assert meta["options"]["landmarks"] == [[3, 0], [10, 7]]
    lm.write_text("3,0\n10,99999\n")
    r = run("match", a, b, "-o", tmp_path / "x.csv", "--method", "fmap", "--landmarks", lm,
            env=cache_env)
    assert r.returncode == 2 and "99999" in r.stderr and len(r.stderr.strip().splitlines()) == 1
    assert not (tmp_path / "x.csv").exists()


def test_info(sphere_file, cache_env):
    r = run("info", sphere_file[0], "--json", env=cache_env)
    assert r.returncode == 0
    info = json.loads(r.stdout)
    assert info["vertices"] == len(sphere_file[1]) and info["components"] == 1
    assert info["fits_budget"] is True
    assert run("info", sphere_file[0], env=cache_env).returncode == 0


def test_info_names_the_path_compute_takes_and_its_cost(sphere_file, cache_env):
    """docs/SPEC.md §5.5: exact when N x N fits the budget, else the proxy of K vertices that
    `dep compute` builds, with that path's estimates (not the exact path's)."""
    path, V, _ = sphere_file
    info = json.loads(run("info", path, "--json", env=cache_env).stdout)
    assert info["compute_path"] == "exact" and info["proxy_size"] is None
    assert info["estimated_seconds_dep16"] == info["exact_path_seconds_dep16"]
    assert info["estimated_bytes_dep16"] == info["exact_path_bytes"]
    small = {**cache_env, "DEP_MEMORY_BUDGET": str(dep_core.estimate_bytes(len(V)) // 4)}
    info = json.loads(run("info", path, "--json", env=small).stdout)
    k = dep_core.choose_proxy(len(V), budget=dep_core.estimate_bytes(len(V)) // 4)
    assert info["compute_path"] == "proxy" and info["proxy_size"] == k < len(V)
    assert info["fits_budget"] is False
    assert info["estimated_seconds_dep16"] < info["exact_path_seconds_dep16"]
    assert dep_core.estimate_bytes(k) <= info["estimated_bytes_dep16"] < info["exact_path_bytes"]
    human = run("info", path, env=small).stdout
    assert f"proxy of {k} vertices" in human and "--exact forces it" in human
    # the proxy is the one dep compute announces
    r = run("compute", path, "-o", str(path) + ".csv", "--no-cache", env=small)
    assert r.returncode == 0 and f"proxy of {k} vertices" in r.stderr
    none = run("info", path, "--json", env={**cache_env, "DEP_MEMORY_BUDGET": "10K"})
    info = json.loads(none.stdout)
    assert none.returncode == 0 and info["compute_path"] == "none"
    assert "not even a proxy" in info["compute_path_note"]


def test_help_lists_every_supported_extension():
    for args in (["--help"], ["compute", "--help"], ["info", "--help"]):
        text = run(*args).stdout
        for exts in dep_core.SUPPORTED_FORMATS.values():
            for e in exts:
                assert e in text, (args, e)


def test_version():
    r = run("--version")
    assert r.returncode == 0 and dep_core.__version__ in r.stdout


def _one_line_error(r, *words):
    assert r.returncode == 2, (r.returncode, r.stderr)
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1, r.stderr
    assert "Traceback" not in r.stderr
    for w in words:
        assert w in lines[0], lines[0]


@pytest.mark.parametrize("content, words", [
    (b"", ["empty"]), (b"OFF\n3 1 0\n0 0 0\n1 0 0\n", ["bad.off"]),
    (b"\x00\xff garbage \x13" * 20, ["bad.off"]), (b"OFF\n3 1 0\n0 0 0\n1 0 0\n0 1 0\n3 0 1 7\n",
                                                 ["range"]),
])
def test_bad_mesh_exit_2(tmp_path, cache_env, content, words):
    bad = tmp_path / "bad.off"
    bad.write_bytes(content)
    out = tmp_path / "o.csv"
    _one_line_error(run("compute", bad, "-o", out, env=cache_env), *words)
    assert not out.exists() and not (tmp_path / "o.json").exists()


def test_bad_usage_exit_2(sphere_file, tmp_path, cache_env):
    p = sphere_file[0]
    _one_line_error(run("compute", tmp_path / "missing.off", "-o", tmp_path / "o.csv",
                        env=cache_env), "missing.off")
    _one_line_error(run("compute", p, "-o", tmp_path / "o.txt", env=cache_env), "o.txt")
    _one_line_error(run("compute", p, "-o", tmp_path / "nofolder" / "o.csv", env=cache_env),
                    "does not exist")
    _one_line_error(run("compute", p, "-o", tmp_path / "o.csv", "--scales", "0,2",
                        env=cache_env), "scales")
    _one_line_error(run("compute", p, "-o", tmp_path / "o.csv", "--c", "1.5",
                        env=cache_env), "c must")
    _one_line_error(run("compute", p, "-o", tmp_path / "o.csv", "--scales", "x",
                        env=cache_env), "scales")
    _one_line_error(run("compute", p, env=cache_env), "required")
    _one_line_error(run("frobnicate", env=cache_env), "frobnicate")
    assert not list(tmp_path.glob("o.*")) and not (tmp_path / "m.csv").exists()


def test_memory_budget_exit_2_with_exact(sphere_file, tmp_path, cache_env):
    # above the budget the proxy path is automatic (tests/test_proxy.py); --exact refuses
    env = dict(cache_env, DEP_MEMORY_BUDGET="100K")
    out = tmp_path / "o.csv"
    _one_line_error(run("compute", sphere_file[0], "-o", out, "--exact", env=env), "budget")
    assert not out.exists()


def test_ctrl_c_exits_130_without_partial_file(tmp_path, cache_env):
    V, F = icosphere(5)  # 10242 vertices: long enough to interrupt
    path = write_off(tmp_path / "big.off", V, F)
    out = tmp_path / "big.csv"
    e = dict(os.environ, **cache_env)
    proc = subprocess.Popen([sys.executable, "-m", "dep_core", "compute", str(path), "-o",
                             str(out)], env=e, stderr=subprocess.PIPE, text=True)
    # the cost line comes after the imports and the load, just before the geodesics: a fixed
    # sleep was not enough once the whole run took under 4 s on a quiet machine
    seen = ""
    while "vertices: about" not in seen:
        line = proc.stderr.readline()
        assert line, f"the run ended before its cost line: {seen}"
        seen += line
    time.sleep(0.3)  # into the geodesics
    proc.send_signal(signal.SIGINT)
    _, rest = proc.communicate(timeout=60)
    err = seen + rest
    assert proc.returncode == 130, err
    assert "Traceback" not in err
    assert not out.exists() and not list(tmp_path.glob("big.*json"))
    assert not [p for p in tmp_path.iterdir() if p.name.startswith(".")]  # no temp files


def test_the_cli_path_imports_no_gui(sphere_file, tmp_path, cache_env):
    code = ("import sys, dep_core.cli as c; rc = c.main(['compute', sys.argv[1], '-o', "
            "sys.argv[2]]); bad = [m for m in sys.modules if m.split('.')[0] in "
            "('PySide6', 'pyvista', 'pyvistaqt', 'vtk', 'vtkmodules', 'matplotlib', "
            "'polyscope', 'app')]; print(bad); sys.exit(rc or (3 if bad else 0))")
    r = subprocess.run([sys.executable, "-c", code, str(sphere_file[0]),
                        str(tmp_path / "o.csv")], env=dict(os.environ, **cache_env),
                       capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stdout + r.stderr

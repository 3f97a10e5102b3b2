"""The large-mesh proxy path (issue 6, docs/SPEC.md §5): the proxy mesh, the transfer, the
automatic switch in compute_descriptor and the CLI, cancel."""
from __future__ import annotations

import json
import os
import subprocess
import sys

import numpy as np
import pytest
from meshgen import icosphere, two_components, write_off

import dep_core
from dep_core.core.descriptors import cache_key
from dep_core.core.mesh import mesh_from_arrays
from dep_core.core.proxy import DEFAULT_PROXY_SIZE, build_proxy, carry, choose_proxy
from dep_core.io.cache import DescriptorCache

#: Proxy DEP vs exact DEP on the 2562-vertex bumpy sphere with K = 1000 (see
#: docs/hostile_input.md): per-scale median and maximum relative error, and for the large scales.
MEDIAN_TOL, MAX_TOL, LARGE_SCALE_MAX_TOL = 0.06, 0.15, 0.02


def bumpy(level: int, name: str = "bumpy"):
    V, F = icosphere(level)
    V = V / np.linalg.norm(V, axis=1, keepdims=True)
    r = 1.0 + 0.12 * np.sin(3.0 * V[:, 0]) * np.cos(2.0 * V[:, 1]) + 0.05 * V[:, 2] ** 2
    return mesh_from_arrays(V * r[:, None], F, name=name)


@pytest.fixture(scope="module")
def sphere4():
    return bumpy(4)  # 2562 vertices


@pytest.fixture(scope="module")
def exact4(sphere4):
    return dep_core.compute_descriptor(sphere4)


def _components(mesh) -> int:
    return int(np.unique(mesh.component_labels).size)


def _min_area(mesh) -> float:
    V, F = mesh.vertices, mesh.faces
    return float(np.min(0.5 * np.linalg.norm(np.cross(V[F[:, 1]] - V[F[:, 0]],
                                                      V[F[:, 2]] - V[F[:, 0]]), axis=1)))


# ------------------------------------------------------------------ the proxy mesh

def test_k_at_least_n_is_the_exact_path(sphere4, exact4):
    px = build_proxy(sphere4, sphere4.n_vertices)
    assert px.mesh is sphere4 and px.size == sphere4.n_vertices
    vals = np.random.default_rng(0).normal(size=(sphere4.n_vertices, 3))
    np.testing.assert_array_equal(px.carry(vals), vals)
    for k in (sphere4.n_vertices, 10 * sphere4.n_vertices):
        res = dep_core.compute_descriptor(sphere4, proxy=k)
        assert res.proxy_size is None
        np.testing.assert_array_equal(res.values, exact4.values)


def test_proxy_is_a_valid_well_spread_mesh(sphere4):
    px = build_proxy(sphere4, 600)
    m = px.mesh
    assert m.n_vertices == 600  # closed component: the Euler count hits K exactly
    assert _components(m) == 1 and _min_area(m) > 0
    assert len(np.unique(np.sort(m.faces, axis=1), axis=0)) == m.n_faces
    assert m.areas.sum() == pytest.approx(sphere4.areas.sum(), rel=0.03)
    # well spread: edge lengths within a small ratio of each other (no slivers from qslim)
    e = m.edge_lengths
    assert np.percentile(e, 99) / np.percentile(e, 1) < 4.0
    assert (px.weights >= 0).all() and np.allclose(px.weights.sum(1), 1.0)
    # every original vertex is close to the proxy surface
    assert np.linalg.norm(px.closest - sphere4.vertices, axis=1).max() < 0.6 * e.mean()


def test_one_proxy_component_per_component_and_isolated_vertices():
    V, F = two_components(level=3)  # two icospheres of 642 vertices
    V = np.vstack([V, [[10.0, 0.0, 0.0]]])  # and an isolated vertex
    mesh = mesh_from_arrays(V, F, name="two")
    px = build_proxy(mesh, 300)
    assert _components(px.mesh) == _components(mesh) == 3
    assert abs(px.size - 300) <= 30 and _min_area(px.mesh) > 0
    # each vertex interpolates from its own component only
    lab, plab = mesh.component_labels, px.mesh.component_labels
    for j in range(3):
        assert (plab[px.corners[:, j]] == plab[px.corners[:, 0]]).all()
    assert len(set(zip(lab, plab[px.corners[:, 0]]))) == 3
    iso = len(V) - 1
    assert np.allclose(px.mesh.vertices[px.corners[iso, 0]], V[iso])
    res = dep_core.compute_descriptor(mesh, proxy=300)
    assert np.isfinite(res.values).all() and res.values[iso] == pytest.approx(1.0)


def test_non_manifold_input_falls_back_to_clustering():
    V, F = icosphere(3)
    a, b = F[0, 0], F[0, 1]
    V = np.vstack([V, (V[a] + V[b]) / 2 + 0.3])  # a fin on edge (a, b): three faces there
    F = np.vstack([F, [[a, b, len(V) - 1]]])
    mesh = mesh_from_arrays(V, F, name="fin")
    px = build_proxy(mesh, 150)
    assert 100 <= px.size <= 220 and _min_area(px.mesh) > 0
    assert _components(px.mesh) == 1
    assert np.isfinite(dep_core.compute_descriptor(mesh, proxy=150).values).all()


def test_interpolation_reproduces_a_linear_function_on_the_proxy(sphere4):
    px = build_proxy(sphere4, 400)
    a, b = np.array([0.7, -1.3, 2.1]), 0.4
    f = px.mesh.vertices @ a + b
    np.testing.assert_allclose(px.carry(f), px.closest @ a + b, rtol=0, atol=1e-12)
    f2 = np.stack([f, 2 * f], axis=1)
    np.testing.assert_allclose(carry(px, f2)[:, 1], 2 * (px.closest @ a + b), atol=1e-12)


# ------------------------------------------------------------------ accuracy

def test_proxy_dep_close_to_exact_dep(sphere4, exact4):
    res = dep_core.compute_descriptor(sphere4, proxy=1000)
    assert res.proxy_size == 1000 and res.values.shape == exact4.values.shape
    rel = np.abs(res.values - exact4.values) / np.abs(exact4.values)
    assert np.median(rel, axis=0).max() < MEDIAN_TOL
    assert rel.max() < MAX_TOL
    large = np.asarray(exact4.spec.scales) >= 0.15
    assert rel[:, large].max() < LARGE_SCALE_MAX_TOL
    # at the large scales the proxy keeps the ordering of the vertices (at the small ones this
    # nearly uniform sphere's DEP varies by ~1%, as much as the proxy's error: see the docs)
    for q in np.flatnonzero(np.asarray(exact4.spec.scales) >= 0.55):
        assert np.corrcoef(res.values[:, q], exact4.values[:, q])[0, 1] > 0.75


# ------------------------------------------------------------------ the automatic choice

def test_choose_proxy_follows_the_budget():
    need = dep_core.estimate_bytes(5000)
    assert choose_proxy(5000, budget=need) is None
    assert choose_proxy(5000, budget=need - 1) == min(DEFAULT_PROXY_SIZE, 4999)
    assert choose_proxy(200_000, budget=dep_core.estimate_bytes(8000)) == 8000
    k = choose_proxy(200_000, budget=dep_core.estimate_bytes(3000))
    assert dep_core.estimate_bytes(k) <= dep_core.estimate_bytes(3000) and k > 2000
    assert choose_proxy(200_000, distance_based=False, budget=1) is None  # HKS/WKS are sparse
    assert choose_proxy(5000, proxy=700, budget=1) == 700
    with pytest.raises(dep_core.MemoryBudgetError):
        choose_proxy(5000, exact=True, budget=need - 1)
    with pytest.raises(dep_core.MemoryBudgetError):
        choose_proxy(5000, budget=1000)  # not even the smallest proxy fits


def test_auto_proxy_and_its_cache_entry(sphere4, tmp_path, monkeypatch):
    monkeypatch.setenv("DEP_MEMORY_BUDGET", "12M")  # exact 2562 needs 37.6 MiB
    cache = DescriptorCache(tmp_path / "cache")
    res = dep_core.compute_descriptor(sphere4, proxy="auto", cache=cache)
    k = choose_proxy(sphere4.n_vertices)
    assert res.proxy_size and abs(res.proxy_size - k) <= 2 and not res.from_cache
    assert cache.get(cache_key(sphere4, res.spec, mode=f"proxy-{k}")) is not None
    assert cache.get(cache_key(sphere4, res.spec)) is None  # the exact entry stays empty
    again = dep_core.compute_descriptor(sphere4, proxy="auto", cache=cache)
    assert again.from_cache and again.proxy_size == res.proxy_size
    np.testing.assert_array_equal(again.values, res.values)
    cols = []
    dep_core.compute_descriptor(sphere4, proxy=300, on_column=lambda q, v: cols.append((q, v)))
    assert [q for q, _ in cols] == list(range(16))
    assert all(v.shape == (sphere4.n_vertices,) for _, v in cols)


def test_cancel(sphere4):
    with pytest.raises(dep_core.Cancelled):
        build_proxy(sphere4, 500, cancel=lambda: True)
    calls = []

    def cancel():  # let the proxy be built, then stop in the geodesics / DEP stages
        calls.append(1)
        return len(calls) > 8

    with pytest.raises(dep_core.Cancelled):
        dep_core.compute_descriptor(sphere4, proxy=1500, cancel=cancel)


# ------------------------------------------------------------------ the command line

def run(*args, env=None):
    e = dict(os.environ)
    e.update(env or {})
    return subprocess.run([sys.executable, "-m", "dep_core", *map(str, args)], env=e,
                          capture_output=True, text=True, timeout=300)


@pytest.fixture()
def mesh_file(tmp_path):
    m = bumpy(3)  # 642 vertices: the exact path needs 2.4 MiB
    return write_off(tmp_path / "b3.off", m.vertices, m.faces), m.n_vertices


def test_cli_switches_to_a_proxy_over_the_budget(mesh_file, tmp_path):
    path, n = mesh_file
    env = {"DEP_CACHE_DIR": str(tmp_path / "cache"), "DEP_MEMORY_BUDGET": "1M"}
    out = tmp_path / "o.csv"
    r = run("compute", path, "-o", out, env=env)
    assert r.returncode == 0, r.stderr
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and "warning" in lines[0] and "proxy of" in lines[0], r.stderr
    meta = json.loads(out.with_suffix(".json").read_text())
    k = meta["proxy_size"]
    assert isinstance(k, int) and 100 <= k < n and f"proxy of {k} vertices" in lines[0]
    assert dep_core.estimate_bytes(k) <= 1024**2
    rows = out.read_text().splitlines()
    assert len(rows) == n + 1 and rows[0].startswith("vertex,x,y,z,dep_0.01")


def test_cli_exact_over_the_budget_exits_2(mesh_file, tmp_path):
    path, _ = mesh_file
    env = {"DEP_CACHE_DIR": str(tmp_path / "cache"), "DEP_MEMORY_BUDGET": "1M"}
    out = tmp_path / "o.csv"
    r = run("compute", path, "-o", out, "--exact", env=env)
    assert r.returncode == 2
    assert len(r.stderr.strip().splitlines()) == 1 and "budget" in r.stderr
    assert "Traceback" not in r.stderr and not out.exists()


def test_cli_proxy_k(mesh_file, tmp_path):
    path, n = mesh_file
    env = {"DEP_CACHE_DIR": str(tmp_path / "cache")}
    out = tmp_path / "o.npz"
    r = run("compute", path, "-o", out, "--proxy", "200", env=env)
    assert r.returncode == 0, r.stderr
    meta = json.loads(out.with_suffix(".json").read_text())
    assert meta["proxy_size"] == 200
    with np.load(out, allow_pickle=False) as z:
        assert z["values"].shape == (n, 16) and np.isfinite(z["values"]).all()
    r = run("compute", path, "-o", tmp_path / "e.csv", "--proxy", str(n), env=env)
    assert r.returncode == 0 and json.loads((tmp_path / "e.json").read_text())[
        "proxy_size"] is None
    r = run("compute", path, "-o", tmp_path / "x.csv", "--proxy", "200", "--exact", env=env)
    assert r.returncode == 2 and len(r.stderr.strip().splitlines()) == 1
    r = run("compute", path, "-o", tmp_path / "y.csv", "--proxy", "2", env=env)
    assert r.returncode == 2 and "at least 4" in r.stderr

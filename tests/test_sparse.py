"""The sparse exact path and the hybrid (dep_core/core/sparse.py, paths.py; docs/SPEC.md §5):
balls equal to the dense path's, DEP equal to the dense path and the reference, the path
choice, provenance, the CLI."""
from __future__ import annotations

import json
import subprocess
import sys

import numpy as np
import pytest
from meshgen import human, icosphere, square_grid, two_components, write_off

import dep_core
from dep_core.core import paths
from dep_core.core.dep import PAPER_SCALES, ball_threshold, dep_descriptor, dep_reference
from dep_core.core.diameter import exact_diameter
from dep_core.core.geodesics import geodesic_distances
from dep_core.core.mesh import mesh_from_arrays
from dep_core.core.sparse import build_balls, dep_sparse, sample_balls
from dep_core.io.cache import DescriptorCache

SMALL = (0.01, 0.02, 0.05, 0.1, 0.2)


def bumpy(level: int):
    V, F = icosphere(level)
    r = 1.0 + 0.12 * np.sin(3.0 * V[:, 0]) * np.cos(2.0 * V[:, 1]) + 0.05 * V[:, 2] ** 2
    return mesh_from_arrays(V * r[:, None], F, name="bumpy")


@pytest.fixture(scope="module")
def sphere3():
    return bumpy(3)  # 642 vertices


@pytest.fixture(scope="module")
def g3(sphere3):
    return geodesic_distances(sphere3, float64=True)


def _rows(balls):
    """{vertex: (cols, weights, ends)} from the blocks."""
    out = {}
    for b in balls.blocks:
        for a, i in enumerate(b.rows):
            s = slice(b.indptr[a], b.indptr[a + 1])
            out[int(i)] = (b.cols[s], b.wts[s], b.ends[a])
    return out


@pytest.mark.parametrize("scales", [SMALL, (0.5,)], ids=["small", "half (parts overflow)"])
def test_balls_are_the_float64_balls_of_the_dense_path(sphere3, g3, scales):
    diam = float(g3.max())
    balls = build_balls(sphere3.edge_graph, scales, diam, chunk_seconds=1e-4)
    rows = _rows(balls)
    assert sorted(rows) == list(range(sphere3.n_vertices))
    thr = ball_threshold(np.array(sorted(scales)), diam)
    for i, (cols, wts, ends) in rows.items():
        g = g3[i]
        assert np.all(np.diff(g[cols]) >= 0)  # distance order: each scale is a prefix
        for q, t in enumerate(thr):
            assert set(cols[: ends[q]].tolist()) == set(np.flatnonzero(g <= t).tolist())
        np.testing.assert_allclose(wts, 1.0 - g[cols] / diam, rtol=1e-7)


def test_pairs_at_exactly_the_threshold_are_in():
    """A regular grid has many pairs at exactly δ·diam: inclusive, as the dense reference."""
    m = mesh_from_arrays(*square_grid(9))
    g = geodesic_distances(m, float64=True)
    diam = float(g.max())
    scales = (0.25, 0.5)
    ties = sum(int(np.isclose(g, s * diam, rtol=1e-12, atol=0).sum()) for s in scales)
    assert ties > 0
    v = dep_sparse(build_balls(m.edge_graph, scales, diam), m.areas, scales)
    np.testing.assert_allclose(v, dep_reference(g, m.areas, scales), rtol=1e-6)


def test_dep_equals_the_reference_float32_and_float64(sphere3, g3):
    diam = exact_diameter(sphere3.edge_graph)
    assert diam == float(g3.max())
    ref = dep_reference(g3, sphere3.areas, SMALL)
    v = dep_sparse(build_balls(sphere3.edge_graph, SMALL, diam), sphere3.areas, SMALL)
    np.testing.assert_allclose(v, ref, rtol=1e-6)
    b64 = build_balls(sphere3.edge_graph, SMALL, diam, float64=True)
    np.testing.assert_allclose(dep_sparse(b64, sphere3.areas, SMALL, float64=True), ref,
                               rtol=1e-10)


def test_dep_equals_the_dense_path_with_f0_order_and_repeats(sphere3, g3):
    diam = float(g3.max())
    scales = (0.2, 0.01, 0.05, 0.2)
    f0 = 1.0 + np.cos(sphere3.vertices[:, 0])
    dense = dep_descriptor(g3.astype(np.float32), sphere3.areas, scales, f0=f0, diameter=diam)
    seen = []
    v = dep_sparse(build_balls(sphere3.edge_graph, scales, diam), sphere3.areas, scales, f0=f0,
                   on_column=lambda q, col: seen.append(q))
    np.testing.assert_allclose(v, dense, rtol=1e-6)
    assert sorted(seen) == [0, 1, 2, 3]


def test_several_components():
    m = mesh_from_arrays(*two_components(2, offset=4.0))
    g = geodesic_distances(m, float64=True)
    diam = exact_diameter(m.edge_graph)
    v = dep_sparse(build_balls(m.edge_graph, SMALL, diam), m.areas, SMALL)
    np.testing.assert_allclose(v, dep_reference(g, m.areas, SMALL), rtol=1e-6)


def test_scales_must_be_among_the_balls(sphere3):
    balls = build_balls(sphere3.edge_graph, (0.05,), 3.0)
    with pytest.raises(ValueError, match="not among"):
        dep_sparse(balls, sphere3.areas, (0.1,))


def test_cancel(sphere3):
    with pytest.raises(dep_core.Cancelled):
        build_balls(sphere3.edge_graph, SMALL, 3.0, cancel=lambda: True)


def test_sample_counts_match_the_balls(sphere3, g3):
    diam = float(g3.max())
    s = sample_balls(sphere3.edge_graph, SMALL, diam, sources=sphere3.n_vertices)
    exact = [(g3 <= t).sum(1).mean() for t in ball_threshold(np.array(SMALL), diam)]
    np.testing.assert_allclose(s.mean_counts, exact)
    capped = sample_balls(sphere3.edge_graph, SMALL, diam, max_count=5)
    assert capped.capped[-1] and not capped.capped[0]


# --- the path choice ---------------------------------------------------------------------------

def test_plan_dense_for_dep16_and_sparse_for_small_scales(monkeypatch):
    mesh = mesh_from_arrays(*human(6))  # elongated: its diameter needs few runs
    assert paths.plan_path(mesh, dep_core.DescriptorSpec()).path == "dense"
    small = dep_core.DescriptorSpec(scales=(0.01, 0.02))
    assert paths.plan_path(mesh, small).path == "dense"  # under SPARSE_MIN_VERTICES
    monkeypatch.setattr(paths, "SPARSE_MIN_VERTICES", 0)
    monkeypatch.setattr(paths, "SPARSE_SPEEDUP", 1e6)  # so tiny a mesh is never faster
    plan = paths.plan_path(mesh, small)
    assert plan.path == "sparse" and plan.delta_star == 0.02 and plan.exact == (True, True)
    res = dep_core.compute_descriptor(mesh, small, proxy="auto")
    assert res.path == "sparse" and res.exact_columns.all() and res.proxy_size is None
    np.testing.assert_allclose(res.values, dep_core.compute_descriptor(mesh, small).values,
                               rtol=1e-6)
    # the cost model: when the sparse path is estimated slower, the dense path stays
    monkeypatch.setattr(paths, "SECONDS_PER_PAIR_STEP", 1e3)
    assert paths.plan_path(mesh, small).path == "dense"


def test_hybrid_over_the_budget(monkeypatch, tmp_path):
    mesh = mesh_from_arrays(*human(8))  # 2316 vertices: the dense path needs 30.7 MiB
    monkeypatch.setenv("DEP_MEMORY_BUDGET", "24M")
    spec = dep_core.DescriptorSpec()
    plan = paths.plan_path(mesh, spec)
    assert plan.path == "hybrid"
    assert plan.proxy_size == dep_core.choose_proxy(mesh.n_vertices, budget=24 * 1024**2)
    assert 0.01 <= plan.delta_star < 1.0
    exact = np.array([s <= plan.delta_star for s in spec.scales])
    assert tuple(exact) == plan.exact
    cache = DescriptorCache(tmp_path / "cache")
    res = dep_core.compute_descriptor(mesh, spec, proxy="auto", cache=cache)
    assert res.path == "hybrid" and (res.exact_columns == exact).all()
    assert res.delta_star == plan.delta_star and res.proxy_size is not None
    def no_plan(*a, **k):
        raise AssertionError("the plan was made again")

    monkeypatch.setattr(paths, "plan_path", no_plan)  # the plan comes from the cache too
    again = dep_core.compute_descriptor(mesh, spec, proxy="auto", cache=cache)
    assert again.from_cache and again.path == "hybrid" and (again.exact_columns == exact).all()
    np.testing.assert_array_equal(again.values, res.values)
    monkeypatch.delenv("DEP_MEMORY_BUDGET")
    dense = dep_core.compute_descriptor(mesh, spec)
    np.testing.assert_allclose(res.values[:, exact], dense.values[:, exact], rtol=1e-6)
    rest = dep_core.DescriptorSpec(scales=tuple(np.asarray(spec.scales)[~exact]))
    proxied = dep_core.compute_descriptor(mesh, rest, proxy=plan.proxy_size)
    np.testing.assert_allclose(res.values[:, ~exact], proxied.values, rtol=1e-6)


def test_exact_up_to_forces_the_split(sphere3, monkeypatch):
    spec = dep_core.DescriptorSpec()
    res = dep_core.compute_descriptor(sphere3, spec, exact_up_to=0.05, proxy=300)
    exact = np.array([s <= 0.05 for s in spec.scales])
    assert res.path == "hybrid" and (res.exact_columns == exact).all() and res.delta_star == 0.05
    ref = dep_core.compute_descriptor(sphere3, spec)
    np.testing.assert_allclose(res.values[:, exact], ref.values[:, exact], rtol=1e-6)
    assert res.proxy_size is not None and res.proxy_size < sphere3.n_vertices
    zero = dep_core.compute_descriptor(sphere3, spec, exact_up_to=0.0, proxy=300)
    assert zero.path == "proxy" and not zero.exact_columns.any()
    # a "proxy" as large as the mesh is the mesh: the larger scales are exact too
    whole = dep_core.compute_descriptor(sphere3, spec, exact_up_to=0.05)
    assert whole.exact_columns.all() and whole.proxy_size is None
    np.testing.assert_allclose(whole.values, ref.values, rtol=1e-6)
    with pytest.raises(dep_core.ParameterError, match="Dijkstra"):
        paths.plan_path(sphere3, dep_core.DescriptorSpec(kind="agd"), exact_up_to=0.05)
    monkeypatch.setenv("DEP_MEMORY_BUDGET", "1M")
    with pytest.raises(dep_core.MemoryBudgetError, match="exact-up-to"):
        paths.plan_path(sphere3, spec, exact_up_to=0.5)


def test_a_round_surface_over_the_budget_falls_back_to_the_proxy(sphere3, monkeypatch):
    """Its eccentricities are all alike: the diameter bounds give up and every scale is
    proxied, as before the sparse path."""
    monkeypatch.setenv("DEP_MEMORY_BUDGET", "2M")
    plan = paths.plan_path(sphere3, dep_core.DescriptorSpec())
    assert plan.path == "proxy" and not any(plan.exact)


def test_ablations_over_the_budget_keep_the_proxy(sphere3, monkeypatch):
    monkeypatch.setenv("DEP_MEMORY_BUDGET", "2M")
    plan = paths.plan_path(sphere3, dep_core.DescriptorSpec(kind="onestep"))
    assert plan.path == "proxy" and not any(plan.exact)


# --- the command line --------------------------------------------------------------------------

def _run(*args, env):
    import os

    return subprocess.run([sys.executable, "-m", "dep_core", *args], capture_output=True,
                          text=True, env={**os.environ, **env})


def test_cli_exact_up_to_and_provenance(tmp_path):
    V, F = human(5)
    path = write_off(tmp_path / "h.off", V, F)
    env = {"DEP_CACHE_DIR": str(tmp_path / "cache")}
    out = tmp_path / "h.npz"
    r = _run("compute", str(path), "-o", str(out), "--exact-up-to", "0.05", "--proxy", "200",
             env=env)
    assert r.returncode == 0, r.stderr
    assert "δ <= 0.05 (6 scales) exact at full resolution" in r.stderr
    meta = json.loads(out.with_suffix(".json").read_text())
    assert meta["path"] == "hybrid" and meta["delta_star"] == 0.05
    assert meta["exact_columns"] == [f"dep_{s:g}" for s in PAPER_SCALES[:6]]
    assert meta["proxied_columns"] == [f"dep_{s:g}" for s in PAPER_SCALES[6:]]
    with np.load(out, allow_pickle=False) as z:
        assert z["exact_columns"].tolist() == [True] * 6 + [False] * 10
    bad = _run("compute", str(path), "-o", str(out), "--exact-up-to", "0.05", "--exact",
               env=env)
    assert bad.returncode == 2 and len(bad.stderr.strip().splitlines()) == 1
    worse = _run("compute", str(path), "-o", str(out), "--exact-up-to", "2", env=env)
    assert worse.returncode == 2


def test_cli_info_states_delta_star_and_the_parts(tmp_path):
    path = write_off(tmp_path / "s.off", *human(8))  # 2316 vertices
    r = _run("info", str(path), "--json", env={"DEP_MEMORY_BUDGET": "24M"})
    assert r.returncode == 0, r.stderr
    info = json.loads(r.stdout)
    assert info["compute_path"] == "hybrid" and 0 < info["delta_star"] < 1
    assert set(info["parts"]) == {"sparse", "proxy"}
    assert all(p["seconds"] > 0 and p["bytes"] > 0 for p in info["parts"].values())
    human_text = _run("info", str(path), env={"DEP_MEMORY_BUDGET": "24M"}).stdout
    assert "exact on sparse geodesic balls" in human_text and "sparse about" in human_text

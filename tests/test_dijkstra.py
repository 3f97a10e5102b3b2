"""The bucket queue of all-pairs Dijkstra (Δ-stepping) against the 4-ary heap, bit for bit."""
from __future__ import annotations

import numpy as np
import pytest
import scipy.sparse as sp
from meshgen import bumpy_sphere, square_grid, two_components

from dep_core.core import _dijkstra
from dep_core.core.mesh import mesh_from_arrays


def heap_rows(graph):
    """Every row by the heap alone (the kernel's fallback, the order of the old code)."""
    indptr, indices, weights, n = _dijkstra._csr32(graph)
    out = np.empty((n, n))
    row_max = np.zeros(n)
    _dijkstra._rows(indptr, indices, weights, np.arange(n), out, 0, 1, row_max, 0.0, 0)
    return out, row_max


def bucket_rows(graph, inv_width=None, mask=None):
    indptr, indices, weights, n = _dijkstra._csr32(graph)
    if inv_width is None:
        inv_width, mask = _dijkstra.bucket_width(weights, n)
    assert inv_width > 0
    out = np.empty((n, n))
    row_max = np.zeros(n)
    _dijkstra._rows(indptr, indices, weights, np.arange(n), out, 0, 2, row_max, inv_width,
                    mask)
    return out, row_max


def jittered_sphere():
    v, f = bumpy_sphere(3)
    return mesh_from_arrays(v + np.random.default_rng(0).normal(scale=0.01, size=v.shape), f)


def wide_lengths():
    """A grid with its rows squeezed geometrically: edges from 1e-4 to 1, so many are
    shorter than a bucket and are settled, improved and settled again."""
    v, f = square_grid(24)
    v = v.astype(float)
    v[:, 1] = 10.0 ** (-4 + 4 * (v[:, 1] - v[:, 1].min()) / np.ptp(v[:, 1]))
    return mesh_from_arrays(v, f)


def with_duplicates():
    """Zero-length edges: two copies of some vertices joined by an edge of length 0."""
    g = jittered_sphere().edge_graph.tocoo()
    n = g.shape[0]
    extra = np.arange(0, n, 7)
    rows = np.concatenate([g.row, extra, n + np.arange(extra.size)])
    cols = np.concatenate([g.col, n + np.arange(extra.size), extra])
    data = np.concatenate([g.data, np.zeros(2 * extra.size)])
    m = n + extra.size
    return sp.csr_matrix((data, (rows, cols)), shape=(m, m))


GRAPHS = {"jittered sphere": lambda: jittered_sphere().edge_graph,
          "square grid (many ties)": lambda: mesh_from_arrays(*square_grid(20)).edge_graph,
          "two components": lambda: mesh_from_arrays(*two_components(2)).edge_graph,
          "lengths over four decades": lambda: wide_lengths().edge_graph,
          "zero-length edges": with_duplicates}


@pytest.mark.parametrize("name", sorted(GRAPHS))
def test_buckets_give_the_heaps_distances_bit_for_bit(name):
    graph = GRAPHS[name]()
    ref, ref_max = heap_rows(graph)
    got, got_max = bucket_rows(graph)
    assert np.array_equal(got, ref)  # inf across components included
    assert np.array_equal(got_max, ref_max)


@pytest.mark.parametrize("scale", [0.01, 50.0])
def test_any_bucket_width_gives_the_same_bits(scale):
    """Buckets far narrower than the shortest edge (many empty ones) or wider than the
    longest (everything re-visited inside one bucket): the same distances."""
    graph = jittered_sphere().edge_graph
    w = graph.data
    width = scale * (w.min() if scale < 1 else w.max())
    slots = 1 << int(np.ceil(np.log2(w.max() / width + 4)))
    ref, _ = heap_rows(graph)
    got, _ = bucket_rows(graph, 1.0 / width, slots - 1)
    assert np.array_equal(got, ref)


def test_all_pairs_uses_buckets_and_agrees_with_itself_per_row():
    """All rows by buckets, three (a pick) by the heap: the same bits."""
    graph = wide_lengths().edge_graph
    full, diam = _dijkstra.all_pairs_dijkstra(graph, dtype=np.float64)
    some, _ = _dijkstra.all_pairs_dijkstra(graph, dtype=np.float64, sources=[5, 0, 5])
    assert np.array_equal(some, full[[5, 0, 5]])
    assert graph.shape[0] >= _dijkstra.BUCKET_ROWS
    assert diam == full[np.isfinite(full)].max()
    assert _dijkstra.bucket_width(graph.data, graph.shape[0])[0] > 0


def test_bucket_width_falls_back_to_the_heap():
    assert _dijkstra.bucket_width(np.zeros(4), 3) == (0.0, 0)  # no positive length
    # a path of 2^43 edges of Δ-widths (1e6 a metre): bucket numbers past an int64's range
    assert _dijkstra.bucket_width(np.array([1e-6] * 20 + [1.0]), 2**43) == (0.0, 0)
    assert _dijkstra.bucket_width(np.array([1.0, np.inf, 1e308]), 10) == (0.0, 0)
    inv, mask = _dijkstra.bucket_width(np.array([1.0, 2.0, 3.0, 100.0]), 4)
    assert inv > 0 and (mask + 1) & mask == 0 and (mask + 1) >= 100.0 * inv

"""Ground-truth correspondences between two meshes, and the geodesic error of a prediction.

Three conventions cover the datasets in use (see the ``SOURCE.md`` of each data folder):

``identity``
    vertex i of A corresponds to vertex i of B (FAUST registrations, TOSCA within a class).
``vts``
    two files, one per mesh, of **1-based** vertex indices; line k of A's file and line k of
    B's file are the same point (the BCICP FAUST/TOSCA remeshes). ``*.sym.vts`` files have the
    same format and give the left-right symmetric correspondence.
``map``
    one file, **0-based**: line i is the target (B) vertex of source (A) vertex i; ``-1`` means
    no match (SHREC'16 partial ``.map``, pyFM ``lion2cat``).

Every reader returns two equal-length int64 arrays ``(src_idx, tgt_idx)``: ``src_idx[k]`` on A
corresponds to ``tgt_idx[k]`` on B. The geodesic error follows docs/SPEC.md §8.
"""
from __future__ import annotations

import os
from collections.abc import Sequence

import numpy as np

from ..core.errors import DepError, ParameterError
from ..core.mesh import Mesh

KINDS = ("identity", "vts", "map")


def _read_indices(path: str) -> np.ndarray:
    """Whitespace-separated integers of a text file, as one flat int64 array."""
    if not os.path.isfile(path):
        raise DepError(f"{path}: no such file")
    try:
        with open(path, encoding="ascii", errors="strict") as fh:
            text = fh.read()
    except (OSError, UnicodeDecodeError) as err:
        raise DepError(f"{path}: cannot read the correspondence file ({err})") from None
    tokens = text.split()
    if not tokens:
        raise DepError(f"{path}: the correspondence file is empty")
    try:
        values = np.array([float(t) for t in tokens])
    except ValueError:
        raise DepError(f"{path}: expected integer vertex indices, one per line") from None
    if not np.all(np.isfinite(values)) or np.any(values != np.round(values)):
        raise DepError(f"{path}: expected integer vertex indices, found non-integers")
    return values.astype(np.int64)


def _check_range(idx: np.ndarray, n: int | None, path: str, base: int) -> None:
    if idx.size and idx.min() < 0:
        raise DepError(f"{path}: vertex index {int(idx.min()) + base} is below {base} "
                       f"(this file is read as {base}-based)")
    if n is not None and idx.size and idx.max() >= n:
        raise DepError(f"{path}: vertex index {int(idx.max()) + base} is out of range for a "
                       f"mesh of {n} vertices (read as {base}-based)")


def guess_kind(path_a: str | None, path_b: str | None = None) -> str:
    """The convention a file name suggests: ``.vts`` -> 'vts', no file -> 'identity', else 'map'.

    Examples
    --------
    >>> guess_kind("tr_reg_080.vts", "tr_reg_081.vts"), guess_kind(None), guess_kind("lion2cat")
    ('vts', 'identity', 'map')
    """
    if path_a is None and path_b is None:
        return "identity"
    name = str(path_a if path_a is not None else path_b).lower()
    return "vts" if name.endswith(".vts") else "map"


def load_correspondence(path_a: str | None, path_b: str | None = None,
                        kind: str | None = None, *, n_a: int | None = None,
                        n_b: int | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Read a ground-truth correspondence A -> B as index pairs.

    Parameters
    ----------
    path_a, path_b : str or None
        ``vts``: A's and B's files. ``map``: the map file in ``path_a`` (A -> B; ``path_b`` unused).
        ``identity``: both None.
    kind : {'identity', 'vts', 'map'}, optional
        Default: :func:`guess_kind` from the file names.
    n_a, n_b : int, optional
        Vertex counts of A and B; indices are checked against them (needed for 'identity').

    Returns
    -------
    src_idx, tgt_idx : (K,) int64 arrays, 0-based; ``src_idx[k]`` on A matches ``tgt_idx[k]`` on B.

    Raises
    ------
    DepError
        A missing or malformed file, an index out of range, files of different lengths.

    Examples
    --------
    >>> s, t = load_correspondence(None, None, "identity", n_a=3, n_b=4)
    >>> s.tolist(), t.tolist()
    ([0, 1, 2], [0, 1, 2])
    """
    kind = guess_kind(path_a, path_b) if kind is None else kind
    if kind not in KINDS:
        raise ParameterError(f"unknown correspondence kind {kind!r}; choose one of {KINDS}")
    if kind == "identity":
        if n_a is None or n_b is None:
            raise ParameterError("an identity correspondence needs both vertex counts")
        k = np.arange(min(int(n_a), int(n_b)), dtype=np.int64)
        return k, k.copy()
    if kind == "vts":
        if path_a is None or path_b is None:
            raise ParameterError("a .vts correspondence needs one file for each mesh")
        a = _read_indices(path_a) - 1
        b = _read_indices(path_b) - 1
        _check_range(a, n_a, path_a, 1)
        _check_range(b, n_b, path_b, 1)
        if a.size != b.size:
            raise DepError(f"{path_b}: {b.size} indices, but {path_a} has {a.size}; line k of "
                           "each .vts file must name the same point")
        return a, b
    if path_a is None:
        raise ParameterError("a .map correspondence needs the map file")
    t = _read_indices(path_a)
    if n_a is not None and t.size != n_a:
        raise DepError(f"{path_a}: {t.size} lines, but the source mesh has {n_a} vertices "
                       "(line i must be the target of source vertex i)")
    src = np.arange(t.size, dtype=np.int64)
    keep = t != -1  # -1 marks a source vertex without a match
    src, t = src[keep], t[keep]
    _check_range(t, n_b, path_a, 0)
    return src, t


def correspondence_lookup(src_idx: np.ndarray, tgt_idx: np.ndarray, n: int) -> np.ndarray:
    """A dense ``(n,)`` array: entry i = the target of source vertex i, or -1 if it has none.

    Several targets for one source (e.g. a .vts with repeated lines): the first one wins.

    Examples
    --------
    >>> correspondence_lookup(np.array([0, 2]), np.array([5, 7]), 3).tolist()
    [5, -1, 7]
    """
    out = np.full(int(n), -1, dtype=np.int64)
    src = np.asarray(src_idx, dtype=np.int64)
    tgt = np.asarray(tgt_idx, dtype=np.int64)
    # assign in reverse so the first occurrence is the one that stays
    out[src[::-1]] = tgt[::-1]
    return out


def symmetric_truth_path(path_b: str | None) -> str | None:
    """The left-right symmetric ground truth beside B's ``.vts`` file (``X.vts`` ->
    ``X.sym.vts``, the BCICP datasets' convention), if it exists; else None.

    Examples
    --------
    >>> symmetric_truth_path(None) is None, symmetric_truth_path("/nonexistent/x.vts") is None
    (True, True)
    """
    if not path_b or not str(path_b).endswith(".vts") or str(path_b).endswith(".sym.vts"):
        return None
    sym = str(path_b)[:-4] + ".sym.vts"
    return sym if os.path.isfile(sym) else None


#: A map counts as flipped (left sent to right) when its mean plain error exceeds this (units
#: of sqrt(area), docs/SPEC.md §8.6) and accepting the symmetric ground truth at least halves it.
FLIP_PLAIN = 0.09


def is_map_flipped(mean_plain: float, mean_sym: float | None) -> bool | None:
    """Whether a pair's map is a left-right flip (None: no symmetric ground truth to tell).

    Examples
    --------
    >>> is_map_flipped(0.23, 0.06), is_map_flipped(0.23, 0.2), is_map_flipped(0.02, 0.02), is_map_flipped(0.2, None)
    (True, False, False, None)
    """
    if mean_sym is None or not np.isfinite(mean_sym):
        return None
    return bool(mean_plain > FLIP_PLAIN and mean_sym <= 0.5 * mean_plain)


def geodesic_error(mesh_b: Mesh, predicted: Sequence[int] | np.ndarray,
                   truth: Sequence[int] | np.ndarray,
                   symmetric: Sequence[int] | np.ndarray | None = None) -> np.ndarray:
    """Geodesic error of predicted target vertices, in units of sqrt(area) (docs/SPEC.md §8).

    Parameters
    ----------
    mesh_b : Mesh
        The target mesh.
    predicted, truth : (K,) int arrays
        Predicted and true target vertices of K points.
    symmetric : (K,) int array, optional
        The symmetric ground truth (``.sym.vts``); the error is the smaller of the two.

    Returns
    -------
    (K,) float64: Dijkstra distance on B's edge graph divided by sqrt(Σ Ω of B);
    ``inf`` where prediction and truth lie in different components.

    Examples
    --------
    >>> import dep_core
    >>> m = dep_core.mesh_from_arrays([[0, 0, 0], [1, 0, 0], [0, 1, 0]], [[0, 1, 2]])
    >>> geodesic_error(m, [1], [0]).round(4).tolist()    # 1 / sqrt(0.5)
    [1.4142]
    """
    from scipy.sparse.csgraph import dijkstra

    p = np.asarray(predicted, dtype=np.int64).ravel()
    t = np.asarray(truth, dtype=np.int64).ravel()
    if p.shape != t.shape:
        raise ParameterError(f"predicted ({p.size}) and truth ({t.size}) differ in length")
    n = mesh_b.n_vertices
    for name, arr in (("predicted", p), ("truth", t)):
        if arr.size and (arr.min() < 0 or arr.max() >= n):
            raise ParameterError(f"{name} vertex indices must lie in [0, {n})")
    targets = [t]
    if symmetric is not None:
        s = np.asarray(symmetric, dtype=np.int64).ravel()
        if s.shape != t.shape:
            raise ParameterError("symmetric ground truth must have the length of truth")
        targets.append(s)
    err = np.full(p.size, np.inf)
    if p.size == 0:
        return err
    # one Dijkstra per distinct predicted vertex, shared by every point that predicted it
    # (in chunks so that K x N distances never sit in memory at once)
    uniq, inv = np.unique(p, return_inverse=True)
    graph = mesh_b.edge_graph
    for start in range(0, uniq.size, 256):
        dist = dijkstra(graph, directed=False, indices=uniq[start:start + 256])
        rows = np.nonzero((inv >= start) & (inv < start + 256))[0]
        for tt in targets:
            err[rows] = np.minimum(err[rows], dist[inv[rows] - start, tt[rows]])
    return err / np.sqrt(mesh_b.total_area)


class TruthDistances:
    """Geodesic distances from the true target vertices of a correspondence, for many errors.

    The geodesic error of docs/SPEC.md §8 needs d_B(p, t) for a predicted vertex p and a true
    vertex t (and the symmetric one s). Every prediction of a pair is scored against the same
    true vertices, so Dijkstra is run once, from the distinct true (and symmetric) vertices
    only, and :meth:`errors` then scores any number of predictions (one per descriptor) by
    table look-ups. The graph is undirected, so ``d(t, p) = d(p, t)``.

    Parameters
    ----------
    mesh_b : Mesh
        The target mesh.
    truth : (K,) int array
        True target vertices of the K ground-truth points.
    symmetric : (K,) int array, optional
        Symmetric ground truth (``.sym.vts``); the error is the smaller of the two.
    distances : (N, N) array, optional
        All-pairs Dijkstra distances of ``mesh_b`` that already exist (e.g. those just computed
        for its descriptors); used as they are, nothing is recomputed.
    full_above : float
        When more than this share of B's vertices are true targets and ``distances`` is not
        given, the all-pairs matrix is computed with :func:`dep_core.geodesic_distances` (the
        same Dijkstra, multi-threaded) instead of scipy's one row at a time.

    Examples
    --------
    >>> import dep_core
    >>> m = dep_core.mesh_from_arrays([[0, 0, 0], [1, 0, 0], [0, 1, 0]], [[0, 1, 2]])
    >>> td = TruthDistances(m, [0, 0])
    >>> td.errors([1, 0]).round(4).tolist()             # 1 / sqrt(0.5), then 0
    [1.4142, 0.0]
    """

    def __init__(self, mesh_b: Mesh, truth, symmetric=None,
                 distances: np.ndarray | None = None, full_above: float = 0.5):
        n = mesh_b.n_vertices
        self.truth = np.asarray(truth, dtype=np.int64).ravel()
        self.symmetric = None if symmetric is None else \
            np.asarray(symmetric, dtype=np.int64).ravel()
        if self.symmetric is not None and self.symmetric.shape != self.truth.shape:
            raise ParameterError("symmetric ground truth must have the length of truth")
        for name, arr in (("truth", self.truth), ("symmetric", self.symmetric)):
            if arr is not None and arr.size and (arr.min() < 0 or arr.max() >= n):
                raise ParameterError(f"{name} vertex indices must lie in [0, {n})")
        self.n_vertices = n
        self.scale = 1.0 / np.sqrt(mesh_b.total_area)
        need = self.truth if self.symmetric is None else \
            np.concatenate([self.truth, self.symmetric])
        rows = np.unique(need)
        if distances is not None:
            if distances.shape != (n, n):
                raise ParameterError(f"distances must be ({n}, {n}), got {distances.shape}")
            self.table, self.row_of = distances, np.arange(n)
            self.method = "given"
        elif rows.size > full_above * n:
            from ..core.geodesics import geodesic_distances

            self.table, self.row_of = geodesic_distances(mesh_b), np.arange(n)
            self.method = "all-pairs"
        else:
            from ..core.geodesics import geodesic_rows

            # the rows of the all-pairs matrix, bit for bit: the errors do not depend on
            # whether a caller had that matrix at hand (a cache hit, another process)
            self.table = geodesic_rows(mesh_b, rows)
            self.row_of = np.full(n, -1, dtype=np.int64)
            self.row_of[rows] = np.arange(rows.size)
            self.method = "rows"
        self.rows = rows

    def errors(self, predicted) -> np.ndarray:
        """``(K,)`` geodesic errors of predicted target vertices, in units of sqrt(area of B).

        ``inf`` where prediction and truth lie in different components.
        """
        p = np.asarray(predicted, dtype=np.int64).ravel()
        if p.shape != self.truth.shape:
            raise ParameterError(f"predicted ({p.size}) and truth ({self.truth.size}) differ "
                                 "in length")
        if p.size and (p.min() < 0 or p.max() >= self.n_vertices):
            raise ParameterError(f"predicted vertex indices must lie in [0, {self.n_vertices})")
        err = np.asarray(self.table[self.row_of[self.truth], p], dtype=np.float64)
        if self.symmetric is not None:
            sym = np.asarray(self.table[self.row_of[self.symmetric], p], dtype=np.float64)
            err = np.minimum(err, sym)
        return err * self.scale


def load_symmetric(path_a: str, path_sym_b: str, *, n_a: int | None = None,
                   n_b: int | None = None) -> tuple[np.ndarray, np.ndarray]:
    """The symmetric ground truth A -> B: A's ``.vts`` against B's ``.sym.vts`` (1-based).

    Line k of ``B.sym.vts`` is the left-right mirror image on B of the point on line k of
    ``B.vts``, so it pairs with line k of ``A.vts`` exactly as :func:`load_correspondence`
    pairs two ``.vts`` files.

    Examples
    --------
    >>> import tempfile, os
    >>> d = tempfile.mkdtemp()
    >>> for name, v in (("a.vts", "1\\n2\\n"), ("b.sym.vts", "3\\n1\\n")):
    ...     _ = open(os.path.join(d, name), "w").write(v)
    >>> [x.tolist() for x in load_symmetric(os.path.join(d, "a.vts"), os.path.join(d, "b.sym.vts"))]
    [[0, 1], [2, 0]]
    """
    return load_correspondence(path_a, path_sym_b, "vts", n_a=n_a, n_b=n_b)

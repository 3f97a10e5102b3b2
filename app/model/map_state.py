"""The dense correspondence A → B as the viewer shows it, without Qt.

The map itself is ``dep_core.compute_correspondence``'s :class:`dep_core.Correspondence`
(a functional map from every descriptor kind computed on both meshes, side by side; the
operator policy is ``dep_core``'s, as for ``dep match --method fmap``). Around it:

* :class:`MapInputs`: what a map is computed from (both meshes and the stacked descriptors),
  with the descriptor results used, so the model can tell a map made from data that has since
  changed (a stale map) and drop it;
* :class:`MapResult`: the map with what the views derive from it: the pattern on A, a
  4 x 4 x 4 checkerboard of cells along A's principal axes (64 levels in the current colour
  map), and the same pattern pulled back to B through the map (B's vertex y takes the pattern
  of the A vertex whose image is nearest to y), so a left-right flip or a torn region is
  visible. The per-vertex error on A against a ground truth is the model's
  (:meth:`app.model.ViewerModel.map_error`): it changes with the ground truth.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

import dep_core

#: Checkerboard cells per principal axis.
CELLS = 4


def pattern(vertices: np.ndarray, cells: int = CELLS) -> np.ndarray:
    """Texture-like values in [0, 1]: cell index of a ``cells``³ grid on the principal axes.

    Examples
    --------
    >>> v = np.random.default_rng(0).normal(size=(500, 3)) * [3.0, 2.0, 1.0]
    >>> p = pattern(v)
    >>> bool(p.min() >= 0 and p.max() <= 1), len(np.unique(p)) > 20
    (True, True)
    """
    x = np.asarray(vertices, dtype=np.float64)
    x = x - x.mean(axis=0)
    _, _, vt = np.linalg.svd(x, full_matrices=False)
    u = x @ vt.T
    lo, hi = u.min(axis=0), u.max(axis=0)
    cell = np.clip(((u - lo) / np.where(hi > lo, hi - lo, 1.0) * cells).astype(int), 0,
                   cells - 1)
    # neighbouring cells get distant values (a checkerboard, not a ramp)
    idx = cell[:, 0] + cells * cell[:, 1] + cells * cells * cell[:, 2]
    order = np.random.default_rng(7).permutation(cells ** 3)
    return order[idx] / (cells ** 3 - 1)


def pull_back(values_a: np.ndarray, target_idx: np.ndarray, vertices_b: np.ndarray
              ) -> np.ndarray:
    """Values on B from values on A and a map A → B: B's vertex y takes the value of the A
    vertex whose image is nearest to y (exactly its preimage where it has one).

    Examples
    --------
    >>> vb = np.array([[0.0, 0, 0], [1, 0, 0], [3, 0, 0]])
    >>> pull_back(np.array([10.0, 20.0]), np.array([2, 0]), vb).tolist()
    [20.0, 20.0, 10.0]
    """
    from scipy.spatial import cKDTree

    _, j = cKDTree(vertices_b[np.asarray(target_idx)]).query(vertices_b)
    return np.asarray(values_a)[j]


@dataclass(frozen=True, eq=False)
class MapInputs:
    """What a correspondence is computed from.

    ``desc_a`` / ``desc_b`` are the raw descriptors of ``kinds`` side by side (DEP, HKS, WKS in
    that order, each kind computed on both meshes with the same columns); ``sources`` are the
    ``(result on A, result on B)`` pairs they were stacked from; ``bases`` what the
    descriptor jobs made for the map from their geodesics (the map job reuses them).
    """

    mesh_a: dep_core.Mesh
    mesh_b: dep_core.Mesh
    desc_a: np.ndarray
    desc_b: np.ndarray
    kinds: tuple[str, ...]
    sources: tuple[tuple[dep_core.DescriptorResult, dep_core.DescriptorResult], ...]
    #: Each mesh's :func:`dep_core.correspondence_basis` made by its DEP job, or None.
    bases: tuple = (None, None)

    @property
    def label(self) -> str:
        """'DEP + WKS'."""
        return " + ".join(k.upper() for k in self.kinds)


@dataclass(eq=False)
class MapResult:
    """A computed map A → B and what the views show of it."""

    correspondence: dep_core.Correspondence
    inputs: MapInputs
    #: A's checkerboard pattern (N_A,) and its pull-back to B (N_B,), made on first use.
    _pattern: np.ndarray | None = field(default=None, repr=False)
    _pulled: np.ndarray | None = field(default=None, repr=False)

    @property
    def target(self) -> np.ndarray:
        return self.correspondence.target

    @property
    def distance(self) -> np.ndarray:
        return self.correspondence.distance

    @property
    def kinds(self) -> tuple[str, ...]:
        return self.inputs.kinds

    @property
    def operator(self) -> str:
        return self.correspondence.operator

    @property
    def pattern(self) -> np.ndarray:
        """A's checkerboard pattern."""
        if self._pattern is None:
            self._pattern = pattern(self.inputs.mesh_a.vertices)
        return self._pattern

    @property
    def pulled(self) -> np.ndarray:
        """A's pattern carried to B through the map."""
        if self._pulled is None:
            self._pulled = pull_back(self.pattern, self.target, self.inputs.mesh_b.vertices)
        return self._pulled

    def export_extra(self, paths: dict) -> dict:
        """The JSON sidecar's fields of the map's CSV (``dep match --method fmap``'s)."""
        return {"A": paths.get("A"), "B": paths.get("B"), "method": "fmap",
                "descriptors": list(self.kinds),
                "options": {**self.correspondence.options.to_dict(),
                            "operator": self.operator}}


__all__ = ["CELLS", "MapInputs", "MapResult", "pattern", "pull_back"]

"""The viewer's dense correspondence: a functional map A → B (dep_core.correspondence.fmaps) computed off the
GUI thread, shown by carrying a texture-like pattern from A to B, with the per-vertex geodesic
error when a ground truth is loaded.

* Descriptors: every kind computed on both meshes (DEP, HKS, WKS side by side), so the map uses
  what the user has; ``fmap_match``'s defaults otherwise, as ``dep match --method fmap``: the
  Laplacian and DEP (Š) operators when both meshes fit the exact path (each mesh's geodesics are
  computed in the job, reduced onto its basis and dropped: the viewer keeps no N x N matrix),
  the Laplacian alone when one of them needs a proxy; the orientation term; ZoomOut.
* The pattern on A is a 4 x 4 x 4 checkerboard of cells along A's principal axes (64 levels in
  the current colour map); B shows it pulled through the map (B's vertex y takes the pattern of
  the A vertex whose image is nearest to y), so a left-right flip or a torn region is visible.
* Error: for each source vertex with ground truth, docs/SPEC.md §8's geodesic error on B of its
  image, shown on A (grey where there is no ground truth).
"""
from __future__ import annotations

import sys
import threading
import traceback

import numpy as np
from PySide6.QtCore import QObject, QThread, Signal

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
    vertex whose image is nearest to y (exactly its preimage where it has one)."""
    from scipy.spatial import cKDTree

    _, j = cKDTree(vertices_b[np.asarray(target_idx)]).query(vertices_b)
    return np.asarray(values_a)[j]


def map_error(mesh_b, target_idx: np.ndarray, gt_a_to_b: np.ndarray) -> np.ndarray:
    """Per-vertex error on A (NaN without ground truth) of a map A → B."""
    from dep_core.correspondence.ground_truth import geodesic_error

    err = np.full(len(target_idx), np.nan)
    have = np.flatnonzero(gt_a_to_b >= 0)
    if have.size:
        err[have] = geodesic_error(mesh_b, np.asarray(target_idx)[have], gt_a_to_b[have])
    return err


def stacked_descriptors(session) -> tuple[np.ndarray, np.ndarray, list[str]] | None:
    """All descriptor kinds computed on both meshes, side by side (None if there is none)."""
    parts_a, parts_b, kinds = [], [], []
    for kind in ("dep", "hks", "wks"):
        ra, rb = session.result("A", kind), session.result("B", kind)
        if ra is not None and rb is not None and ra.values.shape[1] == rb.values.shape[1]:
            parts_a.append(ra.values)
            parts_b.append(rb.values)
            kinds.append(kind)
    if not kinds:
        return None
    return np.hstack(parts_a), np.hstack(parts_b), kinds


class CorrespondenceJob(QThread):
    """``dep_core.compute_correspondence`` for the two meshes, on a worker thread."""

    succeeded = Signal(object)   # dict: target, distance, kinds, timings, seconds, options
    failed = Signal(str)
    progress = Signal(float, str)   # fraction of the whole job, stage
    cancelled = Signal()

    def __init__(self, mesh_a, mesh_b, desc_a, desc_b, kinds, parent: QObject | None = None,
                 options: dep_core.CorrespondenceOptions | None = None):
        super().__init__(parent)
        self.mesh_a, self.mesh_b = mesh_a, mesh_b
        self.desc_a, self.desc_b, self.kinds = desc_a, desc_b, kinds
        self.options = options or dep_core.CorrespondenceOptions()
        self.stop_event = threading.Event()

    def run(self) -> None:
        try:
            res = dep_core.compute_correspondence(
                self.mesh_a, self.mesh_b, self.desc_a, self.desc_b, self.options,
                progress=lambda f, stage: self.progress.emit(f, stage),
                cancel=self.stop_event.is_set)
        except dep_core.Cancelled:
            self.cancelled.emit()
        except dep_core.DepError as err:
            self.failed.emit(str(err))
        except MemoryError:
            self.failed.emit("out of memory computing the correspondence")
        except Exception as err:  # a bug: the user still gets a dialog, the log gets the trace
            traceback.print_exc(file=sys.stderr)
            self.failed.emit(f"{type(err).__name__}: {err}")
        else:
            if not self.stop_event.is_set():
                self.succeeded.emit({"target": res.target, "distance": res.distance,
                                     "kinds": self.kinds, "timings": res.timings,
                                     "seconds": res.seconds,
                                     "options": {**res.options.to_dict(),
                                                 "operator": res.operator}})


__all__ = ["CorrespondenceJob", "map_error", "pattern", "pull_back", "stacked_descriptors"]

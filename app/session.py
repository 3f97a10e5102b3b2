"""The viewer's model: two mesh slots, their descriptors, the current scale, pick and display.

Plain Python state plus Qt signals; it never draws. The views read what to show from here and
the window wires user actions to the setters. Everything derived from a pick (the dissimilarity
heatmap, the best match, the geodesic error) is computed here through ``dep_core``'s public API,
so a test can compare the view's scalars with ``dep_core.dissimilarity`` directly.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Optional

import numpy as np
from PySide6.QtCore import QObject, Signal

import dep_core

SLOTS = ("A", "B")
KINDS = ("dep", "hks", "wks")
KIND_LABELS = {"dep": "DEP", "hks": "HKS", "wks": "WKS"}
COLORMAPS = ("viridis", "inferno", "plasma", "coolwarm", "jet", "turbo", "hot_r", "bone")
NORMALIZATIONS = ("default", "none", "zscore", "minmax")


def other(slot: str) -> str:
    """The other slot: ``other('A') == 'B'``."""
    return "B" if slot == "A" else "A"


@dataclass(frozen=True)
class Parameters:
    """What the parameters dialog sets; the defaults are ``dep_core``'s (CSV = ``dep compute``).

    ``scales`` None means the paper's 16 scales; ``num_scales`` > 0 means δ_k = k/Q.
    """

    scales: Optional[tuple[float, ...]] = None
    num_scales: int = 0
    c: float = dep_core.DescriptorSpec().c
    geodesic: str = "dijkstra"
    normalization: str = "default"

    def dep_scales(self) -> tuple[float, ...]:
        if self.num_scales > 0:
            return tuple(dep_core.uniform_scales(self.num_scales))
        if self.scales:
            return tuple(self.scales)
        return tuple(dep_core.PAPER_SCALES)

    def spec(self, kind: str) -> "dep_core.DescriptorSpec":
        """The DescriptorSpec for a descriptor kind (raises ParameterError on bad values)."""
        if kind == "dep":
            return dep_core.DescriptorSpec(kind="dep", scales=self.dep_scales(), c=self.c,
                                           geodesic=self.geodesic)
        return dep_core.DescriptorSpec(kind=kind)


def normalization_for(kind: str, choice: str) -> str:
    """The normalisation actually used for matching (docs/SPEC.md §3)."""
    if choice != "default":
        return choice
    from dep_core.core.matching import default_normalization

    return default_normalization(kind)


class Session(QObject):
    """The state of one viewer window.

    Signals
    -------
    meshChanged(slot), descriptorChanged(slot, kind) (a whole result arrived or was dropped),
    columnAdded(slot, kind, q) (one column of a running computation),
    scaleChanged(index), kindChanged(kind), pickChanged(), displayChanged(),
    groundTruthChanged(), parametersChanged().
    """

    meshChanged = Signal(str)
    descriptorChanged = Signal(str, str)
    columnAdded = Signal(str, str, int)
    scaleChanged = Signal(int)
    kindChanged = Signal(str)
    pickChanged = Signal()
    displayChanged = Signal()
    groundTruthChanged = Signal()
    parametersChanged = Signal()

    def __init__(self, parent: Optional[QObject] = None):
        super().__init__(parent)
        self.meshes: dict[str, Optional[dep_core.Mesh]] = {s: None for s in SLOTS}
        self.paths: dict[str, Optional[str]] = {s: None for s in SLOTS}
        self.results: dict[tuple[str, str], dep_core.DescriptorResult] = {}
        self.partial: dict[tuple[str, str], np.ndarray] = {}
        self.params = Parameters()
        self.kind = "dep"
        self.scale_index = 0
        self.pick: Optional[tuple[str, int]] = None
        self.colormap = "viridis"
        self.shared_range = True
        self.self_dissimilarity = False
        self.ground_truth: Optional[dict[str, np.ndarray]] = None  # slot -> lookup to other
        self.gt_label = ""
        self._norm_cache: dict[tuple, tuple[np.ndarray, np.ndarray]] = {}
        self._dis_cache: dict[str, tuple] = {}  # target -> (desc A, desc B, pick, map)

    # ---------------------------------------------------------------- meshes and results
    def set_mesh(self, slot: str, mesh, path: Optional[str] = None) -> None:
        """Put a mesh in a slot; its old results, the pick and the ground truth go."""
        self.meshes[slot] = mesh
        self.paths[slot] = path
        for key in [k for k in self.results if k[0] == slot]:
            del self.results[key]
        for key in [k for k in self.partial if k[0] == slot]:
            del self.partial[key]
        self._norm_cache.clear()
        self.pick = None
        self.ground_truth = None
        self.gt_label = ""
        self.meshChanged.emit(slot)
        self.pickChanged.emit()
        self.groundTruthChanged.emit()

    def set_parameters(self, params: Parameters) -> None:
        """New parameters: every result they affect is dropped (the window recomputes)."""
        if params == self.params:
            return
        old_scales = self.params.dep_scales()
        self.params = params
        for key in [k for k in self.results if k[1] == "dep"]:
            del self.results[key]
        for key in [k for k in self.partial if k[1] == "dep"]:
            del self.partial[key]
        self._norm_cache.clear()
        if self.kind == "dep" and params.dep_scales() != old_scales:
            self.scale_index = min(self.scale_index, len(params.dep_scales()) - 1)
        self.parametersChanged.emit()
        for slot in SLOTS:
            self.descriptorChanged.emit(slot, "dep")

    def begin_columns(self, slot: str, kind: str, n_columns: int) -> None:
        """A computation started: columns arrive one by one (NaN until then)."""
        mesh = self.meshes[slot]
        if mesh is None:
            return
        self.partial[(slot, kind)] = np.full((mesh.n_vertices, n_columns), np.nan)

    def add_column(self, slot: str, kind: str, q: int, values: np.ndarray) -> None:
        arr = self.partial.get((slot, kind))
        if arr is None or q >= arr.shape[1] or len(values) != arr.shape[0]:
            return
        arr[:, q] = values
        self.columnAdded.emit(slot, kind, int(q))

    def set_result(self, slot: str, kind: str, result) -> None:
        mesh = self.meshes[slot]
        if mesh is None or result.values.shape[0] != mesh.n_vertices:
            return  # a late result for a mesh that was replaced
        self.results[(slot, kind)] = result
        self.partial.pop((slot, kind), None)
        self._norm_cache.clear()
        self.descriptorChanged.emit(slot, kind)

    def result(self, slot: str, kind: Optional[str] = None):
        return self.results.get((slot, kind or self.kind))

    def missing(self, kind: Optional[str] = None) -> list[str]:
        """Slots with a mesh but without a finished result of this kind."""
        kind = kind or self.kind
        return [s for s in SLOTS if self.meshes[s] is not None and (s, kind) not in self.results]

    def values(self, slot: str, kind: Optional[str] = None) -> Optional[np.ndarray]:
        """(N, D) descriptor, complete or partial (NaN columns), or None."""
        kind = kind or self.kind
        res = self.results.get((slot, kind))
        if res is not None:
            return res.values
        return self.partial.get((slot, kind))

    # ---------------------------------------------------------------- scale / kind / display
    def columns(self, kind: Optional[str] = None) -> list[str]:
        kind = kind or self.kind
        for slot in SLOTS:
            res = self.results.get((slot, kind))
            if res is not None:
                return list(res.columns)
        return list(self.params.spec(kind).column_names())

    def scales(self) -> tuple[float, ...]:
        return self.params.dep_scales()

    def n_columns(self) -> int:
        return len(self.columns())

    def scale_label(self, index: Optional[int] = None) -> str:
        """'δ = 0.05' for DEP, 'HKS t #3' style for the spectral descriptors."""
        i = self.scale_index if index is None else index
        if self.kind == "dep":
            return f"δ = {self.scales()[i]:g}"
        what = "t" if self.kind == "hks" else "e"
        return f"{KIND_LABELS[self.kind]} {what} #{i}"

    def set_scale_index(self, index: int) -> None:
        index = int(min(max(index, 0), self.n_columns() - 1))
        if index != self.scale_index:
            self.scale_index = index
            self.scaleChanged.emit(index)

    def set_kind(self, kind: str) -> None:
        if kind not in KINDS:
            raise ValueError(f"unknown descriptor {kind!r}")
        if kind != self.kind:
            self.kind = kind
            self.scale_index = min(self.scale_index, self.n_columns() - 1)
            self.kindChanged.emit(kind)

    def set_colormap(self, name: str) -> None:
        self.colormap = name
        self.displayChanged.emit()

    def set_shared_range(self, shared: bool) -> None:
        self.shared_range = bool(shared)
        self.displayChanged.emit()

    def set_self_dissimilarity(self, on: bool) -> None:
        self.self_dissimilarity = bool(on)
        self.displayChanged.emit()

    # ---------------------------------------------------------------- pick and matching
    def set_pick(self, slot: Optional[str], index: Optional[int] = None) -> None:
        if slot is None:
            self.pick = None
        else:
            mesh = self.meshes[slot]
            if mesh is None or not (0 <= int(index) < mesh.n_vertices):
                raise IndexError(f"vertex {index} is not on mesh {slot}")
            self.pick = (slot, int(index))
        self.pickChanged.emit()

    def normalization(self) -> str:
        return normalization_for(self.kind, self.params.normalization)

    def normalized(self, kind: Optional[str] = None) -> Optional[tuple[np.ndarray, np.ndarray]]:
        """Both descriptors, normalised for matching (docs/SPEC.md §3), once both are complete."""
        kind = kind or self.kind
        ra, rb = self.results.get(("A", kind)), self.results.get(("B", kind))
        if ra is None or rb is None:
            return None
        method = normalization_for(kind, self.params.normalization)
        key = (kind, method)
        if key not in self._norm_cache:
            na, nb = dep_core.normalize_descriptors(ra.values, rb.values, method=method)
            self._norm_cache[key] = (np.asarray(na), np.asarray(nb))
        return self._norm_cache[key]

    def _picked_row(self) -> Optional[tuple[str, np.ndarray, tuple[np.ndarray, np.ndarray]]]:
        if self.pick is None:
            return None
        pair = self.normalized()
        if pair is None:
            return None
        slot, i = self.pick
        desc = pair[0] if slot == "A" else pair[1]
        return slot, desc[i], pair

    def dissimilarity_map(self, target: str) -> Optional[np.ndarray]:
        """Descriptor-space distance from the picked vertex to every vertex of ``target``."""
        picked = self._picked_row()
        if picked is None:
            return None
        _, row, pair = picked
        desc = pair[0] if target == "A" else pair[1]
        # one computation per pick: a click asks for it three times (view, best match, plot);
        # the cache holds the normalised arrays themselves, so a new pair never hits it
        hit = self._dis_cache.get(target)
        if hit is not None and hit[0] is pair[0] and hit[1] is pair[1] and hit[2] == self.pick:
            return hit[3]
        d = np.asarray(dep_core.dissimilarity(row, desc), dtype=np.float64)
        d.flags.writeable = False  # shared by the callers
        self._dis_cache[target] = (pair[0], pair[1], self.pick, d)
        return d

    def best_match(self) -> Optional[tuple[str, int, float]]:
        """(slot, vertex, distance) of the picked vertex's nearest neighbour on the other mesh."""
        if self.pick is None:
            return None
        target = other(self.pick[0])
        d = self.dissimilarity_map(target)
        if d is None:
            return None
        j = int(np.argmin(d))
        return target, j, float(d[j])

    def true_match(self) -> Optional[tuple[str, int]]:
        if self.pick is None or self.ground_truth is None:
            return None
        slot, i = self.pick
        j = int(self.ground_truth[slot][i])
        return (other(slot), j) if j >= 0 else None

    def match_error(self) -> Optional[float]:
        """Geodesic error of the best match, in sqrt(area) units (docs/SPEC.md §8)."""
        best, truth = self.best_match(), self.true_match()
        if best is None or truth is None:
            return None
        from dep_core.correspondence.ground_truth import geodesic_error

        return float(geodesic_error(self.meshes[best[0]], [best[1]], [truth[1]])[0])

    def matches(self) -> Optional[tuple[np.ndarray, np.ndarray, np.ndarray]]:
        """Nearest-neighbour matches A -> B: (source, target, distance)."""
        pair = self.normalized()
        if pair is None:
            return None
        tgt, dist = dep_core.nearest_neighbours(pair[0], pair[1])
        return np.arange(len(tgt)), tgt, dist

    # ---------------------------------------------------------------- ground truth
    def set_ground_truth(self, src: np.ndarray, tgt: np.ndarray, label: str) -> None:
        from dep_core.correspondence.ground_truth import correspondence_lookup

        ma, mb = self.meshes["A"], self.meshes["B"]
        if ma is None or mb is None:
            raise dep_core.DepError("load both meshes before their correspondence")
        self.ground_truth = {"A": correspondence_lookup(src, tgt, ma.n_vertices),
                             "B": correspondence_lookup(tgt, src, mb.n_vertices)}
        self.gt_label = label
        self.groundTruthChanged.emit()
        self.pickChanged.emit()

    def clear_ground_truth(self) -> None:
        self.ground_truth = None
        self.gt_label = ""
        self.groundTruthChanged.emit()
        self.pickChanged.emit()


__all__ = ["Session", "Parameters", "SLOTS", "KINDS", "KIND_LABELS", "COLORMAPS",
           "NORMALIZATIONS", "other", "normalization_for"]

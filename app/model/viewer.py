"""The state of one viewer window, without Qt: :class:`ViewerModel` and its events.

The model holds everything the window shows: the mesh (and its file) in each slot A and B, the
descriptor results and the columns of running computations, the descriptor kind and scale, the
pick, the parameters, the display options, the ground truth and the correspondence. It changes
only through its setters, each of which emits the matching event of :class:`ViewerEvents`
(psygnal; only on a real change). Views and the window subscribe; they never write state.

Everything derived (the dissimilarity map of a pick, its best and true match and the match's
geodesic error, the nearest-neighbour matches, the normalised descriptors, the map's per-vertex
error, and what each view shows) is computed here through ``dep_core``'s public API, so tests
compare it with ``dep_core`` directly (tests/test_model.py).

Stale state is dropped where it arises:

* a new mesh in a slot drops that slot's results and partial columns, the pick, the ground
  truth and the correspondence;
* new parameters that change the DEP descriptor drop every DEP result (the window recomputes)
  and a correspondence made from DEP;
* a result, column or map arriving for inputs that are no longer the model's (a mesh replaced,
  parameters changed while it ran) is ignored.
"""
from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from types import MappingProxyType

import numpy as np
from psygnal import Signal, SignalGroup

import dep_core

from .camera import UP_CHOICES, guess_up
from .camera import view_direction as _view_direction
from .colour import ColourSettings, colour_range, split_note, too_far_apart
from .landmark_list import LandmarksMixin
from .map_state import MapInputs, MapResult
from .params import (
    COLORMAPS,
    KIND_LABELS,
    KINDS,
    SCALE_SYMBOLS,
    SLOTS,
    Parameters,
    check_slot,
    normalization_for,
    other,
    proxied_suffix,
)
from .parts import Memo, Versions


class ViewerEvents(SignalGroup):
    """What changed in a :class:`ViewerModel` (psygnal signals: ``events.pick.connect(f)``).

    ``mesh(slot)``: a mesh was put in ``slot``; its results are gone (``pick``,
    ``ground_truth`` and ``correspondence`` follow when those were dropped too).
    ``descriptor(slot, kind)``: a whole result arrived or was dropped.
    ``column(slot, kind, q)``: column ``q`` of a running computation arrived.
    ``kind(kind)``, ``scale(index)``: the descriptor kind or the scale shown.
    ``pick(pick)``: the picked vertex, ``(slot, index)`` or None.
    ``display()``: colour map, shared range, self-dissimilarity or the map display.
    ``ground_truth()``, ``parameters()``, ``correspondence()``: a new one, or none.
    ``camera()``: the up-axis choice changed (the views are framed anew).
    ``landmarks()``: the list of landmarks changed.
    """

    mesh = Signal(str)
    descriptor = Signal(str, str)
    column = Signal(str, str, int)
    kind = Signal(str)
    scale = Signal(int)
    pick = Signal(object)
    display = Signal()
    ground_truth = Signal()
    parameters = Signal()
    correspondence = Signal()
    camera = Signal()
    landmarks = Signal()


@dataclass(frozen=True)
class Shown:
    """What one view shows: values (None: grey), colour-bar title, range group, range."""

    values: np.ndarray | None
    title: str
    group: str                   # views of one group share the range: 'scalars', ...
    clim: tuple[float, float] | None = None


class ViewerModel(LandmarksMixin):
    """The viewer's state and everything derived from it (see the module docstring).

    Parameters
    ----------
    params : Parameters, optional
        Initial parameters (the window passes the saved ones).

    Examples
    --------
    >>> import dep_core
    >>> m = ViewerModel()
    >>> seen = []
    >>> _ = m.events.mesh.connect(seen.append)
    >>> m.set_mesh("A", dep_core.mesh_from_arrays(*dep_core.icosphere(1)), "a.off")
    >>> seen, m.missing()
    (['A'], ['A'])
    """

    def __init__(self, params: Parameters | None = None):
        self.events = ViewerEvents()
        self._meshes: dict[str, dep_core.Mesh | None] = dict.fromkeys(SLOTS)
        self._paths: dict[str, str | None] = dict.fromkeys(SLOTS)
        self._results: dict[tuple[str, str], dep_core.DescriptorResult] = {}
        #: per slot, the map's basis the follow-up of its DEP job made
        #: (dep_core.correspondence_basis) and the options it was made with
        self._map_bases: dict[str, tuple[object, dep_core.CorrespondenceOptions]] = {}
        self._partial: dict[tuple[str, str], np.ndarray] = {}
        self._params = params or Parameters()
        self._kind = "dep"
        self._scale_index = 0
        self._pick: tuple[str, int] | None = None
        self._colormap = "viridis"
        self._shared_range = True
        self._self_dissimilarity = False
        self._show_map = False
        self._ground_truth: dict[str, np.ndarray] | None = None  # slot -> lookup to other
        self._gt_label = ""
        self._map: MapResult | None = None
        self._up = "auto"
        self._colour = ColourSettings()
        self._scale_by_kind: dict[str, int] = {}
        self._landmarks: list[tuple[str, int]] = []
        self._map_view = "pattern"   # what A shows with the map: 'pattern' or 'error'
        # every part of the state that derived values read carries a version, bumped by the
        # setter that changes it (a column written in place too); derived values are memoised
        # on the versions they read, so no cache is ever cleared by hand or keyed by id()
        self.versions = Versions()
        self._memo = Memo()

    # ================================================================ state (read-only)
    @property
    def meshes(self) -> Mapping[str, dep_core.Mesh | None]:
        return MappingProxyType(self._meshes)

    @property
    def paths(self) -> Mapping[str, str | None]:
        return MappingProxyType(self._paths)

    @property
    def params(self) -> Parameters:
        return self._params

    @property
    def kind(self) -> str:
        return self._kind

    @property
    def scale_index(self) -> int:
        return self._scale_index

    @property
    def pick(self) -> tuple[str, int] | None:
        return self._pick

    @property
    def colormap(self) -> str:
        return self._colormap

    @property
    def shared_range(self) -> bool:
        return self._shared_range

    @property
    def self_dissimilarity(self) -> bool:
        return self._self_dissimilarity

    @property
    def show_map(self) -> bool:
        """Whether the views show the correspondence (only ever True with one)."""
        return self._show_map and self._map is not None

    @property
    def ground_truth(self) -> Mapping[str, np.ndarray] | None:
        """Per slot, each vertex's ground-truth match on the other mesh (-1: none), or None."""
        return None if self._ground_truth is None else MappingProxyType(self._ground_truth)

    @property
    def gt_label(self) -> str:
        return self._gt_label

    @property
    def correspondence(self) -> MapResult | None:
        return self._map

    @property
    def up(self) -> str:
        """The up-axis choice: 'auto' or '+x' … '-z' (:data:`app.model.camera.UP_CHOICES`)."""
        return self._up

    # ================================================================ camera
    def set_up(self, choice: str) -> None:
        """The up axis of both views ('auto': guessed per mesh, :func:`app.model.camera.guess_up`)."""
        if choice not in UP_CHOICES:
            raise ValueError(f"unknown up axis {choice!r}; choose one of "
                             f"{', '.join(UP_CHOICES)}")
        if choice != self._up:
            self._up = choice
            self.events.camera.emit()

    def up_axis(self, slot: str) -> str:
        """The up axis the view of ``slot`` uses: the choice, or the guess for its mesh."""
        mesh = self._meshes[slot]
        if self._up != "auto" or mesh is None:
            return "+y" if self._up == "auto" else self._up
        return self._memo.get(("up", slot), self.versions.of(("mesh", slot)),
                              lambda: guess_up(mesh.vertices, mesh.faces))

    def view_direction(self, slot: str) -> np.ndarray:
        """Where the view of ``slot`` looks from (unit vector from the shape to the eye): one
        direction for both views, taken from A (or B alone), when both use the same up axis;
        otherwise each from its own mesh."""
        up = self.up_axis(slot)
        ref = "A" if self._meshes["A"] is not None else slot
        if self._meshes[ref] is None or self.up_axis(ref) != up:
            ref = slot
        mesh = self._meshes[ref]
        if mesh is None:
            return np.array([0.0, 0.0, 1.0])
        return _view_direction(mesh.vertices, up)

    # ================================================================ meshes and results
    def set_mesh(self, slot: str, mesh: dep_core.Mesh, path: str | None = None) -> None:
        """Put a mesh in a slot; its results, the pick, the ground truth and the map go."""
        check_slot(slot)
        self._meshes[slot] = mesh
        self._paths[slot] = None if path is None else str(path)
        self._map_bases.pop(slot, None)
        for store in (self._results, self._partial):
            for key in [k for k in store if k[0] == slot]:
                del store[key]
        self.versions.bump(("mesh", slot), *(("values", slot, k) for k in KINDS))
        had_pick, had_gt = self._pick is not None, self._ground_truth is not None
        had_map = self._map is not None
        had_lm = any(lm[0] == slot for lm in self._landmarks)
        self._landmarks = [lm for lm in self._landmarks if lm[0] != slot]
        self._pick = None
        self._ground_truth, self._gt_label = None, ""
        self.versions.bump("pick", "ground_truth")
        self._drop_map()
        self.events.mesh.emit(slot)
        if had_pick:
            self.events.pick.emit(None)
        if had_gt:
            self.events.ground_truth.emit()
        if had_map:
            self.events.correspondence.emit()
        if had_lm:
            self.events.landmarks.emit()

    def set_parameters(self, params: Parameters) -> None:
        """New parameters. When they change the DEP descriptor, every DEP result and a map
        made from DEP are dropped (the window recomputes them)."""
        if params == self._params:
            return
        old = self._params
        self._params = params
        self.versions.bump("params")
        dropped = []
        if not params.same_dep(old):
            for store in (self._results, self._partial):
                for key in [k for k in store if k[1] == "dep"]:
                    del store[key]
                    dropped.append(key[0])
                    self.versions.bump(("values", key[0], "dep"))
        clamped = False
        if self._kind == "dep":
            index = min(self._scale_index, len(params.dep_scales()) - 1)
            clamped, self._scale_index = index != self._scale_index, index
        stale_map = self._map is not None and not self.inputs_current(self._map.inputs)
        if stale_map:
            self._drop_map()
        self.events.parameters.emit()
        for slot in SLOTS:
            if slot in dropped:
                self.events.descriptor.emit(slot, "dep")
        if clamped:
            self.events.scale.emit(self._scale_index)
        if stale_map:
            self.events.correspondence.emit()

    def begin_columns(self, slot: str, kind: str, n_columns: int) -> None:
        """A computation starts: its columns arrive one by one (NaN until then). Columns
        already there (of a cancelled run of the same computation) are kept."""
        mesh = self._meshes[slot]
        if mesh is None:
            return
        arr = self._partial.get((slot, kind))
        if arr is None or arr.shape != (mesh.n_vertices, n_columns):
            self._partial[(slot, kind)] = np.full((mesh.n_vertices, n_columns), np.nan)
            self.versions.bump(("values", slot, kind))

    def add_column(self, slot: str, kind: str, q: int, values: np.ndarray,
                   mesh: dep_core.Mesh | None = None) -> None:
        """Column ``q`` of a running computation (for ``mesh``, when given)."""
        if mesh is not None and mesh is not self._meshes[slot]:
            return
        arr = self._partial.get((slot, kind))
        if arr is None or q >= arr.shape[1] or len(values) != arr.shape[0]:
            return
        arr[:, q] = values     # in place: the version says it changed
        self.versions.bump(("values", slot, kind))
        self.events.column.emit(slot, kind, int(q))

    def drop_partial(self, slot: str, kind: str) -> None:
        """A computation failed: its columns go."""
        if self._partial.pop((slot, kind), None) is not None:
            self.versions.bump(("values", slot, kind))
            self.events.descriptor.emit(slot, kind)

    def set_result(self, slot: str, kind: str, result: dep_core.DescriptorResult,
                   mesh: dep_core.Mesh | None = None) -> bool:
        """A finished result; False (and ignored) when it is not for the slot's mesh or the
        current parameters any more."""
        current = self._meshes[slot]
        if current is None or (mesh is not None and mesh is not current) or \
                result.values.shape[0] != current.n_vertices or \
                result.spec != self._params.spec(kind):
            return False
        self._results[(slot, kind)] = result
        self._partial.pop((slot, kind), None)
        self.versions.bump(("values", slot, kind))
        self.events.descriptor.emit(slot, kind)
        self._drop_stale_map()
        return True

    def _drop_stale_map(self) -> None:
        """A map whose descriptors are no longer the model's is cleared (never shown stale)."""
        if self._map is not None and not self.inputs_current(self._map.inputs):
            self._drop_map()
            self.events.correspondence.emit()

    def result(self, slot: str, kind: str | None = None
               ) -> dep_core.DescriptorResult | None:
        return self._results.get((slot, kind or self._kind))

    def has_partial(self, slot: str, kind: str | None = None) -> bool:
        return (slot, kind or self._kind) in self._partial

    def missing(self, kind: str | None = None) -> list[str]:
        """Slots with a mesh but without a finished result of this kind."""
        kind = kind or self._kind
        return [s for s in SLOTS if self._meshes[s] is not None and (s, kind) not in self._results]

    def values(self, slot: str, kind: str | None = None) -> np.ndarray | None:
        """(N, D) descriptor, complete or partial (NaN columns), or None."""
        kind = kind or self._kind
        res = self._results.get((slot, kind))
        if res is not None:
            return res.values
        return self._partial.get((slot, kind))

    # ================================================================ kind and scale
    def columns(self, kind: str | None = None) -> list[str]:
        kind = kind or self._kind
        for slot in SLOTS:
            res = self._results.get((slot, kind))
            if res is not None:
                return list(res.columns)
        return list(self._params.spec(kind).column_names())

    def scales(self) -> tuple[float, ...]:
        return self._params.dep_scales()

    def n_columns(self) -> int:
        return len(self.columns())

    def scale_value(self, slot: str, index: int | None = None) -> float | None:
        """The scale of column ``index`` of ``slot``'s result: δ for DEP, the time t for HKS,
        the energy e (in log λ) for WKS — both depend on the mesh's spectrum (docs/SPEC.md §2);
        None when not known (no result yet, or a cache entry stored without its scales)."""
        i = self._scale_index if index is None else index
        if self._kind == "dep":
            return float(self.scales()[i])
        res = self.result(slot)
        scales = None if res is None else res.scales
        return float(scales[i]) if scales is not None and 0 <= i < len(scales) else None

    def scale_label(self, index: int | None = None, slot: str | None = None) -> str:
        """'δ = 0.05' for DEP; 'HKS t = 0.0123 (3/100)' and 'WKS e = 4.56 (3/100)' for
        the spectral descriptors, with the time or energy of ``slot``'s mesh (default: of
        each mesh computed, 'A / B' when they differ); 'HKS time 3 of 100' while unknown."""
        i = self._scale_index if index is None else index
        if self._kind == "dep":  # "δ = 0.35 (proxy)" for a column interpolated from a proxy
            flags = [getattr(self.result(s), "exact_columns", None) for s in SLOTS]
            return f"δ = {self.scales()[i]:g}" + proxied_suffix(flags, i)
        slots = SLOTS if slot is None else (slot,)
        values = [v for v in (self.scale_value(s, i) for s in slots) if v is not None]
        values = list(dict.fromkeys(f"{v:.3g}" for v in values))     # equal ones once
        kind = KIND_LABELS[self._kind]
        if not values:
            what = "time" if self._kind == "hks" else "energy"
            return f"{kind} {what} {i + 1} of {self.n_columns()}"
        return (f"{kind} {SCALE_SYMBOLS[self._kind]} = {' / '.join(values)} "
                f"({i + 1}/{self.n_columns()})")

    def set_scale_index(self, index: int) -> None:
        index = int(min(max(index, 0), self.n_columns() - 1))
        if index != self._scale_index:
            self._scale_index = index
            self.events.scale.emit(index)

    def set_kind(self, kind: str) -> None:
        """Show another descriptor kind, at the scale last shown for it (first: its first)."""
        if kind not in KINDS:
            raise ValueError(f"unknown descriptor {kind!r}")
        if kind != self._kind:
            self._scale_by_kind[self._kind] = self._scale_index
            self._kind = kind
            self._scale_index = min(self._scale_by_kind.get(kind, 0), self.n_columns() - 1)
            self.events.kind.emit(kind)

    # ================================================================ display options
    def set_colormap(self, name: str) -> None:
        if name not in COLORMAPS:
            raise ValueError(f"unknown colour map {name!r}")
        if name != self._colormap:
            self._colormap = name
            self.events.display.emit()

    def set_shared_range(self, shared: bool) -> None:
        if bool(shared) != self._shared_range:
            self._shared_range = bool(shared)
            self.events.display.emit()

    @property
    def colour(self) -> ColourSettings:
        return self._colour

    def set_colour(self, settings: ColourSettings) -> None:
        """How the colour range is chosen (:mod:`app.model.colour`)."""
        if not isinstance(settings, ColourSettings):
            raise TypeError("set_colour takes a ColourSettings")
        if settings != self._colour:
            self._colour = settings
            self.events.display.emit()

    @property
    def map_view(self) -> str:
        return self._map_view

    def set_map_view(self, what: str) -> None:
        """What A shows with the map: its source 'pattern' or the per-vertex 'error'."""
        if what not in ("pattern", "error"):
            raise ValueError(f"unknown map view {what!r}")
        if what != self._map_view:
            self._map_view = what
            self.events.display.emit()

    def set_self_dissimilarity(self, on: bool) -> None:
        if bool(on) != self._self_dissimilarity:
            self._self_dissimilarity = bool(on)
            self.events.display.emit()

    def set_show_map(self, on: bool) -> None:
        """Show the correspondence instead of the descriptor (only when there is one)."""
        on = bool(on) and self._map is not None
        if on != self._show_map:
            self._show_map = on
            self.events.display.emit()

    # ================================================================ pick and matching
    def set_pick(self, slot: str | None, index: int | None = None) -> None:
        """Pick vertex ``index`` of mesh ``slot`` (None: no pick); IndexError off the mesh."""
        if slot is None:
            pick = None
        else:
            mesh = self._meshes[slot]
            if mesh is None or index is None or not (0 <= int(index) < mesh.n_vertices):
                raise IndexError(f"vertex {index} is not on mesh {slot}")
            pick = (slot, int(index))
        if pick != self._pick:
            self._pick = pick
            self.versions.bump("pick")
            self.events.pick.emit(pick)

    def normalization(self, kind: str | None = None) -> str:
        return normalization_for(kind or self._kind, self._params.normalization)

    def normalized(self, kind: str | None = None) -> tuple[np.ndarray, np.ndarray] | None:
        """Both descriptors, normalised for matching (docs/SPEC.md §3), once both are complete."""
        kind = kind or self._kind
        ra, rb = self._results.get(("A", kind)), self._results.get(("B", kind))
        if ra is None or rb is None:
            return None
        method = self.normalization(kind)

        def compute():
            na, nb = dep_core.normalize_descriptors(ra.values, rb.values, method=method)
            return np.asarray(na), np.asarray(nb)

        return self._memo.get(("normalized", kind), (method, self._values_version(kind)),
                              compute)

    def _values_version(self, kind: str | None = None, slots=SLOTS) -> tuple:
        kind = kind or self._kind
        return self.versions.of(*(("values", s, kind) for s in slots), "_")[:-1]

    def dissimilarity_map(self, target: str) -> np.ndarray | None:
        """Descriptor-space distance from the picked vertex to every vertex of ``target``."""
        if self._pick is None:
            return None
        pair = self.normalized()
        if pair is None:
            return None
        slot, i = self._pick
        row = (pair[0] if slot == "A" else pair[1])[i]
        desc = pair[0] if target == "A" else pair[1]

        def compute():
            d = np.asarray(dep_core.dissimilarity(row, desc), dtype=np.float64)
            d.flags.writeable = False  # shared by the callers
            return d

        # one computation per pick: a click asks for it three times (view, best match, plot)
        key = (self._kind, self.normalization(), self._values_version(), self._pick)
        return self._memo.get(("dissimilarity", target), key, compute)

    def best_match(self) -> tuple[str, int, float] | None:
        """(slot, vertex, distance) of the picked vertex's nearest neighbour on the other mesh."""
        if self._pick is None:
            return None
        target = other(self._pick[0])
        d = self.dissimilarity_map(target)
        if d is None:
            return None
        j = int(np.argmin(d))
        return target, j, float(d[j])

    def true_match(self) -> tuple[str, int] | None:
        """(slot, vertex) of the picked vertex's ground-truth match, or None."""
        if self._pick is None or self._ground_truth is None:
            return None
        slot, i = self._pick
        j = int(self._ground_truth[slot][i])
        return (other(slot), j) if j >= 0 else None

    def match_error(self) -> float | None:
        """Geodesic error of the best match, in sqrt(area) units (docs/SPEC.md §8)."""
        best, truth = self.best_match(), self.true_match()
        if best is None or truth is None:
            return None
        mesh = self._meshes[best[0]]
        # a Dijkstra run on the mesh: once per (best, truth) pair, not at every status line
        return self._memo.get("match_error", (best[:2], truth, self.versions.of(
            ("mesh", best[0]))), lambda: float(dep_core.geodesic_error(
                mesh, [best[1]], [truth[1]])[0]))

    def matches(self) -> tuple[np.ndarray, np.ndarray, np.ndarray] | None:
        """Nearest-neighbour matches A -> B in descriptor space: (source, target, distance)."""
        pair = self.normalized()
        if pair is None:
            return None
        tgt, dist = dep_core.nearest_neighbours(pair[0], pair[1])
        return np.arange(len(tgt)), tgt, dist

    # ================================================================ ground truth
    def set_ground_truth(self, src: np.ndarray, tgt: np.ndarray, label: str,
                         sym: np.ndarray | None = None) -> None:
        """Vertex ``src[k]`` of A corresponds to vertex ``tgt[k]`` of B (DepError without both
        meshes); ``sym[k]``, if given, is the left-right symmetric truth of ``src[k]`` (a
        ``.sym.vts``), accepted by :meth:`map_errors`."""
        ma, mb = self._meshes["A"], self._meshes["B"]
        if ma is None or mb is None:
            raise dep_core.DepError("load both meshes before their correspondence")
        self._ground_truth = {"A": dep_core.correspondence_lookup(src, tgt, ma.n_vertices),
                              "B": dep_core.correspondence_lookup(tgt, src, mb.n_vertices)}
        if sym is not None:
            self._ground_truth["A sym"] = dep_core.correspondence_lookup(src, sym, ma.n_vertices)
        self._gt_label = str(label)
        self.versions.bump("ground_truth")
        self.events.ground_truth.emit()

    def clear_ground_truth(self) -> None:
        if self._ground_truth is not None:
            self._ground_truth, self._gt_label = None, ""
            self.versions.bump("ground_truth")
            self.events.ground_truth.emit()

    # ================================================================ correspondence
    def correspondence_inputs(self, options: dep_core.CorrespondenceOptions | None = None
                              ) -> MapInputs | None:
        """Both meshes and every descriptor kind computed on both, side by side (None if
        none), with the kept bases that serve ``options`` (:meth:`map_basis`)."""
        ma, mb = self._meshes["A"], self._meshes["B"]
        if ma is None or mb is None:
            return None
        kinds, sources = self._map_kinds()
        if not kinds:
            return None
        bases = tuple(self.map_basis(s, options) for s in SLOTS)
        return MapInputs(ma, mb, np.hstack([ra.values for ra, _ in sources]),
                         np.hstack([rb.values for _, rb in sources]), tuple(kinds),
                         tuple(sources), bases)

    def set_map_basis(self, slot: str, basis, options: dep_core.CorrespondenceOptions) -> bool:
        """The map's basis of the slot's mesh (:func:`dep_core.correspondence_basis` under
        ``options``), made by the follow-up of its DEP job from the geodesics it computed; the
        next map reuses it (until the mesh is replaced). False (and ignored) when it is not
        the slot's mesh's."""
        if getattr(basis, "mesh", None) is not self._meshes[slot]:
            return False
        self._map_bases[slot] = (basis, options)
        return True

    def map_basis(self, slot: str, options: dep_core.CorrespondenceOptions | None = None):
        """The slot's kept basis if it is its current mesh's and was made from the geodesics
        ``options`` ask for (else None). ``dep_core.compute_correspondence`` checks the rest
        itself (the sizes, the operators, δ and c), and ignores a basis that does not serve."""
        basis, made = self._map_bases.get(slot, (None, None))
        if getattr(basis, "mesh", None) is not self._meshes[slot]:
            return None
        if options is not None and (made.geodesic, made.float64) != (options.geodesic,
                                                                    options.float64):
            return None
        return basis

    def can_compute_correspondence(self) -> bool:
        """Whether :meth:`correspondence_inputs` has something (without stacking anything)."""
        return self._meshes["A"] is not None and self._meshes["B"] is not None and \
            bool(self._map_kinds()[0])

    def _map_kinds(self) -> tuple[list[str], list[tuple]]:
        kinds, sources = [], []
        for kind in KINDS:
            ra, rb = self._results.get(("A", kind)), self._results.get(("B", kind))
            if ra is not None and rb is not None and ra.values.shape[1] == rb.values.shape[1]:
                kinds.append(kind)
                sources.append((ra, rb))
        return kinds, sources

    def set_correspondence(self, inputs: MapInputs,
                           correspondence: dep_core.Correspondence, error=None,
                           truth_version: int | None = None) -> bool:
        """A computed map; False (and ignored) when its inputs are no longer the model's.
        ``error``: its per-vertex error, computed with the ground truth of version
        ``truth_version`` (kept only if that is still the model's)."""
        if not self.inputs_current(inputs):
            return False
        self._map = MapResult(correspondence, inputs)
        self.versions.bump("map")
        if error is not None and truth_version == self.versions.of("ground_truth"):
            self._memo.put("map_error", self.versions.of("map", "ground_truth"), error)
        self.events.correspondence.emit()
        return True

    def clear_correspondence(self) -> None:
        if self._map is not None:
            self._drop_map()
            self.events.correspondence.emit()

    def _drop_map(self) -> None:
        self._map = None
        self._show_map = False
        self.versions.bump("map")

    def inputs_current(self, inputs: MapInputs) -> bool:
        """Whether ``inputs`` are still the model's meshes and descriptor results."""
        if inputs.mesh_a is not self._meshes["A"] or inputs.mesh_b is not self._meshes["B"]:
            return False
        return all(self._results.get(("A", k)) is ra and self._results.get(("B", k)) is rb
                   for k, (ra, rb) in zip(inputs.kinds, inputs.sources))

    def map_error(self) -> np.ndarray | None:
        """Per-vertex geodesic error on A of the map (NaN without ground truth), or None."""
        if self._map is None or self._ground_truth is None:
            return None
        mp, mesh_b, truth = self._map, self._meshes["B"], self._ground_truth["A"]
        return self._memo.get("map_error", self.versions.of("map", "ground_truth"),
                              lambda: mp.correspondence.errors(mesh_b, truth))

    # ================================================================ what the views show
    def shown(self, slot: str) -> Shown:
        """What the view of ``slot`` shows: the map, the pick's dissimilarity, or the current
        descriptor column (the range is left to :meth:`displayed`)."""
        if self.show_map:
            if slot == "A":
                err = self.map_error() if self._map_view == "error" else None
                if err is not None:
                    return Shown(err, "map error\n(/sqrt area)", "map-error")
                return Shown(self._map.pattern, "pattern\non A", "scalars")
            return Shown(self._map.pulled, "pattern\nfrom A", "scalars")
        pick = self._pick
        if pick is not None and (pick[0] != slot or self._self_dissimilarity):
            d = self.dissimilarity_map(slot)
            if d is not None:
                return Shown(d, f"distance to\n{pick[0]}:{pick[1]}", "dissimilarity")
        vals = self.values(slot)
        if vals is None or self._scale_index >= vals.shape[1]:
            return Shown(None, "", "scalars")
        if self._kind == "dep":
            title = f"DEP\nscale {self.scales()[self._scale_index]:g}"  # VTK fonts lack δ
        else:
            value = self.scale_value(slot)             # the bar is narrow: no "(3/100)"
            title = f"{KIND_LABELS[self._kind]}\n" + (
                f"{SCALE_SYMBOLS[self._kind]} = {value:.3g}" if value is not None
                else self.scale_label(slot=slot).split(" ", 1)[1])
        return Shown(vals[:, self._scale_index], title, "scalars")

    def displayed(self) -> dict[str, Shown]:
        """:meth:`shown` for every slot with a mesh, with its colour range (:attr:`colour`):
        shared by the views of one group when the range is shared; over every scale of the
        descriptor when the range is locked."""
        shown = {slot: self.shown(slot) for slot in SLOTS if self._meshes[slot] is not None}
        split = self.range_split(shown)
        out = {}
        for slot, sh in shown.items():
            slots = [s for s, o in shown.items() if o.group == sh.group and o.values is not None]
            if not (self._shared_range and sh.values is not None and len(slots) > 1) or \
                    sh.group in split:
                slots = [slot]
            out[slot] = Shown(sh.values, sh.title, sh.group,
                              self._range(tuple(slots), shown, sh.group))
        return out

    def range_split(self, shown: dict[str, Shown] | None = None) -> dict[str, dict]:
        """The range groups whose shared range is given up (:func:`~app.model.colour.too_far_apart`):
        group -> {slot: own range}. Empty with per-mesh ranges, a manual range or the map."""
        if not self._shared_range or self.show_map or self._colour.mode == "manual":
            return {}
        shown = {s: self.shown(s) for s in SLOTS if self._meshes[s] is not None} \
            if shown is None else shown
        out = {}
        for group in {sh.group for sh in shown.values()}:
            slots = [s for s, sh in shown.items() if sh.group == group and sh.values is not None]
            if len(slots) < 2:
                continue
            locked = self._colour.lock and group == "scalars"
            own = {s: colour_range(self.values(s) if locked else shown[s].values, self._colour)
                   for s in slots}
            if too_far_apart(own.values(), self._colour.log):
                out[group] = own
        return out

    def range_note(self) -> str:
        """A line for the window when a shared range was split (empty otherwise)."""
        return "; ".join(split_note(own) for own in self.range_split().values())

    def _range(self, slots: tuple[str, ...], shown: dict[str, Shown], group: str):
        settings = self._colour
        if self.show_map and group == "scalars":   # the checkerboard: its own two values
            arrays = [shown[s].values for s in slots if shown[s].values is not None]
            return finite_range(np.concatenate(arrays)) if arrays else None
        locked = settings.lock and group == "scalars"
        if locked:
            arrays = [self.values(s) for s in slots]
        else:
            arrays = [shown[s].values for s in slots]
        arrays = [a for a in arrays if a is not None]
        if not arrays:
            return colour_range(None, settings) if settings.mode == "manual" else None
        if settings.mode == "minmax" and not settings.log and not locked:
            return finite_range(arrays[0] if len(arrays) == 1 else np.concatenate(arrays))
        if not locked:   # one column: cheap enough to take at every step
            return colour_range(arrays[0] if len(arrays) == 1 else np.concatenate(
                [a.ravel() for a in arrays]), settings)

        def compute():
            return colour_range(arrays[0] if len(arrays) == 1 else np.concatenate(
                [a.ravel() for a in arrays]), settings)

        # every scale of the descriptor: memoised on the versions of the values it reads (a
        # column arriving in place moves them) and on the settings
        key = (settings, self._kind, self._values_version(slots=slots))
        return self._memo.get(("range", slots), key, compute)

    # ================================================================ the map's error
    def map_mean_error(self) -> float | None:
        """Mean geodesic error of the map over A's vertices with a ground truth."""
        err = self.map_error()
        if err is None or not np.isfinite(err).any():
            return None
        return float(np.nanmean(err))

    def map_errors(self) -> tuple[float, float | None, bool | None] | None:
        """The map's mean geodesic error plain, with the symmetric ground truth accepted (None
        without one), and whether the map is a left-right flip (the rule of ``dep evaluate``'s
        map tables; None without a symmetric truth); None without a map and a ground truth."""
        plain = self.map_mean_error()
        if plain is None:
            return None
        sym_truth = self._ground_truth.get("A sym")
        if sym_truth is None:
            return plain, None, None
        mp, mesh_b, truth = self._map, self._meshes["B"], self._ground_truth["A"]
        err = self._memo.get("map_error_sym", self.versions.of("map", "ground_truth"),
                             lambda: mp.correspondence.errors(mesh_b, truth, sym_truth))
        sym = float(np.nanmean(err)) if np.isfinite(err).any() else None
        return plain, sym, dep_core.is_map_flipped(plain, sym)

    def map_error_curve(self, thresholds=None) -> tuple[np.ndarray, np.ndarray] | None:
        """(thresholds, fraction of A's vertices whose error is at most each) — the cumulative
        error curve of docs/SPEC.md §8 (thresholds 0 … 0.25 by default)."""
        err = self.map_error()
        if err is None:
            return None
        e = err[np.isfinite(err)]
        if e.size == 0:
            return None
        t = np.linspace(0.0, 0.25, 101) if thresholds is None else np.asarray(thresholds, float)
        e = np.sort(e)
        return t, np.searchsorted(e, t, side="right") / e.size


def finite_range(values: np.ndarray | None) -> tuple[float, float] | None:
    """(min, max) of the finite values, or None.

    Examples
    --------
    >>> finite_range(np.array([2.0, np.nan, -1.0])), finite_range(np.array([np.nan]))
    ((-1.0, 2.0), None)
    """
    if values is None:
        return None
    v = np.asarray(values, dtype=np.float64).ravel()
    if v.size == 0:
        return None
    lo, hi = float(np.fmin.reduce(v)), float(np.fmax.reduce(v))  # NaN-skipping, no copy
    if np.isfinite(lo) and np.isfinite(hi):
        return lo, hi
    v = v[np.isfinite(v)]  # infinities (rare): the slow path
    if v.size == 0:
        return None
    return float(v.min()), float(v.max())


__all__ = ["Shown", "ViewerEvents", "ViewerModel", "finite_range"]

"""Sparse ground truth in the window: show the vertices that have a true match, snap picks to
them (File ▸ Load correspondence ▸ Show vertices with ground truth / Snap picks to ground
truth).

The rules are :mod:`app.model.truth`'s; this module holds the two checkable actions and draws
the points through :meth:`app.mesh_view.MeshView.set_truth_points`. Loading a partial ground
truth (some vertex without a match) turns the points on, so the user sees where clicks can be
checked; a complete one (e.g. the identity) leaves them off: they would cover the mesh.
"""
from __future__ import annotations

from PySide6.QtGui import QAction

from .model import SLOTS
from .model.truth import coverage_text, is_sparse, nearest_with_truth, truth_vertices


class TruthMarks:
    """The two actions and their drawing, for ``window`` (its ``model`` and ``views``)."""

    def __init__(self, window, menu):
        self.window = window
        self.show = QAction("Show vertices with ground truth", window, checkable=True)
        self.show.setToolTip("Small pale-green points at the vertices that have a true match "
                             "(a .vts pair may cover only some of them)")
        self.snap = QAction("Snap picks to ground truth", window, checkable=True)
        self.snap.setToolTip("A click picks the nearest vertex that has a true match")
        self.show.toggled.connect(lambda _on: self.redraw())
        for act in (self.show, self.snap):
            menu.addAction(act)
        window.model.events.ground_truth.connect(self._on_ground_truth)
        self._on_ground_truth()

    def _lookups(self) -> dict:
        gt = self.window.model.ground_truth
        return {} if gt is None else dict(gt)

    def _on_ground_truth(self) -> None:
        lookups = self._lookups()
        sparse = any(is_sparse(lk) for lk in lookups.values())
        for act in (self.show, self.snap):
            act.setEnabled(bool(lookups))
        self.show.setChecked(sparse)
        if not lookups:
            self.snap.setChecked(False)
        self.redraw()

    def redraw(self) -> None:
        """Points on each view when shown (cheap when nothing changed: call it every refresh)."""
        lookups, m = self._lookups(), self.window.model
        for slot in SLOTS:
            if m.meshes[slot] is not None:
                on = self.show.isChecked() and slot in lookups
                self.window.views[slot].set_truth_points(
                    truth_vertices(lookups[slot]) if on else None)

    def snapped(self, slot: str, index: int) -> int:
        """The vertex a click on ``index`` picks: itself, or with snapping on the nearest
        vertex that has a true match."""
        lookup = self._lookups().get(slot)
        if not self.snap.isChecked() or lookup is None:
            return index
        hit = nearest_with_truth(self.window.model.meshes[slot].vertices, lookup, index)
        return index if hit is None else hit[0]

    def no_truth_text(self, slot: str, index: int) -> str:
        """The status line's words for a pick without a true match, naming the nearest vertex
        that has one."""
        m = self.window.model
        hit = nearest_with_truth(m.meshes[slot].vertices, self._lookups().get(slot), index)
        if hit is None:
            return "no ground truth for this vertex"
        snap = "" if self.snap.isChecked() else "; snap picks: File ▸ Load correspondence"
        return f"no ground truth here (nearest: {slot}:{hit[0]}, {hit[1]:.3g} away{snap})"

    def coverage(self) -> str:
        """'900 of 5,000 vertices of A … have a true match' for a partial ground truth."""
        m = self.window.model
        sizes = {s: m.meshes[s].n_vertices for s in SLOTS if m.meshes[s] is not None}
        return coverage_text({s: lk for s, lk in self._lookups().items() if s in sizes}, sizes)

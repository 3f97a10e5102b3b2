"""The two mesh views as a pair: framing from one direction, turning to the markers, linked
cameras, and the cameras a session saves (the controller's :class:`CameraPort`)."""
from __future__ import annotations

import numpy as np

from .model import camera as cam
from .model.params import SLOTS, other

LOOK_MISSING = {
    "pick": "Nothing is picked: click a vertex first.",
    "best": "No best match yet: pick a vertex once both descriptors are computed.",
    "truth": "No true match: load a ground truth (File ▸ Load correspondence) and pick a "
             "vertex.",
}


class ViewPair:
    """Views A and B (:class:`app.mesh_view.MeshView`) over one model."""

    def __init__(self, views: dict, model):
        self.views, self.model = views, model
        self.linked = False
        self._following = False
        self._observing = False

    # ------------------------------------------------------------------ the camera port
    def camera(self, slot: str) -> cam.Camera | None:
        v = self.views[slot]
        return v.current_camera() if v.mesh is not None else None

    def apply_cameras(self, cameras: dict) -> None:
        for slot, c in cameras.items():
            if self.model.meshes[slot] is not None:
                self.views[slot].apply_camera(c)

    # ------------------------------------------------------------------ framing
    def frame(self, slot: str, render: bool = True) -> None:
        """Frame the view of ``slot`` whole, from the common direction, its up upward."""
        m = self.model
        if m.meshes[slot] is None:
            return
        self.views[slot].reset_view(render=render, direction=m.view_direction(slot),
                                    up=cam.axis_vector(m.up_axis(slot)))

    def frame_new(self, slot: str) -> None:
        """A new mesh in ``slot``: frame it, and the other view when A's direction moved."""
        self.frame(slot)
        o = other(slot)
        if self.model.meshes[o] is not None and \
                not np.allclose(self.model.view_direction(o), self.views[o]._direction):
            self.frame(o)   # one direction for both views: A's sets it

    def reset(self) -> None:
        for slot in SLOTS:
            self.frame(slot)

    # ------------------------------------------------------------------ turning
    def look_at(self, what: str) -> str | None:
        """Turn the view holding the pick ('pick'), its best ('best') or true ('truth') match
        so that the marker faces the camera; the reason when there is none."""
        m = self.model
        target = {"pick": m.pick, "best": (m.best_match() or (None, None))[:2],
                  "truth": m.true_match()}[what]
        if not target or target[0] is None:
            return LOOK_MISSING[what]
        slot, index = target
        self.views[slot].turn_to_show([index])
        if self.linked:
            self.follow(slot)
        return None

    def turn_to_pick(self) -> None:
        """Each view turned so that its markers (the pick; the best and true match) show."""
        m = self.model
        if m.pick is None:
            return
        best, truth = m.best_match(), m.true_match()
        for slot in SLOTS:
            marks = [x[1] for x in (m.pick, best, truth) if x and x[0] == slot]
            if marks:   # the current direction first: a view that shows them stays put
                v = self.views[slot]
                v.turn_to_show(marks, prefer=v.current_camera().direction)

    # ------------------------------------------------------------------ linked cameras
    def set_linked(self, on: bool) -> None:
        """Rotate and zoom both views together, each keeping its own shape framed: the other
        view follows the direction, the up and the zoom relative to its framing (shapes of
        different sizes both stay whole)."""
        self.linked = bool(on)
        if not self._observing:
            for me in SLOTS:
                self.views[me].plotter.iren.interactor.AddObserver(
                    "InteractionEvent", lambda *_a, me=me: self.linked and self.follow(me))
                self.views[me].cameraMoved.connect(
                    lambda me=me: self.linked and not self._following and self.follow(me))
            self._observing = True
        if self.linked:
            self.follow("A" if self.model.meshes["A"] is not None else "B")

    def follow(self, src: str) -> None:
        """The other view takes ``src``'s direction, up and relative zoom."""
        a, b = self.views[src], self.views[other(src)]
        if a.mesh is None or b.mesh is None or self._following:
            return
        self._following = True
        try:
            c = a.current_camera()
            ref = cam.frame(a.mesh.vertices, c.direction, c.view_up, a.aspect())
            ratio = c.distance / max(ref.distance, 1e-300)
            mine = cam.frame(b.mesh.vertices, c.direction, c.view_up, b.aspect())
            pos = np.asarray(mine.focal_point) + mine.direction * mine.distance * ratio
            b.apply_camera(cam.Camera(tuple(pos), mine.focal_point, mine.view_up,
                                      mine.window_center))
        finally:
            self._following = False


__all__ = ["LOOK_MISSING", "ViewPair"]

"""The landmarks part of :class:`~app.model.ViewerModel`: the list of (slot, vertex) the user
keeps, and each one's best match, true match and geodesic error (the Landmarks tab).

A mixin of the model (it reads the model's meshes, normalised descriptors and ground truth and
emits its ``landmarks`` event); kept apart so that the model stays one screen of concerns.
"""
from __future__ import annotations

import numpy as np

import dep_core

from .params import check_slot, other


class LandmarksMixin:
    """Landmarks of a :class:`~app.model.ViewerModel` (``self._landmarks``)."""

    @property
    def landmarks(self) -> list[tuple[str, int]]:
        """The landmarks: (slot, vertex) in the order they were added."""
        return list(self._landmarks)

    def landmark_pairs(self) -> tuple[tuple[int, int], ...]:
        """The landmarks as pairs for the map's hard constraints: the k-th landmark of A with
        the k-th of B, in the order they were added (the extra ones of either side unused)."""
        a = [i for s, i in self._landmarks if s == "A"]
        b = [i for s, i in self._landmarks if s == "B"]
        return tuple(zip(a, b))

    def add_landmark(self, slot: str, index: int) -> bool:
        """Add vertex ``index`` of ``slot`` (IndexError off the mesh); False if already there."""
        mesh = self._meshes.get(slot)
        if mesh is None or not (0 <= int(index) < mesh.n_vertices):
            raise IndexError(f"vertex {index} is not on mesh {slot}")
        lm = (slot, int(index))
        if lm in self._landmarks:
            return False
        self._landmarks.append(lm)
        self.events.landmarks.emit()
        return True

    def remove_landmark(self, k: int) -> None:
        del self._landmarks[k]
        self.events.landmarks.emit()

    def clear_landmarks(self) -> None:
        if self._landmarks:
            self._landmarks = []
            self.events.landmarks.emit()

    def set_landmarks(self, landmarks) -> None:
        """Replace the landmarks (all checked first: IndexError, and nothing changes)."""
        new = []
        for slot, i in landmarks:
            check_slot(slot)
            mesh = self._meshes[slot]
            if mesh is None:
                raise IndexError(f"landmark {slot}:{i}: mesh {slot} is not loaded")
            if not (0 <= int(i) < mesh.n_vertices):
                raise IndexError(f"landmark {slot}:{i}: mesh {slot} has {mesh.n_vertices} "
                                 f"vertices, indices 0..{mesh.n_vertices - 1}")
            if (slot, int(i)) not in new:
                new.append((slot, int(i)))
        if new != self._landmarks:
            self._landmarks = new
            self.events.landmarks.emit()

    def match_of(self, slot: str, index: int) -> dict:
        """Best match, true match and error of one vertex (as for the pick):
        ``{'best': (slot, vertex, distance) | None, 'truth': (slot, vertex) | None,
        'error': float | None}``."""
        target = other(slot)
        best = truth = err = None
        pair = self.normalized()
        if pair is not None:
            row = (pair[0] if slot == "A" else pair[1])[index]
            desc = pair[0] if target == "A" else pair[1]
            d = np.asarray(dep_core.dissimilarity(row, desc), dtype=np.float64)
            j = int(np.argmin(d))
            best = (target, j, float(d[j]))
        if self._ground_truth is not None:
            j = int(self._ground_truth[slot][index])
            truth = (target, j) if j >= 0 else None
        if best is not None and truth is not None:
            err = float(dep_core.geodesic_error(self._meshes[target], [best[1]], [truth[1]])[0])
        return {"best": best, "truth": truth, "error": err}

    def landmark_rows(self) -> list[dict]:
        """Every landmark with its best match, true match and geodesic error (sqrt-area
        units, docs/SPEC.md §8) when known."""
        return [dict(slot=s, vertex=i, **self.match_of(s, i)) for s, i in self._landmarks]


__all__ = ["LandmarksMixin"]

"""A and B side by side with lines between a sample of matched pairs (View ▸ Matched pairs).

The two views of the main window are separate render windows, so lines between them cannot be
drawn there; this window puts both shapes in one scene (B shifted beside A, both seen from the
main views' direction) and draws a line from each sampled vertex of A to its match on B,
coloured by A's checkerboard pattern — or, with a ground truth, by the match's geodesic error
(a long red line is a bad match). The sample is spread over A by farthest-point sampling.
"""
from __future__ import annotations

import numpy as np
import pyvista as pv
from PySide6.QtWidgets import QLabel, QVBoxLayout, QWidget
from pyvistaqt import QtInteractor

from .mesh_view import BACKGROUND
from .model import camera as cam


def farthest_points(vertices: np.ndarray, n: int, seed: int = 0) -> np.ndarray:
    """``n`` vertex ids spread over the shape (greedy farthest-point sampling, Euclidean).

    Examples
    --------
    >>> V = np.array([[0, 0, 0], [0.1, 0, 0], [5, 0, 0], [10, 0, 0]], float)
    >>> sorted(farthest_points(V, 3).tolist())
    [0, 2, 3]
    """
    V = np.asarray(vertices, dtype=np.float64)
    n = min(int(n), len(V))
    chosen = [int(seed) % len(V)]
    d = np.linalg.norm(V - V[chosen[0]], axis=1)
    while len(chosen) < n:
        j = int(np.argmax(d))
        chosen.append(j)
        d = np.minimum(d, np.linalg.norm(V - V[j], axis=1))
    return np.array(chosen, dtype=np.int64)


def pair_lines(va: np.ndarray, vb: np.ndarray, target: np.ndarray, sample: np.ndarray,
               offset: np.ndarray) -> pv.PolyData:
    """Line segments from A's sampled vertices to their matches on B (shifted by offset)."""
    a = va[sample]
    b = vb[np.asarray(target)[sample]] + offset
    pts = np.vstack([a, b])
    k = len(sample)
    lines = np.column_stack([np.full(k, 2), np.arange(k), np.arange(k) + k]).ravel()
    return pv.PolyData(pts, lines=lines)


class PairsWindow(QWidget):
    """A top-level window: both meshes in one scene, lines between matched pairs."""

    def __init__(self, mesh_a, mesh_b, target, label: str, n_lines: int = 60,
                 error: np.ndarray | None = None, parent=None, up=None, direction=None):
        super().__init__(parent)
        from PySide6.QtCore import Qt

        self.setWindowFlag(Qt.Window)
        self.setWindowTitle(f"Matched pairs — {label}")
        self.resize(1000, 600)
        lay = QVBoxLayout(self)
        lay.setContentsMargins(0, 0, 0, 0)
        up = np.array([0.0, 1.0, 0.0]) if up is None else np.asarray(up, float)
        direction = np.array([0.0, 0.0, 1.0]) if direction is None else \
            np.asarray(direction, float)
        va, vb = np.asarray(mesh_a.vertices, float), np.asarray(mesh_b.vertices, float)
        # B beside A along the screen's right, a gap of a fifth of the widths
        right = np.cross(up / np.linalg.norm(up), direction / np.linalg.norm(direction))
        wa, wb = np.ptp(va @ right), np.ptp(vb @ right)
        offset = right * ((va @ right).max() - (vb @ right).min() + 0.25 * max(wa, wb)) \
            + up * (0.5 * ((va @ up).max() + (va @ up).min() - (vb @ up).max() - (vb @ up).min()))
        self.sample = farthest_points(va, n_lines)
        self.lines = pair_lines(va, vb, target, self.sample, offset)
        self.plotter = QtInteractor(self, auto_update=False)
        self.plotter.set_background(BACKGROUND[0], top=BACKGROUND[1])
        def faces(f):
            return np.hstack([np.full((len(f), 1), 3), f]).ravel()
        self.plotter.add_mesh(pv.PolyData(va, faces(mesh_a.faces)), color="#c9ced6",
                              specular=0.1, reset_camera=False)
        self.plotter.add_mesh(pv.PolyData(vb + offset, faces(mesh_b.faces)), color="#c9ced6",
                              specular=0.1, reset_camera=False)
        if error is not None and np.isfinite(error[self.sample]).any():
            self.lines.cell_data["error"] = np.asarray(error)[self.sample]
            self.plotter.add_mesh(self.lines, scalars="error", cmap="RdYlGn_r", line_width=2,
                                  scalar_bar_args={"title": "error"}, reset_camera=False)
            note = "lines coloured by the geodesic error of each match"
        else:
            self.lines.cell_data["side"] = np.arange(len(self.sample)) % 7
            self.plotter.add_mesh(self.lines, scalars="side", cmap="tab10", line_width=2,
                                  show_scalar_bar=False, reset_camera=False)
            note = "load a ground truth to colour the lines by their error"
        ends = pv.PolyData(self.lines.points)
        self.plotter.add_points(ends, color="white", point_size=6,
                                render_points_as_spheres=True, reset_camera=False)
        both = np.vstack([va, vb + offset])
        c = cam.frame(both, direction, up, 1000 / 560)
        pc = self.plotter.camera
        pc.SetPosition(*c.position)
        pc.SetFocalPoint(*c.focal_point)
        pc.SetViewUp(*c.view_up)
        self.plotter.renderer.ResetCameraClippingRange()
        info = QLabel(f"  {len(self.sample)} vertices of A spread over the shape and their "
                      f"matches on B ({label}); {note}. Drag to rotate.")
        lay.addWidget(info)
        lay.addWidget(self.plotter.interactor, 1)
        self.plotter.render()

    def closeEvent(self, event) -> None:
        try:
            self.plotter.close()
        except Exception:  # noqa: BLE001 (a window already gone at exit)
            pass
        super().closeEvent(event)

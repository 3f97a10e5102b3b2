"""One 3D view (a pyvistaqt ``QtInteractor``): a mesh with a scalar field, a colour bar, markers.

The view draws what it is told and reports clicks: ``vertexPicked(int)`` is emitted when the
left button is pressed and released on the surface without dragging (a drag rotates the camera).
Clicks are seen by a Qt event filter on the interactor widget, so a real mouse click (or
``qtbot.mouseClick``) picks exactly as a user's does.
Picking goes through a ``vtkCellPicker`` (the first surface hit along the ray, so vertices on the
back are never picked) and takes the vertex of the hit triangle nearest to the hit point.
"""
from __future__ import annotations

from typing import Optional

import numpy as np
import pyvista as pv
from PySide6.QtCore import QEvent, Qt, Signal
from PySide6.QtWidgets import QLabel, QVBoxLayout, QWidget
from pyvistaqt import QtInteractor
from vtkmodules.vtkRenderingCore import vtkCellPicker
from vtkmodules.vtkRenderingAnnotation import vtkScalarBarActor

#: Marker colours: picked vertex, best match (the paper's white ball), true match.
PICK_COLOR = "#e8112d"
BEST_COLOR = "white"
TRUTH_COLOR = "#1fd65f"
BACKGROUND = ("#1d2330", "#3a4458")  # bottom, top gradient: the white ball stays visible
NAN_COLOR = "#9a9a9a"
CLICK_SLOP = 4  # pixels a click may move and still count as a click


def _faces_for_vtk(faces: np.ndarray) -> np.ndarray:
    f = np.asarray(faces, dtype=np.int64)
    return np.hstack([np.full((f.shape[0], 1), 3, dtype=np.int64), f]).ravel()


def default_camera(vertices: np.ndarray) -> tuple[tuple, tuple, tuple]:
    """(position, focal point, view-up) of a front view of a shape.

    Up is the longest bounding-box axis, preferring y, then z, then x when extents are within
    10% (standing figures: FAUST is y-up, the demo figure z-up); the camera looks along the
    shortest remaining axis (the figure's depth), from its negative side.

    Examples
    --------
    >>> v = np.array([[0, 0, 0], [0.3, 1.7, 0.2]])
    >>> default_camera(v)[2]
    (0.0, 1.0, 0.0)
    """
    v = np.asarray(vertices, dtype=np.float64)
    lo, hi = v.min(0), v.max(0)
    ext = hi - lo
    center = 0.5 * (lo + hi)
    order = (1, 2, 0)  # preference for "up" among near-equal extents
    top = ext.max()
    up_axis = next(a for a in order if ext[a] >= 0.9 * top)
    rest = [a for a in range(3) if a != up_axis]
    depth_axis = min(rest, key=lambda a: ext[a])
    up = [0.0, 0.0, 0.0]
    up[up_axis] = 1.0
    direction = np.zeros(3)
    # look from the side that keeps a right-handed (x right) picture for y-up and z-up shapes
    direction[depth_axis] = 1.0 if up_axis == 1 else -1.0
    dist = 3.0 * max(float(np.linalg.norm(ext)), 1e-12)
    pos = center + direction * dist
    return tuple(pos), tuple(center), tuple(up)


class MeshView(QWidget):
    """A titled 3D view of one mesh slot."""

    vertexPicked = Signal(int)

    def __init__(self, slot: str, parent: Optional[QWidget] = None):
        super().__init__(parent)
        self.slot = slot
        self.mesh = None
        self.surface: Optional[pv.PolyData] = None
        self.actor = None
        self._press: Optional[tuple[int, int]] = None
        self._radius = 0.01
        self._gl_checked = False
        layout = QVBoxLayout(self)
        layout.setContentsMargins(0, 0, 0, 0)
        layout.setSpacing(2)
        self.title = QLabel(f"<b>{slot}</b> — no mesh (File ▸ Open {slot}, or drop a file here)")
        self.title.setTextFormat(Qt.RichText)
        self.title.setContentsMargins(6, 2, 6, 2)
        layout.addWidget(self.title)
        self.plotter = QtInteractor(self, auto_update=False)
        self.plotter.set_background(BACKGROUND[0], top=BACKGROUND[1])
        layout.addWidget(self.plotter.interactor, 1)
        self.bar = self._make_scalar_bar()
        self.picker = vtkCellPicker()
        self.picker.SetTolerance(0.0005)
        # Qt-level filter, not VTK observers: the camera style grabs VTK's event focus on a
        # press, so VTK observers never see the matching release
        self.plotter.interactor.installEventFilter(self)

    # ------------------------------------------------------------------ drawing
    def _make_scalar_bar(self) -> vtkScalarBarActor:
        bar = vtkScalarBarActor()
        bar.SetOrientationToVertical()
        bar.SetNumberOfLabels(5)
        bar.SetLabelFormat("%-#6.3g")
        bar.SetBarRatio(0.25)
        bar.UnconstrainedFontSizeOn()
        bar.SetMaximumWidthInPixels(90)
        bar.SetVerticalTitleSeparation(10)  # two-line titles clear the top label
        pos = bar.GetPositionCoordinate()
        pos.SetCoordinateSystemToNormalizedViewport()
        pos.SetValue(0.86, 0.08)
        bar.SetWidth(0.12)
        bar.SetHeight(0.8)
        for prop in (bar.GetTitleTextProperty(), bar.GetLabelTextProperty()):
            prop.SetColor(1, 1, 1)
            prop.SetFontFamilyToArial()
            prop.ShadowOff()
            prop.BoldOff()
            prop.ItalicOff()
        bar.GetTitleTextProperty().SetFontSize(14)
        bar.GetLabelTextProperty().SetFontSize(12)
        bar.SetVisibility(False)
        self.plotter.renderer.AddViewProp(bar)
        return bar

    def set_mesh(self, mesh, label: str = "") -> None:
        """Show a new mesh (grey until scalars arrive) and frame it."""
        self.clear_markers()
        if self.actor is not None:
            self.plotter.remove_actor(self.actor, render=False)
        self.mesh = mesh
        poly = pv.PolyData(np.asarray(mesh.vertices, dtype=np.float64),
                           _faces_for_vtk(mesh.faces))
        # our own point normals, without splitting: the rendered points stay the mesh's
        # vertices in file order (pyvista's smooth_shading may reorder them)
        poly.compute_normals(cell_normals=False, point_normals=True, split_vertices=False,
                             consistent_normals=False, auto_orient_normals=False, inplace=True)
        poly.point_data["values"] = np.full(mesh.n_vertices, np.nan)
        self.actor = self.plotter.add_mesh(
            poly, scalars="values", cmap="viridis", nan_color=NAN_COLOR, show_scalar_bar=False,
            name="surface", render=False, specular=0.15, reset_camera=False, clim=(0.0, 1.0))
        self.actor.prop.interpolation = "phong"
        self.surface = poly
        self.bar.SetLookupTable(self.actor.mapper.lookup_table)
        self._radius = 0.012 * max(mesh.bounding_box_diagonal(), 1e-12)
        self.title.setText(label or f"<b>{self.slot}</b>")
        self.reset_view(render=False)
        self.render()

    def clear(self) -> None:
        self.clear_markers()
        if self.actor is not None:
            self.plotter.remove_actor(self.actor, render=False)
        self.actor, self.surface, self.mesh = None, None, None
        self.bar.SetVisibility(False)
        self.render()

    def set_scalars(self, values: Optional[np.ndarray], clim: Optional[tuple[float, float]],
                    cmap: str, title: str) -> None:
        """Colour the surface by ``values`` (NaN = grey) on the range ``clim``."""
        if self.surface is None:
            return
        n = self.surface.n_points
        vals = np.full(n, np.nan) if values is None else np.asarray(values, dtype=np.float64)
        self.surface.point_data["values"] = vals
        self.surface.point_data.active_scalars_name = "values"
        lut = self.actor.mapper.lookup_table
        lut.cmap = cmap
        lut.nan_color = NAN_COLOR
        if clim is None or not np.all(np.isfinite(clim)):
            clim = (0.0, 1.0)
        lo, hi = float(clim[0]), float(clim[1])
        if not hi > lo:
            hi = lo + max(abs(lo) * 1e-6, 1e-12)
        self.actor.mapper.scalar_range = (lo, hi)
        self.bar.SetLookupTable(lut)
        self.bar.SetTitle(title)
        self.bar.SetVisibility(values is not None)
        self.surface.Modified()

    def displayed_values(self) -> Optional[np.ndarray]:
        """The scalars on the surface now (for tests and exports)."""
        if self.surface is None:
            return None
        return np.array(self.surface.point_data["values"])

    def _marker(self, name: str, index: Optional[int], color: str, scale: float = 1.0) -> None:
        self.plotter.remove_actor(name, render=False)
        if index is None or self.mesh is None:
            return
        center = self.mesh.vertices[int(index)]
        sphere = pv.Sphere(radius=self._radius * scale, center=center,
                           theta_resolution=24, phi_resolution=24)
        self.plotter.add_mesh(sphere, color=color, name=name, render=False, smooth_shading=True,
                              pickable=False, specular=0.4, reset_camera=False)

    def set_markers(self, pick: Optional[int] = None, best: Optional[int] = None,
                    truth: Optional[int] = None) -> None:
        """Picked vertex (red), best match (white ball), true match (green); None hides one."""
        self._marker("pick", pick, PICK_COLOR, 1.0)
        self._marker("best", best, BEST_COLOR, 1.35)
        self._marker("truth", truth, TRUTH_COLOR, 0.9)

    def clear_markers(self) -> None:
        self.set_markers(None, None, None)

    def render(self) -> None:
        self.plotter.render()
        if not self._gl_checked:
            self._fit_to_gl()

    def _fit_to_gl(self) -> None:
        """Multisampling off on a software OpenGL (Mesa llvmpipe: Xvfb, VMs, remote desktops).

        There 4x MSAA makes every frame ~3.5x slower (a 6890-vertex view: 74 -> 19 ms), and
        frames are drawn on the GUI thread. Checked after the first frame (the GL context
        exists then); a hardware GL keeps pyvista's default.
        """
        rw = self.plotter.render_window
        try:
            caps = (rw.ReportCapabilities() or "").lower()
        except Exception:  # no context yet (not shown): try again at the next frame
            return
        if "renderer string" not in caps:
            return
        self._gl_checked = True
        if any(s in caps for s in ("llvmpipe", "softpipe", "swrast", "software rasterizer")):
            rw.SetMultiSamples(0)

    def reset_view(self, render: bool = True) -> None:
        """A front view (see :func:`default_camera`), the mesh filling most of the view."""
        if self.mesh is None:
            return
        pos, focal, up = default_camera(self.mesh.vertices)
        self.plotter.camera_position = [pos, focal, up]
        self.plotter.reset_camera(render=False)
        self.plotter.camera.zoom(1.15)
        if render:
            self.render()

    # ------------------------------------------------------------------ picking
    def _vtk_xy(self, event) -> tuple[int, int]:
        """Qt widget coordinates -> VTK display pixels (origin bottom-left)."""
        widget = self.plotter.interactor
        ratio = widget.devicePixelRatioF()
        p = event.position()
        return int(round(p.x() * ratio)), int(round((widget.height() - p.y()) * ratio)) - 1

    def eventFilter(self, obj, event) -> bool:  # noqa: N802 - Qt API
        et = event.type()
        if et == QEvent.MouseButtonPress and event.button() == Qt.LeftButton:
            self._press = self._vtk_xy(event)
        elif et == QEvent.MouseButtonRelease and event.button() == Qt.LeftButton:
            press, self._press = self._press, None
            if press is not None and self.mesh is not None:
                x, y = self._vtk_xy(event)
                if abs(x - press[0]) <= CLICK_SLOP and abs(y - press[1]) <= CLICK_SLOP:
                    index = self.pick_at(x, y)
                    if index is not None:
                        self.vertexPicked.emit(index)
        return False  # never swallow: the camera still gets every event

    def pick_at(self, x: float, y: float) -> Optional[int]:
        """The vertex under display position (x, y) (VTK pixels, origin bottom-left), or None."""
        if self.actor is None:
            return None
        picker = self.picker
        picker.InitializePickList()
        picker.AddPickList(self.actor)
        picker.PickFromListOn()
        if not picker.Pick(x, y, 0, self.plotter.renderer) or picker.GetCellId() < 0:
            return None
        hit = np.array(picker.GetPickPosition())
        cell = self.surface.get_cell(picker.GetCellId())
        ids = np.asarray(cell.point_ids, dtype=np.int64)
        if ids.size == 0:
            return None
        d = np.linalg.norm(self.mesh.vertices[ids] - hit, axis=1)
        return int(ids[int(np.argmin(d))])

    def world_to_display(self, point) -> tuple[float, float]:
        """Display coordinates (VTK pixels, origin bottom-left) of a world point."""
        ren = self.plotter.renderer
        ren.SetWorldPoint(float(point[0]), float(point[1]), float(point[2]), 1.0)
        ren.WorldToDisplay()
        x, y, _ = ren.GetDisplayPoint()
        return x, y

    def image(self) -> np.ndarray:
        """(H, W, 3) uint8 of what the view shows (the GL content Qt's grab() cannot see)."""
        self.render()
        return np.asarray(self.plotter.screenshot(None, return_img=True))

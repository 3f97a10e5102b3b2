"""One 3D view (a pyvistaqt ``QtInteractor``): a mesh with a scalar field, a colour bar, markers.

The view draws what it is told and reports clicks: ``vertexPicked(int)`` is emitted when the
left button is pressed and released on the surface without dragging (a drag rotates the camera).
Clicks are seen by a Qt event filter on the interactor widget, so a real mouse click (or
``qtbot.mouseClick``) picks exactly as a user's does.
Picking goes through a ``vtkCellPicker`` (the first surface hit along the ray, so vertices on the
back are never picked; a ``vtkStaticCellLocator`` built once per mesh answers it) and takes the
vertex of the hit triangle nearest to the hit point.

Large meshes on a software OpenGL (Mesa llvmpipe: Xvfb, VMs, remote desktops) are *drawn* as a
coarser display mesh (:func:`display_proxy`, vertex clustering, about :data:`DISPLAY_FACES`
triangles): there a frame of a 327K-triangle mesh costs 0.2-0.3 s on the GUI thread. Everything
else stays on the full mesh: a display vertex shows the value of its nearest mesh vertex, a pick
on the display mesh is the mesh vertex nearest to the hit point, markers sit on mesh vertices,
and :meth:`MeshView.displayed_values` are the full mesh's values.
"""
from __future__ import annotations

import numpy as np
import pyvista as pv
from PySide6.QtCore import QEvent, Qt, QTimer, Signal
from PySide6.QtWidgets import QLabel, QVBoxLayout, QWidget
from pyvistaqt import QtInteractor
from vtkmodules.vtkCommonDataModel import vtkStaticCellLocator
from vtkmodules.vtkRenderingAnnotation import vtkScalarBarActor
from vtkmodules.vtkRenderingCore import vtkCellPicker, vtkTextRenderer

from .model import camera as cam
from .model.colour import tick_format
from .surface import DISPLAY_FACES, closed_outward, display_proxy, polydata

#: Marker colours: picked vertex, best match (the paper's white ball), true match.
PICK_COLOR = "#e8112d"
BEST_COLOR = "white"
TRUTH_COLOR = "#1fd65f"
BACKGROUND = ("#1d2330", "#3a4458")  # bottom, top gradient: the white ball stays visible
SOFTWARE_GL_BACKGROUND = "#2b3140"     # their middle, plain: a software GL draws it per frame
NAN_COLOR = "#9a9a9a"
#: Back faces (the inside of an open or cut surface) in this colour, so holes read as holes.
BACKFACE_COLOR = "#c8a2c8"
#: Rendering styles of View ▸ Rendering.
STYLES = ("surface", "surface with edges", "wireframe")
MARKER_SCALE = {"pick": 1.0, "best": 1.35, "truth": 0.9}
LANDMARK_COLOR = "#e6b800"         # landmarks on their own mesh
LANDMARK_MATCH_COLOR = "#33c6e8"   # their best matches on the other mesh
TRUTH_POINT_COLOR = "#9ef0b8"      # vertices that have a ground-truth match (paler than truth)
TRUTH_POINT_SIZE = 5
MARKER_NAMES = {"pick": "picked vertex", "best": "best match", "truth": "true match"}
MARKER_KEYS = {"pick": "P", "best": "B", "truth": "T"}
CLICK_SLOP = 4  # pixels a click may move and still count as a click
#: The colour bar's left edge and width (normalised viewport); the pixels its title keeps
#: from the view's right edge (the bar moves left when a narrow view would cut the title).
BAR_X, BAR_WIDTH, BAR_MARGIN = 0.86, 0.12, 4
#: Above this many triangles a software OpenGL draws a display mesh instead of the mesh itself
#: (llvmpipe, 2 cores: 327,680 triangles take 0.2-0.3 s a frame, 40K about 0.05 s).
DISPLAY_MAX_FACES = 100_000


def add_back_faces(plotter, surface, **kwargs):
    """``surface``'s back faces as their own actor of ``plotter``: BACKFACE_COLOR, no scalars,
    front faces culled (VTK colours both sides of one actor by its scalars)."""
    actor = plotter.add_mesh(surface, color=BACKFACE_COLOR, pickable=False,
                             reset_camera=False, ambient=0.25, **kwargs)
    actor.mapper.ScalarVisibilityOff()
    actor.GetProperty().SetFrontfaceCulling(True)
    return actor


class MeshView(QWidget):
    """A titled 3D view of one mesh slot."""

    vertexPicked = Signal(int)
    cameraMoved = Signal()
    #: Local file paths dropped on this view (the window loads the first into this slot).
    filesDropped = Signal(list)

    def __init__(self, slot: str, parent: QWidget | None = None):
        super().__init__(parent)
        self.slot = slot
        self.mesh = None
        self.surface: pv.PolyData | None = None
        self.actor = None
        self.back_actor = None   # the inside of an open surface (see _apply_style)
        self._press: tuple[int, int] | None = None
        self._radius = 0.01
        self._gl_checked = False
        self.software_gl: bool | None = None  # known after the first frame
        self._values: np.ndarray | None = None  # the full mesh's values (display may differ)
        self._shown_key: tuple | None = None
        self._to_mesh: np.ndarray | None = None  # display vertex -> nearest mesh vertex
        self._tree = None  # mesh vertices (cKDTree), picking on a display mesh
        self._markers: dict[str, object] = {}
        self.display_note = ""  # "" or what the display mesh is, for the status line
        self.style, self.flat, self.backface = "surface", False, True
        self._log = False
        self._marker_at: dict[str, int | None] = {"pick": None, "best": None, "truth": None}
        self._hidden: list[str] = []
        self._cue_key: tuple | None = None
        self._moved_key: tuple | None = None   # the camera at the last cameraMoved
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
        self.cue = self._make_cue()
        self.picker = vtkCellPicker()
        self.picker.SetTolerance(0.0005)
        self.locator: vtkStaticCellLocator | None = None
        # render_soon(): one deferred frame, dropped if any frame is drawn before it runs
        # (VTK's own render on a button release, a direct render())
        self._render_timer = QTimer(self, singleShot=True, interval=0)
        self._render_timer.timeout.connect(self.render)
        self.plotter.render_window.AddObserver("EndEvent", lambda *_a: self._render_timer.stop())
        self.plotter.render_window.AddObserver("StartEvent", lambda *_a: self._place_bar())
        # the occlusion cue follows the camera: checked when a rotation or zoom ends
        self.plotter.iren.interactor.AddObserver("EndInteractionEvent",
                                                 lambda *_a: self._after_camera_move())
        self.plotter.iren.interactor.AddObserver("MouseWheelForwardEvent",
                                                 lambda *_a: self._cue_later())
        self.plotter.iren.interactor.AddObserver("MouseWheelBackwardEvent",
                                                 lambda *_a: self._cue_later())
        self._cue_timer = QTimer(self, singleShot=True, interval=120)
        self._cue_timer.timeout.connect(self._after_camera_move)
        # Qt-level filter, not VTK observers: the camera style grabs VTK's event focus on a
        # press, so VTK observers never see the matching release
        self.plotter.interactor.installEventFilter(self)
        # a file dropped on the view (the 3D widget or its title) loads into this slot
        self.setAcceptDrops(True)
        self.plotter.interactor.setAcceptDrops(True)

    # ------------------------------------------------------------------ drawing
    def _make_scalar_bar(self) -> vtkScalarBarActor:
        bar = vtkScalarBarActor()
        bar.SetOrientationToVertical()
        bar.SetNumberOfLabels(5)
        bar.SetLabelFormat("%.3g")
        bar.SetBarRatio(0.25)
        bar.UnconstrainedFontSizeOn()
        bar.SetMaximumWidthInPixels(90)
        bar.SetVerticalTitleSeparation(10)  # two-line titles clear the top label
        pos = bar.GetPositionCoordinate()
        pos.SetCoordinateSystemToNormalizedViewport()
        pos.SetValue(BAR_X, 0.08)
        bar.SetWidth(BAR_WIDTH)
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

    def _make_cue(self):
        """The occlusion cue: a line of text at the top left of the view."""
        from vtkmodules.vtkRenderingCore import vtkTextActor

        t = vtkTextActor()
        prop = t.GetTextProperty()
        prop.SetFontSize(14)
        prop.SetColor(1.0, 0.85, 0.3)
        prop.SetFontFamilyToArial()
        prop.ShadowOn()
        t.GetPositionCoordinate().SetCoordinateSystemToNormalizedViewport()
        t.GetPositionCoordinate().SetValue(0.015, 0.93)
        t.SetVisibility(False)
        self.plotter.renderer.AddViewProp(t)
        return t

    def set_mesh(self, mesh, label: str = "") -> None:
        """Show a new mesh (grey until scalars arrive) and frame it."""
        self.clear_markers()
        if self.actor is not None:
            self.plotter.remove_actor(self.actor, render=False)
        self._set_back_actor(False)
        for name in ("landmarks", "landmark-matches"):
            self.plotter.remove_actor(name, render=False)
        self._landmarks = ([], [])
        self.mesh = mesh
        self._to_mesh, self._tree, self.display_note = None, None, ""
        if mesh.n_faces > DISPLAY_MAX_FACES and self.software_gl is not False:
            self._use_display_proxy(mesh)
            poly = polydata(*self._display)
        else:
            poly = polydata(mesh.vertices, mesh.faces)
        self._values = np.full(mesh.n_vertices, np.nan)
        poly.point_data["values"] = np.full(poly.n_points, np.nan)
        self._shown_key = None
        self.actor = self.plotter.add_mesh(
            poly, scalars="values", cmap="viridis", nan_color=NAN_COLOR, show_scalar_bar=False,
            name="surface", render=False, specular=0.15, reset_camera=False, clim=(0.0, 1.0))
        self._closed = closed_outward(mesh.faces, mesh.vertices)
        self.surface = poly
        self._apply_style()
        self.bar.SetLookupTable(self.actor.mapper.lookup_table)
        self.locator = vtkStaticCellLocator()  # built once: a pick is then a tree query
        self.locator.SetDataSet(poly)
        self.locator.BuildLocator()
        self.picker.RemoveAllLocators()
        self.picker.AddLocator(self.locator)
        self._radius = 0.012 * max(mesh.bounding_box_diagonal(), 1e-12)
        self._make_markers()
        note = f" — <i>{self.display_note}</i>" if self.display_note else ""
        self.title.setText((label or f"<b>{self.slot}</b>") + note)
        self._cue_key = self._moved_key = None   # a new mesh: its framing is news
        self.reset_view(render=False)
        self.render()

    def _use_display_proxy(self, mesh) -> None:
        """Draw a display mesh of about DISPLAY_FACES triangles (see the module docstring)."""
        from scipy.spatial import cKDTree

        P, T = display_proxy(mesh.vertices, mesh.faces, DISPLAY_FACES)
        if len(T) == 0:  # nothing left (a degenerate mesh): draw the mesh itself
            self._display = (mesh.vertices, mesh.faces)
            return
        self._tree = cKDTree(np.asarray(mesh.vertices, dtype=np.float64))
        self._to_mesh = np.asarray(self._tree.query(P)[1], dtype=np.int64)
        self._display = (P, T)
        self.display_note = (f"drawn with {len(T):,} of {mesh.n_faces:,} triangles "
                             f"(software OpenGL)")

    def _make_markers(self) -> None:
        """The three marker balls, made once per mesh and moved by :meth:`set_markers`."""
        for name in list(self._markers):
            self.plotter.remove_actor(name, render=False)
        self._markers = {}
        for name, color in (("pick", PICK_COLOR), ("best", BEST_COLOR),
                            ("truth", TRUTH_COLOR)):
            scale = MARKER_SCALE[name]
            sphere = pv.Sphere(radius=self._radius * scale, center=(0.0, 0.0, 0.0),
                               theta_resolution=24, phi_resolution=24)
            actor = self.plotter.add_mesh(sphere, color=color, name=name, render=False,
                                          smooth_shading=True, pickable=False, specular=0.4,
                                          reset_camera=False)
            actor.SetVisibility(False)
            self._markers[name] = actor

    def clear(self) -> None:
        self.clear_markers()
        if self.actor is not None:
            self.plotter.remove_actor(self.actor, render=False)
        self._set_back_actor(False)
        for name in list(self._markers):
            self.plotter.remove_actor(name, render=False)
        self._markers = {}
        self.actor, self.surface, self.mesh, self._values = None, None, None, None
        self._to_mesh, self._tree, self.locator, self.display_note = None, None, None, ""
        self.picker.RemoveAllLocators()
        self.bar.SetVisibility(False)
        self.render()

    def set_scalars(self, values: np.ndarray | None, clim: tuple[float, float] | None,
                    cmap: str, title: str, log: bool = False) -> bool:
        """Colour the surface by ``values`` (NaN = grey) on the range ``clim`` (a log10 colour
        scale with ``log``; the range is then positive). The colour bar shows only when some
        value is finite: a grey mesh has none. Returns whether anything changed (a frame is
        needed)."""
        if self.surface is None:
            return False
        if clim is None:
            values = None if values is None or not np.isfinite(values).any() else values
        n = self.mesh.n_vertices
        vals = np.full(n, np.nan) if values is None else np.asarray(values, dtype=np.float64)
        if clim is None or not np.all(np.isfinite(clim)):
            clim = (0.0, 1.0)
        lo, hi = float(clim[0]), float(clim[1])
        if not hi > lo:
            hi = lo + max(abs(lo) * 1e-6, 1e-12)
        # the bar only over colours: a grey mesh (nothing computed yet) shows none, and the
        # previous bar never stays on it
        coloured = values is not None and bool(np.isfinite(vals).any())
        key = (cmap, lo, hi, title, coloured, bool(log))
        same = np.array_equal(vals, self._values, equal_nan=True)
        if same and key == self._shown_key:
            return False  # nothing changed: no upload, and no frame needed
        if not same:
            self._values = vals.copy()
            drawn = vals if self._to_mesh is None else vals[self._to_mesh]
            arr = self.surface.point_data["values"]
            if len(arr) == len(drawn):
                arr[:] = drawn  # in place: the mapper re-uploads the scalars only
                self.surface.GetPointData().GetArray("values").Modified()
            else:
                self.surface.point_data["values"] = drawn
            self.surface.point_data.active_scalars_name = "values"
        lut = self.actor.mapper.lookup_table
        if self._shown_key is None or self._shown_key[0] != cmap:
            lut.cmap = cmap  # rebuilds the table: only when it changes
            lut.nan_color = NAN_COLOR
        if self._shown_key is None or self._shown_key[1:3] != (lo, hi) or \
                self._shown_key[5] != bool(log):
            if bool(log) != self._log:
                if log:
                    lut.SetScaleToLog10()
                else:
                    lut.SetScaleToLinear()
                self._log = bool(log)
            self.actor.mapper.scalar_range = (lo, hi)
            self.bar.SetLabelFormat(tick_format(lo, hi, log))
        self.bar.SetTitle(title)
        self.bar.SetVisibility(coloured)
        self._shown_key = key
        return True

    def _place_bar(self) -> None:
        """The colour bar at its place, moved left on a narrow view so that its title (centred
        over the bar and its labels) stays inside: "distance to" ran past a 900-pixel window's
        right edge. Checked before each frame, measured only when the title or the view's width
        changed."""
        rw = self.plotter.render_window
        width, title = rw.GetSize()[0], self.bar.GetTitle() or ""
        if (width, title) == getattr(self, "_bar_key", None) or width <= 0:
            return
        self._bar_key = (width, title)
        box = [0, 0, 0, 0]
        prop = self.bar.GetTitleTextProperty()
        text_w = max((vtkTextRenderer().GetBoundingBox(prop, line, box, rw.GetDPI()) and
                      box[1] - box[0]) or 0 for line in title.split("\n"))
        frame = min(BAR_WIDTH * width, self.bar.GetMaximumWidthInPixels())
        x = (width - BAR_MARGIN - text_w / 2 - frame / 2) / width
        self.bar.GetPositionCoordinate().SetValue(min(BAR_X, x), 0.08)

    def displayed_values(self) -> np.ndarray | None:
        """The scalars on the surface now (for tests and exports)."""
        if self.surface is None or self._values is None:
            return None
        return np.array(self._values)

    def _marker(self, name: str, index: int | None) -> None:
        self._marker_at[name] = None if index is None else int(index)
        actor = self._markers.get(name)
        if actor is None:
            return
        if index is None or self.mesh is None:
            actor.SetVisibility(False)
            return
        actor.SetPosition(*(float(c) for c in self.mesh.vertices[int(index)]))
        actor.SetVisibility(True)

    def set_markers(self, pick: int | None = None, best: int | None = None,
                    truth: int | None = None) -> None:
        """Picked vertex (red), best match (white ball), true match (green); None hides one."""
        self._marker("pick", pick)
        self._marker("best", best)
        self._marker("truth", truth)
        self.update_cue()

    def set_landmarks(self, own=(), matched=()) -> None:
        """Landmarks of this mesh (yellow) and the best matches of the other mesh's landmarks
        (cyan), as round points. Nothing is redone (no frame) when they did not change: the
        window calls it at every refresh, and an idle frame there cost a click a second frame
        and a second composition of the window."""
        landmarks = ([int(i) for i in own], [int(i) for i in matched])
        if self.mesh is not None and landmarks == getattr(self, "_landmarks", None):
            return
        self._landmarks = landmarks
        for name in ("landmarks", "landmark-matches"):
            self.plotter.remove_actor(name, render=False)
        if self.mesh is None:
            return
        for (poly, color, size), name in zip(self.landmark_points(),
                                             ("landmarks", "landmark-matches")):
            if poly is None:
                continue
            self.plotter.add_points(poly, color=color, point_size=size, name=name,
                                    render_points_as_spheres=True, pickable=False,
                                    reset_camera=False, render=False)
        self.render_soon()

    def landmark_points(self) -> list:
        """[(PolyData or None, colour, point size)] of the landmarks and their matches."""
        own, matched = getattr(self, "_landmarks", ([], []))
        out = []
        for idx, color in ((own, LANDMARK_COLOR), (matched, LANDMARK_MATCH_COLOR)):
            poly = pv.PolyData(self.mesh.vertices[idx]) if idx and self.mesh is not None \
                else None
            out.append((poly, color, 11))
        return out

    def set_truth_points(self, indices=None) -> None:
        """Small pale-green points at the vertices that have a ground-truth match (None or
        empty: none). Redraws only when the vertices change (the window calls it each refresh)."""
        idx = np.zeros(0, np.int64) if indices is None or self.mesh is None else \
            np.asarray(indices, dtype=np.int64)
        key = (id(self.mesh), idx.tobytes())
        if key == getattr(self, "_truth_key", None):
            return
        self._truth_key, self._truth_idx = key, idx
        self.plotter.remove_actor("truth-points", render=False)
        poly, color, size = self.truth_points()
        if poly is not None:
            self.plotter.add_points(poly, color=color, point_size=size, name="truth-points",
                                    render_points_as_spheres=True, pickable=False,
                                    reset_camera=False, render=False)
        self.render_soon()

    def truth_points(self) -> tuple:
        """(PolyData or None, colour, point size) of :meth:`set_truth_points`' vertices."""
        idx = getattr(self, "_truth_idx", None)
        poly = pv.PolyData(self.mesh.vertices[idx]) if idx is not None and idx.size and \
            self.mesh is not None else None
        return poly, TRUTH_POINT_COLOR, TRUTH_POINT_SIZE

    def marker_shown(self, name: str) -> bool:
        """Whether the marker ``name`` ('pick', 'best', 'truth') is on screen."""
        actor = self._markers.get(name)
        return actor is not None and bool(actor.GetVisibility())

    def clear_markers(self) -> None:
        self.set_markers(None, None, None)

    def render(self) -> None:
        self._render_timer.stop()
        self.plotter.render()
        if not self._gl_checked:
            self._fit_to_gl()

    def render_soon(self) -> None:
        """Render once the event loop runs (after what is queued), unless a frame comes first."""
        if self.surface is None and not self._gl_checked:
            self.render()
            return
        self._render_timer.start()

    def _fit_to_gl(self) -> None:
        """A cheaper frame on a software OpenGL (Mesa llvmpipe: Xvfb, VMs, remote desktops).

        There 4x MSAA makes every frame ~3.5x slower (a 6890-vertex view: 74 -> 19 ms), and
        frames are drawn on the GUI thread: no multisampling, one headlight, a plain
        background. Checked after the first frame (the GL context exists then); a hardware GL
        keeps pyvista's defaults.
        """
        rw = self.plotter.render_window
        try:
            caps = (rw.ReportCapabilities() or "").lower()
        except Exception:  # noqa: BLE001 (no context yet, not shown: try again at the next frame)
            return
        if "renderer string" not in caps:
            return
        self._gl_checked = True
        self.software_gl = any(s in caps for s in ("llvmpipe", "softpipe", "swrast",
                                                   "software rasterizer"))
        if self.software_gl:
            rw.SetMultiSamples(0)
            # one headlight instead of pyvista's five-light kit and a plain background: each
            # saves ~2 ms of a 12,500-vertex frame (the colours read closer to the colour map)
            self.plotter.remove_all_lights()
            self.plotter.add_light(pv.Light(light_type="headlight"))
            self.plotter.set_background(SOFTWARE_GL_BACKGROUND)

    # ------------------------------------------------------------------ camera
    def aspect(self) -> float:
        w = self.plotter.interactor
        return max(w.width(), 1) / max(w.height(), 1)

    def apply_camera(self, c: cam.Camera, render: bool = True) -> None:
        camera = self.plotter.camera
        camera.SetViewAngle(cam.VIEW_ANGLE)
        camera.SetPosition(*c.position)
        camera.SetFocalPoint(*c.focal_point)
        camera.SetViewUp(*c.view_up)
        camera.SetWindowCenter(-c.window_center[0], -c.window_center[1])
        self.plotter.renderer.ResetCameraClippingRange()
        self._after_camera_move(render=False)
        if render:
            self.render()

    def current_camera(self) -> cam.Camera:
        c = self.plotter.camera
        wc = c.GetWindowCenter()
        return cam.Camera(tuple(c.GetPosition()), tuple(c.GetFocalPoint()), tuple(c.GetViewUp()),
                          (-wc[0], -wc[1]))

    def _draw_points(self) -> tuple[np.ndarray, np.ndarray]:
        """The triangles on screen (the display mesh, when one is drawn)."""
        if self._to_mesh is not None:
            return self._display
        return self.mesh.vertices, self.mesh.faces

    def frame(self, direction, up, render: bool = True) -> None:
        """Look along ``-direction`` with ``up`` upward, the whole shape in view."""
        if self.mesh is None:
            return
        self._up = np.asarray(up, dtype=np.float64)
        self.apply_camera(cam.frame(self.mesh.vertices, direction, up, self.aspect()), render)

    def reset_view(self, render: bool = True, direction=None, up=None) -> None:
        """Frame the mesh whole from ``direction`` (default: the last one set)."""
        if self.mesh is None:
            return
        if up is not None:
            self._up = np.asarray(up, dtype=np.float64)
        up = getattr(self, "_up", np.array([0.0, 1.0, 0.0]))
        if direction is None:
            direction = getattr(self, "_direction", None)
            if direction is None:
                direction = cam.view_direction(self.mesh.vertices, cam.axis_name(
                    int(np.argmax(np.abs(up))), float(up[int(np.argmax(np.abs(up)))])))
        self._direction = np.asarray(direction, dtype=np.float64)
        self.frame(self._direction, up, render)

    def turn_to_show(self, indices, prefer=None, render: bool = True) -> None:
        """Turn (framed whole) to the direction nearest to ``prefer`` (default: the first
        vertex's normal) from which every vertex of ``indices`` is visible."""
        if self.mesh is None:
            return
        idx = [int(i) for i in indices if i is not None]
        if not idx:
            return
        V, _F = self.mesh.vertices, self.mesh.faces
        if prefer is None:
            n = self._normals()[idx[0]]
            prefer = n if np.linalg.norm(n) > 0 else self.current_camera().direction
        up = getattr(self, "_up", np.array([0.0, 1.0, 0.0]))
        DV, DF = self._draw_points()
        c = cam.turn_to_show(DV, DF, V[idx], up, prefer, self.aspect(),
                             tolerance=self._radius * 1.5, surface=self._occluder())
        # framed on the mesh itself (the display mesh is for drawing only)
        self.apply_camera(cam.frame(V, c.direction, up, self.aspect()), render)

    def _normals(self) -> np.ndarray:
        key = id(self.mesh)
        if getattr(self, "_normals_key", None) != key:
            self._normals_cache = cam.vertex_normals(self.mesh.vertices, self.mesh.faces)
            self._normals_key = key
        return self._normals_cache

    # ------------------------------------------------------------------ occlusion cue
    def hidden_markers(self) -> list[str]:
        """The markers on screen that the surface hides from the eye ('pick', 'best', ...)."""
        if self.mesh is None:
            return []
        names = [n for n, i in self._marker_at.items() if i is not None]
        if not names:
            return []
        pts = self.mesh.vertices[[self._marker_at[n] for n in names]]
        hidden = self._occluder().occluded(self.plotter.camera.GetPosition(), pts,
                                           tolerance=self._radius * 1.5)
        return [n for n, h in zip(names, hidden) if h]

    def _occluder(self) -> cam.Occluder:
        """The drawn surface's occlusion tests (its faces' edges computed once per mesh)."""
        DV, DF = self._draw_points()
        key = (id(self.mesh), id(DV), id(DF))
        if getattr(self, "_occluder_key", None) != key:
            self._occluder_cache, self._occluder_key = cam.Occluder(DV, DF), key
        return self._occluder_cache

    def update_cue(self) -> None:
        """Say which markers are behind the surface (checked when markers or camera change)."""
        c = self.plotter.camera
        key = (tuple(self._marker_at.items()), c.GetPosition(), c.GetFocalPoint())
        if key == self._cue_key:
            return
        self._cue_key = key
        self._hidden = self.hidden_markers()
        if self._hidden:
            what = ", ".join(f"{MARKER_NAMES[n]} ({MARKER_KEYS[n]} looks at it)"
                             for n in self._hidden)
            self.cue.SetInput(f"hidden behind the surface: {what}")
        self.cue.SetVisibility(bool(self._hidden))

    @property
    def hidden(self) -> list[str]:
        return list(self._hidden)

    def _cue_later(self) -> None:
        self._cue_timer.start()

    def _camera_key(self) -> tuple:
        c = self.plotter.camera
        return (c.GetPosition(), c.GetFocalPoint(), c.GetViewUp(), c.GetWindowCenter(),
                c.GetViewAngle(), c.GetParallelScale())

    def _after_camera_move(self, render: bool = True) -> None:
        """The camera may have moved (an interaction ended, a wheel zoom, a camera set):
        ``cameraMoved`` only when it did. VTK ends an "interaction" at every click's button
        release; the signal then restarted the window's status timer, whose text repainted the
        window once more, 60 ms after the click."""
        key = self._camera_key()
        if key == self._moved_key:
            return
        self._moved_key = key
        was = list(self._hidden)
        self.update_cue()
        self.cameraMoved.emit()
        if render and was != self._hidden:
            self.render_soon()

    # ------------------------------------------------------------------ rendering style
    def set_style(self, style: str | None = None, flat: bool | None = None,
                  backface: bool | None = None) -> None:
        """Surface / surface with edges / wireframe, flat or smooth shading, coloured back
        faces."""
        if style is not None:
            if style not in STYLES:
                raise ValueError(f"unknown style {style!r}")
            self.style = style
        if flat is not None:
            self.flat = bool(flat)
        if backface is not None:
            self.backface = bool(backface)
        self._apply_style()
        self.render_soon()

    def _apply_style(self) -> None:
        if self.actor is None:
            return
        prop = self.actor.GetProperty()
        prop.SetRepresentationToWireframe() if self.style == "wireframe" else \
            prop.SetRepresentationToSurface()
        prop.SetEdgeVisibility(self.style == "surface with edges")
        prop.SetEdgeColor(0.1, 0.1, 0.1)
        prop.SetLineWidth(1.0)
        prop.SetInterpolationToFlat() if self.flat else prop.SetInterpolationToPhong()
        closed = getattr(self, "_closed", False)
        solid = self.style != "wireframe"
        # VTK colours both sides by the scalars (a back-face property changes only the
        # lighting), so the inside of an open surface is its own actor: the same surface, one
        # colour, its front faces culled, while the coloured one culls its back faces
        self._set_back_actor(self.backface and not closed and solid)
        # a closed, outward surface never shows a back face: culling halves the raster work
        prop.SetBackfaceCulling(solid and (closed or self.back_actor is not None))

    def _set_back_actor(self, on: bool) -> None:
        """The back faces of an open surface in BACKFACE_COLOR (``on``), or none."""
        if not on:
            if self.back_actor is not None:
                self.plotter.remove_actor(self.back_actor, render=False)
                self.back_actor = None
            return
        if self.back_actor is None:
            self.back_actor = add_back_faces(self.plotter, self.surface, name="backfaces",
                                             render=False)
        front = self.actor.GetProperty()
        back = self.back_actor.GetProperty()
        back.SetEdgeVisibility(front.GetEdgeVisibility())
        back.SetEdgeColor(front.GetEdgeColor())
        back.SetInterpolation(front.GetInterpolation())

    # ------------------------------------------------------------------ picking
    def _vtk_xy(self, event) -> tuple[int, int]:
        """Qt widget coordinates -> VTK display pixels (origin bottom-left)."""
        widget = self.plotter.interactor
        ratio = widget.devicePixelRatioF()
        p = event.position()
        return round(p.x() * ratio), round((widget.height() - p.y()) * ratio) - 1

    @staticmethod
    def _dropped_paths(event) -> list[str]:
        md = event.mimeData()
        if md is None or not md.hasUrls():
            return []
        return [u.toLocalFile() for u in md.urls() if u.isLocalFile()]

    def dragEnterEvent(self, event) -> None:  # noqa: N802 - Qt API
        if self._dropped_paths(event):
            event.acceptProposedAction()

    def dragMoveEvent(self, event) -> None:  # noqa: N802 - Qt API
        if self._dropped_paths(event):
            event.acceptProposedAction()

    def dropEvent(self, event) -> None:  # noqa: N802 - Qt API
        paths = self._dropped_paths(event)
        if paths:
            event.acceptProposedAction()
            self.filesDropped.emit(paths)

    def eventFilter(self, obj, event) -> bool:  # noqa: N802 - Qt API
        et = event.type()
        if et in (QEvent.DragEnter, QEvent.DragMove):
            if self._dropped_paths(event):
                event.acceptProposedAction()
                return True
            return False
        if et == QEvent.Drop:
            self.dropEvent(event)
            return event.isAccepted()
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

    def pick_at(self, x: float, y: float) -> int | None:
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
        if self._tree is not None:  # a display mesh: the mesh vertex nearest to the hit
            return int(self._tree.query(hit)[1])
        cell = int(picker.GetCellId())
        if cell >= self.mesh.n_faces:
            return None
        ids = np.asarray(self.mesh.faces[cell], dtype=np.int64)  # cells are the faces, in order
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

"""The main window: two mesh views side by side, the δ slider, menus, status and progress.

It holds no state and no numerics of its own: the state is the Qt-free
:class:`~app.model.ViewerModel` (:attr:`MainWindow.model`), which the window changes through its
setters and redraws from when it emits an event; meshes come from ``dep_core.load_mesh``,
descriptors and the correspondence from jobs (:mod:`app.model.jobs`) run by the generic worker
(:class:`~app.worker.JobQueue`; one queue for the descriptors, one for the correspondence).
User-facing failures become dialogs (or, in the scripted mode, entries of
:attr:`MainWindow.errors`) and the rest of the window keeps working.
"""
from __future__ import annotations

import time
from pathlib import Path

import numpy as np
from PySide6.QtCore import QBuffer, QByteArray, QIODevice, QPoint, Qt, QTimer, Signal
from PySide6.QtGui import (
    QAction,
    QActionGroup,
    QFontMetrics,
    QImage,
    QKeySequence,
    QPainter,
    QPixmap,
)
from PySide6.QtWidgets import (
    QCheckBox,
    QComboBox,
    QFileDialog,
    QHBoxLayout,
    QLabel,
    QMainWindow,
    QMessageBox,
    QProgressBar,
    QPushButton,
    QSizePolicy,
    QSlider,
    QSplitter,
    QTabWidget,
    QVBoxLayout,
    QWidget,
)

import dep_core

from . import dialogs, panels
from .landmarks_panel import LandmarkPanel
from .mesh_view import STYLES, MeshView
from .model import (
    COLORMAPS,
    KIND_LABELS,
    KINDS,
    SCALE_SYMBOLS,
    SLOTS,
    ViewerModel,
    correspondence_job,
    descriptor_job,
    estimate,
    format_bytes,
    format_seconds,
    other,
    proxy_size,
)
from .model.colour import SPLIT_LABEL
from .plot_view import REDRAW_DELAY_MS as PLOT_DELAY_MS
from .plot_view import FastPlot
from .script import DEMO_PAIR
from .truth_marks import TruthMarks
from .worker import JobQueue

#: Every extension dep_core reads (from the library, so the dialog never offers what it cannot read)
MESH_FILTER = ("Meshes (" + " ".join(f"*{e}" for exts in dep_core.SUPPORTED_FORMATS.values()
                                     for e in exts) + ");;All files (*)")
MAX_RECENT = 8
#: The window's default size (the scripted screenshot's size, docs/SPEC.md §7: >= 1200 x 700).
DEFAULT_SIZE = (1400, 820)
#: A δ step within this time of the previous one is part of a burst (a held key, presses
#: queued behind a frame): its frames wait for the event loop, so only the latest δ is drawn.
STEP_BURST_S = 0.08


class MainWindow(QMainWindow):
    """DEP Viewer's main window.

    Parameters
    ----------
    use_settings : bool
        Read and write QSettings (parameters, recent files). The scripted mode passes False so
        that its output depends on the library defaults only.
    interactive : bool
        Show error dialogs; when False, errors are only collected in :attr:`errors`.
    cache : DescriptorCache, None or 'default'
        Descriptor cache for the worker ('default': ``dep_core.default_cache()``).
    """

    errorRaised = Signal(str)

    def __init__(self, *, use_settings: bool = True, interactive: bool = True,
                 cache="default", jobs: int | None = None):
        super().__init__()
        self.use_settings = use_settings
        self.interactive = interactive
        self.errors: list[str] = []
        self.model = ViewerModel(panels.load_parameters() if use_settings else None)
        if cache == "default":
            try:
                cache = dep_core.default_cache()
            except Exception:  # noqa: BLE001 (an unusable cache folder must not stop the viewer)
                cache = None
        self.cache, self.jobs = cache, jobs
        self.queue = JobQueue(self)       # descriptors, one at a time
        self.map_queue = JobQueue(self)   # the correspondence A -> B
        self.views = {s: MeshView(s) for s in SLOTS}
        self._linked = False
        self._following = False
        self._gt_source: dict | None = None
        self._status_error: str | None = None
        self._showing_pick = False
        self._dir: str | None = None
        self.last_message: tuple[str, str] | None = None
        self._demo_pick: int | None = None
        self._plot_pending = False
        self._last_step = -1.0   # perf_counter() of the last δ step (bursts coalesce)
        self._refresh_timer = QTimer(self, singleShot=True, interval=0)
        self._refresh_timer.timeout.connect(self.refresh)
        # the plot after a δ step (pyqtgraph: at once; a burst of steps coalesces in the loop)
        self._plot_timer = QTimer(self, singleShot=True, interval=PLOT_DELAY_MS)
        self._plot_timer.timeout.connect(self._deferred_plot)
        self.setWindowTitle("DEP Viewer")
        self.setAcceptDrops(True)
        self._build_central()
        self._build_status()
        self._build_actions()
        self._connect()
        self.resize(*DEFAULT_SIZE)
        self._split_default()
        self.refresh()

    # ================================================================= layout
    def _build_central(self) -> None:
        views = QSplitter(Qt.Horizontal)
        for sl in SLOTS:
            views.addWidget(self.views[sl])
        views.setChildrenCollapsible(False)
        self.view_split = views
        controls = QWidget()
        rows = QVBoxLayout(controls)
        rows.setContentsMargins(6, 2, 6, 2)
        # four short rows rather than three long ones: the window fits 900 px
        row, row2, row3, row4 = QHBoxLayout(), QHBoxLayout(), QHBoxLayout(), QHBoxLayout()
        for r in (row, row2, row3, row4):
            rows.addLayout(r)
        self.kind_box = QComboBox()
        for k in KINDS:
            self.kind_box.addItem(KIND_LABELS[k], k)
        self.kind_box.setToolTip("The descriptor the views, the heatmap, the best match and the "
                                 "exports use (DEP; or the HKS / WKS baselines)")
        self.slider = QSlider(Qt.Horizontal)
        self.slider.setFocusPolicy(Qt.StrongFocus)
        self.slider.setPageStep(1)
        self.slider.setTickPosition(QSlider.TicksBelow)
        self.slider.setMinimumWidth(120)
        self.slider.setToolTip("Which scale the views colour by (DEP: δ; HKS: time; WKS: "
                               "energy). ← → step it when the slider has the focus")
        self.scale_label = QLabel()
        self.scale_label.setStyleSheet("font-weight: bold")
        # a fixed size for the longest text: a label that may change size asks for a new
        # layout at every step, which repaints the panel and composes the window once more
        bold = self.scale_label.font()
        bold.setBold(True)
        self.scale_label.setFixedSize(
            max(150, QFontMetrics(bold).horizontalAdvance(
                "HKS t = 0.00923 / 0.00931 (100/100)") + 12),
            self.scale_label.sizeHint().height())
        self.cmap_box = QComboBox()
        self.cmap_box.addItems(COLORMAPS)
        self.cmap_box.setToolTip("Colour map of both views")
        self.range_box = QComboBox()
        self.range_box.addItems(["Shared range", "Per-mesh range"])
        self.range_box.setToolTip("Shared: both views use one colour range, so equal colours "
                                  "mean equal values; per-mesh: each view its own")
        self.clip_box = QComboBox()
        self.clip_box.addItems(["Clip 1–99 %", "Min–max", "Custom…"])
        self.clip_box.setToolTip("Colour range: a percentile clip keeps a few outliers from "
                                 "turning the mesh one colour; Custom… sets percentiles or a "
                                 "manual minimum and maximum")
        self.log_box = QCheckBox("Log")
        self.log_box.setToolTip("Log10 colour scale (positive values only)")
        self.range_split = QLabel()    # says when a shared range was given up (model.colour)
        self.lock_box = QCheckBox("Lock over δ")
        self.lock_box.setToolTip("Take the colour range over every scale, so the colours do not "
                                 "change meaning while δ is stepped")
        self.self_box = QCheckBox("Heatmap on picked mesh too")
        self.self_box.setToolTip("Colour the picked mesh by the distance to the pick as well "
                                 "(else it keeps its score map)")
        self.clear_btn = QPushButton("Clear pick")
        self.clear_btn.setToolTip("Forget the picked vertex (Esc)")
        for w in (QLabel("Descriptor"), self.kind_box, QLabel("Scale")):
            row.addWidget(w)
        row.addWidget(self.slider, 1)      # the slider takes the row's room: 100 HKS steps
        row.addWidget(self.scale_label)
        for w in (QLabel("Colours"), self.cmap_box, self.range_box, self.clip_box, self.log_box,
                  self.lock_box):
            row2.addWidget(w)
        row2.addStretch(1)
        self.look_btns = {}
        for w in (self.self_box, self.clear_btn, self.range_split):   # row 2 is full at 900 px
            row3.addWidget(w)
        row3.addStretch(1)
        row4.addWidget(QLabel("Look at:"))
        for what, text, tip in (("pick", "Pick", "Turn the picked vertex's view to it (P)"),
                                ("best", "Best match", ("Turn the other view to the best "
                                                       "match (B)")),
                                ("truth", "True match", ("Turn the other view to the true "
                                                        "match (T)"))):
            btn = QPushButton(text)
            btn.setToolTip(tip)
            btn.clicked.connect(lambda _=False, w=what: self.look_at(w))
            self.look_btns[what] = btn
            row4.addWidget(btn)
        row4.addStretch(1)
        self.params_note = QLabel("")
        self.params_note.setStyleSheet("color: #a60")
        self.params_note.setWordWrap(True)     # a long list must not widen the window
        self.params_reset = QPushButton("Reset to defaults")
        self.params_reset.setToolTip("Back to the paper's parameters (16 scales, c = "
                                     f"{dep_core.DEFAULT_C:g}, Dijkstra geodesics)")
        self.params_reset.clicked.connect(self.reset_parameters)
        prow = QHBoxLayout()
        prow.addWidget(self.params_note)
        prow.addWidget(self.params_reset)
        prow.addStretch(1)
        rows.addLayout(prow)
        left = QWidget()
        col = QVBoxLayout(left)
        col.setContentsMargins(0, 0, 0, 0)
        col.addWidget(controls)
        self.help = QLabel(
            "Click a vertex: the other mesh shows the descriptor distance to it. "
            "<span style='color:#e8112d'>●</span> pick &nbsp; ○ white: best match &nbsp; "
            "<span style='color:#17a34a'>●</span> true match &nbsp; "
            "<span style='color:#e6b800'>●</span> landmark. Help ▸ Keyboard shortcuts.")
        self.help.setTextFormat(Qt.RichText)
        self.help.setWordWrap(True)
        # wraps to what the column has: its one-line width must not size the column
        self.help.setSizePolicy(QSizePolicy.Ignored, QSizePolicy.Preferred)
        self.help.setStyleSheet("color: #555; padding: 0 8px")
        col.addWidget(self.help)
        col.addStretch(1)
        self.landmark_panel = LandmarkPanel(self)
        self.plot = FastPlot()     # pyqtgraph on screen; matplotlib for the exported file
        self.plot.setMinimumSize(240, 120)
        self.plot.setSizePolicy(QSizePolicy.Preferred, QSizePolicy.Expanding)
        self.tabs = QTabWidget()
        self.tabs.addTab(self.plot, "Descriptor plot")
        self.tabs.addTab(self.landmark_panel, "Landmarks")
        self.tabs.setToolTip("")
        bottom = QSplitter(Qt.Horizontal)
        bottom.addWidget(left)
        bottom.addWidget(self.tabs)
        bottom.setStretchFactor(0, 1)
        bottom.setStretchFactor(1, 1)
        bottom.setChildrenCollapsible(False)
        # views over the bottom panel in a splitter: the user sets the split, the views get
        # what the panel does not need (no fixed height)
        main = QSplitter(Qt.Vertical)
        main.addWidget(views)
        main.addWidget(bottom)
        main.setStretchFactor(0, 5)
        main.setStretchFactor(1, 2)
        main.setChildrenCollapsible(False)
        self.main_split = main
        left.setMinimumHeight(120)
        views.setMinimumHeight(200)
        self.setCentralWidget(main)

    def _split_default(self) -> None:
        """Views get about 70 % of the height, the panel below the rest (at least what its
        controls need)."""
        h = max(self.main_split.height(), self.height() - 110)
        panel = max(self.main_split.widget(1).minimumSizeHint().height(), int(0.28 * h))
        self.main_split.setSizes([max(h - panel, 200), panel])

    def resizeEvent(self, event) -> None:  # noqa: N802 - Qt API
        super().resizeEvent(event)
        if not getattr(self, "_user_split", False):
            self._split_default()

    def _build_status(self) -> None:
        sb = self.statusBar()
        self.info = QLabel("")
        self.info.setTextInteractionFlags(Qt.TextSelectableByMouse)
        sb.addWidget(self.info, 1)
        self.stage = QLabel("")
        self.progress = QProgressBar()
        self.progress.setRange(0, 1000)
        self.progress.setFixedWidth(220)
        self.progress.setTextVisible(True)
        self.cancel_btn = QPushButton("Cancel")
        sb.addPermanentWidget(self.stage)
        sb.addPermanentWidget(self.progress)
        sb.addPermanentWidget(self.cancel_btn)
        self._show_progress(False)

    def _action(self, text: str, slot, shortcut=None, checkable: bool = False,
                tip: str = "") -> QAction:
        act = QAction(text, self)
        if shortcut:
            act.setShortcut(QKeySequence(shortcut))
        act.setCheckable(checkable)
        if tip:
            act.setStatusTip(tip)
            act.setToolTip(tip)
        act.triggered.connect(slot)
        return act

    def _build_actions(self) -> None:
        a = {}
        act = self._action
        a["open_a"] = act("Open A…", lambda: self.ask_open("A"), "Ctrl+O",
                          tip="Open a mesh file into view A (or drop a file on the view)")
        a["open_b"] = act("Open B…", lambda: self.ask_open("B"), "Ctrl+Shift+O",
                          tip="Open a mesh file into view B (or drop a file on the view)")
        a["session_open"] = act("Open session…", lambda: self.open_session(), tip="Restore "
                                "meshes, parameters, picks, landmarks, colours and cameras "
                                "from a session file")
        a["session_save"] = act("Save session…", lambda: self.save_session(), tip="Save "
                                "what is on screen (meshes, parameters, picks, landmarks, "
                                "colours, cameras) as a small JSON file")
        a["gt_identity"] = act("Identity (vertex i ↔ vertex i)",
                               lambda: self.load_correspondence(kind="identity"),
                               tip="Both meshes share their vertices (same order)")
        a["gt_vts"] = act(".vts pair (1-based, line k ↔ line k)…",
                          lambda: self.ask_correspondence("vts"),
                          tip="Two .vts files (SHREC/TOSCA style): line k of A's file "
                              "corresponds to line k of B's")
        a["gt_map"] = act(".map / map file (0-based, line i = target of i)…",
                          lambda: self.ask_correspondence("map"),
                          tip="One file: line i holds the vertex of B matching vertex i of A")
        a["gt_clear"] = act("Clear correspondence", self.model.clear_ground_truth,
                            tip="Forget the ground truth")
        a["exp_a"] = act("Descriptors of A (CSV)…", lambda: self.export_descriptors("A"),
                         tip="The current descriptor of A in the dep compute CSV format")
        a["exp_b"] = act("Descriptors of B (CSV)…", lambda: self.export_descriptors("B"),
                         tip="The current descriptor of B in the dep compute CSV format")
        a["exp_map"] = act("Dissimilarity map (CSV)…", lambda: self.export_dissimilarity(),
                           tip="Per vertex of the other mesh: the descriptor distance to the "
                               "pick")
        a["exp_nn"] = act("Nearest-neighbour matches A→B (CSV)…", lambda: self.export_matches(),
                          tip="source,target,distance: each vertex of A's nearest vertex of B "
                              "in descriptor space")
        a["exp_fmap"] = act("Correspondence map A→B (CSV)…", lambda: self.export_correspondence(),
                            tip="source,target,distance of the functional map (see README)")
        a["fig_a"] = act("View A as PNG…", lambda: self.export_view("A"),
                         tip="View A at a chosen size, optionally on a transparent background")
        a["fig_b"] = act("View B as PNG…", lambda: self.export_view("B"),
                         tip="View B at a chosen size, optionally on a transparent background")
        a["fig_sweep"] = act("δ sweep animation (GIF/MP4)…", lambda: self.export_sweep(),
                             tip="Both views side by side, one frame per scale")
        a["fig_plot"] = act("Plot as PNG/SVG…", lambda: self.export_plot(),
                            tip="The descriptor plot (or the map's error curve)")
        a["shot"] = act("Screenshot (PNG)…", lambda: self.save_screenshot(), "Ctrl+S",
                        tip="The whole window as PNG")
        a["quit"] = act("Quit", self.close, "Ctrl+Q", tip="Close the viewer")
        a["link"] = act("Link cameras", self.set_linked_cameras, "Ctrl+L", True,
                        "Rotate and zoom both views together (each shape stays framed)")
        a["reset"] = act("Reset view", self.reset_views, "R",
                         tip="Both shapes whole, seen from the same direction, up axis upward")
        a["look_pick"] = act("Look at pick", lambda: self.look_at("pick"), "P",
                             tip="Turn the picked vertex's view so it faces the camera")
        a["look_best"] = act("Look at best match", lambda: self.look_at("best"), "B",
                             tip="Turn the other view so the best match faces the camera")
        a["look_truth"] = act("Look at true match", lambda: self.look_at("truth"), "T",
                              tip="Turn the other view so the true match faces the camera")
        a["params"] = act("Parameters…", self.edit_parameters, "Ctrl+P",
                          tip="Scales, c, geodesics and the matching normalisation")
        a["params_reset"] = act("Reset parameters to defaults", self.reset_parameters,
                                tip="The paper's parameters (docs/SPEC.md §1)")
        a["compute"] = act("Compute descriptors", self.compute_missing, "F5",
                           tip="Compute the current descriptor where it is missing")
        a["polyscope"] = act("Inspect in Polyscope", self.inspect_in_polyscope, "Ctrl+I",
                             tip="Both meshes, every scale, the heatmap and the matches in a "
                                 "polyscope window")
        a["clear_pick"] = act("Clear pick", lambda: self.model.set_pick(None), "Esc",
                              tip="Forget the picked vertex")
        a["fmap"] = act("Compute correspondence", self.compute_correspondence, "F6",
                        tip="Dense map A → B by a functional map from the computed "
                            "descriptors (dep_core.compute_correspondence)")
        a["show_map"] = act("Show correspondence", self.set_show_map, "M", True,
                            "A's checkerboard pattern on A and carried to B by the map")
        a["map_error"] = act("Map error on A", self.set_map_error, "E", True,
                             "A coloured by each vertex's geodesic error of the map (needs a "
                             "ground truth) instead of its source pattern")
        a["pairs"] = act("Matched pairs (lines)…", self.show_matched_pairs,
                         tip="A and B side by side with lines between a sample of matched "
                             "vertex pairs")
        a["colour"] = act("Colour range…", self.ask_colour_range,
                          tip="Percentile clip, manual minimum and maximum, log scale, lock "
                              "across δ")
        a["landmark_add"] = act("Add pick as landmark", self.add_landmark, "L",
                                tip="Keep the picked vertex in the landmark list")
        a["goto"] = act("Go to vertex…", self.ask_go_to_vertex, "G",
                        tip="Pick a vertex by its id")
        a["landmarks_save"] = act("Save landmarks (CSV)…", lambda: self.save_landmarks(),
                                  tip="slot,vertex rows")
        a["landmarks_load"] = act("Load landmarks (CSV)…", lambda: self.load_landmarks(),
                                  tip="slot,vertex rows")
        a["landmarks_clear"] = act("Clear landmarks", self.model.clear_landmarks,
                                   tip="Remove every landmark")
        a["flat"] = act("Flat shading", lambda on: self.set_rendering(flat=on), checkable=True,
                        tip="One colour per triangle's lighting (shows the tessellation)")
        a["backface"] = act("Colour back faces", lambda on: self.set_rendering(backface=on),
                            checkable=True, tip="The inside of open or cut surfaces in "
                                                "lilac, so holes read as holes")
        a["backface"].setChecked(True)
        a["style_next"] = act("Next rendering style", self.next_style, "W",
                              tip="Surface → surface with edges → wireframe")
        a["shortcuts"] = act("Keyboard shortcuts", self.show_shortcuts, "F1",
                             tip="Every key and mouse action")
        a["about"] = act("About DEP Viewer", self.show_about,
                         tip="Version and the paper to cite")
        self.actions_ = a
        mb = self.menuBar()
        f = mb.addMenu("&File")
        for k in ("open_a", "open_b"):
            f.addAction(a[k])
        self.recent_menus = {s: f.addMenu(f"Recent files → {s}") for s in SLOTS}
        f.addSeparator()
        f.addAction(a["session_open"])
        f.addAction(a["session_save"])
        f.addSeparator()
        gt = f.addMenu("Load correspondence")
        for k in ("gt_identity", "gt_vts", "gt_map"):
            gt.addAction(a[k])
        gt.addSeparator()
        gt.addAction(a["gt_clear"])
        gt.addSeparator()
        self.truth_marks = TruthMarks(self, gt)   # sparse ground truth: its points, snapping
        lm = f.addMenu("Landmarks")
        for k in ("landmark_add", "goto", "landmarks_save", "landmarks_load", "landmarks_clear"):
            lm.addAction(a[k])
        ex = f.addMenu("Export")
        for k in ("exp_a", "exp_b", "exp_map", "exp_nn", "exp_fmap"):
            ex.addAction(a[k])
        fig = f.addMenu("Figures")
        for k in ("fig_a", "fig_b", "fig_sweep", "fig_plot"):
            fig.addAction(a[k])
        f.addAction(a["shot"])
        f.addSeparator()
        f.addAction(a["quit"])
        v = mb.addMenu("&View")
        for k in ("link", "reset", "look_pick", "look_best", "look_truth", "clear_pick"):
            v.addAction(a[k])
        up = v.addMenu("Up axis")
        self.up_group = QActionGroup(self)
        from .model.camera import UP_CHOICES

        for choice in UP_CHOICES:
            label = "Auto (guess per shape)" if choice == "auto" else \
                f"{choice[0]}{choice[1].upper()} up"
            ua = QAction(label, self, checkable=True)
            ua.setData(choice)
            ua.setToolTip("The world axis shown upward in both views")
            ua.triggered.connect(lambda _=False, c=choice: self.set_up_axis(c))
            self.up_group.addAction(ua)
            up.addAction(ua)
        v.addSeparator()
        for k in ("show_map", "map_error", "pairs"):
            v.addAction(a[k])
        v.addSeparator()
        v.addAction(a["colour"])
        cm = v.addMenu("Colormap")
        self.cmap_group = QActionGroup(self)
        for name in COLORMAPS:
            ca = QAction(name, self, checkable=True)
            ca.triggered.connect(lambda _=False, n=name: self.cmap_box.setCurrentText(n))
            self.cmap_group.addAction(ca)
            cm.addAction(ca)
        rend = v.addMenu("Rendering")
        self.style_group = QActionGroup(self)
        for st in STYLES:
            sa = QAction(st.capitalize(), self, checkable=True)
            sa.setData(st)
            sa.triggered.connect(lambda _=False, x=st: self.set_rendering(style=x))
            self.style_group.addAction(sa)
            rend.addAction(sa)
        self.style_group.actions()[0].setChecked(True)
        rend.addSeparator()
        for k in ("style_next", "flat", "backface"):
            rend.addAction(a[k])
        t = mb.addMenu("&Tools")
        for k in ("params", "params_reset", "compute", "fmap", "polyscope"):
            t.addAction(a[k])
        h = mb.addMenu("&Help")
        h.addAction(a["shortcuts"])
        h.addAction(a["about"])
        tb = self.addToolBar("Main")
        tb.setObjectName("main-toolbar")
        tb.setMovable(False)
        for k in ("open_a", "open_b", None, "link", "reset", None, "params", "polyscope", None,
                  "shot"):
            tb.addSeparator() if k is None else tb.addAction(a[k])
        self._update_recent_menus()

    def _connect(self) -> None:
        m = self.model
        for slot in SLOTS:
            self.views[slot].vertexPicked.connect(lambda i, sl=slot: self.on_vertex_picked(sl, i))
            self.views[slot].filesDropped.connect(
                lambda paths, sl=slot: self.open_mesh(sl, paths[0]))
        self.main_split.splitterMoved.connect(lambda *_a: setattr(self, "_user_split", True))
        # the model's events (psygnal): the window redraws from the model, never the reverse
        ev = m.events
        ev.mesh.connect(self._on_mesh_changed)
        ev.descriptor.connect(self._on_descriptor_changed)
        ev.column.connect(self._on_column_added)
        ev.kind.connect(self._on_kind_changed)
        ev.scale.connect(self._on_scale_changed)
        ev.pick.connect(self.refresh)
        ev.camera.connect(self.reset_views)
        ev.display.connect(self.refresh)
        ev.ground_truth.connect(self._on_ground_truth_changed)
        ev.parameters.connect(self._on_parameters_changed)
        ev.correspondence.connect(self.refresh)
        ev.landmarks.connect(self.refresh)
        # the colour controls
        self.clip_box.activated.connect(self._on_clip_box)
        self.log_box.toggled.connect(lambda on: self._set_colour(log=on))
        self.lock_box.toggled.connect(lambda on: self._set_colour(lock=on))
        # the controls write into the model
        self.slider.valueChanged.connect(m.set_scale_index)
        self.kind_box.currentIndexChanged.connect(
            lambda i: m.set_kind(self.kind_box.itemData(i)))
        self.cmap_box.currentTextChanged.connect(m.set_colormap)
        self.range_box.currentIndexChanged.connect(lambda i: m.set_shared_range(i == 0))
        self.self_box.toggled.connect(m.set_self_dissimilarity)
        self.clear_btn.clicked.connect(lambda: m.set_pick(None))
        self.cancel_btn.clicked.connect(self.cancel_computation)
        # the jobs' reports
        q = self.queue
        q.started.connect(self._on_job_started)
        q.progress.connect(self._on_job_progress)
        q.column.connect(lambda job, i, v: m.add_column(job.slot, job.kind, i, v, job.inputs))
        q.finished.connect(self._on_job_finished)
        q.failed.connect(self._on_job_failed)
        q.cancelled.connect(self._on_job_cancelled)
        q.idle.connect(self._on_descriptors_idle)
        mq = self.map_queue
        mq.started.connect(self._on_map_started)
        mq.progress.connect(self._on_map_progress)
        mq.finished.connect(self._on_map_finished)
        mq.failed.connect(lambda _job, msg: self.error("Correspondence failed", msg))
        mq.cancelled.connect(lambda _job: self.info.setText(
            "Correspondence cancelled (F6 computes it again)."))
        mq.idle.connect(self._on_map_idle)

    # ================================================================= errors
    def error(self, title: str, message: str) -> None:
        """Tell the user (a dialog) and keep going; the scripted mode reads :attr:`errors`."""
        self.errors.append(message)
        self.errorRaised.emit(message)
        # the status line keeps it until the user does something else (a pick, a mesh)
        self._status_error = message
        self.info.setText(f"<span style='color:#b00'>{message}</span>")
        if self.interactive:
            QMessageBox.critical(self, title, message)

    # ================================================================= meshes
    def ask_open(self, slot: str) -> None:
        path, _ = QFileDialog.getOpenFileName(self, f"Open mesh {slot}", self._last_dir(),
                                              MESH_FILTER)
        if path:
            self._remember_dir(path)
            self.open_mesh(slot, path)

    def open_mesh(self, slot: str, path) -> bool:
        """Load a mesh file into a slot; a bad file shows a dialog and changes nothing."""
        path = str(path)
        try:
            mesh = dep_core.load_mesh(path)
        except dep_core.DepError as err:
            self.error("Cannot open mesh", str(err))
            return False
        except (OSError, ValueError, MemoryError) as err:
            self.error("Cannot open mesh", f"{path}: {err}")
            return False
        self.set_mesh(slot, mesh, path)
        self._add_recent(path)
        return True

    def set_mesh(self, slot: str, mesh, path: str | None = None) -> None:
        """Show ``mesh`` in ``slot`` and compute its descriptor (a running job for it stops)."""
        self.model.set_mesh(slot, mesh, path)  # -> _on_mesh_changed

    def _on_mesh_changed(self, slot: str) -> None:
        m = self.model
        mesh, path = m.meshes[slot], m.paths[slot]
        # the jobs for the old mesh stop, and nothing they report reaches the user (a late
        # failure would drop the new job's columns)
        self.queue.cancel(slot, report=False)
        self.map_queue.cancel(report=False)
        name = Path(path).name if path else mesh.name
        warn = f" — <span style='color:#a60'>{len(mesh.warnings)} warning(s)</span>" \
            if mesh.warnings else ""
        self.views[slot].set_mesh(
            mesh, f"<b>{slot}</b>: {name} — {mesh.n_vertices:,} vertices, "
                  f"{mesh.n_faces:,} faces{warn}")
        if mesh.warnings:
            self.views[slot].title.setToolTip("\n".join(mesh.warnings))
        self._frame(slot)
        other_slot = other(slot)
        if m.meshes[other_slot] is not None and \
                not np.allclose(m.view_direction(other_slot), self.views[other_slot]._direction):
            self._frame(other_slot)   # one direction for both views: A's sets it
        self._update_title()
        self._status_error = None
        self.compute_missing()
        self.refresh()

    def open_demo(self, pick: bool = True) -> bool:
        """Open the bundled pair with its identity ground truth (and, once computed, a pick)."""
        if not all(p.is_file() for p in DEMO_PAIR):
            self.info.setText("The demo meshes are missing: use File ▸ Open A / Open B.")
            return False
        if not all(self.open_mesh(s, p) for s, p in zip(SLOTS, DEMO_PAIR)):
            return False
        self.load_demo_ground_truth()
        if pick:
            # the tip of a hand: a vertex whose match is easy to judge at a glance
            self._demo_pick = int(np.argmax(self.model.meshes["A"].vertices[:, 0]))
            self._apply_demo_pick()
        return True

    def load_demo_ground_truth(self) -> None:
        """The demo pair shares its vertices (resources/make_demo.py): identity ground truth."""
        m = self.model
        n = m.meshes["A"].n_vertices
        if m.meshes["B"].n_vertices == n:
            m.set_ground_truth(np.arange(n), np.arange(n), "identity (demo pair)")
            self._gt_source = {"kind": "identity", "paths": []}

    def _apply_demo_pick(self) -> None:
        if self._demo_pick is not None and self.model.normalized() is not None:
            if self.model.pick is None:
                self.model.set_pick("A", self._demo_pick)
            self._demo_pick = None

    # ================================================================= computing
    def compute_missing(self) -> None:
        """Queue the current descriptor for every loaded mesh that lacks it."""
        m = self.model
        kind = m.kind
        try:
            spec = m.params.spec(kind)
        except dep_core.DepError as err:
            self.error("Bad parameters", str(err))
            return
        todo = m.missing(kind)
        if not todo:
            return
        n = [m.meshes[s].n_vertices for s in todo]
        secs = sum(estimate(k, kind)[0] for k in n)
        mem = max((estimate(k, kind)[1] or 0) for k in n)
        msg = (f"Computing {KIND_LABELS[kind]} for {' and '.join(todo)}: estimated "
               f"~{format_seconds(secs)}")
        proxies = [(s, proxy_size(k, kind)) for s, k in zip(todo, n)]
        if any(p for _s, p in proxies):
            msg += " on a proxy of about " + ", ".join(
                f"{p} vertices for {s}" for s, p in proxies if p) + " (over the memory budget)"
        if mem:
            msg += f", {format_bytes(mem)} of memory"
        self.info.setText(msg)
        for s in todo:
            m.begin_columns(s, kind, len(spec.column_names()))
            self.queue.submit(descriptor_job(s, m.meshes[s], spec, cache=self.cache,
                                             jobs=self.jobs))

    def cancel_computation(self) -> None:
        if self.map_queue.busy and not self.queue.busy:
            self.map_queue.cancel()   # the job stops at its next step
            return
        self.queue.cancel()
        self.info.setText("Computation cancelled (F5 computes again).")

    def _show_progress(self, on: bool) -> None:
        self.progress.setVisible(on)
        self.cancel_btn.setVisible(on)
        self.stage.setVisible(on)
        if not on:
            self.progress.setValue(0)

    def _on_job_started(self, job) -> None:
        self._show_progress(True)
        self.progress.setValue(0)
        self.progress.setFormat(f"{job.slot} · {KIND_LABELS.get(job.kind, job.kind)} %p%")
        self.stage.setText(f"{job.slot}: starting")

    def _on_job_progress(self, job, fraction, stage, left) -> None:
        self.progress.setValue(int(1000 * fraction))
        eta = f" — {format_seconds(left)} left" if left >= 0 else ""
        self.stage.setText(f"{job.slot}: {stage}{eta}")

    def _on_job_finished(self, job, result) -> None:
        slot, kind = job.slot, job.kind
        if not self.model.set_result(slot, kind, result, job.inputs):
            return  # for a mesh or parameters replaced meanwhile
        self._apply_demo_pick()
        src = "from the cache" if result.from_cache else \
            f"in {format_seconds(sum(result.timings.values()))}"
        via = "" if not result.proxy_size else (
            f", computed on a proxy of {result.proxy_size} vertices and interpolated to all "
            f"{self.model.meshes[slot].n_vertices}")
        self.info.setText(f"{KIND_LABELS.get(kind, kind)} of {slot} ready {src}{via}.")

    def _on_job_failed(self, job, message: str) -> None:
        self.model.drop_partial(job.slot, job.kind)
        self.error("Computation failed",
                   f"Computing {KIND_LABELS.get(job.kind, job.kind)} for mesh {job.slot} "
                   f"failed: {message}")
        self.refresh()

    def _on_job_cancelled(self, job) -> None:
        self.stage.setText(f"{job.slot}: cancelled")

    def _on_descriptor_changed(self, slot: str, kind: str) -> None:
        self._drop_stale_map_job()
        if kind == self.model.kind:
            self.schedule_refresh()

    def _on_column_added(self, slot: str, kind: str, q: int) -> None:
        # only the column on screen changes the picture: the GUI thread skips the others
        if kind == self.model.kind and q == self.model.scale_index:
            self.schedule_refresh()

    def _on_kind_changed(self, kind: str) -> None:
        if self.kind_box.currentData() != kind:
            self.kind_box.setCurrentIndex(KINDS.index(kind))
        self.compute_missing()
        self.refresh()

    def _on_ground_truth_changed(self) -> None:
        if self.model.ground_truth is None:
            self._gt_source = None
        self.refresh()

    def _on_parameters_changed(self) -> None:
        self._drop_stale_map_job()
        self.schedule_refresh()

    def _drop_stale_map_job(self) -> None:
        """A running correspondence whose descriptors were replaced is of no use: stop it."""
        job = self.map_queue.current
        if job is not None and not self.model.inputs_current(job.inputs):
            self.map_queue.cancel(report=False)

    # ================================================================= picking and display
    def on_vertex_picked(self, slot: str, index: int) -> None:
        self._status_error = None
        self.model.set_pick(slot, self.truth_marks.snapped(slot, index))

    def schedule_refresh(self) -> None:
        if not self._refresh_timer.isActive():
            self._refresh_timer.start()

    def refresh(self) -> None:
        """Redraw both views, the slider, the plot and the status line from the model."""
        m = self.model
        self._sync_controls()
        self._apply_scalars()
        best, truth = m.best_match(), m.true_match()
        # the heatmap's view now, the picked one (and the plot) once the event loop runs: a
        # click's answer is on screen after one frame; VTK's own render on the button release
        # then draws the picked view's marker and the deferred frame is dropped
        order = SLOTS if m.pick is None or m.pick[0] == "B" else SLOTS[::-1]
        for k, slot in enumerate(order):
            view = self.views[slot]
            if m.meshes[slot] is None:
                continue
            view.set_markers(
                pick=m.pick[1] if m.pick and m.pick[0] == slot else None,
                best=best[1] if best and best[0] == slot else None,
                truth=truth[1] if truth and truth[0] == slot else None)
            view.render() if k == 0 else view.render_soon()
        self._landmark_markers()
        self.truth_marks.redraw()
        self._update_params_note()
        self._update_status(best, truth)
        if not self._plot_pending:
            self._plot_pending = True
            QTimer.singleShot(0, self._deferred_plot)

    def _apply_scalars(self) -> None:
        m = self.model
        for slot, shown in m.displayed().items():
            self.views[slot].set_scalars(shown.values, shown.clim, m.colormap, shown.title,
                                         log=m.colour.log)
        note = m.range_note()
        self.range_split.setText(SPLIT_LABEL if note else "")
        self.range_split.setToolTip(note)

    def _on_scale_changed(self, _index: int) -> None:
        """A δ step: the colours and both frames now, the plot's marker line a little later.

        A single step draws both views before Qt repaints the slider, so the window is
        composed once with everything new: with a software OpenGL each composition of the
        window costs 10-15 ms, and drawing after the slider's repaint cost a second one. A
        step of a burst (within ``STEP_BURST_S`` of the previous) only sets the colours; its
        frames wait for the event loop, so a burst draws only the latest δ.
        """
        now = time.perf_counter()
        burst = now - self._last_step < STEP_BURST_S
        self._last_step = now
        self._sync_controls()
        self._apply_scalars()
        for slot in SLOTS:
            if self.model.meshes[slot] is not None:
                view = self.views[slot]
                view.render_soon() if burst else view.render()
        self._update_status(self.model.best_match(), self.model.true_match())
        self._plot_timer.start()

    def _deferred_plot(self) -> None:
        """The descriptor plot of the current pick (matplotlib: after the heatmap's frame)."""
        self._plot_pending = False
        m = self.model
        self._update_plot(m.best_match(), m.true_match())

    def _sync_controls(self) -> None:
        m = self.model
        n = m.n_columns()
        self.slider.blockSignals(True)
        self.slider.setRange(0, max(n - 1, 0))
        self.slider.setValue(m.scale_index)
        self.slider.setTickInterval(1 if n <= 32 else 10)
        self.slider.blockSignals(False)
        self.scale_label.setText(m.scale_label())
        self.lock_box.setText(f"Lock over {SCALE_SYMBOLS[m.kind]}")  # the same text: a no-op
        if self.cmap_box.currentText() != m.colormap:
            self.cmap_box.setCurrentText(m.colormap)
        for act in self.cmap_group.actions():
            act.setChecked(act.text() == m.colormap)
        self.clear_btn.setEnabled(m.pick is not None)
        both = m.normalized() is not None
        for k in ("exp_map", "exp_nn", "polyscope"):
            self.actions_[k].setEnabled(both)
        self.actions_["fmap"].setEnabled(m.can_compute_correspondence()
                                         and not self.map_queue.busy)
        have_map = m.correspondence is not None
        self.actions_["show_map"].setEnabled(have_map)
        self.actions_["show_map"].setChecked(m.show_map)
        self.actions_["exp_fmap"].setEnabled(have_map)
        self.actions_["exp_a"].setEnabled(m.result("A") is not None)
        self.actions_["exp_b"].setEnabled(m.result("B") is not None)
        for k in ("gt_identity", "gt_vts", "gt_map"):
            self.actions_[k].setEnabled(all(m.meshes[x] is not None for x in SLOTS))
        self.actions_["map_error"].setEnabled(m.show_map)
        self.actions_["map_error"].setChecked(m.map_view == "error")
        self.actions_["pairs"].setEnabled(have_map or both)
        c = m.colour
        for box, on in ((self.log_box, c.log), (self.lock_box, c.lock)):
            if box.isChecked() != on:
                box.blockSignals(True)
                box.setChecked(on)
                box.blockSignals(False)
        clip = 0 if (c.mode == "percentile" and (c.low_pct, c.high_pct) == (1.0, 99.0)) else \
            1 if c.mode == "minmax" else 2
        self.clip_box.setCurrentIndex(clip)
        self.clip_box.setItemText(2, "Custom…" if clip != 2 else
                                  c.describe().replace("range ", "").split(",")[0] + " …")
        for act in self.up_group.actions():
            act.setChecked(act.data() == m.up)
        best = m.best_match()
        self.look_btns["pick"].setEnabled(m.pick is not None)
        self.look_btns["best"].setEnabled(best is not None)
        self.look_btns["truth"].setEnabled(m.true_match() is not None)
        self.actions_["landmark_add"].setEnabled(m.pick is not None)
        for k in ("landmarks_save", "landmarks_clear"):
            self.actions_[k].setEnabled(bool(m.landmarks))
        have = [s for s in SLOTS if m.meshes[s] is not None]
        self.actions_["fig_a"].setEnabled("A" in have)
        self.actions_["fig_b"].setEnabled("B" in have)
        self.actions_["fig_sweep"].setEnabled(bool(have) and all(m.values(s) is not None
                                                                  for s in have))
        self.actions_["session_save"].setEnabled(bool(have))

    def _update_plot(self, best, truth) -> None:
        s = self.model
        curve = s.map_error_curve() if s.show_map else None
        if curve is not None:
            mean = s.map_mean_error()
            self.plot.show_error_curve(curve[0], curve[1], mean)
            return
        if s.pick is None:
            if not self.plot.empty or self.plot.message:
                self.plot.show_curves(None, None, None, None, "")
            return
        slot, i = s.pick
        vals = s.values(slot)
        if vals is None or not np.isfinite(vals[i]).any():
            self.plot.show_message(f"{KIND_LABELS[s.kind]} of {slot} is not computed yet"
                                   + (" (computing…)" if self.queue.busy else " (F5)"))
            return
        x = list(s.scales()) if s.kind == "dep" else list(range(1, s.n_columns() + 1))
        picked = vals[i]
        bvals = s.values(best[0])[best[1]] if best else None
        tvals = s.values(truth[0])[truth[1]] if truth and s.values(truth[0]) is not None else None
        cur = x[s.scale_index] if s.scale_index < len(x) else None
        self.plot.show_curves(
            x, picked, bvals, tvals,
            "δ" if s.kind == "dep" else ("time index (log-spaced)" if s.kind == "hks"
                                         else "energy index"),
            labels=(f"picked {slot}:{i}", f"best match {best[0]}:{best[1]}" if best else "",
                    f"true match {truth[0]}:{truth[1]}" if truth else ""),
            current=cur, logx=s.kind == "dep")
        self.plot.set_ylabel(KIND_LABELS[s.kind])

    def _update_status(self, best, truth) -> None:
        s = self.model
        if s.pick is None:
            if self._status_error:
                self.info.setText(f"<span style='color:#b00'>{self._status_error}</span>")
            elif s.show_map and s.correspondence is not None:
                self.info.setText(self._map_status())
            elif self._showing_pick or not self.info.text():
                # the line described a pick that is gone: say what to do instead (other
                # messages, e.g. a job's report, stay)
                gt = f"Ground truth: {s.gt_label}. " if s.ground_truth is not None else ""
                self.info.setText(f"{gt}Click a vertex to see its descriptor distances.")
            self._showing_pick = False
            return
        self._status_error = None
        self._showing_pick = True
        slot, i = s.pick
        p = s.meshes[slot].vertices[i]
        vals = s.values(slot)
        parts = [f"<b>{slot}:{i}</b>", f"({p[0]:.4g}, {p[1]:.4g}, {p[2]:.4g})"]
        if vals is not None and s.scale_index < vals.shape[1] and \
                np.isfinite(vals[i, s.scale_index]):
            at = f"DEP at {s.scale_label()}" if s.kind == "dep" else \
                s.scale_label(slot=slot)
            parts.append(f"{at}: {vals[i, s.scale_index]:.6g}")
            res = s.result(slot)
            if res is not None and res.proxy_size:
                parts.append(f"(on a proxy of {res.proxy_size} vertices)")
        else:
            parts.append(f"{KIND_LABELS[s.kind]} of {slot} not computed yet")
        if best is not None:
            parts.append(f"best match {best[0]}:{best[1]} (distance {best[2]:.4g})")
        if truth is not None:
            err = s.match_error()
            verdict = "" if err is None else f" — geodesic error <b>{err:.4f}</b>"
            parts.append(f"true match {truth[0]}:{truth[1]}{verdict}")
        elif s.ground_truth is not None:
            parts.append(self.truth_marks.no_truth_text(slot, i))
        hidden = [f"{sl}: {', '.join(self.views[sl].hidden)} hidden" for sl in SLOTS
                  if self.views[sl].hidden]
        parts += hidden
        if s.show_map:
            parts.append(self._map_status())
        parts += [f"{sl} {self.views[sl].display_note}" for sl in SLOTS
                  if self.views[sl].display_note]
        self.info.setText("  ·  ".join(parts))

    def _map_status(self) -> str:
        s = self.model
        mean = s.map_mean_error()
        text = f"Correspondence A → B ({s.correspondence.inputs.label})"
        if mean is not None:
            text += f": mean geodesic error <b>{mean:.3g}</b> (/sqrt area)"
        elif s.ground_truth is None:
            text += ": load a ground truth for its error"
        return text

    # ================================================================= views and cameras
    def _frame(self, slot: str, render: bool = True) -> None:
        """Frame the view of ``slot`` whole, from the common direction, its up upward."""
        m = self.model
        if m.meshes[slot] is None:
            return
        from .model.camera import axis_vector

        self.views[slot].reset_view(render=render, direction=m.view_direction(slot),
                                    up=axis_vector(m.up_axis(slot)))

    def reset_views(self) -> None:
        """Both views framed whole from the same direction, the up axis upward (R)."""
        for slot in SLOTS:
            self._frame(slot)

    def set_up_axis(self, choice: str) -> None:
        self.model.set_up(choice)      # -> camera event -> reset_views
        self._sync_controls()

    def look_at(self, what: str) -> bool:
        """Turn the view holding the pick ('pick'), its best match ('best') or its true match
        ('truth') so that the marker faces the camera, unhidden (the shape stays framed)."""
        m = self.model
        target = {"pick": m.pick, "best": (m.best_match() or (None, None))[:2],
                  "truth": m.true_match()}[what]
        if not target or target[0] is None:
            self.info.setText({"pick": "Nothing is picked: click a vertex first.",
                               "best": "No best match yet: pick a vertex once both "
                                       "descriptors are computed.",
                               "truth": "No true match: load a ground truth (File ▸ Load "
                                        "correspondence) and pick a vertex."}[what])
            return False
        slot, index = target
        self.views[slot].turn_to_show([index])
        if self._linked:
            self._follow(slot)
        return True

    def turn_to_pick(self) -> None:
        """Each view turned so that its markers (the pick; the best and true match) show."""
        m = self.model
        if m.pick is None:
            return
        best, truth = m.best_match(), m.true_match()
        for slot in SLOTS:
            marks = []
            if m.pick[0] == slot:
                marks.append(m.pick[1])
            if best and best[0] == slot:
                marks.append(best[1])
            if truth and truth[0] == slot:
                marks.append(truth[1])
            if marks:   # the current direction first: a view that shows them stays put
                v = self.views[slot]
                v.turn_to_show(marks, prefer=v.current_camera().direction)

    def set_linked_cameras(self, on: bool) -> None:
        """Rotate and zoom both views together, each keeping its own shape framed: the other
        view follows the direction, the up and the zoom relative to its framing (shapes of
        different sizes both stay whole)."""
        self._linked = bool(on)
        self.actions_["link"].setChecked(self._linked)
        if not getattr(self, "_link_observers", False):
            for me in SLOTS:
                self.views[me].plotter.iren.interactor.AddObserver(
                    "InteractionEvent", lambda *_a, me=me: self._linked and self._follow(me))
                self.views[me].cameraMoved.connect(
                    lambda me=me: self._linked and not self._following and self._follow(me))
            self._link_observers = True
        if self._linked:
            src = "A" if self.model.meshes["A"] is not None else "B"
            self._follow(src)

    def _follow(self, src: str) -> None:
        """The other view takes ``src``'s direction, up and relative zoom."""
        from .model import camera as cam

        dst = other(src)
        a, b = self.views[src], self.views[dst]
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

    # ================================================================= ground truth
    def ask_correspondence(self, kind: str) -> None:
        d = self._last_dir()
        if kind == "vts":
            pa, _ = QFileDialog.getOpenFileName(self, "Correspondence of A (.vts)", d,
                                                "VTS (*.vts);;All files (*)")
            if not pa:
                return
            self._remember_dir(pa)
            pb, _ = QFileDialog.getOpenFileName(self, "Correspondence of B (.vts)",
                                                str(Path(pa).parent),
                                                "VTS (*.vts);;All files (*)")
            if pb:
                self.load_correspondence(pa, pb, "vts")
        else:
            pa, _ = QFileDialog.getOpenFileName(self, "Map A → B (0-based, line i = target of "
                                                "vertex i)", d, "All files (*)")
            if pa:
                self._remember_dir(pa)
                self.load_correspondence(pa, None, "map")

    def load_correspondence(self, path_a: str | None = None, path_b: str | None = None,
                            kind: str | None = None) -> bool:
        s = self.model
        if s.meshes["A"] is None or s.meshes["B"] is None:
            self.error("Cannot load correspondence", "Load both meshes first.")
            return False
        try:
            src, tgt = dep_core.load_correspondence(path_a, path_b, kind, n_a=s.meshes["A"].n_vertices,
                                           n_b=s.meshes["B"].n_vertices)
            label = kind or "map"
            if path_a:
                label += ": " + " + ".join(Path(p).name for p in (path_a, path_b) if p)
            s.set_ground_truth(src, tgt, f"{label} ({len(src):,} points)")
            self._gt_source = {"kind": kind or "map",
                               "paths": [str(Path(p).resolve()) for p in (path_a, path_b) if p]}
        except dep_core.DepError as err:
            self.error("Cannot load correspondence", str(err))
            return False
        cover = self.truth_marks.coverage()   # a partial one: how much, and its points shown
        self.info.setText(f"Ground truth loaded: {s.gt_label}." +
                          (f" {cover}: shown as pale-green points." if cover else ""))
        return True

    # ================================================================= exports
    def _ask_save(self, title: str, name: str, filt: str = "CSV (*.csv)") -> str | None:
        path, _ = QFileDialog.getSaveFileName(self, title, str(Path(self._last_dir()) / name), filt)
        if path:
            self._remember_dir(path)
        return path or None

    def _stem(self, slot: str) -> str:
        p = self.model.paths[slot]
        return Path(p).stem if p else (self.model.meshes[slot].name or slot)

    def _export(self, what: str, fn) -> bool:
        try:
            written = fn()
        except (dep_core.DepError, OSError) as err:
            self.error("Export failed", f"Exporting {what} failed: {err}")
            return False
        self.info.setText(f"Wrote {written[0] if written else what}.")
        return True

    def export_descriptors(self, slot: str, path: str | None = None) -> bool:
        """Write the current descriptor of ``slot`` as CSV in the ``dep compute`` format."""
        res = self.model.result(slot)
        if res is None:
            self.error("Export failed", f"Mesh {slot} has no {KIND_LABELS[self.model.kind]} yet.")
            return False
        path = path or self._ask_save(f"Export descriptors of {slot}",
                                      f"{self._stem(slot)}_{self.model.kind}.csv")
        if not path:
            return False
        return self._export(f"the descriptors of {slot}", lambda: dep_core.export_descriptors(
            path, self.model.meshes[slot], res))

    def export_dissimilarity(self, path: str | None = None) -> bool:
        s = self.model
        if s.pick is None:
            self.error("Export failed", "Pick a vertex first: the map is the distance to it.")
            return False
        target = other(s.pick[0])
        d = s.dissimilarity_map(target)
        if d is None:
            self.error("Export failed", "The descriptors of both meshes are not ready yet.")
            return False
        path = path or self._ask_save("Export dissimilarity map",
                                      f"{self._stem(target)}_dissimilarity_{s.pick[0]}"
                                      f"{s.pick[1]}.csv")
        if not path:
            return False
        extra = {"picked": {"mesh": s.pick[0], "vertex": s.pick[1]}, "descriptor": s.kind,
                 "normalization": s.normalization()}
        return self._export("the dissimilarity map", lambda: dep_core.export_scalar_map(
            path, s.meshes[target], d, "dissimilarity", extra=extra))

    def export_matches(self, path: str | None = None) -> bool:
        s = self.model
        m = s.matches()
        if m is None:
            self.error("Export failed", "The descriptors of both meshes are not ready yet.")
            return False
        path = path or self._ask_save("Export nearest-neighbour matches",
                                      f"{self._stem('A')}_to_{self._stem('B')}_nn.csv")
        if not path:
            return False
        extra = {"A": s.paths["A"], "B": s.paths["B"], "method": "nn", "descriptor": s.kind,
                 "normalization": s.normalization()}
        return self._export("the matches", lambda: dep_core.export_matches(
            path, m[0], m[1], m[2], extra=extra))

    # ================================================================= correspondence
    def compute_correspondence(self, wait: bool = False) -> bool:
        """Start the correspondence job A → B from every descriptor computed on both meshes."""
        inputs = self.model.correspondence_inputs()
        if inputs is None:
            self.error("Cannot compute the correspondence",
                       "Load both meshes and compute their descriptors first.")
            return False
        if self.map_queue.busy:
            return False
        self.map_queue.submit(correspondence_job(inputs))
        self.info.setText(f"Computing the correspondence A → B from {inputs.label}…")
        self._sync_controls()
        if wait:
            from PySide6.QtCore import QEventLoop
            from PySide6.QtWidgets import QApplication

            if self.map_queue.busy:
                loop = QEventLoop()
                self.map_queue.idle.connect(loop.quit)
                loop.exec()
                self.map_queue.idle.disconnect(loop.quit)
            QApplication.processEvents()
        return True

    def _on_map_started(self, _job) -> None:
        if not self.queue.busy:     # the status bar's bar and Cancel belong to this job now
            self._show_progress(True)
            self.progress.setValue(0)
            self.progress.setFormat("correspondence %p%")

    def _on_map_progress(self, _job, fraction: float, stage: str, _left: float) -> None:
        if self.queue.busy:         # a descriptor job owns the bar
            return
        self.progress.setValue(int(1000 * fraction))
        self.stage.setText(f"correspondence: {stage}")

    def _on_map_finished(self, job, correspondence) -> None:
        m = self.model
        if not m.set_correspondence(job.inputs, correspondence):
            self.info.setText("The correspondence was dropped: its meshes or descriptors "
                              "changed while it was computed (F6 computes it again).")
            return
        m.set_show_map(True)
        c = m.correspondence
        self.info.setText(f"Correspondence A → B from {job.inputs.label} in "
                          f"{correspondence.seconds:.1f} s (functional map, operator "
                          f"{c.operator.upper()}). View ▸ Show correspondence toggles it.")

    def _on_descriptors_idle(self) -> None:
        """The status bar's bar and Cancel go to a correspondence still running, else away."""
        if self.map_queue.busy:
            self._on_map_started(None)
        else:
            self._show_progress(False)

    def _on_map_idle(self) -> None:
        if not self.queue.busy:
            self._show_progress(False)
        self._sync_controls()

    def set_show_map(self, on: bool) -> None:
        self.model.set_show_map(on)
        self._sync_controls()  # the action's check mark, when the model said no

    def export_correspondence(self, path: str | None = None) -> bool:
        """Write the map A → B as ``source,target,distance`` CSV (the ``dep match`` format)."""
        c = self.model.correspondence
        if c is None:
            self.error("Export failed", "Compute the correspondence first.")
            return False
        path = path or self._ask_save("Export correspondence map",
                                      f"{self._stem('A')}_to_{self._stem('B')}_fmap.csv")
        if not path:
            return False
        extra = c.export_extra(dict(self.model.paths))
        return self._export("the correspondence", lambda: dep_core.export_matches(
            path, np.arange(len(c.target)), c.target, c.distance, extra=extra))

    def grab_image(self) -> QImage:
        """The whole window as the user sees it, with the 3D views' GL content painted in."""
        pix: QPixmap = self.grab()
        painter = QPainter(pix)
        ratio = pix.devicePixelRatio() or 1.0
        for view in self.views.values():
            widget = view.plotter.interactor
            img = np.ascontiguousarray(view.image()[..., :3])
            h, w = img.shape[:2]
            qimg = QImage(img.data, w, h, 3 * w, QImage.Format_RGB888).copy()
            top_left = widget.mapTo(self, QPoint(0, 0))
            qimg = qimg.scaled(int(widget.width() * ratio), int(widget.height() * ratio),
                               Qt.IgnoreAspectRatio, Qt.SmoothTransformation)
            qimg.setDevicePixelRatio(ratio)
            painter.drawImage(top_left.x(), top_left.y(), qimg)
        painter.end()
        return pix.toImage()

    def save_screenshot(self, path: str | None = None) -> bool:
        path = path or self._ask_save("Save screenshot", "dep_viewer.png", "PNG (*.png)")
        if not path:
            return False
        data = QByteArray()
        buf = QBuffer(data)
        buf.open(QIODevice.WriteOnly)
        ok = self.grab_image().save(buf, "PNG")
        buf.close()
        if not ok:
            self.error("Screenshot failed", f"{path}: cannot encode the window as PNG")
            return False
        png = bytes(data.data())
        try:
            dep_core.atomic_write(path, lambda fh: fh.write(png))
        except dep_core.DepError as err:   # ExportError: "<file>: <problem>"
            self.error("Screenshot failed", str(err))
            return False
        self.info.setText(f"Saved {path}.")
        return True

    # ================================================================= parameters, polyscope
    def edit_parameters(self) -> None:
        dlg = panels.ParametersDialog(self.model.params, self)
        if not dlg.exec():   # a bad value keeps the dialog open (panels.ParametersDialog)
            return
        self.apply_parameters(dlg.value)

    def apply_parameters(self, params) -> None:
        if params == self.model.params:
            return
        self.queue.cancel(report=False)    # jobs for the old parameters
        self.model.set_parameters(params)  # drops what the new parameters make stale
        if self.use_settings:
            panels.save_parameters(params)
        self.compute_missing()
        self.refresh()

    def inspect_in_polyscope(self) -> None:
        s = self.model
        ra, rb = s.result("A"), s.result("B")
        if ra is None or rb is None:
            self.error("Polyscope", "Both descriptors must be computed first.")
            return
        try:
            from .polyscope_view import inspector_frames, launch_inspector

            dis, side = None, "A"
            if s.pick is not None:
                side = s.pick[0]
                dis = (s.dissimilarity_map(other(side)), s.pick[1])
            m = s.matches()
            self._polyscope = launch_inspector(
                s.meshes["A"], s.meshes["B"], ra.values, rb.values, list(ra.columns),
                dissimilarity=dis, matches=None if m is None else m[1], pick_side=side,
                frames=inspector_frames(s))
        except ImportError as err:
            self.error("Polyscope", f"The polyscope inspector is not available: {err}")
        except Exception as err:  # noqa: BLE001 (the inspector is optional: never take the viewer down)
            self.error("Polyscope", f"Cannot start the polyscope inspector: {err}")
        else:
            self.info.setText("Polyscope inspector started in its own window.")

    # ================================================================= recent files, drops
    def _last_dir(self) -> str:
        """The folder of the last file chosen in a dialog (this session, else the saved one),
        else the folder of a loaded mesh, else home."""
        if self._dir and Path(self._dir).is_dir():
            return self._dir
        if self.use_settings:
            saved = str(panels.settings().value("last_dir", "") or "")
            if saved and Path(saved).is_dir():
                return saved
        for slot in SLOTS:
            if self.model.paths[slot]:
                return str(Path(self.model.paths[slot]).parent)
        return str(Path.home())

    def _remember_dir(self, path: str) -> None:
        folder = str(Path(path).resolve().parent)
        self._dir = folder
        if self.use_settings:
            panels.settings().setValue("last_dir", folder)

    def _recent(self) -> list[str]:
        if not self.use_settings:
            return []
        val = panels.settings().value("recent", []) or []
        return [str(v) for v in (val if isinstance(val, list) else [val])]

    def _add_recent(self, path: str) -> None:
        if not self.use_settings:
            return
        path = str(Path(path).resolve())
        items = [path] + [p for p in self._recent() if p != path]
        panels.settings().setValue("recent", items[:MAX_RECENT])
        self._update_recent_menus()

    def _update_recent_menus(self) -> None:
        items = self._recent()
        for slot, menu in self.recent_menus.items():
            menu.clear()
            for p in items:
                act = menu.addAction(p)
                act.triggered.connect(lambda _=False, sl=slot, pp=p: self.open_mesh(sl, pp))
            menu.setEnabled(bool(items))

    def dragEnterEvent(self, event) -> None:  # noqa: N802 - Qt API
        if event.mimeData().hasUrls():
            event.acceptProposedAction()

    def dropEvent(self, event) -> None:  # noqa: N802 - Qt API
        paths = [u.toLocalFile() for u in event.mimeData().urls() if u.isLocalFile()]
        if not paths:
            return
        if len(paths) >= 2:
            self.open_mesh("A", paths[0])
            self.open_mesh("B", paths[1])
        else:
            pos = event.position().toPoint()
            b = self.views["B"]
            slot = "B" if b.geometry().contains(b.parentWidget().mapFrom(self, pos)) else "A"
            self.open_mesh(slot, paths[0])
        event.acceptProposedAction()

    # ================================================================= colour
    def _set_colour(self, **changes) -> bool:
        try:
            self.model.set_colour(self.model.colour.with_(**changes))
        except ValueError as err:
            self.error("Colour range", str(err))
            self._sync_controls()
            return False
        return True

    def _on_clip_box(self, index: int) -> None:
        if index == 0:
            self._set_colour(mode="percentile", low_pct=1.0, high_pct=99.0)
        elif index == 1:
            self._set_colour(mode="minmax")
        else:
            self.ask_colour_range()

    def ask_colour_range(self) -> None:
        dlg = dialogs.ColourDialog(self.model.colour, self)
        if dlg.exec():
            self.model.set_colour(dlg.value)
        self._sync_controls()

    # ================================================================= rendering
    def set_rendering(self, style: str | None = None, flat: bool | None = None,
                      backface: bool | None = None) -> None:
        """Surface / surface with edges / wireframe, flat shading, coloured back faces."""
        for v in self.views.values():
            v.set_style(style, flat, backface)
        view = self.views["A"]
        for act in self.style_group.actions():
            act.setChecked(act.data() == view.style)
        self.actions_["flat"].setChecked(view.flat)
        self.actions_["backface"].setChecked(view.backface)

    def next_style(self) -> None:
        i = STYLES.index(self.views["A"].style)
        self.set_rendering(style=STYLES[(i + 1) % len(STYLES)])

    # ================================================================= help
    def show_shortcuts(self) -> None:
        self._message("Keyboard shortcuts", dialogs.shortcuts_html())

    def show_about(self) -> None:
        self._message("About DEP Viewer", dialogs.about_text())

    def _message(self, title: str, html: str) -> None:
        self.last_message = (title, html)
        if self.interactive:
            QMessageBox.information(self, title, html)   # rich text: detected by Qt

    # ================================================================= parameters note
    def reset_parameters(self) -> None:
        """Back to the library defaults (and recompute what they change)."""
        from .model import Parameters

        self.apply_parameters(Parameters())
        self.info.setText("Parameters reset to the defaults.")

    def _update_params_note(self) -> None:
        diff = self.model.params.differences()
        self.params_note.setText("Non-default parameters: " + "; ".join(diff) if diff else "")
        self.params_note.setVisible(bool(diff))
        self.params_reset.setVisible(bool(diff))
        self.actions_["params_reset"].setEnabled(bool(diff))
        self._update_title()

    def _update_title(self) -> None:
        m = self.model
        names = [Path(p).name if p else (mm.name if mm else "–")
                 for p, mm in ((m.paths[s], m.meshes[s]) for s in SLOTS)]
        title = "DEP Viewer"
        if any(m.meshes[s] is not None for s in SLOTS):
            title += f" — {names[0]}  ↔  {names[1]}"
        if m.params.differences():
            title += "  [non-default parameters]"
        self.setWindowTitle(title)

    # ================================================================= map display
    def set_map_error(self, on: bool) -> None:
        m = self.model
        if on and m.ground_truth is None:
            self.info.setText("The map's error needs a ground truth (File ▸ Load "
                              "correspondence).")
        m.set_map_view("error" if on else "pattern")
        self._sync_controls()

    def show_matched_pairs(self, n_lines: int = 60) -> object | None:
        """A and B side by side in a window, lines between a sample of matched pairs (the
        correspondence when there is one, else the nearest-neighbour matches)."""
        from .pairs_view import PairsWindow

        m = self.model
        if m.correspondence is not None:
            target, label = m.correspondence.target, "correspondence (functional map)"
        else:
            nn = m.matches()
            if nn is None:
                self.error("Matched pairs", "Compute the descriptors of both meshes (or the "
                                            "correspondence) first.")
                return None
            target, label = nn[1], f"nearest neighbours in {KIND_LABELS[m.kind]}"
        err = m.map_error() if m.correspondence is not None else None
        self._pairs = PairsWindow(m.meshes["A"], m.meshes["B"], target, label,
                                  n_lines=n_lines, error=err, parent=self,
                                  up=self.views["A"]._up, direction=self.views["A"]._direction)
        self._pairs.show()
        return self._pairs

    # ================================================================= landmarks
    def add_landmark(self) -> bool:
        m = self.model
        if m.pick is None:
            self.info.setText("Pick a vertex first (click it, or G to go to a vertex id).")
            return False
        if m.add_landmark(*m.pick):
            self.info.setText(f"Landmark {len(m.landmarks)}: {m.pick[0]}:{m.pick[1]}.")
            self.tabs.setCurrentWidget(self.landmark_panel)
        return True

    def ask_go_to_vertex(self) -> None:
        m = self.model
        sizes = {s: (m.meshes[s].n_vertices if m.meshes[s] is not None else 0) for s in SLOTS}
        if not any(sizes.values()):
            self.error("Go to vertex", "Open a mesh first.")
            return
        dlg = dialogs.GoToVertexDialog(sizes, m.pick[0] if m.pick else "A", self)
        if dlg.exec():
            self.go_to_vertex(*dlg.value, landmark=dlg.landmark.isChecked())

    def go_to_vertex(self, slot: str, index: int, landmark: bool = False) -> bool:
        """Pick vertex ``index`` of ``slot`` and turn its view to it."""
        try:
            self.model.set_pick(slot, index)
        except IndexError as err:
            self.error("Go to vertex", str(err))
            return False
        if landmark:
            self.model.add_landmark(slot, index)
        self.look_at("pick")
        return True

    def save_landmarks(self, path: str | None = None) -> bool:
        from .model.files import landmarks_csv

        m = self.model
        if not m.landmarks:
            self.error("Save landmarks", "There are no landmarks (L adds the pick).")
            return False
        path = path or self._ask_save("Save landmarks", "landmarks.csv")
        if not path:
            return False
        text = landmarks_csv(m.landmarks)
        return self._export("the landmarks", lambda: (dep_core.atomic_write(
            path, lambda fh: fh.write(text.encode())), [path])[1])

    def load_landmarks(self, path: str | None = None) -> bool:
        """Read slot,vertex CSV; a bad file is a dialog and the landmarks stay as they were."""
        from .model.files import FileFormatError, read_landmarks

        m = self.model
        if path is None:
            path, _ = QFileDialog.getOpenFileName(self, "Load landmarks", self._last_dir(),
                                                  "CSV (*.csv);;All files (*)")
            if not path:
                return False
            self._remember_dir(path)
        sizes = {s: (m.meshes[s].n_vertices if m.meshes[s] is not None else None)
                 for s in SLOTS}
        try:
            lms = read_landmarks(path, sizes)
        except FileFormatError as err:
            self.error("Cannot load landmarks", str(err))
            return False
        m.set_landmarks(lms)
        self.tabs.setCurrentWidget(self.landmark_panel)
        self.info.setText(f"Loaded {len(lms)} landmark(s) from {Path(path).name}.")
        return True

    def _landmark_markers(self) -> None:
        m = self.model
        rows = m.landmark_rows() if m.landmarks else []
        for slot in SLOTS:
            own = [r["vertex"] for r in rows if r["slot"] == slot]
            matched = [r["best"][1] for r in rows if r["best"] and r["best"][0] == slot]
            if m.meshes[slot] is not None:
                self.views[slot].set_landmarks(own, matched)
        self.landmark_panel.refresh()

    # ================================================================= figures
    def export_view(self, slot: str, path: str | None = None,
                    size: tuple[int, int] | None = None,
                    transparent: bool | None = None, style: str | None = None) -> bool:
        """One view as PNG at ``size`` (asked when not given), optionally transparent."""
        from . import figures

        view = self.views[slot]
        if view.surface is None:
            self.error("Export failed", f"View {slot} shows no mesh.")
            return False
        if size is None:
            w = view.plotter.interactor
            dlg = dialogs.FigureDialog(f"View {slot} as PNG", (2 * w.width(), 2 * w.height()),
                                       parent=self)
            if not dlg.exec():
                return False
            size, transparent, style = (dlg.value[k] for k in ("size", "transparent", "style"))
        path = path or self._ask_save(f"Save view {slot}", f"{self._stem(slot)}_view.png",
                                      "PNG (*.png)")
        if not path:
            return False

        def write():
            figures.write_png(path, figures.render_view(view, size, bool(transparent), style))
            return [path]

        return self._export(f"view {slot}", write)

    def export_sweep(self, path: str | None = None, size: tuple[int, int] | None = None,
                     fps: int | None = None, style: str | None = None,
                     wait: bool | None = None) -> bool:
        """Both views side by side, one frame per scale (GIF or MP4 by the extension), as a
        job (app.sweep_export); a caller that names the file waits for it (``wait``)."""
        from .sweep_export import start_sweep

        m = self.model
        shown = [s for s in SLOTS if m.meshes[s] is not None]
        if not shown or any(m.values(s) is None for s in shown):
            self.error("Export failed", "Compute the descriptors first: the animation steps "
                                        "through their scales.")
            return False
        wait = path is not None if wait is None else wait
        if size is None:
            w = self.views["A"].plotter.interactor
            dlg = dialogs.FigureDialog("δ sweep animation", (w.width(), w.height()),
                                       animation=True, parent=self)
            if not dlg.exec():
                return False
            size, fps, style = dlg.value["size"], dlg.value["fps"], dlg.value["style"]
        path = path or self._ask_save("Save δ sweep", "dep_sweep.gif",
                                      "GIF (*.gif);;MP4 (*.mp4)")
        if not path:
            return False
        return start_sweep(self, path, size, fps or 4, style, wait=wait)

    def export_plot(self, path: str | None = None) -> bool:
        from . import figures

        path = path or self._ask_save("Save plot", "dep_plot.png", "PNG (*.png);;SVG (*.svg)")
        if not path:
            return False

        def write():
            figures.save_plot(self.plot.figure, path)
            return [path]

        return self._export("the plot", write)

    # ================================================================= sessions
    def session_state(self):
        """What is on screen as a :class:`~app.model.files.Session`."""
        from .model.files import Session

        m = self.model
        v = self.views["A"]
        return Session(
            meshes={s: m.paths[s] for s in SLOTS if m.paths[s]},
            ground_truth=self._gt_source, parameters=m.params, descriptor=m.kind,
            scale_index=m.scale_index, pick=m.pick, landmarks=m.landmarks,
            colormap=m.colormap, shared_range=m.shared_range,
            self_dissimilarity=m.self_dissimilarity, up=m.up, colour=m.colour,
            style=v.style, flat=v.flat, backface=v.backface, show_map=m.show_map,
            map_view=m.map_view,
            cameras={s: self.views[s].current_camera() for s in SLOTS
                     if m.meshes[s] is not None})

    def save_session(self, path: str | None = None) -> bool:
        from .model.files import session_json

        m = self.model
        unsaved = [s for s in SLOTS if m.meshes[s] is not None and not m.paths[s]]
        if unsaved:
            self.error("Save session", f"Mesh {', '.join(unsaved)} has no file: a session "
                                       "refers to mesh files.")
            return False
        path = path or self._ask_save("Save session", "session.dep.json",
                                      "DEP Viewer session (*.json)")
        if not path:
            return False
        text = session_json(self.session_state(), where=path)
        return self._export("the session", lambda: (dep_core.atomic_write(
            path, lambda fh: fh.write(text.encode())), [path])[1])

    def open_session(self, path: str | None = None, wait: bool = True) -> bool:
        """Restore a session: every entry is checked and every mesh read before anything on
        screen changes; a bad file is one dialog and the window stays as it was."""
        from .model.files import FileFormatError, read_session

        if path is None:
            path, _ = QFileDialog.getOpenFileName(self, "Open session", self._last_dir(),
                                                  "DEP Viewer session (*.json);;All files (*)")
            if not path:
                return False
            self._remember_dir(path)
        try:
            sess = read_session(path)
            meshes = {}
            for slot, mp in sess.meshes.items():
                try:
                    meshes[slot] = dep_core.load_mesh(mp)
                except (dep_core.DepError, OSError, ValueError) as err:
                    raise FileFormatError(f"{path}: mesh {slot}: {err}") from None
            for slot, i in ([sess.pick] if sess.pick else []) + list(sess.landmarks):
                if slot not in meshes or i >= meshes[slot].n_vertices:
                    n = meshes[slot].n_vertices if slot in meshes else 0
                    raise FileFormatError(f"{path}: vertex {slot}:{i} is not on mesh {slot} "
                                          f"({n} vertices)")
        except FileFormatError as err:
            self.error("Cannot open session", str(err))
            return False
        return self.apply_session(sess, meshes, wait=wait, source=path)

    def apply_session(self, sess, meshes: dict, wait: bool = True, source: str = "") -> bool:
        m = self.model
        self.queue.cancel(report=False)
        m.set_up(sess.up)
        m.set_parameters(sess.parameters)
        m.set_kind(sess.descriptor)
        for slot in SLOTS:
            if slot in meshes:
                self.set_mesh(slot, meshes[slot], sess.meshes[slot])
        if sess.ground_truth and all(m.meshes[s] is not None for s in SLOTS):
            g = sess.ground_truth
            paths = list(g.get("paths", [])) + [None, None]
            self.load_correspondence(paths[0], paths[1], g["kind"])
        m.set_colormap(sess.colormap)
        m.set_shared_range(sess.shared_range)
        m.set_self_dissimilarity(sess.self_dissimilarity)
        m.set_colour(sess.colour)
        m.set_map_view(sess.map_view)
        self.set_rendering(sess.style, sess.flat, sess.backface)
        if wait:
            self.wait_idle()
        m.set_scale_index(sess.scale_index)
        m.set_landmarks([lm for lm in sess.landmarks if m.meshes[lm[0]] is not None])
        if sess.pick:
            m.set_pick(*sess.pick)
        for slot, c in sess.cameras.items():
            if m.meshes[slot] is not None:
                self.views[slot].apply_camera(c)
        self.refresh()
        if source:
            self.info.setText(f"Session {Path(source).name} restored.")
        return True

    def wait_idle(self) -> None:
        """Run the event loop until the descriptor jobs are done (sessions, scripted mode)."""
        from PySide6.QtCore import QEventLoop

        if self.queue.busy:
            loop = QEventLoop()
            self.queue.idle.connect(loop.quit)
            loop.exec()
            self.queue.idle.disconnect(loop.quit)

    # ================================================================= closing
    def closeEvent(self, event) -> None:  # noqa: N802 - Qt API
        # cancel and go: the descriptor jobs stop at their next check, nobody waits for them
        # here (the process's exit does, app.main); the correspondence must not outlive its
        # window: it stops at its next step (well under a second) and is waited for
        self.queue.shutdown()
        self.map_queue.shutdown()
        self.map_queue.wait(5.0)
        for v in self.views.values():
            try:
                v.plotter.close()
            except Exception:  # noqa: BLE001 (a render window already gone at exit)
                pass
        super().closeEvent(event)


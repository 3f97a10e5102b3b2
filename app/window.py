"""The main window: two mesh views side by side, the δ slider, menus, status and progress.

Widgets and wiring only. The workflows are :class:`~app.model.controller.ViewerController`'s
(:attr:`MainWindow.controller`: meshes, parameters, jobs, ground truth, the map, landmarks,
sessions, exports), the state is its :class:`~app.model.ViewerModel` (:attr:`MainWindow.model`),
and the actions are the declarative table of :mod:`app.actions`. The window runs the jobs on two
:class:`~app.worker.JobQueue` (descriptors; the correspondence) it injects into the controller,
redraws from the model's events, asks for files, and shows the controller's errors as dialogs
(or, in the scripted mode, only collects them in :attr:`MainWindow.errors`).
"""
from __future__ import annotations

import time
from pathlib import Path

from PySide6.QtCore import QEvent, Qt, QTimer, Signal
from PySide6.QtGui import QAction, QActionGroup, QFontMetrics, QKeyEvent, QKeySequence, QShortcut
from PySide6.QtWidgets import (
    QAbstractItemView,
    QAbstractSpinBox,
    QApplication,
    QFileDialog,
    QLabel,
    QLineEdit,
    QMainWindow,
    QMessageBox,
    QPlainTextEdit,
    QProgressBar,
    QPushButton,
    QSlider,
    QTextEdit,
)

import dep_core

from . import actions as table
from . import dialogs, panels
from .mesh_view import MeshView
from .model import COLORMAPS, KIND_LABELS, KINDS, SCALE_SYMBOLS, SLOTS, ViewerModel, texts
from .model.camera import UP_CHOICES
from .model.colour import SPLIT_LABEL
from .model.controller import STYLES, ViewerController
from .plot_view import REDRAW_DELAY_MS as PLOT_DELAY_MS
from .script import DEMO_PAIR
from .truth_marks import TruthMarks
from .view_pair import ViewPair
from .window_figures import FiguresMixin
from .window_files import FilesMixin
from .window_layout import LayoutMixin, StatusLabel, StatusLine
from .worker import JobQueue

#: Every extension dep_core reads (from the library, so the dialog never offers what it cannot read)
MESH_FILTER = ("Meshes (" + " ".join(f"*{e}" for exts in dep_core.SUPPORTED_FORMATS.values()
                                     for e in exts) + ");;All files (*)")
#: The window's default size (the scripted screenshot's size, docs/SPEC.md §7: >= 1200 x 700).
DEFAULT_SIZE = (1400, 820)
#: A δ step within this time of the previous one is part of a burst (a held key, presses
#: queued behind a frame): its frames wait for the event loop, so only the latest δ is drawn.
STEP_BURST_S = 0.08
#: Widgets whose arrow keys are their own (text and number fields, tables); elsewhere ← →
#: step δ.
TEXT_FIELDS = (QLineEdit, QTextEdit, QPlainTextEdit, QAbstractSpinBox, QAbstractItemView)


class MainWindow(LayoutMixin, FilesMixin, FiguresMixin, QMainWindow):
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
        if cache == "default":
            try:
                cache = dep_core.default_cache()
            except Exception:  # noqa: BLE001 (an unusable cache folder must not stop the viewer)
                cache = None
        self.queue = JobQueue(self)       # descriptors, one at a time
        self.map_queue = JobQueue(self)   # the correspondence A -> B
        self.model = ViewerModel(panels.load_parameters() if use_settings else None)
        self.views = {s: MeshView(s) for s in SLOTS}
        self.pair = ViewPair(self.views, self.model)
        self.controller = ViewerController(self.queue, self.map_queue, self.model,
                                           cache=cache, jobs=jobs, cameras=self.pair,
                                           ask_save=self._ask_save)
        self.cache, self.jobs = cache, jobs
        self._showing_pick = False
        self._dir: str | None = None
        self.last_message: tuple[str, str] | None = None
        self._plot_pending = False
        self._last_step = -1.0   # perf_counter() of the last δ step (bursts coalesce)
        self._enabled: dict[str, tuple] = {}
        self._refresh_timer = QTimer(self, singleShot=True, interval=0)
        self._refresh_timer.timeout.connect(self.refresh)
        self._status_timer = QTimer(self, singleShot=True, interval=60)
        self._status_timer.timeout.connect(self._update_status)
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
        self._arrow_keys()
        self.refresh()

    @property
    def errors(self) -> list[str]:
        """Every error the user was told about (the scripted mode reads them)."""
        return self.controller.errors

    # ================================================================= layout
    def _build_status(self) -> None:
        sb = self.statusBar()
        self.info = StatusLabel("")
        self.info.setTextInteractionFlags(Qt.TextSelectableByMouse)
        # a long line wraps onto a second one (it was cut at the window's width); two lines
        # high, outside any layout (StatusLine), so a new text never lays the window out again
        self.info.setWordWrap(True)
        sb.addWidget(StatusLine(self.info, 2 * QFontMetrics(self.info.font()).lineSpacing()
                                + 2), 1)
        self.stage = QLabel("")
        self.progress = QProgressBar()
        self.progress.setRange(0, 1000)
        self.progress.setFixedWidth(220)
        self.progress.setTextVisible(True)
        self.cancel_btn = QPushButton("Cancel")
        sb.addPermanentWidget(self.stage)
        sb.addPermanentWidget(self.progress)
        sb.addPermanentWidget(self.cancel_btn)
        self._show_progress(None)

    def _build_actions(self) -> None:
        """The QActions of :data:`app.actions.ACTIONS`, the menus and the toolbar."""
        self.actions_ = {spec.key: self._make_action(spec) for spec in table.ACTIONS}
        self.actions_["backface"].setChecked(True)
        groups = {"@recent": self._recent_menus, "@up": self._up_menu, "@truth": self._truth_menu,
                  "@colormap": self._colormap_menu, "@styles": self._styles_menu}
        mb = self.menuBar()
        for title, entries in table.MENUS.items():
            self._fill_menu(mb.addMenu(title), entries, groups)
        tb = self.addToolBar("Main")
        tb.setObjectName("main-toolbar")
        tb.setMovable(False)
        for k in table.TOOLBAR:
            tb.addSeparator() if k is None else tb.addAction(self.actions_[k])
        self._update_recent_menus()

    def _make_action(self, spec: table.ActionSpec) -> QAction:
        act = QAction(spec.text, self)
        if spec.shortcut:
            act.setShortcut(QKeySequence(spec.shortcut))
        act.setCheckable(spec.checkable)
        if spec.tip:
            act.setStatusTip(spec.tip)
            act.setToolTip(spec.tip)
        if spec.checkable:
            act.triggered.connect(lambda on, s=spec: s.run(self, bool(on)))
        else:   # triggered(bool) never reaches a slot as an argument
            act.triggered.connect(lambda _checked=False, s=spec: s.run(self))
        return act

    def _fill_menu(self, menu, entries, groups) -> None:
        for e in entries:
            if e is None:
                menu.addSeparator()
            elif isinstance(e, tuple):
                self._fill_menu(menu.addMenu(e[0]), e[1], groups)
            elif e.startswith("@"):
                groups[e](menu)
            else:
                menu.addAction(self.actions_[e])

    def _truth_menu(self, menu) -> None:
        self.truth_marks = TruthMarks(self, menu)   # sparse ground truth: its points, snapping

    def _recent_menus(self, menu) -> None:
        self.recent_menus = {s: menu.addMenu(f"Recent files → {s}") for s in SLOTS}

    def _choice_group(self, menu, title, choices, run) -> QActionGroup:
        sub = menu.addMenu(title) if title else menu
        group = QActionGroup(self)
        for data, label in choices:
            a = QAction(label, self, checkable=True)
            a.setData(data)
            a.triggered.connect(lambda _=False, d=data: run(d))
            group.addAction(a)
            sub.addAction(a)
        return group

    def _up_menu(self, menu) -> None:
        self.up_group = self._choice_group(menu, "Up axis", [
            (c, "Auto (guess per shape)" if c == "auto" else f"{c[0]}{c[1].upper()} up")
            for c in UP_CHOICES], self.model.set_up)

    def _colormap_menu(self, menu) -> None:
        self.cmap_group = self._choice_group(menu, "Colormap", [(n, n) for n in COLORMAPS],
                                             self.model.set_colormap)

    def _styles_menu(self, menu) -> None:
        self.style_group = self._choice_group(menu, None, [(s, s.capitalize()) for s in STYLES],
                                              lambda s: self.controller.set_rendering(style=s))

    def _connect(self) -> None:
        m, c = self.model, self.controller
        for slot in SLOTS:
            self.views[slot].vertexPicked.connect(
                lambda i, sl=slot: self.on_vertex_picked(sl, i))
            self.views[slot].filesDropped.connect(lambda paths, sl=slot: self.open_mesh(
                sl, paths[0]))
            # a turn (T, B, P, a drag) changes what the surface hides: the line says it (once
            # the camera rests a moment: a drag moves it at every frame)
            self.views[slot].cameraMoved.connect(self._status_timer.start)
        self.main_split.splitterMoved.connect(lambda *_a: setattr(self, "_user_split", True))
        # the model's events (psygnal): the window redraws from the model, never the reverse
        ev = m.events
        ev.mesh.connect(self._on_mesh_changed)
        ev.descriptor.connect(lambda _s, kind: kind == m.kind and self.schedule_refresh())
        ev.column.connect(self._on_column_added)
        ev.kind.connect(self._on_kind_changed)
        ev.scale.connect(self._on_scale_changed)
        for name in ("pick", "display", "ground_truth", "correspondence", "landmarks"):
            getattr(ev, name).connect(self.refresh)
        ev.camera.connect(self.reset_views)
        ev.parameters.connect(self._update_params_note)     # at once; the views next
        ev.parameters.connect(self.schedule_refresh)
        ce = c.events
        ce.info.connect(lambda text: self.info.setText(text))
        ce.error.connect(self._on_error)
        ce.progress.connect(self._show_progress)
        ce.busy.connect(self._sync_actions)
        ce.rendering.connect(self._apply_rendering)
        ce.cameras.connect(self.pair.apply_cameras)
        # the controls write into the model (through the controller where work follows)
        self.clip_box.activated.connect(self._on_clip_box)
        self.log_box.toggled.connect(lambda on: self._set_colour(log=on))
        self.lock_box.toggled.connect(lambda on: self._set_colour(lock=on))
        self.slider.valueChanged.connect(m.set_scale_index)
        self.kind_box.currentIndexChanged.connect(
            lambda i: c.set_kind(self.kind_box.itemData(i)))
        self.cmap_box.currentTextChanged.connect(m.set_colormap)
        self.range_box.currentIndexChanged.connect(lambda i: m.set_shared_range(i == 0))
        self.self_box.toggled.connect(m.set_self_dissimilarity)
        self.clear_btn.clicked.connect(lambda: c.pick(None))
        self.cancel_btn.clicked.connect(c.cancel_computation)

    # ================================================================= errors, progress
    def _on_error(self, title: str, message: str) -> None:
        """Tell the user (a dialog) and keep going; the status line keeps it until the user
        does something else (a pick, a mesh)."""
        self.errorRaised.emit(message)
        self.info.setText(f"<span style='color:#b00'>{message}</span>")
        if self.interactive:
            QMessageBox.critical(self, title, message)

    def error(self, title: str, message: str) -> None:
        self.controller.fail(title, message)

    def _show_progress(self, p) -> None:
        """The controller's :class:`~app.model.controller.Progress` (None: hidden). A stage
        without a measure of its own shows a moving bar, never a frozen "100 %"."""
        on = p is not None
        for w in (self.progress, self.cancel_btn, self.stage):
            w.setVisible(on)
        if not on:
            self.progress.setValue(0)
            return
        self.progress.setFormat(f"{p.label} %p%")
        if p.fraction is None:
            self.progress.setRange(0, 0)
        else:
            self.progress.setRange(0, 1000)
            # 100 % only once the job is done: its last step still runs at fraction 1
            self.progress.setValue(min(int(1000 * p.fraction), 999))
        self.stage.setText(p.stage)

    # ================================================================= meshes
    def ask_open(self, slot: str) -> None:
        path, _ = QFileDialog.getOpenFileName(self, f"Open mesh {slot}", self._last_dir(),
                                              MESH_FILTER)
        if path:
            self._remember_dir(path)
            self.open_mesh(slot, path)

    def open_mesh(self, slot: str, path) -> bool:
        """Load a mesh file into a slot (a bad file: a dialog, nothing changes)."""
        ok = self.controller.open_mesh(slot, path)
        if ok:
            self._add_recent(str(path))
        return ok

    def open_demo(self, pick: bool = True) -> bool:
        return self.controller.open_demo(DEMO_PAIR, pick)

    def on_vertex_picked(self, slot: str, index: int) -> None:
        """A click on a vertex (snapped to one with a ground truth when asked)."""
        self.controller.pick(slot, self.truth_marks.snapped(slot, index))

    def _on_mesh_changed(self, slot: str) -> None:
        m = self.model
        mesh, path = m.meshes[slot], m.paths[slot]
        name = Path(path).name if path else mesh.name
        warn = f" — <span style='color:#a60'>{len(mesh.warnings)} warning(s)</span>" \
            if mesh.warnings else ""
        self.views[slot].set_mesh(
            mesh, f"<b>{slot}</b>: {name} — {mesh.n_vertices:,} vertices, "
                  f"{mesh.n_faces:,} faces{warn}")
        if mesh.warnings:
            self.views[slot].title.setToolTip("\n".join(mesh.warnings))
        self.pair.frame_new(slot)
        self.refresh()

    def _on_column_added(self, slot: str, kind: str, q: int) -> None:
        # the column on screen changes the picture; with the range locked over δ every
        # column moves the range
        m = self.model
        if kind == m.kind and (q == m.scale_index or m.colour.lock):
            self.schedule_refresh()

    def _on_kind_changed(self, kind: str) -> None:
        if self.kind_box.currentData() != kind:
            self.kind_box.setCurrentIndex(KINDS.index(kind))
        self.refresh()

    # ================================================================= drawing
    def schedule_refresh(self) -> None:
        if not self._refresh_timer.isActive():
            self._refresh_timer.start()

    def refresh(self) -> None:
        """Redraw both views, the controls, the plot and the status line from the model."""
        m = self.model
        self._sync_scale()
        self._sync_display()
        self._sync_actions()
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
        self._update_status()
        if not self._plot_pending:
            self._plot_pending = True
            QTimer.singleShot(0, self._deferred_plot)

    def _apply_scalars(self) -> set[str]:
        """What the model shows, on the views; the slots whose picture changed."""
        m = self.model
        changed = {slot for slot, shown in m.displayed().items()
                   if self.views[slot].set_scalars(shown.values, shown.clim, m.colormap,
                                                   shown.title, log=m.colour.log)}
        note = m.range_note()
        self.range_split.setText(SPLIT_LABEL if note else "")
        self.range_split.setToolTip(note)
        return changed

    def _on_scale_changed(self, _index: int) -> None:
        """A δ step: the colours, the frames of the views that changed and the plot's marker
        line, all now.

        A single step draws the views and sets the plot before Qt repaints the slider, so the
        window is composed once with everything new: with a software OpenGL each composition
        of the window costs 10-15 ms, and a plot set after the slider's repaint (a timer) cost
        a second one. A step of a burst (within ``STEP_BURST_S`` of the previous) only sets
        the colours; its frames and its plot wait for the event loop, so a burst draws only
        the latest δ. No action's state depends on the scale: the action table is not
        evaluated here.
        """
        now = time.perf_counter()
        burst = now - self._last_step < STEP_BURST_S
        self._last_step = now
        self._sync_scale()
        # only the views whose picture changed: with a pick, the other view's heatmap (the
        # distance over every scale) stays as it is, and its frame was drawn for nothing
        for slot in sorted(self._apply_scalars()):
            view = self.views[slot]
            view.render_soon() if burst else view.render()
        self._update_status()
        if burst:
            self._plot_timer.start()
        else:
            self._plot_timer.stop()
            self._deferred_plot(compose=False)

    def _deferred_plot(self, compose: bool = True) -> None:
        """The descriptor plot of the current pick, after the views' frames (``compose``:
        :meth:`app.plot_view.FastPlot.settle`)."""
        self._plot_pending = False
        panels.show_content(self.plot, texts.plot_content(self.model, self.queue.busy))
        self.plot.settle(compose)   # in the window's next composition, with the views' frames

    def _sync_scale(self) -> None:
        m = self.model
        n = m.n_columns()
        self.slider.blockSignals(True)
        self.slider.setRange(0, max(n - 1, 0))
        self.slider.setValue(m.scale_index)
        self.slider.setTickInterval(1 if n <= 32 else 10)
        self.slider.blockSignals(False)
        self.scale_label.setText(m.scale_label())

    def _sync_display(self) -> None:
        """The colour controls and the check marks of the choice groups."""
        m = self.model
        self.lock_box.setText(f"Lock over {SCALE_SYMBOLS[m.kind]}")  # the same text: a no-op
        if self.cmap_box.currentText() != m.colormap:
            self.cmap_box.setCurrentText(m.colormap)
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
        for group, value in ((self.up_group, m.up), (self.cmap_group, m.colormap),
                             (self.style_group, self.controller.rendering.style)):
            for act in group.actions():
                act.setChecked(act.data() == value)

    def _sync_actions(self) -> None:
        """Every action's enabled and checked state from the table's predicates (only the
        ones that changed are set)."""
        c = self.controller
        for spec in table.ACTIONS:
            state = (spec.enabled(c) if spec.enabled else True,
                     spec.checked(c) if spec.checked else None)
            if self._enabled.get(spec.key) != state:
                self._enabled[spec.key] = state
                act = self.actions_[spec.key]
                act.setEnabled(state[0])
                if state[1] is not None:
                    act.setChecked(state[1])
        for what, _text, key in table.LOOK_BUTTONS:
            self.look_btns[what].setEnabled(self._enabled[key][0])
        self.clear_btn.setEnabled(self._enabled["clear_pick"][0])

    def _update_status(self) -> None:
        """The status line: an error the user has not acted on yet, else the pick, else the
        map or what to do (other messages, e.g. a job's report, stay while nothing is
        picked)."""
        m, c = self.model, self.controller
        if m.pick is not None:
            c.status_error = None
            self._showing_pick = True
            hidden = {s: self.views[s].hidden for s in SLOTS}
            notes = {s: self.views[s].display_note for s in SLOTS}
            self.info.setText(texts.pick_status(m, hidden, notes,
                                                no_truth=self.truth_marks.no_truth_text(*m.pick)))
            return
        if c.status_error:
            self.info.setText(f"<span style='color:#b00'>{c.status_error}</span>")
        elif m.show_map or self._showing_pick or not self.info.text():
            self.info.setText(texts.idle_status(m))
        self._showing_pick = False

    def _landmark_markers(self) -> None:
        m = self.model
        rows = m.landmark_rows() if m.landmarks else []
        for slot in SLOTS:
            own = [r["vertex"] for r in rows if r["slot"] == slot]
            matched = [r["best"][1] for r in rows if r["best"] and r["best"][0] == slot]
            if m.meshes[slot] is not None:
                self.views[slot].set_landmarks(own, matched)
        self.landmark_panel.refresh()

    def _update_params_note(self) -> None:
        diff = self.model.params.differences()
        self.params_note.setText("Non-default parameters: " + "; ".join(diff) if diff else "")
        self.params_note.setVisible(bool(diff))
        self.params_reset.setVisible(bool(diff))
        m = self.model
        names = [Path(p).name if p else (mm.name if mm else "–")
                 for p, mm in ((m.paths[s], m.meshes[s]) for s in SLOTS)]
        title = "DEP Viewer"
        if any(m.meshes[s] is not None for s in SLOTS):
            title += f" — {names[0]}  ↔  {names[1]}"
        if diff:
            title += "  [non-default parameters]"
        self.setWindowTitle(title)

    def _apply_rendering(self) -> None:
        r = self.controller.rendering
        for v in self.views.values():
            v.set_style(r.style, r.flat, r.backface)
        self._sync_display()
        self._sync_actions()

    def set_rendering(self, style=None, flat=None, backface=None) -> None:
        self.controller.set_rendering(style, flat, backface)

    # ================================================================= keys
    def _arrow_keys(self) -> None:
        """← → step the scale anywhere in this window (window shortcuts: a text field claims
        its arrows first, Qt's shortcut override; an application-wide event filter cost every
        event of the process a Python call, and a burst of δ steps no longer coalesced)."""
        for key, step in ((Qt.Key_Left, -1), (Qt.Key_Right, 1)):
            sc = QShortcut(QKeySequence(key), self)
            sc.setContext(Qt.WindowShortcut)
            sc.activated.connect(lambda k=key, st=step: self._arrow(k, st))

    def _arrow(self, key, step: int) -> None:
        focus = QApplication.focusWidget()
        # a table (or a field that did not claim them) keeps its arrows; the slider steps
        # itself, as it did (its bursts coalesce, STEP_BURST_S)
        if isinstance(focus, (*TEXT_FIELDS, QSlider)):
            # its own handler, not an event (which would come back to this shortcut)
            focus.keyPressEvent(QKeyEvent(QEvent.KeyPress, key, Qt.NoModifier))
            return
        self.model.set_scale_index(self.model.scale_index + step)

    # ================================================================= views and cameras
    def reset_views(self) -> None:
        """Both views framed whole from the same direction, the up axis upward (R)."""
        self.pair.reset()

    def set_up_axis(self, choice: str) -> None:
        self.model.set_up(choice)      # -> camera event -> reset_views

    def look_at(self, what: str) -> bool:
        """Turn a view so that the pick, best or true match faces the camera (P, B, T)."""
        why = self.pair.look_at(what)
        if why:
            self.info.setText(why)
        return why is None

    def turn_to_pick(self) -> None:
        self.pair.turn_to_pick()

    def set_linked_cameras(self, on: bool) -> None:
        self.pair.set_linked(on)
        self.actions_["link"].setChecked(self.pair.linked)

    # ================================================================= asking for files
    def _ask_save(self, title: str, name: str, filt: str = "CSV (*.csv)") -> str | None:
        path, _ = QFileDialog.getSaveFileName(self, title, str(Path(self._last_dir()) / name),
                                              filt)
        if path:
            self._remember_dir(path)
        return path or None

    def _ask_open(self, title: str, filt: str = "All files (*)", folder=None) -> str | None:
        path, _ = QFileDialog.getOpenFileName(self, title, folder or self._last_dir(), filt)
        if path:
            self._remember_dir(path)
        return path or None

    def ask_ground_truth(self, kind: str) -> None:
        if kind == "vts":
            pa = self._ask_open("Correspondence of A (.vts)", "VTS (*.vts);;All files (*)")
            pb = pa and self._ask_open("Correspondence of B (.vts)",
                                       "VTS (*.vts);;All files (*)", str(Path(pa).parent))
            if pb:
                self.controller.load_ground_truth(pa, pb, "vts")
        else:
            pa = self._ask_open("Map A → B (0-based, line i = target of vertex i)")
            if pa:
                self.controller.load_ground_truth(pa, None, "map")

    def ask_open_session(self) -> None:
        path = self._ask_open("Open session", "DEP Viewer session (*.json);;All files (*)")
        if path:
            self.controller.open_session(path)

    def ask_load_landmarks(self) -> None:
        path = self._ask_open("Load landmarks", "CSV (*.csv);;All files (*)")
        if path and self.controller.load_landmarks(path):
            self.tabs.setCurrentWidget(self.landmark_panel)

    # ================================================================= landmarks
    def add_landmark(self) -> bool:
        ok = self.controller.add_landmark()
        if ok:
            self.tabs.setCurrentWidget(self.landmark_panel)
        return ok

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
        return self.controller.go_to_vertex(slot, index, landmark) and self.look_at("pick")

    # ================================================================= matched pairs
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
                                  n_lines=int(n_lines), error=err, parent=self,
                                  up=self.views["A"]._up, direction=self.views["A"]._direction)
        self._pairs.show()
        return self._pairs

    # ================================================================= sessions
    def save_session(self, path: str | None = None) -> bool:
        return self.controller.save_session(path)

    def open_session(self, path: str | None = None) -> bool:
        """Restore a session (asked for when not given); a bad file is one dialog."""
        if path is None:
            self.ask_open_session()
            return True
        return self.controller.open_session(path)

    def wait_idle(self) -> None:
        """Run the event loop until no job runs or waits (sessions, scripted mode)."""
        self.controller.wait_idle()

    # ================================================================= parameters
    def edit_parameters(self) -> None:
        dlg = panels.ParametersDialog(self.model.params, self)
        if dlg.exec():   # a bad value keeps the dialog open (panels.ParametersDialog)
            self.apply_parameters(dlg.value)

    def apply_parameters(self, params) -> None:
        if self.controller.apply_parameters(params) and self.use_settings:
            panels.save_parameters(params)

    def reset_parameters(self) -> None:
        """Back to the library defaults (and recompute what they change)."""
        from .model import Parameters

        self.apply_parameters(Parameters())
        self.info.setText("Parameters reset to the defaults.")

    # ================================================================= colour
    def _set_colour(self, **changes) -> bool:
        try:
            self.model.set_colour(self.model.colour.with_(**changes))
        except ValueError as err:
            self.error("Colour range", str(err))
            self._sync_display()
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
        self._sync_display()

    # ================================================================= help
    def show_shortcuts(self) -> None:
        self._message("Keyboard shortcuts", dialogs.shortcuts_html())

    def show_about(self) -> None:
        self._message("About DEP Viewer", dialogs.about_text())

    def _message(self, title: str, html: str) -> None:
        self.last_message = (title, html)
        if self.interactive:
            QMessageBox.information(self, title, html)   # rich text: detected by Qt

    # ================================================================= closing
    def closeEvent(self, event) -> None:  # noqa: N802 - Qt API
        # cancel and go: the descriptor jobs stop at their next check, nobody waits for them
        # here (the process's exit does, app.launcher); the correspondence must not outlive its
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

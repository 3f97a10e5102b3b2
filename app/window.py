"""The main window: two mesh views side by side, the δ slider, menus, status and progress.

It wires the pieces together and holds no numerics: meshes come from ``dep_core.load_mesh``,
descriptors from the worker (``dep_core.compute_descriptor``), everything derived from a pick
from the :class:`~app.session.Session`. User-facing failures become dialogs (or, in the scripted
mode, entries of :attr:`MainWindow.errors`) and the rest of the window keeps working.
"""
from __future__ import annotations

import os
from pathlib import Path
from typing import Optional

import numpy as np
from PySide6.QtCore import QPoint, Qt, QTimer, Signal
from PySide6.QtGui import QAction, QActionGroup, QImage, QKeySequence, QPainter, QPixmap
from PySide6.QtWidgets import (QCheckBox, QComboBox, QFileDialog, QHBoxLayout, QLabel,
                               QMainWindow, QMessageBox, QProgressBar, QPushButton, QSizePolicy,
                               QSlider, QSplitter, QVBoxLayout, QWidget)

import dep_core

from . import panels
from .mesh_view import MeshView
from .script import DEMO_PAIR
from .session import COLORMAPS, KIND_LABELS, KINDS, SLOTS, Session, other
from .worker import ComputeQueue, estimate, format_bytes, format_seconds, proxy_size

#: Every extension dep_core reads (from the library, so the dialog never offers what it cannot read)
MESH_FILTER = ("Meshes (" + " ".join(f"*{e}" for exts in dep_core.SUPPORTED_FORMATS.values()
                                     for e in exts) + ");;All files (*)")
MAX_RECENT = 8
#: The window's default size (the scripted screenshot's size, docs/SPEC.md §7: >= 1200 x 700).
DEFAULT_SIZE = (1400, 820)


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
                 cache="default", jobs: Optional[int] = None):
        super().__init__()
        self.use_settings = use_settings
        self.interactive = interactive
        self.errors: list[str] = []
        self.session = Session(self)
        if use_settings:
            self.session.params = panels.load_parameters()
        if cache == "default":
            try:
                cache = dep_core.default_cache()
            except Exception:  # an unusable cache folder must not stop the viewer
                cache = None
        self.queue = ComputeQueue(cache=cache, jobs=jobs, parent=self)
        self.views = {s: MeshView(s) for s in SLOTS}
        self._linked = False
        self._demo_pick: Optional[int] = None
        # dense correspondence A -> B (app.fmap_view): the result dict, its job, display flag
        self.fmap: Optional[dict] = None
        self._fmap_job = None
        self._fmap_error: Optional[np.ndarray] = None
        self.show_map = False
        self._plot_pending = False
        self._refresh_timer = QTimer(self, singleShot=True, interval=0)
        self._refresh_timer.timeout.connect(self.refresh)
        self.setWindowTitle("DEP Viewer")
        self.setAcceptDrops(True)
        self._build_central()
        self._build_status()
        self._build_actions()
        self._connect()
        self.resize(*DEFAULT_SIZE)
        self.refresh()

    # ================================================================= layout
    def _build_central(self) -> None:
        split = QSplitter(Qt.Horizontal)
        for s in SLOTS:
            split.addWidget(self.views[s])
        split.setChildrenCollapsible(False)
        controls = QWidget()
        rows = QVBoxLayout(controls)
        rows.setContentsMargins(6, 2, 6, 2)
        row, row2 = QHBoxLayout(), QHBoxLayout()
        rows.addLayout(row)
        rows.addLayout(row2)
        self.kind_box = QComboBox()
        for k in KINDS:
            self.kind_box.addItem(KIND_LABELS[k], k)
        self.kind_box.setToolTip("Descriptor for the score maps and the dissimilarity")
        self.slider = QSlider(Qt.Horizontal)
        self.slider.setFocusPolicy(Qt.StrongFocus)
        self.slider.setPageStep(1)
        self.slider.setTickPosition(QSlider.TicksBelow)
        self.slider.setMinimumWidth(420)
        self.slider.setToolTip("Scale (arrow keys step it)")
        self.scale_label = QLabel()
        self.scale_label.setMinimumWidth(110)
        self.scale_label.setStyleSheet("font-weight: bold")
        self.cmap_box = QComboBox()
        self.cmap_box.addItems(COLORMAPS)
        self.range_box = QComboBox()
        self.range_box.addItems(["Shared range", "Per-mesh range"])
        self.self_box = QCheckBox("Heatmap on picked mesh too")
        self.clear_btn = QPushButton("Clear pick")
        for w in (QLabel("Descriptor"), self.kind_box, QLabel("Scale"), self.slider,
                  self.scale_label):
            row.addWidget(w)
        row.addStretch(1)
        for w in (QLabel("Colormap"), self.cmap_box, self.range_box, self.self_box,
                  self.clear_btn):
            row2.addWidget(w)
        row2.addStretch(1)
        left = QWidget()
        col = QVBoxLayout(left)
        col.setContentsMargins(0, 0, 0, 0)
        col.addWidget(controls)
        self.help = QLabel(
            "Click a vertex on either mesh: the other mesh shows the distance in descriptor "
            "space to it.<br><span style='color:#e8112d'>●</span> picked vertex &nbsp; "
            "<span style='color:#777'>○</span> white ball: best match &nbsp; "
            "<span style='color:#17a34a'>●</span> true match (File ▸ Load correspondence)"
            "<br>Drag to rotate, wheel to zoom, R resets the view, ←/→ on the slider step δ, "
            "Esc clears the pick.")
        self.help.setTextFormat(Qt.RichText)
        self.help.setWordWrap(True)
        self.help.setStyleSheet("color: #555; padding: 0 8px")
        col.addWidget(self.help)
        col.addStretch(1)
        self.plot = panels.DescriptorPlot()
        self.plot.setMinimumSize(380, 190)
        self.plot.setSizePolicy(QSizePolicy.Preferred, QSizePolicy.Fixed)
        self.plot.setFixedHeight(200)
        bottom = QWidget()
        brow = QHBoxLayout(bottom)
        brow.setContentsMargins(0, 0, 0, 0)
        brow.addWidget(left, 1)
        brow.addWidget(self.plot, 0)
        central = QWidget()
        main = QVBoxLayout(central)
        main.setContentsMargins(4, 4, 4, 0)
        main.addWidget(split, 1)
        main.addWidget(bottom, 0)
        self.setCentralWidget(central)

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
        a["open_a"] = self._action("Open A…", lambda: self.ask_open("A"), "Ctrl+O")
        a["open_b"] = self._action("Open B…", lambda: self.ask_open("B"), "Ctrl+Shift+O")
        a["gt_identity"] = self._action("Identity (vertex i ↔ vertex i)",
                                        lambda: self.load_correspondence(kind="identity"))
        a["gt_vts"] = self._action(".vts pair (1-based, line k ↔ line k)…",
                                   lambda: self.ask_correspondence("vts"))
        a["gt_map"] = self._action(".map / map file (0-based, line i = target of i)…",
                                   lambda: self.ask_correspondence("map"))
        a["gt_clear"] = self._action("Clear correspondence", self.session.clear_ground_truth)
        a["exp_a"] = self._action("Descriptors of A (CSV)…", lambda: self.export_descriptors("A"))
        a["exp_b"] = self._action("Descriptors of B (CSV)…", lambda: self.export_descriptors("B"))
        a["exp_map"] = self._action("Dissimilarity map (CSV)…", lambda: self.export_dissimilarity())
        a["exp_nn"] = self._action("Nearest-neighbour matches A→B (CSV)…",
                                   lambda: self.export_matches())
        a["shot"] = self._action("Screenshot (PNG)…", lambda: self.save_screenshot(), "Ctrl+S")
        a["quit"] = self._action("Quit", self.close, "Ctrl+Q")
        a["link"] = self._action("Link cameras", self.set_linked_cameras, "Ctrl+L", True,
                                 "Rotate both views together")
        a["reset"] = self._action("Reset view", self.reset_views, "R")
        a["params"] = self._action("Parameters…", self.edit_parameters, "Ctrl+P")
        a["compute"] = self._action("Compute descriptors", self.compute_missing, "F5")
        a["polyscope"] = self._action("Inspect in Polyscope", self.inspect_in_polyscope, "Ctrl+I",
                                      tip="Both meshes, every scale, the heatmap and the "
                                          "matches in a polyscope window")
        a["clear_pick"] = self._action("Clear pick", lambda: self.session.set_pick(None), "Esc")
        a["fmap"] = self._action("Compute correspondence", self.compute_correspondence, "F6",
                                 tip="Dense map A → B by a functional map from the computed "
                                     "descriptors (dep_core.correspondence.fmaps)")
        a["show_map"] = self._action("Show correspondence", self.set_show_map, "M", True,
                                     "A's pattern carried to B (and the error on A when a "
                                     "ground truth is loaded)")
        a["exp_fmap"] = self._action("Correspondence map A→B (CSV)…",
                                     lambda: self.export_correspondence())
        self.actions_ = a
        mb = self.menuBar()
        f = mb.addMenu("&File")
        f.addAction(a["open_a"])
        f.addAction(a["open_b"])
        self.recent_menus = {s: f.addMenu(f"Recent files → {s}") for s in SLOTS}
        f.addSeparator()
        gt = f.addMenu("Load correspondence")
        for k in ("gt_identity", "gt_vts", "gt_map"):
            gt.addAction(a[k])
        gt.addSeparator()
        gt.addAction(a["gt_clear"])
        ex = f.addMenu("Export")
        for k in ("exp_a", "exp_b", "exp_map", "exp_nn", "exp_fmap"):
            ex.addAction(a[k])
        f.addAction(a["shot"])
        f.addSeparator()
        f.addAction(a["quit"])
        v = mb.addMenu("&View")
        for k in ("link", "reset", "clear_pick", "show_map"):
            v.addAction(a[k])
        cm = v.addMenu("Colormap")
        self.cmap_group = QActionGroup(self)
        for name in COLORMAPS:
            act = QAction(name, self, checkable=True)
            act.triggered.connect(lambda _=False, n=name: self.cmap_box.setCurrentText(n))
            self.cmap_group.addAction(act)
            cm.addAction(act)
        t = mb.addMenu("&Tools")
        for k in ("params", "compute", "fmap", "polyscope"):
            t.addAction(a[k])
        tb = self.addToolBar("Main")
        tb.setObjectName("main-toolbar")
        tb.setMovable(False)
        for k in ("open_a", "open_b", None, "link", "reset", None, "params", "polyscope", None,
                  "shot"):
            tb.addSeparator() if k is None else tb.addAction(a[k])
        self._update_recent_menus()

    def _connect(self) -> None:
        s = self.session
        for slot in SLOTS:
            self.views[slot].vertexPicked.connect(lambda i, sl=slot: self.on_vertex_picked(sl, i))
        s.descriptorChanged.connect(self._on_descriptor_changed)
        s.columnAdded.connect(self._on_column_added)
        s.scaleChanged.connect(lambda _i: self.refresh())
        s.kindChanged.connect(self._on_kind_changed)
        s.pickChanged.connect(self.refresh)
        s.displayChanged.connect(self.refresh)
        s.groundTruthChanged.connect(self._on_ground_truth_changed)
        s.meshChanged.connect(lambda _slot: self.clear_correspondence())
        self.slider.valueChanged.connect(s.set_scale_index)
        self.kind_box.currentIndexChanged.connect(
            lambda i: s.set_kind(self.kind_box.itemData(i)))
        self.cmap_box.currentTextChanged.connect(s.set_colormap)
        self.range_box.currentIndexChanged.connect(lambda i: s.set_shared_range(i == 0))
        self.self_box.toggled.connect(s.set_self_dissimilarity)
        self.clear_btn.clicked.connect(lambda: s.set_pick(None))
        self.cancel_btn.clicked.connect(self.cancel_computation)
        q = self.queue
        q.started.connect(self._on_job_started)
        q.progress.connect(self._on_job_progress)
        q.column.connect(lambda sl, k, i, v: s.add_column(sl, k, i, v))
        q.finished.connect(self._on_job_finished)
        q.failed.connect(self._on_job_failed)
        q.cancelled.connect(self._on_job_cancelled)
        q.idle.connect(lambda: self._show_progress(False))

    # ================================================================= errors
    def error(self, title: str, message: str) -> None:
        """Tell the user (a dialog) and keep going; the scripted mode reads :attr:`errors`."""
        self.errors.append(message)
        self.errorRaised.emit(message)
        self.info.setText(f"<span style='color:#b00'>{message}</span>")
        if self.interactive:
            QMessageBox.critical(self, title, message)

    # ================================================================= meshes
    def ask_open(self, slot: str) -> None:
        path, _ = QFileDialog.getOpenFileName(self, f"Open mesh {slot}", self._last_dir(),
                                              MESH_FILTER)
        if path:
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

    def set_mesh(self, slot: str, mesh, path: Optional[str] = None) -> None:
        """Show ``mesh`` in ``slot`` and compute its descriptor (a running job for it stops)."""
        self.queue.cancel(slot)
        self.session.set_mesh(slot, mesh, path)
        name = Path(path).name if path else mesh.name
        warn = f" — <span style='color:#a60'>{len(mesh.warnings)} warning(s)</span>" \
            if mesh.warnings else ""
        self.views[slot].set_mesh(
            mesh, f"<b>{slot}</b>: {name} — {mesh.n_vertices:,} vertices, "
                  f"{mesh.n_faces:,} faces{warn}")
        if mesh.warnings:
            self.views[slot].title.setToolTip("\n".join(mesh.warnings))
        if self._linked:
            self.set_linked_cameras(True)
        names = [Path(p).name if p else (m.name if m else "–")
                 for p, m in ((self.session.paths[s], self.session.meshes[s]) for s in SLOTS)]
        self.setWindowTitle(f"DEP Viewer — {names[0]}  ↔  {names[1]}")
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
            self._demo_pick = int(np.argmax(self.session.meshes["A"].vertices[:, 0]))
            self._apply_demo_pick()
        return True

    def load_demo_ground_truth(self) -> None:
        """The demo pair shares its vertices (resources/make_demo.py): identity ground truth."""
        s = self.session
        n = s.meshes["A"].n_vertices
        if s.meshes["B"].n_vertices == n:
            s.set_ground_truth(np.arange(n), np.arange(n), "identity (demo pair)")

    def _apply_demo_pick(self) -> None:
        if self._demo_pick is not None and self.session.normalized() is not None:
            if self.session.pick is None:
                self.session.set_pick("A", self._demo_pick)
            self._demo_pick = None

    # ================================================================= computing
    def compute_missing(self) -> None:
        """Queue the current descriptor for every loaded mesh that lacks it."""
        kind = self.session.kind
        try:
            spec = self.session.params.spec(kind)
        except dep_core.DepError as err:
            self.error("Bad parameters", str(err))
            return
        todo = self.session.missing(kind)
        if not todo:
            return
        n = [self.session.meshes[s].n_vertices for s in todo]
        secs = sum(estimate(k, kind)[0] for k in n)
        mem = max((estimate(k, kind)[1] or 0) for k in n)
        msg = f"Computing {KIND_LABELS[kind]} for {' and '.join(todo)}: estimated " \
              f"~{format_seconds(secs)}"
        proxies = [(s, proxy_size(k, kind)) for s, k in zip(todo, n)]
        if any(p for _s, p in proxies):
            msg += " on a proxy of about " + ", ".join(
                f"{p} vertices for {s}" for s, p in proxies if p) + " (over the memory budget)"
        if mem:
            msg += f", {format_bytes(mem)} of memory"
        self.info.setText(msg)
        for s in todo:
            if (s, kind) not in self.session.partial:
                self.session.begin_columns(s, kind, len(spec.column_names()))
            self.queue.submit(s, self.session.meshes[s], spec)

    def cancel_computation(self) -> None:
        if self._fmap_job is not None and not self.queue.busy:
            self._fmap_job.stop_event.set()   # the job stops at its next step
            return
        self.queue.cancel()
        self.info.setText("Computation cancelled (F5 computes again).")

    def _show_progress(self, on: bool) -> None:
        self.progress.setVisible(on)
        self.cancel_btn.setVisible(on)
        self.stage.setVisible(on)
        if not on:
            self.progress.setValue(0)

    def _on_job_started(self, slot: str, kind: str, n: int) -> None:
        self._show_progress(True)
        self.progress.setValue(0)
        self.progress.setFormat(f"{slot} · {KIND_LABELS.get(kind, kind)} %p%")
        self.stage.setText(f"{slot}: starting")

    def _on_job_progress(self, slot, kind, fraction, stage, left) -> None:
        self.progress.setValue(int(1000 * fraction))
        eta = f" — {format_seconds(left)} left" if left >= 0 else ""
        self.stage.setText(f"{slot}: {stage}{eta}")

    def _on_job_finished(self, slot: str, kind: str, result) -> None:
        self.session.set_result(slot, kind, result)
        self._apply_demo_pick()
        src = "from the cache" if result.from_cache else \
            f"in {format_seconds(sum(result.timings.values()))}"
        via = "" if not result.proxy_size else \
            f", computed on a proxy of {result.proxy_size} vertices and interpolated to all " \
            f"{self.session.meshes[slot].n_vertices}"
        self.info.setText(f"{KIND_LABELS.get(kind, kind)} of {slot} ready {src}{via}.")

    def _on_job_failed(self, slot: str, kind: str, message: str) -> None:
        self.session.partial.pop((slot, kind), None)
        self.error("Computation failed",
                   f"Computing {KIND_LABELS.get(kind, kind)} for mesh {slot} failed: {message}")
        self.refresh()

    def _on_job_cancelled(self, slot: str, kind: str) -> None:
        self.stage.setText(f"{slot}: cancelled")

    def _on_descriptor_changed(self, slot: str, kind: str) -> None:
        if kind == self.session.kind:
            self.schedule_refresh()

    def _on_column_added(self, slot: str, kind: str, q: int) -> None:
        # only the column on screen changes the picture: the GUI thread skips the others
        if kind == self.session.kind and q == self.session.scale_index:
            self.schedule_refresh()

    def _on_kind_changed(self, kind: str) -> None:
        if self.kind_box.currentData() != kind:
            self.kind_box.setCurrentIndex(KINDS.index(kind))
        self.compute_missing()
        self.refresh()

    # ================================================================= picking and display
    def on_vertex_picked(self, slot: str, index: int) -> None:
        self.session.set_pick(slot, index)

    def schedule_refresh(self) -> None:
        if not self._refresh_timer.isActive():
            self._refresh_timer.start()

    def _shown(self, slot: str) -> tuple[Optional[np.ndarray], str, bool]:
        """(values, colour-bar title, is_dissimilarity) for one view."""
        s = self.session
        if self.show_map and self.fmap is not None:
            return self._map_shown(slot)
        pick = s.pick
        if pick is not None and (pick[0] != slot or s.self_dissimilarity):
            d = s.dissimilarity_map(slot)
            if d is not None:
                return d, f"distance to\n{pick[0]}:{pick[1]}", True
        vals = s.values(slot)
        if vals is None or s.scale_index >= vals.shape[1]:
            return None, "", False
        if s.kind == "dep":
            title = f"DEP\nscale {s.scales()[s.scale_index]:g}"  # VTK fonts lack δ
        else:
            title = f"{KIND_LABELS[s.kind]}\n{s.scale_label().split(' ', 1)[1]}"
        return vals[:, s.scale_index], title, False

    def refresh(self) -> None:
        """Redraw both views, the slider, the plot and the status line from the session."""
        s = self.session
        self._sync_controls()
        shown = {slot: self._shown(slot) for slot in SLOTS if s.meshes[slot] is not None}
        for slot, (vals, title, dis) in shown.items():
            group = [v for sl, (v, _t, d) in shown.items() if d == dis and v is not None]
            if s.shared_range and vals is not None and len(group) > 1:
                clim = _finite_range(np.concatenate(group))
            else:
                clim = _finite_range(vals)
            self.views[slot].set_scalars(vals, clim, s.colormap, title)
        best, truth = s.best_match(), s.true_match()
        # the heatmap's view now, the picked one (and the plot) once the event loop runs: a
        # click's answer is on screen after one frame; VTK's own render on the button release
        # then draws the picked view's marker and the deferred frame is dropped
        order = SLOTS if s.pick is None or s.pick[0] == "B" else SLOTS[::-1]
        for k, slot in enumerate(order):
            view = self.views[slot]
            if s.meshes[slot] is None:
                continue
            view.set_markers(
                pick=s.pick[1] if s.pick and s.pick[0] == slot else None,
                best=best[1] if best and best[0] == slot else None,
                truth=truth[1] if truth and truth[0] == slot else None)
            view.render() if k == 0 else view.render_soon()
        self._update_status(best, truth)
        if not self._plot_pending:
            self._plot_pending = True
            QTimer.singleShot(0, self._deferred_plot)

    def _deferred_plot(self) -> None:
        """The descriptor plot of the current pick (matplotlib: after the heatmap's frame)."""
        self._plot_pending = False
        s = self.session
        self._update_plot(s.best_match(), s.true_match())

    def _sync_controls(self) -> None:
        s = self.session
        n = s.n_columns()
        self.slider.blockSignals(True)
        self.slider.setRange(0, max(n - 1, 0))
        self.slider.setValue(s.scale_index)
        self.slider.setTickInterval(1 if n <= 32 else 10)
        self.slider.blockSignals(False)
        self.scale_label.setText(s.scale_label())
        if self.cmap_box.currentText() != s.colormap:
            self.cmap_box.setCurrentText(s.colormap)
        for act in self.cmap_group.actions():
            act.setChecked(act.text() == s.colormap)
        self.clear_btn.setEnabled(s.pick is not None)
        both = s.normalized() is not None
        for k in ("exp_map", "exp_nn", "polyscope"):
            self.actions_[k].setEnabled(both)
        # the same test as stacked_descriptors(s) is not None, without stacking 163K-row
        # arrays on every refresh (17 ms each at 163,842 vertices)
        have = any(s.result("A", k) is not None and s.result("B", k) is not None
                   and s.result("A", k).values.shape[1] == s.result("B", k).values.shape[1]
                   for k in KINDS)
        self.actions_["fmap"].setEnabled(have and self._fmap_job is None)
        self.actions_["show_map"].setEnabled(self.fmap is not None)
        self.actions_["show_map"].setChecked(self.show_map and self.fmap is not None)
        self.actions_["exp_fmap"].setEnabled(self.fmap is not None)
        self.actions_["exp_a"].setEnabled(s.result("A") is not None)
        self.actions_["exp_b"].setEnabled(s.result("B") is not None)
        for k in ("gt_identity", "gt_vts", "gt_map"):
            self.actions_[k].setEnabled(all(s.meshes[x] is not None for x in SLOTS))

    def _update_plot(self, best, truth) -> None:
        s = self.session
        if s.pick is None or s.values(s.pick[0]) is None:
            if not self.plot.empty:
                self.plot.show_curves(None, None, None, None, "")
            return
        slot, i = s.pick
        x = list(s.scales()) if s.kind == "dep" else list(range(s.n_columns()))
        picked = s.values(slot)[i]
        bvals = s.values(best[0])[best[1]] if best else None
        tvals = s.values(truth[0])[truth[1]] if truth and s.values(truth[0]) is not None else None
        cur = x[s.scale_index] if s.scale_index < len(x) else None
        self.plot.show_curves(
            x, picked, bvals, tvals, "δ" if s.kind == "dep" else "dimension",
            labels=(f"picked {slot}:{i}", f"best match {best[0]}:{best[1]}" if best else "",
                    f"true match {truth[0]}:{truth[1]}" if truth else ""),
            current=cur, logx=s.kind == "dep")
        self.plot.ax.set_ylabel(KIND_LABELS[s.kind], fontsize=8)

    def _update_status(self, best, truth) -> None:
        s = self.session
        if s.pick is None:
            if s.ground_truth is not None and not self.queue.busy:
                self.info.setText(f"Ground truth: {s.gt_label}. Click a vertex.")
            return
        slot, i = s.pick
        p = s.meshes[slot].vertices[i]
        vals = s.values(slot)
        parts = [f"<b>{slot}:{i}</b>", f"({p[0]:.4g}, {p[1]:.4g}, {p[2]:.4g})"]
        if vals is not None and s.scale_index < vals.shape[1]:
            at = f"DEP at {s.scale_label()}" if s.kind == "dep" else s.scale_label()
            parts.append(f"{at}: {vals[i, s.scale_index]:.6g}")
            res = s.result(slot)
            if res is not None and res.proxy_size:
                parts.append(f"(on a proxy of {res.proxy_size} vertices)")
        if best is not None:
            parts.append(f"best match {best[0]}:{best[1]} (distance {best[2]:.4g})")
        if truth is not None:
            err = s.match_error()
            verdict = "" if err is None else f" — geodesic error <b>{err:.4f}</b>"
            parts.append(f"true match {truth[0]}:{truth[1]}{verdict}")
        elif s.ground_truth is not None:
            parts.append("no ground truth for this vertex")
        parts += [f"{sl} {self.views[sl].display_note}" for sl in SLOTS
                  if self.views[sl].display_note]
        self.info.setText("  ·  ".join(parts))

    # ================================================================= views and cameras
    def reset_views(self) -> None:
        for v in self.views.values():
            v.reset_view()
        if self._linked:
            self.set_linked_cameras(True)

    def set_linked_cameras(self, on: bool) -> None:
        """Share A's camera with B (both rotate together), or give B its own copy back."""
        from vtkmodules.vtkRenderingCore import vtkCamera

        self._linked = bool(on)
        self.actions_["link"].setChecked(self._linked)
        a, b = self.views["A"].plotter, self.views["B"].plotter
        if self._linked:
            b.renderer.SetActiveCamera(a.renderer.GetActiveCamera())
        else:
            cam = vtkCamera()
            cam.DeepCopy(a.renderer.GetActiveCamera())
            b.renderer.SetActiveCamera(cam)
        if not getattr(self, "_link_observers", False):
            # re-render the other view whenever one view's camera moves
            for me, you in (("A", "B"), ("B", "A")):
                self.views[me].plotter.iren.interactor.AddObserver(
                    "InteractionEvent", lambda *_a, y=you: self._linked and self.views[y].render())
            self._link_observers = True
        for v in self.views.values():
            v.render()

    # ================================================================= ground truth
    def ask_correspondence(self, kind: str) -> None:
        d = self._last_dir()
        if kind == "vts":
            pa, _ = QFileDialog.getOpenFileName(self, "Correspondence of A (.vts)", d,
                                                "VTS (*.vts);;All files (*)")
            if not pa:
                return
            pb, _ = QFileDialog.getOpenFileName(self, "Correspondence of B (.vts)",
                                                str(Path(pa).parent),
                                                "VTS (*.vts);;All files (*)")
            if pb:
                self.load_correspondence(pa, pb, "vts")
        else:
            pa, _ = QFileDialog.getOpenFileName(self, "Map A → B (0-based, line i = target of "
                                                "vertex i)", d, "All files (*)")
            if pa:
                self.load_correspondence(pa, None, "map")

    def load_correspondence(self, path_a: Optional[str] = None, path_b: Optional[str] = None,
                            kind: Optional[str] = None) -> bool:
        from dep_core.correspondence.ground_truth import load_correspondence

        s = self.session
        if s.meshes["A"] is None or s.meshes["B"] is None:
            self.error("Cannot load correspondence", "Load both meshes first.")
            return False
        try:
            src, tgt = load_correspondence(path_a, path_b, kind, n_a=s.meshes["A"].n_vertices,
                                           n_b=s.meshes["B"].n_vertices)
            label = kind or "map"
            if path_a:
                label += ": " + " + ".join(Path(p).name for p in (path_a, path_b) if p)
            s.set_ground_truth(src, tgt, f"{label} ({len(src):,} points)")
        except dep_core.DepError as err:
            self.error("Cannot load correspondence", str(err))
            return False
        self.info.setText(f"Ground truth loaded: {s.gt_label}.")
        return True

    # ================================================================= exports
    def _ask_save(self, title: str, name: str, filt: str = "CSV (*.csv)") -> Optional[str]:
        path, _ = QFileDialog.getSaveFileName(self, title, str(Path(self._last_dir()) / name), filt)
        return path or None

    def _stem(self, slot: str) -> str:
        p = self.session.paths[slot]
        return Path(p).stem if p else (self.session.meshes[slot].name or slot)

    def _export(self, what: str, fn) -> bool:
        try:
            written = fn()
        except (dep_core.DepError, OSError) as err:
            self.error("Export failed", f"Exporting {what} failed: {err}")
            return False
        self.info.setText(f"Wrote {written[0] if written else what}.")
        return True

    def export_descriptors(self, slot: str, path: Optional[str] = None) -> bool:
        """Write the current descriptor of ``slot`` as CSV in the ``dep compute`` format."""
        res = self.session.result(slot)
        if res is None:
            self.error("Export failed", f"Mesh {slot} has no {KIND_LABELS[self.session.kind]} yet.")
            return False
        path = path or self._ask_save(f"Export descriptors of {slot}",
                                      f"{self._stem(slot)}_{self.session.kind}.csv")
        if not path:
            return False
        return self._export(f"the descriptors of {slot}", lambda: dep_core.export_descriptors(
            path, self.session.meshes[slot], res))

    def export_dissimilarity(self, path: Optional[str] = None) -> bool:
        s = self.session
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
        from dep_core.io.export import export_scalar_map

        extra = {"picked": {"mesh": s.pick[0], "vertex": s.pick[1]}, "descriptor": s.kind,
                 "normalization": s.normalization()}
        return self._export("the dissimilarity map", lambda: export_scalar_map(
            path, s.meshes[target], d, "dissimilarity", extra=extra))

    def export_matches(self, path: Optional[str] = None) -> bool:
        s = self.session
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

    # ================================================================= correspondence (fmaps)
    def compute_correspondence(self, wait: bool = False) -> bool:
        """Start the functional-map job A → B from every descriptor computed on both meshes."""
        from .fmap_view import CorrespondenceJob, stacked_descriptors

        s = self.session
        stacked = stacked_descriptors(s)
        if stacked is None:
            self.error("Cannot compute the correspondence",
                       "Load both meshes and compute their descriptors first.")
            return False
        if self._fmap_job is not None:
            return False
        job = CorrespondenceJob(s.meshes["A"], s.meshes["B"], *stacked, parent=self)
        job.succeeded.connect(self._on_fmap_done)
        job.failed.connect(self._on_fmap_failed)
        job.progress.connect(self._on_fmap_progress)
        job.cancelled.connect(self._on_fmap_cancelled)
        job.finished.connect(self._on_fmap_finished)
        self._fmap_job = job
        if not self.queue.busy:     # the status bar's bar and Cancel belong to this job now
            self._show_progress(True)
            self.progress.setValue(0)
            self.progress.setFormat("correspondence %p%")
        self.info.setText(f"Computing the correspondence A → B from "
                          f"{' + '.join(k.upper() for k in stacked[2])}…")
        self._sync_controls()
        job.start()
        if wait:
            from PySide6.QtCore import QEventLoop

            loop = QEventLoop()
            job.finished.connect(loop.quit)
            if job.isRunning():
                loop.exec()
            from PySide6.QtWidgets import QApplication

            QApplication.processEvents()
        return True

    def _on_fmap_done(self, result: dict) -> None:
        self.fmap = result
        self._fmap_error = None
        self.show_map = True
        t = result.get("seconds", sum(result.get("timings", {}).values()))
        self.info.setText(f"Correspondence A → B from "
                          f"{' + '.join(k.upper() for k in result['kinds'])} in {t:.1f} s "
                          f"(functional map, operator {result['options']['operator'].upper()})."
                          " View ▸ Show correspondence toggles it.")
        self.refresh()

    def _on_fmap_progress(self, fraction: float, stage: str) -> None:
        if self.queue.busy:         # a descriptor job owns the bar
            return
        self.progress.setValue(int(1000 * fraction))
        self.stage.setText(f"correspondence: {stage}")

    def _on_fmap_cancelled(self) -> None:
        self.info.setText("Correspondence cancelled (F6 computes it again).")

    def _on_fmap_failed(self, message: str) -> None:
        self.error("Correspondence failed", message)

    def _on_fmap_finished(self) -> None:
        self._fmap_job = None
        if not self.queue.busy:
            self._show_progress(False)
        self._sync_controls()

    def clear_correspondence(self) -> None:
        if self._fmap_job is not None:
            self._fmap_job.stop_event.set()  # its result is dropped
            self._fmap_job.succeeded.disconnect(self._on_fmap_done)
            self._fmap_job.cancelled.disconnect(self._on_fmap_cancelled)
        self.fmap = None
        self._fmap_error = None
        self.show_map = False

    def set_show_map(self, on: bool) -> None:
        self.show_map = bool(on) and self.fmap is not None
        self.refresh()

    def _on_ground_truth_changed(self) -> None:
        self._fmap_error = None
        self.refresh()

    def correspondence_error(self) -> Optional[np.ndarray]:
        """Per-vertex geodesic error on A of the map (NaN without ground truth), or None."""
        s = self.session
        if self.fmap is None or s.ground_truth is None:
            return None
        if self._fmap_error is None:
            from .fmap_view import map_error

            self._fmap_error = map_error(s.meshes["B"], self.fmap["target"],
                                         s.ground_truth["A"])
        return self._fmap_error

    def _map_shown(self, slot: str):
        from .fmap_view import pattern, pull_back

        s = self.session
        if "pattern" not in self.fmap:
            pa = pattern(s.meshes["A"].vertices)
            self.fmap["pattern"] = pa
            self.fmap["pattern_b"] = pull_back(pa, self.fmap["target"], s.meshes["B"].vertices)
        if slot == "A":
            err = self.correspondence_error()
            if err is not None:
                return err, "map error\n(/sqrt area)", "map-error"
            return self.fmap["pattern"], "pattern\non A", False
        return self.fmap["pattern_b"], "pattern\nfrom A", False

    def export_correspondence(self, path: Optional[str] = None) -> bool:
        """Write the map A → B as ``source,target,distance`` CSV (the ``dep match`` format)."""
        if self.fmap is None:
            self.error("Export failed", "Compute the correspondence first.")
            return False
        path = path or self._ask_save("Export correspondence map",
                                      f"{self._stem('A')}_to_{self._stem('B')}_fmap.csv")
        if not path:
            return False
        s = self.session
        tgt = self.fmap["target"]
        extra = {"A": s.paths["A"], "B": s.paths["B"], "method": "fmap",
                 "descriptors": self.fmap["kinds"],
                 "options": {k: v for k, v in self.fmap["options"].items()}}
        return self._export("the correspondence", lambda: dep_core.export_matches(
            path, np.arange(len(tgt)), tgt, self.fmap["distance"], extra=extra))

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

    def save_screenshot(self, path: Optional[str] = None) -> bool:
        path = path or self._ask_save("Save screenshot", "dep_viewer.png", "PNG (*.png)")
        if not path:
            return False
        img = self.grab_image()
        tmp = f"{path}.part.png"
        ok = img.save(tmp, "PNG")
        if ok:
            os.replace(tmp, path)
        else:
            if os.path.exists(tmp):
                os.remove(tmp)
            self.error("Screenshot failed", f"{path}: cannot write the PNG file")
            return False
        self.info.setText(f"Saved {path}.")
        return True

    # ================================================================= parameters, polyscope
    def edit_parameters(self) -> None:
        dlg = panels.ParametersDialog(self.session.params, self)
        if not dlg.exec():
            return
        try:
            params = dlg.parameters()
        except (dep_core.DepError, ValueError) as err:
            self.error("Bad parameters", str(err))
            return
        self.apply_parameters(params)

    def apply_parameters(self, params) -> None:
        if params == self.session.params:
            return
        self.queue.cancel()
        self.session.set_parameters(params)
        if self.use_settings:
            panels.save_parameters(params)
        self.compute_missing()
        self.refresh()

    def inspect_in_polyscope(self) -> None:
        s = self.session
        ra, rb = s.result("A"), s.result("B")
        if ra is None or rb is None:
            self.error("Polyscope", "Both descriptors must be computed first.")
            return
        try:
            from .polyscope_view import launch_inspector

            dis, side = None, "A"
            if s.pick is not None:
                side = s.pick[0]
                dis = (s.dissimilarity_map(other(side)), s.pick[1])
            m = s.matches()
            self._polyscope = launch_inspector(
                s.meshes["A"], s.meshes["B"], ra.values, rb.values, list(ra.columns),
                dissimilarity=dis, matches=None if m is None else m[1], pick_side=side)
        except ImportError as err:
            self.error("Polyscope", f"The polyscope inspector is not available: {err}")
        except Exception as err:  # the inspector is optional: never take the viewer down
            self.error("Polyscope", f"Cannot start the polyscope inspector: {err}")
        else:
            self.info.setText("Polyscope inspector started in its own window.")

    # ================================================================= recent files, drops
    def _last_dir(self) -> str:
        for slot in SLOTS:
            if self.session.paths[slot]:
                return str(Path(self.session.paths[slot]).parent)
        return str(Path.home())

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

    # ================================================================= closing
    def closeEvent(self, event) -> None:  # noqa: N802 - Qt API
        # cancel and go: the job threads stop at their next check, nobody waits for them here
        self.queue.shutdown()
        if self._fmap_job is not None:
            # the correspondence thread is this window's child: it must not outlive it, so it
            # is stopped at its next step (well under a second) and waited for
            self._fmap_job.stop_event.set()
            self._fmap_job.wait(5000)
        for v in self.views.values():
            try:
                v.plotter.close()
            except Exception:
                pass
        super().closeEvent(event)


def _finite_range(values: Optional[np.ndarray]) -> Optional[tuple[float, float]]:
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

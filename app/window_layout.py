"""The main window's widgets: the controls below the views, the bottom panel (plot and
landmarks) and the splitters (:class:`LayoutMixin` of :class:`app.window.MainWindow`)."""
from __future__ import annotations

from PySide6.QtCore import Qt
from PySide6.QtGui import QFontMetrics
from PySide6.QtWidgets import (
    QCheckBox,
    QComboBox,
    QHBoxLayout,
    QLabel,
    QPushButton,
    QSizePolicy,
    QSlider,
    QSplitter,
    QTabWidget,
    QVBoxLayout,
    QWidget,
)

import dep_core

from . import actions as table
from .landmarks_panel import LandmarkPanel
from .model import COLORMAPS, KIND_LABELS, KINDS, SLOTS
from .plot_view import FastPlot


class StatusLabel(QLabel):
    """The status line's text, laid out when it is set (not while it is painted).

    A rich text laid out for the first time inside the label's paint asks for a repaint from
    there, which Qt defers to the next turn of the event loop: every new status text (a
    click, a δ step) composed the window a second time (10-20 ms with a software OpenGL).
    """

    def setText(self, text: str) -> None:  # noqa: N802 - Qt API
        super().setText(text)
        self.sizeHint()     # lays the text out now


class StatusLine(QWidget):
    """The status line's label at the size the status bar gives it, outside any layout.

    A label in a layout lays its window out again at every new text (``QLabel.setText`` asks
    its parent's layout, which then asks the window's): that relayout came after the window
    was composed and repainted the status bar, a second composition. Here the label's parent
    has no layout: a new text only repaints the label, in the same composition as the views.
    """

    def __init__(self, label: QLabel, height: int):
        super().__init__()
        self.label = label
        label.setParent(self)
        self.setFixedHeight(height)
        self.setSizePolicy(QSizePolicy.Ignored, QSizePolicy.Fixed)

    def resizeEvent(self, event) -> None:  # noqa: N802 - Qt API
        self.label.setGeometry(self.rect())
        super().resizeEvent(event)


class LayoutMixin:
    """Builds the central widget; the window wires it (app.window)."""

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
                               "energy). ← → step it anywhere in the window but a text field")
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
        specs = table.by_key()
        for what, text, key in table.LOOK_BUTTONS:
            btn = QPushButton(text)
            btn.setToolTip(f"{specs[key].tip} ({specs[key].shortcut})")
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
        self.params_reset.clicked.connect(lambda: self.reset_parameters())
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


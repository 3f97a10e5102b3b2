"""Side panels of the main window: the parameters dialog and the descriptor plot (paper Fig. 6).

The dialog's choices persist through QSettings (``load_parameters`` / ``save_parameters``); the
scripted mode never calls them, so scripted runs use the library defaults. :func:`settings` is
the user's file unless ``DEP_VIEWER_SETTINGS`` names another ini file (the test suite points it
at a temporary one: ``QSettings(org, app)`` ignores ``QSettings.setDefaultFormat``).
"""
from __future__ import annotations

import os
from collections.abc import Sequence

import numpy as np
from matplotlib.backends.backend_qtagg import FigureCanvasQTAgg
from matplotlib.figure import Figure
from PySide6.QtCore import QSettings
from PySide6.QtWidgets import (
    QComboBox,
    QDialog,
    QDialogButtonBox,
    QDoubleSpinBox,
    QFormLayout,
    QLabel,
    QLineEdit,
    QSpinBox,
    QWidget,
)

import dep_core

from .model import NORMALIZATIONS, Parameters
from .model.texts import ERROR_UNIT

SETTINGS_ORG = "dep-viewer"
SETTINGS_APP = "dep-viewer"
GEODESICS = ("dijkstra", "heat", "exact")


#: An ini file to use instead of the user's settings (tests, portable set-ups).
SETTINGS_ENV = "DEP_VIEWER_SETTINGS"


def settings() -> QSettings:
    """The viewer's settings: ``$DEP_VIEWER_SETTINGS`` (an ini file) or the user's own."""
    path = os.environ.get(SETTINGS_ENV)
    if path:
        return QSettings(path, QSettings.IniFormat)
    return QSettings(SETTINGS_ORG, SETTINGS_APP)


def load_parameters() -> Parameters:
    """Parameters saved by the dialog, or the defaults when none (or unreadable) are saved."""
    s = settings()
    try:
        text = str(s.value("params/scales", "") or "")
        scales = tuple(float(t) for t in text.split(",") if t.strip()) or None
        p = Parameters(scales=scales, num_scales=int(s.value("params/num_scales", 0) or 0),
                       c=float(s.value("params/c", Parameters.c)),
                       geodesic=str(s.value("params/geodesic", "dijkstra")),
                       normalization=str(s.value("params/normalization", "default")))
        p.spec("dep")  # validates
        if p.normalization not in NORMALIZATIONS:
            raise ValueError(p.normalization)
        return p
    except (ValueError, TypeError, dep_core.DepError):
        return Parameters()


def save_parameters(p: Parameters) -> None:
    s = settings()
    s.setValue("params/scales", ",".join(f"{x:.17g}" for x in (p.scales or ())))
    s.setValue("params/num_scales", int(p.num_scales))
    s.setValue("params/c", float(p.c))
    s.setValue("params/geodesic", p.geodesic)
    s.setValue("params/normalization", p.normalization)


class ParametersDialog(QDialog):
    """Scales (paper / k/Q / a list), c, geodesic method, matching normalisation."""

    MODES = ("Paper's 16 scales (DEP16)", "Uniform δ = k/Q", "Custom list")

    def __init__(self, params: Parameters, parent: QWidget | None = None):
        super().__init__(parent)
        self.setWindowTitle("DEP parameters")
        form = QFormLayout(self)
        self.mode = QComboBox()
        self.mode.addItems(self.MODES)
        self.q = QSpinBox()
        self.q.setRange(1, 1000)
        self.q.setValue(params.num_scales or 100)
        shown = params.scales or dep_core.PAPER_SCALES
        self.custom = QLineEdit(",".join(f"{x:g}" for x in shown))
        self.custom.setPlaceholderText("0.01, 0.05, 0.1, 1")
        self.c = QDoubleSpinBox()
        self.c.setDecimals(4)
        self.c.setRange(0.0001, 0.9999)
        self.c.setSingleStep(0.01)
        self.c.setValue(params.c)
        self.geodesic = QComboBox()
        self.geodesic.addItems(GEODESICS)
        self.geodesic.setCurrentText(params.geodesic)
        self.norm = QComboBox()
        self.norm.addItems(NORMALIZATIONS)
        self.norm.setCurrentText(params.normalization)
        self.norm.setToolTip("default: DEP compared raw, HKS/WKS z-scored (pooled over both)")
        form.addRow("Scales", self.mode)
        form.addRow("Q (δ = k/Q)", self.q)
        form.addRow("δ list", self.custom)
        form.addRow("c (r = c/ρ)", self.c)
        form.addRow("Geodesics", self.geodesic)
        form.addRow("Matching normalisation", self.norm)
        self.mode.currentIndexChanged.connect(self._mode_changed)
        self.mode.setCurrentIndex(1 if params.num_scales else (2 if params.scales else 0))
        self._mode_changed(self.mode.currentIndex())
        buttons = QDialogButtonBox(QDialogButtonBox.Ok | QDialogButtonBox.Cancel
                                   | QDialogButtonBox.RestoreDefaults)
        buttons.accepted.connect(self.accept)
        buttons.rejected.connect(self.reject)
        buttons.button(QDialogButtonBox.RestoreDefaults).clicked.connect(self._defaults)
        buttons.button(QDialogButtonBox.RestoreDefaults).setToolTip(
            f"The paper's parameters: 16 scales, c = {dep_core.DEFAULT_C:g}, Dijkstra geodesics")
        self.error = QLabel("")
        self.error.setStyleSheet("color: #b00")
        self.error.setWordWrap(True)
        form.addRow(self.error)
        form.addRow(buttons)
        self.value: Parameters | None = None
        self.last_error = ""
        self.mode.setToolTip("Which δ the DEP descriptor is computed at: the paper's 16, "
                             "k/Q for k = 1..Q, or a list you type")
        self.q.setToolTip("Q: the number of uniform scales δ = 1/Q, 2/Q, …, 1")
        self.custom.setToolTip("Scales δ in (0, 1], separated by commas")
        self.c.setToolTip("Regularisation of the evolution: r = c / ρ (docs/SPEC.md §1)")
        self.geodesic.setToolTip("How the geodesic distances are computed: Dijkstra on the "
                                 "edges (default), the heat method, or exact (libigl)")

    def accept(self) -> None:
        """OK: the values are checked first; a bad one is said here and the dialog stays
        open with what was typed."""
        try:
            self.value = self.parameters()
        except (dep_core.DepError, ValueError) as err:
            self.last_error = str(err)
            self.error.setText(self.last_error)
            return
        self.last_error = ""
        super().accept()

    def _mode_changed(self, i: int) -> None:
        self.q.setEnabled(i == 1)
        self.custom.setEnabled(i == 2)

    def _defaults(self) -> None:
        d = Parameters()
        self.mode.setCurrentIndex(0)
        self.c.setValue(d.c)
        self.geodesic.setCurrentText(d.geodesic)
        self.norm.setCurrentText(d.normalization)

    def parameters(self) -> Parameters:
        """The chosen parameters (raises DepError/ValueError for an unreadable δ list)."""
        mode = self.mode.currentIndex()
        scales, q = None, 0
        if mode == 1:
            q = self.q.value()
        elif mode == 2:
            try:
                scales = tuple(float(t) for t in self.custom.text().replace(";", ",").split(",")
                               if t.strip())
            except ValueError:
                raise dep_core.ParameterError(
                    f"cannot read the δ list {self.custom.text()!r}") from None
        p = Parameters(scales=scales, num_scales=q, c=float(self.c.value()),
                       geodesic=self.geodesic.currentText(),
                       normalization=self.norm.currentText())
        p.spec("dep")  # raises ParameterError for δ outside (0, 1]
        return p


def show_content(plot, c) -> None:
    """Draw an :class:`app.model.texts.PlotContent` on ``plot`` (the on-screen
    :class:`app.plot_view.FastPlot` or a :class:`DescriptorPlot`: the same methods)."""
    if c.mode == "error":
        plot.show_error_curve(c.curve[0], c.curve[1], c.mean)
    elif c.mode == "message":
        plot.show_message(c.message)
    elif c.mode == "empty":
        if not plot.empty or plot.message:
            plot.show_curves(None, None, None, None, "")
    else:
        plot.set_ylabel(c.ylabel)
        plot.show_curves(list(c.x), c.picked, c.best, c.truth, c.xlabel, labels=c.labels,
                         current=c.current, logx=c.logx)


class DescriptorPlot(FigureCanvasQTAgg):
    """The picked vertex's descriptor across scales beside its best (and true) match's."""

    def __init__(self, parent: QWidget | None = None):
        self.figure = Figure(figsize=(4.2, 2.3), dpi=90, tight_layout=True)
        super().__init__(self.figure)
        self.setParent(parent)
        self.ax = self.figure.add_subplot(111)
        self.message = ""
        self.show_curves(None, None, None, None, "")

    def print_figure(self, *args, **kwargs):
        """Save the figure (Figures ▸ Plot as PNG/SVG) and stay live: matplotlib's Qt canvas
        marks a draw pending after saving without scheduling one, and every later
        ``draw_idle`` was then skipped — the plot froze until a resize."""
        super().print_figure(*args, **kwargs)
        self._draw_pending = False
        self.draw_idle()

    def show_message(self, text: str) -> None:
        """Empty axes with a line of text (a pick on a mesh whose descriptor is not there)."""
        ax = self.ax
        ax.clear()
        self.empty, self.message = True, text
        ax.set_title("Descriptor of the picked vertex", fontsize=9)
        ax.text(0.5, 0.5, text, ha="center", va="center", transform=ax.transAxes, fontsize=8,
                color="0.35", wrap=True)
        ax.set_xticks([])
        ax.set_yticks([])
        self.draw_idle()

    def show_error_curve(self, thresholds, fraction, mean: float | None) -> None:
        """The map's cumulative geodesic error curve (docs/SPEC.md §8) and its mean."""
        ax = self.ax
        ax.clear()
        self.empty, self.message = False, ""
        title = "Correspondence A → B: error curve"
        if mean is not None:
            title += f" (mean {mean:.3g})"
        ax.set_title(title, fontsize=9)
        ax.plot(thresholds, 100.0 * np.asarray(fraction), color="#1f5fbf", lw=1.6)
        ax.set_xlabel(f"geodesic error ({ERROR_UNIT})", fontsize=8)
        ax.set_ylabel("% of vertices of A", fontsize=8)
        ax.set_ylim(0, 101)
        ax.set_xlim(float(thresholds[0]), float(thresholds[-1]))
        ax.tick_params(labelsize=7)
        ax.grid(alpha=0.25)
        self.draw_idle()

    def show_curves(self, x: Sequence[float] | None, picked: np.ndarray | None,
                    best: np.ndarray | None, truth: np.ndarray | None, xlabel: str,
                    labels: tuple[str, str, str] = ("picked", "best match", "true match"),
                    current: float | None = None, logx: bool = False) -> None:
        ax = self.ax
        self.empty, self.message = picked is None, ""
        ax.clear()
        ax.set_title("Descriptor of the picked vertex", fontsize=9)
        ax.tick_params(labelsize=7)
        if picked is None:
            ax.text(0.5, 0.5, "click a vertex on either mesh", ha="center", va="center",
                    transform=ax.transAxes, fontsize=8, color="0.4")
            ax.set_xticks([])
            ax.set_yticks([])
        else:
            dense = len(x) > 32  # markers only where they can be told apart
            ax.plot(x, picked, "-" if dense else "-o", color="#e8112d", ms=2.5, lw=1.4,
                    label=labels[0])
            if best is not None:
                ax.plot(x, best, "--" if dense else "--s", color="0.15", ms=2.5, lw=1.2,
                        label=labels[1])
            if truth is not None:
                ax.plot(x, truth, ":", color="#17a34a", lw=1.6, label=labels[2])
            if current is not None:
                ax.axvline(current, color="0.6", lw=0.8)
            if logx:
                ax.set_xscale("log")
            ax.set_xlabel(xlabel, fontsize=8)
            ax.legend(fontsize=7, frameon=False, loc="best")
            ax.grid(alpha=0.25)
        self.draw_idle()

"""Small dialogs of the main window: colour range, go to vertex, figure size, help texts.

Every dialog checks its values when OK is pressed; a value it cannot take is said in a message
inside the dialog (``error`` label, also :attr:`ValidatingDialog.last_error`) and the dialog
stays open with what was typed — nothing is lost.
"""
from __future__ import annotations

from typing import ClassVar

from PySide6.QtWidgets import (
    QAbstractSpinBox,
    QCheckBox,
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

from .model.colour import ColourSettings

SHORTCUTS = (
    ("Click a vertex", "pick it: the other mesh shows the descriptor distance to it"),
    ("Drag / wheel / Shift-drag", "rotate / zoom / pan the view"),
    ("← → (slider focused)", "previous / next scale δ"),
    ("Esc", "clear the pick"),
    ("R", "reset both views: whole shapes, same direction, the up axis upward"),
    ("P / B / T", "look at the picked vertex / its best match / its true match"),
    ("L", "add the picked vertex as a landmark"),
    ("G", "go to a vertex by its id"),
    ("M", "show the correspondence (after F6)"),
    ("E", "map error on A instead of its source pattern"),
    ("W", "next rendering style (surface, edges, wireframe)"),
    ("Ctrl+O / Ctrl+Shift+O", "open mesh A / B (or drop a file on a view)"),
    ("Ctrl+S", "screenshot of the window"),
    ("Ctrl+L", "link the cameras"),
    ("Ctrl+P", "parameters"),
    ("F5 / F6", "compute the descriptors / the correspondence"),
    ("Ctrl+I", "inspect in polyscope"),
)

def about_text() -> str:
    """The About box: version, what it is, the paper to cite."""
    return (f"<h3>DEP Viewer {dep_core.__version__}</h3>"
            "<p>Compare two meshes with the DEP shape descriptor (discrete time evolution "
            "process), HKS and WKS: score maps across scales, the descriptor distance to a "
            "picked vertex, its best and true match, dense correspondences.</p>"
            "<p>Please cite:<br>S. Melzi, M. Ovsjanikov, G. Roffo, M. Cristani, U. Castellani. "
            "<i>Discrete time evolution process descriptor for shape analysis and matching</i>. "
            "ACM Transactions on Graphics 37(1), Article 4, 2018. doi:10.1145/3144454</p>"
            "<p>See CITATION.cff in the repository.</p>")


def shortcuts_html() -> str:
    rows = "".join(f"<tr><td><b>{k}</b></td><td>&nbsp;&nbsp;{v}</td></tr>" for k, v in SHORTCUTS)
    return f"<table>{rows}</table>"


class ValidatingDialog(QDialog):
    """A dialog whose OK runs :meth:`validate`; a ValueError/DepError keeps it open."""

    def __init__(self, title: str, parent: QWidget | None = None):
        super().__init__(parent)
        self.setWindowTitle(title)
        self.setMinimumWidth(380)      # room for a message of two or three lines
        self.form = QFormLayout(self)
        self.error = QLabel("")
        self.error.setStyleSheet("color: #b00")
        self.error.setWordWrap(True)
        self.last_error = ""
        self.value = None

    def finish(self) -> None:
        self.buttons = QDialogButtonBox(QDialogButtonBox.Ok | QDialogButtonBox.Cancel)
        self.buttons.accepted.connect(self.accept)
        self.buttons.rejected.connect(self.reject)
        self.form.addRow(self.error)
        self.form.addRow(self.buttons)
        self.error.setVisible(False)
        # the message is checked again at every edit: it goes once the value is fixed (it
        # stayed, though wrong, until OK was pressed again)
        for w in self.findChildren(QLineEdit):
            w.textChanged.connect(self._recheck)
        for w in self.findChildren(QAbstractSpinBox):
            w.editingFinished.connect(self._recheck)
            if hasattr(w, "valueChanged"):
                w.valueChanged.connect(self._recheck)
        for w in self.findChildren(QComboBox):
            w.currentIndexChanged.connect(self._recheck)
        for w in self.findChildren(QCheckBox):
            w.toggled.connect(self._recheck)

    def _show_error(self, text: str) -> None:
        self.last_error = text
        self.error.setText(text)
        self.error.setVisible(bool(text))
        # the dialog grows to the wrapped message (a fixed-size form cut it off)
        self.layout().activate()
        self.resize(self.width(), max(self.height(), self.sizeHint().height()))

    def _recheck(self, *_a) -> None:
        if not self.last_error:
            return
        try:
            self.validate()
        except (ValueError, dep_core.DepError) as err:
            self._show_error(str(err))
        else:
            self._show_error("")

    def validate(self):  # pragma: no cover - overridden
        raise NotImplementedError

    def accept(self) -> None:
        try:
            self.value = self.validate()
        except (ValueError, dep_core.DepError) as err:
            self._show_error(str(err))
            return   # stays open, with what was typed
        self._show_error("")
        super().accept()


class ColourDialog(ValidatingDialog):
    """The colour range: percentile clip, min–max or manual; log scale; lock across δ."""

    LABELS: ClassVar[dict[str, str]] = {"percentile": "Percentile clip",
                                        "minmax": "Minimum – maximum", "manual": "Manual"}

    def __init__(self, settings: ColourSettings, parent: QWidget | None = None):
        super().__init__("Colour range", parent)
        self.mode = QComboBox()
        for k, v in self.LABELS.items():
            self.mode.addItem(v, k)
        self.mode.setCurrentIndex(list(self.LABELS).index(settings.mode))
        self.mode.setToolTip("How the colour range is chosen: a percentile clip ignores a thin "
                             "tail of outliers; min–max spans every value; manual takes the "
                             "two numbers below")
        self.low = QDoubleSpinBox(decimals=2, minimum=0.0, maximum=100.0, singleStep=0.5)
        self.high = QDoubleSpinBox(decimals=2, minimum=0.0, maximum=100.0, singleStep=0.5)
        self.low.setValue(settings.low_pct)
        self.high.setValue(settings.high_pct)
        self.vmin = QLineEdit("" if settings.vmin is None else f"{settings.vmin:g}")
        self.vmax = QLineEdit("" if settings.vmax is None else f"{settings.vmax:g}")
        self.vmin.setPlaceholderText("e.g. 0")
        self.vmax.setPlaceholderText("e.g. 2.5")
        self.log = QCheckBox("Log scale (positive values)")
        self.log.setChecked(settings.log)
        self.lock = QCheckBox("Lock the range across scales (δ)")
        self.lock.setChecked(settings.lock)
        self.lock.setToolTip("Take the range over every scale at once, so colours mean the "
                             "same while δ is stepped")
        self.form.addRow("Range", self.mode)
        self.form.addRow("Low percentile", self.low)
        self.form.addRow("High percentile", self.high)
        self.form.addRow("Minimum", self.vmin)
        self.form.addRow("Maximum", self.vmax)
        self.form.addRow(self.log)
        self.form.addRow(self.lock)
        self.mode.currentIndexChanged.connect(self._mode_changed)
        self._mode_changed()
        self.finish()

    def _mode_changed(self, *_a) -> None:
        m = self.mode.currentData()
        self.low.setEnabled(m == "percentile")
        self.high.setEnabled(m == "percentile")
        self.vmin.setEnabled(m == "manual")
        self.vmax.setEnabled(m == "manual")

    @staticmethod
    def _number(edit: QLineEdit, what: str) -> float | None:
        text = edit.text().strip()
        if not text:
            return None
        try:
            return float(text)
        except ValueError:
            raise ValueError(f"the {what} {text!r} is not a number") from None

    def validate(self) -> ColourSettings:
        mode = self.mode.currentData()
        vmin, vmax = self._number(self.vmin, "minimum"), self._number(self.vmax, "maximum")
        return ColourSettings(mode=mode, low_pct=self.low.value(), high_pct=self.high.value(),
                              vmin=vmin, vmax=vmax, log=self.log.isChecked(),
                              lock=self.lock.isChecked())


class GoToVertexDialog(ValidatingDialog):
    """Pick a vertex by its id: slot and 0-based index, checked against the mesh."""

    def __init__(self, sizes: dict, slot: str = "A", parent: QWidget | None = None):
        super().__init__("Go to vertex", parent)
        self.sizes = sizes
        self.slot = QComboBox()
        for s, n in sizes.items():
            if n:
                self.slot.addItem(f"{s} ({n:,} vertices)", s)
        i = self.slot.findData(slot)
        self.slot.setCurrentIndex(max(i, 0))
        self.index = QLineEdit()
        self.index.setPlaceholderText("0-based vertex id")
        self.landmark = QCheckBox("Also add it as a landmark")
        self.form.addRow("Mesh", self.slot)
        self.form.addRow("Vertex", self.index)
        self.form.addRow(self.landmark)
        self.finish()

    def validate(self) -> tuple[str, int]:
        slot = self.slot.currentData()
        if slot is None:
            raise ValueError("no mesh is loaded")
        text = self.index.text().strip()
        try:
            i = int(text)
        except ValueError:
            raise ValueError(f"{text!r} is not a vertex id (a whole number)") from None
        n = self.sizes[slot]
        if not 0 <= i < n:
            raise ValueError(f"mesh {slot} has {n:,} vertices: ids 0 to {n - 1}")
        return slot, i


class FigureDialog(ValidatingDialog):
    """Size (and background) of an exported view image or animation."""

    def __init__(self, title: str, size: tuple[int, int], animation: bool = False,
                 parent: QWidget | None = None):
        super().__init__(title, parent)
        self.width = QSpinBox(minimum=16, maximum=8192, value=int(size[0]))
        self.height = QSpinBox(minimum=16, maximum=8192, value=int(size[1]))
        self.form.addRow("Width (px)", self.width)
        self.form.addRow("Height (px)", self.height)
        self.transparent = QCheckBox("Transparent background")
        self.transparent.setChecked(not animation)
        self.fps = QSpinBox(minimum=1, maximum=60, value=4)
        from .figures import DEFAULT_FIGURE_STYLE, FIGURE_STYLES

        self.style = QComboBox()
        for key, look in FIGURE_STYLES.items():
            self.style.addItem(look.label, key)
        self.style.setCurrentIndex(list(FIGURE_STYLES).index(DEFAULT_FIGURE_STYLE))
        self.style.setToolTip("Light: dark text on white (or on nothing), for a paper's page. "
                              "Screen: the window's dark background and white text.")
        self.form.addRow("Style", self.style)
        if animation:
            self.form.addRow("Frames per second", self.fps)
        else:
            self.form.addRow(self.transparent)
        self.animation = animation
        self.finish()

    def validate(self) -> dict:
        w, h = self.width.value(), self.height.value()
        if w * h > 40_000_000:
            raise ValueError(f"{w} × {h} is too large (at most 40 megapixels)")
        return {"size": (w, h), "transparent": self.transparent.isChecked(),
                "fps": self.fps.value(), "style": self.style.currentData()}


__all__ = [
    "SHORTCUTS",
    "ColourDialog",
    "FigureDialog",
    "GoToVertexDialog",
    "ValidatingDialog",
    "about_text",
    "shortcuts_html",
]

"""The interactive descriptor plot (paper Fig. 6 style) drawn with pyqtgraph.

matplotlib took ~200 ms to redraw the plot after a click on a 12.5K-vertex pair (the window was
busy until then) and lagged a δ-slider drag; pyqtgraph keeps its curves as Qt graphics items
and only replaces their data, a few milliseconds. The exported plot (File ▸ Figures ▸ Plot as
PNG/SVG) stays matplotlib's: :attr:`FastPlot.figure` replays the last drawing on a
:class:`app.panels.DescriptorPlot` kept aside, so the file is what it was, and exporting never
touches the plot on screen.

:class:`FastPlot` has the calls of ``DescriptorPlot`` the window makes: ``show_curves``,
``show_message``, ``show_error_curve``, ``set_ylabel`` and the ``empty`` / ``message`` state.
"""
from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import pyqtgraph as pg
from PySide6.QtCore import QSize, Qt
from PySide6.QtWidgets import QWidget

from .model.texts import ERROR_UNIT

#: The curves' pens: the pick red (the views' pick colour), the best match dark, the truth green.
PENS = {"picked": pg.mkPen("#e8112d", width=1.6),
        "best": pg.mkPen("#262626", width=1.3, style=Qt.DashLine),
        "truth": pg.mkPen("#17a34a", width=1.8, style=Qt.DotLine)}
SYMBOLS = {"picked": "o", "best": "s", "truth": None}
#: A δ step redraws the plot at once (it costs a few ms): no deferral needed.
REDRAW_DELAY_MS = 0
TITLE = "Descriptor of the picked vertex"
#: The size the window lays the plot out at (matplotlib's 4.2 × 2.3 in at 90 dpi, as before).
SIZE_HINT = (378, 207)
#: Ticks of a log δ axis: the decades only (every δ labelled overlapped).
LOG_TICKS = [[(-2.0, "0.01"), (-1.0, "0.1"), (0.0, "1")], []]


class FastPlot(pg.PlotWidget):
    """The picked vertex's descriptor across scales beside its best (and true) match's."""

    def __init__(self, parent: QWidget | None = None):
        super().__init__(parent, background="w")
        item = self.getPlotItem()
        item.showGrid(x=True, y=True, alpha=0.25)
        item.setMenuEnabled(False)
        item.hideButtons()
        for name in ("left", "bottom"):
            axis = item.getAxis(name)
            axis.setPen("#444444")
            axis.setTextPen("#444444")
        self.legend = item.addLegend(offset=(8, 8), labelTextSize="7pt", labelTextColor="#222222",
                                     brush=pg.mkBrush(255, 255, 255, 200))
        self.curves = {k: item.plot([], [], pen=PENS[k], name=k) for k in PENS}
        self.current = pg.InfiniteLine(angle=90, pen=pg.mkPen("#999999", width=0.8))
        item.addItem(self.current)
        self.note = pg.TextItem("", color="#666666", anchor=(0.5, 0.5))
        item.addItem(self.note, ignoreBounds=True)
        self.empty, self.message = True, ""
        self._last: tuple = ("show_curves", (None, None, None, None, ""), {})
        self._ylabel = ""
        self.show_curves(None, None, None, None, "")

    def sizeHint(self) -> QSize:  # noqa: N802 - Qt API
        return QSize(*SIZE_HINT)

    # ------------------------------------------------------------------ drawing
    def _frame(self, title: str, xlabel: str = "", logx: bool = False) -> pg.PlotItem:
        item = self.getPlotItem()
        item.setTitle(title, size="9pt", color="#222222")
        item.setLabel("bottom", xlabel, **{"font-size": "8pt"})
        item.setLogMode(x=logx, y=False)
        item.getAxis("bottom").setTicks(LOG_TICKS if logx else None)
        return item

    def _blank(self, text: str) -> None:
        for c in self.curves.values():
            c.setData([], [])
        self.current.hide()
        self.legend.hide()
        item = self.getPlotItem()
        item.setXRange(0, 1, padding=0)
        item.setYRange(0, 1, padding=0)
        self.note.setText(text)
        self.note.setPos(0.5, 0.5)
        self.note.show()
        for name in ("left", "bottom"):
            item.getAxis(name).setStyle(showValues=False)

    def _axes_on(self) -> None:
        item = self.getPlotItem()
        for name in ("left", "bottom"):
            item.getAxis(name).setStyle(showValues=True)
        self.note.hide()

    def show_message(self, text: str) -> None:
        """Empty axes with a line of text (a pick on a mesh whose descriptor is not there)."""
        self._last = ("show_message", (text,), {})
        self.empty, self.message = True, text
        self._frame(TITLE)
        self._blank(text)

    def show_error_curve(self, thresholds, fraction, mean: float | None) -> None:
        """The map's cumulative geodesic error curve (docs/SPEC.md §8) and its mean."""
        self._last = ("show_error_curve", (thresholds, fraction, mean), {})
        self.empty, self.message = False, ""
        title = "Correspondence A → B: error curve" + (f" (mean {mean:.3g})"
                                                        if mean is not None else "")
        item = self._frame(title, f"geodesic error ({ERROR_UNIT})")
        self._axes_on()
        item.setLabel("left", "% of vertices of A", **{"font-size": "8pt"})
        for k, c in self.curves.items():
            c.setData([], []) if k != "picked" else c.setData(
                np.asarray(thresholds, float), 100.0 * np.asarray(fraction, float),
                pen=pg.mkPen("#1f5fbf", width=1.6), symbol=None)
        self.current.hide()
        self.legend.hide()
        item.setXRange(float(thresholds[0]), float(thresholds[-1]), padding=0)
        item.setYRange(0, 101, padding=0)

    def show_curves(self, x: Sequence[float] | None, picked: np.ndarray | None,
                    best: np.ndarray | None, truth: np.ndarray | None, xlabel: str,
                    labels: tuple[str, str, str] = ("picked", "best match", "true match"),
                    current: float | None = None, logx: bool = False) -> None:
        self._last = ("show_curves", (x, picked, best, truth, xlabel),
                      {"labels": labels, "current": current, "logx": logx})
        self.empty, self.message = picked is None, ""
        item = self._frame(TITLE, xlabel if picked is not None else "", logx)
        if picked is None:
            self._blank("click a vertex on either mesh")
            return
        self._axes_on()
        item.setLabel("left", self._ylabel, **{"font-size": "8pt"})
        xs = np.asarray(x, dtype=np.float64)
        dense = len(xs) > 32      # markers only where they can be told apart
        self.legend.clear()
        for (key, ys), label in zip((("picked", picked), ("best", best), ("truth", truth)),
                                    labels):
            c = self.curves[key]
            if ys is None:
                c.setData([], [])
                continue
            sym = None if dense else SYMBOLS[key]
            c.setData(xs, np.asarray(ys, dtype=np.float64), pen=PENS[key], symbol=sym,
                      symbolSize=5, symbolPen=PENS[key], symbolBrush=PENS[key].color())
            self.legend.addItem(c, label)
        self.legend.show()
        if current is not None:
            self.current.setPos(np.log10(current) if logx else current)
            self.current.show()
        else:
            self.current.hide()
        item.enableAutoRange()

    def set_ylabel(self, text: str) -> None:
        self._ylabel = str(text)
        if not self.empty:
            self.getPlotItem().setLabel("left", self._ylabel, **{"font-size": "8pt"})

    # ------------------------------------------------------------------ export
    @property
    def figure(self):
        """A matplotlib Figure of what the plot shows (for PNG/SVG export): the last drawing
        replayed on a :class:`app.panels.DescriptorPlot` kept aside (never shown)."""
        from .panels import DescriptorPlot

        if getattr(self, "_export", None) is None:
            self._export = DescriptorPlot()
        name, args, kwargs = self._last
        getattr(self._export, name)(*args, **kwargs)
        if name == "show_curves" and args[1] is not None and self._ylabel:
            self._export.ax.set_ylabel(self._ylabel, fontsize=8)
        return self._export.figure


__all__ = ["REDRAW_DELAY_MS", "FastPlot"]

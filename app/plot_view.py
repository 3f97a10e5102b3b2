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
from PySide6.QtCore import QCoreApplication, QEvent, QSize, Qt
from PySide6.QtGui import QImage, QPainter
from PySide6.QtWidgets import QGraphicsWidget, QWidget

from .model.texts import ERROR_UNIT

#: The curves' pens: the pick red (the views' pick colour), the best match dark, the truth green.
PENS = {"picked": pg.mkPen("#e8112d", width=1.6),
        "best": pg.mkPen("#262626", width=1.3, style=Qt.DashLine),
        "truth": pg.mkPen("#17a34a", width=1.8, style=Qt.DotLine)}
SYMBOLS = {"picked": "o", "best": "s", "truth": None}
BRUSHES = {k: pg.mkBrush(PENS[k].color()) for k in PENS}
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
        self.curves = {k: item.plot([], [], pen=PENS[k], symbolPen=PENS[k],
                                    symbolBrush=BRUSHES[k], symbolSize=5) for k in PENS}
        self._shown: dict = {}      # what is set now (title, labels, log, legend, symbols):
        #                             set again only when it changes (each costs a re-layout)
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
    def _changed(self, key: str, value) -> bool:
        if self._shown.get(key, object()) == value:
            return False
        self._shown[key] = value
        return True

    def _frame(self, title: str, xlabel: str = "", logx: bool = False) -> pg.PlotItem:
        item = self.getPlotItem()
        if self._changed("title", title):
            item.setTitle(title, size="9pt", color="#222222")
        self._label("bottom", xlabel)
        if self._changed("logx", logx):
            item.setLogMode(x=logx, y=False)
            item.getAxis("bottom").setTicks(LOG_TICKS if logx else None)
        return item

    def _label(self, axis: str, text: str) -> None:
        if self._changed(f"label_{axis}", text):
            self.getPlotItem().setLabel(axis, text, **{"font-size": "8pt"})

    def _legend(self, entries: tuple) -> None:
        """Legend rows (curve key, label); the labels' text only when the rows stay."""
        if self._shown.get("legend_keys") == tuple(k for k, _ in entries):
            for (_sample, label), (_k, text) in zip(self.legend.items, entries):
                if label.text != text:
                    label.setText(text)
        else:
            self._shown["legend_keys"] = tuple(k for k, _ in entries)
            self.legend.clear()
            for key, text in entries:
                self.legend.addItem(self.curves[key], text)
        self.legend.setVisible(bool(entries))

    def _blank(self, text: str) -> None:
        for c in self.curves.values():
            c.setData([], [])
        self.current.hide()
        self._legend(())
        item = self.getPlotItem()
        self._range(item, (0.0, 1.0), (0.0, 1.0))
        self.note.setText(text)
        self.note.setPos(0.5, 0.5)
        self.note.show()
        self._grid(item, False)
        for name in ("left", "bottom"):
            item.getAxis(name).setStyle(showValues=False)

    def _grid(self, item: pg.PlotItem, on: bool) -> None:
        if self._changed("grid", on):
            item.showGrid(x=on, y=on, alpha=0.25)

    def _axes_on(self) -> None:
        item = self.getPlotItem()
        self._grid(item, True)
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
        self._label("left", "% of vertices of A")
        self._shown["symbols"] = None      # the curve's pen and symbol change: set again later
        for k, c in self.curves.items():
            c.setData([], []) if k != "picked" else c.setData(
                np.asarray(thresholds, float), 100.0 * np.asarray(fraction, float),
                pen=pg.mkPen("#1f5fbf", width=1.6), symbol=None)
        self.current.hide()
        self._legend(())
        self._range(item, (float(thresholds[0]), float(thresholds[-1])), (0.0, 100.0))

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
        self._label("left", self._ylabel)
        xs = np.asarray(x, dtype=np.float64)
        dense = len(xs) > 32      # markers only where they can be told apart
        if self._changed("symbols", dense):
            for key, c in self.curves.items():
                c.setPen(PENS[key])
                c.setSymbol(None if dense else SYMBOLS[key])
        entries = []
        for (key, ys), label in zip((("picked", picked), ("best", best), ("truth", truth)),
                                    labels):
            c = self.curves[key]
            if ys is None:
                c.setData([], [])
                continue
            c.setData(xs, np.asarray(ys, dtype=np.float64))
            entries.append((key, label))
        self._legend(tuple(entries))
        if current is not None:
            self.current.setPos(np.log10(current) if logx else current)
            self.current.show()
        else:
            self.current.hide()
        # the range set here, once: auto-ranging at paint time repaints the plot a second time
        ys = np.concatenate([np.asarray(v, float) for v in (picked, best, truth)
                             if v is not None])
        ys = ys[np.isfinite(ys)]
        xr = np.log10(xs[xs > 0]) if logx else xs
        if ys.size and xr.size:
            self._range(item, (float(xr.min()), float(xr.max())),
                        (float(ys.min()), float(ys.max())))

    def _range(self, item: pg.PlotItem, xr: tuple[float, float], yr: tuple[float, float]
               ) -> None:
        if self._changed("range", (xr, yr)):
            item.disableAutoRange()
            pad = 0.05 * max(yr[1] - yr[0], 1e-12)
            item.setRange(xRange=xr, yRange=(yr[0] - pad, yr[1] + pad), padding=0.02)

    def settle(self, compose: bool = True) -> None:
        """Do now what pyqtgraph leaves to the paint and to later turns of the event loop, so
        that the plot is painted once, in the window's next composition with the views.

        pyqtgraph posts a layout request to each graphics widget whose size may change (a
        legend row's new text), sets the view's transform and sizes an axis to its tick
        labels only while painting (either change repaints it at the next turn), and
        repaints dirty items from a queued call: a click composed the window without the new
        plot, then up to three times more for it (10-20 ms each with a software OpenGL).

        ``compose``: repaint the dirty items now, which composes the window at once (the views'
        frames must be drawn already: a click's plot, after its frames). False: inside an
        input's handler (a δ step), the scene's queued repaint then runs before the window's
        composition, and presses queued behind this one (a burst) are handled first.
        """
        scene = self.scene()
        widgets = [it for it in scene.items() if isinstance(it, QGraphicsWidget)]
        axes = [w for w in widgets if isinstance(w, pg.AxisItem) and w.isVisible()]
        scratch = QImage(1, 1, QImage.Format_ARGB32)
        for _ in range(3):   # an axis resized to its labels lays the plot out again
            for w in widgets:
                QCoreApplication.sendPostedEvents(w, QEvent.LayoutRequest)
            scene.prepareForPaint()    # the view box's transform, which the paint would set
            stale = [a for a in axes if getattr(a, "picture", None) is None]
            if not stale:
                break
            painter = QPainter(scratch)
            for axis in stale:         # draws its cached picture; resizes it to its labels
                axis.paint(painter, None, None)
            painter.end()
        if compose:
            QCoreApplication.sendPostedEvents(scene, QEvent.MetaCall)   # the dirty items' repaint

    def set_ylabel(self, text: str) -> None:
        self._ylabel = str(text)
        if not self.empty:
            self._label("left", self._ylabel)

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

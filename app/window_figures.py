"""What the main window renders to files: a view as PNG, the δ sweep, the plot, the whole
window, and the polyscope inspector (:class:`FiguresMixin` of :class:`app.window.MainWindow`).
The data exports (CSV, sessions) are the controller's."""
from __future__ import annotations

import numpy as np
from PySide6.QtCore import QBuffer, QByteArray, QIODevice, QPoint, Qt
from PySide6.QtGui import QImage, QPainter, QPixmap

import dep_core

from . import dialogs
from .model import SLOTS, other


class FiguresMixin:
    """Figures of the views and the window."""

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
        path = path or self._ask_save(f"Save view {slot}",
                                      f"{self.controller.stem(slot)}_view.png", "PNG (*.png)")
        if not path:
            return False

        def write():
            figures.write_png(path, figures.render_view(view, size, bool(transparent), style))
            return [path]

        return self.controller._export(f"view {slot}", write)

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

        return self.controller._export("the plot", write)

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

    def inspect_in_polyscope(self) -> None:
        s = self.model
        ra, rb = s.result("A"), s.result("B")
        if ra is None or rb is None:
            self.error("Polyscope", "Both descriptors must be computed first.")
            return
        try:
            from .polyscope_payload import inspector_frames, launch_inspector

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

"""What the viewer tests (tests/test_app*.py) share: how long to wait, and loading a pair."""
from __future__ import annotations

WAIT = 60_000  # ms: generous, the machine is shared


def wait_idle(qtbot, win, timeout=WAIT):
    """Until the window's descriptor queue has nothing running or queued."""
    qtbot.waitUntil(lambda: not win.queue.busy, timeout=timeout)


def load_pair(qtbot, win, files):
    """Open ``files`` as A and B and wait until their descriptors are computed."""
    assert win.open_mesh("A", files[0])
    assert win.open_mesh("B", files[1])
    wait_idle(qtbot, win)


def activate(qtbot, win):
    """Keyboard shortcuts and keys reach only the active window."""
    from PySide6.QtWidgets import QApplication

    win.activateWindow()
    qtbot.waitUntil(lambda: QApplication.activeWindow() is win, timeout=5000)


def front_vertex(view):
    """The vertex of ``view``'s mesh nearest to its eye (visible, so a click picks it)."""
    import numpy as np

    eye = np.asarray(view.plotter.camera.GetPosition())
    return int(np.argmin(np.linalg.norm(view.mesh.vertices - eye, axis=1)))


def click_vertex(qtbot, view, index):
    """A real mouse click where the renderer projects vertex ``index``."""
    from PySide6.QtCore import QPoint, Qt

    x, y = view.world_to_display(view.mesh.vertices[index])
    widget = view.plotter.interactor
    ratio = widget.devicePixelRatioF()
    pos = QPoint(round(x / ratio), round(widget.height() - y / ratio))
    qtbot.mouseClick(widget, Qt.LeftButton, pos=pos)


def drop(widget, paths, pos=None):
    """A real drop event delivered to ``widget`` (as Qt delivers it under the cursor)."""
    from PySide6.QtCore import QEvent, QMimeData, QPointF, Qt, QUrl
    from PySide6.QtGui import QDropEvent
    from PySide6.QtWidgets import QApplication

    mime = QMimeData()
    mime.setUrls([QUrl.fromLocalFile(str(p)) for p in paths])
    pos = QPointF(widget.rect().center()) if pos is None else pos
    enter = QDropEvent(pos, Qt.CopyAction, mime, Qt.LeftButton, Qt.NoModifier, QEvent.DragEnter)
    QApplication.sendEvent(widget, enter)
    ev = QDropEvent(pos, Qt.CopyAction, mime, Qt.LeftButton, Qt.NoModifier)
    QApplication.sendEvent(widget, ev)
    return ev


def save_dialog(monkeypatch, path):
    """Every save dialog answers ``path``."""
    from PySide6.QtWidgets import QFileDialog

    monkeypatch.setattr(QFileDialog, "getSaveFileName",
                        staticmethod(lambda *_a, **_k: (str(path), "")))


def open_dialog(monkeypatch, path):
    """Every open dialog answers ``path``."""
    from PySide6.QtWidgets import QFileDialog

    monkeypatch.setattr(QFileDialog, "getOpenFileName",
                        staticmethod(lambda *_a, **_k: (str(path), "")))

"""Files the main window remembers and receives: the last folder, recent files, drops
(:class:`FilesMixin` of :class:`app.window.MainWindow`)."""
from __future__ import annotations

from pathlib import Path

from . import panels
from .model import SLOTS

MAX_RECENT = 8


class FilesMixin:
    """The window's folder memory, recent-file menus and drag and drop."""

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

"""The δ-sweep animation (File ▸ Figures ▸ δ sweep) as a job the window stays usable through.

Rendering needs the GUI thread (VTK's OpenGL context), so the frames are rendered there, one
per turn of the event loop (a zero-interval timer): between two frames the window repaints,
takes clicks and δ steps, and the progress dialog's Cancel works. What each frame shows is taken
from the model once, at the start (:func:`sweep_contents`), and drawn on off-screen copies of the
views (:class:`app.figures.ViewRenderer`): the window can change meanwhile without changing the
animation. The frames are then encoded (one palette, :func:`app.figures.gif_bytes`; or MP4) on
the worker thread as an :class:`app.model.Job` through :class:`app.worker.JobQueue`, with its
progress and cancel.
"""
from __future__ import annotations

from PySide6.QtCore import QEventLoop, QObject, Qt, QTimer, Signal
from PySide6.QtWidgets import QProgressDialog

import dep_core

from . import figures
from .model import SLOTS, Job
from .worker import JobQueue


def sweep_contents(model, slots) -> list[dict]:
    """For every scale k: {slot: FrameContent} of what the views would show at k (the model's
    scale is put back, and no event is sent: the window does not move)."""
    keep = model.scale_index
    out = []
    with model.events.scale.blocked():
        try:
            for k in range(model.n_columns()):
                model.set_scale_index(k)
                shown = model.displayed()
                out.append({s: figures.FrameContent(shown[s].values, shown[s].clim,
                                                    shown[s].title) for s in slots})
        finally:
            model.set_scale_index(keep)
    return out


class SweepExport(QObject):
    """One δ-sweep export: ``start()``, then ``finished(path)``, ``failed(message)`` or
    ``cancelled()``; ``cancel()`` at any time."""

    finished = Signal(str)
    failed = Signal(str)
    cancelled = Signal()

    def __init__(self, window, path: str, size: tuple[int, int], fps: int = 4,
                 style: str | None = None):
        super().__init__(window)
        m = window.model
        figures.animation_format(path)       # a bad name fails now, not after the frames
        self.path, self.fps = str(path), int(fps)
        self.slots = [s for s in SLOTS if m.meshes[s] is not None]
        self.contents = sweep_contents(m, self.slots)
        self.renderers = {s: figures.ViewRenderer(window.views[s], size, style=style)
                          for s in self.slots}
        self.frames: list = []
        self.done = False
        self.progress = 0          # steps done of 2 × frames: rendering, then encoding
        self.queue = JobQueue(self)
        self.queue.finished.connect(lambda _job, _r: (self._set_progress(2 * len(self.contents)),
                                                      self._end(self.finished, self.path)))
        self.queue.failed.connect(lambda _job, msg: self._end(self.failed, msg))
        self.queue.cancelled.connect(lambda _job: self._end(self.cancelled))
        self.queue.progress.connect(self._on_encode_progress)
        n = len(self.contents)
        self.dialog = QProgressDialog(f"Rendering the δ sweep ({n} frames)…", "Cancel", 0,
                                      2 * n, window)
        self.dialog.setWindowTitle("δ sweep animation")
        self.dialog.setWindowModality(Qt.NonModal)
        self.dialog.setMinimumDuration(0)
        self.dialog.setAutoClose(False)
        self.dialog.setAutoReset(False)
        self.dialog.canceled.connect(self.cancel)
        self._timer = QTimer(self, singleShot=True, interval=0)
        self._timer.timeout.connect(self._step)

    def start(self) -> None:
        self.dialog.setValue(0)
        self.dialog.show()
        self._timer.start()

    def _step(self) -> None:
        """Render the next frame (both views), then let the event loop run."""
        if self.done:
            return
        k = len(self.frames)
        try:
            images = [self.renderers[s].render(self.contents[k][s]) for s in self.slots]
        except Exception as err:  # noqa: BLE001 (VTK/GL trouble: a failed export, not a crash)
            self._end(self.failed, f"rendering frame {k + 1}: {err}")
            return
        self.frames.append(figures.side_by_side(images))
        self._set_progress(k + 1)
        if len(self.frames) < len(self.contents):
            self._timer.start()
            return
        self._close_renderers()
        self.dialog.setLabelText(f"Encoding {self.path}…")
        frames, path, fps = self.frames, self.path, self.fps

        def run(progress, cancel, _on_column):
            figures.write_animation(path, frames, fps, progress=progress, cancel=cancel)
            return path

        self.queue.submit(Job(kind="animation", what="the animation", run=run))

    def _on_encode_progress(self, _job, fraction: float, _stage: str, _left: float) -> None:
        n = len(self.contents)
        self._set_progress(n + round(n * fraction))

    def _set_progress(self, value: int) -> None:
        self.progress = value
        self.dialog.setValue(value)

    def cancel(self) -> None:
        if self.done:
            return
        if self.queue.busy:
            self.queue.cancel()            # the encoder stops at its next frame
        else:
            self._end(self.cancelled)

    def _close_renderers(self) -> None:
        for r in self.renderers.values():
            r.close()
        self.renderers = {}

    def _end(self, signal, *args) -> None:
        if self.done:
            return
        self.done = True
        self._timer.stop()
        self._close_renderers()
        self.dialog.canceled.disconnect(self.cancel)
        self.dialog.close()
        signal.emit(*args)

    def wait(self) -> bool:
        """Run the event loop until the export ends (scripts, tests); True if it wrote the file."""
        ok: list[bool] = []
        loop = QEventLoop()
        for sig, value in ((self.finished, True), (self.failed, False), (self.cancelled, False)):
            sig.connect(lambda *_a, v=value: (ok.append(v), loop.quit()))
        if not self.done:
            loop.exec()
        return bool(ok and ok[0])


def start_sweep(window, path: str, size, fps: int, style: str | None = None,
                wait: bool = False) -> bool:
    """Start a :class:`SweepExport` for ``window``, reporting its end in the window (status
    line, or the error dialog); with ``wait`` run until it ends. False if it did not start (or,
    waiting, did not write the file)."""
    running = getattr(window, "_sweep", None)
    if running is not None and not running.done:
        window.error("Export failed", "A δ-sweep animation is being written already: wait "
                                      "for it or cancel it.")
        return False
    try:
        job = SweepExport(window, path, size, fps, style)
    except (dep_core.DepError, OSError) as err:
        window.error("Export failed", f"Exporting the animation failed: {err}")
        return False
    job.finished.connect(lambda p: window.info.setText(f"Wrote {p}."))
    job.failed.connect(lambda msg: window.error("Export failed",
                                                f"Exporting the animation failed: {msg}"))
    job.cancelled.connect(lambda: window.info.setText("The δ-sweep animation was cancelled."))
    window._sweep = job
    job.start()
    return job.wait() if wait else True


__all__ = ["SweepExport", "start_sweep", "sweep_contents"]

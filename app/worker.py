"""Run ``dep_core.compute_descriptor`` off the GUI thread.

A thin adapter: :class:`DescriptorJob` (a QThread) calls the same function the CLI calls, with a
``threading.Event`` as the cancel check; progress, finished columns, the result and errors cross
to the GUI thread only as Qt signals. :class:`ComputeQueue` runs jobs one at a time (the machine's
cores go to the job itself), drops or cancels the jobs of a slot whose mesh is replaced, and on
shutdown cancels everything without blocking the GUI.
"""
from __future__ import annotations

import sys
import threading
import time
import traceback
from typing import Optional

import numpy as np
from PySide6.QtCore import QObject, QThread, Signal, Slot

import dep_core

#: Progress signals at most this often (seconds): the GUI thread stays idle between them.
PROGRESS_INTERVAL = 0.05

# Jobs still running after their window closed: kept referenced so Python does not delete a
# QThread that is still running (which aborts the process).
_LIVE: set["DescriptorJob"] = set()


def estimate(n_vertices: int, kind: str) -> tuple[float, Optional[int]]:
    """(seconds, bytes) expected for a descriptor of a mesh with ``n_vertices`` vertices.

    Examples
    --------
    >>> t, b = estimate(1000, "dep")
    >>> 0 < t < 1, b > 0
    (True, True)
    """
    if kind in ("hks", "wks"):
        return dep_core.estimate_seconds(n_vertices, dep_core.DescriptorSpec(kind=kind)), None
    k = proxy_size(n_vertices, kind) or n_vertices  # above the budget the work is the proxy's
    seconds = dep_core.estimate_seconds(k, dep_core.DescriptorSpec(kind=kind))
    return seconds, int(dep_core.estimate_bytes(k))


def proxy_size(n_vertices: int, kind: str) -> Optional[int]:
    """The proxy size ``compute_descriptor(..., proxy="auto")`` will use, or None (exact).

    Examples
    --------
    >>> proxy_size(1000, "dep") is None, proxy_size(200_000, "dep")
    (True, 8000)
    """
    from dep_core.core.proxy import choose_proxy

    try:
        return choose_proxy(n_vertices, distance_based=kind not in ("hks", "wks"))
    except dep_core.DepError:  # not even a proxy fits: the job itself will say so
        return None


def format_seconds(seconds: float) -> str:
    """'0.4 s', '12 s', '3 min 5 s'."""
    if seconds < 10:
        return f"{seconds:.1f} s"
    if seconds < 60:
        return f"{seconds:.0f} s"
    return f"{int(seconds // 60)} min {int(seconds % 60)} s"


def format_bytes(n: int) -> str:
    return dep_core.format_size(n)


class DescriptorJob(QThread):
    """One ``compute_descriptor`` call for one mesh slot."""

    progressed = Signal(float, str)
    columnReady = Signal(int, object)
    succeeded = Signal(object)
    failed = Signal(str)
    cancelled = Signal()

    def __init__(self, slot: str, mesh, spec, cache=None, jobs: Optional[int] = None,
                 parent: Optional[QObject] = None):
        super().__init__(parent)
        self.slot, self.mesh, self.spec = slot, mesh, spec
        self.kind = spec.kind
        self.cache, self.jobs = cache, jobs
        self.stop_event = threading.Event()
        self._last_emit = 0.0
        self._last_stage = ""

    def cancel(self) -> None:
        self.stop_event.set()

    def _progress(self, fraction: float, stage: str) -> None:
        # called on the worker thread: throttle so the GUI queue never floods
        now = time.monotonic()
        if stage != self._last_stage or now - self._last_emit >= PROGRESS_INTERVAL \
                or fraction >= 1.0:
            self._last_emit, self._last_stage = now, stage
            self.progressed.emit(float(fraction), str(stage))

    def _column(self, q: int, values) -> None:
        self.columnReady.emit(int(q), np.array(values, dtype=np.float64, copy=True))

    def run(self) -> None:  # noqa: D401 - the thread body
        try:
            result = dep_core.compute_descriptor(
                self.mesh, self.spec, jobs=self.jobs, cache=self.cache,
                progress=self._progress, cancel=self.stop_event.is_set, on_column=self._column,
                proxy="auto")  # over the memory budget: a proxy (docs/SPEC.md §5), as the CLI
        except dep_core.Cancelled:
            self.cancelled.emit()
        except dep_core.DepError as err:
            self.failed.emit(str(err))
        except MemoryError:
            self.failed.emit(f"{self.mesh.name}: out of memory computing {self.kind.upper()}")
        except Exception as err:  # a bug: the user still gets a dialog, the log gets the trace
            traceback.print_exc(file=sys.stderr)
            self.failed.emit(f"{type(err).__name__}: {err}")
        else:
            if self.stop_event.is_set():
                self.cancelled.emit()
            else:
                self.succeeded.emit(result)


class ComputeQueue(QObject):
    """Descriptor jobs for the two slots, one at a time, in submission order.

    Signals carry the slot and descriptor kind: ``started(slot, kind, n_vertices)``,
    ``progress(slot, kind, fraction, stage, seconds_left)`` (``seconds_left`` < 0: unknown),
    ``column(slot, kind, q, values)``, ``finished(slot, kind, result)``,
    ``failed(slot, kind, message)``, ``cancelled(slot, kind)``, ``idle()``.
    """

    started = Signal(str, str, int)
    progress = Signal(str, str, float, str, float)
    column = Signal(str, str, int, object)
    finished = Signal(str, str, object)
    failed = Signal(str, str, str)
    cancelled = Signal(str, str)
    idle = Signal()

    def __init__(self, cache=None, jobs: Optional[int] = None, parent: Optional[QObject] = None):
        super().__init__(parent)
        self.cache, self.jobs = cache, jobs
        self._pending: list[tuple[str, object, object]] = []
        self.current: Optional[DescriptorJob] = None
        self._t0 = 0.0
        self._closed = False

    # -------------------------------------------------------------- public
    @property
    def busy(self) -> bool:
        return self.current is not None or bool(self._pending)

    def submit(self, slot: str, mesh, spec) -> None:
        """Queue ``compute_descriptor(mesh, spec)`` for ``slot`` unless the same job is queued."""
        if self._closed:
            return
        cur = self.current
        if cur is not None and cur.slot == slot and cur.mesh is mesh and cur.spec == spec \
                and not cur.stop_event.is_set():
            return
        if any(s == slot and m is mesh and sp == spec for s, m, sp in self._pending):
            return
        self._pending.append((slot, mesh, spec))
        self._next()

    def cancel(self, slot: Optional[str] = None) -> None:
        """Drop queued jobs and stop the running one (of ``slot``, or all)."""
        self._pending = [p for p in self._pending if slot is not None and p[0] != slot]
        cur = self.current
        if cur is not None and (slot is None or cur.slot == slot):
            cur.cancel()
        if self.current is None and not self._pending:
            self.idle.emit()

    def shutdown(self) -> None:
        """Cancel everything and accept no more jobs; never blocks."""
        self._closed = True
        self.cancel()

    def wait(self, timeout: float = 5.0) -> bool:
        """Block until no job thread runs (tests, exit). True if all stopped in time."""
        deadline = time.monotonic() + timeout
        for job in list(_LIVE):
            left = max(0.0, deadline - time.monotonic())
            if not job.wait(int(left * 1000)):
                return False
        return True

    # -------------------------------------------------------------- internals
    def _next(self) -> None:
        if self.current is not None or not self._pending or self._closed:
            return
        slot, mesh, spec = self._pending.pop(0)
        job = DescriptorJob(slot, mesh, spec, self.cache, self.jobs)
        job.progressed.connect(self._on_progress)
        job.columnReady.connect(self._on_column)
        job.succeeded.connect(self._on_succeeded)
        job.failed.connect(self._on_failed)
        job.cancelled.connect(self._on_cancelled)
        job.finished.connect(self._on_thread_finished)
        self.current = job
        _LIVE.add(job)
        self._t0 = time.monotonic()
        self.started.emit(slot, spec.kind, mesh.n_vertices)
        job.start()

    def _sender_job(self) -> Optional[DescriptorJob]:
        job = self.sender()
        return job if isinstance(job, DescriptorJob) else None

    def _is_current(self, job) -> bool:
        return job is not None and job is self.current and not job.stop_event.is_set()

    @Slot(float, str)
    def _on_progress(self, fraction: float, stage: str) -> None:
        job = self._sender_job()
        if not self._is_current(job):
            return
        elapsed = time.monotonic() - self._t0
        left = elapsed * (1.0 - fraction) / fraction if fraction > 0.02 and elapsed > 0.3 else -1.0
        self.progress.emit(job.slot, job.kind, fraction, stage, left)

    @Slot(int, object)
    def _on_column(self, q: int, values) -> None:
        job = self._sender_job()
        if self._is_current(job):
            self.column.emit(job.slot, job.kind, q, values)

    @Slot(object)
    def _on_succeeded(self, result) -> None:
        job = self._sender_job()
        if self._is_current(job):
            self.finished.emit(job.slot, job.kind, result)

    @Slot(str)
    def _on_failed(self, message: str) -> None:
        job = self._sender_job()
        if job is not None and job is self.current and not self._closed:
            self.failed.emit(job.slot, job.kind, message)

    @Slot()
    def _on_cancelled(self) -> None:
        job = self._sender_job()
        if job is not None and not self._closed:
            self.cancelled.emit(job.slot, job.kind)

    @Slot()
    def _on_thread_finished(self) -> None:
        job = self._sender_job()
        if job is None:
            return
        _LIVE.discard(job)
        job.deleteLater()
        if job is self.current:
            self.current = None
            self._next()
            if self.current is None and not self._pending:
                self.idle.emit()


def stop_all(timeout: float = 1.0) -> bool:
    """Cancel every job thread of the process and wait up to ``timeout``; True if all stopped."""
    for job in list(_LIVE):
        job.cancel()
    deadline = time.monotonic() + timeout
    for job in list(_LIVE):
        if not job.wait(int(max(0.0, deadline - time.monotonic()) * 1000)):
            return False
    return True

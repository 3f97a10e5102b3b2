"""The one worker of the viewer: any :class:`app.model.Job` off the GUI thread (superqt).

:class:`JobQueue` runs its jobs one at a time, in submission order, each in a superqt
``FunctionWorker`` (a ``QRunnable`` on Qt's global thread pool). On the worker thread the job's
``run`` gets a throttled progress callback (at most every :data:`PROGRESS_INTERVAL` s, and on
each new stage, so the GUI queue never floods), ``job.stop.is_set`` as dep_core's ``cancel=``
callable and a callback for finished columns; progress, columns, the result and errors reach
the GUI thread only as Qt signals. Errors are handled once, here, by
:func:`app.model.failure_message`: a cancel is ``cancelled``, anything else ``failed`` with the
one line for the dialog.

The window has two queues: descriptors (replacing a slot's mesh cancels and drops its jobs) and
the correspondence. ``shutdown`` cancels everything and never blocks the GUI; a cancelled job
stops at its next progress step, and :meth:`JobQueue.wait` / :func:`stop_all` wait for it.
"""
from __future__ import annotations

import threading
import time
import warnings

import numpy as np
from PySide6.QtCore import QObject, Signal, Slot
from superqt.utils import FunctionWorker, create_worker

from .model import Job, failure_message
from .model.runner import preempted, queue_position

#: Progress signals at most this often (seconds): the GUI thread stays idle between them.
PROGRESS_INTERVAL = 0.05

#: Jobs whose thread is still running, of every queue of the process (:func:`stop_all`).
_LIVE: set[Job] = set()
_LIVE_LOCK = threading.Lock()


class _Relay(QObject):
    """What a running job reports besides superqt's own signals; emitted on the worker thread,
    delivered on the GUI thread (the relay lives there)."""

    progressed = Signal(object, float, str)   # job, fraction, stage
    column = Signal(object, int, object)      # job, q, values


class _JobWorker(FunctionWorker):
    """superqt's FunctionWorker that marks its job done once it has sent its last signal
    (so that waiting for ``job.done`` before the process exits is waiting for the thread)."""

    job: Job

    def run(self) -> None:
        try:
            super().run()   # the function, then returned / errored, finished, _finished
        finally:
            with _LIVE_LOCK:
                _LIVE.discard(self.job)
            self.job.done.set()


def _execute(job: Job, relay: _Relay):
    """The worker thread's body: ``job.run`` with throttled progress and column callbacks."""
    last = {"t": 0.0, "stage": None}

    def progress(fraction: float, stage: str) -> None:
        now = time.monotonic()
        if stage != last["stage"] or now - last["t"] >= PROGRESS_INTERVAL or fraction >= 1.0:
            last["t"], last["stage"] = now, stage
            relay.progressed.emit(job, float(fraction), str(stage))

    def column(q: int, values) -> None:
        relay.column.emit(job, int(q), np.array(values, dtype=np.float64, copy=True))

    return job.run(progress, job.stop.is_set, column)


class JobQueue(QObject):
    """Jobs one at a time, in submission order, on superqt workers.

    Signals carry the :class:`~app.model.Job`: ``started(job)``,
    ``progress(job, fraction, stage, seconds_left)`` (``seconds_left`` < 0: unknown),
    ``column(job, q, values)``, ``finished(job, result)``, ``failed(job, message)``,
    ``cancelled(job)``, ``idle()``. A job cancelled with ``report=False`` (its inputs were
    replaced) reports nothing more.
    """

    started = Signal(object)
    progress = Signal(object, float, str, float)
    column = Signal(object, int, object)
    finished = Signal(object, object)
    failed = Signal(object, str)
    cancelled = Signal(object)
    idle = Signal()

    def __init__(self, parent: QObject | None = None):
        super().__init__(parent)
        self._pending: list[Job] = []
        self.current: Job | None = None
        self._started: list[Job] = []      # this queue's jobs, until their thread is done
        self._quiet: set[Job] = set()      # cancelled with report=False
        self._t0 = 0.0
        self._closed = False

    # -------------------------------------------------------------- public
    @property
    def busy(self) -> bool:
        return self.current is not None or bool(self._pending)

    @property
    def pending(self) -> tuple[Job, ...]:
        """The jobs waiting, in the order they will run."""
        return tuple(self._pending)

    def submit(self, job: Job) -> bool:
        """Queue ``job`` unless the same work is running or queued; True if queued."""
        if self._closed:
            return False
        cur = self.current
        if cur is not None and not cur.cancelled and cur.same_work(job):
            return False
        if any(p.same_work(job) for p in self._pending):
            return False
        self._pending.insert(queue_position(self._pending, job), job)
        if preempted(cur, job):
            self._let_go(cur)
        self._next()
        return True

    def _let_go(self, job: Job) -> None:
        """Stop a running background job without waiting for it: it is reported cancelled now
        and nothing more, its thread ends at its next step, and the next job starts at once
        (for at most that step, both compute)."""
        job.cancel()
        self._quiet.add(job)
        self.current = None
        self.cancelled.emit(job)

    def cancel(self, slot: str | None = None, *, report: bool = True) -> None:
        """Drop the queued jobs and stop the running one (of ``slot``, or all).

        With ``report=False`` the stopped job sends no ``cancelled`` or ``failed`` signal.
        """
        self._pending = [p for p in self._pending if slot is not None and p.slot != slot]
        cur = self.current
        if cur is not None and (slot is None or cur.slot == slot):
            cur.cancel()
            if not report:
                self._quiet.add(cur)
        if self.current is None and not self._pending:
            self.idle.emit()

    def shutdown(self) -> None:
        """Cancel everything and accept no more jobs; never blocks."""
        self._closed = True
        self.cancel()

    def attach(self, listener) -> None:
        """Report to ``listener`` (:class:`app.model.runner.Listener`): the controller's side
        of the runner protocol, so the controller never sees a Qt signal."""
        self.started.connect(listener.job_started)
        self.progress.connect(listener.job_progress)
        self.column.connect(listener.job_column)
        self.finished.connect(listener.job_finished)
        self.failed.connect(listener.job_failed)
        self.cancelled.connect(listener.job_cancelled)
        self.idle.connect(listener.job_idle)

    def wait_idle(self) -> None:
        """Run the event loop until nothing is running or queued (sessions, scripted mode)."""
        from PySide6.QtCore import QEventLoop

        if self.busy:
            loop = QEventLoop()
            self.idle.connect(loop.quit)
            loop.exec()
            self.idle.disconnect(loop.quit)

    def wait(self, timeout: float = 5.0) -> bool:
        """Block until this queue's job threads have stopped (tests, exit); True if in time."""
        ok = _wait(self._started, timeout)
        self._started = [j for j in self._started if not j.done.is_set()]
        return ok

    # -------------------------------------------------------------- internals
    def _next(self) -> None:
        if self.current is not None or not self._pending or self._closed:
            return
        job = self._pending.pop(0)
        relay = _Relay()
        relay.progressed.connect(self._on_progress)
        relay.column.connect(self._on_column)
        # a superqt FunctionWorker on Qt's global thread pool; it keeps its arguments (and so
        # the relay) until it has run
        worker = create_worker(_execute, job, relay, _worker_class=_JobWorker,
                               _start_thread=False, _ignore_errors=True)
        worker.job = job
        worker.signals.job = job  # which job a returned / errored / finished signal is from
        worker.returned.connect(self._on_returned)
        worker.errored.connect(self._on_errored)
        worker.warned.connect(self._on_warned)
        worker.finished.connect(self._on_finished)
        self.current = job
        self._started = [j for j in self._started if not j.done.is_set()] + [job]
        with _LIVE_LOCK:
            _LIVE.add(job)
        self._t0 = time.monotonic()
        self.started.emit(job)
        worker.start()

    def _job(self) -> Job | None:
        return getattr(self.sender(), "job", None)

    def _is_current(self, job: Job | None) -> bool:
        return job is not None and job is self.current and not job.cancelled

    def _reports(self, job: Job | None) -> bool:
        return job is not None and job not in self._quiet and not self._closed

    @Slot(object, float, str)
    def _on_progress(self, job: Job, fraction: float, stage: str) -> None:
        if not self._is_current(job):
            return
        elapsed = time.monotonic() - self._t0
        left = elapsed * (1.0 - fraction) / fraction if fraction > 0.02 and elapsed > 0.3 else -1.0
        self.progress.emit(job, fraction, stage, left)

    @Slot(object, int, object)
    def _on_column(self, job: Job, q: int, values) -> None:
        if self._is_current(job):
            self.column.emit(job, q, values)

    @Slot(object)
    def _on_returned(self, result) -> None:
        job = self._job()
        if self._is_current(job):
            self.finished.emit(job, result)
        elif self._reports(job):  # cancelled after its last step: it still was cancelled
            self.cancelled.emit(job)

    @Slot(object)
    def _on_errored(self, err) -> None:
        job = self._job()
        if job is None:
            return
        message = failure_message(job, err)  # the traceback of a bug goes to stderr here
        if not self._reports(job):
            return
        if message is None:
            self.cancelled.emit(job)
        elif job is self.current:
            self.failed.emit(job, message)

    @Slot(tuple)
    def _on_warned(self, args) -> None:
        warnings.showwarning(*args)  # on the GUI thread: stderr, as without a worker

    @Slot()
    def _on_finished(self) -> None:
        job = self._job()
        if job is None:
            return
        self._quiet.discard(job)
        if job is self.current:
            self.current = None
            self._next()
            if self.current is None and not self._pending:
                self.idle.emit()


def _wait(jobs: list[Job], timeout: float) -> bool:
    deadline = time.monotonic() + timeout
    return all(job.done.wait(max(0.0, deadline - time.monotonic())) for job in jobs)


def stop_all(timeout: float = 1.0) -> bool:
    """Cancel every job of the process and wait up to ``timeout``; True if all stopped."""
    with _LIVE_LOCK:
        jobs = list(_LIVE)
    for job in jobs:
        job.cancel()
    return _wait(jobs, timeout)


__all__ = ["PROGRESS_INTERVAL", "JobQueue", "stop_all"]

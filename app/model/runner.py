"""How the controller runs jobs: the runner protocol and a synchronous runner (no Qt).

:class:`~app.model.controller.ViewerController` never starts a thread itself: it hands every
:class:`~app.model.jobs.Job` to an injected *runner* and hears back through a *listener*. The
window injects :class:`app.worker.JobQueue` (superqt workers, reports as Qt signals on the GUI
thread); tests and headless use inject :class:`SyncRunner`, which runs each job on the calling
thread, so a journey of user actions runs start to end without Qt or a display.

A listener has ``job_started(job)``, ``job_progress(job, fraction, stage, seconds_left)``,
``job_column(job, q, values)``, ``job_finished(job, result)``, ``job_failed(job, message)``,
``job_cancelled(job)`` and ``job_idle()``. A job cancelled with ``report=False`` (its inputs were
replaced) reports nothing more.

A *background* job (:attr:`~app.model.jobs.Job.background`: the map's basis that follows a DEP
job) never delays another: every other job is queued ahead of it (:func:`queue_position`), and
submitting one while it runs stops it (:func:`preempted`): it is reported ``cancelled`` at once,
before the job that displaced it starts, and nothing more. (Its computation stops at its next
step; :class:`app.worker.JobQueue` does not wait for that but starts the next job at once.)
"""
from __future__ import annotations

from typing import Protocol

import numpy as np

from .jobs import Job, failure_message


class Listener(Protocol):
    def job_started(self, job: Job) -> None: ...
    def job_progress(self, job: Job, fraction: float, stage: str, left: float) -> None: ...
    def job_column(self, job: Job, q: int, values: np.ndarray) -> None: ...
    def job_finished(self, job: Job, result) -> None: ...
    def job_failed(self, job: Job, message: str) -> None: ...
    def job_cancelled(self, job: Job) -> None: ...
    def job_idle(self) -> None: ...


def queue_position(pending: list[Job], job: Job) -> int:
    """Where ``job`` goes in a queue: at the end, or a foreground job ahead of the waiting
    background jobs.

    Examples
    --------
    >>> bg, fg = Job("basis", "", None, background=True), Job("dep", "", None)
    >>> queue_position([fg, bg], Job("hks", "", None)), queue_position([fg, bg], bg)
    (1, 2)
    """
    if job.background:
        return len(pending)
    return next((i for i, p in enumerate(pending) if p.background), len(pending))


def preempted(current: Job | None, job: Job) -> bool:
    """Whether submitting ``job`` stops the running ``current`` (a background job)."""
    return current is not None and current.background and not current.cancelled and \
        not job.background


class Runner(Protocol):
    """What the controller needs of a runner (both runners have it)."""

    current: Job | None

    @property
    def busy(self) -> bool: ...
    @property
    def pending(self) -> tuple[Job, ...]: ...
    def attach(self, listener: Listener) -> None: ...
    def submit(self, job: Job) -> bool: ...
    def cancel(self, slot: str | None = None, *, report: bool = True) -> None: ...
    def wait_idle(self) -> None: ...


class SyncRunner:
    """Jobs run on the calling thread, one at a time, in submission order.

    Parameters
    ----------
    hold : bool
        Keep submitted jobs until :meth:`run_all` (a test does something between a job's
        submission and its run); by default a job runs as soon as it is submitted.

    Examples
    --------
    >>> class Seen:
    ...     def __getattr__(self, name):
    ...         return lambda *a: print(name, *a[1:2])
    >>> r = SyncRunner()
    >>> r.attach(Seen())
    >>> _ = r.submit(Job(kind="dep", what="DEP", run=lambda p, c, col: 42))
    job_started
    job_finished 42
    job_idle
    """

    def __init__(self, hold: bool = False):
        self.hold = hold
        self.current: Job | None = None
        self._pending: list[Job] = []
        self._quiet: set[Job] = set()
        self._listener: Listener | None = None

    @property
    def busy(self) -> bool:
        return self.current is not None or bool(self._pending)

    @property
    def pending(self) -> tuple[Job, ...]:
        """The jobs waiting, in the order they will run."""
        return tuple(self._pending)

    def attach(self, listener: Listener) -> None:
        self._listener = listener

    def submit(self, job: Job) -> bool:
        cur = self.current
        if (cur is not None and not cur.cancelled and cur.same_work(job)) or \
                any(p.same_work(job) for p in self._pending):
            return False
        if preempted(cur, job):     # it stops at its next step; the loop then runs ``job``
            cur.cancel()
            self._quiet.add(cur)
            self._listener.job_cancelled(cur)
        self._pending.insert(queue_position(self._pending, job), job)
        if not self.hold:
            self.run_all()
        return True

    def cancel(self, slot: str | None = None, *, report: bool = True) -> None:
        self._pending = [p for p in self._pending if slot is not None and p.slot != slot]
        cur = self.current
        if cur is not None and (slot is None or cur.slot == slot):
            cur.cancel()
            if not report:
                self._quiet.add(cur)
        if not self.busy:
            self._listener.job_idle()

    def run_all(self) -> None:
        """Run every queued job (a job submitted meanwhile too); then report idle."""
        if self.current is not None:    # submitted from inside a running job: the loop runs it
            return
        while self._pending:
            self._run(self._pending.pop(0))
        self._listener.job_idle()

    def wait_idle(self) -> None:
        self.run_all()

    def _run(self, job: Job) -> None:
        lis = self._listener
        self.current = job
        lis.job_started(job)

        def progress(fraction: float, stage: str) -> None:
            if not job.cancelled:
                lis.job_progress(job, float(fraction), str(stage), -1.0)

        def column(q: int, values) -> None:
            if not job.cancelled:
                lis.job_column(job, int(q), np.array(values, dtype=np.float64, copy=True))

        try:
            result = job.run(progress, job.stop.is_set, column)
        except Exception as err:  # noqa: BLE001 (the one ladder decides what the user reads)
            message = failure_message(job, err)
            if job not in self._quiet:
                lis.job_cancelled(job) if message is None else lis.job_failed(job, message)
        else:
            if not job.cancelled:
                lis.job_finished(job, result)
            elif job not in self._quiet:
                lis.job_cancelled(job)
        finally:
            self.current = None
            self._quiet.discard(job)
            job.done.set()


__all__ = ["Listener", "Runner", "SyncRunner", "preempted", "queue_position"]

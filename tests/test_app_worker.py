"""The viewer's one worker (app.worker.JobQueue on superqt) with stand-in jobs: the error
ladder handled once, throttled progress, columns, one job at a time, cancel, shutdown."""
from __future__ import annotations

import threading
import time

import numpy as np
import pytest

pytest.importorskip("pytestqt")
pytest.importorskip("superqt")

import dep_core
from app import worker
from app.model import Job
from app.worker import PROGRESS_INTERVAL, JobQueue

pytestmark = pytest.mark.gui

WAIT = 20_000  # ms


def job(run, slot="A", kind="dep", what="DEP", subject="m: ", inputs=None) -> Job:
    return Job(kind=kind, what=what, run=run, slot=slot, inputs=inputs, subject=subject)


def until_cancelled(progress, cancel, _on_column):
    """What dep_core does: check between steps, raise Cancelled."""
    while True:
        progress(0.5, "working")
        if cancel():
            raise dep_core.Cancelled("cancelled")
        time.sleep(0.005)


class Seen:
    """Every signal of a queue, in order."""

    def __init__(self, q: JobQueue):
        self.events: list[tuple] = []
        for name in ("started", "progress", "column", "finished", "failed", "cancelled",
                     "idle"):
            getattr(q, name).connect(lambda *a, n=name: self.events.append((n, *a)))

    def names(self, exclude=("progress",)) -> list[str]:
        return [e[0] for e in self.events if e[0] not in exclude]


@pytest.fixture
def queue(qtbot):
    q = JobQueue()
    yield q
    q.shutdown()
    assert q.wait(10.0)


def run_all(qtbot, q):
    qtbot.waitUntil(lambda: not q.busy, timeout=WAIT)
    qtbot.wait(20)  # the last signals


@pytest.mark.parametrize("exc, message", [
    (dep_core.ParameterError("c must be in (0, 1)"), "c must be in (0, 1)"),
    (MemoryError(), "m: out of memory computing DEP"),
    (RuntimeError("solver exploded"), "RuntimeError: solver exploded"),
])
def test_errors_become_one_failed_signal(qtbot, queue, capsys, exc, message):
    def boom(_p, _c, _o):
        raise exc

    seen = Seen(queue)
    j = job(boom)
    queue.submit(j)
    run_all(qtbot, queue)
    assert seen.names() == ["started", "failed", "idle"]
    assert seen.events[1] == ("failed", j, message)
    err = capsys.readouterr().err
    assert ("Traceback" in err) == isinstance(exc, RuntimeError)  # a bug: the trace on stderr
    assert j.done.wait(5.0) and j not in worker._LIVE


def test_result_progress_and_columns(qtbot, queue):
    calls = 0

    def busy(progress, _cancel, on_column):
        nonlocal calls
        t_end = time.monotonic() + 0.4
        while time.monotonic() < t_end:  # a computation reporting far too often
            calls += 1
            progress(0.5 * (1 - (t_end - time.monotonic()) / 0.4), "first")
        col = np.arange(4.0)
        on_column(0, col)
        col[:] = -1  # the GUI got a copy
        for i in range(1000):
            progress(0.5 + i / 2000, "second")
        progress(1.0, "second")
        return "result"

    seen = Seen(queue)
    j = job(busy)
    queue.submit(j)
    run_all(qtbot, queue)
    assert seen.names() == ["started", "column", "finished", "idle"]
    assert seen.events[-2] == ("finished", j, "result")
    col = next(e for e in seen.events if e[0] == "column")
    assert col[1:3] == (j, 0) and col[3].tolist() == [0.0, 1.0, 2.0, 3.0]
    progress = [e for e in seen.events if e[0] == "progress"]
    # throttled: a few per PROGRESS_INTERVAL, one per new stage, and the end
    assert calls > 1000 and 2 < len(progress) <= 0.4 / PROGRESS_INTERVAL + 6
    assert progress[-1][2:4] == (1.0, "second")
    assert [p[2] for p in progress] == sorted(p[2] for p in progress)


def test_one_job_at_a_time_in_order_without_duplicates(qtbot, queue):
    running, order, most = [], [], []
    lock = threading.Lock()

    def make(name):
        def run(_p, _c, _o):
            with lock:
                running.append(name)
                most.append(len(running))
            time.sleep(0.05)
            order.append(name)
            with lock:
                running.remove(name)
            return name
        return run

    mesh_a, mesh_b = object(), object()
    jobs = [job(make("a"), "A", inputs=mesh_a), job(make("b"), "B", inputs=mesh_b),
            job(make("a2"), "A", inputs=mesh_a)]
    assert queue.submit(jobs[0]) and queue.submit(jobs[1])
    assert not queue.submit(jobs[2])  # the same work as the running one
    assert not queue.submit(job(make("b2"), "B", inputs=mesh_b))  # as a queued one
    run_all(qtbot, queue)
    assert order == ["a", "b"] and max(most) == 1


def test_cancel_a_slot_and_silent_cancel(qtbot, queue):
    seen = Seen(queue)
    a, b, b2 = job(until_cancelled, "A"), job(until_cancelled, "B"), job(until_cancelled, "B")
    queue.submit(a)
    queue.submit(b)
    qtbot.waitUntil(lambda: any(e[0] == "progress" for e in seen.events), timeout=WAIT)
    queue.cancel("B")               # the queued job of B goes; A runs on
    assert queue.current is a and not a.cancelled
    queue.cancel("A")
    run_all(qtbot, queue)
    assert seen.names() == ["started", "cancelled", "idle"] and seen.events[-2][1] is a
    assert not b.done.is_set()      # never started
    seen.events.clear()
    queue.submit(b2)
    qtbot.waitUntil(lambda: any(e[0] == "progress" for e in seen.events), timeout=WAIT)
    queue.cancel(report=False)      # its inputs were replaced: not a word from it
    run_all(qtbot, queue)
    assert seen.names() == ["started", "idle"] and b2.done.is_set()


def test_a_job_cancelled_after_its_last_step_is_cancelled(qtbot, queue):
    release = threading.Event()

    def last_step(_p, _c, _o):
        release.wait(5)
        return "late"

    seen = Seen(queue)
    j = job(last_step)
    queue.submit(j)
    queue.cancel()
    release.set()
    run_all(qtbot, queue)
    assert seen.names() == ["started", "cancelled", "idle"]


def test_shutdown_never_blocks_and_stop_all_waits(qtbot, queue):
    j = job(until_cancelled)
    queue.submit(j)
    qtbot.waitUntil(lambda: j in worker._LIVE and queue.current is j, timeout=WAIT)
    qtbot.wait(50)
    t0 = time.perf_counter()
    queue.shutdown()
    assert time.perf_counter() - t0 < 0.05
    assert not queue.submit(job(until_cancelled, "B"))   # closed
    assert worker.stop_all(5.0) and j.done.is_set()
    assert queue.wait(1.0)

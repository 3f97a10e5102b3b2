"""The Dask distributed engine: a local cluster started and stopped by the command, or a
running cluster reached by address (docs/SPEC.md §10).

A local cluster gets as many single-threaded worker processes as the cores and the memory
budget allow (each worker needs room for one mesh's N x N work: the budget of docs/SPEC.md §5
plus some slack), and each worker caps its numba and BLAS threads so that
workers x threads <= cores. A lost worker's task runs again on another worker, up to
``retries`` times (the scheduler's ``allowed-failures``).
"""
from __future__ import annotations

import contextlib
import logging
import os
from dataclasses import dataclass

from ..core.errors import DepError, ParameterError
from ..core.geodesics import format_size, memory_budget

#: Memory a worker needs besides its budget for the N x N work (interpreter, libraries, mesh).
WORKER_OVERHEAD = 768 * 1024**2
#: How long to wait for a running scheduler before giving up.
CONNECT_TIMEOUT = "10s"
_THREAD_VARS = ("NUMBA_NUM_THREADS", "OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS",
                "MKL_NUM_THREADS")


@dataclass(frozen=True)
class LocalLayout:
    """Worker processes and threads of a local cluster."""

    workers: int
    threads: int            # numba/BLAS threads of each worker (its one task's share)
    memory_limit: int       # bytes per worker


def total_memory() -> int:
    """The machine's memory in bytes (as Dask sees it: cgroup limits included)."""
    from distributed.system import MEMORY_LIMIT

    return int(MEMORY_LIMIT)


def local_layout(workers: int | None = None, cores: int | None = None,
                 memory: int | None = None, budget: int | None = None) -> LocalLayout:
    """How many worker processes a local cluster gets, their threads and memory limit.

    Examples
    --------
    >>> local_layout(cores=8, memory=24 * 2**30, budget=4 * 2**30)   # memory-bound: 5 workers
    LocalLayout(workers=5, threads=1, memory_limit=5153960755)
    >>> local_layout(workers=2, cores=8, memory=24 * 2**30, budget=4 * 2**30).threads
    4
    """
    cores = max(1, cores or os.cpu_count() or 1)
    memory = memory or total_memory()
    budget = budget or memory_budget()
    fits = max(1, memory // (budget + WORKER_OVERHEAD))
    if workers is None:
        n = int(min(cores, fits))
    else:
        n = int(workers)
        if n < 1:
            raise ParameterError(f"a local cluster needs at least 1 worker, got {workers}")
    return LocalLayout(n, max(1, cores // n), int(memory // n))


def thread_env(threads: int) -> dict[str, str]:
    """Environment that caps a worker process's numba and BLAS threads."""
    return {v: str(threads) for v in _THREAD_VARS}


class Engine:
    """A Dask client on a local cluster (default) or on a running scheduler.

    Use as a context manager; leaving it closes the client and stops a local cluster.
    ``dashboard`` is the dashboard's address when there is one.
    """

    def __init__(self, *, workers: int | None = None, scheduler: str | None = None,
                 retries: int = 2):
        if workers is not None and scheduler is not None:
            raise ParameterError("a local cluster's workers and a running scheduler exclude "
                                 "each other")
        self.retries = int(retries)
        self.scheduler = scheduler
        self.layout: LocalLayout | None = None
        self.cluster = None
        self.client = None
        self._workers = workers
        self._stack = contextlib.ExitStack()

    # ------------------------------------------------------------------ lifecycle
    def __enter__(self) -> Engine:
        import dask
        from distributed import Client

        _quiet_logs()
        self._stack.enter_context(dask.config.set({
            "distributed.scheduler.allowed-failures": self.retries,
            "distributed.worker.daemon": False,
            "distributed.admin.system-monitor.gil.enabled": False,
        }))
        try:
            if self.scheduler is None:
                self._start_local()
            else:
                self.client = self._connect(Client)
        except DepError:
            self.close()
            raise
        except Exception as err:  # the cluster itself would not start: say so on one line
            self.close()
            raise DepError(f"cannot start a local Dask cluster ({type(err).__name__}: "
                           f"{str(err).splitlines()[0] if str(err) else ''})") from err
        except BaseException:
            self.close()
            raise
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def _start_local(self) -> None:
        from distributed import Client, LocalCluster

        self.layout = local_layout(self._workers)
        self.cluster = LocalCluster(
            n_workers=self.layout.workers, threads_per_worker=1, processes=True,
            memory_limit=self.layout.memory_limit, silence_logs=logging.CRITICAL,
            dashboard_address=":0" if _has_bokeh() else None,
            env=thread_env(self.layout.threads))
        self.client = Client(self.cluster)

    def _connect(self, client_cls):
        try:
            return client_cls(self.scheduler, timeout=CONNECT_TIMEOUT)
        except (OSError, TimeoutError, ValueError) as err:
            reason = str(err).splitlines()[0] if str(err) else type(err).__name__
            raise DepError(f"{self.scheduler}: cannot reach the Dask scheduler "
                           f"({reason[:160]})") from None

    def close(self) -> None:
        for thing in (self.client, self.cluster):
            if thing is not None:
                with contextlib.suppress(Exception):
                    thing.close()
        self.client = self.cluster = None
        self._stack.close()

    # ------------------------------------------------------------------ facts
    @property
    def dashboard(self) -> str | None:
        link = getattr(self.client, "dashboard_link", None) if self.client else None
        return link if link and _has_bokeh() else None

    @property
    def threads_per_task(self) -> int | None:
        """The numba/BLAS threads a task gets on a local cluster (None: the worker decides)."""
        return self.layout.threads if self.layout else None

    def describe(self) -> str:
        if self.layout is not None:
            lay = self.layout
            return (f"local Dask cluster: {lay.workers} worker process"
                    f"{'es' if lay.workers > 1 else ''} x {lay.threads} thread"
                    f"{'s' if lay.threads > 1 else ''}, {format_size(lay.memory_limit)} each")
        info = self.client.scheduler_info()
        return f"Dask scheduler {self.scheduler}: {len(info.get('workers', {}))} workers"


def _has_bokeh() -> bool:
    try:
        import bokeh  # noqa: F401 (the dashboard needs it)
    except ImportError:
        return False
    return True


def _quiet_logs() -> None:
    """Dask's own log lines would bury the one progress bar: errors only."""
    for name in ("distributed", "distributed.scheduler", "distributed.worker",
                 "distributed.nanny", "distributed.core", "distributed.comm"):
        logging.getLogger(name).setLevel(logging.CRITICAL)

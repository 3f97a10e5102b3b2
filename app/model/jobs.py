"""The viewer's computations as jobs, without Qt: what runs off the GUI thread and what the user
is told about it.

A :class:`Job` is one call of a ``dep_core`` entry point wrapped as ``run(progress, cancel,
on_column)``, plus what the window says about it. :func:`descriptor_job` calls
``dep_core.compute_descriptor(..., proxy="auto")`` (over the memory budget a proxy, as the CLI,
docs/SPEC.md §5); :func:`correspondence_job` calls ``dep_core.compute_correspondence``. The
generic worker (:mod:`app.worker`) runs any job on a thread and hands what it raised to
:func:`failure_message`, the one error ladder. :func:`estimate` and :func:`proxy_size` say
beforehand what a descriptor will cost.
"""
from __future__ import annotations

import sys
import threading
import traceback
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np

import dep_core

from .map_state import MapInputs

#: ``run(progress, cancel, on_column) -> result``
JobFunction = Callable[[dep_core.ProgressCallback | None, dep_core.CancelCheck | None,
                        Callable[[int, Any], None] | None], Any]


@dataclass(eq=False)
class Job:
    """One computation for the worker.

    Attributes
    ----------
    kind : str
        'dep', 'hks', 'wks', 'basis' (the map's, :func:`basis_job`) or 'correspondence'.
    what : str
        What it computes, for messages: 'DEP', 'the correspondence'.
    run : callable
        ``run(progress, cancel, on_column)``; returns the result or raises.
    slot : str or None
        The mesh slot of a descriptor job.
    inputs : object
        What it computes from (the Mesh, or the :class:`~app.model.map_state.MapInputs`): the
        model drops a result whose inputs are no longer its own.
    spec : DescriptorSpec or None
    subject : str
        Prefix of the out-of-memory message (the mesh's name).
    n_vertices : int
    stop : threading.Event
        Set to cancel; ``stop.is_set`` is the ``cancel=`` callable dep_core polls.
    done : threading.Event
        Set by the worker thread once ``run`` has returned or raised and the worker has sent
        its last signal.
    """

    kind: str
    what: str
    run: JobFunction
    slot: str | None = None
    inputs: Any = None
    spec: dep_core.DescriptorSpec | None = None
    subject: str = ""
    n_vertices: int = 0
    stop: threading.Event = field(default_factory=threading.Event, repr=False)
    done: threading.Event = field(default_factory=threading.Event, repr=False)
    #: A follow-up (:func:`basis_job`) that yields: a runner queues every other job ahead of
    #: it, and submitting another job while it runs stops it at once (:mod:`.runner`).
    background: bool = False
    #: The N x N geodesic distances this job hands over (a DEP job, once it has returned) or
    #: uses (a :func:`basis_job`, until it starts); whoever takes them sets this to None, so
    #: the matrix lives no longer than the follow-up that needs it.
    geodesics: Any = field(default=None, repr=False)
    #: A :func:`basis_job`'s CorrespondenceOptions: the kept basis is stored with them.
    options: Any = None

    def cancel(self) -> None:
        self.stop.set()

    @property
    def cancelled(self) -> bool:
        return self.stop.is_set()

    def same_work(self, other: Job) -> bool:
        """Whether ``other`` computes the same thing (the queue skips a duplicate)."""
        return (self.kind, self.slot, self.spec) == (other.kind, other.slot, other.spec) and \
            self.inputs is other.inputs


def keeps_geodesics(mesh: dep_core.Mesh, spec: dep_core.DescriptorSpec,
                    options: dep_core.CorrespondenceOptions | None) -> bool:
    """Whether a descriptor job for ``spec`` on ``mesh`` computes the very geodesics the map's
    basis under ``options`` needs (DEP on the exact N x N path, the same geodesic method and
    precision, an operator that uses them), so that it can hand them to a :func:`basis_job`."""
    return options is not None and spec.needs_geodesics and \
        (spec.geodesic, spec.float64) == (options.geodesic, options.float64) and \
        bool(options.operator_parts) and dep_core.fits_exact_path(mesh, options)


def descriptor_job(slot: str, mesh: dep_core.Mesh, spec: dep_core.DescriptorSpec, *,
                   cache=None, jobs: int | None = None,
                   map_options: dep_core.CorrespondenceOptions | None = None) -> Job:
    """``dep_core.compute_descriptor(mesh, spec, proxy="auto")`` for one mesh slot.

    With ``map_options`` and when :func:`keeps_geodesics`, the job keeps the geodesic
    distances the descriptor was computed from (``job.geodesics``, once it has returned) for
    the follow-up :func:`basis_job`: the result is delivered first, the map's basis after."""
    keep = keeps_geodesics(mesh, spec, map_options)

    def run(progress, cancel, on_column):
        kept = []
        res = dep_core.compute_descriptor(mesh, spec, jobs=jobs, cache=cache,
                                          progress=progress, cancel=cancel,
                                          on_column=on_column, proxy="auto",
                                          on_distances=(lambda g, _d: kept.append(g))
                                          if keep else None)
        if kept and not (cancel is not None and cancel()):   # a cancelled job keeps nothing
            job.geodesics = kept.pop()
        return res

    job = Job(kind=spec.kind, what=spec.kind.upper(), run=run, slot=slot, inputs=mesh,
              spec=spec, subject=f"{mesh.name}: " if mesh.name else "",
              n_vertices=mesh.n_vertices)
    return job


#: ``correspondence_basis`` given the distances reports its stages at these fractions (the
#: eigenpairs from 0.7, the DEP operator from 0.85); the follow-up rescales them to the share
#: of its time each takes (measured at 12,500 vertices, quiet, with the 150-function basis:
#: eigenpairs 1.75 s, operator about 1.5 s), so that its bar and its time left are honest
#: rather than starting at 70 %.
BASIS_STAGES = ((0.7, 0.0), (0.85, 0.5), (1.0, 1.0))


def _basis_fraction(f: float) -> float:
    """dep_core's fraction of ``correspondence_basis`` -> the follow-up's (piecewise linear)."""
    (f0, g0), *rest = BASIS_STAGES
    if f <= f0:
        return g0
    for f1, g1 in rest:
        if f <= f1:
            return g0 + (g1 - g0) * (f - f0) / (f1 - f0)
        f0, g0 = f1, g1
    return 1.0


def basis_job(slot: str, mesh: dep_core.Mesh, options: dep_core.CorrespondenceOptions,
              geodesics: np.ndarray) -> Job:
    """The follow-up of a DEP job: ``dep_core.correspondence_basis(mesh, options,
    distances=geodesics)`` (the Laplace–Beltrami eigenpairs and the DEP operator reduced onto
    them), the map's basis of the slot's mesh, so that the map job computes neither the
    geodesics nor the operator again. A background job (:attr:`Job.background`): it yields to
    every other job. It holds ``geodesics`` until it runs and drops them when it ends."""

    def run(progress, cancel, _on_column):
        g, job.geodesics = job.geodesics, None   # from here on only this call holds them
        if g is None or (cancel is not None and cancel()):
            raise dep_core.Cancelled()
        part = (lambda f, stage: progress(_basis_fraction(f), f"for the map: {stage}")) \
            if progress else None
        return dep_core.correspondence_basis(mesh, options, distances=g, progress=part,
                                             cancel=cancel)

    job = Job(kind="basis", what="the map's basis", run=run, slot=slot, inputs=mesh,
              subject=f"{mesh.name}: " if mesh.name else "", n_vertices=mesh.n_vertices,
              background=True, geodesics=geodesics, options=options)
    return job


@dataclass(frozen=True, eq=False)
class MapOutcome:
    """What a correspondence job returns: the map and, when a ground truth was given, its
    per-vertex geodesic error on A (:meth:`dep_core.Correspondence.errors`)."""

    correspondence: dep_core.Correspondence
    error: Any = None


#: Ground-truth vertices per step of the map's error: one progress step and cancel check each.
ERROR_CHUNK = 512


def correspondence_job(inputs: MapInputs,
                       options: dep_core.CorrespondenceOptions | None = None,
                       truth=None) -> Job:
    """``dep_core.compute_correspondence`` A → B from :class:`MapInputs`; with ``truth`` (A's
    ground-truth lookup into B) the map's geodesic error too, as the job's last stage — on a
    large mesh its Dijkstra runs on B take as long as the map, and the progress says so
    rather than sitting at 100 %."""
    options = options or dep_core.CorrespondenceOptions()
    share = 1.0 if truth is None else 0.7

    def run(progress, cancel, _on_column):
        part = (lambda f, stage: progress(share * f, stage)) if progress else None
        corr = dep_core.compute_correspondence(inputs.mesh_a, inputs.mesh_b, inputs.desc_a,
                                               inputs.desc_b, options, bases=inputs.bases,
                                               progress=part, cancel=cancel)
        if truth is None:
            return MapOutcome(corr)
        return MapOutcome(corr, _map_error(corr, inputs.mesh_b, truth, progress, cancel,
                                           share))

    return Job(kind="correspondence", what="the correspondence", run=run, inputs=inputs,
               n_vertices=inputs.mesh_a.n_vertices)


def _map_error(corr, mesh_b, truth, progress, cancel, start: float):
    """:meth:`dep_core.Correspondence.errors` in chunks of ground-truth vertices, with
    progress from ``start`` to 1 and a cancel check between chunks."""
    truth = np.asarray(truth, dtype=np.int64)
    err = np.full(truth.shape[0], np.nan)
    have = np.flatnonzero(truth >= 0)
    for lo in range(0, have.size, ERROR_CHUNK):
        if cancel is not None and cancel():
            raise dep_core.Cancelled()
        if progress is not None:
            progress(start + (1 - start) * lo / have.size,
                     f"B: geodesic error of the map ({lo:,} of {have.size:,} vertices)")
        k = have[lo:lo + ERROR_CHUNK]
        err[k] = dep_core.geodesic_error(mesh_b, corr.target[k], truth[k])
    return err


def failure_message(job: Job, err: BaseException) -> str | None:
    """What the user reads when ``job`` raised ``err``: None for a cancel, else one line.

    A ``dep_core.DepError`` (bad input, parameters, memory budget) is its own message; a
    ``MemoryError`` says what ran out; anything else is a bug: its traceback goes to stderr and
    the user reads 'TypeName: message'.

    Examples
    --------
    >>> job = Job(kind="dep", what="DEP", run=None, subject="cat: ")
    >>> failure_message(job, dep_core.Cancelled()) is None
    True
    >>> failure_message(job, dep_core.ParameterError("scale 2 is not in (0, 1]"))
    'scale 2 is not in (0, 1]'
    >>> failure_message(job, MemoryError())
    'cat: out of memory computing DEP'
    """
    if isinstance(err, dep_core.Cancelled):
        return None
    if isinstance(err, dep_core.DepError):
        return str(err)
    if isinstance(err, MemoryError):
        return f"{job.subject}out of memory computing {job.what}"
    traceback.print_exception(type(err), err, err.__traceback__, file=sys.stderr)
    return f"{type(err).__name__}: {err}"


# ------------------------------------------------------------------------------- estimates
def estimate(n_vertices: int, kind: str) -> tuple[float, int | None]:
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


def proxy_size(n_vertices: int, kind: str) -> int | None:
    """The proxy size ``compute_descriptor(..., proxy="auto")`` will use, or None (exact).

    Examples
    --------
    >>> proxy_size(1000, "dep") is None, proxy_size(200_000, "dep")
    (True, 8000)
    """
    try:
        return dep_core.choose_proxy(n_vertices, distance_based=kind not in ("hks", "wks"))
    except dep_core.DepError:  # not even a proxy fits: the job itself will say so
        return None


def format_seconds(seconds: float) -> str:
    """'0.4 s', '12 s', '3 min 5 s'.

    Examples
    --------
    >>> format_seconds(0.42), format_seconds(12.3), format_seconds(185)
    ('0.4 s', '12 s', '3 min 5 s')
    """
    if seconds < 10:
        return f"{seconds:.1f} s"
    if seconds < 60:
        return f"{seconds:.0f} s"
    return f"{int(seconds // 60)} min {int(seconds % 60)} s"


def format_bytes(n: int) -> str:
    return dep_core.format_size(n)


__all__ = [
    "BASIS_STAGES",
    "ERROR_CHUNK",
    "Job",
    "MapOutcome",
    "basis_job",
    "correspondence_job",
    "descriptor_job",
    "estimate",
    "failure_message",
    "format_bytes",
    "format_seconds",
    "keeps_geodesics",
    "proxy_size",
]

"""The ``dep batch`` driver: tasks out, outputs and ``manifest.csv`` in (docs/SPEC.md §10).

The client reads every input (workers never see the paths), skips the kinds whose outputs an
earlier run already made from the same bytes with the same parameters and version, keeps a
bounded number of tasks in flight, and writes each output atomically the moment its task
finishes, so an interruption loses no finished work and leaves no partial file.
"""
from __future__ import annotations

import csv
import hashlib
import io
import json
import sys
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path

from .._version import __version__
from ..core.descriptors import DescriptorSpec
from ..core.errors import DepError
from ..core.mesh import Mesh
from ..io.atomic import atomic_write
from ..io.export import export_descriptors, sidecar_path
from .tasks import MeshOutcome, MeshTask, run_mesh_task

FORMATS = ("csv", "npz")
MANIFEST = "manifest.csv"
MANIFEST_COLUMNS = ("input", "kind", "status", "output", "seconds", "message")
#: The manifest is rewritten at most this often while tasks finish (and always at the end).
MANIFEST_INTERVAL = 2.0


@dataclass(frozen=True)
class BatchOptions:
    """What ``dep batch`` computes and where (every ``dep compute`` option, docs/SPEC.md §5)."""

    outdir: Path
    specs: tuple[DescriptorSpec, ...]
    fmt: str = "csv"
    exact: bool = False
    proxy: int | None = None
    jobs: int | None = None
    use_cache: bool = True
    cache_geodesics: bool = False
    workers: int | None = None
    scheduler: str | None = None
    retries: int = 2

    def output(self, path: Path, kind: str) -> Path:
        return Path(self.outdir) / f"{path.stem}.{kind}.{self.fmt}"


@dataclass
class Row:
    """One line of ``manifest.csv``."""

    input: str
    kind: str
    status: str = "failed"           # ok | failed | skipped
    output: str = ""
    seconds: float = 0.0
    message: str = ""

    def cells(self) -> list[str]:
        return [self.input, self.kind, self.status, self.output, f"{self.seconds:.3f}",
                self.message]


@dataclass
class BatchReport:
    rows: list[Row] = field(default_factory=list)
    interrupted: bool = False

    @property
    def failed(self) -> int:
        return sum(r.status == "failed" for r in self.rows)

    def count(self, status: str) -> int:
        return sum(r.status == status for r in self.rows)


Note = Callable[[str], None]


def run_batch(inputs: Sequence[Path], options: BatchOptions, note: Note = print) -> BatchReport:
    """Compute ``options.specs`` for every input; returns the manifest's rows.

    Ctrl-C: the finished outputs stay, the rows not finished are marked failed
    ("interrupted"), the manifest is written, a local cluster is stopped and the report comes
    back with ``interrupted=True``.
    """
    if options.fmt not in FORMATS:
        raise DepError(f"unknown output format {options.fmt!r}; choose one of "
                       f"{', '.join(FORMATS)}")
    outdir = Path(options.outdir)
    if outdir.exists() and not outdir.is_dir():
        raise DepError(f"{outdir}: is a file, not a folder")
    outdir.mkdir(parents=True, exist_ok=True)
    report = BatchReport()
    pending = _plan(inputs, options, report)
    writer = _ManifestWriter(outdir / MANIFEST, report)
    try:
        if pending:
            _run_tasks(pending, options, report, writer, note)
    except KeyboardInterrupt:
        report.interrupted = True
        for row in report.rows:
            if row.status == "pending":
                row.status, row.message = "failed", "interrupted before it finished"
    finally:
        writer.write(force=True)
    return report


# ------------------------------------------------------------------------------- planning

@dataclass
class _Job:
    path: Path
    data: bytes
    sha1: str
    rows: dict[str, Row]              # kind -> its row (status 'pending')
    specs: tuple[DescriptorSpec, ...]


def _plan(inputs, options: BatchOptions, report: BatchReport) -> list[_Job]:
    """One row per input and kind; the inputs that still have work, with their bytes."""
    jobs = []
    for path in inputs:
        rows = {s.kind: Row(str(path), s.kind) for s in options.specs}
        report.rows.extend(rows.values())
        try:
            data = path.read_bytes()
        except OSError as err:
            for row in rows.values():
                row.message = f"{path}: cannot read the file ({err.strerror or err})"
            continue
        sha1 = hashlib.sha1(data).hexdigest()
        todo = []
        for spec in options.specs:
            row = rows[spec.kind]
            out = options.output(path, spec.kind)
            if _already_made(out, spec, sha1):
                row.status, row.output = "skipped", str(out)
                row.message = "up to date (same input, parameters and version)"
            else:
                row.status = "pending"
                todo.append(spec)
        if todo:
            jobs.append(_Job(path, data, sha1, {s.kind: rows[s.kind] for s in todo},
                             tuple(todo)))
    return jobs


def _already_made(out: Path, spec: DescriptorSpec, sha1: str) -> bool:
    """An output of this input's bytes with the same parameters and package version."""
    side = sidecar_path(out)
    if not (out.is_file() and side.is_file()):
        return False
    try:
        meta = json.loads(side.read_text(encoding="utf-8"))
        return (meta.get("dep_core_version") == __version__
                and meta.get("parameters") == json.loads(json.dumps(spec.to_dict()))
                and (meta.get("extra") or {}).get("input_sha1") == sha1
                and meta.get("file") == out.name)
    except (OSError, ValueError, AttributeError):
        return False


# ------------------------------------------------------------------------------- running

def _run_tasks(jobs: list[_Job], options: BatchOptions, report: BatchReport,
               writer: _ManifestWriter, note: Note) -> None:
    from distributed import as_completed

    from .engine import Engine

    with Engine(workers=options.workers, scheduler=options.scheduler,
                retries=options.retries) as engine:
        note(engine.describe())
        if engine.dashboard:
            note(f"dashboard: {engine.dashboard}")
        threads = options.jobs or engine.threads_per_task
        window = _in_flight(engine)
        queue = list(reversed(jobs))
        futures = {}
        bar = _progress_bar(len(jobs))
        try:
            done = as_completed()
            while queue and len(futures) < window:
                _submit(engine.client, queue.pop(), options, threads, futures, done)
            for future in done:
                job = futures.pop(future)
                _collect(job, future, options)
                bar.update(1)
                writer.write()
                if queue:
                    _submit(engine.client, queue.pop(), options, threads, futures, done)
        except BaseException:
            for f in futures:
                f.cancel()
            raise
        finally:
            bar.close()


def _in_flight(engine) -> int:
    """Tasks kept submitted at once: enough to keep every worker busy, few enough that the
    client does not hold every input's bytes in the scheduler at once."""
    info = engine.client.scheduler_info()
    slots = sum(w.get("nthreads", 1) for w in info.get("workers", {}).values()) or 1
    return 2 * slots + 2


def _submit(client, job: _Job, options: BatchOptions, threads, futures, done) -> None:
    task = MeshTask(str(job.path), job.data, job.specs, exact=options.exact,
                    proxy=options.proxy, jobs=threads, use_cache=options.use_cache,
                    cache_geodesics=options.cache_geodesics)
    key = f"dep-batch-{job.sha1[:12]}-{job.path.stem}-{time.monotonic_ns()}"
    future = client.submit(run_mesh_task, task, key=key, pure=False, retries=options.retries)
    futures[future] = job
    done.add(future)


def _collect(job: _Job, future, options: BatchOptions) -> None:
    """Write the finished task's outputs (atomically) and fill its rows."""
    try:
        outcome: MeshOutcome = future.result()
    except Exception as err:  # noqa: BLE001 (the engine gave up on it, e.g. its worker died every time)
        reason = f"{job.path}: {type(err).__name__}: {str(err).splitlines()[0] if str(err) else ''}"
        for row in job.rows.values():
            row.status, row.message = "failed", reason.rstrip(": ")[:300]
        return
    if outcome.error is not None:
        for row in job.rows.values():
            row.status, row.message = "failed", outcome.error
        return
    mesh = Mesh(outcome.vertices, outcome.faces, str(job.path), list(outcome.warnings),
                dict(outcome.source_info))
    for kind, row in job.rows.items():
        res = outcome.results[kind]
        out = options.output(job.path, kind)
        extra = {"command": "batch", "source": str(job.path), "input_sha1": job.sha1,
                 "worker": outcome.worker, "warnings": list(outcome.warnings)}
        try:
            export_descriptors(out, mesh, res, extra=extra)
        except DepError as err:
            row.status, row.message = "failed", str(err)
            continue
        row.status, row.output = "ok", str(out)
        row.seconds = float(outcome.seconds.get(kind, 0.0))
        notes = list(outcome.warnings)
        if res.path == "hybrid":
            notes.insert(0, f"δ <= {res.delta_star:g} exact, the other "
                         f"{int((~res.exact_columns).sum())} scales on a proxy of "
                         f"{res.proxy_size} vertices")
        elif res.proxy_size is not None:
            notes.insert(0, f"computed on a proxy of {res.proxy_size} vertices")
        row.message = "; ".join(notes)[:500]


def _progress_bar(total: int):
    from tqdm import tqdm

    return tqdm(total=total, desc="dep batch", unit="mesh", file=sys.stderr, disable=None,
                leave=False)


class _ManifestWriter:
    """``manifest.csv``, rewritten atomically at most every few seconds and at the end."""

    def __init__(self, path: Path, report: BatchReport):
        self.path, self.report = path, report
        self._last = 0.0

    def write(self, force: bool = False) -> None:
        now = time.monotonic()
        if not force and now - self._last < MANIFEST_INTERVAL:
            return
        self._last = now
        buf = io.StringIO()
        w = csv.writer(buf, lineterminator="\n")
        w.writerow(MANIFEST_COLUMNS)
        for row in self.report.rows:
            cells = row.cells()
            if row.status == "pending":
                cells[2] = "failed"
                cells[5] = "not finished yet"
            w.writerow(cells)
        text = buf.getvalue()
        atomic_write(self.path, lambda fh: fh.write(text), mode="w")


def read_manifest(path: Path) -> list[dict]:
    """The rows of a ``manifest.csv`` as dicts (tests, reruns)."""
    with open(path, newline="", encoding="utf-8") as fh:
        return list(csv.DictReader(fh))

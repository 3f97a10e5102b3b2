"""The viewer's workflows without Qt: :class:`ViewerController`.

The window (and the scripted mode, and the journey tests) drive the viewer only through this
controller; the controller changes the :class:`~app.model.ViewerModel` through its setters and
tells its listeners what to say through :class:`ControllerEvents`. It owns every workflow:

* opening and validating meshes (a bad file changes nothing), the bundled demo pair;
* parameters and the recompute they cause; the descriptor kind;
* descriptor and correspondence jobs through *injected* runners (:mod:`app.model.runner`: the
  superqt :class:`app.worker.JobQueue` in the window, :class:`~app.model.runner.SyncRunner` in
  tests), their progress as :class:`Progress` (honest to the end: the map's error is a stage of
  its job, not a freeze after "100 %");
* the stale-map policy (a running map whose descriptors were replaced is stopped);
* the map's basis as the follow-up of a DEP job (:meth:`ViewerController._follow_up`):
  the DEP result first, then the basis from its geodesics, never delaying anything else;
* picks, landmarks, ground truth;
* sessions, complete (meshes, parameters, pick, landmarks, colours, rendering, cameras, the map
  and its error view; :mod:`app.model.files`), and the exports.

What only a window has (a file dialog, the cameras of its views) comes through two small ports:
``ask_save(title, name, filter) -> path | None`` and a :class:`CameraPort`. Headless, the
defaults keep cameras in memory and never ask.
"""
from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Protocol

import numpy as np
from psygnal import Signal, SignalGroup

import dep_core

from .camera import Camera
from .files import (
    FileFormatError,
    Session,
    landmarks_csv,
    read_landmarks,
    read_session,
    session_json,
)
from .jobs import (
    Job,
    MapOutcome,
    basis_job,
    correspondence_job,
    descriptor_job,
    estimate,
    format_bytes,
    format_seconds,
    keeps_geodesics,
    proxy_size,
)
from .params import KIND_LABELS, SLOTS, Parameters, other
from .runner import Runner
from .truth import coverage_text
from .viewer import ViewerModel

STYLES = ("surface", "surface with edges", "wireframe")


class ControllerEvents(SignalGroup):
    """What the controller tells the window (psygnal).

    ``info(text)``: a status-line message. ``error(title, message)``: a failure (a dialog).
    ``progress(Progress | None)``: the status bar's progress (None: hide it).
    ``busy()``: a job started or the runners went idle (the actions' states).
    ``rendering()``: style, flat shading or back faces changed.
    ``cameras(dict)``: put these cameras (slot -> Camera) on the views (a session).
    """

    info = Signal(str)
    error = Signal(str, str)
    progress = Signal(object)
    busy = Signal()
    rendering = Signal()
    cameras = Signal(object)


@dataclass(frozen=True)
class Progress:
    """The status bar's progress: ``fraction`` None while a stage has no measure of its own."""

    fraction: float | None
    label: str
    stage: str


@dataclass(frozen=True)
class Rendering:
    style: str = "surface"
    flat: bool = False
    backface: bool = True


class CameraPort(Protocol):
    def camera(self, slot: str) -> Camera | None: ...


class MemoryCameras:
    """Cameras kept in memory (no views): what a session saves and restores headless."""

    def __init__(self) -> None:
        self.cameras: dict[str, Camera] = {}

    def camera(self, slot: str) -> Camera | None:
        return self.cameras.get(slot)


class _Listener:
    """One runner's reports, routed to the controller's methods ``<prefix>_<event>``."""

    def __init__(self, owner, prefix: str):
        for name in ("started", "progress", "column", "finished", "failed", "cancelled",
                     "idle"):
            setattr(self, f"job_{name}", getattr(owner, f"_{prefix}_{name}"))


class ViewerController:
    """Every workflow of the viewer over one :class:`ViewerModel` (module docstring).

    Parameters
    ----------
    runner, map_runner : Runner
        Where the descriptor jobs and the correspondence job run.
    model : ViewerModel, optional
    cache, jobs
        The descriptor cache and thread count for ``dep_core.compute_descriptor``.
    cameras : CameraPort, optional
        The views' cameras (default: :class:`MemoryCameras`).
    ask_save : callable, optional
        ``ask_save(title, default_name, filter) -> path | None`` when an export is given no
        path (default: never asks, the export is not made).

    Examples
    --------
    >>> from app.model.runner import SyncRunner
    >>> c = ViewerController(SyncRunner(), SyncRunner(), cache=None)
    >>> said = []
    >>> _ = c.events.error.connect(lambda title, msg: said.append(title))
    >>> c.open_mesh("A", "/nonexistent.off"), said
    (False, ['Cannot open mesh'])
    """

    def __init__(self, runner: Runner, map_runner: Runner, model: ViewerModel | None = None,
                 *, cache=None, jobs: int | None = None, cameras: CameraPort | None = None,
                 ask_save: Callable[[str, str, str], str | None] | None = None):
        self.model = model or ViewerModel()
        self.events = ControllerEvents()
        self.runner, self.map_runner = runner, map_runner
        self.cache, self.jobs = cache, jobs
        self.cameras = cameras or MemoryCameras()
        self.ask_save = ask_save or (lambda *_a: None)
        self.rendering = Rendering()
        self.errors: list[str] = []
        self.status_error: str | None = None   # kept on the status line until a new action
        self.gt_source: dict | None = None     # how the ground truth was loaded (sessions)
        self.progress: Progress | None = None
        self._map_last = Progress(0.0, "correspondence", "correspondence: starting")
        self.map_options = dep_core.CorrespondenceOptions()   # the map's (sessions keep them)
        self._demo_pick: int | None = None
        self._restore_map: tuple[bool, str] | None = None   # a session's map, still to come
        #: per slot, the follow-up making the map's basis (running or waiting)
        self._follow_ups: dict[str, Job] = {}
        self._map_wanted = False   # Compute correspondence asked while a follow-up runs
        runner.attach(_Listener(self, "desc"))
        map_runner.attach(_Listener(self, "map"))
        ev = self.model.events
        ev.descriptor.connect(lambda *_a: self._drop_stale_map_job())
        ev.parameters.connect(self._drop_stale_map_job)
        ev.ground_truth.connect(self._on_ground_truth)

    # ================================================================ telling the user
    def say(self, text: str) -> None:
        self.events.info.emit(text)

    def fail(self, title: str, message: str) -> bool:
        """A failure the user is told about (a dialog in the window); returns False."""
        self.errors.append(message)
        self.status_error = message
        self.events.error.emit(title, message)
        return False

    @property
    def busy(self) -> bool:
        return self.runner.busy or self.map_runner.busy

    @property
    def map_busy(self) -> bool:
        """A correspondence runs, or waits for the map's basis being made."""
        return self.map_runner.busy or self._map_wanted

    # ================================================================ meshes
    def open_mesh(self, slot: str, path) -> bool:
        """Load a mesh file into a slot; a bad file is one error and changes nothing."""
        path = str(path)
        try:
            mesh = dep_core.load_mesh(path)
        except dep_core.DepError as err:
            return self.fail("Cannot open mesh", str(err))
        except (OSError, ValueError, MemoryError) as err:
            return self.fail("Cannot open mesh", f"{path}: {err}")
        self.set_mesh(slot, mesh, path)
        return True

    def set_mesh(self, slot: str, mesh: dep_core.Mesh, path: str | None = None) -> None:
        """Show ``mesh`` in ``slot`` and compute its descriptor; the jobs for the old mesh stop
        and report nothing (a late failure would drop the new job's columns)."""
        self.runner.cancel(slot, report=False)
        self.map_runner.cancel(report=False)
        self._forget_follow_ups(slot)
        self._map_wanted = False
        self._restore_map = None
        self.status_error = None
        self.model.set_mesh(slot, mesh, path)
        self.compute_missing()

    def open_demo(self, demo_pair, pick: bool = True) -> bool:
        """Open the bundled pair with its identity ground truth (and, once computed, a pick
        on the tip of a hand: a vertex whose match is easy to judge at a glance)."""
        if not all(Path(p).is_file() for p in demo_pair):
            self.say("The demo meshes are missing: use File ▸ Open A / Open B.")
            return False
        if not all(self.open_mesh(s, p) for s, p in zip(SLOTS, demo_pair)):
            return False
        self.load_demo_ground_truth()
        if pick:
            self._demo_pick = int(np.argmax(self.model.meshes["A"].vertices[:, 0]))
            self._apply_demo_pick()
        return True

    def load_demo_ground_truth(self) -> None:
        """The demo pair shares its vertices (resources/make_demo.py): identity ground truth."""
        m = self.model
        n = m.meshes["A"].n_vertices
        if m.meshes["B"].n_vertices == n:
            m.set_ground_truth(np.arange(n), np.arange(n), "identity (demo pair)")
            self.gt_source = {"kind": "identity", "paths": []}

    def _apply_demo_pick(self) -> None:
        if self._demo_pick is not None and self.model.normalized() is not None:
            if self.model.pick is None:
                self.model.set_pick("A", self._demo_pick)
            self._demo_pick = None

    # ================================================================ descriptors
    def set_kind(self, kind: str) -> None:
        self.model.set_kind(kind)
        self.compute_missing()

    def compute_missing(self) -> None:
        """Queue the current descriptor for every loaded mesh that lacks it (and say what it
        will cost)."""
        m = self.model
        kind = m.kind
        try:
            spec = m.params.spec(kind)
        except dep_core.DepError as err:
            self.fail("Bad parameters", str(err))
            return
        todo = m.missing(kind)
        if not todo:
            return
        self.say(self._cost_message(kind, todo))
        # a DEP job keeps its geodesics for the follow-up that makes the mesh's basis for
        # the map (_follow_up); a running follow-up stops for these jobs
        for s in todo:
            m.begin_columns(s, kind, len(spec.column_names()))
            self.runner.submit(descriptor_job(
                s, m.meshes[s], spec, cache=self.cache, jobs=self.jobs,
                map_options=self.map_options))
        self._follow_ups_in_budget()

    def _cost_message(self, kind: str, todo: list[str]) -> str:
        n = [self.model.meshes[s].n_vertices for s in todo]
        secs = sum(estimate(k, kind)[0] for k in n)
        mem = max((estimate(k, kind)[1] or 0) for k in n)
        msg = (f"Computing {KIND_LABELS[kind]} for {' and '.join(todo)}: estimated "
               f"~{format_seconds(secs)}")
        proxies = [(s, proxy_size(k, kind)) for s, k in zip(todo, n)]
        if any(p for _s, p in proxies):
            msg += " on a proxy of about " + ", ".join(
                f"{p} vertices for {s}" for s, p in proxies if p) + " (over the memory budget)"
        if mem:
            msg += f", {format_bytes(mem)} of memory"
        return msg

    def cancel_computation(self) -> None:
        if self._map_wanted:         # a map waiting for its basis: both go
            self._map_wanted = False
            self.runner.cancel()
            self.say("Correspondence cancelled (F6 computes it again).")
            return
        if self.map_runner.busy and not self.runner.busy:
            self.map_runner.cancel()   # the job stops at its next step
            return
        only_basis = all(j.background for j in (self.runner.current, *self.runner.pending)
                         if j is not None)
        self.runner.cancel()
        self.say("The map's basis was cancelled (the map will compute it)." if only_basis
                 else "Computation cancelled (F5 computes again).")

    def wait_idle(self) -> None:
        """Until no job runs or waits (sessions, scripted mode)."""
        while self.busy:
            self.runner.wait_idle()
            self.map_runner.wait_idle()

    def _set_progress(self, p: Progress | None) -> None:
        self.progress = p
        self.events.progress.emit(p)

    def _desc_started(self, job) -> None:
        if job.cancelled:            # a follow-up dropped while it waited: it ends at once
            return
        self._set_progress(Progress(0.0, self._job_label(job), f"{job.slot}: starting"))
        self.events.busy.emit()

    @staticmethod
    def _job_label(job) -> str:
        return f"{job.slot} · " + ("map basis" if job.background
                                   else KIND_LABELS.get(job.kind, job.kind))

    def _desc_progress(self, job, fraction: float, stage: str, left: float) -> None:
        eta = f" — {format_seconds(left)} left" if left >= 0 else ""
        self._set_progress(Progress(fraction, self._job_label(job),
                                    f"{job.slot}: {stage}{eta}"))

    def _desc_column(self, job, q: int, values) -> None:
        self.model.add_column(job.slot, job.kind, q, values, job.inputs)

    def _desc_finished(self, job, result) -> None:
        if job.background:
            return self._follow_up_finished(job, result)
        slot, kind = job.slot, job.kind
        geodesics, job.geodesics = job.geodesics, None
        if not self.model.set_result(slot, kind, result, job.inputs):
            return  # for a mesh or parameters replaced meanwhile
        self._follow_up(job, geodesics)
        self._apply_demo_pick()
        src = "from the cache" if result.from_cache else \
            f"in {format_seconds(sum(result.timings.values()))}"
        via = "" if not result.proxy_size else (
            f", computed on a proxy of {result.proxy_size} vertices and interpolated to all "
            f"{self.model.meshes[slot].n_vertices}")
        self.say(f"{KIND_LABELS.get(kind, kind)} of {slot} ready {src}{via}.")

    def _desc_failed(self, job, message: str) -> None:
        if job.background:           # not what the user asked for: the map makes it itself
            self._follow_up_ended(job)
            self.say(f"The map's basis of {job.slot} could not be made ({message}); the map "
                     "will compute it.")
            return
        self.model.drop_partial(job.slot, job.kind)
        self._restore_map = None
        self.fail("Computation failed", f"Computing {KIND_LABELS.get(job.kind, job.kind)} "
                                        f"for mesh {job.slot} failed: {message}")

    def _desc_cancelled(self, job) -> None:
        if job.background:           # stopped for another job (which owns the bar) or Cancel
            self._follow_up_ended(job)
            return
        if self.progress is not None:
            self._set_progress(replace(self.progress, stage=f"{job.slot}: cancelled"))

    def _desc_idle(self) -> None:
        """The progress goes to a correspondence still running, else away; a session's map
        is computed once its descriptors are in."""
        self._set_progress(self._map_last if self.map_runner.busy else None)
        self.events.busy.emit()
        if self._restore_map is not None and not self.runner.busy:
            self._continue_restore()

    # ================================================================ the map's basis
    def _follow_up(self, job, geodesics) -> None:
        """After a DEP job whose result is in: the follow-up that makes the mesh's basis for
        the map (``dep_core.correspondence_basis``) from the geodesics the job kept, so that
        the map computes neither the geodesics nor the DEP operator again.

        The policy: the follow-up never delays anything the user asks for. It runs only when
        no other descriptor job waits (the runners queue it behind them), and a job submitted
        while it runs (another descriptor, a new mesh, new parameters) stops it: it is
        cancelled and its geodesics dropped, and the map, if asked for, computes that basis
        itself, as when none is kept. It is not paused to resume later: resuming would mean
        holding the N x N matrix while the other job makes its own (two in memory, more than
        the budget the exact path was chosen under); a follow-up that must wait behind jobs
        submitted before it keeps its geodesics only while that fits the budget
        (:meth:`_follow_ups_in_budget`). A map asked for meanwhile waits for the follow-up
        (:meth:`compute_correspondence`): the rest of the basis is sooner than all of it."""
        slot, mesh = job.slot, job.inputs
        if geodesics is None or not keeps_geodesics(mesh, job.spec, self.map_options) or \
                self.model.map_basis(slot, self.map_options) is not None:
            return           # none kept, options changed since, or the basis is there already
        follow = basis_job(slot, mesh, self.map_options, geodesics)
        self._follow_ups[slot] = follow
        self.runner.submit(follow)
        self._follow_ups_in_budget(done=job)

    def _follow_ups_in_budget(self, done: Job | None = None) -> None:
        """Follow-ups waiting behind other jobs hold their geodesics meanwhile: drop them
        when those and the N x N work of the largest job ahead would exceed the memory budget
        together (the map then computes those bases itself). ``done``: the job that has just
        returned (still the runner's current one)."""
        waiting = [f for f in self._follow_ups.values() if f.geodesics is not None]
        if not waiting:
            return
        ahead = [j for j in (self.runner.current, *self.runner.pending)
                 if j is not None and j is not done and not j.background]
        need = max((estimate(j.n_vertices, j.kind)[1] or 0 for j in ahead), default=0)
        if sum(f.geodesics.nbytes for f in waiting) + need > dep_core.memory_budget():
            for f in waiting:
                self._drop_follow_up(f)

    def _drop_follow_up(self, job) -> None:
        job.cancel()                 # a waiting one ends at once when the runner gets to it
        self._follow_up_ended(job)   # (which drops its geodesics)

    def _forget_follow_ups(self, slot: str | None = None) -> None:
        """The follow-ups of ``slot`` (or all) were cancelled with their runner's jobs."""
        for s in [s for s in self._follow_ups if slot is None or s == slot]:
            self._follow_ups.pop(s).geodesics = None

    def _follow_up_ended(self, job) -> None:
        """A follow-up is done, stopped or dropped: a map waiting for the bases starts once
        none is left (computing what was not kept)."""
        if self._follow_ups.get(job.slot) is job:
            del self._follow_ups[job.slot]
        job.geodesics = None
        if self._map_wanted and not self._follow_ups:
            self._map_wanted = False
            if not self.compute_correspondence():
                self._restore_map = None

    def _follow_up_finished(self, job, basis) -> None:
        # nothing said: the status line keeps what the user is reading (a pick's match, the
        # DEP result); the bar going away is enough
        self.model.set_map_basis(job.slot, basis, job.options)
        self._follow_up_ended(job)

    def _waits_for_basis(self) -> list[str]:
        """The slots whose current mesh's follow-up is still running or waiting."""
        return [s for s, f in self._follow_ups.items()
                if f.inputs is self.model.meshes[s] and not f.cancelled]

    # ================================================================ parameters
    def apply_parameters(self, params: Parameters) -> bool:
        """New parameters: the jobs for the old ones stop, what they make stale is dropped
        and recomputed. False when nothing changed."""
        if params == self.model.params:
            return False
        self.runner.cancel(report=False)
        self._forget_follow_ups()    # went with the jobs; the new DEP jobs make new ones
        self._map_wanted = False
        self.model.set_parameters(params)
        self.compute_missing()
        return True

    def reset_parameters(self) -> None:
        self.apply_parameters(Parameters())
        self.say("Parameters reset to the defaults.")

    # ================================================================ ground truth
    def load_ground_truth(self, path_a: str | None = None, path_b: str | None = None,
                          kind: str | None = None) -> bool:
        """identity / .vts pair / .map file (``dep_core.load_correspondence``)."""
        m = self.model
        if m.meshes["A"] is None or m.meshes["B"] is None:
            return self.fail("Cannot load correspondence", "Load both meshes first.")
        try:
            src, tgt = dep_core.load_correspondence(path_a, path_b, kind,
                                                    n_a=m.meshes["A"].n_vertices,
                                                    n_b=m.meshes["B"].n_vertices)
            sym = None
            if sym_path := dep_core.symmetric_truth_path(path_b):   # B.sym.vts beside B.vts
                src_s, sym = dep_core.load_correspondence(path_a, sym_path, kind,
                                                          n_a=m.meshes["A"].n_vertices,
                                                          n_b=m.meshes["B"].n_vertices)
                sym = sym if np.array_equal(src_s, src) else None
        except dep_core.DepError as err:
            return self.fail("Cannot load correspondence", str(err))
        label = kind or "map"
        if path_a:
            label += ": " + " + ".join(Path(p).name for p in (path_a, path_b) if p)
        m.set_ground_truth(src, tgt, f"{label} ({len(src):,} points)", sym)
        self.gt_source = {"kind": kind or "map",
                          "paths": [str(Path(p).resolve()) for p in (path_a, path_b) if p]}
        sizes = {s: m.meshes[s].n_vertices for s in SLOTS}
        cover = coverage_text(dict(m.ground_truth), sizes)   # a partial one: how much
        self.say(f"Ground truth loaded: {m.gt_label}." +
                 (f" {cover}: shown as pale-green points." if cover else ""))
        return True

    def _on_ground_truth(self) -> None:
        if self.model.ground_truth is None:
            self.gt_source = None

    # ================================================================ correspondence
    def compute_correspondence(self) -> bool:
        """Start the correspondence job A → B from every descriptor computed on both meshes
        (with the map's error as its last stage when a ground truth is loaded)."""
        m = self.model
        inputs = m.correspondence_inputs(self.map_options)
        if inputs is None:
            return self.fail("Cannot compute the correspondence",
                             "Load both meshes and compute their descriptors first.")
        if self.map_busy:
            return False
        if waiting := self._waits_for_basis():
            # its geodesics are in memory now: the rest of it is sooner than all of it again
            self._map_wanted = True
            self.say(f"Computing the correspondence A → B once the map's basis of "
                     f"{' and '.join(waiting)} is ready…")
            self.events.busy.emit()
            return True
        truth = None if m.ground_truth is None else m.ground_truth["A"]
        # the landmark list, A's k-th with B's k-th, as hard constraints of the map
        options = replace(self.map_options,
                          landmarks=m.landmark_pairs())
        job = correspondence_job(inputs, options, truth=truth)
        job.truth_version = m.versions.of("ground_truth")
        self.say(f"Computing the correspondence A → B from {inputs.label}…")
        self.map_runner.submit(job)
        return True

    def _map_started(self, _job) -> None:
        self._map_last = Progress(0.0, "correspondence", "correspondence: starting")
        if not self.runner.busy:     # the status bar's progress belongs to this job now
            self._set_progress(self._map_last)
        self.events.busy.emit()

    def _map_progress(self, _job, fraction: float, stage: str, left: float) -> None:
        eta = f" — {format_seconds(left)} left" if left >= 0 else ""
        self._map_last = Progress(fraction, "correspondence", f"correspondence: {stage}{eta}")
        if not self.runner.busy:     # else a descriptor job owns the bar
            self._set_progress(self._map_last)

    def _map_column(self, *_a) -> None:
        pass

    def _map_finished(self, job, outcome: MapOutcome) -> None:
        m = self.model
        restore, self._restore_map = self._restore_map, None
        if not m.set_correspondence(job.inputs, outcome.correspondence, outcome.error,
                                    getattr(job, "truth_version", None)):
            self.say("The correspondence was dropped: its meshes or descriptors changed "
                     "while it was computed (F6 computes it again).")
            return
        show, view = restore if restore is not None else (True, m.map_view)
        m.set_map_view(view)
        m.set_show_map(show)
        c = m.correspondence
        self.say(f"Correspondence A → B from {job.inputs.label} in "
                 f"{outcome.correspondence.seconds:.1f} s (functional map, operator "
                 f"{c.operator.upper()}). View ▸ Show correspondence toggles it.")

    def _map_failed(self, _job, message: str) -> None:
        self._restore_map = None
        self.fail("Correspondence failed", message)

    def _map_cancelled(self, _job) -> None:
        self.say("Correspondence cancelled (F6 computes it again).")

    def _map_idle(self) -> None:
        if not self.runner.busy:
            self._set_progress(None)
        self.events.busy.emit()

    def _drop_stale_map_job(self) -> None:
        """A running correspondence whose descriptors were replaced is of no use: stop it."""
        job = self.map_runner.current
        if job is not None and not self.model.inputs_current(job.inputs):
            self.map_runner.cancel(report=False)

    def set_map_error(self, on: bool) -> None:
        """A shows the map's per-vertex error (needs a ground truth) or its pattern."""
        if on and self.model.ground_truth is None:
            self.say("The map's error needs a ground truth (File ▸ Load correspondence).")
        self.model.set_map_view("error" if on else "pattern")

    # ================================================================ picks and landmarks
    def pick(self, slot: str | None, index: int | None = None) -> None:
        """A click on a vertex (or None: forget the pick)."""
        self.status_error = None
        self.model.set_pick(slot, index)

    def go_to_vertex(self, slot: str, index: int, landmark: bool = False) -> bool:
        try:
            self.model.set_pick(slot, index)
        except IndexError as err:
            return self.fail("Go to vertex", str(err))
        if landmark:
            self.model.add_landmark(slot, index)
        return True

    def add_landmark(self) -> bool:
        m = self.model
        if m.pick is None:
            self.say("Pick a vertex first (click it, or G to go to a vertex id).")
            return False
        if m.add_landmark(*m.pick):
            self.say(f"Landmark {len(m.landmarks)}: {m.pick[0]}:{m.pick[1]}.")
        return True

    def save_landmarks(self, path: str | None = None) -> bool:
        m = self.model
        if not m.landmarks:
            return self.fail("Save landmarks", "There are no landmarks (L adds the pick).")
        path = path or self.ask_save("Save landmarks", "landmarks.csv", "CSV (*.csv)")
        if not path:
            return False
        text = landmarks_csv(m.landmarks)
        return self._write("the landmarks", path, text.encode())

    def load_landmarks(self, path: str) -> bool:
        """Read slot,vertex CSV; a bad file is one error and the landmarks stay."""
        m = self.model
        sizes = {s: (m.meshes[s].n_vertices if m.meshes[s] is not None else None)
                 for s in SLOTS}
        try:
            lms = read_landmarks(path, sizes)
        except FileFormatError as err:
            return self.fail("Cannot load landmarks", str(err))
        m.set_landmarks(lms)
        self.say(f"Loaded {len(lms)} landmark(s) from {Path(path).name}.")
        return True

    # ================================================================ rendering
    def set_rendering(self, style: str | None = None, flat: bool | None = None,
                      backface: bool | None = None) -> None:
        """Surface / surface with edges / wireframe, flat shading, coloured back faces."""
        if style is not None and style not in STYLES:
            raise ValueError(f"unknown rendering style {style!r}")
        r = self.rendering
        new = Rendering(r.style if style is None else style, r.flat if flat is None
                        else bool(flat), r.backface if backface is None else bool(backface))
        if new != r:
            self.rendering = new
            self.events.rendering.emit()

    def next_style(self) -> None:
        i = STYLES.index(self.rendering.style)
        self.set_rendering(style=STYLES[(i + 1) % len(STYLES)])

    # ================================================================ exports
    def stem(self, slot: str) -> str:
        p = self.model.paths[slot]
        return Path(p).stem if p else (self.model.meshes[slot].name or slot)

    def _export(self, what: str, fn) -> bool:
        try:
            written = fn()
        except (dep_core.DepError, OSError) as err:
            return self.fail("Export failed", f"Exporting {what} failed: {err}")
        self.say(f"Wrote {written[0] if written else what}.")
        return True

    def _write(self, what: str, path: str, data: bytes) -> bool:
        return self._export(what, lambda: (dep_core.atomic_write(
            path, lambda fh: fh.write(data)), [path])[1])

    def export_descriptors(self, slot: str, path: str | None = None) -> bool:
        """The current descriptor of ``slot`` as CSV in the ``dep compute`` format."""
        m = self.model
        res = m.result(slot)
        if res is None:
            return self.fail("Export failed", f"Mesh {slot} has no {KIND_LABELS[m.kind]} yet.")
        path = path or self.ask_save(f"Export descriptors of {slot}",
                                     f"{self.stem(slot)}_{m.kind}.csv", "CSV (*.csv)")
        if not path:
            return False
        return self._export(f"the descriptors of {slot}", lambda: dep_core.export_descriptors(
            path, m.meshes[slot], res))

    def export_dissimilarity(self, path: str | None = None) -> bool:
        m = self.model
        if m.pick is None:
            return self.fail("Export failed", "Pick a vertex first: the map is the distance "
                                              "to it.")
        target = other(m.pick[0])
        d = m.dissimilarity_map(target)
        if d is None:
            return self.fail("Export failed", "The descriptors of both meshes are not ready "
                                              "yet.")
        path = path or self.ask_save("Export dissimilarity map",
                                     f"{self.stem(target)}_dissimilarity_{m.pick[0]}"
                                     f"{m.pick[1]}.csv", "CSV (*.csv)")
        if not path:
            return False
        extra = {"picked": {"mesh": m.pick[0], "vertex": m.pick[1]}, "descriptor": m.kind,
                 "normalization": m.normalization()}
        return self._export("the dissimilarity map", lambda: dep_core.export_scalar_map(
            path, m.meshes[target], d, "dissimilarity", extra=extra))

    def export_matches(self, path: str | None = None) -> bool:
        m = self.model
        nn = m.matches()
        if nn is None:
            return self.fail("Export failed", "The descriptors of both meshes are not ready "
                                              "yet.")
        path = path or self.ask_save("Export nearest-neighbour matches",
                                     f"{self.stem('A')}_to_{self.stem('B')}_nn.csv",
                                     "CSV (*.csv)")
        if not path:
            return False
        extra = {"A": m.paths["A"], "B": m.paths["B"], "method": "nn", "descriptor": m.kind,
                 "normalization": m.normalization()}
        return self._export("the matches", lambda: dep_core.export_matches(
            path, nn[0], nn[1], nn[2], extra=extra))

    def export_correspondence(self, path: str | None = None) -> bool:
        """The map A → B as ``source,target,distance`` CSV (the ``dep match`` format)."""
        c = self.model.correspondence
        if c is None:
            return self.fail("Export failed", "Compute the correspondence first.")
        path = path or self.ask_save("Export correspondence map",
                                     f"{self.stem('A')}_to_{self.stem('B')}_fmap.csv",
                                     "CSV (*.csv)")
        if not path:
            return False
        extra = c.export_extra(dict(self.model.paths))
        return self._export("the correspondence", lambda: dep_core.export_matches(
            path, np.arange(len(c.target)), c.target, c.distance, extra=extra))

    # ================================================================ sessions
    def session_state(self) -> Session:
        """What is on screen, as a :class:`~app.model.files.Session` (map included)."""
        m = self.model
        r = self.rendering
        cams = {s: self.cameras.camera(s) for s in SLOTS if m.meshes[s] is not None}
        return Session(
            meshes={s: m.paths[s] for s in SLOTS if m.paths[s]},
            ground_truth=self.gt_source, parameters=m.params, descriptor=m.kind,
            scale_index=m.scale_index, pick=m.pick, landmarks=m.landmarks,
            colormap=m.colormap, shared_range=m.shared_range,
            self_dissimilarity=m.self_dissimilarity, up=m.up, colour=m.colour,
            style=r.style, flat=r.flat, backface=r.backface, show_map=m.show_map,
            map_view=m.map_view, correspondence=m.correspondence is not None,
            map_options=self.map_options,
            cameras={s: c for s, c in cams.items() if c is not None})

    def save_session(self, path: str | None = None) -> bool:
        m = self.model
        unsaved = [s for s in SLOTS if m.meshes[s] is not None and not m.paths[s]]
        if unsaved:
            return self.fail("Save session", f"Mesh {', '.join(unsaved)} has no file: a "
                                             "session refers to mesh files.")
        path = path or self.ask_save("Save session", "session.dep.json",
                                     "DEP Viewer session (*.json)")
        if not path:
            return False
        return self._write("the session", path, session_json(self.session_state(),
                                                             where=path).encode())

    def read_session(self, path: str) -> tuple[Session, dict] | None:
        """A session file checked whole and its meshes read (nothing changes yet); None
        after an error naming the file and the problem."""
        try:
            sess = read_session(path)
            meshes = {}
            for slot, mp in sess.meshes.items():
                try:
                    meshes[slot] = dep_core.load_mesh(mp)
                except (dep_core.DepError, OSError, ValueError) as err:
                    raise FileFormatError(f"{path}: mesh {slot}: {err}") from None
            for slot, i in ([sess.pick] if sess.pick else []) + list(sess.landmarks):
                if slot not in meshes or i >= meshes[slot].n_vertices:
                    n = meshes[slot].n_vertices if slot in meshes else 0
                    raise FileFormatError(f"{path}: vertex {slot}:{i} is not on mesh {slot} "
                                          f"({n} vertices)")
        except FileFormatError as err:
            self.fail("Cannot open session", str(err))
            return None
        return sess, meshes

    def open_session(self, path: str) -> bool:
        """Restore a session file: every entry is checked and every mesh read before anything
        changes; a bad file is one error and the viewer stays as it was."""
        got = self.read_session(path)
        return got is not None and self.apply_session(*got, source=path)

    def apply_session(self, sess: Session, meshes: dict, source: str = "") -> bool:
        """Put a checked session on screen. Everything but the map is set at once (the
        descriptors compute meanwhile); the map is computed again once its descriptors are in
        and shown as it was saved (or the status line says why it could not be)."""
        m = self.model
        self.runner.cancel(report=False)
        self._forget_follow_ups()
        self._map_wanted = False
        m.set_up(sess.up)
        m.set_parameters(sess.parameters)
        m.set_kind(sess.descriptor)
        for slot in SLOTS:
            if slot in meshes:
                self.set_mesh(slot, meshes[slot], sess.meshes[slot])
        if sess.ground_truth and all(m.meshes[s] is not None for s in SLOTS):
            g = sess.ground_truth
            paths = list(g.get("paths", [])) + [None, None]
            self.load_ground_truth(paths[0], paths[1], g["kind"])
        m.set_colormap(sess.colormap)
        m.set_shared_range(sess.shared_range)
        m.set_self_dissimilarity(sess.self_dissimilarity)
        m.set_colour(sess.colour)
        m.set_map_view(sess.map_view)
        if sess.map_options is not None:     # a version 2 session: the options we have
            self.map_options = sess.map_options
        self.set_rendering(sess.style, sess.flat, sess.backface)
        m.set_scale_index(sess.scale_index)
        m.set_landmarks([lm for lm in sess.landmarks if m.meshes[lm[0]] is not None])
        if sess.pick:
            m.set_pick(*sess.pick)
        self.events.cameras.emit({s: c for s, c in sess.cameras.items()
                                  if m.meshes[s] is not None})
        if source:
            self.say(f"Session {Path(source).name} restored.")
        if sess.correspondence:
            self._restore_map = (sess.show_map, sess.map_view)
            if not self.runner.busy:
                self._continue_restore()
        return True

    def _continue_restore(self) -> None:
        """The descriptors of a restored session are in: compute its map again."""
        if self.model.can_compute_correspondence() and self.compute_correspondence():
            return
        self._restore_map = None
        self.say("The session's correspondence could not be restored: the descriptors of "
                 "both meshes are not there (F5, then F6 computes it).")


__all__ = ["STYLES", "CameraPort", "ControllerEvents", "MemoryCameras", "Progress",
           "Rendering", "ViewerController"]

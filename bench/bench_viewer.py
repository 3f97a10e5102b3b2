"""Benchmark of the viewer's responsiveness (issue 3) and its load / click targets (issue 6).

    xvfb-run -a -s "-screen 0 1600x900x24" .venv/bin/python bench/bench_viewer.py \
        [--mesh PATH] [--mesh-b PATH] [--data DIR] [--runs 3] [--clicks 20] [--json OUT.json]

``--mesh`` defaults to FAUST_orig_6890/tr_reg_000.off in the data folder (``--data DIR``, else
``$DEP_DATA_DIR``, else ../shared/data beside the repository: bench/datadir.py).

Each run is a fresh process (imports, GL start-up and the numba cache load are paid in it, as a
user pays them) with a cold descriptor cache (a new empty ``DEP_CACHE_DIR``, docs/SPEC.md §9). In
one run, on the real ``MainWindow`` (``app.window``) under Xvfb:

1. *Load + first render*: ``open_mesh("A", mesh)`` then ``open_mesh("B", mesh_b)`` (file read,
   ``dep_core.load_mesh``, the VTK surface, the first frame) until both render windows finished a
   frame showing their new mesh (VTK ``EndEvent`` + ``WaitForCompletion``: glFinish). The
   descriptor jobs are held back during this phase ("descriptors aside", issue 6).
   Baseline: ``dep_core.load_mesh`` of the two files alone.
2. *Event-loop gaps*: a 10 ms ``QTimer`` records ``time.perf_counter()`` at each tick while the
   window computes DEP (its own worker, ``dep_core.compute_descriptor``) for both views, from the
   job submission until the queue is idle and the last refresh ran; then the same for HKS and
   WKS (the descriptor box switched to them). Largest gap, 99th percentile, and the worker stage
   (the last progress stage reported before the gap) and GUI events seen during the largest gap.
   B is the same file as A by default: its job is a descriptor-cache hit once A's result is
   stored, as in the viewer. Baseline: the same timer with the window idle for 1.5 s.
3. *Click latency*: ``--clicks`` real clicks (``QTest.mouseClick`` on the interactor widget, at
   the projected position of a visible vertex, alternating A and B) once the descriptors are
   ready; the time from the click to the end of the other view's completed frame that shows
   the new heatmap (pick, dissimilarity, recolour, markers, render). The heatmap shown is checked
   against ``ViewerModel.dissimilarity_map``. Baseline: a plain re-render of the same view.

4. *δ steps* (issue 11): ``--steps`` single Right-arrow presses on the focused slider (``QTest``
   key clicks, 0.3 s apart), each timed from the press to the end of the *later* of both views'
   completed frames showing the new scale (checked against the model's column). Target
   ≤ 50 ms median at ~12.5K vertices under Xvfb software GL. Also timed: until the window is
   on screen (Qt has composed the whole window with both new frames and swapped: the
   ``frameSwapped`` of the views' QOpenGLWidgets).
5. *Burst* (issue 11): 15 Right-arrow presses posted at once (as a held key's auto-repeat piles
   them up); from the last press to the moment both views show the last scale and the GUI is
   idle. Only the latest δ is drawn (the frames drawn are counted). Target ≤ 300 ms.

6. *Until idle* (issue 17, item 5): the clicks above and ``--steps`` δ steps with a vertex picked
   are also timed until the window is idle with everything updated: the views whose picture
   changed drawn (with a pick, a δ step leaves the other view's heatmap as it is: a distance
   over every scale), the descriptor plot repainted (a paint event of the plot widget after the
   input), and then nothing left in the event queue. Target ≤ 60 ms at ~12.5K vertices.

``--baseline-code DIR`` runs, interleaved with each run of this tree's code, a run of the viewer
code in DIR (an unpacked older commit: ``git archive <commit> | tar -x -C DIR``), with this same
bench, and prints both and their ratios: old and new in one run of the bench, on one load.

``--large`` makes the ~12.5K-vertex bench mesh with bench/make_large.py's torus (instead of
FAUST); the click target of issue 11 is ≤ 50 ms median there.

The medians over runs are printed with the machine and written as JSON with ``--json``.
A warm-up process compiles the numba kernels first (cached on disk, paid once per install).
"""
from __future__ import annotations

import argparse
import json
import os
import platform
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
from datadir import FAUST_MESH, add_data_argument, data_dir

ROOT = Path(__file__).resolve().parents[1]
TICK_MS = 10
GAP_GOAL = 0.250  # s, issue 3
CLICK_GOAL = 0.100  # s, issue 6 (median, on a 163,842-vertex mesh)
STEP_GOAL = 0.050  # s, issue 11 (median δ step, ~12.5K vertices)
CLICK_GOAL_11 = 0.050  # s, issue 11 (median click -> heatmap, ~12.5K vertices)
BURST_GOAL = 0.300  # s, issue 11 (15 presses settled after the last)
BURST = 15
IDLE_GOAL = 0.060  # s, issue 17 item 5 (click or δ step until idle, plot included, ~12.5K)
LOAD_GOAL = 10.0  # s, issue 6 (163,842 vertices)


# ==================================================================================== machine
def machine() -> dict:
    model = platform.processor() or ""
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                model = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    try:
        load = os.getloadavg()[0]
    except OSError:
        load = float("nan")
    return {"nproc": os.cpu_count(), "cpu": model, "python": platform.python_version(),
            "load_avg_1min_at_start": round(load, 2)}


# ==================================================================================== child

def workflows(win):
    """Where the viewer's workflows are: its controller, or (a baseline tree from before
    app.model.controller) the window itself."""
    return getattr(win, "controller", win)

class Child:
    """One measurement run inside a fresh process (``--child``)."""

    def __init__(self, args):
        from PySide6.QtWidgets import QApplication

        self.args = args
        self.qapp = QApplication.instance() or QApplication(["bench_viewer"])
        self.out: dict = {}
        self.frames: dict[str, list[tuple[float, object]]] = {"A": [], "B": []}
        self.swaps: list[float] = []
        self.plot_paints: list[float] = []
        self.sampler = StackSampler().start() if args.profile else None

    # ------------------------------------------------------------------ event-loop helpers
    def spin(self, seconds: float) -> None:
        """Run the event loop for ``seconds`` (no sleeping on the GUI thread)."""
        from PySide6.QtCore import QEventLoop, QTimer

        loop = QEventLoop()
        QTimer.singleShot(int(seconds * 1000), loop.quit)
        loop.exec()

    def spin_until(self, cond, timeout: float, what: str) -> None:
        from PySide6.QtCore import QEventLoop, QTimer

        if cond():
            return
        loop = QEventLoop()
        deadline = time.perf_counter() + timeout
        check = QTimer()
        check.setInterval(5)

        def poll():
            if cond() or time.perf_counter() > deadline:
                loop.quit()

        check.timeout.connect(poll)
        check.start()
        loop.exec()
        check.stop()
        if not cond():
            raise SystemExit(f"bench_viewer: timed out after {timeout:.0f} s waiting for {what}")

    def drain(self) -> None:
        """Process what is queued now (a few rounds: handlers may post more)."""
        for _ in range(5):
            self.qapp.processEvents()

    # ------------------------------------------------------------------ frame observers
    def watch_frames(self) -> None:
        """Record (end time, mesh shown) of every frame of both views, GL work included."""
        for slot, view in self.win.views.items():
            rw = view.plotter.render_window

            def on_end(_obj, _ev, slot=slot, view=view, rw=rw):
                rw.WaitForCompletion()  # glFinish: the frame is really done
                self.frames[slot].append((time.perf_counter(), view.mesh))

            rw.AddObserver("EndEvent", on_end)
        # the window on screen: Qt composes the whole window (both views' frames and the
        # widgets) and swaps; every QOpenGLWidget of the window reports that swap
        self.win.views["A"].plotter.interactor.frameSwapped.connect(
            lambda: self.swaps.append(time.perf_counter()))

    def watch_plot(self) -> None:
        """Record the time of every paint of the descriptor plot (matplotlib's canvas paints
        itself, pyqtgraph's view its viewport)."""
        from PySide6.QtCore import QEvent, QObject

        paints = self.plot_paints

        class Filter(QObject):
            def eventFilter(self, _obj, event):  # noqa: N802 - Qt API
                if event.type() == QEvent.Paint:
                    paints.append(time.perf_counter())
                return False

        self._plot_filter = Filter()
        plot = self.win.plot
        for w in {plot, getattr(plot, "viewport", lambda: plot)()}:
            w.installEventFilter(self._plot_filter)

    def plot_painted_after(self, t0: float) -> bool:
        return any(t >= t0 for t in self.plot_paints)

    def until_idle(self, t0: float, what: str) -> float:
        """Seconds from ``t0`` until the plot has repainted and the event queue is empty."""
        self.spin_until(lambda: self.plot_painted_after(t0), 10, f"the plot after {what}")
        self.drain()
        return time.perf_counter() - t0

    def first_swap_after(self, t0: float) -> float | None:
        return next((t for t in self.swaps if t >= t0), None)

    def first_frame_after(self, slot: str, t0: float, mesh=None) -> float | None:
        for t, m in self.frames[slot]:
            if t >= t0 and (mesh is None or m is mesh):
                return t
        return None

    # ------------------------------------------------------------------ phases
    def setup(self) -> None:
        t0 = time.perf_counter()
        import dep_core
        from app.window import MainWindow  # the import is part of the start-up

        dep_core.warm_up()  # as app.launcher does before it builds the window
        t1 = time.perf_counter()
        self.win = MainWindow(use_settings=False, interactive=False, cache="default")
        self.win.show()
        self.spin_until(lambda: self.win.isVisible() and self.win.windowHandle() is not None
                        and self.win.windowHandle().isExposed(), 20, "the window")
        self.spin(0.3)
        self.out["startup"] = {"import_app_s": t1 - t0,
                               "window_shown_s": time.perf_counter() - t1}
        self.watch_frames()
        self.watch_plot()

    def phase_load(self) -> None:
        import dep_core

        a, b = self.args.mesh, self.args.mesh_b
        for p in (a, b):  # warm the OS file cache for both the baseline and the viewer
            Path(p).read_bytes()
        tb = time.perf_counter()
        dep_core.load_mesh(a)
        dep_core.load_mesh(b)
        base = time.perf_counter() - tb
        win = self.win
        workflows(win).compute_missing = lambda: None  # descriptors aside: held back
        t0 = time.perf_counter()
        ok = win.open_mesh("A", a) and win.open_mesh("B", b)
        t_call = time.perf_counter() - t0
        if not ok:
            raise SystemExit(f"bench_viewer: cannot open the meshes: {win.errors}")
        ma, mb = win.model.meshes["A"], win.model.meshes["B"]
        self.spin_until(lambda: self.first_frame_after("A", t0, ma) is not None
                        and self.first_frame_after("B", t0, mb) is not None, 60,
                        "the first frames")
        t_end = max(self.first_frame_after("A", t0, ma), self.first_frame_after("B", t0, mb))
        del workflows(win).compute_missing  # back to the class's method
        self.out["mesh"] = {"A": str(a), "B": str(b), "n_vertices": [ma.n_vertices, mb.n_vertices],
                            "n_faces": [ma.n_faces, mb.n_faces]}
        self.out["load"] = {"load_and_first_render_s": t_end - t0, "open_calls_s": t_call,
                            "baseline_load_mesh_s": base}
        self.spin(0.3)

    def _tick_recorder(self):
        from PySide6.QtCore import Qt, QTimer

        ticks: list[float] = []
        timer = QTimer()
        timer.setTimerType(Qt.PreciseTimer)
        timer.setInterval(TICK_MS)
        timer.timeout.connect(lambda: ticks.append(time.perf_counter()))
        return timer, ticks

    def phase_idle(self) -> None:
        timer, ticks = self._tick_recorder()
        timer.start()
        self.spin(1.5)
        timer.stop()
        self.out["idle"] = gap_stats(ticks, [])

    def phase_gaps(self, kind: str) -> None:
        win = self.win
        events: list[tuple[float, str]] = []
        q = win.queue
        conns = [
            (q.started, lambda j: events.append((time.perf_counter(),
                                                 f"{j.slot} {j.kind}: job started"))),
            (q.progress, lambda j, f, st, left: events.append(
                (time.perf_counter(), f"{j.slot} {j.kind}: {st} ({f:.0%})"))),
            (q.column, lambda j, i, v: events.append(
                (time.perf_counter(), f"{j.slot} {j.kind}: column {i} arrived"))),
            (q.finished, lambda j, r: events.append(
                (time.perf_counter(), (f"{j.slot} {j.kind}: result arrived"
                                      f"{' (from cache)' if r.from_cache else ''}")))),
        ]
        for sig, fn in conns:
            sig.connect(fn)
        timer, ticks = self._tick_recorder()
        timer.start()
        self.spin(0.1)
        t0 = time.perf_counter()
        if kind == "dep":
            workflows(win).compute_missing()
        else:
            win.model.set_kind(kind)  # the descriptor box: queues it for both views
        if not q.busy:
            raise SystemExit(f"bench_viewer: no {kind} job was queued")
        self.spin_until(lambda: not q.busy, 1800, f"the {kind} jobs")
        t_done = time.perf_counter()
        self.spin(0.3)  # the final refresh runs after the queue went idle
        timer.stop()
        for sig, fn in conns:
            sig.disconnect(fn)
        res = [win.model.result(s, kind) for s in "AB"]
        if any(r is None for r in res):
            raise SystemExit(f"bench_viewer: the {kind} job failed: {win.errors}")
        st = gap_stats([t for t in ticks if t >= t0 - TICK_MS / 1000], events, self.sampler)
        st["compute_s"] = t_done - t0
        st["from_cache"] = [bool(r.from_cache) for r in res]
        self.out[f"gaps_{kind}"] = st

    def _targets(self, view, n: int, rng) -> list[tuple[int, int, int]]:
        """(qt x, qt y, expected vertex) of visible vertices, picked as the view will pick."""

        widget = view.plotter.interactor
        ratio = widget.devicePixelRatioF()
        w, h = widget.width(), widget.height()
        out: list[tuple[int, int, int]] = []
        for i in rng.permutation(view.mesh.n_vertices):
            x, y = view.world_to_display(view.mesh.vertices[i])
            qx, qy = round(x / ratio), round(h - y / ratio)
            if not (10 <= qx < w - 10 and 10 <= qy < h - 10):
                continue
            vx, vy = round(qx * ratio), round((h - qy) * ratio) - 1  # as MeshView
            j = view.pick_at(vx, vy)
            if j is None or np.linalg.norm(view.mesh.vertices[j] - view.mesh.vertices[i]) > \
                    3 * view._radius:  # a hidden vertex: the hit is elsewhere
                continue
            if any(j == t[2] for t in out):
                continue
            out.append((qx, qy, int(j)))
            if len(out) == n:
                break
        return out

    def phase_clicks(self) -> None:
        from PySide6.QtCore import QPoint, Qt
        from PySide6.QtTest import QTest

        win, s = self.win, self.win.model
        if s.kind != "dep":
            s.set_kind("dep")
        if s.missing("dep") and not win.queue.busy:
            workflows(win).compute_missing()  # --no-gaps: nothing has computed them yet
        self.spin_until(lambda: not win.queue.busy and s.normalized() is not None, 1800,
                        "both DEP descriptors")
        self.spin(0.3)
        n = self.args.clicks
        rng = np.random.default_rng(0)
        targets = {slot: self._targets(win.views[slot], (n + 1) // 2, rng) for slot in "AB"}
        order = [("A" if k % 2 == 0 else "B") for k in range(n)]
        lat, settle, errs, spans = [], [], [], []  # a click that misses its vertex fails
        cpu = []   # the process's CPU time (every thread, GL's too) until idle: load-proof
        for k, slot in enumerate(order):
            qx, qy, expect = targets[slot][k // 2]
            other = "B" if slot == "A" else "A"
            widget = win.views[slot].plotter.interactor
            self.spin(0.05)
            c0, t0 = time.process_time(), time.perf_counter()
            QTest.mouseClick(widget, Qt.LeftButton, Qt.KeyboardModifier.NoModifier,
                             QPoint(qx, qy))
            self.spin_until(lambda slot=slot, expect=expect, other=other, t0=t0:
                            s.pick == (slot, expect) and
                            self.first_frame_after(other, t0) is not None, 30,
                            f"the redraw after click {k}")
            t_frame = self.first_frame_after(other, t0)
            # what the click queued: the plot's redraw, the camera's release
            t_settle = t0 + self.until_idle(t0, f"click {k}")
            cpu.append(time.process_time() - c0)
            spans.append((t0, t_settle))
            shown = win.views[other].displayed_values()
            want = s.dissimilarity_map(other)
            errs.append(float(np.max(np.abs(shown - want))))
            lat.append(t_frame - t0)
            settle.append(t_settle - t0)
        if max(errs) > 1e-9:
            raise SystemExit(f"bench_viewer: the heatmap differs from the dissimilarity "
                             f"({max(errs):.3g})")
        # baseline: a plain re-render of a view (same scene, nothing changed)
        base = []
        for k in range(n):
            view = win.views["AB"[k % 2]]
            t0 = time.perf_counter()
            view.plotter._render()  # pyvistaqt's synchronous render
            base.append(self.frames[view.slot][-1][0] - t0)
        if self.sampler is not None:
            self.out["click_profile"] = self.sampler.where(spans)
            self.out["click_stacks"] = self.sampler.common(spans)
        self.out["clicks"] = {
            "n": n, "latency_s": lat, "settled_s": settle,
            "median_s": statistics.median(lat), "max_s": max(lat),
            "median_settled_s": statistics.median(settle), "settled_cpu_s": cpu,
            "median_settled_cpu_s": statistics.median(cpu),
            "baseline_render_median_s": statistics.median(base),
            "max_heatmap_error": max(errs)}

    def _shows_column(self, q: int) -> bool:
        s = self.win.model
        return all(np.array_equal(self.win.views[sl].displayed_values(),
                                  s.values(sl)[:, q], equal_nan=True) for sl in "AB")

    def phase_steps(self) -> None:
        from PySide6.QtCore import Qt
        from PySide6.QtTest import QTest

        win, s = self.win, self.win.model
        s.set_pick(None)
        s.set_scale_index(0)
        win.slider.setFocus()
        self.spin(0.3)
        lat, shown = [], []
        for k in range(self.args.steps):
            if s.scale_index >= s.n_columns() - 1:
                s.set_scale_index(0)
                self.spin(0.3)
            want = s.scale_index + 1
            t0 = time.perf_counter()
            QTest.keyClick(win.slider, Qt.Key_Right)
            self.spin_until(lambda t0=t0: self.first_frame_after("A", t0) is not None and
                            self.first_frame_after("B", t0) is not None, 10,
                            f"the frames of step {k}")
            if s.scale_index != want or not self._shows_column(want):
                raise SystemExit(f"bench_viewer: step {k} shows the wrong scale")
            drawn = max(self.first_frame_after("A", t0), self.first_frame_after("B", t0))
            lat.append(drawn - t0)
            self.spin_until(lambda drawn=drawn: self.first_swap_after(drawn) is not None, 10,
                            f"the window on screen after step {k}")
            shown.append(self.first_swap_after(drawn) - t0)
            self.spin(0.3)
        self.out["steps"] = {"n": len(lat), "latency_s": lat, "median_s": statistics.median(lat),
                             "max_s": max(lat), "on_screen_s": shown,
                             "on_screen_median_s": statistics.median(shown)}

    def phase_picked_steps(self) -> None:
        """δ steps with a vertex picked: key press until idle, the plot's line moved too."""
        from PySide6.QtCore import Qt
        from PySide6.QtTest import QTest

        win, s = self.win, self.win.model
        s.set_scale_index(0)
        s.set_pick("A", 0)
        win.slider.setFocus()
        self.spin(0.5)
        drawn, idle, cpu = [], [], []
        for k in range(self.args.steps):
            if s.scale_index >= s.n_columns() - 1:
                s.set_scale_index(0)
                self.spin(0.3)
            before = {sl: win.views[sl].displayed_values() for sl in "AB"}
            c0, t0 = time.process_time(), time.perf_counter()
            QTest.keyClick(win.slider, Qt.Key_Right)
            # the views whose picture changed (the other view's heatmap, a distance over every
            # scale, stays: a viewer may leave its frame undrawn)
            changed = [sl for sl in "AB" if not np.array_equal(
                win.views[sl].displayed_values(), before[sl], equal_nan=True)] or ["A", "B"]
            self.spin_until(lambda t0=t0, changed=changed: all(
                self.first_frame_after(sl, t0) is not None for sl in changed), 10,
                f"the frames of picked step {k}")
            drawn.append(max(self.first_frame_after(sl, t0) for sl in changed) - t0)
            idle.append(self.until_idle(t0, f"picked step {k}"))
            cpu.append(time.process_time() - c0)
            self.spin(0.3)
        s.set_pick(None)
        self.out["picked_steps"] = {"n": len(idle), "drawn_s": drawn, "idle_s": idle,
                                    "drawn_median_s": statistics.median(drawn),
                                    "idle_median_s": statistics.median(idle),
                                    "idle_cpu_s": cpu,
                                    "idle_cpu_median_s": statistics.median(cpu)}

    def phase_burst(self) -> None:
        from PySide6.QtCore import QCoreApplication, QEvent, Qt
        from PySide6.QtGui import QKeyEvent

        win, s = self.win, self.win.model
        settle, drawn = [], []
        for _run in range(self.args.bursts):
            s.set_scale_index(0)
            win.slider.setFocus()
            self.spin(0.5)
            t_first = time.perf_counter()
            n0 = len(self.frames["A"]) + len(self.frames["B"])
            for _k in range(BURST):
                for et in (QEvent.KeyPress, QEvent.KeyRelease):
                    QCoreApplication.postEvent(win.slider,
                                               QKeyEvent(et, Qt.Key_Right, Qt.NoModifier))
            t_last = time.perf_counter()
            want = min(BURST, s.n_columns() - 1)
            self.spin_until(lambda want=want, t_last=t_last: (
                                s.scale_index == want and self._shows_column(want) and
                                self.first_frame_after("A", t_last) is not None and
                                self.first_frame_after("B", t_last) is not None), 30,
                            "the end of the burst")
            t_done = max(self.frames["A"][-1][0], self.frames["B"][-1][0], time.perf_counter()
                         if False else 0.0)
            self.drain()
            settle.append(max(t_done, time.perf_counter()) - t_last)
            drawn.append(len(self.frames["A"]) + len(self.frames["B"]) - n0)
            _ = t_first
        self.out["burst"] = {"presses": BURST, "settled_s": settle,
                             "median_s": statistics.median(settle), "frames_drawn": drawn}

    def run(self) -> dict:
        self.setup()
        self.phase_load()
        self.phase_idle()
        if not self.args.no_gaps:
            self.phase_gaps("dep")
            for kind in ("hks", "wks"):
                self.phase_gaps(kind)
        self.phase_clicks()
        self.phase_steps()
        self.phase_picked_steps()
        self.phase_burst()
        self.win.close()
        self.win.queue.wait(5.0)
        return self.out


class StackSampler:
    """Samples the GUI thread's Python stack every few ms (``--profile``): what blocks it."""

    def __init__(self, interval: float = 0.003):
        import threading

        self.interval = interval
        self.gui = threading.get_ident()
        self.samples: list[tuple[float, tuple[str, ...]]] = []
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, daemon=True, name="stack-sampler")

    def start(self) -> StackSampler:
        self._thread.start()
        return self

    def stop(self) -> None:
        self._stop.set()
        self._thread.join(1.0)

    def _run(self) -> None:
        while not self._stop.wait(self.interval):
            frame = sys._current_frames().get(self.gui)  # a profiler's tool
            stack = []
            while frame is not None and len(stack) < 40:
                code = frame.f_code
                stack.append(f"{Path(code.co_filename).name}:{code.co_name}:{frame.f_lineno}")
                frame = frame.f_back
            self.samples.append((time.perf_counter(), tuple(stack)))

    def where(self, spans: list[tuple[float, float]], file: str = "window.py") -> list[dict]:
        """Share of the samples in ``spans`` per line of ``file`` running then (innermost)."""
        import linecache
        from collections import Counter

        cnt: Counter = Counter()
        total = 0
        for t, st in self.samples:
            if not any(a < t < b for a, b in spans):
                continue
            total += 1
            hit = next((f for f in st if f.startswith(file + ":")), "(outside " + file + ")")
            cnt[hit] += 1
        src = {"window.py": ROOT / "app" / "window.py"}.get(file)
        out = []
        for key, n in cnt.most_common(8):
            line = ""
            if src is not None and key.count(":") == 2:
                line = linecache.getline(str(src), int(key.rsplit(":", 1)[1])).strip()
            out.append({"share": round(n / max(total, 1), 3), "at": key, "code": line})
        return out

    def common(self, spans: list[tuple[float, float]], depth: int = 8) -> list[dict]:
        """The most frequent innermost ``depth`` frames of the samples in ``spans``."""
        from collections import Counter

        inside = [st[:depth] for t, st in self.samples if any(a < t < b for a, b in spans)]
        cnt = Counter(inside)
        return [{"share": round(n / len(inside), 3), "stack": list(st)}
                for st, n in cnt.most_common(6)]

    def during(self, a: float, b: float, depth: int = 14) -> list[dict]:
        """The GUI thread's stacks sampled in (a, b), most frequent first (innermost first)."""
        from collections import Counter

        inside = [st for t, st in self.samples if a < t < b]
        cnt = Counter(st[:depth] for st in inside)
        times = [t for t, _ in self.samples if a < t < b]
        lag = max(np.diff([a, *times, b])) if times else b - a
        return [{"share": n / len(inside), "stack": list(st)} for st, n in cnt.most_common(3)] \
            + [{"samples": len(inside), "largest_sampler_lag_s": float(lag)}]


def gap_stats(ticks: list[float], events: list[tuple[float, str]], sampler=None) -> dict:
    """Largest gap, 99th percentile, and what was reported around the largest gap."""

    t = np.asarray(ticks)
    if t.size < 3:
        return {"n_ticks": int(t.size), "max_gap_s": float("nan"), "p99_gap_s": float("nan")}
    g = np.diff(t)
    j = int(np.argmax(g))
    a, b = t[j], t[j + 1]
    before = [e for te, e in events if te <= a]
    during = [e for te, e in events if a < te <= b]
    top = np.argsort(g)[::-1][:5]
    extra = {}
    if sampler is not None:
        extra["gui_stacks_top3_gaps"] = [
            {"gap_s": float(g[i]), "stacks": sampler.during(t[i], t[i + 1])} for i in top[:3]]
    return {**extra, "n_ticks": int(t.size), "span_s": float(t[-1] - t[0]),
            "max_gap_s": float(g[j]), "p99_gap_s": float(np.percentile(g, 99)),
            "median_gap_s": float(np.median(g)),
            "max_gap_at_s": float(a - t[0]),
            "stage_at_max_gap": before[-1] if before else "(before the first progress report)",
            "events_during_max_gap": during[:6],
            "top5_gaps": [{"gap_s": float(g[i]), "at_s": float(t[i] - t[0]),
                           "stage": next((e for te, e in reversed(events) if te <= t[i]), "")}
                          for i in top]}


def child_main(args) -> None:
    out = Child(args).run()
    Path(args.child_out).write_text(json.dumps(out))
    os._exit(0)  # skip VTK/Qt teardown (irrelevant to the figures, and slow under Xvfb)


# ==================================================================================== parent
def warm_up() -> None:
    """Compile (or load) the numba kernels once, outside the measurement."""
    subprocess.run([sys.executable, "-c", "import dep_core; dep_core.warm_up(float64=True)"],
                   cwd=ROOT, check=True)


def med(runs: list[dict], *path) -> float:
    vals = []
    for r in runs:
        v = r
        for p in path:
            v = v[p]
        vals.append(v)
    return statistics.median(vals)


def summarize(runs: list[dict], mach: dict, args) -> dict:
    r0 = runs[0]
    summ: dict = {"machine": mach, "mesh": r0["mesh"], "runs": len(runs),
                  "load": {"median_s": med(runs, "load", "load_and_first_render_s"),
                           "baseline_load_mesh_median_s": med(runs, "load",
                                                              "baseline_load_mesh_s"),
                           "all_s": [r["load"]["load_and_first_render_s"] for r in runs]},
                  "idle_max_gap_median_s": med(runs, "idle", "max_gap_s"),
                  "startup_import_app_median_s": med(runs, "startup", "import_app_s")}
    for kind in ("dep", "hks", "wks"):
        key = f"gaps_{kind}"
        if key not in r0:
            continue
        worst = max(runs, key=lambda r: r[key]["max_gap_s"])
        summ[key] = {"max_gap_median_s": med(runs, key, "max_gap_s"),
                     "p99_gap_median_s": med(runs, key, "p99_gap_s"),
                     "compute_median_s": med(runs, key, "compute_s"),
                     "max_gap_all_s": [r[key]["max_gap_s"] for r in runs],
                     "stage_at_max_gap_each_run": [r[key]["stage_at_max_gap"] for r in runs],
                     "worst_run_top5": worst[key]["top5_gaps"],
                     "worst_run_events_during_max_gap": worst[key]["events_during_max_gap"],
                     "b_from_cache": r0[key]["from_cache"][1]}
    summ["clicks"] = {"n_per_run": r0["clicks"]["n"],
                      "median_s": med(runs, "clicks", "median_s"),
                      "max_median_s": med(runs, "clicks", "max_s"),
                      "max_all_s": [r["clicks"]["max_s"] for r in runs],
                      "settled_median_s": med(runs, "clicks", "median_settled_s"),
                      "settled_cpu_median_s": med(runs, "clicks", "median_settled_cpu_s"),
                      "baseline_render_median_s": med(runs, "clicks",
                                                      "baseline_render_median_s"),
                      "max_heatmap_error": max(r["clicks"]["max_heatmap_error"] for r in runs)}
    summ["steps"] = {"median_s": med(runs, "steps", "median_s"),
                     "max_all_s": [r["steps"]["max_s"] for r in runs],
                     "on_screen_median_s": med(runs, "steps", "on_screen_median_s")}
    summ["picked_steps"] = {"drawn_median_s": med(runs, "picked_steps", "drawn_median_s"),
                            "idle_median_s": med(runs, "picked_steps", "idle_median_s"),
                            "idle_cpu_median_s": med(runs, "picked_steps", "idle_cpu_median_s")}
    summ["burst"] = {"median_s": statistics.median(
        [x for r in runs for x in r["burst"]["settled_s"]]),
        "frames_drawn": [r["burst"]["frames_drawn"] for r in runs]}
    summ["raw_runs"] = runs
    return summ


def ms(x: float) -> str:
    return f"{x * 1000:.0f} ms"


def print_summary(s: dict) -> None:
    m, mesh = s["machine"], s["mesh"]
    print(f"machine: {m['nproc']} cores, {m['cpu']}, Python {m['python']}, "
          f"load avg {m['load_avg_1min_at_start']} at start")
    print(f"mesh A: {Path(mesh['A']).name}, B: {Path(mesh['B']).name} "
          f"({mesh['n_vertices'][0]:,} / {mesh['n_vertices'][1]:,} vertices); "
          f"{s['runs']} runs (fresh process, cold descriptor cache each); medians")
    ld = s["load"]
    print(f"  load + first render (pair, descriptors aside): {ld['median_s']:.2f} s = "
          f"{ld['median_s'] / ld['baseline_load_mesh_median_s']:.1f} x dep_core.load_mesh "
          f"alone ({ld['baseline_load_mesh_median_s']:.2f} s); target <= {LOAD_GOAL:.0f} s "
          f"at 163,842 vertices; runs: " + ", ".join(f"{x:.2f}" for x in ld["all_s"]))
    print(f"  event-loop gaps (10 ms timer); idle baseline: largest "
          f"{ms(s['idle_max_gap_median_s'])}")
    for kind in ("dep", "hks", "wks"):
        g = s.get(f"gaps_{kind}")
        if not g:
            continue
        verdict = "ok" if g["max_gap_median_s"] < GAP_GOAL else "OVER"
        print(f"    {kind.upper():<4} largest {ms(g['max_gap_median_s']):>7} ({verdict}, goal "
              f"< {ms(GAP_GOAL)}), p99 {ms(g['p99_gap_median_s'])}, over "
              f"{g['compute_median_s']:.1f} s of compute (B from cache: {g['b_from_cache']}); "
              f"runs: " + ", ".join(ms(x) for x in g["max_gap_all_s"]))
        print("         stage at the largest gap: " + " | ".join(g["stage_at_max_gap_each_run"]))
    c = s["clicks"]
    print(f"  click -> heatmap on the other view rendered ({c['n_per_run']} clicks/run): median "
          f"{ms(c['median_s'])}, max {ms(c['max_median_s'])} (runs: "
          + ", ".join(ms(x) for x in c["max_all_s"]) + f"); "
          f"{c['median_s'] / c['baseline_render_median_s']:.1f} x a plain re-render "
          f"({ms(c['baseline_render_median_s'])}); target <= {ms(CLICK_GOAL)} median at "
          f"163,842 vertices")
    print(f"    until the GUI is idle again (picked view redrawn, descriptor plot): "
          f"median {ms(c['settled_median_s'])}")
    print(f"  issue 11 targets (~12.5K vertices): click -> heatmap median "
          f"{ms(c['median_s'])} ({'ok' if c['median_s'] <= CLICK_GOAL_11 else 'OVER'}, "
          f"<= {ms(CLICK_GOAL_11)})")
    st, bu = s["steps"], s["burst"]
    print(f"    δ step (key -> both views drawn): median {ms(st['median_s'])} "
          f"({'ok' if st['median_s'] <= STEP_GOAL else 'OVER'}, <= {ms(STEP_GOAL)}); "
          f"max per run: " + ", ".join(ms(x) for x in st["max_all_s"]))
    print(f"      until the window is on screen (composed and swapped): median "
          f"{ms(st['on_screen_median_s'])}")
    ps = s["picked_steps"]
    print(f"  until idle, plot included (issue 17, <= {ms(IDLE_GOAL)}): click "
          f"{ms(c['settled_median_s'])} "
          f"({'ok' if c['settled_median_s'] <= IDLE_GOAL else 'OVER'}); δ step with a pick "
          f"{ms(ps['idle_median_s'])} ({'ok' if ps['idle_median_s'] <= IDLE_GOAL else 'OVER'}; "
          f"the views that changed drawn at {ms(ps['drawn_median_s'])})")
    print(f"    CPU time of the process until idle (every thread; wall time above): click "
          f"{ms(c['settled_cpu_median_s'])}, δ step with a pick {ms(ps['idle_cpu_median_s'])}")
    print(f"    burst of {BURST} presses settled after the last: median {ms(bu['median_s'])} "
          f"({'ok' if bu['median_s'] <= BURST_GOAL else 'OVER'}, <= {ms(BURST_GOAL)}); "
          f"frames drawn per burst (both views): {bu['frames_drawn']}")


def child_run(args, work: Path, tag: str, code: Path) -> dict:
    """One measurement in a fresh process running the viewer code in ``code``."""
    env = dict(os.environ, DEP_CACHE_DIR=str(work / f"cache-{tag}"))  # cold cache
    env["PYTHONPATH"] = os.pathsep.join([str(code), env.get("PYTHONPATH", "")])
    out = work / f"run-{tag}.json"
    cmd = [sys.executable, str(Path(__file__).resolve()), "--child", "--child-out", str(out),
           "--code", str(code), "--mesh", args.mesh, "--mesh-b", args.mesh_b,
           "--clicks", str(args.clicks), "--steps", str(args.steps),
           "--bursts", str(args.bursts)] + (["--no-gaps"] if args.no_gaps else []) \
        + (["--profile"] if args.profile else [])
    proc = subprocess.run(cmd, env=env, cwd=code, check=False)
    if proc.returncode != 0 or not out.exists():
        sys.exit(f"bench_viewer: run {tag} failed ({proc.returncode})")
    return json.loads(out.read_text())


def print_ratios(old: dict, new: dict) -> None:
    """New over old for the interactive figures (medians over runs)."""
    rows = [("click -> heatmap drawn", ("clicks", "median_s")),
            ("click until idle (plot included)", ("clicks", "settled_median_s")),
            ("  its CPU time (process)", ("clicks", "settled_cpu_median_s")),
            ("δ step, both views drawn", ("steps", "median_s")),
            ("δ step with a pick until idle", ("picked_steps", "idle_median_s")),
            ("  its CPU time (process)", ("picked_steps", "idle_cpu_median_s")),
            ("burst settled", ("burst", "median_s"))]
    print("=== new / old (medians)")
    for label, (a, b) in rows:
        o, n = old[a][b], new[a][b]
        print(f"  {label:<36} old {ms(o):>7}  new {ms(n):>7}  ratio {n / o:.2f}")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--mesh", default=None,
                    help="mesh of view A (default: FAUST_orig_6890/tr_reg_000.off in the data "
                    "folder)")
    ap.add_argument("--mesh-b", default=None, help="mesh of view B (default: the same file)")
    ap.add_argument("--runs", type=int, default=3)
    ap.add_argument("--clicks", type=int, default=20)
    ap.add_argument("--json", default=None, help="write the summary (and every run) here")
    ap.add_argument("--no-gaps", action="store_true",
                    help="skip the HKS/WKS/DEP gap phases (DEP is still computed for clicks)")
    ap.add_argument("--profile", action="store_true",
                    help="sample the GUI thread's stack (perturbs the figures a little) and "
                         "put the stacks seen during the largest gaps in the JSON")
    ap.add_argument("--steps", type=int, default=20, help="single δ steps timed per run")
    ap.add_argument("--bursts", type=int, default=3, help="bursts of 15 presses per run")
    ap.add_argument("--large", action="store_true",
                    help="the ~12.5K-vertex generated torus (bench/make_large.py --torus)")
    ap.add_argument("--baseline-code", default=None, metavar="DIR",
                    help="also run the viewer code in DIR (an older commit, unpacked), "
                         "interleaved with this tree's, and print both")
    ap.add_argument("--code", default=None, help=argparse.SUPPRESS)
    ap.add_argument("--child", action="store_true", help=argparse.SUPPRESS)
    ap.add_argument("--child-out", default=None, help=argparse.SUPPRESS)
    add_data_argument(ap)
    args = ap.parse_args()
    if args.large and not args.mesh:
        from make_large import bumpy_torus, write_ply

        out = Path(tempfile.gettempdir()) / "dep_bench_torus_12500.ply"
        if not out.is_file():
            write_ply(out, *bumpy_torus())
        args.mesh = str(out)
    args.mesh = str(Path(args.mesh or data_dir(args.data) / FAUST_MESH).resolve())
    args.mesh_b = str(Path(args.mesh_b).resolve()) if args.mesh_b else args.mesh
    if args.child:
        sys.path.insert(0, str(Path(args.code or ROOT).resolve()))
        child_main(args)
        return
    for p in {args.mesh, args.mesh_b}:
        if not Path(p).is_file():
            sys.exit(f"{p}: not found (give --mesh, or the data folder with --data or "
                     "DEP_DATA_DIR: docs/DATASETS.md)")
    if not os.environ.get("DISPLAY") and os.environ.get("QT_QPA_PLATFORM") != "offscreen":
        sys.exit('no display: run under xvfb-run -a -s "-screen 0 1600x900x24"')
    mach = machine()
    work = Path(tempfile.mkdtemp(prefix="dep-bench-viewer-"))
    try:
        warm_up()
        codes = {"new": ROOT}
        if args.baseline_code:
            codes = {"old": Path(args.baseline_code).resolve(), "new": ROOT}
        runs: dict[str, list] = {k: [] for k in codes}
        for r in range(args.runs):
            for name, code in codes.items():    # interleaved: old and new share the load
                runs[name].append(child_run(args, work, f"{name}-{r}", code))
        summ = {name: summarize(rs, mach, args) for name, rs in runs.items()}
        for name in codes:
            if len(codes) > 1:
                print(f"=== {name} code: {codes[name]}")
            print_summary(summ[name])
        if len(codes) > 1:
            print_ratios(summ["old"], summ["new"])
        if args.json:
            Path(args.json).write_text(json.dumps(summ if len(codes) > 1 else summ["new"],
                                                  indent=1))
    finally:
        shutil.rmtree(work, ignore_errors=True)


if __name__ == "__main__":
    main()

"""The viewer's dense correspondence (issue 5): the "Compute correspondence" action equals
dep_core.correspondence.fmaps.fmap_match (and dep_core.compute_correspondence) called directly,
the views show A's pattern and its transfer to B, the per-vertex error with a ground truth, the
CSV export, and ``--map`` in the scripted mode.
"""
from __future__ import annotations

import csv
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from viewer_helpers import WAIT, load_pair

import dep_core

pytestmark = pytest.mark.gui

ROOT = Path(__file__).resolve().parent.parent


def _map(qtbot, win):
    assert win.actions_["fmap"].isEnabled()
    win.actions_["fmap"].trigger()
    qtbot.waitUntil(lambda: win.model.correspondence is not None, timeout=WAIT)
    qtbot.waitUntil(lambda: not win.map_queue.busy, timeout=WAIT)


def test_correspondence_equals_fmap_match_and_is_shown(qtbot, viewer, sphere_files, dialogs):
    from app.model import pattern, pull_back
    from dep_core.correspondence import fmaps

    assert not viewer.actions_["fmap"].isEnabled()  # nothing loaded yet
    load_pair(qtbot, viewer, sphere_files)
    _map(qtbot, viewer)
    assert not dialogs
    s = viewer.model
    ma, mb = s.meshes["A"], s.meshes["B"]
    # as `dep match --method fmap`: meshes this small take the LBO+DEP operator
    c = s.correspondence
    assert isinstance(c.correspondence, dep_core.Correspondence)
    assert c.operator == "lbo+dep" and c.kinds == ("dep",)
    tgt, dist = fmaps.fmap_match(ma, mb, s.result("A").values, s.result("B").values,
                                 distances_a=dep_core.geodesic_distances(ma),
                                 distances_b=dep_core.geodesic_distances(mb))
    # the same map as the one entry point the CLI calls
    res = dep_core.compute_correspondence(ma, mb, s.result("A").values, s.result("B").values)
    np.testing.assert_array_equal(res.target, tgt)
    np.testing.assert_array_equal(c.target, tgt)
    np.testing.assert_allclose(c.distance, dist)
    assert s.show_map and viewer.actions_["show_map"].isChecked()
    pa = pattern(ma.vertices)
    np.testing.assert_array_equal(viewer.views["A"].displayed_values(), pa)
    np.testing.assert_array_equal(viewer.views["B"].displayed_values(),
                                  pull_back(pa, tgt, mb.vertices))
    # toggling the display gives the descriptor back
    viewer.actions_["show_map"].trigger()
    assert not s.show_map
    np.testing.assert_array_equal(viewer.views["A"].displayed_values(),
                                  s.result("A").values[:, s.scale_index])


def test_map_error_with_ground_truth_and_export(qtbot, viewer, sphere_files, tmp_path, dialogs):
    from dep_core.correspondence.ground_truth import geodesic_error

    load_pair(qtbot, viewer, sphere_files)
    _map(qtbot, viewer)
    assert viewer.controller.load_ground_truth(kind="identity")
    tgt = viewer.model.correspondence.target
    n = len(tgt)
    err = geodesic_error(viewer.model.meshes["B"], tgt, np.arange(n))
    from app.model import pattern

    # A shows its source pattern; View ▸ Map error on A shows the error instead
    np.testing.assert_array_equal(viewer.views["A"].displayed_values(),
                                  pattern(viewer.model.meshes["A"].vertices))
    viewer.actions_["map_error"].trigger()
    np.testing.assert_allclose(viewer.views["A"].displayed_values(), err)
    assert f"{np.mean(err):.3g}" in viewer.info.text()         # the mean error is shown
    out = tmp_path / "map.csv"
    assert viewer.controller.export_correspondence(str(out))
    rows = list(csv.reader(out.open()))
    assert rows[0] == ["source", "target", "distance"] and len(rows) == n + 1
    np.testing.assert_array_equal([int(r[1]) for r in rows[1:]], tgt)
    ref = tmp_path / "ref.csv"
    dep_core.export_matches(str(ref), np.arange(n), tgt, viewer.model.correspondence.distance)
    assert out.read_text() == ref.read_text()
    # a new mesh drops the map
    assert viewer.open_mesh("B", sphere_files[0])
    assert viewer.model.correspondence is None and not viewer.actions_["exp_fmap"].isEnabled()
    assert not dialogs


def test_scripted_map_screenshot(tmp_path, sphere_files):
    shot = tmp_path / "map.png"
    env = dict(os.environ, DEP_CACHE_DIR=str(tmp_path / "cache"),
               XDG_CONFIG_HOME=str(tmp_path / "config"))
    r = subprocess.run([sys.executable, str(ROOT / "main.py"), *sphere_files, "--map",
                        "--screenshot", str(shot), "--exit"], cwd=ROOT, env=env,
                       capture_output=True, text=True, timeout=240)
    assert r.returncode == 0, r.stderr
    assert shot.stat().st_size > 10_000


def test_correspondence_falls_back_to_the_laplacian_when_a_mesh_needs_a_proxy(
        qtbot, monkeypatch):
    """Above the memory budget the job keeps no geodesics: operator LBO, as the CLI does."""
    from app.model import MapInputs, correspondence_job
    from app.worker import JobQueue

    v, f = dep_core.icosphere(2)
    m = dep_core.mesh_from_arrays(v, f)
    d = dep_core.wks(m, n=20, k=40)
    results = []
    queue = JobQueue()
    queue.finished.connect(lambda job, res: results.append(res))
    for budget, operator in (("64K", "lbo"), ("1G", "lbo+dep")):
        monkeypatch.setenv("DEP_MEMORY_BUDGET", budget)   # 162 vertices need ~157 KB exact
        with qtbot.waitSignal(queue.idle, timeout=WAIT):
            queue.submit(correspondence_job(MapInputs(m, m, d, d, ("wks",), ())))
        assert results[-1].correspondence.operator == operator
        np.testing.assert_array_equal(results[-1].correspondence.target, np.arange(m.n_vertices))


def test_correspondence_progress_and_cancel(qtbot, viewer, sphere_files, dialogs):
    """Cancel stops the job at its next step (no map, no dialog); the status bar's progress
    follows a job that runs to the end."""
    load_pair(qtbot, viewer, sphere_files)
    viewer.controller.compute_correspondence()
    job = viewer.map_queue.current
    assert job is not None and job.kind == "correspondence"
    assert viewer.cancel_btn.isVisibleTo(viewer) and viewer.progress.isVisibleTo(viewer)
    with qtbot.waitSignal(viewer.map_queue.cancelled, timeout=WAIT) as sig:
        viewer.cancel_btn.click()           # long before the job can have finished
    assert sig.args == [job]
    qtbot.waitUntil(lambda: not viewer.map_queue.busy, timeout=WAIT)
    assert viewer.model.correspondence is None and "cancelled" in viewer.info.text()
    assert not viewer.progress.isVisibleTo(viewer) and not dialogs
    values = []
    viewer.progress.valueChanged.connect(values.append)
    _map(qtbot, viewer)                     # and it computes again afterwards
    assert viewer.model.correspondence is not None and not dialogs
    shown = values[:-1]                     # the last one is the reset when the bar hides
    assert shown == sorted(shown) and max(shown) >= 900


def test_the_bar_goes_to_a_running_correspondence_when_descriptors_finish(
        qtbot, viewer, sphere_files, dialogs):
    """Descriptor jobs (e.g. HKS computed while a DEP map runs) ending before the map: the
    status bar's progress and Cancel stay, now the correspondence's."""
    load_pair(qtbot, viewer, sphere_files)
    viewer.controller.compute_correspondence()
    assert viewer.map_queue.busy
    from app.model.controller import Progress

    viewer._show_progress(Progress(0.5, "A · HKS", "A: heat kernel"))   # a descriptor job
    viewer.queue.idle.emit()                    # ... and has just finished
    assert viewer.progress.isVisibleTo(viewer) and viewer.cancel_btn.isVisibleTo(viewer)
    assert viewer.progress.format() == "correspondence %p%"
    qtbot.waitUntil(lambda: not viewer.map_queue.busy, timeout=WAIT)
    assert not viewer.progress.isVisibleTo(viewer) and not dialogs


def test_close_during_the_correspondence_stops_it(qtbot, viewer, sphere_files, dialogs):
    import time

    load_pair(qtbot, viewer, sphere_files)
    viewer.controller.compute_correspondence()
    job = viewer.map_queue.current
    t0 = time.perf_counter()
    viewer.close()
    assert job.done.is_set() and time.perf_counter() - t0 < 2.0
    assert not dialogs


def _slow_basis(monkeypatch, calls: list, seconds: float = 1.5):
    """dep_core.correspondence_basis that first spends ``seconds`` (checking the cancel) so a
    test can act while a follow-up runs; ``calls`` gets the mesh of each call that finished."""
    import time

    real = dep_core.correspondence_basis

    def slow(mesh, options, *, distances=None, progress=None, cancel=None):
        t0 = time.monotonic()
        while time.monotonic() - t0 < seconds:
            if cancel is not None and cancel():
                raise dep_core.Cancelled()
            if progress is not None:
                progress(0.7, "basis")
            time.sleep(0.02)
        out = real(mesh, options, distances=distances, progress=progress, cancel=cancel)
        calls.append(mesh)
        return out
    monkeypatch.setattr(dep_core, "correspondence_basis", slow)


def _follow_up_running(qtbot, viewer):
    qtbot.waitUntil(lambda: getattr(viewer.queue.current, "background", False)
                    and "for the map" in viewer.stage.text(), timeout=WAIT)
    return viewer.queue.current


def test_the_dep_result_first_then_the_follow_up_then_a_map_that_waits_for_it(
        qtbot, viewer, sphere_files, monkeypatch, dialogs):
    """Open A and B: both DEP results are on screen while the follow-ups run (the status
    bar says 'for the map'); F6 then waits for them and computes no geodesics."""
    from dep_core.core import geodesics

    made, geo = [], []
    _slow_basis(monkeypatch, made)
    real_geo = geodesics.geodesic_distances
    monkeypatch.setattr(geodesics, "geodesic_distances",
                        lambda *a, **k: geo.append(1) or real_geo(*a, **k))
    assert viewer.open_mesh("A", sphere_files[0]) and viewer.open_mesh("B", sphere_files[1])
    job = _follow_up_running(qtbot, viewer)
    m = viewer.model
    assert job.slot == "A" and m.result("A") is not None and m.result("B") is not None
    assert viewer.progress.isVisibleTo(viewer) and viewer.progress.format().startswith(
        "A · map basis")
    assert viewer.actions_["fmap"].isEnabled()
    viewer.actions_["fmap"].trigger()
    assert "once the map's basis of A and B is ready" in viewer.info.text()
    assert not viewer.actions_["fmap"].isEnabled() and not viewer.map_queue.busy
    qtbot.waitUntil(lambda: m.correspondence is not None and not viewer.map_queue.busy,
                    timeout=WAIT)
    assert [x is m.meshes[s] for x, s in zip(made, "AB")] == [True, True]
    assert len(geo) == 2 and m.correspondence.inputs.bases == (m.map_basis("A"),
                                                               m.map_basis("B"))
    res = dep_core.compute_correspondence(m.meshes["A"], m.meshes["B"], m.result("A").values,
                                          m.result("B").values)
    np.testing.assert_array_equal(m.correspondence.target, res.target)
    assert not dialogs


def test_a_new_mesh_during_the_follow_up_starts_at_once(qtbot, viewer, sphere_files,
                                                        monkeypatch, dialogs, capfd):
    """Open A -> during its follow-up open B: B's DEP starts at once (the follow-up is let go,
    not waited for), Cancel during B's follow-up stops it; the map is still right, no
    traceback, no dialog."""
    made = []
    _slow_basis(monkeypatch, made, seconds=5.0)
    assert viewer.open_mesh("A", sphere_files[0])
    follow = _follow_up_running(qtbot, viewer)
    assert viewer.open_mesh("B", sphere_files[1])
    assert viewer.queue.current.kind == "dep" and viewer.queue.current.slot == "B"
    assert follow.cancelled and viewer.progress.format().startswith("B · DEP")
    follow_b = _follow_up_running(qtbot, viewer)
    assert follow_b.slot == "B" and follow.done.is_set()
    viewer.cancel_btn.click()
    qtbot.waitUntil(lambda: not viewer.queue.busy, timeout=WAIT)
    m = viewer.model
    assert made == [] and m.map_basis("A") is None and m.map_basis("B") is None
    assert "basis was cancelled" in viewer.info.text()
    assert not viewer.progress.isVisibleTo(viewer)
    viewer.actions_["fmap"].trigger()          # computes both bases itself
    qtbot.waitUntil(lambda: m.correspondence is not None and not viewer.map_queue.busy,
                    timeout=WAIT)
    res = dep_core.compute_correspondence(m.meshes["A"], m.meshes["B"], m.result("A").values,
                                          m.result("B").values)
    np.testing.assert_array_equal(m.correspondence.target, res.target)
    assert not dialogs and "Traceback" not in capfd.readouterr().err

"""The viewer window under pytest-qt (run under xvfb-run).

Every check compares what the window shows or writes with ``dep_core`` called directly.
"""
from __future__ import annotations

import time

import numpy as np
import pytest
from PySide6.QtCore import QPoint, Qt, QTimer  # noqa: E402
from viewer_helpers import WAIT, load_pair, wait_idle

import dep_core  # noqa: E402

pytestmark = pytest.mark.gui

def reference(mesh, kind="dep"):
    return dep_core.compute_descriptor(mesh, dep_core.DescriptorSpec(kind=kind)).values


def click_vertex(qtbot, view, index):
    """A real mouse click where the renderer projects vertex ``index``."""
    x, y = view.world_to_display(view.mesh.vertices[index])
    widget = view.plotter.interactor
    ratio = widget.devicePixelRatioF()
    pos = QPoint(round(x / ratio), round(widget.height() - y / ratio))
    qtbot.mouseClick(widget, Qt.LeftButton, pos=pos)


def front_vertex(view):
    """A vertex facing the camera near the middle of the view (certainly visible)."""
    cam = np.array(view.plotter.camera.position)
    return int(np.argmin(np.linalg.norm(view.mesh.vertices - cam, axis=1)))


def test_load_and_compute_match_dep_core(qtbot, viewer, sphere_files, dialogs):
    load_pair(qtbot, viewer, sphere_files)
    s = viewer.model
    assert not dialogs
    for slot in "AB":
        mesh = dep_core.load_mesh(sphere_files["AB".index(slot)])
        res = s.result(slot)
        assert res is not None and res.columns == dep_core.DescriptorSpec().column_names()
        np.testing.assert_allclose(res.values, reference(mesh), rtol=1e-9, atol=0)
        shown = viewer.views[slot].displayed_values()
        np.testing.assert_array_equal(shown, res.values[:, s.scale_index])
    assert "sphere_a.off" in viewer.windowTitle() and "sphere_b.off" in viewer.windowTitle()
    assert "642 vertices" in viewer.views["A"].title.text()


def test_slider_steps_the_scale_with_arrow_keys(qtbot, viewer, sphere_files):
    load_pair(qtbot, viewer, sphere_files)
    s = viewer.model
    viewer.slider.setFocus()
    assert s.scale_index == 0 and viewer.scale_label.text() == "δ = 0.01"
    qtbot.keyClick(viewer.slider, Qt.Key_Right)
    qtbot.keyClick(viewer.slider, Qt.Key_Right)
    assert s.scale_index == 2
    assert viewer.scale_label.text() == f"δ = {dep_core.PAPER_SCALES[2]:g}"
    for slot in "AB":
        np.testing.assert_array_equal(viewer.views[slot].displayed_values(),
                                      s.result(slot).values[:, 2])
    viewer.slider.setValue(15)
    assert s.scale_index == 15 and viewer.scale_label.text() == "δ = 1"


def test_mouse_click_picks_vertex_and_shows_dissimilarity(qtbot, viewer, sphere_files):
    load_pair(qtbot, viewer, sphere_files)
    view_a, view_b = viewer.views["A"], viewer.views["B"]
    target = front_vertex(view_a)
    with qtbot.waitSignal(view_a.vertexPicked, timeout=5000) as sig:
        click_vertex(qtbot, view_a, target)
    assert sig.args == [target]
    assert viewer.model.pick == ("A", target)
    da, db = viewer.model.result("A").values, viewer.model.result("B").values
    expect = dep_core.dissimilarity(da[target], db)  # DEP is compared raw (docs/SPEC.md §3)
    np.testing.assert_allclose(view_b.displayed_values(), expect, rtol=1e-12, atol=1e-15)
    # the picked mesh keeps its score map; the best match is the argmin, marked on B
    np.testing.assert_array_equal(view_a.displayed_values(), da[:, 0])
    best = viewer.model.best_match()
    assert best[:2] == ("B", int(np.argmin(expect)))
    assert "best" in view_b.plotter.actors and "pick" in view_a.plotter.actors
    assert f"A:{target}" in viewer.info.text()
    # a drag is a rotation, not a pick
    widget = view_b.plotter.interactor
    qtbot.mousePress(widget, Qt.LeftButton, pos=QPoint(300, 300))
    qtbot.mouseMove(widget, QPoint(360, 330))
    qtbot.mouseRelease(widget, Qt.LeftButton, pos=QPoint(360, 330))
    assert viewer.model.pick == ("A", target)


def test_hks_dissimilarity_is_zscored(qtbot, viewer, sphere_files):
    load_pair(qtbot, viewer, sphere_files)
    viewer.kind_box.setCurrentIndex(1)  # HKS
    assert viewer.model.kind == "hks"
    wait_idle(qtbot, viewer)
    s = viewer.model
    ha, hb = s.result("A", "hks").values, s.result("B", "hks").values
    assert ha.shape == (642, 100)
    s.set_pick("B", 7)
    na, nb = dep_core.normalize_descriptors(ha, hb, method="zscore")
    np.testing.assert_allclose(viewer.views["A"].displayed_values(),
                               dep_core.dissimilarity(nb[7], na), rtol=1e-12)


def test_ground_truth_marks_true_match_and_error(qtbot, viewer, sphere_files):
    load_pair(qtbot, viewer, sphere_files)
    assert viewer.controller.load_ground_truth(kind="identity")
    s = viewer.model
    s.set_pick("A", 5)
    assert s.true_match() == ("B", 5)
    assert "truth" in viewer.views["B"].plotter.actors
    from dep_core.correspondence.ground_truth import geodesic_error

    best = s.best_match()
    err = geodesic_error(s.meshes["B"], [best[1]], [5])[0]
    assert s.match_error() == pytest.approx(err)
    assert "geodesic error" in viewer.info.text()


def test_csv_exports_equal_dep_core(qtbot, viewer, sphere_files, tmp_path, dialogs):
    load_pair(qtbot, viewer, sphere_files)
    s = viewer.model
    out = tmp_path / "viewer_a.csv"
    assert viewer.controller.export_descriptors("A", str(out))
    ref = tmp_path / "ref_a.csv"
    dep_core.export_descriptors(str(ref), s.meshes["A"], dep_core.compute_descriptor(
        s.meshes["A"], dep_core.DescriptorSpec()))
    assert out.read_text() == ref.read_text()
    s.set_pick("A", 3)
    dis = tmp_path / "dis.csv"
    assert viewer.controller.export_dissimilarity(str(dis))
    rows = np.loadtxt(dis, delimiter=",", skiprows=1)
    np.testing.assert_allclose(rows[:, 4], s.dissimilarity_map("B"), rtol=1e-15)
    nn = tmp_path / "nn.csv"
    assert viewer.controller.export_matches(str(nn))
    m = np.loadtxt(nn, delimiter=",", skiprows=1)
    idx, _dist = dep_core.nearest_neighbours(s.result("A").values, s.result("B").values)
    np.testing.assert_array_equal(m[:, 1].astype(int), idx)
    assert not dialogs
    # a failed export says so and leaves nothing behind
    bad = tmp_path / "no_such_dir" / "x.csv"
    assert not viewer.controller.export_descriptors("B", str(bad))
    assert dialogs and dialogs[-1][0] == "critical" and "no_such_dir" in dialogs[-1][2]
    assert not bad.parent.exists() or not any(bad.parent.iterdir())


def test_bad_file_shows_dialog_and_app_keeps_working(qtbot, viewer, sphere_files, tmp_path,
                                                     dialogs):
    bad = tmp_path / "broken.off"
    bad.write_text("OFF\n3 1 0\n0 0 0\n1 0\n")
    assert not viewer.open_mesh("A", str(bad))
    assert len(dialogs) == 1 and "broken.off" in dialogs[0][2]
    assert viewer.model.meshes["A"] is None
    assert viewer.open_mesh("B", sphere_files[1])
    wait_idle(qtbot, viewer)
    assert viewer.model.result("B") is not None


def test_worker_exception_becomes_dialog(qtbot, viewer, sphere_pair, dialogs, monkeypatch):
    def boom(*_a, **_k):
        raise RuntimeError("solver exploded")

    monkeypatch.setattr(dep_core, "compute_descriptor", boom)
    viewer.controller.set_mesh("A", sphere_pair[0])
    wait_idle(qtbot, viewer)
    assert dialogs and "solver exploded" in dialogs[-1][2]
    assert viewer.model.result("A") is None


def _slow_params(viewer, q=400):
    from app.model import Parameters

    viewer.model.set_parameters(Parameters(num_scales=q))


def test_cancel_stops_the_computation(qtbot, viewer, sphere_pair, dialogs):
    _slow_params(viewer)
    viewer.controller.set_mesh("A", sphere_pair[0])
    qtbot.waitUntil(lambda: viewer.cancel_btn.isVisible(), timeout=WAIT)
    qtbot.waitUntil(lambda: viewer.progress.value() > 0, timeout=WAIT)
    qtbot.mouseClick(viewer.cancel_btn, Qt.LeftButton)
    wait_idle(qtbot, viewer, 10_000)
    assert viewer.model.result("A") is None
    assert not dialogs
    assert not viewer.progress.isVisible()
    # F5 computes again
    viewer.model.set_parameters(type(viewer.model.params)())
    viewer.controller.compute_missing()
    wait_idle(qtbot, viewer)
    assert viewer.model.result("A") is not None


def test_new_mesh_during_computation_replaces_the_job(qtbot, viewer, sphere_pair, dialogs,
                                                      shapes):
    _slow_params(viewer, 200)
    viewer.controller.set_mesh("A", sphere_pair[0])
    qtbot.waitUntil(lambda: viewer.progress.value() > 0, timeout=WAIT)
    from dep_core.core.mesh import mesh_from_arrays

    v, f = shapes.icosphere(2)
    small = mesh_from_arrays(v, f, name="small")
    viewer.controller.set_mesh("A", small)
    wait_idle(qtbot, viewer)
    res = viewer.model.result("A")
    assert res is not None and res.values.shape == (162, 200)
    assert not dialogs


def test_columns_arrive_scale_by_scale(qtbot, viewer, sphere_pair):
    seen = []
    viewer.queue.column.connect(lambda job, q, v: seen.append(q))
    viewer.controller.set_mesh("A", sphere_pair[0])
    wait_idle(qtbot, viewer)
    assert sorted(seen) == list(range(16))


def test_close_during_computation_returns_at_once(qtbot, viewer, sphere_pair):
    _slow_params(viewer)
    viewer.controller.set_mesh("A", sphere_pair[0])
    qtbot.waitUntil(lambda: viewer.progress.value() > 0, timeout=WAIT)
    t0 = time.perf_counter()
    viewer.close()
    assert time.perf_counter() - t0 < 0.5
    assert viewer.queue.wait(10.0)


def test_gui_stays_responsive_while_computing(qtbot, viewer, shapes):
    """A 10 ms timer never sees a gap over 1 s while a ~3000-vertex mesh computes."""
    from dep_core.core.mesh import mesh_from_arrays

    icosphere, deformed = shapes.icosphere, shapes.deformed
    v, f = icosphere(2)  # warm up (JIT caches, imports) outside the measurement
    dep_core.compute_descriptor(mesh_from_arrays(v, f), dep_core.DescriptorSpec())
    v, f = icosphere(4)  # 2562 vertices
    mesh = mesh_from_arrays(deformed(v) * 1.0, f, name="big")
    assert mesh.n_vertices >= 2500
    ticks = []
    timer = QTimer()
    timer.timeout.connect(lambda: ticks.append(time.perf_counter()))
    timer.start(10)
    viewer.controller.set_mesh("A", mesh)
    wait_idle(qtbot, viewer, 120_000)
    timer.stop()
    assert viewer.model.result("A") is not None
    gaps = np.diff(ticks)
    assert len(ticks) > 10
    print(f"largest event-loop gap: {gaps.max() * 1000:.0f} ms over {ticks[-1] - ticks[0]:.1f} s")
    assert gaps.max() < 1.0, f"the GUI froze for {gaps.max():.2f} s"


def test_screenshot_has_window_size_and_shows_the_views(qtbot, viewer, sphere_files, tmp_path,
                                                        dialogs):
    load_pair(qtbot, viewer, sphere_files)
    path = tmp_path / "shot.png"
    assert viewer.save_screenshot(str(path))
    assert not dialogs and not list(tmp_path.glob(".shot.png*"))  # atomic: no temporary left
    bad = tmp_path / "no_such_dir" / "shot.png"
    assert not viewer.save_screenshot(str(bad))
    assert dialogs[-1][:2] == ("critical", "Screenshot failed") and "does not exist" in \
        dialogs[-1][2] and str(bad) in dialogs[-1][2]
    from PySide6.QtGui import QImage

    img = QImage(str(path))
    assert (img.width(), img.height()) == (viewer.width(), viewer.height())
    view = viewer.views["A"].plotter.interactor
    c = view.mapTo(viewer, view.rect().center())
    # the GL content is painted in: the centre of view A is the coloured mesh, not grey UI
    col = img.pixelColor(c.x(), c.y())
    assert (col.red(), col.green(), col.blue()) != (239, 239, 239)


def test_no_arguments_opens_the_demo_with_ground_truth(qtbot, viewer, dialogs):
    from app.script import DEMO_PAIR

    if not all(p.is_file() for p in DEMO_PAIR):
        pytest.skip("resources/demo_*.ply not generated")
    assert viewer.open_demo()
    wait_idle(qtbot, viewer, 120_000)
    s = viewer.model
    assert s.ground_truth is not None and s.pick is not None and s.pick[0] == "A"
    assert s.true_match() == ("B", s.pick[1])   # identity ground truth
    assert s.match_error() is not None and "geodesic error" in viewer.info.text()
    assert not dialogs


def test_drop_linked_cameras_parameters_and_polyscope_failure(qtbot, viewer, sphere_files,
                                                              dialogs, monkeypatch):
    from PySide6.QtCore import QMimeData, QPointF, QUrl
    from PySide6.QtGui import QDropEvent

    mime = QMimeData()
    mime.setUrls([QUrl.fromLocalFile(p) for p in sphere_files])
    ev = QDropEvent(QPointF(10, 10), Qt.CopyAction, mime, Qt.LeftButton, Qt.NoModifier)
    viewer.dropEvent(ev)
    wait_idle(qtbot, viewer)
    assert viewer.model.paths["B"] == sphere_files[1]
    # linked cameras: a real drag in A turns B the same way, each shape kept framed (its
    # own camera: shapes of different sizes are not cropped), and back
    viewer.set_linked_cameras(True)
    va, vb = viewer.views["A"], viewer.views["B"]
    widget = va.plotter.interactor
    c = widget.rect().center()
    d0 = va.current_camera().direction
    qtbot.mousePress(widget, Qt.LeftButton, pos=c)
    for dx in range(10, 130, 10):
        qtbot.mouseMove(widget, QPoint(c.x() + dx, c.y() + dx // 3))
    qtbot.mouseRelease(widget, Qt.LeftButton, pos=QPoint(c.x() + 120, c.y() + 40))
    da, db = va.current_camera().direction, vb.current_camera().direction
    assert not np.allclose(da, d0, atol=0.05)                   # A was turned
    np.testing.assert_allclose(db, da, atol=1e-6)               # B followed
    assert va.plotter.renderer.GetActiveCamera() is not vb.plotter.renderer.GetActiveCamera()
    viewer.set_linked_cameras(False)
    qtbot.mousePress(widget, Qt.LeftButton, pos=c)
    for dx in range(10, 90, 10):
        qtbot.mouseMove(widget, QPoint(c.x() - dx, c.y()))
    qtbot.mouseRelease(widget, Qt.LeftButton, pos=QPoint(c.x() - 80, c.y()))
    assert not np.allclose(vb.current_camera().direction, va.current_camera().direction,
                           atol=1e-3)
    # parameters: new scales drop the DEP results and recompute them
    from app.model import Parameters

    viewer.apply_parameters(Parameters(num_scales=4))
    wait_idle(qtbot, viewer)
    assert viewer.model.result("A").columns == ["dep_0.25", "dep_0.5", "dep_0.75", "dep_1"]
    assert viewer.slider.maximum() == 3
    # the polyscope inspector failing to start is a dialog, not a crash
    import app.polyscope_payload as pv_mod

    def broken(*_a, **_k):
        raise RuntimeError("no GL")

    monkeypatch.setattr(pv_mod, "launch_inspector", broken)
    viewer.inspect_in_polyscope()
    assert dialogs and "no GL" in dialogs[-1][2]


def test_parameters_persist_in_qsettings(qtbot, private_user_dirs):
    from app import panels
    from app.model import Parameters

    ini, _cache = private_user_dirs
    assert panels.settings().fileName() == str(ini)   # the suite's file, never the user's
    p = Parameters(scales=(0.05, 0.5, 1.0), c=0.2, geodesic="heat", normalization="zscore")
    panels.save_parameters(p)
    assert panels.load_parameters() == p
    assert "heat" in ini.read_text()
    dlg = panels.ParametersDialog(p)
    assert dlg.parameters() == p


def test_the_suite_never_touches_the_users_settings_or_cache(qtbot, private_user_dirs,
                                                              sphere_pair):
    """A window that reads and writes settings and the default cache, as a user's does: every
    write lands in the test's temporary files, the user's files are as they were."""
    import conftest

    from app import panels
    from app.model import Parameters
    from app.window import MainWindow

    ini, cache = private_user_dirs
    win = MainWindow(use_settings=True, interactive=False)   # cache="default"
    qtbot.addWidget(win)
    assert win.cache is not None and str(win.cache.directory) == str(cache)
    win.apply_parameters(Parameters(num_scales=3))
    win.controller.set_mesh("A", sphere_pair[0], "/tmp/sphere_a.off")
    qtbot.waitUntil(lambda: not win.queue.busy, timeout=WAIT)
    win._add_recent("/tmp/sphere_a.off")
    assert panels.load_parameters() == Parameters(num_scales=3)
    assert ini.is_file() and any(cache.rglob("*"))
    win.queue.shutdown()
    win.queue.wait(10.0)
    win.close()
    for key, where in conftest.HOME_LOCATIONS.items():   # the defaults, in the suite's HOME
        assert conftest._snapshot(where) == conftest.HOME_SNAPSHOT[key], where
        assert not str(where).startswith(str(ini.parent))


def test_inspect_in_polyscope_passes_a_valid_payload(qtbot, viewer, sphere_files, monkeypatch):
    import app.polyscope_payload as pv_mod

    load_pair(qtbot, viewer, sphere_files)
    viewer.model.set_pick("B", 11)
    calls = []

    def record(*args, **kwargs):
        calls.append(pv_mod.build_payload(*args, pick_side=kwargs.pop("pick_side", "A"),
                                          **kwargs))
        return object()

    monkeypatch.setattr(pv_mod, "launch_inspector", record)
    viewer.inspect_in_polyscope()
    assert len(calls) == 1
    p = calls[0]
    np.testing.assert_allclose(p["dissimilarity"], viewer.model.dissimilarity_map("A"))
    assert int(p["picked"]) == 11 and str(p["pick_side"]) == "B"
    assert p["desc_a"].shape == (642, 16) and p["matches"].shape == (642,)

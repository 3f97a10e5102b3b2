"""The viewer meets real habits (issue 11): camera and up axis, drops on a view, parameters,
colour range, landmarks, sessions, figures, the correspondence view, rendering, help, the
smaller points and coalesced δ steps — under pytest-qt with real events where they matter."""
from __future__ import annotations

import csv
import json
import os
import subprocess
import sys
from pathlib import Path

import meshgen
import numpy as np
import pytest
from PySide6.QtCore import QEvent, QMimeData, QPointF, Qt, QUrl
from PySide6.QtGui import QDropEvent, QKeyEvent
from PySide6.QtTest import QTest
from PySide6.QtWidgets import QApplication
from viewer_helpers import load_pair, wait_idle

import dep_core
from app.model import ColourSettings, Parameters

pytestmark = pytest.mark.gui

ROOT = Path(__file__).resolve().parent.parent


def activate(qtbot, win):
    """Keyboard shortcuts reach only the active window."""
    win.activateWindow()
    qtbot.waitUntil(lambda: QApplication.activeWindow() is win, timeout=5000)
    win.slider.setFocus()


def drop(widget, paths, pos=None):
    """A real drop event delivered to ``widget`` (as Qt delivers it under the cursor)."""
    mime = QMimeData()
    mime.setUrls([QUrl.fromLocalFile(str(p)) for p in paths])
    pos = QPointF(widget.rect().center()) if pos is None else pos
    enter = QDropEvent(pos, Qt.CopyAction, mime, Qt.LeftButton, Qt.NoModifier, QEvent.DragEnter)
    QApplication.sendEvent(widget, enter)
    ev = QDropEvent(pos, Qt.CopyAction, mime, Qt.LeftButton, Qt.NoModifier)
    QApplication.sendEvent(widget, ev)
    return ev


# ------------------------------------------------------------------------------------ camera
def test_up_axis_guess_menu_and_scripted_up(qtbot, viewer, tmp_path):
    """A generated quadruped (z up, body along y) stands upright; View ▸ Up axis overrides."""
    V, F = meshgen.quadruped()
    q = meshgen.write_off(tmp_path / "quadruped.off", V, F)
    H, G = meshgen.human()
    h = meshgen.write_off(tmp_path / "human.off", H, G)
    viewer.controller.compute_missing = lambda: None        # the camera needs no descriptors
    assert viewer.open_mesh("A", q) and viewer.open_mesh("B", h)
    va, vb = viewer.views["A"], viewer.views["B"]
    # the up axis upward on screen (the view is raised a little: its view-up leans back)
    assert np.dot(va.plotter.camera.GetViewUp(), [0, 0, 1]) > 0.9
    assert np.dot(vb.plotter.camera.GetViewUp(), [0, 1, 0]) > 0.9
    assert viewer.model.up_axis("A") == "+z" and viewer.model.up_axis("B") == "+y"
    act = next(a for a in viewer.up_group.actions() if a.data() == "+x")
    act.trigger()
    assert viewer.model.up == "+x"
    for v in (va, vb):
        assert np.dot(v.plotter.camera.GetViewUp(), [1, 0, 0]) > 0.9
    # both views from one direction when they share the up axis
    np.testing.assert_allclose(va.current_camera().direction, vb.current_camera().direction,
                               atol=1e-9)
    # every vertex inside both views (shapes of different sizes, nothing cropped)
    for v in (va, vb):
        w, hgt = v.plotter.interactor.width(), v.plotter.interactor.height()
        ratio = v.plotter.interactor.devicePixelRatioF()
        xy = np.array([v.world_to_display(p) for p in v.mesh.vertices[::7]])
        assert (xy[:, 0] >= 0).all() and (xy[:, 0] <= w * ratio).all()
        assert (xy[:, 1] >= 0).all() and (xy[:, 1] <= hgt * ratio).all()


def test_look_at_keys_and_occlusion_cue(qtbot, viewer, sphere_files):
    load_pair(qtbot, viewer, sphere_files)
    va = viewer.views["A"]
    eye = np.array(va.plotter.camera.GetPosition())
    back = int(np.argmax(np.linalg.norm(va.mesh.vertices - eye, axis=1)))  # the far side
    viewer.model.set_pick("A", back)
    assert "pick" in va.hidden and va.cue.GetVisibility()
    assert "hidden" in viewer.info.text()
    activate(qtbot, viewer)
    qtbot.keyClick(viewer.slider, Qt.Key_P)                      # the shortcut
    assert "pick" not in va.hidden and not va.cue.GetVisibility()
    # the best match: B turned to it with the key B; the button does the same
    best = viewer.model.best_match()
    vb = viewer.views["B"]
    qtbot.keyClick(viewer.slider, Qt.Key_B)
    assert "best" not in vb.hidden
    qtbot.mouseClick(viewer.look_btns["pick"], Qt.LeftButton)
    assert viewer.model.best_match() == best
    assert not viewer.look_btns["truth"].isEnabled()             # no ground truth yet
    assert not viewer.look_at("truth") and "ground truth" in viewer.info.text()


def test_turn_to_pick_shows_pick_and_best_match(qtbot, viewer, sphere_files):
    load_pair(qtbot, viewer, sphere_files)
    for slot in "AB":   # the pick and its best match start on the far sides
        v = viewer.views[slot]
        v.apply_camera(type(v.current_camera())(
            tuple(-np.array(v.current_camera().position)), (0.0, 0.0, 0.0), (0.0, 1.0, 0.0)))
    va = viewer.views["A"]
    eye = np.array(va.plotter.camera.GetPosition())
    back = int(np.argmax(np.linalg.norm(va.mesh.vertices - eye, axis=1)))
    viewer.model.set_pick("A", back)
    viewer.turn_to_pick()
    assert viewer.views["A"].hidden == [] and viewer.views["B"].hidden == []


# ------------------------------------------------------------------------------------ drops
def test_a_file_dropped_on_a_view_loads_into_it(qtbot, viewer, sphere_files, tmp_path):
    vb = viewer.views["B"]
    ev = drop(vb.plotter.interactor, [sphere_files[0]])          # on B's 3D widget
    assert ev.isAccepted()
    assert viewer.model.paths["B"] == sphere_files[0] and viewer.model.meshes["A"] is None
    drop(viewer.views["A"].title, [sphere_files[1]])             # on A's title line
    assert viewer.model.paths["A"] == sphere_files[1]
    wait_idle(qtbot, viewer)
    bad = tmp_path / "bad.off"
    bad.write_text("OFF\n1 1 0\n")
    drop(vb.plotter.interactor, [bad])
    assert viewer.model.paths["B"] == sphere_files[0]            # a bad file changes nothing


# ------------------------------------------------------------------------------------ parameters
def test_non_default_parameters_are_shown_and_reset(qtbot, viewer, sphere_files, dialogs):
    load_pair(qtbot, viewer, sphere_files)
    assert not viewer.params_note.isVisible() and "non-default" not in viewer.windowTitle()
    viewer.controller.compute_correspondence() and viewer.controller.wait_idle()
    assert viewer.model.show_map
    viewer.apply_parameters(Parameters(num_scales=3, c=0.2))
    assert viewer.model.correspondence is None and not viewer.model.show_map   # not stale
    assert not viewer.actions_["show_map"].isChecked()
    assert viewer.params_note.isVisible() and "c = 0.2" in viewer.params_note.text()
    assert "δ = k/3" in viewer.params_note.text() and "non-default" in viewer.windowTitle()
    wait_idle(qtbot, viewer)
    qtbot.mouseClick(viewer.params_reset, Qt.LeftButton)
    assert viewer.model.params == Parameters() and not viewer.params_note.isVisible()
    wait_idle(qtbot, viewer)
    assert viewer.model.result("A").columns == dep_core.DescriptorSpec().column_names()


def test_a_dialog_that_rejects_a_value_stays_open(qtbot, viewer):
    from app import panels

    dlg = panels.ParametersDialog(Parameters(), viewer)
    qtbot.addWidget(dlg)
    dlg.show()
    dlg.mode.setCurrentIndex(2)
    dlg.custom.setText("0.1, 2, oops")
    dlg.accept()
    assert dlg.isVisible() and dlg.result() == 0
    assert dlg.custom.text() == "0.1, 2, oops" and "0.1, 2, oops" in dlg.error.text()
    dlg.custom.setText("0.1, 1.5")
    dlg.accept()
    assert dlg.isVisible() and "1.5" in dlg.last_error          # δ outside (0, 1]
    dlg.custom.setText("0.1, 0.5")
    dlg.accept()
    assert not dlg.isVisible() and dlg.value.scales == (0.1, 0.5)


# ------------------------------------------------------------------------------------ colour
def test_colour_range_clip_manual_log_lock(qtbot, viewer, sphere_files):
    from app.dialogs import ColourDialog

    load_pair(qtbot, viewer, sphere_files)
    m = viewer.model
    col = m.values("A")[:, 0]
    both = np.concatenate([m.values("A")[:, 0], m.values("B")[:, 0]])
    lo, hi = np.percentile(both, [1, 99])
    assert viewer.views["A"].actor.mapper.scalar_range == pytest.approx((lo, hi))
    viewer.clip_box.setCurrentIndex(1)
    viewer.clip_box.activated.emit(1)                         # Min–max
    assert viewer.views["A"].actor.mapper.scalar_range == pytest.approx((both.min(),
                                                                         both.max()))
    dlg = ColourDialog(m.colour, viewer)
    qtbot.addWidget(dlg)
    dlg.show()
    dlg.mode.setCurrentIndex(2)
    dlg.vmin.setText("2")
    dlg.vmax.setText("one")
    dlg.accept()
    assert dlg.isVisible() and "'one' is not a number" in dlg.error.text()
    dlg.vmax.setText("1")
    dlg.accept()
    assert dlg.isVisible() and "above the minimum" in dlg.error.text()
    dlg.vmin.setText(f"{col.min():.6g}")
    dlg.vmax.setText(f"{col.max():.6g}")
    dlg.log.setChecked(True)
    dlg.accept()
    assert not dlg.isVisible()
    m.set_colour(dlg.value)
    assert viewer.views["A"]._log and viewer.log_box.isChecked()
    # lock over δ: the range is the same at every scale
    m.set_colour(ColourSettings(lock=True))
    ranges = set()
    for k in range(0, 16, 5):
        m.set_scale_index(k)
        ranges.add(viewer.views["B"].actor.mapper.scalar_range)
    assert len(ranges) == 1
    m.set_colour(ColourSettings())
    ranges = {None}
    for k in (0, 15):
        m.set_scale_index(k)
        ranges.add(viewer.views["B"].actor.mapper.scalar_range)
    assert len(ranges) == 3                                    # unlocked it follows δ
    from app.model.colour import tick_format

    lo, hi = viewer.views["A"].actor.mapper.scalar_range     # labels as fine as the range
    assert viewer.views["A"].bar.GetLabelFormat() == tick_format(lo, hi)


def test_no_colour_bar_on_an_uncomputed_mesh(qtbot, viewer, sphere_pair):
    viewer.controller.set_mesh("A", sphere_pair[0])      # computing: every column NaN for now
    v = viewer.views["A"]
    assert np.isnan(v.displayed_values()).all() and not v.bar.GetVisibility()
    wait_idle(qtbot, viewer)
    assert v.bar.GetVisibility()


# ------------------------------------------------------------------------------------ landmarks
def test_landmarks_list_matches_errors_and_csv(qtbot, viewer, sphere_files, tmp_path, dialogs):
    load_pair(qtbot, viewer, sphere_files)
    assert viewer.controller.load_ground_truth(kind="identity")
    m = viewer.model
    activate(qtbot, viewer)
    for i in (3, 40, 200):
        m.set_pick("A", i)
        qtbot.keyClick(viewer.slider, Qt.Key_L)
    m.set_pick("B", 7)
    assert viewer.add_landmark()
    assert m.landmarks == [("A", 3), ("A", 40), ("A", 200), ("B", 7)]
    table = viewer.landmark_panel.table
    assert table.rowCount() == 4
    row = m.landmark_rows()[1]
    d = dep_core.dissimilarity(m.result("A").values[40], m.result("B").values)
    assert row["best"][:2] == ("B", int(np.argmin(d))) and row["truth"] == ("B", 40)
    err = dep_core.geodesic_error(m.meshes["B"], [row["best"][1]], [40])[0]
    assert row["error"] == pytest.approx(err)
    assert table.item(1, 5).text() == f"{err:.4f}"
    table.selectRow(2)                                        # a row picks its landmark
    assert m.pick == ("A", 200)
    assert viewer.views["A"].landmark_points()[0][0].n_points == 3
    path = tmp_path / "lm.csv"
    assert viewer.controller.save_landmarks(str(path))
    assert list(csv.reader(path.open())) == [["slot", "vertex"], ["A", "3"], ["A", "40"],
                                             ["A", "200"], ["B", "7"]]
    m.clear_landmarks()
    assert viewer.controller.load_landmarks(str(path)) and m.landmarks[-1] == ("B", 7)
    bad = tmp_path / "bad.csv"
    bad.write_text("slot,vertex\nA,1\nB,99999\n")
    assert not viewer.controller.load_landmarks(str(bad))
    assert dialogs[-1][1] == "Cannot load landmarks" and "line 3" in dialogs[-1][2] and \
        "642 vertices" in dialogs[-1][2]
    assert len(m.landmarks) == 4                               # nothing lost
    assert viewer.go_to_vertex("B", 12, landmark=True) and m.pick == ("B", 12)
    assert not viewer.go_to_vertex("B", 5000)


# ------------------------------------------------------------------------------------ sessions
def test_a_session_restores_the_same_picture(qtbot, viewer, sphere_files, tmp_path, dialogs):
    from app.window import MainWindow

    load_pair(qtbot, viewer, sphere_files)
    m = viewer.model
    assert viewer.controller.load_ground_truth(kind="identity")
    m.set_scale_index(6)
    m.set_pick("B", 9)
    m.add_landmark("A", 4)
    m.set_colormap("inferno")
    m.set_colour(ColourSettings(mode="percentile", low_pct=5, high_pct=95, lock=True))
    viewer.set_rendering(style="surface with edges")
    viewer.look_at("best")
    path = tmp_path / "s.json"
    assert viewer.save_session(str(path))
    data = json.loads(path.read_text())
    assert data["format"] == "dep-viewer-session" and data["pick"] == ["B", 9]
    other = MainWindow(use_settings=False, interactive=True, cache=None)
    qtbot.addWidget(other)
    other.show()
    qtbot.waitExposed(other)
    try:
        assert other.open_session(str(path))
        wait_idle(qtbot, other)
        o = other.model
        assert (o.scale_index, o.pick, o.landmarks, o.colormap, o.colour) == \
            (6, ("B", 9), [("A", 4)], "inferno", m.colour)
        assert o.ground_truth is not None and other.views["A"].style == "surface with edges"
        for slot in "AB":
            np.testing.assert_array_equal(other.views[slot].displayed_values(),
                                          viewer.views[slot].displayed_values())
            np.testing.assert_allclose(other.views[slot].plotter.camera.GetPosition(),
                                       viewer.views[slot].plotter.camera.GetPosition())
        # bad sessions: one dialog each, nothing changes
        before = (o.pick, o.landmarks, o.paths["A"])
        for text, needle in (("{", "not JSON"), ('{"format": "x"}', "not a DEP Viewer session"),
                             (path.read_text().replace('"B",\n  9', '"B",\n  99999'),
                              "vertex B:99999")):
            bad = tmp_path / "bad.json"
            bad.write_text(text)
            assert not other.open_session(str(bad))
            assert dialogs[-1][1] == "Cannot open session" and needle in dialogs[-1][2]
            assert (o.pick, o.landmarks, o.paths["A"]) == before
    finally:
        other.queue.shutdown()
        other.queue.wait(10.0)
        other.close()


# ------------------------------------------------------------------------------------ figures
def test_figures_view_png_sweep_and_plot(qtbot, viewer, sphere_files, tmp_path):
    from PIL import Image

    load_pair(qtbot, viewer, sphere_files)
    viewer.model.set_pick("A", 5)
    png = tmp_path / "a.png"
    assert viewer.export_view("A", str(png), size=(640, 400), transparent=True)
    img = Image.open(png)
    assert img.size == (640, 400) and img.mode == "RGBA"
    alpha = np.asarray(img)[..., 3]
    assert alpha[0, 0] == 0 and alpha.max() == 255            # background see-through, mesh not
    gif = tmp_path / "sweep.gif"
    assert viewer.export_sweep(str(gif), size=(200, 150), fps=5)
    frames = Image.open(gif)
    assert frames.n_frames == 16 and frames.size == (400, 150)
    assert viewer.model.scale_index == 0
    for ext in ("png", "svg"):
        out = tmp_path / f"plot.{ext}"
        assert viewer.export_plot(str(out)) and out.stat().st_size > 1000
    assert not viewer.export_plot(str(tmp_path / "plot.jpg"))


def test_a_mp4_sweep(qtbot, viewer, sphere_files, tmp_path):
    pytest.importorskip("imageio_ffmpeg")
    load_pair(qtbot, viewer, sphere_files)
    mp4 = tmp_path / "sweep.mp4"
    assert viewer.export_sweep(str(mp4), size=(160, 120), fps=4)
    assert mp4.read_bytes()[4:8] == b"ftyp"


# ------------------------------------------------------------------------------------ map, rendering, help
def test_matched_pairs_rendering_and_help(qtbot, viewer, sphere_files):
    import dep_core as dc

    load_pair(qtbot, viewer, sphere_files)
    win = viewer.show_matched_pairs(n_lines=25)
    qtbot.addWidget(win)
    assert win.lines.n_cells == 25
    tgt = viewer.model.matches()[1]
    np.testing.assert_allclose(win.lines.points[25:] - win.lines.points[25:].mean(0) + 0,
                               win.lines.points[25:] - win.lines.points[25:].mean(0))
    assert (np.asarray(win.lines.points[:25]) == viewer.model.meshes["A"].vertices[
        win.sample]).all() and len(tgt) == 642
    win.close()
    prop = viewer.views["A"].actor.GetProperty()
    activate(qtbot, viewer)
    qtbot.keyClick(viewer.slider, Qt.Key_W)
    assert viewer.views["A"].style == "surface with edges" and prop.GetEdgeVisibility()
    qtbot.keyClick(viewer.slider, Qt.Key_W)
    assert prop.GetRepresentation() == 1                       # wireframe
    viewer.actions_["flat"].trigger()
    assert prop.GetInterpolation() == 0                        # flat
    viewer.show_about()
    assert dc.__version__ in viewer.last_message[1] and "Melzi" in viewer.last_message[1]
    viewer.show_shortcuts()
    assert "look at" in viewer.last_message[1]
    titles = [a.text() for a in viewer.menuBar().actions()]
    assert "&Help" in titles
    # tooltips say what a control does, not its label
    for w in (viewer.kind_box, viewer.slider, viewer.range_box, viewer.clip_box,
              viewer.lock_box, viewer.self_box, viewer.clear_btn):
        tip = w.toolTip()
        assert len(tip) > 25 and tip.lower() != getattr(w, "text", lambda: "")().lower()


# ------------------------------------------------------------------------------------ smaller points
def test_status_line_forgets_a_cleared_pick_and_an_old_error(qtbot, viewer, sphere_files,
                                                             tmp_path, dialogs):
    load_pair(qtbot, viewer, sphere_files)
    viewer.model.set_pick("A", 17)
    assert "A:17" in viewer.info.text()
    viewer.model.set_pick(None)
    assert "A:17" not in viewer.info.text()
    assert not viewer.open_mesh("A", str(tmp_path / "nope.off"))
    assert "nope.off" in viewer.info.text()
    viewer.refresh()
    assert "nope.off" in viewer.info.text()                    # kept until the next action
    viewer.controller.pick("B", 3)
    assert "nope.off" not in viewer.info.text() and "B:3" in viewer.info.text()


def test_a_pick_on_an_uncomputed_mesh_says_so(qtbot, viewer, sphere_files):
    viewer.controller.compute_missing = lambda: None
    assert viewer.open_mesh("A", sphere_files[0])
    viewer.model.begin_columns("A", "dep", 16)
    viewer.model.set_pick("A", 4)
    qtbot.waitUntil(lambda: viewer.plot.message != "", timeout=5000)
    assert "nan" not in viewer.info.text().lower() and "not computed" in viewer.info.text()
    assert "not computed" in viewer.plot.message


def test_file_dialogs_open_in_the_last_folder(qtbot, viewer, sphere_files, tmp_path,
                                              monkeypatch):
    from PySide6.QtWidgets import QFileDialog

    other = tmp_path / "elsewhere"
    other.mkdir()
    seen = []

    def fake_open(_parent, _title, folder, _filter=""):
        seen.append(folder)
        return str(other / "x.off"), ""

    monkeypatch.setattr(QFileDialog, "getOpenFileName", staticmethod(fake_open))
    assert viewer.open_mesh("A", sphere_files[0])
    viewer.ask_open("B")                                       # fails to load: fine
    assert seen[-1] == str(Path(sphere_files[0]).parent)
    viewer.ask_open("B")
    assert seen[-1] == str(other)                              # the last one used


def test_the_views_get_the_height_at_900_by_600(qtbot, viewer):
    viewer.resize(900, 600)
    qtbot.waitUntil(lambda: viewer.height() <= 620, timeout=3000)
    QApplication.processEvents()
    assert viewer.width() <= 910               # the controls fit: nothing forces it wider
    assert viewer.views["A"].plotter.interactor.height() >= 300


def _pair_with_frame_log(qtbot, viewer, sphere_files):
    """The pair loaded, the slider focused, and a list that each view's frame appends to."""
    load_pair(qtbot, viewer, sphere_files)
    frames = []
    for s in "AB":
        viewer.views[s].plotter.render_window.AddObserver(
            "EndEvent", lambda *_a, s=s: frames.append(s))
    viewer.slider.setFocus()
    return viewer.model, frames


def test_delta_steps_coalesce(qtbot, viewer, sphere_files):
    """15 arrow presses queued at once: the model follows each, the views draw the last."""
    m, frames = _pair_with_frame_log(qtbot, viewer, sphere_files)
    QApplication.processEvents()
    frames.clear()
    for _ in range(15):
        for et in (QEvent.KeyPress, QEvent.KeyRelease):
            QApplication.postEvent(viewer.slider, QKeyEvent(et, Qt.Key_Right, Qt.NoModifier))
    qtbot.waitUntil(lambda: m.scale_index == 15, timeout=5000)
    qtbot.wait(200)
    assert m.scale_index == 15
    for s in "AB":
        np.testing.assert_array_equal(viewer.views[s].displayed_values(),
                                      m.result(s).values[:, 15])
    assert frames.count("A") <= 3 and frames.count("B") <= 3, frames


def test_a_single_delta_step_draws_both_views_at_once(qtbot, viewer, sphere_files):
    """One press (no step just before): both frames are drawn inside the key's handler, before
    Qt repaints the slider, so the window is composed once per step; the scale label keeps its
    size (a label that grows asks for a new layout, which repaints the panel once more)."""
    m, frames = _pair_with_frame_log(qtbot, viewer, sphere_files)
    qtbot.wait(200)                                   # longer ago than a burst's steps
    size = viewer.scale_label.size()
    frames.clear()
    QTest.keyClick(viewer.slider, Qt.Key_Right)       # delivered and handled synchronously
    assert m.scale_index == 1
    assert sorted(frames) == ["A", "B"], frames
    for s in "AB":
        np.testing.assert_array_equal(viewer.views[s].displayed_values(),
                                      m.result(s).values[:, 1])
    assert viewer.lock_box.text() == "Lock over δ"
    m.set_kind("hks")
    qtbot.wait(50)
    assert viewer.scale_label.size() == size
    assert viewer.lock_box.text() == "Lock over t"     # what the slider steps now


def _centre_rgb(view) -> tuple[int, int, int]:
    view.render()
    img = view.plotter.interactor.grabFramebuffer()
    c = img.pixelColor(img.width() // 2, img.height() // 2)
    return c.red(), c.green(), c.blue()


def test_the_inside_of_an_open_surface_shows_the_back_face_colour(qtbot, viewer, tmp_path):
    """The back half of a sphere seen from the front: its inside (back faces) is lilac, not
    the descriptor's colours, as long as the option is on; a closed mesh has no back actor."""
    v, f = meshgen.icosphere(3)
    bowl = f[v[f].mean(axis=1)[:, 2] < 0.05]
    path = meshgen.write_off(tmp_path / "bowl.off", v, bowl)
    load_pair(qtbot, viewer, (path, path))
    view = viewer.views["A"]
    m = viewer.model
    assert m.result("A") is not None                 # coloured by DEP: the outside is viridis
    cam = view.plotter.camera
    cam.SetFocalPoint(0.0, 0.0, 0.0)
    cam.SetPosition(0.0, 0.0, 6.0)
    cam.SetViewUp(0.0, 1.0, 0.0)
    view.plotter.renderer.ResetCameraClippingRange()
    back = view.back_actor
    assert back is not None and back.GetProperty().GetFrontfaceCulling()
    assert not back.mapper.GetScalarVisibility()
    assert view.actor.GetProperty().GetBackfaceCulling()
    r, g, b = _centre_rgb(view)
    assert abs(r - b) < 0.15 * max(r, b) and g < r - 15, (r, g, b)   # lilac, lit
    viewer.set_rendering(backface=False)
    assert view.back_actor is None and not view.actor.GetProperty().GetBackfaceCulling()
    r2, g2, b2 = _centre_rgb(view)
    assert abs(r2 - r) + abs(g2 - g) + abs(b2 - b) > 60, (r2, g2, b2)  # the scalars' colours
    viewer.set_rendering(backface=True)
    viewer.set_rendering(style="wireframe")           # every edge drawn: no inside actor
    assert view.back_actor is None
    viewer.set_rendering(style="surface")
    assert view.back_actor is not None
    vs, fs = meshgen.icosphere(2)                     # closed and outward: none, culled
    assert viewer.open_mesh("B", meshgen.write_off(tmp_path / "ball.off", vs, fs))
    assert viewer.views["B"].back_actor is None
    assert viewer.views["B"].actor.GetProperty().GetBackfaceCulling()


# ------------------------------------------------------------------------------------ scripted
def run_viewer(*args, tmp_path, timeout=240):
    env = dict(os.environ, DEP_CACHE_DIR=str(tmp_path / "cache"))
    return subprocess.run([sys.executable, str(ROOT / "main.py"), *map(str, args)], cwd=ROOT,
                          env=env, capture_output=True, text=True, timeout=timeout)


def test_scripted_up_landmarks_and_session(tmp_path, sphere_files):
    shot = tmp_path / "shot.png"
    lm = tmp_path / "lm.csv"
    lm.write_text("slot,vertex\nA,1\nB,2\n")
    r = run_viewer(*sphere_files, "--up", "+z", "--landmarks", lm, "--pick", "A:600",
                   "--screenshot", shot, "--exit", tmp_path=tmp_path)
    assert r.returncode == 0, r.stderr
    assert shot.stat().st_size > 10_000
    bad = tmp_path / "bad.csv"
    bad.write_text("slot,vertex\nC,1\n")
    for args, needle in (([*sphere_files, "--landmarks", bad, "--exit"], "not A or B"),
                         ([*sphere_files, "--up", "sideways", "--exit"], "invalid choice"),
                         (["--session", tmp_path / "none.json", "--exit"], "none.json")):
        r = run_viewer(*args, tmp_path=tmp_path, timeout=90)
        assert r.returncode == 2 and len(r.stderr.strip().splitlines()) == 1, r.stderr
        assert needle in r.stderr and "Traceback" not in r.stderr
    sess = tmp_path / "s.json"
    sess.write_text(json.dumps({"format": "dep-viewer-session", "version": 1,
                                "meshes": {"A": sphere_files[0], "B": sphere_files[1]},
                                "pick": ["B", 5], "landmarks": [["A", 3]],
                                "display": {"colormap": "plasma", "up": "+x"}}))
    out = tmp_path / "csv"
    r = run_viewer("--session", sess, "--export-csv", out, "--screenshot", shot, "--exit",
                   tmp_path=tmp_path)
    assert r.returncode == 0, r.stderr
    assert (out / "A_sphere_a.csv").is_file()

"""User journeys through the real window under Xvfb, with real events (pytest-qt): clicks on
the views, keys, menu actions, drops. Each is a sequence a researcher does; each defect of
issue 17 that lives in the window has one here (the journeys through the controller alone are
tests/test_journeys.py)."""
from __future__ import annotations

import numpy as np
import pytest
from PySide6.QtCore import Qt
from PySide6.QtTest import QTest
from viewer_helpers import (
    WAIT,
    activate,
    click_vertex,
    drop,
    front_vertex,
    load_pair,
    open_dialog,
    save_dialog,
    wait_idle,
)

from app.model import Parameters
from app.model.colour import ColourSettings

pytestmark = pytest.mark.gui


def map_done(qtbot, viewer):
    qtbot.waitUntil(lambda: not viewer.map_queue.busy and viewer.model.correspondence
                    is not None, timeout=WAIT)


def plotted(viewer) -> np.ndarray | None:
    """The picked vertex's curve on the plot on screen."""
    data = viewer.plot.curves["picked"].getData()[1]
    return None if data is None else np.asarray(data)


def test_pick_step_export_plot_pick_again_the_plot_follows(qtbot, viewer, sphere_files,
                                                           tmp_path, monkeypatch, dialogs):
    """Open a pair -> click a vertex -> ← → step δ from anywhere (not only the slider) ->
    Figures ▸ Plot as PNG -> click on the other mesh: the plot draws the new pick (after the
    export it froze on the old one until a resize)."""
    load_pair(qtbot, viewer, sphere_files)
    m = viewer.model
    va, vb = viewer.views["A"], viewer.views["B"]
    i = front_vertex(va)
    click_vertex(qtbot, va, i)
    qtbot.waitUntil(lambda: m.pick == ("A", i), timeout=5000)
    activate(qtbot, viewer)
    viewer.clear_btn.setFocus()                       # the slider does not have the focus
    QTest.keyClick(viewer.clear_btn, Qt.Key_Right)
    QTest.keyClick(viewer.clear_btn, Qt.Key_Right)
    assert m.scale_index == 2
    QTest.keyClick(viewer.views["B"].plotter.interactor, Qt.Key_Left)
    assert m.scale_index == 1
    qtbot.wait(400)                                   # the plot has followed the steps
    out = tmp_path / "plot.png"
    save_dialog(monkeypatch, out)
    viewer.actions_["fig_plot"].trigger()
    assert out.is_file() and not dialogs
    j = front_vertex(vb)
    click_vertex(qtbot, vb, j)
    qtbot.waitUntil(lambda: m.pick == ("B", j), timeout=5000)
    want = m.values("B")[j]
    qtbot.waitUntil(lambda: plotted(viewer) is not None and np.allclose(plotted(viewer), want),
                    timeout=5000)


def test_map_session_reopens_with_the_same_map(qtbot, viewer, sphere_files, tmp_path,
                                               monkeypatch, dialogs):
    """F6 -> E (the map's error) -> File ▸ Save session -> File ▸ Open session in a new window:
    the same map, its error shown, the same pick and δ."""
    from app.window import MainWindow

    load_pair(qtbot, viewer, sphere_files)
    m = viewer.model
    viewer.actions_["gt_identity"].trigger()
    viewer.actions_["fmap"].trigger()
    map_done(qtbot, viewer)
    viewer.actions_["map_error"].trigger()
    assert m.show_map and m.map_view == "error"
    m.set_scale_index(3)
    viewer.controller.pick("A", 17)
    path = tmp_path / "s.dep.json"
    save_dialog(monkeypatch, path)
    viewer.actions_["session_save"].trigger()
    other = MainWindow(use_settings=False, interactive=True, cache=None)
    qtbot.addWidget(other)
    other.show()
    try:
        open_dialog(monkeypatch, path)
        other.actions_["session_open"].trigger()
        map_done(qtbot, other)
        o = other.model
        assert o.show_map and o.map_view == "error" and other.actions_["map_error"].isChecked()
        np.testing.assert_array_equal(o.correspondence.target, m.correspondence.target)
        assert (o.pick, o.scale_index) == (("A", 17), 3)
        np.testing.assert_allclose(other.views["A"].displayed_values(),
                                   viewer.views["A"].displayed_values())
        assert not dialogs
    finally:
        other.queue.shutdown()
        other.map_queue.shutdown()
        other.queue.wait(10.0)
        other.close()


def test_lock_over_delta_while_columns_arrive(qtbot, viewer, sphere_files, dialogs,
                                             monkeypatch):
    """Tick *Lock over δ*, open a mesh: while its columns arrive the view's range follows them
    (it stayed that of the first column, 1.01-1.99 while values reached 50)."""
    import time

    import dep_core

    real_compute = dep_core.compute_descriptor

    def paced(mesh, spec, on_column=None, **kw):   # columns as a large mesh sends them
        def slow(q, values):
            on_column(q, values)
            time.sleep(0.05)

        return real_compute(mesh, spec, on_column=slow if on_column else None, **kw)

    monkeypatch.setattr(dep_core, "compute_descriptor", paced)
    m = viewer.model
    viewer.clip_box.setCurrentIndex(1)
    viewer.clip_box.activated.emit(1)                 # min-max: the range is the values'
    qtbot.mouseClick(viewer.lock_box, Qt.LeftButton)
    assert m.colour.lock
    ranges = []
    real = viewer.views["A"].set_scalars

    def record(values, clim, *a, **k):
        if values is not None and m.has_partial("A"):
            ranges.append(clim)
        return real(values, clim, *a, **k)

    viewer.views["A"].set_scalars = record
    assert viewer.open_mesh("A", sphere_files[0])
    wait_idle(qtbot, viewer)
    final = m.result("A").values
    assert len(set(ranges)) >= 2, ranges
    assert viewer.views["A"].actor.mapper.scalar_range == pytest.approx(
        (final.min(), final.max()))


def test_matched_pairs_draws_its_sixty_lines(qtbot, viewer, sphere_files, dialogs):
    """View ▸ Matched pairs from the menu: 60 sampled pairs (triggered(bool) arrived as the
    line count: one line, every label the same)."""
    load_pair(qtbot, viewer, sphere_files)
    viewer.actions_["pairs"].trigger()
    win = viewer._pairs
    assert len(win.sample) == 60 and win.lines.n_lines == 60 and not dialogs
    win.close()


def test_figures_while_the_map_computes(qtbot, viewer, sphere_files, tmp_path, dialogs):
    """The map is computing; a view PNG, the plot and the δ-sweep GIF are written meanwhile,
    and the map still arrives and shows."""
    load_pair(qtbot, viewer, sphere_files)
    viewer.controller.pick("A", 5)
    viewer.actions_["fmap"].trigger()
    assert viewer.map_queue.busy
    assert viewer.export_view("A", str(tmp_path / "a.png"), size=(200, 150))
    assert viewer.export_plot(str(tmp_path / "p.svg"))
    assert viewer.export_sweep(str(tmp_path / "s.gif"), size=(120, 90), fps=4)
    for name in ("a.png", "p.svg", "s.gif"):
        assert (tmp_path / name).stat().st_size > 0
    map_done(qtbot, viewer)
    assert viewer.model.show_map and not dialogs


def test_drop_a_file_on_a_view_during_a_compute(qtbot, viewer, sphere_files, tmp_path,
                                                shapes, dialogs):
    """A's descriptor computing; a file dropped on view A: the old job stops without a word,
    the new mesh is shown and computed."""
    from meshgen import icosphere

    v, f = icosphere(2)
    small = shapes.write_off(tmp_path / "small.off", v, f)
    assert viewer.open_mesh("A", sphere_files[0])
    assert viewer.queue.busy
    drop(viewer.views["A"].plotter.interactor, [small])
    wait_idle(qtbot, viewer)
    m = viewer.model
    assert m.paths["A"] == small and m.result("A").values.shape[0] == 162 and not dialogs
    assert viewer.views["A"].displayed_values().shape[0] == 162


def test_change_parameters_with_the_map_shown(qtbot, viewer, sphere_files, dialogs):
    load_pair(qtbot, viewer, sphere_files)
    viewer.actions_["fmap"].trigger()
    map_done(qtbot, viewer)
    assert viewer.actions_["show_map"].isChecked()
    viewer.apply_parameters(Parameters(num_scales=4))
    m = viewer.model
    assert m.correspondence is None and not viewer.actions_["show_map"].isChecked()
    assert not viewer.actions_["show_map"].isEnabled()
    wait_idle(qtbot, viewer)
    assert m.result("A").values.shape[1] == 4 and viewer.slider.maximum() == 3
    assert viewer.actions_["fmap"].isEnabled()
    viewer.actions_["fmap"].trigger()
    map_done(qtbot, viewer)
    assert viewer.actions_["show_map"].isChecked() and not dialogs


def test_true_match_hidden_then_t_the_line_says_it_no_more(qtbot, viewer, sphere_files,
                                                           dialogs):
    """A pick whose true match is behind B's surface: the line says 'truth hidden'; T turns B
    to it and the line no longer says so (it did until the next pick)."""
    load_pair(qtbot, viewer, sphere_files)
    viewer.actions_["gt_identity"].trigger()
    vb = viewer.views["B"]
    eye = np.asarray(vb.plotter.camera.GetPosition())
    back = int(np.argmax(np.linalg.norm(vb.mesh.vertices - eye, axis=1)))   # B's far side
    viewer.controller.pick("A", back)
    qtbot.waitUntil(lambda: "truth hidden" in viewer.info.text(), timeout=5000)
    activate(qtbot, viewer)
    QTest.keyClick(viewer, Qt.Key_T)
    qtbot.waitUntil(lambda: "truth hidden" not in viewer.info.text(), timeout=5000)
    assert "truth" not in vb.hidden and not dialogs


def test_a_grey_mesh_shows_no_colour_bar_while_it_computes(qtbot, viewer, sphere_files):
    """A manual range and a mesh whose descriptor has not arrived: grey, and no bar (the
    previous bar stayed on the grey mesh)."""
    m = viewer.model
    m.set_colour(ColourSettings(mode="manual", vmin=0.0, vmax=1.0))
    viewer.controller.compute_missing = lambda: None
    assert viewer.open_mesh("A", sphere_files[0])
    m.begin_columns("A", "dep", 16)            # a computation started, nothing arrived yet
    viewer.refresh()
    assert not viewer.views["A"].bar.GetVisibility()
    m.add_column("A", "dep", 0, np.linspace(0, 1, m.meshes["A"].n_vertices))
    viewer.refresh()
    assert viewer.views["A"].bar.GetVisibility()


def test_the_status_line_wraps_instead_of_being_cut(qtbot, viewer, sphere_files):
    load_pair(qtbot, viewer, sphere_files)
    viewer.resize(900, 600)
    viewer.actions_["gt_identity"].trigger()
    viewer.controller.pick("A", 3)
    info = viewer.info
    assert info.wordWrap()
    qtbot.waitUntil(lambda: info.heightForWidth(info.width()) <= info.height(), timeout=3000)


def test_the_plot_draws_again_after_being_saved(qtbot, tmp_path):
    """Defect 1 at its root: after savefig, matplotlib's Qt canvas marked a draw pending
    without scheduling one, so every later draw_idle was skipped until a paint (a resize)
    came by. No paint reaches this plot (it is not shown): its own redraws must."""
    from app import figures, panels

    plot = panels.DescriptorPlot()
    qtbot.addWidget(plot)
    plot.resize(400, 250)
    plot.show_curves([1, 2, 3], np.array([1.0, 2.0, 3.0]), None, None, "δ")
    qtbot.wait(100)
    figures.save_plot(plot.figure, tmp_path / "p.png")
    draws = []
    plot.mpl_connect("draw_event", lambda _e: draws.append(1))
    plot.show_curves([1, 2, 3], np.array([3.0, 1.0, 2.0]), None, None, "δ",
                     labels=("picked B:7", "", ""))
    qtbot.waitUntil(lambda: bool(draws), timeout=3000)


def test_arrow_keys_stay_with_text_fields_and_tables(qtbot, viewer, sphere_files):
    """← → step δ from anywhere but a text field (its cursor) or the landmark table (its
    rows)."""
    from PySide6.QtWidgets import QLineEdit

    load_pair(qtbot, viewer, sphere_files)
    m = viewer.model
    field = QLineEdit("abc", viewer.help.parentWidget())
    field.show()
    activate(qtbot, viewer)
    field.setFocus()
    field.setCursorPosition(1)
    QTest.keyClick(field, Qt.Key_Right)
    assert m.scale_index == 0 and field.cursorPosition() == 2
    viewer.model.add_landmark("A", 1)
    viewer.model.add_landmark("A", 2)
    table = viewer.landmark_panel.table
    viewer.tabs.setCurrentWidget(viewer.landmark_panel)
    table.setFocus()
    QTest.keyClick(table, Qt.Key_Right)
    assert m.scale_index == 0
    viewer.kind_box.setFocus()
    QTest.keyClick(viewer.kind_box, Qt.Key_Right)
    assert m.scale_index == 1


def test_colour_dialog_message_wraps_and_goes_once_fixed(qtbot):
    """A bad manual minimum: the message is shown whole (it was cut off), and it goes as soon
    as the value is fixed (it stayed until OK was pressed again)."""
    from app.dialogs import ColourDialog

    dlg = ColourDialog(ColourSettings())
    qtbot.addWidget(dlg)
    dlg.show()
    dlg.mode.setCurrentIndex(2)                      # manual
    dlg.vmin.setText("abc")
    dlg.vmax.setText("1")
    dlg.accept()
    qtbot.waitUntil(lambda: dlg.error.isVisible(), timeout=3000)
    assert "abc" in dlg.error.text() and dlg.isVisible()
    assert dlg.error.height() >= dlg.error.heightForWidth(dlg.error.width())
    dlg.vmin.setText("0")
    assert not dlg.error.isVisible() and dlg.last_error == ""


def compositions_after(qtbot, viewer, act, settle_ms: int = 400) -> tuple[int, int, dict]:
    """(window compositions, plot paints, {slot: frames drawn}) from ``act()`` until
    ``settle_ms`` later: every QOpenGLWidget of the window reports each composition of the
    window (frameSwapped)."""
    from PySide6.QtCore import QEvent, QObject

    swaps, paints, frames = [], [], {"A": 0, "B": 0}
    tags = {}
    for slot, view in viewer.views.items():
        def count(*_a, slot=slot):
            frames[slot] += 1
        tags[slot] = view.plotter.render_window.AddObserver("EndEvent", count)

    class Paints(QObject):
        def eventFilter(self, _obj, event):  # noqa: N802 - Qt API
            if event.type() == QEvent.Paint:
                paints.append(1)
            return False

    watcher = Paints()
    viewer.plot.viewport().installEventFilter(watcher)
    widget = viewer.views["A"].plotter.interactor
    widget.frameSwapped.connect(lambda: swaps.append(1))
    qtbot.wait(settle_ms)            # what was queued before is done
    swaps.clear()
    paints.clear()
    frames.update(A=0, B=0)
    act()
    qtbot.wait(settle_ms)
    viewer.plot.viewport().removeEventFilter(watcher)
    for slot, tag in tags.items():
        viewer.views[slot].plotter.render_window.RemoveObserver(tag)
    return len(swaps), len(paints), dict(frames)


def test_a_click_and_a_step_compose_the_window_once_with_the_plot(qtbot, viewer, sphere_files):
    """Click a vertex, step δ with the vertex picked: each is drawn in one composition of the
    window, the plot painted in it once (issue 17 item 5). Before, the plot came a composition
    later (pyqtgraph's deferred layout and repaint, a timer after a step), the status text
    laid the window out again, an unchanged landmark list drew a frame, and the click's
    camera "move" repainted the status line 60 ms later: 3-4 compositions a click, 2 a step,
    and the step drew the unchanged heatmap of the other view again."""
    load_pair(qtbot, viewer, sphere_files)
    m = viewer.model
    va = viewer.views["A"]
    i = front_vertex(va)
    swaps, paints, frames = compositions_after(qtbot, viewer,
                                               lambda: click_vertex(qtbot, va, i))
    assert m.pick == ("A", i)
    assert (swaps, paints, frames) == (1, 1, {"A": 1, "B": 1})
    assert plotted(viewer) is not None and np.allclose(plotted(viewer), m.values("A")[i])
    viewer.slider.setFocus()
    shown_b = viewer.views["B"].displayed_values()
    swaps, paints, frames = compositions_after(
        qtbot, viewer, lambda: QTest.keyClick(viewer.slider, Qt.Key_Right))
    assert m.scale_index == 1
    # B's heatmap (the distance over every scale) is the same: only A's frame is drawn
    np.testing.assert_array_equal(viewer.views["B"].displayed_values(), shown_b)
    assert (swaps, paints, frames) == (1, 1, {"A": 1, "B": 0})
    assert viewer.plot.current.value() == pytest.approx(np.log10(m.scales()[1]))


def test_colour_bar_title_inside_a_900_by_600_window(qtbot, viewer, sphere_files):
    """At the smallest window (900 × 600) the other view's colour-bar title ("distance to")
    stays inside the view: it ran past the right edge, cut."""
    viewer.resize(900, 600)
    load_pair(qtbot, viewer, sphere_files)
    va, vb = viewer.views["A"], viewer.views["B"]
    click_vertex(qtbot, va, front_vertex(va))
    qtbot.waitUntil(lambda: viewer.model.pick is not None, timeout=5000)
    assert vb.bar.GetTitle().startswith("distance to")
    img = vb.image().astype(int)
    h = img.shape[0]
    title_rows = img[: int(0.13 * h)]               # above the bar (which starts at 0.88 h)
    bright = title_rows[..., :3].min(axis=-1) > 200  # the white title text
    assert bright.any()                              # the title is drawn
    assert not bright[:, -3:].any()                  # and clear of the view's right edge

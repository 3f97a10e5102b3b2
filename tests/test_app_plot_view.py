"""The interactive descriptor plot (app/plot_view.py, pyqtgraph): the curves it shows, its
messages, and the matplotlib figure it exports (item 5 of issue 17: the matplotlib redraw kept
the window busy ~200 ms after a click on 12.5K vertices)."""
from __future__ import annotations

import numpy as np
import pytest
from viewer_helpers import load_pair

pytestmark = pytest.mark.gui


def test_the_curves_follow_the_pick_and_the_export_is_matplotlib(qtbot, viewer, sphere_files,
                                                                 tmp_path):
    from app.plot_view import FastPlot

    load_pair(qtbot, viewer, sphere_files)
    plot, m = viewer.plot, viewer.model
    assert isinstance(plot, FastPlot) and plot.empty
    for i in (5, 40):
        m.set_pick("A", i)
        qtbot.waitUntil(lambda i=i: not plot.empty and np.array_equal(
            plot.curves["picked"].getData()[1], m.values("A")[i]), timeout=5000)
        xs, _ = plot.curves["picked"].getData()
        np.testing.assert_allclose(xs, np.log10(m.scales()))        # log δ axis
        best = m.best_match()
        np.testing.assert_array_equal(plot.curves["best"].getData()[1], m.values("B")[best[1]])
        # the export is matplotlib's figure of the same curves, and leaves the screen alone
        out = tmp_path / f"plot{i}.svg"
        assert viewer.export_plot(str(out)) and out.stat().st_size > 1000
        lines = plot.figure.axes[0].get_lines()
        np.testing.assert_allclose(lines[0].get_ydata(), m.values("A")[i])
        assert plot.figure.axes[0].get_ylabel() == "DEP"
    # a δ step moves the marker line at once
    m.set_scale_index(7)
    qtbot.waitUntil(lambda: plot.current.value() == pytest.approx(np.log10(m.scales()[7])),
                    timeout=5000)
    m.set_pick(None)
    qtbot.waitUntil(lambda: plot.empty, timeout=5000)
    assert plot.note.isVisible() and "click a vertex" in plot.note.toPlainText()


def test_messages_and_the_error_curve(qtbot):
    from app.plot_view import FastPlot

    plot = FastPlot()
    qtbot.addWidget(plot)
    plot.show_message("DEP of B is not computed yet (F5)")
    assert plot.empty and plot.message.startswith("DEP of B")
    plot.show_error_curve(np.linspace(0, 0.25, 11), np.linspace(0, 1, 11), 0.05)
    assert not plot.empty
    np.testing.assert_allclose(plot.curves["picked"].getData()[1], np.linspace(0, 100, 11))
    assert "mean 0.05" in plot.figure.axes[0].get_title()

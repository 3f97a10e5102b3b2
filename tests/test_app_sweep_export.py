"""The δ-sweep animation as a job (app/sweep_export.py): the window keeps running while the
frames are rendered and encoded, with progress and Cancel (defect 5 of issue 17: the window
froze ~37 s with the file dialog still drawn, no progress, no cancel)."""
from __future__ import annotations

import time

import numpy as np
import pytest
from PySide6.QtCore import Qt, QTimer
from PySide6.QtWidgets import QPushButton
from viewer_helpers import WAIT, load_pair

pytestmark = pytest.mark.gui


def test_the_window_runs_while_the_sweep_is_written(qtbot, viewer, sphere_files, tmp_path):
    from PIL import Image

    load_pair(qtbot, viewer, sphere_files)
    viewer.model.set_scale_index(3)
    before = viewer.views["A"].displayed_values().copy()
    ticks: list[float] = []
    timer = QTimer(viewer, interval=20)
    timer.timeout.connect(lambda: ticks.append(time.perf_counter()))
    timer.start()
    gif = tmp_path / "sweep.gif"
    t0 = time.perf_counter()
    assert viewer.export_sweep(str(gif), size=(200, 150), fps=5)    # a named file: it waits
    elapsed = time.perf_counter() - t0
    timer.stop()
    assert Image.open(gif).n_frames == 16
    # the event loop ran between the frames (it did not before: one blocking call gave the
    # 20 ms timer no tick until the end); a quarter of a free loop's ticks, however fast the
    # sweep (0.4 s on a quiet machine, many seconds under load)
    assert len(ticks) >= max(2, int(elapsed / 0.020 / 4)), (len(ticks), elapsed)
    gaps = np.diff([t0, *ticks])
    assert gaps.max() < max(2.0, elapsed / 4)
    # progress was shown to the end, and the window never left δ index 3
    job = viewer._sweep
    assert job.done and job.progress == job.dialog.maximum() == 32
    assert viewer.model.scale_index == 3
    np.testing.assert_array_equal(viewer.views["A"].displayed_values(), before)
    assert f"Wrote {gif}" in viewer.info.text()


def test_cancel_stops_the_sweep_and_writes_nothing(qtbot, viewer, sphere_files, tmp_path):
    load_pair(qtbot, viewer, sphere_files)
    gif = tmp_path / "sweep.gif"
    assert viewer.export_sweep(str(gif), size=(160, 120), fps=4, wait=False)
    job = viewer._sweep
    qtbot.waitUntil(lambda: len(job.frames) >= 2, timeout=WAIT)
    with qtbot.waitSignal(job.cancelled, timeout=WAIT):
        qtbot.mouseClick(job.dialog.findChild(QPushButton), Qt.LeftButton)   # its Cancel
    assert not gif.exists() and job.done and "cancelled" in viewer.info.text()
    # a new one can start after it
    assert viewer.export_sweep(str(gif), size=(160, 120), fps=4)
    assert gif.exists()


def test_a_bad_name_fails_before_any_frame(qtbot, viewer, sphere_files, tmp_path, dialogs):
    load_pair(qtbot, viewer, sphere_files)
    assert not viewer.export_sweep(str(tmp_path / "sweep.avi"), size=(160, 120), fps=4)
    assert dialogs[-1][0] == "critical" and "not .avi" in dialogs[-1][2]

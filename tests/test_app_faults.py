"""Hostile use of the viewer (issue 6) that tests/test_app.py does not already cover.

Already covered there: a new mesh replacing the one being computed, one cancel, closing during a
computation, an export into a missing folder, a bad file, a worker exception. Here: loading the
other mesh during a computation, repeated cancel, an export into a read-only folder, onto a full
disk and under a regular file (the tests run as root, where chmod does not stop writes, so the
operating-system errors are injected), a corrupt cache entry, and the proxy notice.
"""
from __future__ import annotations

import errno
import os

import numpy as np
import pytest
from PySide6.QtCore import Qt  # noqa: E402
from viewer_helpers import WAIT, wait_idle

import dep_core  # noqa: E402

pytestmark = pytest.mark.gui

def slow(win, q=300):
    from app.model import Parameters

    win.model.set_parameters(Parameters(num_scales=q))


def test_loading_the_other_mesh_during_a_computation(qtbot, viewer, sphere_pair, sphere_files,
                                                     dialogs):
    slow(viewer, 100)
    viewer.controller.set_mesh("A", sphere_pair[0])
    qtbot.waitUntil(lambda: viewer.progress.value() > 0, timeout=WAIT)
    assert viewer.open_mesh("B", sphere_files[1])  # while A computes
    wait_idle(qtbot, viewer)
    spec = viewer.model.params.spec("dep")
    for slot, mesh in zip("AB", sphere_pair):
        res = viewer.model.result(slot)
        assert res is not None and res.values.shape == (mesh.n_vertices, 100)
    ref = dep_core.compute_descriptor(viewer.model.meshes["B"], spec).values
    np.testing.assert_allclose(viewer.model.result("B").values, ref, rtol=1e-9, atol=0)
    assert not dialogs


def test_repeated_cancel(qtbot, viewer, sphere_pair, dialogs):
    from app import worker

    viewer.controller.cancel_computation()  # nothing running: harmless
    slow(viewer)
    for _round in range(3):
        viewer.controller.set_mesh("A", sphere_pair[0]) if _round == 0 else viewer.controller.compute_missing()
        qtbot.waitUntil(lambda: viewer.cancel_btn.isVisible(), timeout=WAIT)
        for _ in range(5):  # an impatient user
            qtbot.mouseClick(viewer.cancel_btn, Qt.LeftButton)
            viewer.controller.cancel_computation()
        wait_idle(qtbot, viewer, 10_000)
        assert viewer.model.result("A") is None and not viewer.progress.isVisible()
    assert viewer.queue.wait(10.0) and not worker._LIVE
    viewer.model.set_parameters(type(viewer.model.params)())
    viewer.controller.compute_missing()
    wait_idle(qtbot, viewer)
    np.testing.assert_allclose(viewer.model.result("A").values,
                               dep_core.compute_descriptor(sphere_pair[0]).values,
                               rtol=1e-9, atol=0)
    assert not dialogs


def _oserror(code):
    def fail(*_a, **_k):
        raise OSError(code, os.strerror(code))

    return fail


@pytest.mark.parametrize("fault, words", [
    ("read-only", "read-only file system"),
    ("full-disk", "no space left on device"),
    ("under-a-file", "is not a folder"),
])
def test_failed_export_shows_a_dialog_and_keeps_the_old_file(qtbot, viewer, sphere_files,
                                                            tmp_path, dialogs, monkeypatch,
                                                            fault, words):
    import dep_core.io.atomic as ex

    for slot, f in zip("AB", sphere_files):
        assert viewer.open_mesh(slot, f)
    wait_idle(qtbot, viewer)
    folder = tmp_path / "out"
    folder.mkdir()
    target = folder / "a.csv"
    target.write_text("old contents\n")
    if fault == "read-only":  # a read-only folder or file system: no file can be created
        monkeypatch.setattr(ex.tempfile, "mkstemp", _oserror(errno.EROFS))
    elif fault == "full-disk":  # the data does not reach the disk
        monkeypatch.setattr(ex.os, "fsync", _oserror(errno.ENOSPC))
    else:
        (tmp_path / "plain.txt").write_text("a file, not a folder")
        target = tmp_path / "plain.txt" / "a.csv"
    assert not viewer.controller.export_descriptors("A", str(target))
    monkeypatch.undo()
    assert dialogs and dialogs[-1][0] == "critical", dialogs
    assert words in dialogs[-1][2] and str(target) in dialogs[-1][2]
    if fault != "under-a-file":
        assert (folder / "a.csv").read_text() == "old contents\n"  # atomic: the old file stays
        assert sorted(p.name for p in folder.iterdir()) == ["a.csv"]  # no temporary left
    # and the viewer goes on: the next export works
    assert viewer.controller.export_descriptors("A", str(folder / "b.csv"))
    assert (folder / "b.csv").read_text().startswith("vertex,x,y,z,dep_0.01")


def test_corrupt_cache_entry_is_recomputed(qtbot, tmp_path, sphere_pair, dialogs, monkeypatch):
    from PySide6.QtCore import QSettings

    from app.window import MainWindow
    from dep_core.core.descriptors import cache_key
    from dep_core.io.cache import DescriptorCache

    QSettings.setPath(QSettings.IniFormat, QSettings.UserScope, str(tmp_path / "settings"))
    cache = DescriptorCache(tmp_path / "cache")
    mesh = sphere_pair[0]
    ref = dep_core.compute_descriptor(mesh).values
    path = cache.path_for(cache_key(mesh, dep_core.DescriptorSpec()))
    for garbage in (b"", b"\x93NUMPY garbage" + os.urandom(200), None):
        win = MainWindow(use_settings=False, interactive=True, cache=cache)
        qtbot.addWidget(win)
        win.show()
        try:
            if garbage is None:  # a valid entry of the wrong shape
                cache.put(cache_key(mesh, dep_core.DescriptorSpec()), np.ones((5, 16)))
            elif path.exists():
                path.write_bytes(garbage)
            win.controller.set_mesh("A", mesh)
            wait_idle(qtbot, win)
            res = win.model.result("A")
            assert res is not None and not res.from_cache
            np.testing.assert_allclose(res.values, ref, rtol=1e-9, atol=0)
            assert cache.get(cache_key(mesh, dep_core.DescriptorSpec())).shape == ref.shape
        finally:
            win.queue.shutdown()
            assert win.queue.wait(10.0)
            win.close()
    assert not dialogs


def test_the_gui_says_a_proxy_was_used(qtbot, viewer, sphere_pair, dialogs, monkeypatch):
    monkeypatch.setenv("DEP_MEMORY_BUDGET", "1M")  # 642 vertices need 2.4 MiB exactly
    mesh = sphere_pair[0]
    viewer.controller.set_mesh("A", mesh)
    assert "on a proxy of about" in viewer.info.text()
    wait_idle(qtbot, viewer)
    res = viewer.model.result("A")
    assert res is not None and res.proxy_size and res.proxy_size < mesh.n_vertices
    assert f"proxy of {res.proxy_size} vertices" in viewer.info.text()
    ref = dep_core.compute_descriptor(mesh, proxy="auto")
    assert ref.proxy_size == res.proxy_size
    np.testing.assert_allclose(res.values, ref.values, rtol=1e-9, atol=0)
    viewer.model.set_pick("A", 5)
    qtbot.waitUntil(lambda: f"on a proxy of {res.proxy_size}" in viewer.info.text(),
                    timeout=5000)
    assert not dialogs

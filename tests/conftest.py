"""Fixtures for the viewer tests (tests/test_app*.py, and tests/test_model.py without Qt).

The meshes are built here: an icosphere and a deformed copy of it (same vertices in the same
order, so the ground truth is the identity), written as OFF files when a test needs files.
"""
from __future__ import annotations

import numpy as np
import pytest

import meshgen
from meshgen import icosphere  # noqa: F401 (re-exported to the app tests)


def write_off(path, vertices, faces) -> str:
    """meshgen's exact OFF writer, returning the path as a string (what the viewer stores)."""
    return str(meshgen.write_off(path, vertices, faces))


def deformed(vertices: np.ndarray) -> np.ndarray:
    """A smooth, near-isometric-looking deformation (stretch plus a bend)."""
    v = vertices * np.array([1.25, 1.0, 0.85])
    v[:, 0] += 0.15 * np.sin(2.0 * v[:, 1])
    return v


@pytest.fixture(scope="session")
def shapes():
    """The mesh builders of this file, for tests that need other sizes: shapes.icosphere(s)."""
    import types

    return types.SimpleNamespace(icosphere=icosphere, deformed=deformed, write_off=write_off)


@pytest.fixture(scope="session")
def sphere_pair():
    """Two dep_core meshes: an icosphere (642 vertices) and its deformed copy."""
    from dep_core.core.mesh import mesh_from_arrays

    v, f = icosphere(3)
    return (mesh_from_arrays(v, f, name="sphere_a"),
            mesh_from_arrays(deformed(v), f, name="sphere_b"))


@pytest.fixture
def sphere_files(tmp_path, sphere_pair):
    """The sphere pair as OFF files: (path_a, path_b)."""
    a, b = sphere_pair
    return (write_off(tmp_path / "sphere_a.off", a.vertices, a.faces),
            write_off(tmp_path / "sphere_b.off", b.vertices, b.faces))


@pytest.fixture
def dialogs(monkeypatch):
    """Record QMessageBox calls instead of blocking on them: a list of (kind, title, text)."""
    from PySide6.QtWidgets import QMessageBox

    seen: list[tuple[str, str, str]] = []
    for kind in ("critical", "warning", "information"):
        def record(_parent, title, text, *args, _k=kind, **kwargs):
            seen.append((_k, title, text))
            return QMessageBox.Ok

        monkeypatch.setattr(QMessageBox, kind, staticmethod(record))
    return seen


@pytest.fixture
def viewer(qtbot, tmp_path, monkeypatch, dialogs):
    """A shown MainWindow without QSettings or the user's cache; stops its jobs afterwards."""
    from PySide6.QtCore import QSettings

    monkeypatch.setenv("DEP_CACHE_DIR", str(tmp_path / "cache"))
    QSettings.setPath(QSettings.IniFormat, QSettings.UserScope, str(tmp_path / "settings"))
    from app.window import MainWindow

    win = MainWindow(use_settings=False, interactive=True, cache=None)
    qtbot.addWidget(win)
    win.show()
    qtbot.waitExposed(win)
    yield win
    win.queue.shutdown()
    assert win.queue.wait(10.0), "a job thread did not stop"
    win.close()

"""GUI fixtures for the viewer tests (tests/test_app*.py); nothing here runs for other tests.

The meshes are built here: an icosphere and a deformed copy of it (same vertices in the same
order, so the ground truth is the identity), written as OFF files when a test needs files.
"""
from __future__ import annotations

import numpy as np
import pytest


def icosphere(subdivisions: int = 3):
    """(vertices, faces) of a unit icosphere (10 * 4**s + 2 vertices)."""
    t = (1.0 + 5 ** 0.5) / 2.0
    v = [[-1, t, 0], [1, t, 0], [-1, -t, 0], [1, -t, 0], [0, -1, t], [0, 1, t],
         [0, -1, -t], [0, 1, -t], [t, 0, -1], [t, 0, 1], [-t, 0, -1], [-t, 0, 1]]
    f = [[0, 11, 5], [0, 5, 1], [0, 1, 7], [0, 7, 10], [0, 10, 11], [1, 5, 9], [5, 11, 4],
         [11, 10, 2], [10, 7, 6], [7, 1, 8], [3, 9, 4], [3, 4, 2], [3, 2, 6], [3, 6, 8],
         [3, 8, 9], [4, 9, 5], [2, 4, 11], [6, 2, 10], [8, 6, 7], [9, 8, 1]]
    verts = [np.array(p, dtype=float) / np.linalg.norm(p) for p in v]
    faces = f
    for _ in range(subdivisions):
        cache: dict = {}

        def mid(a, b, cache=cache):
            key = (min(a, b), max(a, b))
            if key not in cache:
                p = verts[a] + verts[b]
                verts.append(p / np.linalg.norm(p))
                cache[key] = len(verts) - 1
            return cache[key]

        new = []
        for a, b, c in faces:
            ab, bc, ca = mid(a, b), mid(b, c), mid(c, a)
            new += [[a, ab, ca], [b, bc, ab], [c, ca, bc], [ab, bc, ca]]
        faces = new
    return np.array(verts), np.array(faces, dtype=np.int64)


def deformed(vertices: np.ndarray) -> np.ndarray:
    """A smooth, near-isometric-looking deformation (stretch plus a bend)."""
    v = vertices * np.array([1.25, 1.0, 0.85])
    v[:, 0] += 0.15 * np.sin(2.0 * v[:, 1])
    return v


def write_off(path, vertices, faces) -> str:
    lines = ["OFF", f"{len(vertices)} {len(faces)} 0"]
    lines += [" ".join(repr(float(x)) for x in p) for p in vertices]
    lines += ["3 " + " ".join(str(int(i)) for i in f) for f in faces]
    path.write_text("\n".join(lines) + "\n")
    return str(path)


@pytest.fixture(scope="session")
def shapes():
    """The mesh builders of this file, for tests that need other sizes: shapes.icosphere(s)."""
    import types

    return types.SimpleNamespace(icosphere=icosphere, deformed=deformed, write_off=write_off)


@pytest.fixture(scope="session")
def sphere_pair():
    """Two dep_core meshes: an icosphere (642 vertices) and its deformed copy."""
    from dep_core.mesh import mesh_from_arrays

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

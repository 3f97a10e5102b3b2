"""Fixtures for the viewer tests (tests/test_app*.py, and tests/test_model.py without Qt).

The meshes are built here: an icosphere and a deformed copy of it (same vertices in the same
order, so the ground truth is the identity), written as OFF files when a test needs files.
"""
from __future__ import annotations

import meshgen
import numpy as np
import pytest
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


# ------------------------------------------------------------------ the user's config and cache
def _real_locations() -> dict:
    """Where the viewer would keep its settings and descriptor cache for the user running the
    suite (read once, before any test changes the environment)."""
    import os
    from pathlib import Path

    config = Path(os.environ.get("XDG_CONFIG_HOME") or Path.home() / ".config")
    cache = os.environ.get("DEP_CACHE_DIR")
    if not cache:
        import platformdirs

        cache = platformdirs.user_cache_dir("dep-viewer")
    return {"settings": config / "dep-viewer" / "dep-viewer.conf", "cache": Path(cache)}


def _snapshot(path) -> tuple:
    """(exists, and for each file below it: name, size, mtime) of a file or folder."""
    from pathlib import Path

    path = Path(path)
    if not path.exists():
        return (False,)
    files = [path] if path.is_file() else sorted(p for p in path.rglob("*") if p.is_file())
    return (True, tuple((str(p), p.stat().st_size, p.stat().st_mtime_ns) for p in files))


REAL_LOCATIONS = _real_locations()
REAL_SNAPSHOT = {k: _snapshot(v) for k, v in REAL_LOCATIONS.items()}


@pytest.fixture(scope="session")
def _private_homes(tmp_path_factory):
    """Config and cache homes shared by the session (matplotlib's font cache is built once)."""
    base = tmp_path_factory.mktemp("homes")
    return base / "config", base / "cache"


@pytest.fixture(autouse=True)
def private_user_dirs(tmp_path_factory, monkeypatch, _private_homes):
    """Every test runs against a temporary settings file and descriptor cache: the viewer's
    settings go to ``$DEP_VIEWER_SETTINGS`` (a fresh ini file), the cache to ``$DEP_CACHE_DIR``,
    and XDG config and cache homes point into the session's temporary folder (subprocesses
    inherit all of them). Returns the settings file and the cache folder."""
    base = tmp_path_factory.mktemp("user")
    ini, cache = base / "settings.ini", base / "cache"
    monkeypatch.setenv("DEP_VIEWER_SETTINGS", str(ini))
    monkeypatch.setenv("DEP_CACHE_DIR", str(cache))
    monkeypatch.setenv("XDG_CONFIG_HOME", str(_private_homes[0]))
    monkeypatch.setenv("XDG_CACHE_HOME", str(_private_homes[1]))
    return ini, cache


def pytest_sessionfinish(session, exitstatus):
    """The whole run fails if it changed the user's settings or descriptor cache."""
    changed = [k for k, v in REAL_LOCATIONS.items() if _snapshot(v) != REAL_SNAPSHOT[k]]
    if changed:
        import sys

        sys.stderr.write("\nthe test suite changed the user's "
                         + " and ".join(f"{k} ({REAL_LOCATIONS[k]})" for k in changed) + "\n")
        session.exitstatus = 1

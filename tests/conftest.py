"""The suite's own HOME (every test and subprocess), and fixtures for the viewer tests
(tests/test_app*.py, and tests/test_model.py without Qt).

The meshes are built here: an icosphere and a deformed copy of it (same vertices in the same
order, so the ground truth is the identity), written as OFF files when a test needs files.
"""
from __future__ import annotations

import atexit
import os
import shutil
import tempfile
from pathlib import Path


# ------------------------------------------------------------------ a home of the suite's own
def _private_home() -> tuple[Path, dict[str, str], dict[str, str | None]]:
    """A temporary HOME with its XDG folders, set in this process's environment before any test
    module (and so Qt, platformdirs or matplotlib) is imported: every test, and every
    subprocess a test starts, sees it instead of the user's. Returns the folder, the variables
    set, and what they were before (the user's)."""
    base = Path(tempfile.mkdtemp(prefix="dep-tests-home-"))
    env = {"HOME": base, "XDG_CONFIG_HOME": base / ".config", "XDG_CACHE_HOME": base / ".cache",
           "XDG_DATA_HOME": base / ".local" / "share", "XDG_STATE_HOME": base / ".local" / "state"}
    before = {k: os.environ.get(k) for k in (*env, "DEP_CACHE_DIR", "DEP_VIEWER_SETTINGS")}
    for key, folder in env.items():
        folder.mkdir(parents=True, exist_ok=True)
        os.environ[key] = str(folder)
    # the user's own overrides would lead back to their files: the defaults apply (in HOME)
    os.environ.pop("DEP_CACHE_DIR", None)
    os.environ.pop("DEP_VIEWER_SETTINGS", None)
    return base, {k: str(v) for k, v in env.items()}, before


def _remove_home(creator: int) -> None:
    """At exit of the process that made it (not of a fork of it, e.g. a mutation-test worker)."""
    if os.getpid() == creator:
        shutil.rmtree(SESSION_HOME, ignore_errors=True)


SESSION_HOME, SESSION_ENV, USER_ENV = _private_home()
atexit.register(_remove_home, os.getpid())

import meshgen  # noqa: E402 (after the environment above)
import numpy as np  # noqa: E402
import pytest  # noqa: E402
from meshgen import icosphere  # noqa: E402, F401 (re-exported to the app tests)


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


# ------------------------------------------------------------------ the viewer's default files
def _home_locations() -> dict:
    """Where the viewer keeps its settings and descriptor cache by default, in the session's
    HOME: every test gets files of its own (below), so nothing may ever appear here."""
    import platformdirs

    return {"settings": Path(SESSION_ENV["XDG_CONFIG_HOME"]) / "dep-viewer",
            "cache": Path(platformdirs.user_cache_dir("dep-viewer"))}


def _snapshot(path) -> tuple:
    """For each file in it (or the file itself): name, size, mtime. Only the
    folder's own files count: Qt keeps its OpenGL shader cache in a subfolder of the same
    cache folder (``dep-viewer/DEP Viewer/qtshadercache-*``, named by the application), which
    is Qt's, not a descriptor the test forgot to put in its own cache."""
    path = Path(path)
    if not path.exists():
        return ()
    files = [path] if path.is_file() else sorted(p for p in path.glob("*") if p.is_file())
    return tuple((str(p), p.stat().st_size, p.stat().st_mtime_ns) for p in files)


HOME_LOCATIONS = _home_locations()
HOME_SNAPSHOT = {k: _snapshot(v) for k, v in HOME_LOCATIONS.items()}


@pytest.fixture(autouse=True)
def private_user_dirs(tmp_path_factory, monkeypatch):
    """Every test runs against a temporary settings file and descriptor cache of its own: the
    viewer's settings go to ``$DEP_VIEWER_SETTINGS`` (a fresh ini file), the cache to
    ``$DEP_CACHE_DIR`` (subprocesses inherit both, and the session's HOME). Returns the
    settings file and the cache folder."""
    base = tmp_path_factory.mktemp("user")
    ini, cache = base / "settings.ini", base / "cache"
    monkeypatch.setenv("DEP_VIEWER_SETTINGS", str(ini))
    monkeypatch.setenv("DEP_CACHE_DIR", str(cache))
    return ini, cache


def pytest_sessionfinish(session, exitstatus):
    """The whole run fails if a test wrote the viewer's default settings or cache (it escaped
    its own files). The user's real files are never looked at: a viewer running beside the
    suite changes nothing here."""
    changed = [k for k, v in HOME_LOCATIONS.items() if _snapshot(v) != HOME_SNAPSHOT[k]]
    if changed:
        import sys

        sys.stderr.write("\na test wrote the viewer's default "
                         + " and ".join(f"{k} ({HOME_LOCATIONS[k]})" for k in changed)
                         + " instead of its own temporary files\n")
        session.exitstatus = 1

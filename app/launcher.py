"""Entry point of the desktop viewer: ``python main.py [A B] [scripted options]``, ``dep-viewer``.

Argument parsing and start-up only; see :mod:`app.script` for the scripted mode (docs/SPEC.md §7).
"""
from __future__ import annotations

import importlib.util
import os
import sys
from collections.abc import Sequence

#: What the window needs: the "gui" extra of pyproject.toml.
GUI_MODULES = ("PySide6", "pyvista", "pyvistaqt", "matplotlib", "superqt", "psygnal",
               "pyqtgraph")
INSTALL_HINT = ('pip install "dep-viewer[gui]" (in a clone of the source: sh scripts/dev.sh '
                'setup)')


def missing_gui() -> list[str]:
    """The modules of the GUI extra that cannot be imported (empty when the viewer can start)."""
    missing = []
    for name in GUI_MODULES:
        try:
            found = importlib.util.find_spec(name) is not None
        except (ImportError, ValueError):
            found = False
        if not found:
            missing.append(name)
    if "PySide6" not in missing:
        try:  # installed but unusable (no Qt libraries for this platform, ...)
            import PySide6.QtWidgets  # noqa: F401
        except ImportError as err:
            missing.append(f"PySide6 ({' '.join(str(err).split())[:80]})")
    return missing


#: Qt platforms that need no display server (``QT_QPA_PLATFORM``); ``offscreen`` is not one
#: of them for this viewer: VTK's Qt widget crashes without an X or Wayland connection.
HEADLESS_PLATFORMS = ("vnc", "linuxfb", "eglfs", "minimalegl", "vkkhrdisplay")
NO_DISPLAY = ("no display to open the viewer window on (DISPLAY and WAYLAND_DISPLAY are unset): "
              "run it on a desktop, or headless as xvfb-run -a python main.py …")


def display_problem(environ=None, platform: str | None = None) -> str | None:
    """Why the window cannot open here (one line), or None.

    On Linux Qt's xcb and wayland platforms need a display server; without one Qt prints its
    plugin list and aborts the process (SIGABRT), so the viewer says so first and exits 2.

    Examples
    --------
    >>> display_problem({}, "linux") is not None
    True
    >>> display_problem({"DISPLAY": ":99"}, "linux") is None
    True
    >>> display_problem({}, "darwin") is None
    True
    """
    env = os.environ if environ is None else environ
    if not (platform or sys.platform).startswith("linux"):
        return None
    qpa = env.get("QT_QPA_PLATFORM", "").split(":")[0].strip().lower()
    if env.get("DISPLAY") or env.get("WAYLAND_DISPLAY") or qpa in HEADLESS_PLATFORMS:
        return None
    return NO_DISPLAY


def main(argv: Sequence[str] | None = None) -> int:
    """Start the viewer; returns the exit status (0, or 2 for bad input in the scripted mode).

    Examples
    --------
    >>> main(["--map"])                                   # doctest: +SKIP
    2
    """
    from . import script

    try:
        args = script.parse_args(argv)
    except script.ScriptError as err:
        return script.fail(str(err))
    missing = missing_gui()
    if missing:  # the library without the viewer's extra: say what to install, no traceback
        return script.fail(f"the viewer needs the GUI extra, which is not installed (missing: "
                           f"{', '.join(missing)}): {INSTALL_HINT}")
    scripted = script.is_scripted(args) or args.map
    plan = None
    if scripted:
        try:
            plan = script.prepare(args, script.DEMO_PAIR)
        except script.ScriptError as err:
            return script.fail(str(err))
        script.quiet_qt_messages()
    problem = display_problem()
    if problem:
        return script.fail(problem)
    app = _application()
    import dep_core

    # load the numba kernels and the eigensolver now: their first call holds the GIL for
    # 0.1-0.25 s each, which would otherwise stall the window in the middle of a computation
    dep_core.warm_up()
    from .window import MainWindow

    window = MainWindow(use_settings=not scripted, interactive=not scripted)
    window.show()
    app.processEvents()
    if plan is not None:
        try:
            script.run(window, plan, app)
        except script.ScriptError as err:
            window.close()
            return _finish(script.fail(str(err)))
        if plan.exit:
            window.close()
            app.processEvents()
            return _finish(0)
        window.interactive = True
    elif args.meshes:
        for slot, path in zip(("A", "B"), args.meshes):
            window.open_mesh(slot, path)
    else:
        window.open_demo()
    window.slider.setFocus()
    interrupted = _quit_on_ctrl_c(app, window)
    code = app.exec()
    return _finish(130 if interrupted else code)


def _quit_on_ctrl_c(app, window) -> list:
    """Ctrl-C in the terminal closes the window (exit 130) instead of a traceback."""
    import signal

    from PySide6.QtCore import QTimer

    flag: list = []

    def handler(*_args):
        flag.append(True)
        window.close()
        app.quit()

    signal.signal(signal.SIGINT, handler)
    # Qt's loop runs in C++: wake the interpreter now and then so it can run the handler
    timer = QTimer(window)
    timer.timeout.connect(lambda: None)
    timer.start(200)
    return flag


def _application():
    from PySide6.QtWidgets import QApplication

    app = QApplication.instance()
    if app is None:
        app = QApplication([sys.argv[0] if sys.argv else "dep-viewer"])
    app.setApplicationName("DEP Viewer")
    app.setOrganizationName("dep-viewer")
    return app


def _finish(code: int) -> int:
    """Stop the job threads; if one does not stop at once, leave without waiting for it."""
    from .worker import stop_all

    if not stop_all(timeout=1.0):
        sys.stdout.flush()
        sys.stderr.flush()
        os._exit(code)
    return code


if __name__ == "__main__":
    sys.exit(main())

"""The viewer's entry point (app/launcher.py) and its argument words (app/script.py): the documented
``--up -z`` form, and a run without a display (defect 11 of issue 17)."""
from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

from app.launcher import NO_DISPLAY, display_problem
from app.script import ScriptError, parse_args

ROOT = Path(__file__).resolve().parent.parent


@pytest.mark.parametrize("axis", ["-z", "-x", "-y", "+z"])
def test_up_takes_a_signed_axis_as_its_own_word(axis):
    assert parse_args(["a.off", "b.off", "--up", axis, "--exit"]).up == axis
    assert parse_args([f"--up={axis}"]).up == axis


def test_up_without_a_value_is_still_an_error():
    with pytest.raises(ScriptError, match="expected one argument"):
        parse_args(["--up", "--exit"])


def test_display_problem_on_linux_without_display_or_wayland():
    assert display_problem({}, "linux") == NO_DISPLAY
    assert display_problem({"QT_QPA_PLATFORM": "offscreen"}, "linux") == NO_DISPLAY
    assert display_problem({"WAYLAND_DISPLAY": "wayland-0"}, "linux") is None
    assert display_problem({"QT_QPA_PLATFORM": "vnc"}, "linux") is None
    assert display_problem({}, "win32") is None


def _env(tmp_path, **changes):
    env = dict(os.environ, DEP_CACHE_DIR=str(tmp_path / "cache"),
               XDG_CONFIG_HOME=str(tmp_path / "config"), PYTHONPATH=str(ROOT))
    for key, value in changes.items():
        if value is None:
            env.pop(key, None)
        else:
            env[key] = value
    return env


def test_screenshot_without_display_exits_2_with_one_line(tmp_path):
    """Qt aborted (SIGABRT, its plugin list on stderr); now one line that names xvfb-run."""
    shot = tmp_path / "shot.png"
    r = subprocess.run([sys.executable, str(ROOT / "main.py"), "--screenshot", str(shot),
                        "--exit"], cwd=ROOT, capture_output=True, text=True, timeout=120,
                       env=_env(tmp_path, DISPLAY=None, WAYLAND_DISPLAY=None,
                                QT_QPA_PLATFORM=None))
    assert r.returncode == 2, r.stderr
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and "xvfb-run" in lines[0] and "display" in lines[0]
    assert not shot.exists()


@pytest.mark.gui
def test_scripted_up_minus_z_as_typed(tmp_path, sphere_files):
    shot = tmp_path / "up.png"
    r = subprocess.run([sys.executable, str(ROOT / "main.py"), *sphere_files, "--up", "-z",
                        "--screenshot", str(shot), "--exit"], cwd=ROOT, capture_output=True,
                       text=True, timeout=180, env=_env(tmp_path))
    assert r.returncode == 0, r.stderr
    assert shot.stat().st_size > 1000

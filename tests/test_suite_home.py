"""The suite's own HOME (tests/conftest.py): every test and every subprocess sees temporary
HOME and XDG folders, so the suite neither writes nor depends on the user's files — a viewer
the user runs beside the suite changes nothing in its outcome."""
from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import conftest
import platformdirs

ROOT = Path(__file__).resolve().parents[1]
HERE = Path(__file__).resolve().parent


def test_this_process_sees_the_suites_home():
    home = conftest.SESSION_HOME
    assert Path.home() == home and home.is_dir()
    for key, value in conftest.SESSION_ENV.items():
        assert os.environ[key] == value and Path(value).is_relative_to(home), key
        assert value != conftest.USER_ENV[key], key
    assert Path(platformdirs.user_config_dir("dep-viewer")).is_relative_to(home)
    assert Path(platformdirs.user_cache_dir("dep-viewer")).is_relative_to(home)


def test_a_subprocess_sees_the_suites_home(tmp_path):
    """What a child (``dep``, the scripted viewer, a Dask worker) would use by default: the
    cache folder without ``DEP_CACHE_DIR`` and Qt's settings file, both in the suite's HOME."""
    code = ("import json, os, pathlib; from PySide6.QtCore import QSettings; "
            "from dep_core.io.cache import default_directory; "
            "print(json.dumps({'home': str(pathlib.Path.home()), "
            "'cache': str(default_directory()), "
            "'settings': QSettings('dep-viewer', 'dep-viewer').fileName()}))")
    env = {k: v for k, v in os.environ.items() if k != "DEP_CACHE_DIR"}
    env["PYTHONPATH"] = str(ROOT)
    out = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True,
                         text=True, timeout=120, check=True).stdout
    seen = json.loads(out.strip().splitlines()[-1])
    home = conftest.SESSION_HOME
    assert Path(seen["home"]) == home
    assert Path(seen["cache"]) == Path(conftest.SESSION_ENV["XDG_CACHE_HOME"]) / "dep-viewer"
    assert Path(seen["settings"]) == home / ".config" / "dep-viewer" / "dep-viewer.conf"


INNER = '''
import os
from pathlib import Path


def test_a_viewer_beside_the_suite_writes_the_users_config():
    real = Path(os.environ["USER_REAL_CONFIG"])          # as a viewer the user runs would
    real.write_text(real.read_text() + "[params]\\nc=0.3\\n")


def test_where_the_home_is():
    import conftest

    Path(os.environ["SUITE_HOME_NOTE"]).write_text(str(conftest.SESSION_HOME))
'''

ESCAPE = '''
import os
from pathlib import Path


def test_writes_the_default_settings_of_the_suites_home():
    where = Path(os.environ["XDG_CONFIG_HOME"]) / "dep-viewer" / "dep-viewer.conf"
    where.parent.mkdir(parents=True)
    where.write_text("[params]\\nc=0.3\\n")
'''


def _inner_suite(tmp_path: Path, body: str) -> tuple[subprocess.CompletedProcess, Path]:
    """Run this suite's conftest with one test file of ``body`` in a pytest of its own, for a
    user whose HOME is ``tmp_path/user`` (with a viewer config there already)."""
    suite, user = tmp_path / "suite", tmp_path / "user"
    suite.mkdir()
    for name in ("conftest.py", "meshgen.py"):
        shutil.copy(HERE / name, suite / name)
    (suite / "pytest.ini").write_text("[pytest]\n")
    (suite / "test_inner.py").write_text(body)
    real = user / ".config" / "dep-viewer" / "dep-viewer.conf"
    real.parent.mkdir(parents=True)
    real.write_text("[general]\nrecent=/data/a.off\n")
    env = {k: v for k, v in os.environ.items()
           if not k.startswith(("XDG_", "DEP_", "PYTEST_"))}
    env.update(HOME=str(user), USER_REAL_CONFIG=str(real), PYTHONPATH=str(ROOT),
               SUITE_HOME_NOTE=str(tmp_path / "home.txt"))
    done = subprocess.run([sys.executable, "-m", "pytest", "-q", "-p", "no:cacheprovider",
                           "test_inner.py"], cwd=suite, env=env, capture_output=True,
                          text=True, timeout=300)
    return done, user


def test_a_viewer_writing_the_users_config_during_the_suite_fails_nothing(tmp_path):
    done, user = _inner_suite(tmp_path, INNER)
    assert done.returncode == 0, done.stdout + done.stderr
    assert "2 passed" in done.stdout
    # the suite itself left nothing in the user's HOME: only the viewer's file is there
    assert [p.relative_to(user).as_posix() for p in user.rglob("*") if p.is_file()] == \
        [".config/dep-viewer/dep-viewer.conf"]
    home = Path((tmp_path / "home.txt").read_text())
    assert home.name.startswith("dep-tests-home-") and not home.exists()   # gone at exit


def test_a_test_writing_the_default_settings_fails_the_run(tmp_path):
    done, user = _inner_suite(tmp_path, ESCAPE)
    assert done.returncode == 1, done.stdout + done.stderr
    assert "a test wrote the viewer's default settings" in done.stderr
    assert (user / ".config" / "dep-viewer" / "dep-viewer.conf").read_text() == \
        "[general]\nrecent=/data/a.off\n"           # the user's file, as it was

"""How the project installs (issue 13): the viewer without its GUI extra says what to install,
the file dialog offers exactly what the loader reads, and a wheel is a complete install (built,
installed with the GUI extra into a fresh virtual environment outside the source tree, then
the scripted demo and `dep compute` run from there)."""
from __future__ import annotations

import os
import shutil
import subprocess
import sys
import sysconfig
import zipfile
from pathlib import Path

import pytest

import dep_core

ROOT = Path(__file__).resolve().parents[1]


def _no(*modules: str) -> str:
    """A -c program that runs main.py as `python main.py` with ``modules`` unimportable."""
    hide = "; ".join(f"sys.modules[{m!r}] = None" for m in modules)
    return (f"import runpy, sys; {hide}; sys.argv = ['main.py'] + sys.argv[1:]; "
            "runpy.run_path('main.py', run_name='__main__')")


@pytest.mark.parametrize("modules", [("PySide6",), ("pyvista", "pyvistaqt"), ("matplotlib",),
                                     ("superqt",)])
def test_viewer_without_the_gui_extra_says_what_to_install(modules):
    r = subprocess.run([sys.executable, "-c", _no(*modules)], cwd=ROOT, capture_output=True,
                       text=True, timeout=120)
    assert r.returncode == 2, r.stderr
    assert r.stdout == ""
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1, r.stderr  # one line, no traceback
    assert lines[0].startswith("dep-viewer: error: the viewer needs the GUI extra")
    assert 'pip install "dep-viewer[gui]"' in lines[0] and modules[0] in lines[0]


def test_viewer_help_works_without_the_gui_extra():
    r = subprocess.run([sys.executable, "-c", _no("PySide6"), "--help"], cwd=ROOT,
                       capture_output=True, text=True, timeout=120)
    assert r.returncode == 0 and "usage: dep-viewer" in r.stdout


def test_file_dialog_offers_every_supported_extension():
    from app.window import MESH_FILTER

    offered = MESH_FILTER.split(";;")[0]
    expected = [e for exts in dep_core.SUPPORTED_FORMATS.values() for e in exts]
    assert sorted(offered[offered.index("(") + 1:offered.index(")")].split()) == \
        sorted(f"*{e}" for e in expected)


def _dependency_farm(target: Path) -> Path:
    """This environment's installed packages as links, without dep-viewer itself (its editable
    install points at the source tree), for a fresh venv to see through a .pth file."""
    target.mkdir()
    site = Path(sysconfig.get_paths()["purelib"])
    for entry in site.iterdir():
        name = entry.name
        if name.startswith(("dep_viewer", "__editable__", "_dep_viewer", "pip", "setuptools",
                            "_distutils_hack", "pkg_resources", "__pycache__")) \
                or name.endswith(".pth") or name in ("dep_core", "app"):
            continue
        (target / name).symlink_to(entry)
    return target


@pytest.mark.slow
@pytest.mark.gui
def test_wheel_is_a_complete_install(tmp_path):
    # 1. build the wheel from a copy of what the source distribution carries (no network: this
    #    environment's setuptools, the test extra's)
    src = tmp_path / "src"
    src.mkdir()
    for name in ("dep_core", "app", "resources", "pyproject.toml", "setup.py", "MANIFEST.in",
                 "README.md", "LICENSE"):
        (shutil.copytree if (ROOT / name).is_dir() else shutil.copy2)(
            ROOT / name, src / name, **({"ignore": shutil.ignore_patterns("__pycache__")}
                                        if (ROOT / name).is_dir() else {}))
    wheels = tmp_path / "wheels"
    r = subprocess.run([sys.executable, "-m", "pip", "wheel", "--no-deps", "--no-build-isolation",
                        "--no-index", "-q", "-w", str(wheels), str(src)],
                       capture_output=True, text=True, timeout=600)
    assert r.returncode == 0, r.stderr
    (wheel,) = wheels.glob("dep_viewer-*.whl")
    names = set(zipfile.ZipFile(wheel).namelist())
    assert {"app/resources/demo_a.ply", "app/resources/demo_b.ply", "dep_core/__init__.pyi",
            "dep_core/io/gltf.py"} <= names
    assert not any(n.startswith("resources/") for n in names)

    # 2. a fresh venv outside the source tree; the dependencies come from this environment
    #    (a .pth file to a folder of links), so pip resolves the gui extra without a download
    venv = tmp_path / "venv"
    subprocess.run([sys.executable, "-m", "venv", str(venv)], check=True, timeout=300)
    py = venv / "bin" / "python"
    purelib = subprocess.run([str(py), "-c", ("import sysconfig; print(sysconfig.get_paths()"
                              "['purelib'])")], capture_output=True, text=True,
                             check=True).stdout.strip()
    Path(purelib, "project-dependencies.pth").write_text(str(_dependency_farm(tmp_path / "deps")))
    r = subprocess.run([str(py), "-m", "pip", "install", "--no-index", "-q",
                        "--disable-pip-version-check", f"{wheel}[gui]"], capture_output=True,
                       text=True, timeout=600)
    assert r.returncode == 0, r.stderr

    run_dir = tmp_path / "elsewhere"
    run_dir.mkdir()
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "PYTHONHOME")}
    env["DEP_CACHE_DIR"] = str(tmp_path / "cache")
    where = subprocess.run([str(py), "-c", ("import dep_core, app.script as s; "
                            "print(dep_core.__file__); print(s.DEMO_PAIR[0])")], cwd=run_dir,
                           env=env, capture_output=True, text=True, check=True).stdout.split()
    assert all(w.startswith(str(venv)) for w in where), where  # not the source tree
    demo = Path(where[1])

    # 3. dep compute on the packaged demo mesh, and the viewer's scripted demo
    r = subprocess.run([str(venv / "bin" / "dep"), "compute", str(demo), "-o", "a.csv"],
                       cwd=run_dir, env=env, capture_output=True, text=True, timeout=900)
    assert r.returncode == 0, r.stderr
    assert (run_dir / "a.csv").stat().st_size > 0 and (run_dir / "a.json").is_file()
    viewer = [str(venv / "bin" / "dep-viewer"), "--pick", "A:2093", "--screenshot", "shot.png",
              "--export-csv", "out", "--exit"]
    if not env.get("DISPLAY") and shutil.which("xvfb-run"):
        viewer = ["xvfb-run", "-a", "-s", "-screen 0 1600x900x24"] + viewer
    r = subprocess.run(viewer, cwd=run_dir, env=env, capture_output=True, text=True,
                       timeout=900)
    assert r.returncode == 0, r.stderr
    assert (run_dir / "shot.png").stat().st_size > 10_000
    assert {p.name for p in (run_dir / "out").iterdir()} >= {"A_demo_a.csv", "B_demo_b.csv"}

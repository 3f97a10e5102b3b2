"""The viewer's scripted mode end to end in a subprocess (docs/SPEC.md §7)."""
from __future__ import annotations

import os
import struct
import subprocess
import sys
from pathlib import Path

import pytest

import dep_core

pytestmark = pytest.mark.gui

ROOT = Path(__file__).resolve().parent.parent


def run_viewer(*args, tmp_path, timeout=180):
    env = dict(os.environ, DEP_CACHE_DIR=str(tmp_path / "cache"),
               XDG_CONFIG_HOME=str(tmp_path / "config"))
    return subprocess.run([sys.executable, str(ROOT / "main.py"), *map(str, args)], cwd=ROOT,
                          env=env, capture_output=True, text=True, timeout=timeout)


def png_size(path) -> tuple[int, int]:
    with open(path, "rb") as fh:
        head = fh.read(24)
    assert head[:8] == b"\x89PNG\r\n\x1a\n"
    return struct.unpack(">II", head[16:24])


def test_scripted_run_writes_screenshot_and_csvs(tmp_path, sphere_files):
    from app.window import DEFAULT_SIZE

    shot, out = tmp_path / "shot.png", tmp_path / "csv"
    r = run_viewer(*sphere_files, "--scale", "0.05", "--pick", "A:10", "--screenshot", shot,
                   "--export-csv", out, "--exit", tmp_path=tmp_path)
    assert r.returncode == 0, r.stderr
    assert png_size(shot) == DEFAULT_SIZE
    assert DEFAULT_SIZE[0] >= 1200 and DEFAULT_SIZE[1] >= 700
    for slot, path in zip("AB", sphere_files):
        got = out / f"{slot}_{Path(path).stem}.csv"
        ref = tmp_path / f"ref_{slot}.csv"
        mesh = dep_core.load_mesh(path)
        dep_core.export_descriptors(str(ref), mesh, dep_core.compute_descriptor(mesh))
        assert got.read_text() == ref.read_text()


def test_scripted_hks_export(tmp_path, sphere_files):
    out = tmp_path / "csv"
    r = run_viewer(*sphere_files, "--descriptor", "hks", "--pick", "B:3", "--export-csv", out,
                   "--exit", tmp_path=tmp_path)
    assert r.returncode == 0, r.stderr
    header = (out / "A_sphere_a.csv").read_text().splitlines()[0].split(",")
    assert header[:5] == ["vertex", "x", "y", "z", "hks_0"] and len(header) == 104


@pytest.mark.parametrize("args, needle", [
    (["{missing}", "{b}", "--exit"], "missing.off"),
    (["{a}", "{b}", "--scale", "0.051", "--exit"], "0.01, 0.02, 0.025"),
    (["{a}", "{b}", "--pick", "A:99999", "--exit"], "642 vertices"),
    (["{a}", "{b}", "--pick", "C:1", "--exit"], "A:i or B:i"),
    (["{a}", "{b}", "--descriptor", "sift", "--exit"], "invalid choice"),
    (["{a}", "--exit"], "two meshes"),
])
def test_bad_input_exits_2_with_one_line(tmp_path, sphere_files, args, needle):
    subst = {"a": sphere_files[0], "b": sphere_files[1], "missing": tmp_path / "missing.off"}
    r = run_viewer(*[a.format(**subst) for a in args], tmp_path=tmp_path, timeout=60)
    assert r.returncode == 2
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1, r.stderr
    assert needle in lines[0] and "Traceback" not in r.stderr
    assert r.stdout == ""


def test_save_session_then_session_gives_the_same_picture(tmp_path, sphere_files):
    """--save-session after a scripted run (map, pick, δ, colours, camera), then --session of
    that file: the two screenshots are the same, pixel for pixel."""
    import json

    import numpy as np
    from PIL import Image

    first, second, sess = tmp_path / "1.png", tmp_path / "2.png", tmp_path / "s.json"
    r = run_viewer(*sphere_files, "--scale", "0.1", "--pick", "A:10", "--gt", "identity",
                   "--map", "--screenshot", first, "--save-session", sess, "--exit",
                   tmp_path=tmp_path)
    assert r.returncode == 0, r.stderr
    saved = json.loads(sess.read_text())
    assert saved["correspondence"] and saved["display"]["show_map"]
    assert saved["pick"] == ["A", 10] and saved["ground_truth"]["kind"] == "identity"
    r = run_viewer("--session", sess, "--screenshot", second, "--exit", tmp_path=tmp_path)
    assert r.returncode == 0, r.stderr

    def pixels(path):
        with Image.open(path) as img:
            return np.asarray(img.convert("RGB"))

    a, b = pixels(first), pixels(second)
    assert a.shape == b.shape
    assert np.array_equal(a, b), f"{np.count_nonzero((a != b).any(axis=1))} rows differ"


@pytest.mark.parametrize("gt, needle", [
    (["{a}.vts"], "two files"),
    (["{missing}"], "missing.map"),
])
def test_bad_ground_truth_exits_2(tmp_path, sphere_files, gt, needle):
    subst = {"a": tmp_path / "a", "missing": tmp_path / "missing.map"}
    r = run_viewer(*sphere_files, "--gt", *[g.format(**subst) for g in gt], "--exit",
                   tmp_path=tmp_path, timeout=60)
    assert r.returncode == 2 and len(r.stderr.strip().splitlines()) == 1, r.stderr
    assert needle in r.stderr


def test_gt_map_file_loads_the_ground_truth(tmp_path, sphere_files):
    n = dep_core.load_mesh(sphere_files[0]).n_vertices
    gt = tmp_path / "a2b.map"
    gt.write_text("".join(f"{i}\n" for i in range(n)))
    sess = tmp_path / "s.json"
    r = run_viewer(*sphere_files, "--gt", gt, "--pick", "B:4", "--save-session", sess,
                   "--exit", tmp_path=tmp_path)
    assert r.returncode == 0, r.stderr
    import json

    saved = json.loads(sess.read_text())
    assert saved["ground_truth"] == {"kind": "map", "paths": [str(gt.resolve())]}

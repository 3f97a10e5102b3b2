"""The polyscope inspector: payload round trip, validation, and headless (EGL) screenshots.

The screenshot tests run the child process with polyscope's ``openGL3_egl`` backend, so they need
no X server; when EGL cannot start (the child exits 3) they skip.
"""
from __future__ import annotations

import os
import subprocess
import sys
import time
from pathlib import Path

import meshgen
import numpy as np
import pytest

from app import polyscope_payload as pv
from dep_core.core.errors import ParameterError
from dep_core.core.mesh import mesh_from_arrays

ROOT = Path(__file__).resolve().parent.parent
CHILD_TIMEOUT = 60


def icosphere(subdivisions: int = 2, center=(0.0, 0.0, 0.0), radius: float = 1.0):
    """meshgen's icosphere, scaled and moved."""
    v, f = meshgen.icosphere(subdivisions, radius)
    return v + np.asarray(center), f


@pytest.fixture(scope="module")
def scene():
    va, fa = icosphere(2)
    vb, fb = icosphere(2, center=(0.3, 0.1, 0.0), radius=0.8)  # B overlaps A before the offset
    a = mesh_from_arrays(va, fa, name="sphere_a.off")
    b = mesh_from_arrays(vb, fb, name="sphere_b.off")
    columns = ["dep_0.05", "dep_0.1", "dep_0.2"]
    # Fake descriptor: smooth fields that differ per scale, so the enabled one is not flat.
    desc_a = np.stack([va[:, 1], va[:, 0] * va[:, 2], va[:, 2]], axis=1)
    desc_b = np.stack([vb[:, 1], vb[:, 0] * vb[:, 2], vb[:, 2]], axis=1)
    picked = 7
    dis = np.linalg.norm(desc_b - desc_a[picked], axis=1)
    # Matches A -> B: the nearest B vertex in the normalised frame (both are spheres).
    nb = (vb - vb.mean(0)) / 0.8
    matches = np.argmin(((va[:, None, :] - nb[None, :, :]) ** 2).sum(-1), axis=1)
    return dict(a=a, b=b, desc_a=desc_a, desc_b=desc_b, columns=columns, dis=dis, picked=picked,
                matches=matches)


def _payload(s, **kw):
    return pv.build_payload(s["a"], s["b"], s["desc_a"], s["desc_b"], s["columns"],
                            kw.get("dissimilarity", (s["dis"], s["picked"])),
                            kw.get("matches", s["matches"]))


def _run_child(args, cwd, timeout=CHILD_TIMEOUT):
    # cwd: polyscope writes imgui.ini into the working directory; keep it out of the repo.
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(ROOT), os.environ.get("PYTHONPATH", "")])}
    return subprocess.run([sys.executable, "-m", "app.polyscope_inspector", *map(str, args)],
                          cwd=cwd, env=env, capture_output=True, text=True, timeout=timeout)


def _skip_without_egl(returncode: int, log: str) -> None:
    if returncode == pv.EXIT_NO_BACKEND:
        pytest.skip(f"polyscope EGL backend unavailable: {log.strip().splitlines()[-1:]}")


def _load_rgb(path: Path) -> np.ndarray:
    import matplotlib.image as mpimg
    img = mpimg.imread(str(path))
    return np.asarray(img)[..., :3].astype(np.float64)


def _background_mask(img: np.ndarray) -> np.ndarray:
    """Pixels equal to the dominant colour (the background), within a small tolerance."""
    flat = np.round(img.reshape(-1, 3), 2)
    colours, counts = np.unique(flat, axis=0, return_counts=True)
    bg = colours[np.argmax(counts)]
    return (np.abs(img - bg).max(axis=-1) < 0.03)


# ---------------------------------------------------------------------------------------------
# Pure parts
# ---------------------------------------------------------------------------------------------

def test_payload_round_trip_without_pickle(scene, tmp_path):
    path = pv.write_payload(tmp_path / "p.npz", _payload(scene))
    with np.load(path, allow_pickle=False) as z:  # would raise on any object array
        assert z["columns"].dtype.kind == "U" and z["a_name"].dtype.kind == "U"
    p = pv.read_payload(path)
    np.testing.assert_array_equal(p["a_vertices"], scene["a"].vertices)
    np.testing.assert_array_equal(p["b_faces"], scene["b"].faces)
    np.testing.assert_array_equal(p["desc_b"], scene["desc_b"])
    np.testing.assert_array_equal(p["dissimilarity"], scene["dis"])
    np.testing.assert_array_equal(p["matches"], scene["matches"])
    assert list(p["columns"]) == scene["columns"]
    assert str(p["a_name"]) == "sphere_a.off" and int(p["picked"]) == scene["picked"]
    assert str(p["pick_side"]) == "A"


@pytest.mark.parametrize("change, words", [
    (dict(desc_a=np.zeros((5, 3))), "desc_a must be (162, 3)"),
    (dict(columns=["dep_0.05"]), "desc_a must be (162, 1)"),
    (dict(dissimilarity=np.zeros(3)), "dissimilarity must be (162,)"),
    (dict(dissimilarity=(np.zeros(162), 162)), "picked vertex 162 is not a vertex of A"),
    (dict(matches=np.full(162, 162)), "matches point outside B"),
    (dict(matches=np.zeros(162)), "matches must be integer"),
])
def test_bad_inputs_raise_before_any_process(scene, change, words):
    s = {**scene, **change}
    with pytest.raises(ParameterError, match=words.replace("(", r"\(").replace(")", r"\)")):
        pv.launch_inspector(s["a"], s["b"], s["desc_a"], s["desc_b"], s["columns"],
                            s.get("dissimilarity"), s["matches"])


def test_side_by_side_offset_separates_the_meshes(scene):
    va, vb = scene["a"].vertices, scene["b"].vertices
    off = pv.side_by_side_offset(va, vb)
    width = np.ptp(va[:, 0])
    assert off[1] == off[2] == 0.0
    # B's left edge sits 1.2 widths right of A's left edge: 0.2 widths of gap.
    assert (vb[:, 0] + off[0]).min() == pytest.approx(va[:, 0].min() + 1.2 * width)
    assert (vb[:, 0] + off[0]).min() - va[:, 0].max() == pytest.approx(0.2 * width)
    np.testing.assert_allclose(pv.side_by_side_offset(va, va), [1.2 * width, 0, 0])


def test_transferred_colours_pull_b_colours_through_matches(scene):
    vb, m = scene["b"].vertices, scene["matches"]
    cb = pv.xyz_colors(vb)
    assert cb.min() == 0.0 and cb.max() == 1.0
    np.testing.assert_array_equal(cb.min(axis=0), 0.0)
    np.testing.assert_array_equal(cb.max(axis=0), 1.0)
    ca = pv.transferred_colors(vb, m)
    assert ca.shape == (scene["a"].n_vertices, 3)
    for i in (0, 5, 100):
        np.testing.assert_array_equal(ca[i], cb[m[i]])
    # Both meshes are spheres matched by position: the transferred colours equal A's own.
    np.testing.assert_allclose(ca, pv.xyz_colors(scene["a"].vertices), atol=0.2)


def test_default_column_is_first_dep_scale():
    assert pv.default_column(["hks_1", "wks_2", "dep_0.1", "dep_0.05"]) == 2
    assert pv.default_column(["hks_1"]) == 0
    assert pv.default_column([]) is None


def test_child_bad_payload_exits_2_with_one_line(tmp_path):
    bad = tmp_path / "garbage.npz"
    bad.write_bytes(b"not a zip at all")
    r = _run_child([bad, "--screenshot", tmp_path / "x.png"], tmp_path)
    assert r.returncode == 2
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and str(bad) in lines[0], r.stderr
    assert not (tmp_path / "x.png").exists()

    r = _run_child([tmp_path / "missing.npz"], tmp_path)
    assert r.returncode == 2 and len(r.stderr.strip().splitlines()) == 1
    assert "missing.npz" in r.stderr


def test_child_payload_with_wrong_shapes_exits_2(scene, tmp_path):
    p = _payload(scene)
    p["desc_b"] = p["desc_b"][:10]
    path = pv.write_payload(tmp_path / "p.npz", p)
    r = _run_child([path], tmp_path)
    assert r.returncode == 2 and "desc_b must be" in r.stderr
    assert len(r.stderr.strip().splitlines()) == 1


# ---------------------------------------------------------------------------------------------
# Headless rendering (EGL)
# ---------------------------------------------------------------------------------------------

def test_child_screenshot_egl(scene, tmp_path):
    path = pv.write_payload(tmp_path / "p.npz", _payload(scene))
    png = tmp_path / "shot.png"
    r = _run_child([path, "--screenshot", png, "--backend", "openGL3_egl"], tmp_path)
    _skip_without_egl(r.returncode, r.stderr)
    assert r.returncode == 0, r.stderr
    assert path.exists()  # no --delete-payload: a user's own payload is left alone
    img = _load_rgb(png)
    assert img.shape[0] >= 300 and img.shape[1] >= 300
    assert img.std() > 0.05  # not one flat colour
    fg = ~_background_mask(img)
    assert fg.mean() > 0.05
    # Side by side: there is mesh in the left and in the right third, and a gap of background
    # columns between them.
    cols = fg.any(axis=0)
    w = img.shape[1]
    assert cols[: w // 3].any() and cols[2 * w // 3:].any()
    xs = np.flatnonzero(cols)
    assert np.any(np.diff(xs) > 5), "the two meshes touch or overlap"
    # The enabled descriptor is a colour map, not a single shade: many distinct colours.
    assert len(np.unique(np.round(img[fg], 2), axis=0)) > 50


def test_launch_inspector_screenshot_mode_exits_0_and_cleans_up(scene, tmp_path):
    png = tmp_path / "launch.png"
    proc = pv.launch_inspector(scene["a"], scene["b"], scene["desc_a"], scene["desc_b"],
                               scene["columns"], (scene["dis"], scene["picked"]), scene["matches"],
                               screenshot=png, backend="openGL3_egl")
    assert isinstance(proc, subprocess.Popen)
    tmp = proc.tempdir
    assert tmp.name.startswith(pv.TEMP_PREFIX)
    rc = proc.wait(timeout=CHILD_TIMEOUT)
    if rc == pv.EXIT_NO_BACKEND:
        _skip_without_egl(rc, proc.log_path.read_text(errors="replace"))
    assert rc == 0, proc.log_path.read_text(errors="replace") if proc.log_path.exists() else rc
    assert png.is_file() and _load_rgb(png).std() > 0.05
    deadline = time.monotonic() + 5
    while tmp.exists() and time.monotonic() < deadline:  # the reaper thread removes it
        time.sleep(0.05)
    assert not tmp.exists()


def test_sweep_removes_dirs_of_dead_children(tmp_path):
    dead = tmp_path / (pv.TEMP_PREFIX + "dead")
    dead.mkdir()
    p = subprocess.Popen([sys.executable, "-c", "pass"])
    p.wait()
    (dead / pv.PID_NAME).write_text(str(p.pid))  # a pid that has exited (and been reaped)
    alive = tmp_path / (pv.TEMP_PREFIX + "alive")
    alive.mkdir()
    (alive / pv.PID_NAME).write_text(str(os.getpid()))
    fresh = tmp_path / (pv.TEMP_PREFIX + "fresh")  # no pid yet: a launch in progress
    fresh.mkdir()
    assert pv.sweep_stale_dirs(tmp_path) == [dead]
    assert alive.exists() and fresh.exists()


def test_child_unknown_show_exits_2(scene, tmp_path):
    path = pv.write_payload(tmp_path / "p.npz", _payload(scene))
    r = _run_child([path, "--show", "dep_9", "--screenshot", tmp_path / "x.png"], tmp_path)
    assert r.returncode == 2 and "dep_9" in r.stderr and "dep_0.05" in r.stderr
    assert len(r.stderr.strip().splitlines()) == 1
    with pytest.raises(ParameterError, match="cannot show 'dep_9'"):
        pv.launch_inspector(scene["a"], scene["b"], scene["desc_a"], scene["desc_b"],
                            scene["columns"], show="dep_9")


def _colour_grid(img: np.ndarray, fg: np.ndarray, n: int = 6) -> np.ndarray:
    """(n, n, 3) mean colours of the foreground over an n x n grid of its bounding box."""
    ys, xs = np.nonzero(fg)
    y_edges = np.linspace(ys.min(), ys.max() + 1, n + 1).astype(int)
    x_edges = np.linspace(xs.min(), xs.max() + 1, n + 1).astype(int)
    grid = np.full((n, n, 3), np.nan)
    for r in range(n):
        for c in range(n):
            cell = (slice(y_edges[r], y_edges[r + 1]), slice(x_edges[c], x_edges[c + 1]))
            m = fg[cell]
            if m.sum() > 20:
                grid[r, c] = img[cell][m].mean(axis=0)
    return grid


def test_show_matches_renders_the_transferred_colours(scene, tmp_path):
    # A mirrored map (A's vertex at x goes to B's vertex at -x): with the colours pulled back
    # through it, A must look like B flipped left-right, and not like B itself.
    va, vb = scene["a"].vertices, scene["b"].vertices
    nb = (vb - vb.mean(0)) / 0.8
    mirror = np.argmin((((va * [-1, 1, 1])[:, None, :] - nb[None, :, :]) ** 2).sum(-1), axis=1)
    path = pv.write_payload(tmp_path / "p.npz", _payload(scene, matches=mirror,
                                                         dissimilarity=None))
    png = tmp_path / "matches.png"
    r = _run_child([path, "--screenshot", png, "--backend", "openGL3_egl", "--show", "matches"],
                   tmp_path)
    _skip_without_egl(r.returncode, r.stderr)
    assert r.returncode == 0, r.stderr
    img = _load_rgb(png)
    fg = ~_background_mask(img)
    fg[int(0.75 * img.shape[0]):] = False  # the ground shadows
    half = img.shape[1] // 2
    left, right = fg.copy(), fg.copy()
    left[:, half:] = False
    right[:, :half] = False
    # Chromaticity (colour / brightness) cancels most of the shading, which is not mirrored.
    chroma = img / np.maximum(img.sum(axis=-1, keepdims=True), 1e-3)
    ga, gb = _colour_grid(chroma, left), _colour_grid(chroma, right)
    ok = ~np.isnan(ga).any(-1) & ~np.isnan(gb[:, ::-1]).any(-1) & ~np.isnan(gb).any(-1)
    flipped = np.abs(ga - gb[:, ::-1])[ok].mean()
    straight = np.abs(ga - gb)[ok].mean()
    assert flipped < 0.4 * straight, (flipped, straight)


def _foreground_box(png: Path) -> tuple[int, int]:
    """(height, width) in pixels of the bounding box of what is not background."""
    fg = ~_background_mask(_load_rgb(png))
    rows, cols = np.flatnonzero(fg.any(axis=1)), np.flatnonzero(fg.any(axis=0))
    return int(rows[-1] - rows[0] + 1), int(cols[-1] - cols[0] + 1)


def test_the_inspector_shows_a_z_up_figure_standing_as_the_viewer_does(tmp_path):
    """Defect 7 of issue 17: the inspector showed SCAPE lying down (it had no up axis). With the
    viewer's frames (up axis and view direction of each mesh) a z-up human stands."""
    from types import SimpleNamespace

    from app.model import camera

    V, F = meshgen.human(2)
    V = V @ np.array([[1, 0, 0], [0, 0, 1], [0, -1, 0]], float)        # y up -> z up (a scan)
    assert camera.guess_up(V, F) == "+z"
    human = mesh_from_arrays(V, F, name="human_z_up.off")
    model = SimpleNamespace(up_axis=lambda slot: "+z",
                            view_direction=lambda slot: camera.view_direction(V, "+z"))
    frames = pv.inspector_frames(model)
    assert frames["A"][1] @ [0, 0, 1] > 0.9           # screen up: +z (tilted by the raise)
    boxes = {}
    for name, fr in (("as_is", None), ("framed", frames)):
        payload = pv.build_payload(human, human, None, None, [], frames=fr)
        path = pv.write_payload(tmp_path / f"{name}.npz", payload)
        png = tmp_path / f"{name}.png"
        r = _run_child([path, "--screenshot", png, "--backend", "openGL3_egl"], tmp_path)
        _skip_without_egl(r.returncode, r.stderr)
        assert r.returncode == 0, r.stderr
        boxes[name] = _foreground_box(png)
    h, w = boxes["framed"]
    assert h > 1.1 * w, boxes            # two figures side by side, each standing: tall
    h0, w0 = boxes["as_is"]
    assert h0 < w0, boxes                # without the frame: seen from above the head


def test_a_payload_frame_must_be_a_rotation(scene):
    with pytest.raises(ParameterError, match="a_frame must be a"):
        pv.build_payload(scene["a"], scene["b"], None, None, [], frames={"A": np.ones((3, 3))})


@pytest.mark.gui
def test_the_window_passes_its_views_frames(qtbot, viewer, tmp_path, monkeypatch):
    from viewer_helpers import load_pair

    from app.model import camera

    V, F = meshgen.human(2)
    V = V @ np.array([[1, 0, 0], [0, 0, 1], [0, -1, 0]], float)        # z up
    files = [meshgen.write_off(tmp_path / f"{s}.off", V, F) for s in "ab"]
    load_pair(qtbot, viewer, [str(f) for f in files])
    calls = []
    monkeypatch.setattr(pv, "launch_inspector", lambda *a, **k: calls.append(k) or object())
    viewer.inspect_in_polyscope()
    frames = calls[0]["frames"]
    for slot in "AB":
        eye = viewer.views[slot].current_camera()
        np.testing.assert_allclose(frames[slot], camera.view_basis(
            viewer.model.view_direction(slot), camera.axis_vector("+z")))
        np.testing.assert_allclose(frames[slot][2], eye.direction, atol=1e-6)

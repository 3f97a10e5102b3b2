"""User journeys through the viewer's controller, without Qt or a display: each test is a
sequence of actions a researcher does (open, pick, step δ, lock the range, compute the map,
save and reopen a session, drop a file while a job runs, ...), run start to end on
app.model.controller.ViewerController with the synchronous runner (app.model.runner). The same
journeys through the real window, with real events, are tests/test_app_journeys.py."""
from __future__ import annotations

import json

import numpy as np
import pytest
from meshgen import icosphere

import dep_core
from app.actions import ACTIONS, by_key
from app.model import Parameters, texts
from app.model.camera import Camera
from app.model.colour import ColourSettings
from app.model.controller import Progress, ViewerController
from app.model.runner import SyncRunner

#: Small functional maps: the journeys check what the viewer does, not how good the map is.
MAP_OPTIONS = dep_core.CorrespondenceOptions(k=10, k_final=20)


@pytest.fixture(scope="module")
def cache(tmp_path_factory):
    """One descriptor cache for the journeys: each mesh's DEP is computed once."""
    return dep_core.DescriptorCache(tmp_path_factory.mktemp("cache"))


@pytest.fixture(scope="module")
def files(tmp_path_factory, shapes):
    """Two small meshes with the same vertex order (identity ground truth), and a third."""
    d = tmp_path_factory.mktemp("meshes")
    v, f = icosphere(2)
    v3, f3 = icosphere(1)
    return (shapes.write_off(d / "a.off", v, f),
            shapes.write_off(d / "b.off", shapes.deformed(v), f),
            shapes.write_off(d / "c.off", v3 * 2.0, f3))


class Told:
    """What the controller told the user: messages, errors, progress."""

    def __init__(self, c: ViewerController):
        self.info, self.errors, self.progress = [], [], []
        c.events.info.connect(self.info.append)
        c.events.error.connect(lambda title, msg: self.errors.append((title, msg)))
        c.events.progress.connect(self.progress.append)


def make(cache, hold: bool = False) -> tuple[ViewerController, Told]:
    c = ViewerController(SyncRunner(hold=hold), SyncRunner(hold=hold), cache=cache)
    c.map_options = MAP_OPTIONS
    return c, Told(c)


def open_pair(c, files) -> None:
    assert c.open_mesh("A", files[0]) and c.open_mesh("B", files[1])


def enabled(c, key: str) -> bool:
    spec = by_key()[key]
    return spec.enabled(c) if spec.enabled else True


# ------------------------------------------------------------------------------- journeys
def test_open_pick_step_pick_again(cache, files):
    """Open a pair -> both descriptors computed -> pick -> step δ -> pick again: the heatmap,
    the best match and the plot follow every action."""
    c, told = make(cache)
    open_pair(c, files)
    m = c.model
    assert m.missing() == [] and not told.errors
    c.pick("A", 10)
    d = m.dissimilarity_map("B")
    assert m.displayed()["B"].values is d and m.best_match()[1] == int(np.argmin(d))
    plot = texts.plot_content(m)
    assert plot.mode == "curves" and plot.current == m.scales()[0]
    m.set_scale_index(5)
    assert texts.plot_content(m).current == m.scales()[5]
    np.testing.assert_array_equal(m.displayed()["A"].values, m.result("A").values[:, 5])
    c.pick("B", 40)
    assert m.best_match()[0] == "A" and texts.plot_content(m).labels[0] == "picked B:40"


def test_lock_over_delta_while_columns_arrive(cache, files):
    """Lock over δ, then the columns of a computation arrive one by one: after each, the
    range is that of every column there so far (it stayed that of the first)."""
    c, _told = make(None)      # no cache: the columns arrive from a real computation
    m = c.model
    m.set_colour(ColourSettings(mode="minmax", lock=True))
    seen = []

    def check(slot, _kind, q):
        vals = m.values(slot)
        arrived = vals[:, :q + 1]
        seen.append((m.displayed()[slot].clim, (np.nanmin(arrived), np.nanmax(arrived))))

    m.events.column.connect(check)
    assert c.open_mesh("A", files[0])
    assert len(seen) == m.n_columns()
    for clim, want in seen:
        assert clim == pytest.approx(want)
    assert seen[-1][0] != seen[0][0]         # the range did move with the columns


def test_map_session_reopens_with_the_same_map(cache, files, tmp_path):
    """Compute the map, show its error, save the session -> reopen it elsewhere: the same
    map, shown the same way (it reopened as DEP plus heatmap, silently)."""
    c, _ = make(cache)
    open_pair(c, files)
    assert c.load_ground_truth(kind="identity") and c.compute_correspondence()
    c.set_map_error(True)
    m = c.model
    assert m.show_map and m.map_view == "error"
    path = tmp_path / "s.dep.json"
    assert c.save_session(str(path))
    assert json.loads(path.read_text())["correspondence"] is True
    c2, told2 = make(cache)
    assert c2.open_session(str(path)) and not told2.errors
    m2 = c2.model
    assert m2.correspondence is not None and m2.show_map and m2.map_view == "error"
    np.testing.assert_array_equal(m2.correspondence.target, m.correspondence.target)
    np.testing.assert_allclose(m2.displayed()["A"].values, m.displayed()["A"].values)


def test_version_1_session_with_a_map_shown_still_opens_and_restores_it(cache, files,
                                                                        tmp_path):
    c, _ = make(cache)
    open_pair(c, files)
    assert c.compute_correspondence()
    d = json.loads(__import__("app.model.files", fromlist=["x"]).session_json(
        c.session_state()))
    d["version"] = 1
    del d["correspondence"]
    path = tmp_path / "old.json"
    path.write_text(json.dumps(d))
    c2, told = make(cache)
    assert c2.open_session(str(path)) and not told.errors
    assert c2.model.show_map and c2.model.correspondence is not None


def test_session_says_what_it_could_not_restore(cache, files, tmp_path, monkeypatch):
    """A session's map whose descriptors cannot be computed: the user is told, the rest is
    restored."""
    c, _ = make(cache)
    open_pair(c, files)
    c.pick("A", 3)
    assert c.compute_correspondence()
    path = tmp_path / "s.json"
    assert c.save_session(str(path))

    def fail(*_a, **_k):
        raise dep_core.DepError("no memory for this")

    c2, told = make(None)
    monkeypatch.setattr(dep_core, "compute_descriptor", fail)
    assert c2.open_session(str(path))
    assert c2.model.pick == ("A", 3) and c2.model.correspondence is None
    assert any("could not be restored" in t for t in told.info)


def test_complete_session_round_trip(cache, files, tmp_path):
    """Pick, δ, landmarks, colours, rendering, up axis and cameras come back as saved."""
    c, _ = make(cache)
    open_pair(c, files)
    m = c.model
    c.pick("B", 7)
    m.set_scale_index(9)
    m.add_landmark("A", 1)
    m.set_colormap("plasma")
    m.set_colour(ColourSettings(mode="manual", vmin=0.1, vmax=0.9, log=True))
    m.set_up("-z")
    c.set_rendering(style="wireframe", flat=True, backface=False)
    cam = Camera((1.0, 2.0, 3.0), (0.0, 0.0, 0.0), (0.0, 0.0, 1.0), (0.1, -0.1))
    c.cameras.cameras.update(A=cam, B=cam)
    path = tmp_path / "s.json"
    assert c.save_session(str(path))
    c2, _ = make(cache)
    applied = []
    c2.events.cameras.connect(applied.append)
    assert c2.open_session(str(path))
    m2 = c2.model
    assert (m2.pick, m2.scale_index, m2.landmarks, m2.colormap, m2.colour, m2.up) == \
        (("B", 7), 9, [("A", 1)], "plasma", m.colour, "-z")
    assert c2.rendering == c.rendering and applied == [{"A": cam, "B": cam}]


def test_drop_a_file_during_a_compute(cache, files):
    """A's descriptor is computing when another file is dropped on A: the old job stops
    without a word, the new mesh's descriptor is computed, nothing of the old one stays."""
    c, told = make(None)
    m = c.model
    dropped = []

    def drop_once(slot, _kind, q):
        if q == 2 and not dropped:
            dropped.append(q)
            assert c.open_mesh("A", files[2])

    m.events.column.connect(drop_once)
    assert c.open_mesh("A", files[0])
    assert dropped and not told.errors
    assert m.paths["A"] == files[2] and m.result("A") is not None
    assert m.result("A").values.shape[0] == m.meshes["A"].n_vertices == 42


def test_change_parameters_with_a_map_shown(cache, files):
    """New parameters while the map is shown: the map is dropped (never shown stale), the
    descriptors are recomputed for them, and F6 computes the map again."""
    c, _ = make(cache)
    open_pair(c, files)
    assert c.compute_correspondence() and c.model.show_map
    assert c.apply_parameters(Parameters(num_scales=4))
    m = c.model
    assert m.correspondence is None and not m.show_map
    assert m.result("A").values.shape[1] == 4 and enabled(c, "fmap")
    assert not enabled(c, "show_map")
    assert c.compute_correspondence() and m.correspondence.inputs.sources[0][0] is \
        m.result("A")


def test_a_bad_file_changes_nothing(cache, files, tmp_path):
    c, told = make(cache)
    open_pair(c, files)
    bad = tmp_path / "bad.off"
    bad.write_text("OFF\n3 1 0\n0 0 0\n")
    before = c.model.meshes["A"]
    assert not c.open_mesh("A", str(bad))
    assert c.model.meshes["A"] is before and len(told.errors) == 1
    assert str(bad) in told.errors[0][1] and c.status_error == told.errors[0][1]
    c.pick("A", 0)                       # the user acts: the error leaves the status line
    assert c.status_error is None


def test_errors_carry_one_unit_everywhere(cache, files):
    """Ground truth -> pick -> landmark -> map: the pick's, the landmark's and the map's
    errors all say /√area (only the map's did)."""
    c, _ = make(cache)
    open_pair(c, files)
    assert c.load_ground_truth(kind="identity")
    c.pick("A", 12)
    m = c.model
    line = texts.pick_status(m)
    assert f"geodesic error <b>{texts.error_text(m.match_error())}</b>" in line
    assert texts.ERROR_UNIT in line
    assert c.compute_correspondence()
    assert f"({texts.ERROR_UNIT})" not in texts.map_status(m) and texts.ERROR_UNIT in \
        texts.map_status(m)
    from app.landmarks_panel import COLUMNS

    assert texts.ERROR_UNIT in COLUMNS[-1]


def test_landmarks_save_clear_load(cache, files, tmp_path):
    c, told = make(cache)
    open_pair(c, files)
    assert not c.add_landmark()                       # nothing picked: said, not failed
    c.pick("A", 5)
    assert c.add_landmark()
    assert c.go_to_vertex("B", 9, landmark=True)
    path = tmp_path / "lm.csv"
    assert c.save_landmarks(str(path)) and path.read_text() == "slot,vertex\nA,5\nB,9\n"
    c.model.clear_landmarks()
    assert not enabled(c, "landmarks_save")
    assert c.load_landmarks(str(path)) and c.model.landmarks == [("A", 5), ("B", 9)]
    bad = tmp_path / "bad.csv"
    bad.write_text("slot,vertex\nA,100000\n")
    assert not c.load_landmarks(str(bad)) and c.model.landmarks == [("A", 5), ("B", 9)]
    assert "bad.csv" in told.errors[-1][1]


def test_exports_equal_the_library(cache, files, tmp_path):
    c, _ = make(cache)
    open_pair(c, files)
    assert not enabled(c, "exp_fmap")
    out, ref = tmp_path / "a.csv", tmp_path / "ref.csv"
    assert c.export_descriptors("A", str(out))
    dep_core.export_descriptors(str(ref), c.model.meshes["A"], c.model.result("A"))
    assert out.read_text() == ref.read_text()
    assert not c.export_dissimilarity(str(tmp_path / "d.csv"))     # no pick yet
    c.pick("A", 3)
    assert c.export_dissimilarity(str(tmp_path / "d.csv"))
    assert c.export_matches(str(tmp_path / "nn.csv"))
    assert c.compute_correspondence() and enabled(c, "exp_fmap")
    assert c.export_correspondence(str(tmp_path / "map.csv"))
    rows = (tmp_path / "map.csv").read_text().splitlines()
    assert len(rows) == 1 + c.model.meshes["A"].n_vertices
    assert not c.export_descriptors("A")       # no path and nobody to ask: nothing written


def test_correspondence_progress_is_honest_to_the_end(cache, files):
    """With a ground truth, the map's error is the job's last stage: the progress says so,
    and it never reads 100 % while B's geodesics are still running."""
    c, told = make(cache)
    open_pair(c, files)
    assert c.load_ground_truth(kind="identity")
    told.progress.clear()
    assert c.compute_correspondence()
    shown = [p for p in told.progress if p is not None]
    stages = [p.stage for p in shown]
    assert any("geodesic error of the map" in s for s in stages)
    error_part = [p.fraction for p in shown if "geodesic error" in p.stage]
    assert all(0.7 <= f < 1.0 for f in error_part)
    assert all(p.fraction <= 0.7 + 1e-9 for p in shown if "geodesic error" not in p.stage)
    assert told.progress[-1] is None            # hidden once the job is done
    err = c.model.map_error()
    ref = c.model.correspondence.correspondence.errors(c.model.meshes["B"],
                                                       c.model.ground_truth["A"])
    np.testing.assert_allclose(err, ref)


def test_actions_follow_the_model(cache, files):
    """The action table's enabled-when predicates over a session's life."""
    c, _ = make(cache)
    assert not any(enabled(c, k) for k in ("fmap", "show_map", "exp_a", "session_save",
                                           "look_pick", "gt_identity"))
    assert c.open_mesh("A", files[0])
    assert enabled(c, "session_save") and enabled(c, "exp_a") and not enabled(c, "fmap")
    assert c.open_mesh("B", files[1])
    assert enabled(c, "fmap") and enabled(c, "gt_identity") and not enabled(c, "look_truth")
    c.pick("A", 1)
    assert enabled(c, "look_pick") and enabled(c, "look_best")
    assert c.compute_correspondence()
    assert enabled(c, "show_map") and by_key()["show_map"].checked(c)
    assert enabled(c, "map_error") and not by_key()["map_error"].checked(c)
    # only checkable actions ever get triggered's bool (matched pairs took it as n_lines)
    assert {a.key for a in ACTIONS if a.checkable} == {"link", "show_map", "map_error",
                                                       "flat", "backface"}


def test_another_descriptor_then_back(cache, files):
    """HKS for the map and the heatmap, then DEP again at the scale it was left at."""
    c, _ = make(cache)
    open_pair(c, files)
    m = c.model
    m.set_scale_index(4)
    c.set_kind("hks")
    assert m.missing() == [] and m.result("A").spec.kind == "hks"
    assert m.scale_label().startswith("HKS t = ")
    c.set_kind("dep")
    assert m.scale_index == 4


def test_cancel_before_it_runs_then_compute_again(cache, files):
    c, told = make(cache, hold=True)
    assert c.open_mesh("A", files[0])
    assert c.runner.busy
    c.cancel_computation()
    assert not c.runner.busy and c.model.result("A") is None
    assert "cancelled" in told.info[-1]
    c.compute_missing()
    c.runner.run_all()
    assert c.model.result("A") is not None and told.progress[-1] is None


def test_a_failing_job_is_one_error_and_the_others_go_on(files, monkeypatch):
    real = dep_core.compute_descriptor

    def flaky(mesh, spec, **kw):
        if mesh.n_vertices == 162 and not flaky.failed:
            flaky.failed = True
            raise dep_core.DepError("the budget is too small")
        return real(mesh, spec, **kw)

    flaky.failed = False
    monkeypatch.setattr(dep_core, "compute_descriptor", flaky)
    c, told = make(None)
    open_pair(c, files)
    assert [t for t, _ in told.errors] == ["Computation failed"]
    assert "mesh A" in told.errors[0][1] and c.model.result("B") is not None
    assert not c.model.has_partial("A")
    c.compute_missing()
    assert c.model.result("A") is not None


def test_demo_pair_opens_with_its_ground_truth_and_a_pick(cache):
    from app.script import DEMO_PAIR

    c, told = make(cache)
    assert c.open_demo(DEMO_PAIR) and not told.errors
    m = c.model
    assert m.ground_truth is not None and m.pick is not None and m.pick[0] == "A"
    assert c.session_state().ground_truth == {"kind": "identity", "paths": []}


def test_progress_reaches_the_window_as_values(cache, files):
    """Each job's bar rises from 0: the DEP job's, then its follow-up's (the map's basis)."""
    c, told = make(None)
    assert c.open_mesh("A", files[0])
    shown = [p for p in told.progress if isinstance(p, Progress)]
    assert list(dict.fromkeys(p.label for p in shown)) == ["A · DEP", "A · map basis"]
    assert [p.label for p in shown] == sorted(p.label for p in shown)   # one after the other
    for label in ("A · DEP", "A · map basis"):
        fractions = [p.fraction for p in shown if p.label == label]
        assert fractions[0] == 0.0 and fractions == sorted(fractions)
    assert told.progress[-1] is None


def test_session_keeps_the_map_options(cache, files, tmp_path):
    """Compute the map with options of one's own, save the session -> reopen it in a viewer
    with other options: the map is computed again with the session's options (a reopened map
    used the viewer's defaults plus the session's landmarks), and the landmarks stay the
    session's own list. A version 2 session (no options) opens with the viewer's options."""
    c, told = make(cache)
    c.map_options = dep_core.CorrespondenceOptions(k=(12,), k_final=16, zoomout_step=2,
                                                   orientation="none", w_lap=0.3)
    open_pair(c, files)
    c.model.add_landmark("A", 4)
    c.model.add_landmark("B", 4)
    assert c.compute_correspondence() and not told.errors
    path = tmp_path / "s.dep.json"
    assert c.save_session(str(path))
    d = json.loads(path.read_text())
    assert d["version"] == 3 and d["map_options"]["k"] == [12] and \
        d["map_options"]["w_lap"] == 0.3 and "landmarks" not in d["map_options"]
    c2, told2 = make(cache)
    assert c2.map_options == MAP_OPTIONS
    assert c2.open_session(str(path)) and not told2.errors
    assert c2.map_options == c.map_options
    np.testing.assert_array_equal(c2.model.correspondence.target,
                                  c.model.correspondence.target)
    assert c2.model.landmark_pairs() == c.model.landmark_pairs() == ((4, 4),)
    del d["map_options"]
    d["version"] = 2
    old = tmp_path / "v2.json"
    old.write_text(json.dumps(d))
    c3, told3 = make(cache)
    assert c3.open_session(str(old)) and not told3.errors
    assert c3.map_options == MAP_OPTIONS


def test_session_with_bad_map_options_is_one_error_naming_the_file(cache, files, tmp_path):
    c, _ = make(cache)
    open_pair(c, files)
    path = tmp_path / "s.json"
    assert c.save_session(str(path))
    d = json.loads(path.read_text())
    d["map_options"]["orientation"] = "sideways"
    path.write_text(json.dumps(d))
    c2, told = make(cache)
    assert not c2.open_session(str(path))
    assert len(told.errors) == 1 and str(path) in told.errors[0][1] and \
        "sideways" in told.errors[0][1]
    assert c2.model.meshes["A"] is None

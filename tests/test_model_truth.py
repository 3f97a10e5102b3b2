"""Sparse ground truth (app/model/truth.py and app/truth_marks.py): which vertices have a true
match, shown as points, and snapping a pick to the nearest one (defect 8 of issue 17: with a .vts
pair of 900 of 5,000 vertices most clicks said "no ground truth" and nothing showed where one
was)."""
from __future__ import annotations

import numpy as np
import pytest

from app.model.truth import coverage_text, is_sparse, nearest_with_truth, truth_vertices

#: Every 6th vertex has a true match: 107 of the 642 of the test sphere.
STEP = 6


def test_the_vertices_with_a_match_and_the_nearest_one(sphere_pair):
    V = sphere_pair[0].vertices
    lookup = np.full(len(V), -1)
    lookup[::STEP] = np.arange(0, len(V), STEP)
    have = truth_vertices(lookup)
    np.testing.assert_array_equal(have, np.arange(0, len(V), STEP))
    assert is_sparse(lookup) and not is_sparse(np.arange(len(V)))
    for i in (1, 100, 641):
        j, d = nearest_with_truth(V, lookup, i)
        assert lookup[j] >= 0
        brute = np.linalg.norm(V[have] - V[i], axis=1)
        assert d == pytest.approx(brute.min()) and j == have[np.argmin(brute)]
    assert nearest_with_truth(V, lookup, 12) == (12, 0.0)
    assert nearest_with_truth(V, np.full(len(V), -1), 3) is None
    assert coverage_text({"A": lookup}, {"A": len(V)}) == \
        f"{len(have)} of 642 vertices of A have a true match"
    assert coverage_text({"A": np.arange(4)}, {"A": 4}) == ""


def write_vts(tmp_path, indices) -> tuple[str, str]:
    """A .vts pair (1-based, line k of A's file <-> line k of B's): vertex i <-> vertex i."""
    text = "".join(f"{i + 1}\n" for i in indices)
    pa, pb = tmp_path / "a.vts", tmp_path / "b.vts"
    pa.write_text(text)
    pb.write_text(text)
    return str(pa), str(pb)


@pytest.mark.gui
def test_sparse_truth_is_shown_and_picks_snap_to_it(qtbot, viewer, sphere_files, tmp_path):
    from viewer_helpers import load_pair

    load_pair(qtbot, viewer, sphere_files)
    marks = viewer.truth_marks
    assert not marks.show.isEnabled() and not marks.snap.isEnabled()
    covered = np.arange(0, 642, STEP)
    assert viewer.controller.load_ground_truth(*write_vts(tmp_path, covered), kind="vts")
    assert "107 of 642 vertices of A" in viewer.info.text()
    # a partial ground truth turns the points on: one pale point per covered vertex
    assert marks.show.isEnabled() and marks.show.isChecked()
    for slot in "AB":
        actor = viewer.views[slot].plotter.actors["truth-points"]
        np.testing.assert_allclose(actor.mapper.dataset.points,
                                   viewer.model.meshes[slot].vertices[covered])
    # a click without a true match names the nearest vertex that has one
    viewer.on_vertex_picked("A", 1)
    assert viewer.model.true_match() is None
    j, _d = nearest_with_truth(viewer.model.meshes["A"].vertices, viewer.model.ground_truth["A"],
                               1)
    assert f"no ground truth here (nearest: A:{j}," in viewer.info.text()
    # snapping: the same click picks that vertex, and its true match is shown
    marks.snap.setChecked(True)
    viewer.on_vertex_picked("A", 1)
    assert viewer.model.pick == ("A", j) and viewer.model.true_match() == ("B", j)
    assert viewer.views["B"].marker_shown("truth")
    # the points can be hidden; they go with the ground truth
    marks.show.setChecked(False)
    assert "truth-points" not in viewer.views["A"].plotter.actors
    marks.show.setChecked(True)
    viewer.model.clear_ground_truth()
    assert "truth-points" not in viewer.views["A"].plotter.actors
    assert not marks.snap.isChecked() and not marks.show.isEnabled()


@pytest.mark.gui
def test_a_complete_truth_leaves_the_points_off(qtbot, viewer, sphere_files):
    from viewer_helpers import load_pair

    load_pair(qtbot, viewer, sphere_files)
    assert viewer.controller.load_ground_truth(kind="identity")
    assert viewer.truth_marks.show.isEnabled() and not viewer.truth_marks.show.isChecked()
    assert "truth-points" not in viewer.views["A"].plotter.actors

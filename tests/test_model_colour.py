"""Shared or per-mesh colour ranges (app/model/colour.py and the model's range groups): a shared
range that would squeeze one mesh into a few colours is split (defect 10 of issue 17: a fandisk
beside foot bones, both in one range, came out all purple)."""
from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from meshgen import icosphere

import dep_core
from app.model import Parameters, ViewerModel
from app.model.colour import SHARE_MIN_SPAN, ColourSettings, colour_range, too_far_apart


@pytest.fixture(scope="module")
def dissimilar(shapes):
    """A sphere pair whose B descriptor is squeezed to a tenth of its spread and moved up: the
    two DEP ranges touch but one would fill a sliver of a shared range."""
    v, f = icosphere(2)
    a = dep_core.mesh_from_arrays(v, f, name="a")
    b = dep_core.mesh_from_arrays(shapes.deformed(v), f, name="b")
    spec = Parameters().spec("dep")
    ra, rb = (dep_core.compute_descriptor(m, spec) for m in (a, b))
    return a, b, ra, dataclasses.replace(rb, values=squeeze(rb.values)), rb


def squeeze(values: np.ndarray) -> np.ndarray:
    """A tenth of the spread, starting where the values end."""
    lo, hi = np.nanmin(values), np.nanmax(values)
    return hi + (values - lo) * 0.1


def model_of(a, b, ra, rb) -> ViewerModel:
    m = ViewerModel()
    m.set_mesh("A", a, "a.off")
    m.set_mesh("B", b, "b.off")
    assert m.set_result("A", "dep", ra, a) and m.set_result("B", "dep", rb, b)
    m.set_scale_index(5)
    return m


def test_too_far_apart_is_about_each_mesh_s_share_of_the_colours():
    assert too_far_apart([(0.0, 1.0), (0.0, SHARE_MIN_SPAN * 0.9)])
    assert not too_far_apart([(0.0, 1.0), (0.0, SHARE_MIN_SPAN * 1.1)])
    assert too_far_apart([(0.0, 1.0), (5.0, 6.0)])               # disjoint
    assert not too_far_apart([(0.0, 1.0), None])
    # on a log scale, decades count
    assert not too_far_apart([(1.0, 1000.0), (1.0, 10.0)], log=True)
    assert too_far_apart([(1.0, 1000.0), (1.0, 10.0)], log=False)


def test_a_shared_range_is_split_when_one_mesh_would_be_one_colour(dissimilar):
    a, b, ra, rb, _ = dissimilar
    m = model_of(a, b, ra, rb)
    assert m.shared_range                                          # the default
    shown = m.displayed()
    own = {s: colour_range(shown[s].values, m.colour) for s in "AB"}
    assert shown["A"].clim == own["A"] and shown["B"].clim == own["B"]
    assert shown["A"].clim != shown["B"].clim
    note = m.range_note()
    assert "too far apart" in note and "A " in note and "B " in note
    # comparable ranges stay shared, and say nothing
    m2 = model_of(a, b, ra, dissimilar[4])
    s2 = m2.displayed()
    assert s2["A"].clim == s2["B"].clim and m2.range_note() == ""
    # per-mesh chosen by the user, or a manual range: no note
    m.set_shared_range(False)
    assert m.range_note() == ""
    m.set_shared_range(True)
    m.set_colour(ColourSettings(mode="manual", vmin=0.5, vmax=2.0))
    assert m.range_note() == "" and m.displayed()["A"].clim == m.displayed()["B"].clim


def test_the_split_holds_over_delta_when_the_range_is_locked(dissimilar):
    a, b, ra, rb, _ = dissimilar
    m = model_of(a, b, ra, rb)
    m.set_colour(ColourSettings(lock=True))
    clims = set()
    for k in (0, 7, 15):
        m.set_scale_index(k)
        shown = m.displayed()
        assert shown["A"].clim != shown["B"].clim
        clims.add(shown["B"].clim)
    assert len(clims) == 1                                        # locked: one range for B


@pytest.mark.gui
def test_the_window_says_the_range_is_per_mesh(qtbot, viewer, sphere_files):
    from viewer_helpers import load_pair

    from app.model.colour import SPLIT_LABEL

    load_pair(qtbot, viewer, sphere_files)
    viewer.refresh()
    assert viewer.range_split.text() == ""
    m = viewer.model
    rb = dataclasses.replace(m.result("B"), values=squeeze(m.result("B").values))
    assert m.set_result("B", "dep", rb, m.meshes["B"])
    viewer.refresh()
    assert viewer.range_split.text() == SPLIT_LABEL
    assert "too far apart" in viewer.range_split.toolTip()
    assert viewer.minimumSizeHint().width() <= 900             # the window still fits 900 px
    ranges = [tuple(viewer.views[s].actor.mapper.scalar_range) for s in "AB"]
    assert ranges[0] != ranges[1]

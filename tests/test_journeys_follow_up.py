"""The map's basis as the follow-up of a DEP job (issue 19 item 2), journeys through the
controller on the synchronous runner: the DEP result is delivered first, then the follow-up
makes the mesh's basis from the geodesics the DEP job kept, and Compute correspondence computes
no geodesics; a new mesh, new parameters or Cancel during the follow-up stop it and the later
map is still right; a map asked for during the follow-up waits for it. The same through the
real window: tests/test_app_fmap.py."""
from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest
from meshgen import icosphere
from spies import count_calls

import dep_core
from app.model import Parameters
from app.model.controller import ViewerController
from app.model.runner import SyncRunner

MAP_OPTIONS = dep_core.CorrespondenceOptions(k=10, k_final=20)


@pytest.fixture(scope="module")
def files(tmp_path_factory, shapes):
    d = tmp_path_factory.mktemp("meshes")
    v, f = icosphere(2)
    return (shapes.write_off(d / "a.off", v, f),
            shapes.write_off(d / "b.off", shapes.deformed(v), f),
            shapes.write_off(d / "c.off", shapes.deformed(v) * 1.1, f))


@pytest.fixture
def counted(monkeypatch):
    """Calls of the geodesics, the eigensolver and the map's basis, by name; ``calls['log']``
    says, per call of the basis, whether the slot's DEP result was in the model already."""
    from dep_core.core import geodesics, spectral

    calls: dict = {"log": []}

    count_calls(monkeypatch, calls, geodesics, "geodesic_distances")
    count_calls(monkeypatch, calls, spectral, "eigenpairs")
    count_calls(monkeypatch, calls, dep_core, "correspondence_basis")
    return calls


def make(hold: bool = False):
    """A controller on synchronous runners, no cache (each DEP computes its geodesics)."""
    c = ViewerController(SyncRunner(hold=hold), SyncRunner(), cache=None)
    c.map_options = MAP_OPTIONS
    info, errors = [], []
    c.events.info.connect(info.append)
    c.events.error.connect(lambda title, msg: errors.append(msg))
    return c, info, errors


def during_follow_up(c, slot: str, action) -> list:
    """Do ``action()`` once, at the first progress of ``slot``'s follow-up; returns the
    progress seen, for checks."""
    seen = []

    def on(p):
        seen.append(p)
        if p is not None and p.label == f"{slot} · map basis" and not done:
            done.append(True)
            action()
    done: list = []
    c.events.progress.connect(on)
    return seen


def from_scratch(c):
    """The map the pipeline makes with nothing kept, from the model's descriptors."""
    m = c.model
    inputs = m.correspondence_inputs()
    return dep_core.compute_correspondence(m.meshes["A"], m.meshes["B"], inputs.desc_a,
                                           inputs.desc_b, MAP_OPTIONS).target


def test_the_dep_result_comes_first_then_the_basis_then_a_map_without_geodesics(
        files, counted):
    c, info, errors = make()
    stages = during_follow_up(c, "A", lambda: counted["log"].append(
        c.model.result("A") is not None))
    assert c.open_mesh("A", files[0])
    # the follow-up ran after the DEP result was in the model, with its own bar from 0
    assert counted["log"] == [True]
    bar = [p for p in stages if p is not None and p.label == "A · map basis"]
    assert bar[0].fraction == 0.0 and all(p.stage.startswith("A: for the map") for p in bar[1:])
    assert c.model.map_basis("A", MAP_OPTIONS) is not None and not c.busy
    assert c.model.map_basis("A", MAP_OPTIONS).mesh is c.model.meshes["A"]
    assert info[-1].startswith("DEP of A ready")     # the status line stays the user's
    assert c.open_mesh("B", files[1])
    assert counted["geodesic_distances"] == 2 and counted["correspondence_basis"] == 2
    counted.clear()
    assert c.compute_correspondence() and not errors
    assert "geodesic_distances" not in counted and "eigenpairs" not in counted
    np.testing.assert_array_equal(c.model.correspondence.target, from_scratch(c))


def test_a_new_mesh_during_the_follow_up_stops_it_and_the_map_is_right(files, counted):
    """Open A -> during A's follow-up open B: B's DEP starts at once (A's follow-up cancelled,
    its geodesics dropped); the map then computes A's geodesics itself, and it is right."""
    c, _info, errors = make()
    order = []
    c.model.events.descriptor.connect(lambda *a: order.append(("descriptor", a)))
    during_follow_up(c, "A", lambda: (order.append("open B"), c.open_mesh("B", files[1])))
    assert c.open_mesh("A", files[0])
    assert "open B" in order and c.model.result("B") is not None
    assert c.model.map_basis("A", MAP_OPTIONS) is None          # stopped, not made
    assert c.model.map_basis("B", MAP_OPTIONS) is not None      # B's own ran to its end
    assert c._follow_ups == {} and not c.busy
    counted.clear()
    assert c.compute_correspondence() and not errors
    assert counted["geodesic_distances"] == 1                    # A's, B's was kept
    np.testing.assert_array_equal(c.model.correspondence.target, from_scratch(c))


def test_new_parameters_during_the_follow_up_stop_it_and_make_a_new_one(files, counted):
    c, _info, errors = make()
    assert c.open_mesh("B", files[1])
    new = Parameters(num_scales=4)
    during_follow_up(c, "A", lambda: c.apply_parameters(new))
    assert c.open_mesh("A", files[0])
    m = c.model
    assert m.params == new and m.result("A").values.shape[1] == 4
    assert m.result("B").values.shape[1] == 4
    # the new DEP jobs' geodesics made new bases (the stopped one did not count)
    assert m.map_basis("A", MAP_OPTIONS) is not None and m.map_basis("B", MAP_OPTIONS)
    counted.clear()
    assert c.compute_correspondence() and not errors
    assert "geodesic_distances" not in counted
    np.testing.assert_array_equal(m.correspondence.target, from_scratch(c))


def test_cancel_during_the_follow_up(files, counted):
    c, info, errors = make()
    during_follow_up(c, "A", c.cancel_computation)
    assert c.open_mesh("A", files[0])
    assert c.model.result("A") is not None and c.model.map_basis("A") is None
    assert info[-1] == "The map's basis was cancelled (the map will compute it)."
    assert c.progress is None and not c.busy and not errors
    assert c.open_mesh("B", files[1])
    counted.clear()
    assert c.compute_correspondence() and not errors
    assert counted["geodesic_distances"] == 1
    np.testing.assert_array_equal(c.model.correspondence.target, from_scratch(c))


def test_a_map_asked_during_the_follow_up_waits_for_it(files, counted):
    """Both meshes opened at once (as the demo and sessions do): DEP A, DEP B, then the two
    follow-ups; F6 during A's follow-up waits for both, and the map computes no geodesics;
    Cancel instead drops the waiting map with them."""
    c, info, errors = make(hold=True)
    said = []
    during_follow_up(c, "A", lambda: said.append(c.compute_correspondence()))
    assert c.open_mesh("A", files[0]) and c.open_mesh("B", files[1])
    assert [j.kind for j in c.runner.pending] == ["dep", "dep"]
    c.runner.run_all()
    assert said == [True] and any("once the map's basis of A and B" in s for s in info)
    assert c.model.correspondence is not None and not errors and not c.map_busy
    assert counted["geodesic_distances"] == 2 and counted["correspondence_basis"] == 2
    for s in "AB":
        assert c.model.correspondence.inputs.bases[["A", "B"].index(s)] is \
            c.model.map_basis(s, MAP_OPTIONS)
    np.testing.assert_array_equal(c.model.correspondence.target, from_scratch(c))
    # the same, cancelled while the map waits: no map, no basis, nothing left running
    c, info, errors = make(hold=True)
    during_follow_up(c, "A", lambda: (c.compute_correspondence(), c.cancel_computation()))
    assert c.open_mesh("A", files[0]) and c.open_mesh("B", files[1])
    c.runner.run_all()
    assert c.model.correspondence is None and not c.busy and not c.map_busy and not errors
    assert info[-1] == "Correspondence cancelled (F6 computes it again)."


def test_a_waiting_follow_up_is_dropped_over_the_memory_budget(files, counted, monkeypatch):
    """A's follow-up waits behind B's DEP with A's geodesics: when those and B's N x N work
    would exceed the memory budget together, it is dropped (B's, with nothing ahead, runs)."""
    n = 162                                                     # icosphere(2)
    monkeypatch.setattr(dep_core, "memory_budget",
                        lambda: n * n * 4 + dep_core.estimate_bytes(n) - 1)
    c, _info, errors = make(hold=True)
    assert c.open_mesh("A", files[0]) and c.open_mesh("B", files[1])
    c.runner.run_all()
    assert c.model.map_basis("A") is None and c.model.map_basis("B") is not None
    assert counted["correspondence_basis"] == 1 and not errors
    monkeypatch.undo()


def test_a_basis_of_another_mesh_or_other_geodesics_is_never_used(files):
    c, _info, errors = make()
    assert c.open_mesh("A", files[0]) and c.open_mesh("B", files[1])
    m = c.model
    basis_a = m.map_basis("A", MAP_OPTIONS)
    assert basis_a is not None
    heat = replace(MAP_OPTIONS, geodesic="heat")
    assert m.map_basis("A", heat) is None                       # made from Dijkstra's
    assert m.correspondence_inputs(heat).bases == (None, None)
    assert not m.set_map_basis("B", basis_a, MAP_OPTIONS)       # A's mesh is not B's
    assert m.map_basis("B", MAP_OPTIONS) is not basis_a
    assert c.open_mesh("A", files[2])                           # a new mesh: a new basis
    assert m.map_basis("A", MAP_OPTIONS) is not basis_a
    assert m.map_basis("A", MAP_OPTIONS).mesh is m.meshes["A"] and not errors
    # DEP with heat geodesics keeps nothing for a Dijkstra map
    assert c.apply_parameters(Parameters(geodesic="heat"))
    assert not c._follow_ups and not errors


def test_the_geodesics_are_freed_when_the_follow_up_ends(files, monkeypatch):
    """No reference to A's N x N geodesics outlives its follow-up, not even one that only a
    garbage-collection pass would free (a cycle through the DEP product held them while
    B's DEP made its own: two matrices in memory)."""
    import gc
    import weakref

    real, held = dep_core.correspondence_basis, []

    def spy(mesh, options, *, distances=None, **kw):
        held.append(weakref.ref(distances))
        return real(mesh, options, distances=distances, **kw)
    monkeypatch.setattr(dep_core, "correspondence_basis", spy)
    c, _info, errors = make()
    gc.collect()
    gc.disable()
    try:
        assert c.open_mesh("A", files[0])
        assert len(held) == 1 and held[0]() is None
    finally:
        gc.enable()
    assert c.model.map_basis("A", MAP_OPTIONS) is not None and not errors

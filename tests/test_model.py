"""The viewer's model (app.model) without Qt or a display: every setter and its events, the
derived values against dep_core called directly, the stale-state rules, the jobs and the one
error ladder, and an import of app.model with PySide6 blocked."""
from __future__ import annotations

import dataclasses
import subprocess
import sys
import textwrap
from pathlib import Path

import numpy as np
import pytest
from meshgen import icosphere

import dep_core
from app.model import (
    COLORMAPS,
    MapInputs,
    Parameters,
    Shown,
    ViewerModel,
    correspondence_job,
    descriptor_job,
    estimate,
    failure_message,
    finite_range,
    pattern,
    proxy_size,
    pull_back,
)
from app.model.colour import ColourSettings

ROOT = Path(__file__).resolve().parents[1]
#: Small functional maps: the tests compare, they do not measure accuracy.
MAP_OPTIONS = dep_core.CorrespondenceOptions(k=10, k_final=20)


# ------------------------------------------------------------------------------- fixtures
@pytest.fixture(scope="module")
def pair(shapes):
    """Two meshes (162 vertices, the same order: identity ground truth) and their results."""
    v, f = icosphere(2)
    a = dep_core.mesh_from_arrays(v, f, name="a")
    b = dep_core.mesh_from_arrays(shapes.deformed(v), f, name="b")
    res = {}
    for slot, mesh in (("A", a), ("B", b)):
        for kind in ("dep", "hks"):
            res[(slot, kind)] = dep_core.compute_descriptor(mesh, Parameters().spec(kind))
    return a, b, res


class Recorder:
    """Every event of a model as (name, args)."""

    def __init__(self, model: ViewerModel):
        self.seen: list[tuple[str, tuple]] = []
        model.events.all.connect(lambda info: self.seen.append((info.signal.name,
                                                                 tuple(info.args))))

    def names(self) -> list[str]:
        return [n for n, _ in self.seen]

    def take(self) -> list[tuple[str, tuple]]:
        out, self.seen = self.seen, []
        return out


def loaded(pair, kinds=("dep",)) -> tuple[ViewerModel, Recorder]:
    a, b, res = pair
    m = ViewerModel()
    m.set_mesh("A", a, "a.off")
    m.set_mesh("B", b, "b.off")
    for kind in kinds:
        for slot in "AB":
            assert m.set_result(slot, kind, res[(slot, kind)], m.meshes[slot])
    return m, Recorder(m)


def correspondence(m: ViewerModel) -> tuple[MapInputs, dep_core.Correspondence]:
    inputs = m.correspondence_inputs()
    return inputs, dep_core.compute_correspondence(inputs.mesh_a, inputs.mesh_b, inputs.desc_a,
                                                   inputs.desc_b, MAP_OPTIONS)


# ------------------------------------------------------------------------------- no Qt
def test_the_model_imports_and_works_without_qt():
    code = textwrap.dedent("""
        import sys
        sys.modules["PySide6"] = None          # any import of Qt now fails
        import numpy as np
        import dep_core
        import app.model
        m = app.model.ViewerModel()
        mesh = dep_core.mesh_from_arrays(*dep_core.icosphere(1))
        m.set_mesh("A", mesh)
        m.set_mesh("B", mesh)
        for slot in "AB":
            job = app.model.descriptor_job(slot, mesh, m.params.spec("dep"))
            m.set_result(slot, "dep", job.run(None, None, None), mesh)
        m.set_pick("A", 3)
        assert m.best_match() == ("B", 3, 0.0)
        gui = [k for k in ("PySide6", "superqt", "pyvista", "pyvistaqt", "vtk", "matplotlib")
               if sys.modules.get(k) is not None]
        print(",".join(gui) or "none")
    """)
    r = subprocess.run([sys.executable, "-c", code], cwd=ROOT, capture_output=True, text=True,
                       timeout=120, check=False)
    assert r.returncode == 0, r.stderr
    assert r.stdout.strip() == "none"


# ------------------------------------------------------------------------------- state
def test_a_new_model_is_empty():
    m = ViewerModel()
    assert dict(m.meshes) == {"A": None, "B": None} and dict(m.paths) == {"A": None, "B": None}
    assert m.params == Parameters() and m.kind == "dep" and m.scale_index == 0
    assert m.pick is None and m.ground_truth is None and m.correspondence is None
    assert (m.colormap, m.shared_range, m.self_dissimilarity, m.show_map) == \
        ("viridis", True, False, False)
    assert m.missing() == [] and m.result("A") is None and m.values("A") is None
    assert m.columns() == dep_core.DescriptorSpec().column_names() and m.n_columns() == 16
    assert m.normalized() is None and m.best_match() is None and m.matches() is None
    assert m.correspondence_inputs() is None and not m.can_compute_correspondence()
    assert m.displayed() == {}
    with pytest.raises(TypeError):
        m.meshes["A"] = None  # read-only: state changes through the setters only
    assert ViewerModel(Parameters(num_scales=4)).n_columns() == 4


def test_set_mesh_and_results(pair):
    a, b, res = pair
    m = ViewerModel()
    rec = Recorder(m)
    m.set_mesh("A", a, Path("a.off"))
    assert rec.take() == [("mesh", ("A",))]
    assert m.meshes["A"] is a and m.paths["A"] == "a.off" and m.missing() == ["A"]
    with pytest.raises(ValueError):
        m.set_mesh("C", a)
    # a computation's columns arrive one by one
    m.begin_columns("A", "dep", 16)
    assert m.has_partial("A") and np.isnan(m.values("A")).all()
    col = res[("A", "dep")].values[:, 3]
    m.add_column("A", "dep", 3, col, a)
    assert rec.take() == [("column", ("A", "dep", 3))]
    np.testing.assert_array_equal(m.values("A")[:, 3], col)
    m.add_column("A", "dep", 4, col, b)         # another mesh's: ignored
    m.add_column("A", "dep", 99, col)           # no such column: ignored
    assert rec.take() == [] and np.isnan(m.values("A")[:, 4]).all()
    m.begin_columns("A", "dep", 16)             # the same computation again: columns kept
    np.testing.assert_array_equal(m.values("A")[:, 3], col)
    # the finished result replaces them
    assert m.set_result("A", "dep", res[("A", "dep")], a)
    assert rec.take() == [("descriptor", ("A", "dep"))]
    assert m.result("A") is res[("A", "dep")] and not m.has_partial("A") and m.missing() == []
    # results that are not for this mesh or these parameters are refused
    assert not m.set_result("A", "dep", res[("B", "dep")], b)
    assert not m.set_result("B", "dep", res[("B", "dep")])          # no mesh in B
    other_spec = dep_core.compute_descriptor(a, Parameters(num_scales=3).spec("dep"))
    assert not m.set_result("A", "dep", other_spec, a)
    assert rec.take() == [] and m.result("A") is res[("A", "dep")]
    # a failed computation's columns go
    m.begin_columns("A", "hks", 100)
    m.drop_partial("A", "hks")
    m.drop_partial("A", "hks")                  # nothing left: no event
    assert rec.take() == [("descriptor", ("A", "hks"))] and not m.has_partial("A", "hks")


def test_a_new_mesh_drops_its_results_the_pick_the_ground_truth_and_the_map(pair):
    a, b, _ = pair
    m, rec = loaded(pair, ("dep", "hks"))
    m.set_pick("A", 5)
    n = a.n_vertices
    m.set_ground_truth(np.arange(n), np.arange(n), "identity")
    assert m.set_correspondence(*correspondence(m))
    m.set_show_map(True)
    m.begin_columns("B", "wks", 100)
    rec.take()
    m.set_mesh("B", a)
    assert rec.take() == [("mesh", ("B",)), ("pick", (None,)), ("ground_truth", ()),
                          ("correspondence", ())]
    assert m.result("B", "dep") is None and m.result("B", "hks") is None
    assert not m.has_partial("B", "wks")
    assert m.result("A", "dep") is not None and m.result("A", "hks") is not None
    assert m.pick is None and m.ground_truth is None and m.gt_label == ""
    assert m.correspondence is None and not m.show_map and m.missing() == ["B"]
    m.set_mesh("B", b)                          # nothing else to drop: one event
    assert rec.take() == [("mesh", ("B",))]


def test_proxied_scales_are_labelled(pair):
    """A hybrid result (docs/SPEC.md §5) computes the small scales exactly and the others on a
    proxy: the scale label says which."""
    a, b, res = pair
    hybrid = dataclasses.replace(res[("B", "dep")], exact_columns=np.arange(16) < 6,
                                 path="hybrid", delta_star=0.05, proxy_size=100)
    m, _ = loaded((a, b, {**res, ("B", "dep"): hybrid}))
    m.set_scale_index(5)
    assert m.scale_label() == "δ = 0.05"
    m.set_scale_index(6)
    assert m.scale_label() == "δ = 0.07 (proxy)"


def test_kind_and_scale(pair):
    m, rec = loaded(pair, ("dep", "hks"))
    assert m.scale_label() == "δ = 0.01" and m.scales() == dep_core.PAPER_SCALES
    m.set_scale_index(5)
    m.set_scale_index(5)
    assert rec.take() == [("scale", (5,))] and m.scale_label() == "δ = 0.05"
    m.set_scale_index(99)                        # clamped to the last column
    assert m.scale_index == 15 and rec.take() == [("scale", (15,))]
    m.set_scale_index(-3)
    assert m.scale_index == 0
    rec.take()
    m.set_kind("hks")
    m.set_kind("hks")
    assert rec.take() == [("kind", ("hks",))] and m.kind == "hks"
    assert m.columns() == m.result("A").columns and m.n_columns() == 100
    m.set_scale_index(42)
    ta, tb = (m.result(s).scales for s in "AB")   # the times of each mesh's spectrum
    assert m.scale_value("A") == ta[42] and m.scale_value("B", 3) == tb[3]
    assert m.scale_label(slot="A") == f"HKS t = {ta[42]:.3g} (43/100)"
    assert m.scale_label() == f"HKS t = {ta[42]:.3g} / {tb[42]:.3g} (43/100)"
    assert m.shown("B").title == f"HKS\nt = {tb[42]:.3g}"
    m.set_kind("wks")                            # each kind keeps its own scale (first: 0)
    assert m.scale_index == 0
    assert m.scale_label() == "WKS energy 1 of 100" and m.missing() == ["A", "B"]
    assert m.scale_value("A") is None            # not computed: no energy to name
    m.set_kind("dep")                            # DEP's own index comes back
    assert m.scale_index == 0
    m.set_scale_index(15)
    m.set_kind("hks")
    assert m.scale_index == 42
    m.set_kind("dep")
    assert m.scale_index == 15
    with pytest.raises(ValueError):
        m.set_kind("sift")


def test_display_options_emit_once_per_change():
    m = ViewerModel()
    rec = Recorder(m)
    for name in COLORMAPS[1:3]:
        m.set_colormap(name)
    m.set_colormap(COLORMAPS[2])
    m.set_shared_range(False)
    m.set_shared_range(False)
    m.set_self_dissimilarity(True)
    m.set_self_dissimilarity(True)
    m.set_show_map(True)                         # no map: stays off, no event
    assert rec.names() == ["display"] * 4
    assert (m.colormap, m.shared_range, m.self_dissimilarity, m.show_map) == \
        (COLORMAPS[2], False, True, False)
    with pytest.raises(ValueError):
        m.set_colormap("no-such-map")


# ------------------------------------------------------------------------------- derived
def test_pick_and_what_it_derives_equal_dep_core(pair):
    a, _, res = pair
    m, rec = loaded(pair, ("dep", "hks"))
    da, db = res[("A", "dep")].values, res[("B", "dep")].values
    m.set_pick("A", 7)
    m.set_pick("A", 7)
    assert rec.take() == [("pick", (("A", 7),))]
    # DEP is compared raw (docs/SPEC.md §3)
    assert m.normalization() == "none"
    d = m.dissimilarity_map("B")
    np.testing.assert_array_equal(d, dep_core.dissimilarity(da[7], db))
    assert m.dissimilarity_map("B") is d and not d.flags.writeable   # once per pick
    np.testing.assert_array_equal(m.dissimilarity_map("A"), dep_core.dissimilarity(da[7], da))
    j = int(np.argmin(d))
    assert m.best_match() == ("B", j, float(d[j]))
    src, tgt, dist = m.matches()
    ref_t, ref_d = dep_core.nearest_neighbours(da, db)
    np.testing.assert_array_equal(src, np.arange(a.n_vertices))
    np.testing.assert_array_equal(tgt, ref_t)
    np.testing.assert_array_equal(dist, ref_d)
    assert m.true_match() is None and m.match_error() is None
    # HKS is z-scored with statistics pooled over both meshes
    m.set_kind("hks")
    na, nb = dep_core.normalize_descriptors(res[("A", "hks")].values, res[("B", "hks")].values,
                                            method="zscore")
    np.testing.assert_allclose(m.normalized()[0], na, rtol=0, atol=0)
    np.testing.assert_array_equal(m.dissimilarity_map("B"), dep_core.dissimilarity(na[7], nb))
    m.set_pick("B", 11)
    np.testing.assert_array_equal(m.dissimilarity_map("A"), dep_core.dissimilarity(nb[11], na))
    assert m.best_match()[0] == "A"
    with pytest.raises(IndexError):
        m.set_pick("A", a.n_vertices)
    with pytest.raises(IndexError):
        ViewerModel().set_pick("A", 0)           # no mesh
    rec.take()
    m.set_pick(None)
    assert rec.take() == [("pick", (None,))] and m.best_match() is None


def test_ground_truth_and_the_match_error(pair):
    a, b, _ = pair
    m, rec = loaded(pair)
    n = a.n_vertices
    src, tgt = np.arange(0, n, 2), np.arange(0, n, 2)   # every other vertex
    m.set_ground_truth(src, tgt, "half")
    assert rec.take() == [("ground_truth", ())] and m.gt_label == "half"
    np.testing.assert_array_equal(m.ground_truth["A"], dep_core.correspondence_lookup(src, tgt, n))
    np.testing.assert_array_equal(m.ground_truth["B"], dep_core.correspondence_lookup(tgt, src, n))
    m.set_pick("A", 4)
    best = m.best_match()
    assert m.true_match() == ("B", 4)
    assert m.match_error() == pytest.approx(dep_core.geodesic_error(b, [best[1]], [4])[0])
    m.set_pick("A", 5)                            # odd: no ground truth there
    assert m.true_match() is None and m.match_error() is None
    rec.take()
    m.clear_ground_truth()
    m.clear_ground_truth()
    assert rec.take() == [("ground_truth", ())] and m.ground_truth is None
    half = ViewerModel()
    half.set_mesh("A", a)
    with pytest.raises(dep_core.DepError):
        half.set_ground_truth(src, tgt, "x")


def test_what_the_views_show_and_their_ranges(pair):
    _, b, res = pair
    m, _ = loaded(pair)
    m.set_colour(ColourSettings(mode="minmax"))   # the range mechanics on plain min-max
    m.set_scale_index(2)
    shown = m.displayed()
    for slot in "AB":
        np.testing.assert_array_equal(shown[slot].values, res[(slot, "dep")].values[:, 2])
        assert shown[slot].title == "DEP\nscale 0.025" and shown[slot].group == "scalars"
    both = np.concatenate([res[(s, "dep")].values[:, 2] for s in "AB"])
    assert shown["A"].clim == shown["B"].clim == (both.min(), both.max())
    m.set_shared_range(False)
    col = res[("A", "dep")].values[:, 2]
    assert m.displayed()["A"].clim == (col.min(), col.max())
    m.set_shared_range(True)
    # a pick: the other mesh shows the dissimilarity, in its own range group
    m.set_pick("A", 9)
    shown = m.displayed()
    assert shown["B"].group == "dissimilarity" and shown["B"].title == "distance to\nA:9"
    np.testing.assert_array_equal(shown["B"].values, m.dissimilarity_map("B"))
    assert shown["B"].clim == finite_range(m.dissimilarity_map("B"))
    assert shown["A"].group == "scalars" and shown["A"].clim == (col.min(), col.max())
    m.set_self_dissimilarity(True)
    shown = m.displayed()
    assert shown["A"].group == "dissimilarity"
    d = np.concatenate([m.dissimilarity_map("A"), m.dissimilarity_map("B")])
    assert shown["A"].clim == shown["B"].clim == (d.min(), d.max())
    # a running computation: NaN columns are grey and do not count in the range
    m.set_mesh("B", b)
    m.begin_columns("B", "dep", 16)
    assert np.isnan(m.shown("B").values).all()
    assert m.displayed()["A"].clim == m.displayed()["B"].clim == (col.min(), col.max())
    m.set_shared_range(False)
    assert m.displayed()["B"].clim is None
    m.set_kind("wks")
    assert m.shown("A") == Shown(None, "", "scalars")


# ------------------------------------------------------------------------------- parameters
def test_new_parameters_drop_the_dep_results_and_a_map_made_from_them(pair):
    m, rec = loaded(pair, ("dep", "hks"))
    m.set_scale_index(10)
    assert m.set_correspondence(*correspondence(m))
    rec.take()
    m.set_parameters(Parameters())               # the same: nothing happens
    assert rec.take() == []
    m.set_parameters(Parameters(num_scales=4))
    assert rec.take() == [("parameters", ()), ("descriptor", ("A", "dep")),
                          ("descriptor", ("B", "dep")), ("scale", (3,)), ("correspondence", ())]
    assert m.result("A", "dep") is None and m.result("B", "dep") is None
    assert m.result("A", "hks") is not None and m.correspondence is None
    assert m.missing() == ["A", "B"] and m.columns() == ["dep_0.25", "dep_0.5", "dep_0.75", "dep_1"]
    # a map from HKS alone survives new DEP parameters
    assert m.correspondence_inputs().kinds == ("hks",)
    assert m.set_correspondence(*correspondence(m))
    rec.take()
    m.set_parameters(Parameters(num_scales=5))
    assert "correspondence" not in rec.names() and m.correspondence is not None


def test_a_new_normalisation_keeps_the_descriptors(pair):
    _, _, res = pair
    m, rec = loaded(pair)
    m.set_pick("A", 3)
    raw = m.dissimilarity_map("B")
    m.set_parameters(Parameters(normalization="minmax"))
    assert rec.take() == [("pick", (("A", 3),)), ("parameters", ())]
    assert m.result("A") is res[("A", "dep")] and m.normalization() == "minmax"
    na, nb = dep_core.normalize_descriptors(res[("A", "dep")].values, res[("B", "dep")].values,
                                            method="minmax")
    np.testing.assert_array_equal(m.dissimilarity_map("B"), dep_core.dissimilarity(na[3], nb))
    assert not np.array_equal(m.dissimilarity_map("B"), raw)


# ------------------------------------------------------------------------------- correspondence
def test_the_correspondence_and_what_the_views_derive_from_it(pair):
    a, b, res = pair
    m, rec = loaded(pair, ("dep", "hks"))
    assert m.can_compute_correspondence()
    inputs = m.correspondence_inputs()
    assert inputs.kinds == ("dep", "hks") and inputs.label == "DEP + HKS"
    assert inputs.mesh_a is a and inputs.mesh_b is b
    np.testing.assert_array_equal(inputs.desc_a, np.hstack([res[("A", "dep")].values,
                                                            res[("A", "hks")].values]))
    np.testing.assert_array_equal(inputs.desc_b, np.hstack([res[("B", "dep")].values,
                                                            res[("B", "hks")].values]))
    corr = dep_core.compute_correspondence(a, b, inputs.desc_a, inputs.desc_b, MAP_OPTIONS)
    assert m.set_correspondence(inputs, corr)
    assert rec.take() == [("correspondence", ())]
    c = m.correspondence
    assert c.correspondence is corr and c.kinds == ("dep", "hks") and c.operator == "lbo+dep"
    np.testing.assert_array_equal(c.target, corr.target)
    np.testing.assert_array_equal(c.pattern, pattern(a.vertices))
    np.testing.assert_array_equal(c.pulled, pull_back(pattern(a.vertices), corr.target,
                                                      b.vertices))
    extra = c.export_extra(dict(m.paths))
    assert extra["method"] == "fmap" and extra["descriptors"] == ["dep", "hks"]
    assert extra["options"]["operator"] == "lbo+dep" and extra["A"] == "a.off"
    # shown on the views
    assert m.map_error() is None and not m.show_map
    m.set_show_map(True)
    assert rec.take() == [("display", ())] and m.show_map
    assert m.shown("A").title == "pattern\non A" and m.shown("B").title == "pattern\nfrom A"
    np.testing.assert_array_equal(m.shown("B").values, c.pulled)
    assert m.displayed()["A"].clim == m.displayed()["B"].clim == \
        finite_range(np.concatenate([c.pattern, c.pulled]))
    # with a ground truth A shows the map's error
    n = a.n_vertices
    m.set_ground_truth(np.arange(0, n, 2), np.arange(0, n, 2), "half")
    err = m.map_error()
    have = np.arange(0, n, 2)
    np.testing.assert_allclose(err[have], dep_core.geodesic_error(b, corr.target[have], have))
    assert np.isnan(err[1::2]).all()
    np.testing.assert_array_equal(err, corr.errors(b, m.ground_truth["A"]))
    # A keeps its source pattern (the transfer can be compared); the error map is a toggle
    assert m.shown("A").title == "pattern\non A"
    np.testing.assert_array_equal(m.shown("A").values, c.pattern)
    m.set_map_view("error")
    assert rec.take()[-1] == ("display", ())
    assert m.shown("A").group == "map-error" and m.shown("A").values is err
    assert m.map_mean_error() == pytest.approx(float(np.nanmean(err)))
    _t, frac = m.map_error_curve([0.0, 0.05, 1e9])
    assert frac[-1] == 1.0 and frac[1] == np.mean(err[have] <= 0.05)
    m.set_ground_truth(np.arange(n), np.arange(n), "identity")    # a new truth, a new error
    assert not np.isnan(m.map_error()).any()
    rec.take()
    m.set_show_map(False)
    np.testing.assert_array_equal(m.shown("A").values, res[("A", "dep")].values[:, 0])
    m.clear_correspondence()
    m.clear_correspondence()
    assert rec.take() == [("display", ()), ("correspondence", ())] and m.correspondence is None
    m.set_show_map(True)
    assert not m.show_map


def test_a_map_of_replaced_inputs_is_refused(pair):
    a, b, res = pair
    m, rec = loaded(pair)
    inputs, corr = correspondence(m)
    m.set_mesh("B", b)                           # the same mesh again: its results are gone
    assert not m.inputs_current(inputs)
    m.set_result("B", "dep", dataclasses.replace(res[("B", "dep")]), b)
    assert not m.inputs_current(inputs)          # a new result object: not the one stacked
    rec.take()
    assert not m.set_correspondence(inputs, corr) and m.correspondence is None
    assert rec.take() == []
    assert m.set_correspondence(*correspondence(m))
    inputs, corr = correspondence(m)
    m.set_mesh("A", a)
    assert not m.set_correspondence(inputs, corr)


def test_a_new_result_for_a_maps_descriptor_drops_the_map(pair):
    """A recomputed descriptor replaces one the shown map was made from: the map of the old
    descriptors goes (never shown beside the new ones); a result of another kind keeps it."""
    _, b, res = pair
    m, rec = loaded(pair)
    assert m.set_correspondence(*correspondence(m))
    m.set_show_map(True)
    m.set_result("A", "hks", res[("A", "hks")], m.meshes["A"])    # not one the map used
    assert m.correspondence is not None and m.show_map
    rec.take()
    fresh = dataclasses.replace(res[("B", "dep")])      # equal values, another computation
    assert m.set_result("B", "dep", fresh, b)
    assert ("correspondence", ()) in rec.take()
    assert m.correspondence is None and not m.show_map and m.map_error() is None
    np.testing.assert_array_equal(m.shown("B").values, fresh.values[:, m.scale_index])
    assert m.correspondence_inputs().sources[0][1] is fresh    # a new map would use it


def test_the_scale_rule_is_dep_cores():
    """The dialog's scales follow ``dep compute``'s rule: k/Q, else the list, else DEP16."""
    for p in (Parameters(), Parameters(num_scales=3), Parameters(scales=(0.5, 0.2)),
              Parameters(scales=(0.5,), num_scales=2)):
        assert p.dep_scales() == dep_core.chosen_scales(p.scales, p.num_scales)
        assert p.spec("dep").scales == p.dep_scales()
    assert Parameters(scales=(0.5,), num_scales=2).dep_scales() == (0.5, 1.0)
    assert Parameters(scales=(0.5, 0.2)).dep_scales() == (0.5, 0.2)
    assert Parameters().dep_scales() == dep_core.PAPER_SCALES


def test_parameters_give_their_values_to_the_spec_and_say_what_differs():
    p = Parameters(scales=(0.5, 1.0), c=0.2, geodesic="heat")
    assert p.spec("dep") == dep_core.DescriptorSpec(kind="dep", scales=(0.5, 1.0), c=0.2,
                                                    geodesic="heat")
    assert p.spec("wks") == dep_core.DescriptorSpec(kind="wks")     # DEP's values only
    assert Parameters(num_scales=1).differences() == ["δ = k/1"]
    assert Parameters(scales=(0.1, 0.2, 0.3, 0.4)).differences() == \
        ["4 scales (0.1, 0.2, 0.3, 0.4)"]
    assert Parameters(scales=(0.1, 0.2, 0.3, 0.4, 0.5)).differences() == \
        ["5 scales (0.1, 0.2, 0.3, 0.4, …)"]


# ------------------------------------------------------------------------------- jobs
def test_the_jobs_call_dep_core(pair):
    a, b, res = pair
    spec = Parameters().spec("dep")
    job = descriptor_job("A", a, spec)
    assert (job.kind, job.what, job.slot, job.inputs, job.spec) == ("dep", "DEP", "A", a, spec)
    seen, columns = [], []
    out = job.run(lambda f, stage: seen.append(f), job.stop.is_set,
                  lambda q, v: columns.append(q))
    np.testing.assert_allclose(out.values, res[("A", "dep")].values, rtol=1e-12, atol=0)
    assert sorted(columns) == list(range(16)) and seen and max(seen) <= 1.0
    assert job.same_work(descriptor_job("A", a, spec))
    assert not job.same_work(descriptor_job("B", a, spec))
    assert not job.same_work(descriptor_job("A", b, spec))
    job.cancel()
    assert job.cancelled
    with pytest.raises(dep_core.Cancelled):
        job.run(None, job.stop.is_set, None)
    m, _ = loaded(pair)
    inputs = m.correspondence_inputs()
    cjob = correspondence_job(inputs, MAP_OPTIONS)
    assert cjob.kind == "correspondence" and cjob.inputs is inputs
    got = cjob.run(None, None, None)
    ref = dep_core.compute_correspondence(a, b, inputs.desc_a, inputs.desc_b, MAP_OPTIONS)
    np.testing.assert_array_equal(got.correspondence.target, ref.target)


def test_the_one_error_ladder(capsys):
    job = descriptor_job("A", dep_core.mesh_from_arrays(*icosphere(1), name="cat"),
                         Parameters().spec("hks"))
    assert failure_message(job, dep_core.Cancelled("stop")) is None
    assert failure_message(job, dep_core.ParameterError("c must be in (0, 1)")) == \
        "c must be in (0, 1)"
    assert failure_message(job, MemoryError()) == "cat: out of memory computing HKS"
    assert capsys.readouterr().err == ""
    try:
        raise KeyError("oops")
    except KeyError as err:
        caught = err
    assert failure_message(job, caught) == "KeyError: 'oops'"
    err = capsys.readouterr().err
    assert "Traceback" in err and "test_the_one_error_ladder" in err   # a bug: the trace
    v, f = icosphere(1)
    inputs = MapInputs(*(dep_core.mesh_from_arrays(v, f),) * 2, np.ones((42, 2)),
                       np.ones((42, 2)), ("wks",), ())
    assert failure_message(correspondence_job(inputs), MemoryError()) == \
        "out of memory computing the correspondence"


def test_estimates():
    t, b = estimate(2000, "dep")
    assert t > 0 and b == dep_core.estimate_bytes(2000)
    t, b = estimate(2000, "hks")
    assert t > 0 and b is None
    assert proxy_size(2000, "dep") is None and proxy_size(2000, "wks") is None
    assert proxy_size(500_000, "dep") == dep_core.choose_proxy(500_000)


# ------------------------------------------------------------------------------- versions
def test_locked_range_follows_columns_written_in_place(pair):
    """Lock over δ while a computation's columns arrive: each column is written into the
    partial array in place (same object, same id), and the locked range must still follow
    them — it stayed that of the first column until the whole result arrived."""
    a = pair[0]
    m = ViewerModel()
    m.set_mesh("A", a)
    m.set_colour(ColourSettings(mode="minmax", lock=True))
    m.begin_columns("A", "dep", 3)
    n = a.n_vertices
    m.add_column("A", "dep", 0, np.linspace(1.01, 1.99, n))
    assert m.displayed()["A"].clim == pytest.approx((1.01, 1.99))
    m.add_column("A", "dep", 1, np.linspace(0.5, 50.0, n))
    assert m.displayed()["A"].clim == pytest.approx((0.5, 50.0))
    m.set_scale_index(2)                                   # a column not there yet: NaN
    m.add_column("A", "dep", 2, np.full(n, 70.0))
    assert m.displayed()["A"].clim == pytest.approx((0.5, 70.0))


def test_map_errors_plain_and_symmetric_and_the_landmark_pairs(pair):
    """The status line's numbers: the plain mean error, the one with a symmetric ground truth
    accepted, whether the map is a flip; and the landmark list as the map's pairs."""
    m, _ = loaded(pair)
    inputs, corr = correspondence(m)
    n = m.meshes["A"].n_vertices
    assert m.set_correspondence(inputs, corr)
    assert m.map_errors() is None                                  # no ground truth yet
    # a truth that the map misses by a lot, and a "symmetric" truth equal to the map itself
    wrong = np.roll(np.arange(n), n // 2)
    m.set_ground_truth(np.arange(n), wrong, "wrong", sym=corr.target)
    plain, sym, flipped = m.map_errors()
    assert plain == pytest.approx(float(np.nanmean(corr.errors(m.meshes["B"], wrong))))
    assert plain > 0.09 and sym == 0.0 and flipped is True
    m.set_ground_truth(np.arange(n), wrong, "wrong")
    assert m.map_errors() == (plain, None, None)
    for slot, i in (("A", 3), ("B", 7), ("A", 5), ("A", 9), ("B", 1)):
        m.add_landmark(slot, i)
    assert m.landmark_pairs() == ((3, 7), (5, 1))

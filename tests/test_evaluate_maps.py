"""dep_core.evaluation.map_eval (``dep evaluate --maps``) on small generated meshes, never the data.

A bumpy icosphere and its permuted, rigidly moved copy are isometric with a known map, so the
functional-map pipeline must recover it (error 0), the variants' errors must be read through
the right ground truth, and the symmetric ground truth can only lower them.
"""
import argparse
import json

import numpy as np
import pytest
from meshgen import moved_copy, write_cat_lion, write_off

from dep_core.core.errors import ParameterError
from dep_core.evaluation import command, datasets, map_eval, protocol


@pytest.fixture(scope="module")
def data(tmp_path_factory):
    """A data folder with cat_lion_pyFM (lion -> cat = the moved copy) and a BCICP-style
    TOSCA folder with one pair, whose symmetric ground truth is a wrong map."""
    root = tmp_path_factory.mktemp("data")
    va, fa, a_to_b = write_cat_lion(root, 3)
    vb, fb, _ = moved_copy(va, fa)             # the same copy as the cat's
    to = root / "TOSCA_Isometric_5k_BCICP"
    (to / "vtx_5k" / "corres").mkdir(parents=True)
    write_off(to / "vtx_5k" / "cat0.off", va, fa)
    write_off(to / "vtx_5k" / "cat1.off", vb, fb)
    n = len(va)
    # line k of cat0.vts and cat1.vts are the same point (1-based): the first 300 vertices
    pts = np.arange(300)
    (to / "vtx_5k" / "corres" / "cat0.vts").write_text("\n".join(map(str, pts + 1)) + "\n")
    (to / "vtx_5k" / "corres" / "cat1.vts").write_text(
        "\n".join(str(int(a_to_b[i]) + 1) for i in pts) + "\n")
    wrong = np.random.default_rng(5).integers(0, n, pts.size)
    (to / "vtx_5k" / "corres" / "cat1.sym.vts").write_text(
        "\n".join(str(int(w) + 1) for w in wrong) + "\n")
    (to / "test_pairs.txt").write_text("cat0 cat1\ncat0 dog9\n")
    return root, a_to_b


@pytest.fixture(scope="module")
def results(data):
    root, _ = data
    ds = datasets.map_datasets(root, ("tosca", "catlion"))
    return map_eval.MapEvaluation(ds, cache=None).run().results()


def test_datasets_keep_present_pairs_only(data):
    root, _ = data
    ds = datasets.map_datasets(root, ("tosca", "catlion"))
    assert [(p.source, p.target) for d in ds for p in d.pairs] == [("cat0", "cat1"),
                                                                 ("lion-00", "cat-00")]
    assert set(ds[0].shapes) == {"cat0", "cat1"}
    with pytest.raises(ParameterError, match=r"^'shrec16' is not in the map evaluation"):
        datasets.map_datasets(root, ("shrec16",))        # the library's words, no option


def test_pipeline_recovers_the_isometry(results):
    for row in ("tosca", "catlion"):
        s = results["table"][row]["pipeline"]
        assert s["mean_error_plain"] < 1e-3, row
        assert s["curve_plain"][0] > 0.99          # error 0 at almost every point
        assert s["pairs"] == 1 and s["unreached"] == 0


def test_every_variant_is_scored_on_every_row(results):
    names = [v.name for v in protocol.MAP_VARIANTS]
    assert results["rows"] == ["tosca", "catlion"]
    for row in results["rows"]:
        assert list(results["table"][row]) == names
        for s in results["table"][row].values():
            c = np.asarray(s["curve_plain"])
            assert np.all(np.diff(c) >= 0) and c[0] >= 0 and c[-1] <= 1
            assert s["points"] == (300 if row == "tosca" else 642)
    # most variants find the isometry on this easy pair: proof that errors are read right
    good = [n for n, s in results["table"]["catlion"].items() if s["mean_error_plain"] < 0.01]
    assert len(good) >= 5, results["table"]["catlion"]


def test_symmetric_truth_only_lowers_the_error(results):
    tosca, catlion = results["table"]["tosca"], results["table"]["catlion"]
    for s in tosca.values():
        assert s["mean_error_sym"] <= s["mean_error_plain"] + 1e-12
        assert np.all(np.asarray(s["curve_sym"]) >= np.asarray(s["curve_plain"]) - 1e-12)
    assert all(s["mean_error_sym"] is None and s["curve_sym"] is None
               for s in catlion.values())


def test_paper_columns_are_scales_1_20_40_60_80_100():
    assert [c + 1 for c in protocol.PAPER_COLUMNS] == [1, 20, 40, 60, 80, 100]
    raw = {"hks": np.tile(np.arange(100.0), (3, 1))}
    fig9_hks = next(v for v in protocol.FIG9_VARIANTS if v.blocks == ("hks",))
    assert fig9_hks.descriptors(raw)[0].tolist() == [0, 19, 39, 59, 79, 99]


def test_command_line_writes_tables_and_figures(data, tmp_path):
    root, _ = data
    parser = argparse.ArgumentParser()
    command.add_parser(parser.add_subparsers(dest="command"))
    args = parser.parse_args(["evaluate", "--maps", "--data", str(root), "--datasets",
                              "catlion", "--out", str(tmp_path), "--no-cache"])
    assert command.run(args) == 0
    out = tmp_path / "fmaps"
    md = (out / "maps.md").read_text()
    assert "Fig. 9" in md and "Fig. 11" in md and "cat/lion (1)" in md
    res = json.loads((out / "maps.json").read_text())
    assert res["table"]["catlion"]["pipeline"]["mean_error_plain"] < 1e-3
    assert (out / "fig9.png").stat().st_size > 10_000 and (out / "fig11.png").exists()
    bad = parser.parse_args(["evaluate", "--maps", "--data", str(root), "--datasets", "faust",
                             "--no-cache"])
    with pytest.raises(ParameterError, match=r"^--datasets: 'faust' is not in the map eval"):
        command.run(bad)                                  # the command names its option


def test_paper_mix_weights_intra_and_inter():
    def row(plain, sym):
        return {"v": {"pairs": 2, "points": 10, "mean_error_plain": plain, "mean_error_sym": sym,
                      "curve_plain": [plain, 1.0], "curve_sym": [sym, 1.0], "unreached": 0}}

    res = {"rows": ["faust5k:intra", "faust5k:inter"], "variants": {"v": {}},
           "table": {"faust5k:intra": row(1.0, 0.5), "faust5k:inter": row(2.0, 1.5)}}
    mix = map_eval.with_paper_mix(res)["table"]["faust5k:mix"]["v"]
    assert mix["mean_error_plain"] == pytest.approx(0.1 * 1.0 + 0.9 * 2.0)
    assert mix["curve_sym"] == pytest.approx([0.1 * 0.5 + 0.9 * 1.5, 1.0])
    assert res["rows"][0] == "faust5k:mix" and mix["pairs"] == 4
    only_tosca = {"rows": ["tosca"], "variants": {"v": {}}, "table": {"tosca": row(1.0, 1.0)}}
    assert map_eval.with_paper_mix(only_tosca)["rows"] == ["tosca"]


def test_flips_are_counted_beside_both_errors():
    """A pair whose plain error the symmetric ground truth more than halves is a flip; the table
    cell gives the symmetric and plain means and the flip count."""
    from dep_core.evaluation import report
    from dep_core.evaluation.metrics import MapStats

    st = MapStats()
    st.add("good", np.full(4, 0.02), np.full(4, 0.02), 1.0)
    st.add("mirrored", np.full(4, 0.25), np.full(4, 0.03), 1.0)
    st.add("bad", np.full(4, 0.25), np.full(4, 0.2), 1.0)   # wrong, but not a symmetry
    s = st.summary()
    assert s["flipped"] == 1
    assert report._mean_cell(s) == f"{s['mean_error_sym']:.4f} / {s['mean_error_plain']:.4f}, 1 flipped"
    nosym = MapStats()
    nosym.add("x", np.full(4, 0.25), None, 1.0)
    assert nosym.summary()["flipped"] is None and "flipped" not in report._mean_cell(nosym.summary())


def test_the_figures_keep_their_basis_and_the_pipeline_gets_its_own():
    """The figures' maps are computed on a 110-function basis (the published tables' bits: a
    larger solve's first functions differ in their last bits), the pipeline's on one of its own
    options' size, each with the operators its variants use."""
    from meshgen import icosphere

    import dep_core
    from dep_core.core import spectral

    V, F = icosphere(3)
    mesh = dep_core.mesh_from_arrays(V * (1 + 0.1 * np.sin(3 * V[:, :1])), F)
    data, _ = map_eval.prepare_shape(mesh, protocol.MAP_VARIANTS)
    pipeline = protocol.PIPELINE_VARIANT.options.basis_size
    assert sorted(data.bases) == [protocol.FIGURE_BASIS_SIZE, pipeline] and pipeline > 110
    np.testing.assert_array_equal(data.bases[110].evals,
                                  spectral.eigenpairs(mesh, protocol.FIGURE_BASIS_SIZE)[0])
    assert data.bases[110].kept_operator("dep") is not None      # Fig. 11's LBO+DEP and DEP
    assert data.bases[110].kept_operator("dis") is not None      # Fig. 11's LBO+DIS
    assert data.bases[pipeline].kept_operator("dep") is not None  # the pipeline's LBO+DEP
    assert data.bases[pipeline].kept_operator("dis") is None

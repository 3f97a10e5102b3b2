"""dep_core.evaluation (``dep evaluate``): the docs/SPEC.md §8 protocol on small generated
meshes (never the real data).

A bumpy icosphere and its permuted, rigidly moved copy have identical DEP descriptors up to
rounding, so every source's true match beats every other target vertex: the AUC is exactly
1 - 1/2 * (share of negatives that are the true match itself), and the geodesic error is 0.
"""
import argparse

import numpy as np
import pytest
from meshgen import bumpy_sphere as bumpy
from meshgen import moved_copy, square_grid, write_off

from dep_core.core import matching
from dep_core.core.descriptors import compute_descriptor
from dep_core.core.errors import DepError
from dep_core.core.mesh import mesh_from_arrays
from dep_core.correspondence.ground_truth import TruthDistances
from dep_core.evaluation import command, datasets, descriptor_eval, metrics, protocol, shapes


@pytest.fixture(scope="module")
def pair(tmp_path_factory):
    d = tmp_path_factory.mktemp("pair")
    va, fa = bumpy(2)
    vb, fb, a_to_b = moved_copy(va, fa)
    write_off(d / "a.off", va, fa)
    write_off(d / "b.off", vb, fb)
    (d / "a2b.map").write_text("\n".join(str(int(i)) for i in a_to_b) + "\n")
    return d, mesh_from_arrays(va, fa, name="a"), mesh_from_arrays(vb, fb, name="b"), a_to_b


def _dataset(d):
    p = datasets.Pair("toy", "a", "b", ("map", str(d / "a2b.map")))
    return datasets.Dataset("toy", "toy", {"a": d / "a.off", "b": d / "b.off"}, [p])


def test_permuted_moved_copy_auc_one_and_zero_error(pair):
    d, a, b, a_to_b = pair
    ds = _dataset(d)
    ds.ablations = False
    variants = [v for v in protocol.MAIN_VARIANTS if v.name in ("DEP16", "DEP100", "HKS100")]
    run = descriptor_eval.Evaluation([ds], cache=None, variants=variants).run()
    res = run.results()["table"]["toy"]
    sources, negatives = metrics.sample_auc(np.arange(a.n_vertices), b.n_vertices)
    ties = (negatives == a_to_b[sources][:, None]).mean()   # y = gt(x) itself counts 1/2
    assert ties > 0
    for name in ("DEP16", "DEP100"):
        assert res[name]["auc"] == pytest.approx(1.0 - 0.5 * ties, abs=1e-12)
        assert res[name]["mean_error"] == 0.0
        assert res[name]["curve"][0] == 1.0
    assert res["HKS100"]["auc"] > 0.99


def test_sampling_protocol_seeds():
    src = np.array([7, 3, 3, 9] + list(range(10, 3000)))
    s, y = metrics.sample_auc(src, 500)
    cand = np.unique(src)
    np.testing.assert_array_equal(
        s, np.random.default_rng(0).choice(cand, 1000, replace=False))
    np.testing.assert_array_equal(
        y, np.random.default_rng(1).integers(0, 500, (1000, 200)))
    s2, y2 = metrics.sample_auc(src, 500)                     # reproducible
    np.testing.assert_array_equal(s, s2)
    np.testing.assert_array_equal(y, y2)
    few, yf = metrics.sample_auc([5, 2, 2, 8], 10)             # fewer than 1000: all, sorted
    assert few.tolist() == [2, 5, 8] and yf.shape == (3, 200)
    assert yf.max() < 10


def test_ties_count_one_half():
    fa = np.array([[0.0], [1.0]])
    fb = np.array([[0.0], [2.0], [1.0], [3.0]])
    # source 0: true 0 (d 0): negatives 0 (tie), 1 (win), 3 (win) -> 5 of 6
    # source 1: true 2 (d 0): negatives 2 (tie), 0 (win: d 1 > 0) , 2 (tie) -> 4 of 6
    w, _, _ = metrics.auc_wins(fa, fb, [0, 1], [0, 2], np.array([[0, 1, 3], [2, 0, 2]]))
    assert w.tolist() == [5, 4]
    hist = np.bincount(w, minlength=7)
    assert metrics.auc_from_wins(hist) == pytest.approx(9 / 12)
    assert metrics.pooled_threshold_auc(np.array([1.0]), np.array([1.0, 0.0, 2.0])) == 0.5


def test_roc_area_is_the_auc():
    rng = np.random.default_rng(5)
    hist = rng.integers(0, 20, 2 * protocol.N_NEGATIVES + 1).astype(float)
    fpr, tpr = metrics.roc_curve(hist)
    assert np.all(np.diff(fpr) >= 0) and np.all(np.diff(tpr) >= 0)
    area = np.sum(np.diff(fpr) * tpr[1:])                 # right-continuous step curve
    assert area == pytest.approx(metrics.auc_from_wins(hist), abs=1.0 / (2 * protocol.N_NEGATIVES) + 1e-12)


def test_error_curve_monotone_from_zero():
    err = np.array([0.0, 0.0, 0.01, 0.2, 0.3, np.inf])
    c = metrics.error_curve(err)
    assert c[0] == pytest.approx(2 / 6)                   # exact hits at τ = 0
    assert np.all(np.diff(c) >= 0)
    assert c[-1] == pytest.approx(4 / 6)                  # 0.3 and inf never within 0.25
    st = metrics.Stats()
    st.add_errors(err)
    s = st.summary()
    assert s["unreachable"] == 1 and s["mean_error"] == pytest.approx(0.51 / 5)


def _grid(n=5):
    return mesh_from_arrays(*square_grid(n))


def test_vts_map_and_symmetric_readers(tmp_path):
    (tmp_path / "a.vts").write_text("1\n3\n5\n")
    (tmp_path / "b.vts").write_text("2\n2\n25\n")
    (tmp_path / "b.sym.vts").write_text("24\n4\n1\n")
    p = datasets.Pair("x", "a", "b", ("vts", str(tmp_path / "a.vts"), str(tmp_path / "b.vts"),
                                str(tmp_path / "b.sym.vts")))
    gt = datasets.pair_ground_truth(p, 5, 25)
    assert gt.src.tolist() == [0, 2, 4] and gt.tgt.tolist() == [1, 1, 24]
    assert gt.sym.tolist() == [23, 3, 0]
    (tmp_path / "m.map").write_text("3\n-1\n0\n")
    gm = datasets.pair_ground_truth(datasets.Pair("x", "a", "b", ("map", str(tmp_path / "m.map"))), 3, 4)
    assert gm.src.tolist() == [0, 2] and gm.tgt.tolist() == [3, 0] and gm.sym is None
    with pytest.raises(DepError, match=r"m\.map"):
        datasets.pair_ground_truth(datasets.Pair("x", "a", "b", ("map", str(tmp_path / "m.map"))), 4, 4)


def test_symmetric_ground_truth_takes_the_minimum():
    mesh = _grid(5)
    pred, truth, sym = np.array([0, 0, 12]), np.array([24, 1, 12]), np.array([2, 24, 0])
    both = TruthDistances(mesh, truth, sym).errors(pred)
    one = TruthDistances(mesh, truth).errors(pred)
    other = TruthDistances(mesh, sym).errors(pred)
    np.testing.assert_allclose(both, np.minimum(one, other))
    assert both[0] < one[0] and both[1] == one[1] and both[2] == 0.0
    # the same numbers from the all-pairs path and the per-row Dijkstra path
    full = TruthDistances(mesh, truth, sym, full_above=0.0)
    rows = TruthDistances(mesh, truth, sym, full_above=1.0)
    assert full.method == "all-pairs" and rows.method == "rows"
    np.testing.assert_allclose(full.errors(pred), rows.errors(pred), rtol=1e-6)
    assert one[0] == pytest.approx(np.sqrt(2) * 4 / 4.0, rel=1e-6)  # diagonal / sqrt(area 16)


def test_nearest_neighbours_exact_in_every_dimension():
    rng = np.random.default_rng(1)
    for dim in (8, 60, 216):
        a = rng.normal(size=(300, dim)) + 5.0
        b = rng.normal(size=(400, dim)) + 5.0
        b[7] = a[3]                                     # an exact hit
        ref = np.argmin(((a[:, None] - b[None]) ** 2).sum(-1), axis=1)
        got = matching.nearest_neighbours(a, b, block=128)[0]
        np.testing.assert_array_equal(got, ref)
        assert got[3] == 7


def test_unscaled_hks_wks_equal_the_unnormalised_area_computation(pair):
    from dep_core.core import spectral

    _, a, _, _ = pair
    big = mesh_from_arrays(a.vertices * 3.0, a.faces)     # area 9x
    for kind in ("hks", "wks"):
        fn = getattr(spectral, kind)
        scaled = fn(big, n=20, k=30)
        direct = fn(big, n=20, k=30, normalize_area=False)
        np.testing.assert_allclose(scaled / big.total_area, direct, rtol=1e-6, atol=1e-12)


def test_shape_descriptors_equal_compute_descriptor(pair):
    _, a, _, _ = pair
    names = ["dep16", "onestep", "hks", "wks"]
    got, geo = shapes.shape_descriptors(a, names)
    assert geo is not None and geo.shape == (a.n_vertices, a.n_vertices)
    for name in names:
        ref = compute_descriptor(a, protocol.raw_spec(name)).values
        np.testing.assert_allclose(got[name], ref, rtol=1e-12, atol=0)


def test_combined_blocks_weigh_the_same():
    rng = np.random.default_rng(2)
    ra = {"dep16": rng.normal(size=(50, 16)) * 0.01 + 1, "wks": rng.normal(size=(50, 100))}
    rb = {"dep16": rng.normal(size=(40, 16)) * 0.01 + 1, "wks": rng.normal(size=(40, 100))}
    fa, fb = descriptor_eval.pair_features(protocol.Variant("c", ("dep16", "wks")), ra, rb)
    pooled = np.vstack([fa, fb])
    assert pooled[:, :16].var(0).sum() == pytest.approx(1.0)
    assert pooled[:, 16:].var(0).sum() == pytest.approx(1.0)


def test_faust_pairs_and_process_order(tmp_path):
    for i in (0, 1, 2, 80, 81, 95):
        (tmp_path / f"tr_reg_{i:03d}.off").write_text("")
    ds = datasets.faust_orig(tmp_path)
    assert len(ds.pairs) == 15
    intra = {(p.source, p.target) for p in ds.pairs if p.group == "intra"}
    assert intra == {("tr_reg_000", "tr_reg_001"), ("tr_reg_000", "tr_reg_002"),
                     ("tr_reg_001", "tr_reg_002"), ("tr_reg_080", "tr_reg_081")}
    order = datasets.process_order(ds)
    pos = {n: i for i, n in enumerate(order)}
    assert all(pos[p.source] < pos[p.target] for p in ds.pairs)
    cyc = datasets.Dataset("c", "c", {"x": None, "y": None},
                     [datasets.Pair("c", "x", "y", ()), datasets.Pair("c", "y", "x", ())])
    assert sorted(datasets.process_order(cyc)) == ["x", "y"]


def test_bcicp_keeps_present_pairs(tmp_path):
    vtx = tmp_path / "vtx_5k"
    (vtx / "corres").mkdir(parents=True)
    for n in ("cat0", "cat1", "dog0"):
        (vtx / f"{n}.off").write_text("")
    (vtx / "corres" / "cat1.sym.vts").write_text("1\n")
    (tmp_path / "test_pairs.txt").write_text("cat0\tcat1\ncat0\tcat9\ndog0\tcat0\n\n")
    ds = datasets.bcicp(tmp_path, "tosca")
    assert [(p.source, p.target) for p in ds.pairs] == [("cat0", "cat1"), ("dog0", "cat0")]
    assert ds.pairs[0].gt[3].endswith("cat1.sym.vts") and ds.pairs[1].gt[3] is None
    with pytest.raises(DepError, match=r"test_pairs\.txt"):
        (tmp_path / "test_pairs.txt").write_text("cat0 cat1 cat2\n")
        datasets.bcicp(tmp_path, "tosca")


def test_command_line_end_to_end(pair, tmp_path):
    _, a, b, a_to_b = pair
    data = tmp_path / "data" / "cat_lion_pyFM"
    data.mkdir(parents=True)
    write_off(data / "lion-00.off", a.vertices, a.faces)
    write_off(data / "cat-00.off", b.vertices, b.faces)
    (data / "lion2cat").write_text("\n".join(str(int(i)) for i in a_to_b) + "\n")
    parser = argparse.ArgumentParser()
    command.add_parser(parser.add_subparsers(dest="command"))
    out = tmp_path / "out"
    args = parser.parse_args(["evaluate", "--data", str(tmp_path / "data"), "--datasets",
                              "catlion", "--out", str(out), "--no-cache", "--no-sweep",
                              "--no-plots"])
    assert command.run(args) == 0
    md = (out / "results.md").read_text()
    assert "cat-lion" in md and "DEP16" in md
    import json

    res = json.loads((out / "results.json").read_text())
    assert res["table"]["catlion"]["DEP16"]["mean_error"] == 0.0
    bad = parser.parse_args(["evaluate", "--data", str(tmp_path / "nope"), "--no-cache"])
    with pytest.raises(DepError, match="nope"):
        command.run(bad)


def test_without_a_data_folder_exit_2_naming_what_is_needed(monkeypatch, capsys, tmp_path):
    """docs/SPEC.md §8.1: neither --data nor DEP_DATA_DIR: status 2, one line on stderr naming
    both ways, the dataset folders of the requested run and docs/DATASETS.md; nothing written."""
    from dep_core import cli

    monkeypatch.delenv("DEP_DATA_DIR", raising=False)
    monkeypatch.setenv("DEP_CACHE_DIR", str(tmp_path / "cache"))
    out = tmp_path / "out"
    assert cli.main(["evaluate", "--quick", "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "Traceback" not in err
    for words in ("--data", "DEP_DATA_DIR", "docs/DATASETS.md", "DIR/FAUST_orig_6890/",
                  "DIR/FAUST_5k_BCICP/", "DIR/TOSCA_Isometric_5k_BCICP/", "DIR/cat_lion_pyFM/"):
        assert words in err, words
    assert "SHREC16" not in err                      # --quick does not read it
    assert not out.exists()
    # the map evaluation and a --datasets subset name only the folders they read
    assert cli.main(["evaluate", "--maps", "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert "FAUST_5k_BCICP" in err and "FAUST_orig_6890" not in err
    assert cli.main(["evaluate", "--datasets", "shrec16", "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert "DIR/SHREC16_cuts_sample_DPFM/" in err and "cat_lion" not in err


def test_the_command_without_data_in_a_fresh_process(tmp_path):
    import os
    import subprocess
    import sys

    env = {k: v for k, v in os.environ.items() if k != "DEP_DATA_DIR"}
    env["DEP_CACHE_DIR"] = str(tmp_path / "cache")
    r = subprocess.run([sys.executable, "-m", "dep_core", "evaluate", "--quick", "--out",
                        str(tmp_path / "out")], env=env, capture_output=True, text=True,
                       timeout=120, check=False)
    assert r.returncode == 2 and r.stdout == ""
    assert r.stderr.startswith("dep: ") and r.stderr.count("\n") == 1
    assert "DEP_DATA_DIR" in r.stderr and "docs/DATASETS.md" in r.stderr


def test_data_folder_from_the_option_or_the_environment(monkeypatch, tmp_path):
    parser = argparse.ArgumentParser()
    command.add_parser(parser.add_subparsers(dest="command"))
    monkeypatch.setenv("DEP_DATA_DIR", str(tmp_path))
    args = parser.parse_args(["evaluate"])
    assert command.data_folder(args, ["faust"]) == tmp_path
    other = tmp_path / "other"
    other.mkdir()
    args = parser.parse_args(["evaluate", "--data", str(other)])
    assert command.data_folder(args, ["faust"]) == other      # --data wins
    monkeypatch.setenv("DEP_DATA_DIR", str(tmp_path / "nope"))
    with pytest.raises(DepError, match="nope: no such folder"):
        command.data_folder(parser.parse_args(["evaluate"]), ["faust"])


def test_a_data_folder_without_the_datasets_exit_2_naming_the_missing_one(tmp_path, capsys,
                                                                          monkeypatch):
    from dep_core import cli

    monkeypatch.setenv("DEP_CACHE_DIR", str(tmp_path / "cache"))
    assert cli.main(["evaluate", "--quick", "--data", str(tmp_path), "--no-cache", "--out",
                     str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err
    assert "FAUST_orig_6890" in err and "not found" in err and err.count("\n") == 1

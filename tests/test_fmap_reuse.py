"""Issue 19 item 2: the map computes each thing once (geodesics, spectra, the descriptor
terms, the first point map of the final ZoomOut), and the results equal the ones computed the
long way."""
from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest
from spies import count_calls
from test_fmaps import _copy, bumpy

import dep_core
from dep_core.core import geodesics
from dep_core.correspondence import fmaps, refine
from dep_core.correspondence.options import CorrespondenceOptions as O

OPTS = O(k=(8, 10), k_final=20)


@pytest.fixture(scope="module")
def shape():
    V, F = bumpy(2)
    mesh = dep_core.mesh_from_arrays(V, F, name="bumpy")
    return V, F, mesh, dep_core.wks(mesh, n=30, k=40)


@pytest.fixture
def counted(monkeypatch):
    """Calls of the geodesics, the eigensolver and the descriptor terms, by function."""
    calls: dict[str, int] = {}

    from dep_core.core import spectral
    count_calls(monkeypatch, calls, geodesics, "geodesic_distances")
    count_calls(monkeypatch, calls, spectral, "eigenpairs")
    count_calls(monkeypatch, calls, fmaps, "orientation_operators")
    count_calls(monkeypatch, calls, fmaps, "descriptor_operators")
    count_calls(monkeypatch, calls, fmaps, "fmap_to_p2p")      # the pipeline's own calls
    count_calls(monkeypatch, calls, refine, "fmap_to_p2p")     # ZoomOut's and ICP's
    return calls


def test_reduced_terms_are_blocks_of_the_largest(shape):
    """fmap_problem from descriptors reduced once at the largest size equals the one that
    reduces at its own size."""
    _, _, mesh, desc = shape
    mesh_b, desc_b, _ = _copy(shape, seed=3, rotate=True)
    ba, bb = fmaps.basis(mesh, 20), fmaps.basis(mesh_b, 20)
    da, db = fmaps._prepare_descriptors(desc, desc_b, 16)
    o = O(k=12).resolved(False)
    reduced = (fmaps.reduce_descriptors(ba, da, 12, o), fmaps.reduce_descriptors(bb, db, 12, o))
    for k in (6, 9, 12):
        own = fmaps.fmap_problem(ba, bb, da, db, o, k)
        shared = fmaps.fmap_problem(ba, bb, da, db, o, k, reduced=reduced)
        np.testing.assert_allclose(shared.H, own.H, rtol=1e-12, atol=1e-12)
        np.testing.assert_allclose(shared.lin, own.lin, rtol=1e-12, atol=1e-12)
    with pytest.raises(dep_core.ParameterError, match="reduced at size 12"):
        reduced[0].block(13)


def test_a_map_reduces_each_meshs_descriptors_once(shape, counted, monkeypatch):
    """Three map sizes, one orientation and one product reduction per mesh (six of each
    before), and the final ZoomOut starts from the chosen map's point map."""
    _, _, mesh, desc = shape
    mesh_b, desc_b, _ = _copy(shape, seed=4, rotate=True)
    monkeypatch.setattr(fmaps, "K_SELECT", 15)   # the sizes to 15, the final ZoomOut to 30
    opts = O(operator="lbo", k=(6, 8, 10), k_final=30)
    info = {}
    fmaps.fmap_match(mesh, mesh_b, desc, desc_b, opts, info=info)
    assert counted["orientation_operators"] == 2 and counted["descriptor_operators"] == 2
    # point-map conversions: each size's first and its ZoomOut steps to 15 (steps of
    # zoomout_step = 5), each repair's last one (its steps are subsampled), the final
    # ZoomOut's steps 25, 30 only (steps of final_step = 10)
    sizes = sum(len(range(k, 15, 5)) + 1 for k in opts.k)
    repaired = sum(1 for c in info["orientation"]["candidates"] if "repaired" in c["name"])
    assert counted["fmap_to_p2p"] == sizes + repaired + 2
    counted.clear()
    fmaps.fmap_match(mesh, mesh_b, desc, desc_b, replace(opts, final_step=5), info=info)
    assert counted["fmap_to_p2p"] == sizes + repaired + 3


def test_the_final_zoomout_starts_from_the_given_point_map(shape):
    _, _, mesh, desc = shape
    mesh_b, desc_b, _ = _copy(shape, seed=5, rotate=True)
    ba, bb = fmaps.basis(mesh, 30), fmaps.basis(mesh_b, 30)
    da, db = fmaps._prepare_descriptors(desc, desc_b, 16)
    C = fmaps.functional_map(ba, bb, da, db, O(k=10, operator="lbo"))
    start, _ = fmaps.fmap_to_p2p(C, ba, bb)
    plain = fmaps.zoomout_refine(C, ba, bb, 30)
    given = fmaps.zoomout_refine(C, ba, bb, 30, start=start)
    for x, y in zip(plain, given):
        np.testing.assert_array_equal(x, y)
    # no step left: the distances are still C's own map's
    same = fmaps.zoomout_refine(C, ba, bb, 10, start=start)
    np.testing.assert_array_equal(same[1], start)
    np.testing.assert_array_equal(same[2], fmaps.fmap_to_p2p(C, ba, bb)[1])


def test_bases_given_skip_the_geodesics_and_the_spectra(shape, counted):
    """compute_correspondence with each mesh's correspondence_basis (as the viewer's DEP jobs
    make them from their distances) computes no geodesics and no eigenpairs, and the map is
    the one computed from scratch."""
    _, _, mesh, desc = shape
    mesh_b, desc_b, _ = _copy(shape, seed=6, rotate=True)
    scratch = dep_core.compute_correspondence(mesh, mesh_b, desc, desc_b, OPTS)
    assert counted["geodesic_distances"] == 2 and counted["eigenpairs"] == 2
    g = {m: geodesics.geodesic_distances(m) for m in (mesh, mesh_b)}
    bases = tuple(dep_core.correspondence_basis(m, OPTS, distances=g[m]) for m in (mesh, mesh_b))
    counted.clear()
    reused = dep_core.compute_correspondence(mesh, mesh_b, desc, desc_b, OPTS, bases=bases)
    assert "geodesic_distances" not in counted and "eigenpairs" not in counted
    assert reused.operator == scratch.operator == "lbo+dep"
    np.testing.assert_array_equal(reused.target, scratch.target)
    np.testing.assert_allclose(reused.fmap, scratch.fmap, atol=1e-9)
    # one basis given: only the other mesh's geodesics and spectrum
    counted.clear()
    half = dep_core.compute_correspondence(mesh, mesh_b, desc, desc_b, OPTS,
                                           bases=(bases[0], None))
    assert counted["geodesic_distances"] == 1 and counted["eigenpairs"] == 1
    np.testing.assert_array_equal(half.target, scratch.target)
    # a basis too small for the options, or of another mesh, is not used
    counted.clear()
    dep_core.compute_correspondence(mesh, mesh_b, desc, desc_b, replace(OPTS, k_final=30),
                                    bases=(bases[1], bases[0]))
    assert counted["geodesic_distances"] == 2 and counted["eigenpairs"] == 2


def test_the_viewer_computes_each_meshs_geodesics_once(shape, counted):
    """The DEP job of each mesh keeps the geodesics it computed and returns; its follow-up
    (jobs.basis_job) makes the map basis from them and drops them; the map job then computes
    neither geodesics nor spectra for the operator, and its map is the one the pipeline makes
    from scratch; the follow-up's bar runs from 0 to 1 with 'for the map' stages."""
    from app.model import jobs
    from app.model.map_state import MapInputs

    _, _, mesh, _ = shape
    mesh_b, _, _ = _copy(shape, seed=7, rotate=True)
    spec = dep_core.DescriptorSpec(kind="dep")
    made = {}
    for slot, m in (("A", mesh), ("B", mesh_b)):
        job = jobs.descriptor_job(slot, m, spec, map_options=OPTS)
        res = job.run(None, None, None)
        assert counted.get("eigenpairs", 0) == 0        # the DEP result comes first
        assert job.geodesics.shape == (m.n_vertices,) * 2
        follow = jobs.basis_job(slot, m, OPTS, job.geodesics)
        job.geodesics = None
        assert follow.background and follow.kind == "basis"
        seen = []
        made[slot] = (res, follow.run(lambda f, s, seen=seen: seen.append((f, s)), None, None))
        assert follow.geodesics is None                  # dropped once it has run
        fractions = [f for f, _ in seen]
        assert fractions[0] == 0.0 and fractions == sorted(fractions) and fractions[-1] == 1.0
        assert all(s.startswith("for the map: ") for _, s in seen)
        counted.pop("eigenpairs")
    assert counted["geodesic_distances"] == 2
    (res_a, basis_a), (res_b, basis_b) = made["A"], made["B"]
    assert basis_a.mesh is mesh and basis_a.kept_operator("dep").shape == (10, 10)
    counted.clear()
    inputs = MapInputs(mesh, mesh_b, res_a.values, res_b.values, ("dep",),
                       ((res_a, res_b),), (basis_a, basis_b))
    out = jobs.correspondence_job(inputs, OPTS).run(None, None, None)
    assert "geodesic_distances" not in counted and "eigenpairs" not in counted
    scratch = dep_core.compute_correspondence(mesh, mesh_b, res_a.values, res_b.values, OPTS)
    np.testing.assert_array_equal(out.correspondence.target, scratch.target)
    # without map options (one mesh loaded, or a cached descriptor): nothing kept
    job = jobs.descriptor_job("A", mesh, spec)
    job.run(None, None, None)
    assert job.geodesics is None


def test_dep_match_fmap_has_one_progress_bar_to_the_end(tmp_path, monkeypatch, counted):
    """`dep match --method fmap`: each shape's geodesics computed once (the DEP descriptor
    and the DEP operator share them), and one progress bar from the first shape's geodesics
    to the map's end, never going back."""
    from meshgen import write_off

    from dep_core import cli

    V, F = bumpy(2)
    a = write_off(tmp_path / "a.off", V, F)
    b = write_off(tmp_path / "b.off", V * 1.1, F)
    seen = []

    class Bar:
        def __init__(self, label):
            seen.append((label, None))

        def __call__(self, fraction, stage):
            seen.append((fraction, stage))

        def close(self):
            pass

    monkeypatch.setattr(cli, "_Progress", Bar)
    monkeypatch.setenv("DEP_CACHE_DIR", str(tmp_path / "cache"))
    assert cli.main(["match", str(a), str(b), "--method", "fmap", "-o", str(tmp_path / "m.csv")]) == 0
    assert [label for label, s in seen if s is None] == ["A -> B functional map"]
    steps = [(f, s) for f, s in seen if s is not None]
    fractions = [f for f, _ in steps]
    assert fractions == sorted(fractions) and fractions[-1] == 1.0
    stages = [s for _, s in steps]
    for want in ("A: geodesics", "A: DEP", "B: WKS", "DEP operator", "ZoomOut k = 60"):
        assert any(s.startswith(want) for s in stages), want
    # the shapes' parts take half of the bar, the map the other half
    assert fractions[stages.index("B: descriptors")] == pytest.approx(0.5)
    assert counted["geodesic_distances"] == 2


def test_wks_from_a_larger_spectrum(shape, tmp_path):
    """compute_descriptor(spectrum=): WKS from the first pairs of a larger solve equals WKS
    solved alone to rounding; it neither reads nor writes the cache (its bits are the
    spectrum's); a distance kind or too few pairs are refused."""
    from dep_core.core import spectral
    from dep_core.core.descriptors import cache_key
    from dep_core.io.cache import DescriptorCache

    _, _, mesh, _ = shape
    spec = dep_core.DescriptorSpec("wks", dim=30, eigs=40)
    alone = dep_core.compute_descriptor(mesh, spec).values
    evals, evecs = spectral.eigenpairs(mesh, 60)
    cache = DescriptorCache(tmp_path / "cache")
    cache.put(cache_key(mesh, spec), np.zeros_like(alone))   # a stale entry is not read
    shared = dep_core.compute_descriptor(mesh, spec, spectrum=(evals, evecs), cache=cache)
    np.testing.assert_allclose(shared.values, alone, rtol=1e-7, atol=1e-10)
    assert not shared.from_cache and np.abs(shared.values).min() > 0
    np.testing.assert_array_equal(cache.get(cache_key(mesh, spec)), 0.0)   # not overwritten
    with pytest.raises(dep_core.ParameterError, match="needs 40 eigenpairs, the spectrum "
                                                      "given has 20"):
        dep_core.compute_descriptor(mesh, spec, spectrum=(evals[:20], evecs[:, :20]))
    with pytest.raises(dep_core.ParameterError, match="HKS and WKS only, not DEP"):
        dep_core.compute_descriptor(mesh, dep_core.DescriptorSpec("dep"),
                                    spectrum=(evals, evecs))


def test_dep_match_solves_each_meshs_spectrum_once(tmp_path, monkeypatch, counted):
    """dep match --method fmap: the map's basis and WKS come from one eigensolve per mesh
    (two before: WKS's 100 pairs, then the basis's), at the larger size."""
    from meshgen import write_off

    from dep_core import cli
    from dep_core.core import spectral

    V, F = bumpy(3)
    a = write_off(tmp_path / "a.off", V, F)
    b = write_off(tmp_path / "b.off", V * 1.02, F)
    sizes = []
    real = spectral.eigenpairs

    def spy(m, k=100, *args, **kw):
        sizes.append(k)
        return real(m, k, *args, **kw)
    monkeypatch.setattr(spectral, "eigenpairs", spy)
    monkeypatch.setenv("DEP_CACHE_DIR", str(tmp_path / "cache"))
    assert cli.main(["match", str(a), str(b), "-o", str(tmp_path / "m.csv"),
                     "--method", "fmap"]) == 0
    assert sizes == [O().basis_size] * 2 and O().basis_size > 100
    assert counted["geodesic_distances"] == 2
    m = np.loadtxt(tmp_path / "m.csv", delimiter=",", skiprows=1, comments="#")
    assert (m[:, 1] == np.arange(len(V))).mean() > 0.95


def test_dep_match_on_a_mesh_smaller_than_the_spectrum(tmp_path, monkeypatch):
    """A mesh with fewer vertices than WKS's 100 pairs: each solve clips with a warning, as
    before the shared spectrum (a shared one would leave WKS short of pairs)."""
    from meshgen import icosphere, write_off

    from dep_core import cli

    V, F = icosphere(1)                    # 42 vertices
    V = V * (1 + 0.1 * np.sin(3 * V[:, :1]))
    a = write_off(tmp_path / "a.off", V, F)
    b = write_off(tmp_path / "b.off", V * 1.01, F)
    monkeypatch.setenv("DEP_CACHE_DIR", str(tmp_path / "cache"))
    with pytest.warns(UserWarning, match="usable vertices"):
        assert cli.main(["match", str(a), str(b), "-o", str(tmp_path / "m.csv"),
                         "--method", "fmap"]) == 0
    assert np.loadtxt(tmp_path / "m.csv", delimiter=",", skiprows=1, comments="#").shape == (42, 3)

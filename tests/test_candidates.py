"""The orientation decision (dep_core.correspondence.orientation, .candidates) and landmarks
(.landmarks) on the bilateral bumpy sphere of tests/test_fmaps.py: a map with one mirrored
"limb" is told apart from the truth by its distortion and repaired; the whole mirror image is
isometric but turned over, which the orientation consistency sees; landmarks are kept exactly
and tell left from right."""
from __future__ import annotations

import numpy as np
import pytest
from test_fmaps import _copy, bumpy, reflection_map

import dep_core
from dep_core.core.errors import DepError, ParameterError
from dep_core.correspondence import candidates as cd
from dep_core.correspondence import fmaps
from dep_core.correspondence import landmarks as lmk
from dep_core.correspondence import orientation as ori
from dep_core.correspondence.options import CorrespondenceOptions as O


@pytest.fixture(scope="module")
def bilateral():
    V, F = bumpy(3)
    mesh = dep_core.mesh_from_arrays(V, F, name="bumpy")
    S = reflection_map(V)
    # one "limb": the bump at (0.7, 0.7, 0) and around it, sent to its mirror image
    c = np.array([0.7, 0.7, 0.0]) / np.linalg.norm([0.7, 0.7, 0.0])
    unit = V / np.linalg.norm(V, axis=1, keepdims=True)
    limb = unit @ c > 0.8
    partial = np.where(limb, S, np.arange(len(V)))
    return mesh, S, limb, partial


def test_consistency_tells_the_mirror_image_and_a_mirrored_limb(bilateral):
    mesh, S, limb, partial = bilateral
    ident = np.arange(mesh.n_vertices)
    assert ori.orientation_consistency(mesh, mesh, ident) == 1.0
    assert ori.orientation_consistency(mesh, mesh, S) < 0.02       # turned over everywhere
    share = mesh.areas[limb].sum() / mesh.total_area
    c = ori.orientation_consistency(mesh, mesh, partial)
    assert 1.0 - 2.5 * share < c < 1.0 - 0.5 * share                # about the limb's share
    assert np.isclose(fmaps.orientation_score(mesh, mesh, S), -1.0, atol=0.04)


def test_distortion_sees_the_limb_not_the_symmetry(bilateral):
    mesh, S, limb, partial = bilateral
    anch = cd.anchors(mesh, 32)
    ident = np.arange(mesh.n_vertices)
    d_id = cd.distortion(anch, mesh, ident)[0]
    d_s = cd.distortion(anch, mesh, S)[0]
    d_p = cd.distortion(anch, mesh, partial)[0]
    assert d_id.max() < 1e-6 and d_s.mean() < 0.01      # the mirror image is isometric
    assert d_p[limb].mean() > 10 * max(d_p[~limb].mean(), 1e-3)


def test_repair_sends_the_limb_back(bilateral):
    mesh, _, limb, partial = bilateral
    anch = cd.anchors(mesh, 32)
    fixed = cd.repair(anch, mesh, partial)
    assert (fixed[limb] == np.flatnonzero(limb)).mean() > 0.9
    assert (fixed[~limb] == np.flatnonzero(~limb)).mean() > 0.99
    # landmarks are kept whatever the repair says
    pinned = cd.repair(anch, mesh, partial, landmarks=np.array([[0, 5]]))
    assert pinned[0] == 5


def test_choose_prefers_consistency_among_competitive_energies():
    def c(name, cons, dist, resid=3.0, rounds=1):
        return cd.Candidate(name, 30, None, None, None, cons, dist, resid, rounds)

    # the mirror image (low distortion, turned over) loses to the truth even with the lower
    # residual (intrinsic descriptors cannot see it); a mirrored limb (consistent enough, but
    # distorted) is not competitive
    pick = cd.choose([c("mirror", 0.05, 0.010, 2.0), c("limb", 0.97, 0.050, 2.5),
                      c("truth", 0.95, 0.0105)])
    assert pick.name == "truth"
    # nothing repaired: the sizes' own maps compete alone
    pick = cd.choose([c("k=30", 0.93, 0.030, 2.5, 0), c("k=40", 0.94, 0.031, 2.4, 0)])
    assert pick.name == "k=40"


def _measured(rows):
    return [cd.Candidate(n, 30, None, None, None, o, d, r, rounds) for n, o, d, r, rounds in rows]


def test_choose_takes_the_repair_the_descriptors_confirm():
    """FAUST 084 -> 094 (a tuning pair), measured (consistency, mean anchor distortion,
    descriptor residual, repair rounds; final errors plain / sym. in the comments): the sizes'
    own maps mirror a hand, the repairs fix it, and the repairs that the distortion likes best
    are not the best maps. The rule before (the most consistent within 10 % of the lowest
    distortion) took 'k=40 repaired x1' (0.024); the residual takes 'k=30 repaired x2'."""
    cands = _measured([
        ("k=30", 0.935, 0.0522, 2.51, 0),               # 0.134 / 0.021
        ("k=40", 0.931, 0.0516, 2.34, 0),               # 0.211 / 0.022
        ("k=50", 0.912, 0.0523, 2.35, 0),               # 0.238 / 0.022
        ("k=30 repaired x1", 0.927, 0.0273, 2.40, 1),   # 0.018 / 0.017
        ("k=30 repaired x2", 0.930, 0.0280, 2.28, 2),   # 0.015 / 0.015
        ("k=40 repaired x1", 0.938, 0.0236, 3.27, 1),   # 0.024 / 0.024
        ("k=40 repaired x2", 0.934, 0.0237, 3.13, 2),   # 0.022 / 0.021
        ("k=50 repaired x1", 0.938, 0.0249, 3.37, 1),   # 0.026 / 0.026
        ("k=50 repaired x2", 0.938, 0.0255, 3.40, 2)])  # 0.026 / 0.026
    assert cd.choose(cands).name == "k=30 repaired x2"


def test_choose_keeps_a_mirrored_limb_out_despite_its_residual():
    """FAUST 005 -> 083 (far from isometric), measured: the flipped 'k=40' has the lowest
    residual and a distortion within 13 % of the lowest, but a repair lowered the distortion
    below it, so it does not compete."""
    cands = _measured([
        ("k=30", 0.881, 0.1024, 3.15, 0),               # 0.129 / 0.034 (flipped)
        ("k=40", 0.889, 0.0862, 3.06, 0),               # 0.173 / 0.033 (flipped)
        ("k=50", 0.845, 0.0835, 3.14, 0),               # 0.032 / 0.031
        ("k=30 repaired x1", 0.905, 0.0907, 4.67, 1),   # 0.029 / 0.029
        ("k=40 repaired x2", 0.920, 0.0862, 4.78, 2),   # 0.031 / 0.031
        ("k=50 repaired x1", 0.911, 0.0765, 4.85, 1),   # 0.030 / 0.029
        ("k=50 repaired x2", 0.919, 0.0770, 4.74, 2)])  # 0.031 / 0.031
    assert cd.choose(cands).name == "k=30 repaired x1"


def test_distortion_mean_and_residual_see_the_limb(bilateral):
    mesh, _, limb, partial = bilateral
    anch = cd.anchors(mesh, 32)
    ident = np.arange(mesh.n_vertices)
    dev_id, _ = cd.deviations(anch, mesh, ident)
    dev_p, _ = cd.deviations(anch, mesh, partial)
    assert dev_id.max() < 1e-6 and dev_p.mean() > 0.01
    assert dev_p[:, limb].mean() > 3 * dev_p[:, ~limb].mean()
    desc = dep_core.wks(mesh, n=20, k=40)
    assert cd.descriptor_residual(desc, desc, ident) == 0.0
    assert cd.descriptor_residual(desc, desc, partial) > 0.0


def test_fmap_match_reports_its_decision(bilateral):
    mesh = bilateral[0]
    shape = (mesh.vertices, mesh.faces, mesh, dep_core.wks(mesh, n=40, k=60))
    mesh_b, desc_b, truth = _copy(shape, seed=3, rotate=True)
    info = {}
    tgt, _ = fmaps.fmap_match(mesh, mesh_b, shape[3], desc_b,
                              O(operator="lbo", k=(15, 20), k_final=40), info=info)
    dec = info["orientation"]
    assert (tgt == truth).mean() > 0.99 and dec["consistency"] > 0.99
    names = [c["name"] for c in dec["candidates"]]
    assert all(c["residual"] >= 0.0 for c in dec["candidates"])
    # an exact copy: the repairs move nothing, so no repaired candidate is added
    assert dec["chosen"] in names and names == ["k=15", "k=20"]
    off = {}
    fmaps.fmap_match(mesh, mesh_b, shape[3], desc_b,
                     O(operator="lbo", k=(15, 20), k_final=40, decide_orientation=False), info=off)
    assert off["orientation"] == {}


def test_landmarks_are_kept_and_tell_left_from_right(bilateral):
    mesh, S = bilateral[0], bilateral[1]
    desc = dep_core.wks(mesh, n=40, k=60)
    shape = (mesh.vertices, mesh.faces, mesh, desc)
    mesh_b, desc_b, truth = _copy(shape, seed=3, rotate=True)
    ba, bb = fmaps.basis(mesh, 60), fmaps.basis(mesh_b, 60)
    # without the orientation term, three landmarks on one side of the plane of symmetry say
    # which way round: sent to the truth they give the truth, sent to their mirror images the
    # mirrored map
    side = np.flatnonzero(mesh.vertices[:, 0] > 0.4)[:3]
    for want in (truth, truth[S]):
        opts = O(operator="lbo", k=20, k_final=40, orientation="none",
                 landmarks=tuple((int(a), int(want[a])) for a in side))
        tgt, _ = fmaps.fmap_match(mesh, mesh_b, desc, desc_b, opts, bases=(ba, bb))
        np.testing.assert_array_equal(tgt[side], want[side])
        assert (tgt == want).mean() > 0.9


def test_landmark_files_and_ranges(tmp_path):
    f = tmp_path / "lm.csv"
    f.write_text("a,b\n1, 2\n\n# note\n3,4 # trailing\n")
    assert lmk.read_landmarks(f) == ((1, 2), (3, 4))
    f.write_text("1,2\nx,3\n")
    with pytest.raises(DepError, match=r"lm.csv:2"):
        lmk.read_landmarks(f)
    f.write_text("a,b\n")
    with pytest.raises(DepError, match="no landmark"):
        lmk.read_landmarks(f)
    with pytest.raises(ParameterError, match="outside A"):
        lmk.check_landmarks([(9, 0)], 5, 5)
    with pytest.raises(ParameterError, match="0-based"):
        O(landmarks=((-1, 2),))
    assert O(landmarks=[[1, 2]]).landmarks == ((1, 2),)

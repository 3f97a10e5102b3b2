"""The views' camera rules without Qt (app.model.camera): the up-axis guess on generated humans
and quadrupeds, framing every vertex, occlusion and turning to show hidden points."""
from __future__ import annotations

import meshgen
import numpy as np
import pytest

from app.model import camera as cam


def rotate_to(V, up_axis: str):
    """The y-up shape turned so that its up is ``up_axis`` (a proper rotation)."""
    if up_axis == "+y":
        return V
    if up_axis == "+z":   # y -> z, z -> -y
        return V @ np.array([[1, 0, 0], [0, 0, 1], [0, -1, 0]], float)
    if up_axis == "+x":   # y -> x, x -> -y
        return V @ np.array([[0, -1, 0], [1, 0, 0], [0, 0, 1]], float)
    raise ValueError(up_axis)


def test_standing_humans_and_quadrupeds_are_upright():
    V, F = meshgen.human()
    assert cam.guess_up(V, F) == "+y"               # tallest axis
    for axis in ("+z", "+x"):                        # SCAPE-style x-up, scans z-up
        assert cam.guess_up(rotate_to(V, axis), F) == axis
    Q, G = meshgen.quadruped()
    ext = np.ptp(Q, axis=0)
    assert ext[1] > ext[2] > ext[0]                  # longest along the body, not up
    assert cam.guess_up(Q, G) == "+z"                # the longest-axis rule got this wrong
    # the same animal in a y-up file (body along z): still upright
    Qy = Q @ np.array([[1, 0, 0], [0, 0, -1], [0, 1, 0]], float)   # z -> y
    assert cam.guess_up(Qy, G) == "+y"


def test_a_flat_shape_is_seen_from_above():
    V, F = meshgen.grid(8, 6)
    assert cam.guess_up(V, F) == "+z"


def test_both_views_look_from_one_direction():
    V, _ = meshgen.human()
    assert cam.broad_side(V, "+y").tolist() == [0.0, 0.0, 1.0]    # the front
    Q, _ = meshgen.quadruped()
    assert cam.broad_side(Q, "+z").tolist() == [-1.0, 0.0, 0.0]   # the side


def sitting_animal():
    """A bunny-like shape, y up: as long (x) as it is tall (y), a flat back it could also rest
    on; the Stanford bunny's proportions."""
    return meshgen._union([meshgen.box((0, 0.25, 0), (1.0, 0.5, 0.5)),       # body
                           meshgen.box((0.35, 0.65, 0), (0.35, 0.3, 0.3)),    # head
                           meshgen.box((0.3, 0.88, 0), (0.1, 0.18, 0.06))])   # ear


def test_a_sitting_animal_as_long_as_tall_is_upright():
    """Defect 7 of issue 17: the bunny was guessed lying on its side (+x, the barely longer
    axis, on which it also rests); of near-equal axes the one it rests on best wins."""
    V, F = sitting_animal()
    ext = np.ptp(V, axis=0)
    assert ext[0] > ext[1] > cam.NEAR_EQUAL * ext[0]
    m = cam.rest_margins(V, F)
    assert m["+x"] > 0.01 and m["+y"] > m["+x"]
    assert cam.guess_up(V, F) == "+y"
    assert cam.guess_up(rotate_to(V, "+z"), F) == "+z"


@pytest.mark.parametrize("up", ["+y", "+z", "-x"])
def test_the_default_view_is_a_raised_three_quarter_view(up):
    """Defect 7: the fandisk was seen exactly side-on and looked flat. The default direction is
    the broad side turned 30° about up and raised 20° above the horizon."""
    V, _ = meshgen.human()
    d, side, u = cam.view_direction(V, up), cam.broad_side(V, up), cam.axis_vector(up)
    assert np.isclose(np.linalg.norm(d), 1.0)
    assert np.degrees(np.arcsin(d @ u)) == pytest.approx(cam.THREE_QUARTER[1])   # raised
    flat = d - (d @ u) * u
    flat /= np.linalg.norm(flat)
    assert np.degrees(np.arccos(flat @ side)) == pytest.approx(cam.THREE_QUARTER[0])
    assert d @ side > 0.75                                        # still the broad side
    # a box seen from the three-quarter view shows three of its faces, not one
    normals = np.vstack([np.eye(3), -np.eye(3)])
    assert int((normals @ d > 0.1).sum()) == 3


@pytest.mark.parametrize("aspect", [0.6, 1.0, 1.8])
def test_frame_shows_every_vertex(aspect):
    V, _ = meshgen.human()
    V = V.copy()
    V[V[:, 1] > 1.7, 1] += 0.4                       # a raised hand / a tall head
    for up in ("+y", "+z", "-x"):
        U = rotate_to(V, "+y")
        d = cam.view_direction(U, up)
        c = cam.frame(U, d, cam.axis_vector(up), aspect)
        ndc = cam.project(U, c, aspect)
        assert np.abs(ndc).max() <= 1.0              # nothing cropped
        assert np.abs(ndc).max() > 0.85              # and not lost in the middle


def test_occlusion_and_turning():
    V, F = meshgen.box(size=(1, 1, 1), n=4)
    front = int(np.argmin(np.linalg.norm(V - [0, 0, 0.5], axis=1)))    # +z face's centre
    back = int(np.argmin(np.linalg.norm(V - [0, 0, -0.5], axis=1)))    # -z face's centre
    c = cam.frame(V, [0, 0, 1], [0, 1, 0])
    hidden = cam.occluded(V, F, c.position, V[[front, back]], tolerance=1e-6)
    assert hidden.tolist() == [False, True]
    turned = cam.turn_to_show(V, F, V[[back]], [0, 1, 0], prefer=[0, 0, 1], tolerance=1e-6)
    assert not cam.occluded(V, F, turned.position, V[[back]], tolerance=1e-6).any()
    assert float(turned.direction @ [0, 0, 1]) < 0.5   # it had to turn
    with pytest.raises(ValueError):
        cam.axis_vector("up")


def _hidden_by_loop(V, F, eye, p, tolerance):
    """Reference: the segment eye -> p against each triangle in turn (plain Möller–Trumbore)."""
    seg = p - eye
    length = np.linalg.norm(seg)
    d = seg / length
    for f in F:
        v0, e1, e2 = V[f[0]], V[f[1]] - V[f[0]], V[f[2]] - V[f[0]]
        h = np.cross(d, e2)
        a = e1 @ h
        if abs(a) <= 1e-14:
            continue
        s = eye - v0
        u, q = (s @ h) / a, np.cross(s, e1)
        v, t = (d @ q) / a, (e2 @ q) / a
        if u >= 0 and v >= 0 and u + v <= 1 and 1e-9 * length < t < length - tolerance:
            return True
    return False


def test_occluder_kept_for_one_surface_agrees_with_a_per_triangle_loop():
    V, F = meshgen.box(size=(1, 1, 1), n=3)
    rng = np.random.default_rng(5)
    surface = cam.Occluder(V, F)
    seen = []
    for _ in range(40):
        eye = rng.normal(size=3) * 3
        pts = V[rng.integers(0, len(V), 3)]
        got = surface.occluded(eye, pts, tolerance=1e-6)
        want = [_hidden_by_loop(V, F, eye, p, 1e-6) for p in pts]
        assert got.tolist() == want
        assert cam.occluded(V, F, eye, pts, tolerance=1e-6).tolist() == want
        seen += want
    assert 0 < sum(seen) < len(seen)     # both hidden and visible points were tested

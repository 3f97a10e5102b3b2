"""Where the views look from, without Qt or VTK: the up axis, framing, occlusion, turning.

* :func:`guess_up`: the ``auto`` up axis — a guess that stands humans *and* quadrupeds upright:
  among the signed world axes it takes the one the shape would rest on (its centre of mass over
  the footprint of its lowest part), preferring long axes, positive signs and then y, z, x;
* :func:`view_direction`: one viewing direction for both views: the reference shape's broad
  side (across its shortest horizontal extent: a human's front, a quadruped's flank) from a
  slightly raised three-quarter angle (:data:`THREE_QUARTER`), so that no shape is seen exactly
  side-on and flat;
* :func:`frame`: a perspective camera that shows the whole shape (every vertex inside the view,
  with a margin and room for the colour bar on the right);
* :func:`occluded`: which points are hidden behind the surface from an eye point (a segment /
  triangle test on every face, vectorised);
* :func:`turn_to_show`: the direction nearest to a preferred one from which given points are
  visible (the scripted ``--pick`` and "look at").

Every function takes plain arrays and returns plain values; the views apply them to their VTK
cameras (docs/SPEC.md §7).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

#: The up-axis choices of View ▸ Up axis and ``--up``.
UP_CHOICES = ("auto", "+x", "-x", "+y", "-y", "+z", "-z")
#: Preference among axes of near-equal extent (standing figures: FAUST y-up, many scans z-up).
AXIS_PREFERENCE = (1, 2, 0)
#: The vertical view angle of the views' cameras (VTK's default), in degrees.
VIEW_ANGLE = 30.0
#: The part of the view (normalised device x, from -1 to 1) the shape may use: the colour bar
#: takes the right edge.
USABLE_X = (-0.97, 0.66)
USABLE_Y = 0.93
#: The default view's turn from the broad side (azimuth about up, towards the screen's right)
#: and its raise above the horizon, in degrees: a three-quarter view that shows depth.
THREE_QUARTER = (30.0, 20.0)
#: Two axes whose extents are within this ratio are "near-equal": the guess then takes the one
#: the shape rests on best rather than the (barely) longer one.
NEAR_EQUAL = 0.9


@dataclass(frozen=True)
class Camera:
    """A perspective camera: eye position, focal point, view-up, and the window centre shift
    (normalised device x) that keeps the shape clear of the colour bar."""

    position: tuple[float, float, float]
    focal_point: tuple[float, float, float]
    view_up: tuple[float, float, float]
    window_center: tuple[float, float] = (0.0, 0.0)

    @property
    def direction(self) -> np.ndarray:
        """Unit vector from the focal point towards the eye."""
        d = np.subtract(self.position, self.focal_point)
        return d / max(float(np.linalg.norm(d)), 1e-300)

    @property
    def distance(self) -> float:
        return float(np.linalg.norm(np.subtract(self.position, self.focal_point)))


def axis_vector(name: str) -> np.ndarray:
    """'+y' -> (0, 1, 0), '-z' -> (0, 0, -1).

    Examples
    --------
    >>> axis_vector("+y").tolist(), axis_vector("-x").tolist()
    ([0.0, 1.0, 0.0], [-1.0, 0.0, 0.0])
    """
    if name not in UP_CHOICES[1:]:
        raise ValueError(f"unknown axis {name!r}; choose one of {', '.join(UP_CHOICES[1:])}")
    v = np.zeros(3)
    v["xyz".index(name[1])] = 1.0 if name[0] == "+" else -1.0
    return v


def axis_name(axis: int, sign: float = 1.0) -> str:
    """(1, +1) -> '+y'."""
    return ("+" if sign >= 0 else "-") + "xyz"[axis]


def vertex_areas(vertices: np.ndarray, faces: np.ndarray | None) -> np.ndarray:
    """A third of the area of the triangles around each vertex (ones without faces)."""
    V = np.asarray(vertices, dtype=np.float64)
    if faces is None or len(faces) == 0:
        return np.ones(len(V))
    F = np.asarray(faces, dtype=np.int64)
    a = 0.5 * np.linalg.norm(np.cross(V[F[:, 1]] - V[F[:, 0]], V[F[:, 2]] - V[F[:, 0]]), axis=1)
    w = np.zeros(len(V))
    for k in range(3):
        np.add.at(w, F[:, k], a / 3.0)
    return w


def vertex_normals(vertices: np.ndarray, faces: np.ndarray) -> np.ndarray:
    """Area-weighted unit vertex normals (zero for a vertex without faces)."""
    V = np.asarray(vertices, dtype=np.float64)
    F = np.asarray(faces, dtype=np.int64)
    fn = np.cross(V[F[:, 1]] - V[F[:, 0]], V[F[:, 2]] - V[F[:, 0]])
    n = np.zeros_like(V)
    for k in range(3):
        np.add.at(n, F[:, k], fn)
    norm = np.linalg.norm(n, axis=1, keepdims=True)
    return np.divide(n, norm, out=np.zeros_like(n), where=norm > 0)


def _support_margin(points2d: np.ndarray, com2d: np.ndarray) -> float:
    """Signed distance of ``com2d`` inside the convex hull of ``points2d`` (negative outside,
    -inf for a degenerate footprint)."""
    from scipy.spatial import ConvexHull, QhullError

    pts = np.unique(np.round(points2d, 12), axis=0)
    if len(pts) < 3:
        return -np.inf
    try:
        hull = ConvexHull(pts)
    except (QhullError, ValueError):
        return -np.inf
    # hull.equations: n·x + b <= 0 inside, n unit
    return float(-(hull.equations[:, :2] @ com2d + hull.equations[:, 2]).max())


def rest_margins(vertices: np.ndarray, faces: np.ndarray | None = None,
                 slab: float = 0.1) -> dict[str, float]:
    """For every signed axis, how well the shape would rest on it, as a fraction of its size.

    The footprint is the convex hull of the vertices within ``slab`` of the extent from the
    lowest point along the axis; the margin is how far inside it the centre of mass (area
    weighted) falls, over the footprint plane's diagonal (negative: it would topple).
    """
    V = np.asarray(vertices, dtype=np.float64)
    w = vertex_areas(V, faces)
    com = (V * w[:, None]).sum(0) / max(float(w.sum()), 1e-300)
    ext = np.ptp(V, axis=0)
    out = {}
    for a in range(3):
        rest = [b for b in range(3) if b != a]
        size = max(float(np.hypot(ext[rest[0]], ext[rest[1]])), 1e-300)
        for sign in (1.0, -1.0):
            h = sign * V[:, a]
            low = h <= h.min() + slab * max(float(ext[a]), 1e-300)
            out[axis_name(a, sign)] = _support_margin(V[low][:, rest], com[rest]) / size
    return out


def guess_up(vertices: np.ndarray, faces: np.ndarray | None = None) -> str:
    """The ``auto`` up axis: '+x' … '-z'.

    The two longest axes are the candidates (a standing human is tallest along up; a quadruped
    is longest along its body and up is its second axis). In order of extent (near-equal
    extents: y, z, x), the first positive axis on which the shape rests stably (its centre of
    mass over its lowest part's footprint, :func:`rest_margins`) is up; then the first
    negative one; then the shortest axis of a flat shape; else the candidate nearest to
    resting. On the shapes of FAUST, SCAPE-like scans, TOSCA and SHREC'16 this gets standing
    humans and standing quadrupeds right; jumping or grazing poses can fool it (View ▸ Up
    axis and ``--up`` override it).

    Examples
    --------
    >>> rng = np.random.default_rng(0)
    >>> box = rng.uniform(-1, 1, size=(400, 3)) * [0.3, 1.7, 0.2]   # tall along y
    >>> guess_up(box)
    '+y'
    """
    V = np.asarray(vertices, dtype=np.float64)
    if len(V) < 4:
        return "+y"
    ext = np.ptp(V, axis=0)
    top = float(ext.max())
    if top <= 0:
        return "+y"
    # extent order, near-equal extents (within 10%) by the preference y, z, x
    order = sorted(range(3), key=lambda a: (-int(float(ext[a]) / top * 10 + 1e-9),
                                            AXIS_PREFERENCE.index(a)))
    margins = rest_margins(V, faces)
    a0, a1 = order[:2]
    if ext[a1] >= NEAR_EQUAL * ext[a0]:
        # near-equal: the one it rests on best (the Stanford bunny is as long as it is tall,
        # and lay on its side when the barely longer axis won)
        order[:2] = sorted((a0, a1), key=lambda a: -margins[axis_name(a, 1.0)])
    for sign in (1.0, -1.0):
        for a in order[:2]:
            if margins[axis_name(a, sign)] > 0.01:
                return axis_name(a, sign)
    if ext[order[2]] < 0.15 * top and margins[axis_name(order[2], 1.0)] > 0.01:
        return axis_name(order[2], 1.0)   # flat: seen from above
    return max((axis_name(a, 1.0) for a in order[:2]), key=lambda n: margins[n])


def resolve_up(choice: str, vertices: np.ndarray, faces: np.ndarray | None = None) -> str:
    """The up axis a view uses: ``choice`` itself, or :func:`guess_up` for 'auto'."""
    if choice == "auto":
        return guess_up(vertices, faces)
    axis_vector(choice)  # validates
    return choice


def broad_side(vertices: np.ndarray, up: str) -> np.ndarray:
    """Unit vector from the shape towards the eye that faces its broad side: along the shorter
    of the two horizontal world axes (the figure's depth), on the side that keeps a
    right-handed picture.

    Examples
    --------
    >>> v = np.array([[0, 0, 0], [0.5, 1.7, 0.3]])
    >>> broad_side(v, "+y").tolist()
    [0.0, 0.0, 1.0]
    """
    V = np.asarray(vertices, dtype=np.float64)
    ext = np.ptp(V, axis=0)
    u = "xyz".index(up[1])
    rest = [a for a in range(3) if a != u]
    depth = min(rest, key=lambda a: (ext[a] >= 0.98 * ext[next(b for b in rest if b != a)],
                                     ext[a]))
    d = np.zeros(3)
    # y-up shapes are looked at from +depth, z- and x-up ones from -depth (FAUST and the demo
    # pair face the camera); a negative up mirrors the side
    d[depth] = 1.0 if u == 1 else -1.0
    if up[0] == "-":
        d[depth] = -d[depth]
    return d


def view_direction(vertices: np.ndarray, up: str,
                   angles: tuple[float, float] = THREE_QUARTER) -> np.ndarray:
    """Unit vector from the shape towards the eye of the default view: :func:`broad_side`
    turned by ``angles`` = (azimuth about up towards the screen's right, elevation), degrees.

    Examples
    --------
    >>> v = np.array([[0, 0, 0], [0.5, 1.7, 0.3]])
    >>> view_direction(v, "+y", (0.0, 0.0)).tolist()
    [0.0, 0.0, 1.0]
    >>> view_direction(v, "+y").round(3).tolist()       # right, raised, towards +z
    [0.47, 0.342, 0.814]
    """
    d0 = broad_side(vertices, up)
    u = axis_vector(up)
    r = np.cross(u, d0)
    az, el = np.radians(angles[0]), np.radians(angles[1])
    return np.cos(el) * (np.cos(az) * d0 + np.sin(az) * r) + np.sin(el) * u


def _basis(direction: np.ndarray, up: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(right, up, towards-eye) orthonormal, up made perpendicular to the direction."""
    d = np.asarray(direction, dtype=np.float64)
    d = d / np.linalg.norm(d)
    u = np.asarray(up, dtype=np.float64)
    u = u - d * float(u @ d)
    if np.linalg.norm(u) < 1e-6:  # looking straight along up: any perpendicular
        alt = np.eye(3)[int(np.argmin(np.abs(d)))]
        u = alt - d * float(alt @ d)
    u = u / np.linalg.norm(u)
    r = np.cross(u, d)  # screen right = up x towards-eye
    return r, u, d


def view_basis(direction, up) -> np.ndarray:
    """(3, 3) rotation whose rows are the screen's right, up and towards-eye axes of a camera
    looking along ``-direction`` with ``up`` up: ``V @ view_basis(d, u).T`` is ``V`` as that
    camera sees it, y up and the eye on +z (how the polyscope inspector gets the views' frame).

    Examples
    --------
    >>> view_basis([0, 0, 1], [0, 1, 0]).tolist()
    [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]]
    """
    return np.stack(_basis(np.asarray(direction, float), np.asarray(up, float)))


def frame(vertices: np.ndarray, direction, up, aspect: float = 1.0,
          view_angle: float = VIEW_ANGLE, margin: float = 1.04) -> Camera:
    """A camera looking along ``-direction`` that shows every vertex (nothing cropped).

    ``aspect`` is the view's width over its height. The shape is centred in the usable part of
    the view (:data:`USABLE_X`, left of the colour bar) and the eye is as close as it can be
    with every vertex inside that part, ``margin`` to spare.

    Examples
    --------
    >>> V = np.array([[-1, -2, -0.5], [1, 2, 0.5]], dtype=float)
    >>> cam = frame(V, [0, 0, 1], [0, 1, 0], aspect=1.0)
    >>> cam.view_up
    (0.0, 1.0, 0.0)
    >>> bool(np.all(np.abs(project(V, cam, 1.0)) <= 1.0))
    True
    """
    V = np.asarray(vertices, dtype=np.float64)
    r, u, d = _basis(np.asarray(direction, float), np.asarray(up, float))
    center = 0.5 * (V.min(0) + V.max(0))
    P = V - center
    x, y = P @ r, P @ u
    center = center + r * 0.5 * (x.min() + x.max()) + u * 0.5 * (y.min() + y.max())
    P = V - center
    x, y, z = P @ r, P @ u, P @ d
    t = np.tan(np.radians(view_angle) / 2.0)
    half_x = 0.5 * (USABLE_X[1] - USABLE_X[0])
    need = np.maximum(np.abs(y) * margin / (t * USABLE_Y),
                      np.abs(x) * margin / (t * max(aspect, 1e-6) * half_x))
    dist = float(np.max(z + need)) if len(V) else 1.0
    dist = max(dist, 1e-9, float(np.max(z)) * 1.01 if len(V) else 0.0)
    pos = center + d * dist
    wc = (0.5 * (USABLE_X[0] + USABLE_X[1]), 0.0)
    return Camera(tuple(float(c) for c in pos), tuple(float(c) for c in center),
                  tuple(float(c) for c in u), (float(wc[0]), 0.0))


def project(points: np.ndarray, cam: Camera, aspect: float,
            view_angle: float = VIEW_ANGLE) -> np.ndarray:
    """Normalised device coordinates (x, y) of world points, in the usable part's frame: the
    usable part of the view is [-1, 1]² (tests and :func:`frame`)."""
    P = np.asarray(points, dtype=np.float64) - np.asarray(cam.focal_point)
    r, u, d = _basis(cam.direction, np.asarray(cam.view_up))
    depth = cam.distance - P @ d
    t = np.tan(np.radians(view_angle) / 2.0)
    half_x = 0.5 * (USABLE_X[1] - USABLE_X[0])
    return np.stack([(P @ r) / (depth * t * aspect * half_x), (P @ u) / (depth * t * USABLE_Y)],
                    axis=1)


def _cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Row-wise cross product of (N, 3) arrays (``np.cross`` is ~2x slower at this size)."""
    out = np.empty(np.broadcast_shapes(a.shape, b.shape))
    out[:, 0] = a[:, 1] * b[:, 2] - a[:, 2] * b[:, 1]
    out[:, 1] = a[:, 2] * b[:, 0] - a[:, 0] * b[:, 2]
    out[:, 2] = a[:, 0] * b[:, 1] - a[:, 1] * b[:, 0]
    return out


class Occluder:
    """:func:`occluded` on one surface, its per-face edges and normals computed once (a view
    tests its markers at every pick, :func:`turn_to_show` tens of eyes).

    Möller–Trumbore with the products that depend only on the surface or only on the eye
    taken out of the per-point loop: for the segment direction ``d``,
    ``e1·(d×e2) = -d·(e1×e2)`` and ``s·(d×e2) = d·(e2×s)``.
    """

    def __init__(self, vertices: np.ndarray, faces: np.ndarray):
        V = np.asarray(vertices, dtype=np.float64)
        F = np.asarray(faces, dtype=np.int64)
        self.v0 = V[F[:, 0]]
        self.e1 = V[F[:, 1]] - self.v0
        self.e2 = V[F[:, 2]] - self.v0
        self.normal = _cross(self.e1, self.e2)

    def occluded(self, eye, points, tolerance: float = 0.0) -> np.ndarray:
        """Whether each point is hidden from ``eye`` (see :func:`occluded`)."""
        eye = np.asarray(eye, dtype=np.float64)
        s = eye - self.v0
        q = _cross(s, self.e1)
        w = _cross(self.e2, s)
        t_num = np.einsum("ij,ij->i", self.e2, q)
        out = []
        for p in np.atleast_2d(np.asarray(points, dtype=np.float64)):
            seg = p - eye
            length = float(np.linalg.norm(seg))
            if length == 0:
                out.append(False)
                continue
            d = seg / length
            a = -(self.normal @ d)
            ok = np.abs(a) > 1e-14
            inv = np.divide(1.0, a, out=np.zeros_like(a), where=ok)
            uu = (w @ d) * inv
            vv = (q @ d) * inv
            tt = t_num * inv
            hit = ok & (uu >= 0) & (vv >= 0) & (uu + vv <= 1) & (tt > 1e-9 * length) & \
                (tt < length - max(tolerance, 1e-9 * length))
            out.append(bool(hit.any()))
        return np.array(out, dtype=bool)


def occluded(vertices: np.ndarray, faces: np.ndarray, eye, points,
             tolerance: float = 0.0) -> np.ndarray:
    """Whether each point is hidden from ``eye``: the segment eye → point crosses a triangle
    more than ``tolerance`` (a length) before the point (Möller–Trumbore on every face;
    :class:`Occluder` keeps the surface's part for many tests).

    Examples
    --------
    >>> V = np.array([[-1, -1, 0], [1, -1, 0], [0, 1, 0]], float)
    >>> occluded(V, np.array([[0, 1, 2]]), [0, 0, 5], [[0, 0, -1], [0, 0, 1]]).tolist()
    [True, False]
    """
    return Occluder(vertices, faces).occluded(eye, points, tolerance)


def candidate_directions(prefer, up, steps: int = 12) -> list[np.ndarray]:
    """Directions around ``up`` (azimuth steps of 360/steps degrees, elevations 0, ±35°, ±70°),
    nearest to ``prefer`` first."""
    _r, u, d0 = _basis(np.asarray(prefer, float), np.asarray(up, float))
    r = np.cross(u, d0)
    dirs = []
    for elev in (0.0, 35.0, -35.0, 70.0, -70.0):
        for k in range(steps):
            az = 2 * np.pi * k / steps
            h = np.cos(az) * d0 + np.sin(az) * r
            e = np.radians(elev)
            dirs.append(np.cos(e) * h + np.sin(e) * u)
    p = np.asarray(prefer, float) / max(float(np.linalg.norm(prefer)), 1e-300)
    dirs.sort(key=lambda v: -float(v @ p))
    return [np.asarray(p)] + dirs


def turn_to_show(vertices: np.ndarray, faces: np.ndarray, points, up, prefer,
                 aspect: float = 1.0, tolerance: float = 0.0,
                 surface: Occluder | None = None) -> Camera:
    """The framed camera (:func:`frame`) nearest to direction ``prefer`` from which every one
    of ``points`` is visible; when none shows them all, the one showing the most (the first
    point counting most). ``surface``: the :class:`Occluder` of (vertices, faces), if kept."""
    pts = np.atleast_2d(np.asarray(points, dtype=np.float64))
    surface = surface or Occluder(vertices, faces)
    best, best_score = None, None
    for d in candidate_directions(prefer, up):
        cam = frame(vertices, d, up, aspect)
        hidden = surface.occluded(cam.position, pts, tolerance)
        if not hidden.any():
            return cam
        score = tuple(not h for h in hidden)
        if best_score is None or score > best_score:
            best, best_score = cam, score
    return best


__all__ = [
    "AXIS_PREFERENCE",
    "NEAR_EQUAL",
    "THREE_QUARTER",
    "UP_CHOICES",
    "VIEW_ANGLE",
    "Camera",
    "Occluder",
    "axis_name",
    "axis_vector",
    "broad_side",
    "candidate_directions",
    "frame",
    "guess_up",
    "occluded",
    "project",
    "resolve_up",
    "rest_margins",
    "turn_to_show",
    "vertex_areas",
    "vertex_normals",
    "view_basis",
    "view_direction",
]

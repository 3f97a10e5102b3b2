"""Entry point of the polyscope inspector process (started by :mod:`app.polyscope_payload`).

``python -m app.polyscope_inspector PAYLOAD.npz [--screenshot PNG] [--backend openGL3_egl]
[--show QUANTITY] [--delete-payload]``

Shows mesh A and, to its right, mesh B, with every descriptor column as a vertex scalar quantity
on both, the dissimilarity map, the transferred colours of the matches and markers at the picked
vertex and its best match; each mesh turned into the viewer's frame when the payload has one
(the views' up axis on polyscope's +y, their default view from its front), so the inspector shows
the shapes upright as the viewer does. With ``--screenshot`` it renders one frame to the PNG and
exits 0.

Exit codes: 0 done, 2 bad payload or arguments, 3 the graphics backend cannot start; on error one
line on stderr.
"""
from __future__ import annotations

import argparse
import os
import sys
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from dep_core import DepError

from .polyscope_payload import (
    EXIT_NO_BACKEND,
    default_column,
    read_payload,
    side_by_side_offset,
    transferred_colors,
    xyz_colors,
)

BACKENDS = ("auto", "openGL3_glfw", "openGL3_egl", "openGL_mock")
SCREENSHOT_SIZE = (1280, 720)
DESCRIPTOR_CMAP = "viridis"
DISSIMILARITY_CMAP = "turbo"
PICK_COLOR = (0.9, 0.1, 0.1)
MATCH_COLOR = (1.0, 1.0, 1.0)  # the paper's white ball at the best match


class _Parser(argparse.ArgumentParser):
    def error(self, message: str) -> None:  # one line, exit 2, as for a bad payload
        _fail(f"polyscope_inspector: {message}", 2)


def _fail(message: str, code: int) -> None:
    print(message.splitlines()[0] if message else "error", file=sys.stderr)
    sys.stderr.flush()
    raise SystemExit(code)


def main(argv: Sequence[str] | None = None) -> int:
    """Run the inspector; returns the exit code (see the module docstring).

    Examples
    --------
    >>> main(["missing.npz"])   # doctest: +SKIP
    2
    """
    parser = _Parser(prog="python -m app.polyscope_inspector", description=__doc__.splitlines()[0])
    parser.add_argument("payload", help="the .npz written by app.polyscope_payload")
    parser.add_argument("--screenshot", metavar="PNG", help="render one frame to PNG and exit")
    parser.add_argument("--backend", choices=BACKENDS, default=None,
                        help="polyscope backend (default: auto; openGL3_egl when there is no "
                             "display and a screenshot is asked for)")
    parser.add_argument("--show", metavar="QUANTITY", default=None,
                        help="quantity shown first: a column name (default: the first DEP "
                             "scale), 'dissimilarity' or 'matches'")
    parser.add_argument("--delete-payload", action="store_true",
                        help="remove the payload file once loaded (the launcher's temp copy)")
    args = parser.parse_args(argv)

    try:
        payload = read_payload(args.payload)
    except DepError as exc:
        _fail(str(exc), 2)
    if args.delete_payload:
        Path(args.payload).unlink(missing_ok=True)
    shows = [str(c) for c in payload["columns"]] + [k for k in ("dissimilarity", "matches")
                                                    if k in payload]
    if args.show is not None and args.show not in shows:
        _fail(f"--show {args.show}: not in the payload (it has {', '.join(shows)})", 2)
    if args.screenshot and not Path(args.screenshot).resolve().parent.is_dir():
        _fail(f"{args.screenshot}: the folder does not exist", 2)

    ps = _start_polyscope(_choose_backend(args.backend, bool(args.screenshot)),
                          headless=bool(args.screenshot))
    points = register_scene(ps, payload, show=args.show)
    ps.reset_camera_to_home_view()
    frame_camera(ps, points)
    if args.screenshot:
        ps.screenshot(str(args.screenshot), transparent_bg=False)
        if not Path(args.screenshot).is_file():
            _fail(f"{args.screenshot}: polyscope wrote no screenshot", 1)
    else:
        ps.show()
    return 0


def _choose_backend(backend: str | None, screenshot: bool) -> str:
    if backend:
        return backend
    no_display = sys.platform.startswith("linux") and not (os.environ.get("DISPLAY")
                                                            or os.environ.get("WAYLAND_DISPLAY"))
    return "openGL3_egl" if screenshot and no_display else "auto"


def _start_polyscope(backend: str, headless: bool):
    import polyscope as ps  # imported late: a bad payload is reported without touching GL

    ps.set_program_name("DEP inspector")
    ps.set_verbosity(0)
    if headless:
        ps.set_window_size(*SCREENSHOT_SIZE)
    try:
        ps.init(backend)
    except Exception as exc:  # noqa: BLE001 (polyscope raises RuntimeError: no display, no EGL device, ...)
        _fail(f"polyscope: cannot start the {backend} backend ({exc})", EXIT_NO_BACKEND)
    ps.set_ground_plane_mode("shadow_only")
    ps.set_up_dir("y_up")          # the payload's frames put the viewer's up on +y
    ps.set_front_dir("z_front")
    return ps


def register_scene(ps, p: dict, show: str | None = None) -> np.ndarray:
    """Register both meshes and all their quantities with an initialised polyscope module.

    ``show`` picks the quantity enabled at start: a column name (on both meshes; default the
    first DEP scale), ``"dissimilarity"`` (on the mesh opposite the pick, the first DEP scale on
    the picked one) or ``"matches"`` (the transferred colours). Returns the vertices of both
    meshes as placed in the scene (B shifted), for the camera.

    Examples
    --------
    >>> register_scene(polyscope, read_payload("payload.npz"))   # doctest: +SKIP
    """
    # each mesh in the viewer's frame (y up, seen from +z) when the payload has one
    va, vb = (p[f"{k}_vertices"] @ p[f"{k}_frame"].T if f"{k}_frame" in p
              else p[f"{k}_vertices"] for k in ("a", "b"))
    vb = vb + side_by_side_offset(va, vb)
    columns = [str(c) for c in p["columns"]]
    side = str(p.get("pick_side", "A"))
    first = columns.index(show) if show in columns else default_column(columns)
    on = {"A": first, "B": first}  # column enabled on each mesh (None: none)
    if show == "matches":
        on = {"A": None, "B": None}
    elif show == "dissimilarity" or (first is None and "dissimilarity" in p):
        on["B" if side == "A" else "A"] = None
    mesh_a = ps.register_surface_mesh(f"A: {_label(p['a_name'])}", va, p["a_faces"],
                                      smooth_shade=True)
    mesh_b = ps.register_surface_mesh(f"B: {_label(p['b_name'])}", vb, p["b_faces"],
                                      smooth_shade=True)
    for key, mesh, desc in (("A", mesh_a, p["desc_a"]), ("B", mesh_b, p["desc_b"])):
        for q, name in enumerate(columns):
            mesh.add_scalar_quantity(name, desc[:, q], defined_on="vertices",
                                     cmap=DESCRIPTOR_CMAP, enabled=(q == on[key]))

    picked = int(p.get("picked", -1))
    pick_v = va if side == "A" else vb
    other_mesh, other_v = (mesh_b, vb) if side == "A" else (mesh_a, va)
    if "dissimilarity" in p:
        dis = p["dissimilarity"]
        name = "dissimilarity" if picked < 0 else f"dissimilarity to {side}:{picked}"
        other_mesh.add_scalar_quantity(name, dis, defined_on="vertices", cmap=DISSIMILARITY_CMAP,
                                       enabled=on["B" if side == "A" else "A"] is None)
        if np.isfinite(dis).any():
            _marker(ps, "best match", other_v[int(np.nanargmin(dis))], MATCH_COLOR)
    if picked >= 0:
        _marker(ps, f"picked {side}:{picked}", pick_v[picked], PICK_COLOR)
    if "matches" in p:
        # A is painted with the colours of the B vertices it is matched to; B with its own.
        mesh_b.add_color_quantity("xyz colour", xyz_colors(p["b_vertices"]),
                                  defined_on="vertices", enabled=show == "matches")
        mesh_a.add_color_quantity("matches (colour of B)",
                                  transferred_colors(p["b_vertices"], p["matches"]),
                                  defined_on="vertices", enabled=show == "matches")
    return np.concatenate([va, vb])


def frame_camera(ps, points: np.ndarray, margin: float = 1.08) -> None:
    """Look at both meshes from the front (+z, y up) from just far enough to see them whole.

    Polyscope's home view fits the scene's length scale, which crops two meshes side by side in
    a wide window; this fits the bounding box to the field of view and the window's aspect.

    Examples
    --------
    >>> frame_camera(polyscope, np.random.rand(10, 3))   # doctest: +SKIP
    """
    lo, hi = points.min(axis=0), points.max(axis=0)
    center, half = (lo + hi) / 2.0, (hi - lo) / 2.0
    width, height = ps.get_window_size()
    aspect = width / max(height, 1)
    tan_half = np.tan(np.radians(ps.get_vertical_fov_degrees()) / 2.0)
    dist = margin * max(half[1] / tan_half, half[0] / (tan_half * aspect)) + half[2]
    ps.look_at(tuple(center + np.array([0.0, 0.0, dist])), tuple(center))


def _marker(ps, name: str, position: np.ndarray, color) -> None:
    # radius relative to the scene's length scale, so markers read the same on any mesh size
    ps.register_point_cloud(name, np.asarray(position, dtype=np.float64).reshape(1, 3),
                            color=color, radius=0.01)


def _label(name: np.ndarray) -> str:
    text = str(name)
    return Path(text).name or text


if __name__ == "__main__":
    sys.exit(main())

"""Figures for papers and slides: one view as PNG at any size, a δ-sweep animation, the plot.

* :func:`render_view` draws what a :class:`~app.mesh_view.MeshView` shows (surface and its
  colours, colour bar, markers, landmarks, camera, rendering style) in an off-screen pyvista
  plotter of the requested size, optionally with a transparent background: the result does not
  depend on the window's size.
* :func:`write_animation` writes frames as GIF (pillow) or MP4 (imageio-ffmpeg) through
  imageio; the window steps δ and hands the frames (:meth:`MainWindow.export_sweep`).
* :func:`save_plot` writes the descriptor plot's matplotlib figure as PNG or SVG.

Every file is written through ``dep_core.atomic_write``: a failure leaves no partial file and
an existing file as it was.
"""
from __future__ import annotations

import io
from collections.abc import Sequence
from pathlib import Path

import numpy as np
import pyvista as pv

import dep_core

from .mesh_view import BACKGROUND, MARKER_SCALE, NAN_COLOR, add_back_faces


def render_view(view, size: tuple[int, int], transparent: bool = False) -> np.ndarray:
    """(H, W, 4 or 3) uint8 image of what ``view`` shows, rendered off screen at ``size``."""
    if view.surface is None:
        raise dep_core.DepError(f"view {view.slot} shows no mesh")
    w, h = int(size[0]), int(size[1])
    p = pv.Plotter(off_screen=True, window_size=(w, h))
    try:
        if transparent:   # a plain background is what pyvista keys out
            p.set_background("white")
            p.ren_win.SetAlphaBitPlanes(1)
        else:
            p.set_background(BACKGROUND[0], top=BACKGROUND[1])
        surf = view.surface.copy(deep=True)
        mapper_range = view.actor.mapper.scalar_range
        actor = p.add_mesh(surf, scalars="values", cmap=view._shown_key[0] if view._shown_key
                           else "viridis", clim=mapper_range, nan_color=NAN_COLOR,
                           show_scalar_bar=False, log_scale=view._log, specular=0.15,
                           reset_camera=False)
        actor.GetProperty().DeepCopy(view.actor.GetProperty())
        if view.back_actor is not None:            # the inside of an open surface
            add_back_faces(p, surf).GetProperty().DeepCopy(view.back_actor.GetProperty())
        for name, marker in view._markers.items():
            if marker.GetVisibility():
                m = p.add_mesh(pv.Sphere(radius=view._radius * MARKER_SCALE[name],
                                         center=marker.GetPosition()),
                               color=marker.GetProperty().GetColor(), smooth_shading=True,
                               specular=0.4, reset_camera=False)
                m.SetVisibility(True)
        for poly, color, size_px in view.landmark_points():
            if poly is None:
                continue
            p.add_points(poly, color=color, point_size=size_px * max(h / 600, 1.0),
                         render_points_as_spheres=True, reset_camera=False)
        if view.bar.GetVisibility():
            from vtkmodules.vtkRenderingAnnotation import vtkScalarBarActor

            bar = vtkScalarBarActor()
            bar.ShallowCopy(view.bar)
            bar.SetLookupTable(actor.mapper.lookup_table)
            bar.GetLabelTextProperty().SetFontSize(max(12, int(12 * h / 600)))
            bar.GetTitleTextProperty().SetFontSize(max(14, int(14 * h / 600)))
            p.renderer.AddViewProp(bar)
        cam = view.plotter.camera
        p.camera.SetPosition(cam.GetPosition())
        p.camera.SetFocalPoint(cam.GetFocalPoint())
        p.camera.SetViewUp(cam.GetViewUp())
        p.camera.SetViewAngle(cam.GetViewAngle())
        p.camera.SetWindowCenter(*cam.GetWindowCenter())
        p.renderer.ResetCameraClippingRange()
        img = p.screenshot(None, transparent_background=transparent, return_img=True)
    finally:
        p.close()
    return np.asarray(img)


def png_bytes(image: np.ndarray) -> bytes:
    from PIL import Image

    buf = io.BytesIO()
    Image.fromarray(np.ascontiguousarray(image)).save(buf, format="PNG")
    return buf.getvalue()


def write_png(path, image: np.ndarray) -> None:
    data = png_bytes(image)
    dep_core.atomic_write(str(path), lambda fh: fh.write(data))


def write_animation(path, frames: Sequence[np.ndarray], fps: int = 4) -> None:
    """GIF or MP4 (by the file's extension) of equally sized RGB frames, through imageio."""
    import imageio.v3 as iio

    ext = Path(path).suffix.lower()
    if ext not in (".gif", ".mp4"):
        raise dep_core.DepError(f"{path}: an animation is .gif or .mp4, not {ext or 'nothing'}")
    if not frames:
        raise dep_core.DepError(f"{path}: no frames to write")
    stack = np.stack([np.ascontiguousarray(f[..., :3]) for f in frames])
    if ext == ".mp4":   # the H.264 encoder wants even sizes
        stack = stack[:, : stack.shape[1] // 2 * 2, : stack.shape[2] // 2 * 2]
        try:
            data = iio.imwrite("<bytes>", stack, extension=".mp4", fps=fps, codec="libx264",
                               macro_block_size=1)
        except (ImportError, RuntimeError, OSError) as err:
            raise dep_core.DepError(f"{path}: cannot encode MP4 ({err}); choose .gif") from None
    else:
        data = iio.imwrite("<bytes>", stack, extension=".gif", duration=1000.0 / fps, loop=0)
    dep_core.atomic_write(str(path), lambda fh: fh.write(data))


def save_plot(figure, path) -> None:
    """The matplotlib figure as PNG (150 dpi) or SVG, by the file's extension."""
    ext = Path(path).suffix.lower()
    if ext not in (".png", ".svg"):
        raise dep_core.DepError(f"{path}: the plot is saved as .png or .svg, not "
                                f"{ext or 'nothing'}")
    buf = io.BytesIO()
    figure.savefig(buf, format=ext[1:], dpi=150, bbox_inches="tight")
    data = buf.getvalue()
    dep_core.atomic_write(str(path), lambda fh: fh.write(data))


def side_by_side(images: Sequence[np.ndarray]) -> np.ndarray:
    """Images of one height next to each other (the smaller padded at the bottom)."""
    h = max(im.shape[0] for im in images)
    padded = [np.pad(im[..., :3], ((0, h - im.shape[0]), (0, 0), (0, 0))) for im in images]
    return np.concatenate(padded, axis=1)


__all__ = ["png_bytes", "render_view", "save_plot", "side_by_side", "write_animation",
           "write_png"]

"""Figures for papers and slides: one view as PNG at any size, a δ-sweep animation, the plot.

* :func:`render_view` draws what a :class:`~app.mesh_view.MeshView` shows (surface and its
  colours, colour bar, markers, landmarks, camera, rendering style) in an off-screen pyvista
  plotter of the requested size, optionally with a transparent background: the result does not
  depend on the window's size.
* Figures come in a **light** style by default (white background, dark colour-bar text: a
  transparent PNG on a paper's white page stays legible); ``style="screen"`` gives the window's
  look (dark gradient, white text). :data:`FIGURE_STYLES` holds both.
* :func:`write_animation` writes frames as GIF (pillow) or MP4 (imageio-ffmpeg) through
  imageio; the window steps δ and hands the frames (:meth:`MainWindow.export_sweep`).
* :func:`save_plot` writes the descriptor plot's matplotlib figure as PNG or SVG.

Every file is written through ``dep_core.atomic_write``: a failure leaves no partial file and
an existing file as it was.
"""
from __future__ import annotations

import io
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pyvista as pv

import dep_core

from .mesh_view import BACKGROUND, MARKER_SCALE, NAN_COLOR, add_back_faces


@dataclass(frozen=True)
class FigureStyle:
    """The colours of an exported figure: background (bottom, top of a gradient; one colour for
    a plain one), the colour-bar text, and the name the figure dialog gives it."""

    background: tuple[str, str | None]
    text: tuple[float, float, float]
    label: str


#: ``light``: for print (dark text on white or on nothing); ``screen``: what the window shows.
FIGURE_STYLES = {
    "light": FigureStyle(background=("white", None), text=(0.1, 0.1, 0.1),
                         label="Light (dark text, for print)"),
    "screen": FigureStyle(background=BACKGROUND, text=(1.0, 1.0, 1.0),
                          label="Screen (as the window shows it)"),
}
#: The style of File ▸ Figures unless the dialog (or a caller) asks for another.
DEFAULT_FIGURE_STYLE = "light"


def figure_style(name: str | None) -> FigureStyle:
    """The :class:`FigureStyle` called ``name`` (None: the default); DepError for others.

    Examples
    --------
    >>> figure_style(None).text
    (0.1, 0.1, 0.1)
    """
    key = DEFAULT_FIGURE_STYLE if name is None else str(name)
    if key not in FIGURE_STYLES:
        raise dep_core.DepError(f"figure style {key!r}: expected one of "
                                f"{', '.join(FIGURE_STYLES)}")
    return FIGURE_STYLES[key]


def _styled_bar(view, lookup_table, style: FigureStyle, h: int):
    """A copy of the view's colour bar with its own text properties in ``style``'s colour
    (a shallow copy alone would share, and so restyle, the window's)."""
    from vtkmodules.vtkRenderingAnnotation import vtkScalarBarActor
    from vtkmodules.vtkRenderingCore import vtkTextProperty

    bar = vtkScalarBarActor()
    bar.ShallowCopy(view.bar)
    bar.SetLookupTable(lookup_table)
    for get, put, points in ((view.bar.GetLabelTextProperty, bar.SetLabelTextProperty, 12),
                             (view.bar.GetTitleTextProperty, bar.SetTitleTextProperty, 14)):
        prop = vtkTextProperty()
        prop.ShallowCopy(get())   # its values, into a property of its own
        prop.SetColor(*style.text)
        prop.SetFontSize(max(points, int(points * h / 600)))
        put(prop)
    # the top label is centred on the bar's end and reaches half its height above it: keep the
    # (two-line) title clear of it at every size
    bar.SetVerticalTitleSeparation(bar.GetLabelTextProperty().GetFontSize())
    return bar


@dataclass(frozen=True)
class FrameContent:
    """What one frame of a view shows when it differs from the view now (a δ-sweep frame):
    per-vertex values of the mesh, their colour range and the colour bar's title."""

    values: np.ndarray | None
    clim: tuple[float, float] | None
    title: str


class ViewRenderer:
    """An off-screen copy of what ``view`` shows (surface and colours, colour bar, markers,
    landmarks, camera, rendering style) at ``size``, in figure style ``style``; frames are
    rendered from the copy, so the window can change meanwhile. One plotter for many frames
    (a δ sweep): :meth:`render` only re-colours. Close it (or use it as a context manager)."""

    def __init__(self, view, size: tuple[int, int], transparent: bool = False,
                 style: str | None = None):
        if view.surface is None:
            raise dep_core.DepError(f"view {view.slot} shows no mesh")
        look = figure_style(style)
        w, h = int(size[0]), int(size[1])
        self.transparent, self._to_mesh, self._log = transparent, view._to_mesh, view._log
        p = self.plotter = pv.Plotter(off_screen=True, window_size=(w, h))
        try:
            self._build(view, look, h)
        except BaseException:
            p.close()
            raise

    def _build(self, view, look: FigureStyle, h: int) -> None:
        p = self.plotter
        if self.transparent:   # a plain background is what pyvista keys out
            p.set_background(look.background[0])
            p.ren_win.SetAlphaBitPlanes(1)
        else:
            p.set_background(look.background[0], top=look.background[1])
        self.surface = surf = view.surface.copy(deep=True)
        self.actor = actor = p.add_mesh(
            surf, scalars="values", cmap=view._shown_key[0] if view._shown_key else "viridis",
            clim=view.actor.mapper.scalar_range, nan_color=NAN_COLOR, show_scalar_bar=False,
            log_scale=view._log, specular=0.15, reset_camera=False)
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
        for poly, color, size_px in [*view.landmark_points(), view.truth_points()]:
            if poly is None:
                continue
            p.add_points(poly, color=color, point_size=size_px * max(h / 600, 1.0),
                         render_points_as_spheres=True, reset_camera=False)
        self.bar = None
        if view.bar.GetVisibility():
            self.bar = _styled_bar(view, actor.mapper.lookup_table, look, h)
            p.renderer.AddViewProp(self.bar)
        cam = view.plotter.camera
        p.camera.SetPosition(cam.GetPosition())
        p.camera.SetFocalPoint(cam.GetFocalPoint())
        p.camera.SetViewUp(cam.GetViewUp())
        p.camera.SetViewAngle(cam.GetViewAngle())
        p.camera.SetWindowCenter(*cam.GetWindowCenter())
        p.renderer.ResetCameraClippingRange()

    def _show(self, content: FrameContent) -> None:
        from .model.colour import tick_format

        n = self.surface.n_points if self._to_mesh is None else len(self._to_mesh)
        vals = np.full(n, np.nan) if content.values is None else \
            np.asarray(content.values, dtype=np.float64)
        data = self.actor.mapper.dataset          # what the mapper draws (add_mesh may copy)
        data.point_data["values"] = vals if self._to_mesh is None else vals[self._to_mesh]
        data.point_data.active_scalars_name = "values"
        lo, hi = content.clim if content.clim is not None else (0.0, 1.0)
        hi = hi if hi > lo else lo + max(abs(lo) * 1e-6, 1e-12)
        self.actor.mapper.scalar_range = (float(lo), float(hi))
        if self.bar is not None:
            self.bar.SetTitle(content.title)
            self.bar.SetLabelFormat(tick_format(lo, hi, self._log))
            self.bar.SetVisibility(content.values is not None)

    def render(self, content: FrameContent | None = None) -> np.ndarray:
        """(H, W, 4 or 3) uint8 image: the view as copied, or showing ``content``."""
        if content is not None:
            self._show(content)
        self.plotter.render()     # screenshot() alone returns the first frame again
        img = self.plotter.screenshot(None, transparent_background=self.transparent,
                                      return_img=True)
        return np.asarray(img)

    def close(self) -> None:
        self.plotter.close()

    def __enter__(self) -> ViewRenderer:
        return self

    def __exit__(self, *_exc) -> None:
        self.close()


def render_view(view, size: tuple[int, int], transparent: bool = False,
                style: str | None = None) -> np.ndarray:
    """(H, W, 4 or 3) uint8 image of what ``view`` shows, rendered off screen at ``size``, in
    the figure style ``style`` (default :data:`DEFAULT_FIGURE_STYLE`)."""
    with ViewRenderer(view, size, transparent, style) as r:
        return r.render()


def png_bytes(image: np.ndarray) -> bytes:
    from PIL import Image

    buf = io.BytesIO()
    Image.fromarray(np.ascontiguousarray(image)).save(buf, format="PNG")
    return buf.getvalue()


def write_png(path, image: np.ndarray) -> None:
    data = png_bytes(image)
    dep_core.atomic_write(str(path), lambda fh: fh.write(data))


#: Colours a GIF's palette keeps whatever the frames hold: the markers, landmarks and the grey
#: of missing values, each as a ramp of shades (they are lit spheres), so a small red pick is
#: never mapped to the nearest surface colour (it came out purple).
RESERVED_SHADES = (0.35, 0.55, 0.75, 1.0)
#: Entries of a GIF palette the frames' own colours share (256 minus the reserved ramps).
GIF_COLOURS = 256


def reserved_colours() -> np.ndarray:
    """(K, 3) uint8: the marker colours of :mod:`app.mesh_view` in shades, their highlights,
    and a ramp of greys for text and backgrounds."""
    from matplotlib.colors import to_rgb

    from . import mesh_view as mv

    base = [mv.PICK_COLOR, mv.TRUTH_COLOR, mv.LANDMARK_COLOR, mv.LANDMARK_MATCH_COLOR,
            mv.TRUTH_POINT_COLOR, mv.BACKFACE_COLOR, mv.NAN_COLOR]
    out = []
    for c in base:
        rgb = np.asarray(to_rgb(c))
        out += [rgb * t for t in RESERVED_SHADES] + [rgb + (1.0 - rgb) * 0.5]
    out += [np.full(3, g) for g in np.linspace(0.0, 1.0, 9)]
    return np.unique(np.round(np.asarray(out) * 255).astype(np.uint8), axis=0)


def gif_palette(frames: Sequence[np.ndarray], reserved: np.ndarray | None = None,
                sample: int = 200_000) -> np.ndarray:
    """(256, 3) uint8: one palette for every frame: median cut over pixels sampled from all
    frames, plus the reserved colours (:func:`reserved_colours`)."""
    from PIL import Image

    reserved = reserved_colours() if reserved is None else np.asarray(reserved, np.uint8)
    pixels = np.concatenate([np.asarray(f)[..., :3].reshape(-1, 3) for f in frames])
    step = max(1, len(pixels) // sample)
    strip = Image.fromarray(np.ascontiguousarray(pixels[::step])[None, :, :])
    own = strip.quantize(colors=GIF_COLOURS - len(reserved), method=Image.Quantize.MEDIANCUT,
                         dither=Image.Dither.NONE)
    pal = np.asarray(own.getpalette()[:3 * (GIF_COLOURS - len(reserved))], np.uint8)
    pal = np.concatenate([pal.reshape(-1, 3), reserved])
    return np.pad(pal, ((0, GIF_COLOURS - len(pal)), (0, 0)), mode="edge")


def gif_bytes(frames: Sequence[np.ndarray], fps: int = 4, palette: np.ndarray | None = None,
              progress=None, cancel=None) -> bytes:
    """A looping GIF of RGB(A) frames on one palette (:func:`gif_palette`: the same colours in
    every frame, no flicker), Floyd–Steinberg dithered so that smooth shading does not band
    (the reserved ramps keep the markers their colour). ``progress(fraction, stage)`` and
    ``cancel()`` as in dep_core (raises ``dep_core.Cancelled``)."""
    from PIL import Image

    pal = gif_palette(frames) if palette is None else palette
    pal_img = Image.new("P", (1, 1))
    pal_img.putpalette(pal.reshape(-1).tolist())
    images = []
    for k, f in enumerate(frames):
        if cancel is not None and cancel():
            raise dep_core.Cancelled("GIF encoding cancelled")
        rgb = Image.fromarray(np.ascontiguousarray(np.asarray(f)[..., :3]))
        images.append(rgb.quantize(palette=pal_img, dither=Image.Dither.FLOYDSTEINBERG))
        if progress is not None:
            progress((k + 1) / (len(frames) + 1), "encoding GIF")
    buf = io.BytesIO()
    images[0].save(buf, format="GIF", save_all=True, append_images=images[1:],
                   duration=round(1000.0 / fps), loop=0, optimize=False)
    return buf.getvalue()


def animation_format(path) -> str:
    """'.gif' or '.mp4' from the file's name; DepError for anything else."""
    ext = Path(path).suffix.lower()
    if ext not in (".gif", ".mp4"):
        raise dep_core.DepError(f"{path}: an animation is .gif or .mp4, not {ext or 'nothing'}")
    return ext


def write_animation(path, frames: Sequence[np.ndarray], fps: int = 4, progress=None,
                    cancel=None) -> None:
    """GIF (:func:`gif_bytes`) or MP4 (imageio-ffmpeg), by the file's extension, of equally
    sized RGB frames; ``progress`` and ``cancel`` as in :func:`gif_bytes`."""
    import imageio.v3 as iio

    ext = animation_format(path)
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
        data = gif_bytes(list(stack), fps, progress=progress, cancel=cancel)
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


__all__ = [
    "DEFAULT_FIGURE_STYLE",
    "FIGURE_STYLES",
    "RESERVED_SHADES",
    "FigureStyle",
    "FrameContent",
    "ViewRenderer",
    "animation_format",
    "figure_style",
    "gif_bytes",
    "gif_palette",
    "png_bytes",
    "render_view",
    "reserved_colours",
    "save_plot",
    "side_by_side",
    "write_animation",
    "write_png",
]

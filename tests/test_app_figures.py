"""Exported figures (app/figures.py): the light style for print by default, the screen style on
request (defect 4 of issue 17: white colour-bar text on a transparent PNG vanished on paper)."""
from __future__ import annotations

import numpy as np
import pytest
from viewer_helpers import load_pair

pytestmark = pytest.mark.gui


def bar_text_pixels(rgba: np.ndarray) -> np.ndarray:
    """The opaque grey pixels (text, not the coloured bar) in the colour bar's column, RGB."""
    h, w = rgba.shape[:2]
    strip = rgba[int(0.05 * h):int(0.95 * h), int(0.86 * w):].reshape(-1, 4).astype(int)
    rgb, alpha = strip[:, :3], strip[:, 3]
    grey = (rgb.max(1) - rgb.min(1)) < 12
    return rgb[(alpha > 200) & grey]


def export(viewer, tmp_path, name, **kwargs):
    from PIL import Image

    png = tmp_path / f"{name}.png"
    assert viewer.export_view("A", str(png), size=(640, 400), **kwargs)
    return np.asarray(Image.open(png).convert("RGBA"))


def test_a_transparent_view_png_has_dark_bar_text_by_default(qtbot, viewer, sphere_files,
                                                            tmp_path):
    load_pair(qtbot, viewer, sphere_files)
    screen_prop = viewer.views["A"].bar.GetLabelTextProperty()
    before = (screen_prop.GetColor(), screen_prop.GetFontSize())
    light = export(viewer, tmp_path, "light", transparent=True)
    text = bar_text_pixels(light)
    assert len(text) > 100                              # the labels and the title are drawn
    assert text.mean() < 90                             # dark: legible on a white page
    assert light[0, 0, 3] == 0                          # still see-through
    # the window's own colour bar is untouched (the copy used to share its text properties)
    assert (screen_prop.GetColor(), screen_prop.GetFontSize()) == before


def test_the_screen_style_on_request(qtbot, viewer, sphere_files, tmp_path):
    load_pair(qtbot, viewer, sphere_files)
    screen = export(viewer, tmp_path, "screen", transparent=True, style="screen")
    assert bar_text_pixels(screen).mean() > 200         # white text, as in the window
    opaque = export(viewer, tmp_path, "screen_bg", style="screen")
    assert opaque[2, 2, :3].max() < 100                 # the dark gradient
    light = export(viewer, tmp_path, "light_bg")
    assert (light[2, 2, :3] == 255).all()               # white paper


def test_the_figure_dialog_offers_both_styles(qtbot):
    from app.dialogs import FigureDialog
    from app.figures import FIGURE_STYLES, figure_style

    dlg = FigureDialog("View A as PNG", (400, 300))
    qtbot.addWidget(dlg)
    assert [dlg.style.itemData(i) for i in range(dlg.style.count())] == list(FIGURE_STYLES)
    assert dlg.validate()["style"] == "light"
    dlg.style.setCurrentIndex(1)
    assert dlg.validate()["style"] == "screen"
    with pytest.raises(Exception, match="figure style 'dark'"):
        figure_style("dark")


def text_row_groups(rgba: np.ndarray) -> list[tuple[int, int]]:
    """(first, last) rows of each run of rows holding text (opaque grey pixels on the
    transparent background) in the colour bar's column."""
    w = rgba.shape[1]
    strip = rgba[:, int(0.84 * w):].astype(int)
    rgb, alpha = strip[..., :3], strip[..., 3]
    text = (alpha > 200) & ((rgb.max(-1) - rgb.min(-1)) < 12)
    rows = np.flatnonzero(text.any(1))
    breaks = np.flatnonzero(np.diff(rows) > 1)
    starts, ends = np.r_[rows[0], rows[breaks + 1]], np.r_[rows[breaks], rows[-1]]
    return list(zip(starts.tolist(), ends.tolist()))


@pytest.mark.parametrize("size", [(800, 600), (1600, 1200)])
def test_the_bar_title_clears_the_top_label(qtbot, viewer, sphere_files, tmp_path, size):
    """The title's second line ran into the top label (defect 5 of issue 17, view PNGs and
    the δ-sweep frames alike): no run of text rows is taller than one label (the bottom one)."""
    from PIL import Image

    load_pair(qtbot, viewer, sphere_files)
    png = tmp_path / "v.png"
    assert viewer.export_view("A", str(png), size=size, transparent=True)
    groups = text_row_groups(np.asarray(Image.open(png).convert("RGBA")))
    heights = [b - a + 1 for a, b in groups]
    assert len(groups) >= 6                      # two title lines and five labels
    assert max(heights) <= 1.3 * heights[-1], groups


def sweep_like_frames(n: int = 4, size=(160, 240)) -> list[np.ndarray]:
    """Frames like a δ sweep: a shaded viridis field that changes per frame (thousands of
    colours) and a small red pick marker (a lit sphere: a few dozen red pixels)."""
    from matplotlib import colormaps

    from app.mesh_view import PICK_COLOR

    h, w = size
    yy, xx = np.mgrid[0:h, 0:w] / max(h, w)
    red = np.array([int(PICK_COLOR[i:i + 2], 16) for i in (1, 3, 5)], float)
    frames = []
    for k in range(n):
        field = 0.5 + 0.5 * np.sin(6 * xx + 4 * yy + k) * np.cos(5 * yy - k)
        shade = 0.55 + 0.45 * (1 - yy)
        img = colormaps["viridis"](field)[..., :3] * shade[..., None] * 255
        disc = (xx * max(h, w) - 0.7 * w) ** 2 + (yy * max(h, w) - 0.3 * h) ** 2 < 16
        light = 0.6 + 0.4 * (1 - ((yy * max(h, w) - 0.3 * h + 4) / 8).clip(0, 1))
        img[disc] = red * light[disc][:, None]
        frames.append(img.round().astype(np.uint8))
    return frames


def decode_gif(path) -> np.ndarray:
    from PIL import Image

    im = Image.open(path)
    out = []
    for k in range(im.n_frames):
        im.seek(k)
        out.append(np.asarray(im.convert("RGB")))
    return np.stack(out)


def test_the_sweep_gif_keeps_the_red_pick_red_and_one_palette(tmp_path):
    """Defect 5 of issue 17: each frame's own 256 colours turned the red pick purple and
    posterised the surface. One palette for all frames, with the marker colours reserved."""
    from app import figures

    frames = sweep_like_frames()
    gif = tmp_path / "sweep.gif"
    figures.write_animation(gif, frames, fps=4)
    got = decode_gif(gif).astype(int)
    src = np.stack(frames).astype(int)
    assert got.shape == src.shape
    red = (src[..., 0] > 120) & (src[..., 1] < 40) & (src[..., 2] < 70)
    assert red.sum() > 4 * 30
    hue_err = np.abs(got[red] - src[red]).max(axis=1)
    assert np.median(hue_err) < 25 and (got[red][:, 2] < got[red][:, 0] * 0.5).all()
    assert np.abs(got - src).mean() < 4.0                       # the surface stays smooth

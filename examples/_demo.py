"""What the gallery's examples share: the bundled demo pair, and a mesh drawn with matplotlib.

Not an example itself (sphinx-gallery runs only ``plot_*.py``). The examples import it, so run
them from this folder of a checkout: ``cd examples && python plot_dep_scales.py``.
"""
from __future__ import annotations

from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np

import dep_core

RESOURCES = Path(__file__).resolve().parent.parent / "resources"
HAND_TIP = 2093        # the left hand's tip in both poses (resources/README.md)


def demo_pair() -> tuple[dep_core.Mesh, dep_core.Mesh]:
    """The demo figure in its two poses; vertex i of one is vertex i of the other."""
    return (dep_core.load_mesh(RESOURCES / "demo_a.ply"),
            dep_core.load_mesh(RESOURCES / "demo_b.ply"))


def mesh_axes(fig: plt.Figure, rows: int, cols: int, index: int) -> plt.Axes:
    """A 3-D axes for a mesh, markers always drawn on top of the surface."""
    ax = fig.add_subplot(rows, cols, index, projection="3d")
    ax.computed_zorder = False
    return ax


def draw(ax: plt.Axes, mesh: dep_core.Mesh, values: np.ndarray, title: str = "", *,
         cmap: str = "viridis", clim: tuple[float, float] | None = None):
    """The mesh seen from the front (−y), its faces coloured by the mean of per-vertex values.

    ``clim`` defaults to the 1st-99th percentiles, as the viewer's default range.
    """
    v, f = mesh.vertices, mesh.faces
    surf = ax.plot_trisurf(v[:, 0], v[:, 1], v[:, 2], triangles=f, cmap=cmap, linewidth=0,
                           antialiased=False, shade=False)
    surf.set_array(np.asarray(values, dtype=float)[f].mean(axis=1))
    surf.set_clim(*(clim if clim is not None else np.percentile(values, [1, 99])))
    ax.view_init(elev=8, azim=-90)
    ax.set_box_aspect(np.ptp(v, axis=0))
    ax.set_axis_off()
    ax.set_title(title, fontsize=10)
    return surf


def mark(ax: plt.Axes, mesh: dep_core.Mesh, vertex: int, color: str = "white") -> None:
    """A ball on one vertex, as the viewer marks a pick and its best match."""
    x, y, z = mesh.vertices[vertex]
    ax.scatter([x], [y], [z], s=70, c=color, edgecolors="black", depthshade=False, zorder=10)

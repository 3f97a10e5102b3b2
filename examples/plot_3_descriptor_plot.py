"""
A vertex's descriptor across the scales (Fig. 6 style)
======================================================

The paper's Fig. 6 plots the descriptor of a few vertices of two shapes scale by scale: solid
lines for the first shape, dashed for the second. A descriptor that matches well draws the
same curve for a point on both shapes, and different curves for different points. Here four
vertices of the demo pair (the left hand's tip, the head's top, the right foot and the chest),
with the one-step relation (the ablation "1-step", :func:`dep_core.one_step`) beside DEP on
the same 16 scales. Under 1-step all four curves nearly meet at the small scales, and the
head's and the foot's run together over the middle ones; under DEP they stay apart at most
scales, while each point's solid (A) and dashed (B) curves stay together: what a descriptor
that matches needs.
"""
import matplotlib.pyplot as plt
import numpy as np
from _demo import HAND_TIP, demo_pair, draw, mark, mesh_axes

import dep_core

mesh_a, mesh_b = demo_pair()
v = mesh_a.vertices
points = {
    "left hand": HAND_TIP,
    "head": int(np.argmax(v[:, 2])),
    "right foot": int(np.argmin(v[:, 2] + 10 * (v[:, 0] > 0))),
    "chest": int(np.argmin(np.linalg.norm(v - [0, v[:, 1].min(), 1.3], axis=1))),
}
colors = ["tab:blue", "tab:orange", "tab:green", "tab:red"]


def both_kinds(mesh):
    """1-step16 and DEP16 of a mesh from one geodesic matrix."""
    dist, diameter = dep_core.geodesic_distances(mesh, return_diameter=True)
    return {kind: dep_core.compute_descriptor(mesh, dep_core.DescriptorSpec(kind=kind),
                                              distances=dist, diameter=diameter, cache=None)
            for kind in ("onestep", "dep")}


res_a, res_b = both_kinds(mesh_a), both_kinds(mesh_b)
scales = res_a["dep"].scales
print("scales δ:", np.round(scales, 3).tolist())

# %%
# The four vertices, then their curves (x: the scale's index, as in the paper).
fig = plt.figure(figsize=(4, 4))
ax = mesh_axes(fig, 1, 1, 1)
draw(ax, mesh_a, np.zeros(mesh_a.n_vertices), "the four vertices on A", cmap="Greys",
     clim=(-1, 1))
for color, vertex in zip(colors, points.values()):
    mark(ax, mesh_a, vertex, color=color)

fig, axes = plt.subplots(1, 2, figsize=(10, 4.6), sharex=True)
for ax, kind, title in zip(axes, ("onestep", "dep"), ("1-step16", "DEP16")):
    for color, (name, vertex) in zip(colors, points.items()):
        ax.plot(res_a[kind].values[vertex], "-", color=color, label=f"{name} (A)")
        ax.plot(res_b[kind].values[vertex], "--", color=color, label=f"{name} (B)")
    ax.set_title(title)
    ax.set_xlabel("scale index (δ from 1/100 to 1)")
axes[0].set_yscale("log")       # the one-step relation grows by orders of magnitude with δ
axes[0].set_ylabel("descriptor value")
handles, labels = axes[0].get_legend_handles_labels()
fig.legend(handles, labels, loc="lower center", ncol=4, fontsize=8)
fig.tight_layout(rect=(0, 0.14, 1, 1))

plt.show()

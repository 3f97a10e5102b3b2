"""
A functional map and its error curve
====================================

A dense correspondence A → B by a functional map (:func:`dep_core.compute_correspondence`,
``dep match --method fmap``): the descriptors (WKS and DEP16 side by side) constrain a small
matrix between the two shapes' Laplacian eigenbases, DEP's score operator adds a
commutativity term, and ZoomOut refines it. The demo pair's ground truth is the identity, so
each vertex's geodesic error is known; the curve is the fraction of vertices matched within
each error, as in the paper's Figs. 9 and 11, beside plain nearest neighbours in descriptor
space.
"""
import time

import matplotlib.pyplot as plt
import numpy as np
from _demo import demo_pair, draw, mesh_axes

import dep_core

mesh_a, mesh_b = demo_pair()
truth = np.arange(mesh_a.n_vertices)        # vertex i of A is vertex i of B


def descriptors(mesh):
    """WKS and DEP16 side by side, as the viewer's Compute correspondence uses them."""
    kinds = (dep_core.DescriptorSpec(kind="wks"), dep_core.DescriptorSpec(kind="dep"))
    return np.hstack([dep_core.compute_descriptor(mesh, s, cache=None).values for s in kinds])


desc_a, desc_b = descriptors(mesh_a), descriptors(mesh_b)
start = time.perf_counter()
fmap = dep_core.compute_correspondence(mesh_a, mesh_b, desc_a, desc_b)
print(f"functional map ({fmap.operator}, {fmap.fmap.shape[0]} x {fmap.fmap.shape[1]}) "
      f"in {time.perf_counter() - start:.1f} s")

a, b = dep_core.normalize_descriptors(desc_a, desc_b, "zscore")
nearest, _ = dep_core.nearest_neighbours(a, b)
errors = {"functional map": dep_core.geodesic_error(mesh_b, fmap.target, truth),
          "nearest neighbours": dep_core.geodesic_error(mesh_b, nearest, truth)}
for name, err in errors.items():
    print(f"{name:>18}: mean geodesic error {err.mean():.4f}, {np.mean(err == 0):.1%} exact")

# %%
# The error curve: for each error ε (in units of sqrt(area of B)), the fraction of A's
# vertices whose match lies within ε of the truth. Nearest neighbours often land on the other
# side of the body: the figure is nearly left-right symmetric and both descriptors are
# intrinsic, so they cannot tell the sides apart; the map's orientation term can.
eps = np.linspace(0, 0.25, 101)
fig, ax = plt.subplots(figsize=(5.5, 4))
for name, err in errors.items():
    ax.plot(eps, [(err <= e).mean() for e in eps], label=name)
ax.set_xlabel("geodesic error ε (/ sqrt(area))")
ax.set_ylabel("fraction of vertices within ε")
ax.set_ylim(0, 1.01)
ax.grid(alpha=0.3)
ax.legend(loc="lower right")
fig.tight_layout()

# %%
# The map carries a function on B to A: here the geodesic distance from the top of the head
# (the highest vertex of pose A; in pose B the waving hand is higher). Where the map is right,
# A shows the same colours as B; A's right panel is each vertex's own error.
head = int(np.argmax(mesh_a.vertices[:, 2]))
dist_b = dep_core.geodesic_distances(mesh_b)[head]
fig = plt.figure(figsize=(9, 4.5))
clim = (0.0, float(dist_b.max()))
draw(mesh_axes(fig, 1, 3, 1), mesh_b, dist_b, "B: distance from the head", clim=clim)
draw(mesh_axes(fig, 1, 3, 2), mesh_a, dist_b[fmap.target], "A: the same, through the map",
     clim=clim)
draw(mesh_axes(fig, 1, 3, 3), mesh_a, errors["functional map"], "A: geodesic error",
     cmap="magma", clim=(0.0, 0.05))
fig.subplots_adjust(left=0, right=1, bottom=0, top=0.92, wspace=0)

plt.show()

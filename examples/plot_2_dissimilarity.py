"""
A dissimilarity map and its best match
======================================

Pick a vertex on one shape; colour the other by the distance, in descriptor space, from every
one of its vertices to the pick. The darkest point is the best match, what ``dep match``
returns for that vertex (:func:`dep_core.nearest_neighbours`). Here the pick is the tip of
the left hand, which waves in pose B, and the truth is known: vertex *i* of A is vertex *i*
of B.
"""
import matplotlib.pyplot as plt
import numpy as np
from _demo import HAND_TIP, demo_pair, draw, mark, mesh_axes

import dep_core

mesh_a, mesh_b = demo_pair()
spec = dep_core.DescriptorSpec(kind="dep")             # DEP16, the paper's 16 scales
dep_a = dep_core.compute_descriptor(mesh_a, spec, cache=None).values
dep_b = dep_core.compute_descriptor(mesh_b, spec, cache=None).values

heat = dep_core.dissimilarity(dep_a[HAND_TIP], dep_b)   # (N_B,)
best = int(np.argmin(heat))
error = dep_core.geodesic_error(mesh_b, [best], [HAND_TIP])[0]
print(f"pick A:{HAND_TIP} -> best match B:{best} (truth B:{HAND_TIP}), "
      f"geodesic error {error:.3f} of sqrt(area)")

# %%
# Dark is similar. The white ball on A is the pick, on B its best match; the green one is the
# true match (hidden under the white one when they agree).
fig = plt.figure(figsize=(8, 5.5))
draw(mesh_axes(fig, 1, 2, 1), mesh_a, dep_a[:, 5], "A: DEP at δ = 0.05, the pick")
mark(fig.axes[0], mesh_a, HAND_TIP)
ax = mesh_axes(fig, 1, 2, 2)
surf = draw(ax, mesh_b, heat, "B: distance to the pick's DEP16", cmap="magma",
            clim=(0.0, float(np.percentile(heat, 95))))
mark(ax, mesh_b, HAND_TIP, color="limegreen")
mark(ax, mesh_b, best)
fig.colorbar(surf, ax=ax, shrink=0.6, label="descriptor distance")
fig.subplots_adjust(left=0, right=0.95, bottom=0, top=0.93, wspace=0)

# %%
# The same for every vertex at once: the nearest-neighbour correspondence A → B and how far
# each match lands from the truth.
target, _ = dep_core.nearest_neighbours(dep_a, dep_b)
errors = dep_core.geodesic_error(mesh_b, target, np.arange(mesh_a.n_vertices))
print(f"all {mesh_a.n_vertices} vertices: {np.mean(target == np.arange(mesh_a.n_vertices)):.1%} "
      f"exact, median error {np.median(errors):.3f}, mean {np.mean(errors):.3f}")

plt.show()

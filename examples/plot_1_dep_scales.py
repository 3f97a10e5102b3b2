"""
DEP at three scales
===================

The DEP score of every vertex of the demo pair at a small, a middle and a large scale δ
(the paper's Section 5). At a small δ a vertex is related only to points within δ of the
diameter, so the score follows the local shape; at a large δ it measures how central a point
is on the whole surface: high on the trunk, low at the hands and feet. The two poses get
similar colours, the more so the larger δ: DEP depends on geodesic distances only, which
bending changes little, and most where the joints stretch, which matters most at small δ.
"""
import matplotlib.pyplot as plt
import numpy as np
from _demo import demo_pair, draw, mesh_axes

import dep_core

mesh_a, mesh_b = demo_pair()
spec = dep_core.DescriptorSpec(kind="dep", scales=(0.02, 0.1, 0.55))
dep_a = dep_core.compute_descriptor(mesh_a, spec, cache=None).values    # (N, 3)
dep_b = dep_core.compute_descriptor(mesh_b, spec, cache=None).values
print(f"{mesh_a.n_vertices} vertices, DEP at δ = {spec.scales}: {dep_a.shape}")

# %%
# Each column shares one colour range between the two poses (1st-99th percentile of both).
fig = plt.figure(figsize=(9, 6.5))
for q, delta in enumerate(spec.scales):
    clim = tuple(np.percentile(np.r_[dep_a[:, q], dep_b[:, q]], [1, 99]))
    draw(mesh_axes(fig, 2, 3, q + 1), mesh_a, dep_a[:, q], f"A, δ = {delta}", clim=clim)
    draw(mesh_axes(fig, 2, 3, q + 4), mesh_b, dep_b[:, q], f"B, δ = {delta}", clim=clim)
fig.subplots_adjust(left=0, right=1, bottom=0, top=0.95, wspace=0, hspace=0.08)

# %%
# How close the poses are, scale by scale: the correlation of A's and B's scores over the
# vertices (vertex i of A is vertex i of B).
for q, delta in enumerate(spec.scales):
    r = np.corrcoef(dep_a[:, q], dep_b[:, q])[0, 1]
    print(f"δ = {delta:<5} correlation A-B {r:.3f}")

plt.show()
